//! Shapes that only moved: the map from the previous scene's shapes to
//! this one's, the previous goals carried along a rigid move, and the warm
//! start of k-means from the previous goals.

use std::sync::Arc;

use rayon::prelude::*;

use super::SceneGoals;
use super::Start;
use super::sample::PointSet;
use crate::geom::affine::Affine;
use crate::ir::{Actor, Shape};

/// The outer placement of a shape (its leading translate / rotate / scale)
/// and what it places.
fn placement(s: &Shape) -> (Affine, &Shape) {
    match s {
        Shape::Translate { offset, shape } => {
            let (a, inner) = placement(shape);
            (Affine::translation(*offset).then_after(&a), inner)
        }
        Shape::Rotate { angles, shape } => {
            let (a, inner) = placement(shape);
            (Affine::rotation(*angles).then_after(&a), inner)
        }
        Shape::Scale { factors, shape } => {
            let (a, inner) = placement(shape);
            (Affine::scaling(*factors).then_after(&a), inner)
        }
        other => (Affine::IDENTITY, other),
    }
}

/// The map taking shape `a` onto shape `b` when `b` is `a` placed
/// otherwise (the same shape and lights under other outer transforms). The
/// colours are not compared: where a drone goes never depends on its
/// colour, so a shape that moves rigidly and changes colour still carries
/// its goals.
fn placed_map(a: &Shape, b: &Shape) -> Option<Affine> {
    match (a, b) {
        (Shape::Colour { shape: sa, .. }, Shape::Colour { shape: sb, .. }) | (Shape::Dark(sa), Shape::Dark(sb)) => {
            placed_map(sa, sb)
        }
        _ => {
            let (pa, ia) = placement(a);
            let (pb, ib) = placement(b);
            ia.same_but_colours(ib).then(|| pa.inverse().map(|inv| pb.then_after(&inv))).flatten()
        }
    }
}

/// Per actor, the map from the previous scene's shape to this one's, when
/// every actor only changed its placement.
fn rigid_maps(prev: &SceneGoals, actors: &[Actor]) -> Option<Vec<Affine>> {
    (prev.actors.len() == actors.len())
        .then(|| {
            prev.actors
                .iter()
                .zip(actors)
                .map(|(a, b)| (a.name == b.name).then(|| placed_map(&a.shape, &b.shape)).flatten())
                .collect()
        })
        .flatten()
}

/// Whether `m` keeps distances (a rotation and a translation), to 1e-9.
fn is_isometry(m: &Affine) -> bool {
    (0..3).all(|i| {
        (0..3).all(|j| {
            let d: f64 = (0..3).map(|k| m.m[i][k] * m.m[j][k]).sum();
            (d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-9
        })
    })
}

/// The previous scene moved rigidly onto `actors`: its points and goals
/// carried by each actor's map. A centroidal Voronoi tessellation of a
/// shape, moved with the shape, is one of the moved shape (k-means' cost
/// is invariant under isometries), so no sampling and no iteration is
/// needed: the shape's goals move with it.
pub(super) fn moved_scene(prev: &SceneGoals, actors: &[Actor], n: usize) -> Option<SceneGoals> {
    if prev.g0.len() != n {
        return None;
    }
    let maps = rigid_maps(prev, actors)?;
    if !maps.iter().all(is_isometry) {
        return None;
    }
    let set = &prev.set;
    let map_of = |part: u32| set.parts.get(part as usize).and_then(|q| maps.get(q.actor));
    let points: Vec<[f64; 3]> =
        set.points.par_iter().zip(&set.part).map(|(x, &q)| map_of(q).map_or(*x, |m| m.apply(*x))).collect();
    let carry = |goals: &[[f64; 3]]| -> Vec<[f64; 3]> {
        goals.iter().zip(&prev.part).map(|(g, &q)| map_of(q).map_or(*g, |m| m.apply(*g))).collect()
    };
    Some(SceneGoals {
        actors: actors.to_vec(),
        set: Arc::new(PointSet { points, part: set.part.clone(), parts: set.parts.clone() }),
        g0: carry(&prev.g0),
        part: prev.part.clone(),
        assign: prev.assign.clone(),
        iterations: 0,
        start: Start::Moved,
        view_init: prev.view.as_ref().map(|v| carry(v)),
        view: None,
        // The same points, moved: the previous view's assignment is where
        // this frame's starts looking.
        view_assign: prev.view_assign.clone(),
        repeats: None,
    })
}

/// A warm start: the previous goals (at most `n` of them), moved.
pub(super) struct Warm {
    pub(super) goals: Vec<[f64; 3]>,
    /// Whether every actor only changed its placement (the goals moved
    /// with it exactly).
    pub(super) rigid: bool,
    /// The previous frame's optimised goals, moved the same way (rigid
    /// moves only).
    pub(super) view: Option<Vec<[f64; 3]>>,
}

/// Where every actor only changed its placement, each goal moves with its
/// actor; otherwise the goals are mapped from the previous points'
/// bounding box onto the new one.
pub(super) fn warm_start(prev: &SceneGoals, actors: &[Actor], set: &PointSet, n: usize) -> Warm {
    let keep = prev.g0.len().min(n);
    if let Some(maps) = rigid_maps(prev, actors) {
        let move_all = |goals: &[[f64; 3]]| -> Vec<[f64; 3]> {
            goals
                .iter()
                .zip(&prev.part)
                .take(keep)
                .map(|(g, &p)| {
                    let actor = prev.set.parts.get(p as usize).map_or(0, |q| q.actor);
                    maps.get(actor).map_or(*g, |m| m.apply(*g))
                })
                .collect()
        };
        return Warm { goals: move_all(&prev.g0), rigid: true, view: prev.view.as_ref().map(|v| move_all(v)) };
    }
    let (lo0, hi0) = bbox(&prev.set.points);
    let (lo1, hi1) = bbox(&set.points);
    let goals = prev
        .g0
        .iter()
        .take(keep)
        .map(|g| {
            let mut out = [0.0; 3];
            for d in 0..3 {
                let w0 = hi0[d] - lo0[d];
                let w1 = hi1[d] - lo1[d];
                let c0 = (lo0[d] + hi0[d]) / 2.0;
                let c1 = (lo1[d] + hi1[d]) / 2.0;
                out[d] = if w0 > 1e-9 && w1 > 1e-9 { lo1[d] + (g[d] - lo0[d]) / w0 * w1 } else { c1 + (g[d] - c0) };
            }
            out
        })
        .collect();
    Warm { goals, rigid: false, view: None }
}
fn bbox(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    if !lo[0].is_finite() {
        return ([0.0; 3], [0.0; 3]);
    }
    (lo, hi)
}
