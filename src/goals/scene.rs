//! A scene's goals: its shapes sampled and clustered by k-means (seeded,
//! or warm-started from the previous scene's goals), the same goals again
//! for the same shapes or an earlier keyframe's points, and the matchings
//! that keep goal i the same vehicle's from one scene to the next.

use std::sync::Arc;

use super::kmeans::{self, Update, kmeans_pp, lloyd_until};
use super::moved::{moved_scene, warm_start};
use super::sample::{self, FileCache, PointSet};
use super::{FrameGoals, GoalError, SceneGoals, Settings, Start, what};
use crate::ir::{Actor, Shape};
use crate::rng::Rng;

/// Samples a scene and runs k-means, warm-started from `prev`; a scene
/// that samples the same points as an earlier keyframe of `known` takes
/// that keyframe's goals.
pub(super) fn scene_goals(
    actors: &[Actor],
    n: usize,
    prev: Option<&SceneGoals>,
    known: &[Option<(SceneGoals, FrameGoals)>],
    s: &Settings,
    files: &mut FileCache,
) -> Result<SceneGoals, Box<GoalError>> {
    if let Some(p) = prev {
        // The same shapes (whatever their colours): the same goals. The
        // scene keeps this frame's actors, whose colours its lights read.
        if crate::ir::same_actors_but_colours(&p.actors, actors) && p.g0.len() == n {
            return Ok(SceneGoals {
                actors: actors.to_vec(),
                start: Start::Same,
                iterations: 0,
                view_init: None,
                view: None,
                repeats: None,
                ..p.clone()
            });
        }
        if let Some(moved) = moved_scene(p, actors, n) {
            return Ok(moved);
        }
    }
    let clock = std::time::Instant::now();
    let sampled = sample::sample(actors, s.target * n, s.pitch, files);
    s.sample_seconds.set(s.sample_seconds.get() + clock.elapsed().as_secs_f64());
    let set = sampled.map(Arc::new).map_err(|e| match e {
        sample::SampleError::File { path, reason, actor } => {
            Box::new(GoalError::File { path, reason, span: actors.get(actor).map(|a| a.span).unwrap_or_default() })
        }
    })?;
    let distinct = distinct_points(&set.points, n);
    if distinct < n {
        let first = actors.first();
        return Err(Box::new(GoalError::TooFewPoints {
            what: first.map_or_else(|| "the frame".into(), what),
            points: distinct,
            vehicles: n,
            span: first.map(|a| a.span).unwrap_or_default(),
            help: Some(if distinct <= 1 {
                format!(
                    "a point is drawn by one vehicle: draw it `using 1`, or draw a shape that {n} vehicles can fill"
                )
            } else {
                format!(
                    "draw it with at most {distinct} vehicles (`using {distinct}`), or give it length, area or volume"
                )
            }),
        }));
    }
    // The same points as an earlier keyframe (its shapes again, perhaps in
    // other colours): the same k-means problem, so that keyframe's goals,
    // and the same picture. Each goal's part comes from this scene's points.
    let earlier = known.iter().enumerate().find_map(|(k, e)| {
        e.as_ref().filter(|(g, _)| g.g0.len() == n && g.set.points == set.points).map(|(g, _)| (k, g))
    });
    if let Some((k, g)) = earlier {
        let part = majority(&set, &g.assign, n);
        return Ok(SceneGoals {
            actors: actors.to_vec(),
            set,
            g0: g.g0.clone(),
            part,
            assign: g.assign.clone(),
            iterations: 0,
            start: Start::Repeat,
            view_init: None,
            view: None,
            view_assign: None,
            repeats: Some(k),
        });
    }
    let mut rng = Rng::new(s.seed, 0x6b6d_6561_6e73);
    let (init, start, view_init) = match prev {
        Some(p) => {
            let w = warm_start(p, actors, &set, n);
            let mut init = w.goals;
            if init.len() < n {
                // More vehicles than before: the new ones are seeded
                // where the others leave room (k-means++ from them).
                init = kmeans::kmeans_pp_from(&set.points, init, n, &mut rng);
            }
            let start = if w.rigid { Start::Moved } else { Start::Previous };
            (init, start, w.view.filter(|v| v.len() == n))
        }
        None => (kmeans_pp(&set.points, n, &mut rng), Start::Seeded, None),
    };
    let mut c = lloyd_until(&set.points, init, Update::Mean, s.stop, Some(s.progress));
    let mut start = start;
    let restructured = prev.is_some_and(|p| !same_structure(&p.actors, actors));
    if start == Start::Previous && restructured {
        // Other shapes, not the same ones with other parameters: the
        // previous goals may be a poor start (a ball's goals for a flat
        // logo). Seed afresh too, keep the better, and order a fresh result
        // like the previous goals so that goal i stays the same vehicle's as
        // far as it can.
        let fresh =
            lloyd_until(&set.points, kmeans_pp(&set.points, n, &mut rng), Update::Mean, s.stop, Some(s.progress));
        if fresh.inertia < c.inertia * 0.98 {
            if let Some(p) = prev {
                let order = follow(&p.g0, &fresh.centres);
                c = reorder(fresh, &order);
            } else {
                c = fresh;
            }
            start = Start::Seeded;
        }
    }
    let part = majority(&set, &c.assign, n);
    Ok(SceneGoals {
        actors: actors.to_vec(),
        set,
        g0: c.centres,
        part,
        assign: Arc::new(c.assign),
        iterations: c.iterations,
        start,
        view_init,
        view: None,
        view_assign: None,
        repeats: None,
    })
}

/// Whether two scenes show the same shapes up to their numbers (a stride,
/// a radius, a placement): the same actors, the same tree of primitives and
/// transforms, the same text and files.
fn same_structure(a: &[Actor], b: &[Actor]) -> bool {
    fn shape(x: &Shape, y: &Shape) -> bool {
        if std::mem::discriminant(x) != std::mem::discriminant(y) {
            return false;
        }
        match (x, y) {
            (Shape::Union(p), Shape::Union(q)) => p.len() == q.len() && p.iter().zip(q).all(|(p, q)| shape(p, q)),
            (Shape::Translate { shape: p, .. }, Shape::Translate { shape: q, .. })
            | (Shape::Rotate { shape: p, .. }, Shape::Rotate { shape: q, .. })
            | (Shape::Scale { shape: p, .. }, Shape::Scale { shape: q, .. })
            | (Shape::Colour { shape: p, .. }, Shape::Colour { shape: q, .. })
            | (Shape::Dark(p), Shape::Dark(q)) => shape(p, q),
            (Shape::Text { text: p, .. }, Shape::Text { text: q, .. }) => p == q,
            (Shape::Svg { path: p, .. }, Shape::Svg { path: q, .. })
            | (Shape::Mesh { path: p, .. }, Shape::Mesh { path: q, .. }) => p == q,
            (Shape::Polygon { points: p }, Shape::Polygon { points: q }) => p.len() == q.len(),
            _ => true,
        }
    }
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.name == y.name && shape(&x.shape, &y.shape))
}

/// An order of `new` following `old`: goal i of the result is the goal of
/// `new` that goal i of `old` moves to in the assignment of least total
/// squared distance (exact, [`crate::assign::lsap`]). Where `new` has more
/// goals, the unmatched ones follow in index order; where fewer, the new
/// goals keep the order of the old goals they are matched to.
pub(super) fn follow(old: &[[f64; 3]], new: &[[f64; 3]]) -> Vec<usize> {
    use crate::lsap;
    let identity = || (0..new.len()).collect::<Vec<usize>>();
    if old.len() == new.len() {
        // A formation change of as many goals: the exact solver, on
        // candidate pairs from duals estimated on a coarse problem when
        // it is large ([`crate::lsap::LARGE`] goals or more), else dense.
        let Some((m, _)) = lsap::solve_large(old, new) else { return identity() };
        return m.goal;
    }
    if old.len() <= new.len() {
        let Some(m) = lsap::solve_with(old, new, &[]) else { return identity() };
        let mut used = vec![false; new.len()];
        let mut order = m.goal.clone();
        for &j in &order {
            used[j] = true;
        }
        order.extend((0..new.len()).filter(|&j| !used[j]));
        order
    } else {
        let Some(m) = lsap::solve_with(new, old, &[]) else { return identity() };
        let mut order = identity();
        order.sort_by_key(|&j| m.goal[j]);
        order
    }
}

/// Renumbers a scene's goals and its frame's: new goal i is old `order[i]`
/// (a permutation).
pub(super) fn permute(sg: &mut SceneGoals, fg: &mut FrameGoals, order: &[usize]) {
    fn apply<T: Clone>(v: &mut Vec<T>, order: &[usize]) {
        if v.len() == order.len() {
            *v = order.iter().map(|&j| v[j].clone()).collect();
        }
    }
    apply(&mut sg.g0, order);
    apply(&mut sg.part, order);
    if order.len() == sg.g0.len() {
        let mut rank = vec![u32::MAX; order.len()];
        for (i, &j) in order.iter().enumerate() {
            #[allow(clippy::cast_possible_truncation)]
            {
                rank[j] = i as u32;
            }
        }
        sg.assign = Arc::new(sg.assign.iter().map(|&a| rank.get(a as usize).copied().unwrap_or(a)).collect());
    }
    if let Some(v) = sg.view.as_mut() {
        apply(v, order);
    }
    if let Some(v) = sg.view_init.as_mut() {
        apply(v, order);
    }
    apply(&mut fg.positions, order);
    apply(&mut fg.colours, order);
    apply(&mut fg.lit, order);
    if let super::LightSource::Parts(p) = &mut fg.source {
        apply(&mut p.part, order);
    }
}

/// The clustering with its centres renumbered: new centre i is old
/// `order[i]`.
fn reorder(c: kmeans::Clustering<3>, order: &[usize]) -> kmeans::Clustering<3> {
    let mut rank = vec![0u32; order.len()];
    for (i, &j) in order.iter().enumerate() {
        #[allow(clippy::cast_possible_truncation)]
        {
            rank[j] = i as u32;
        }
    }
    kmeans::Clustering {
        centres: order.iter().map(|&j| c.centres[j]).collect(),
        assign: c.assign.iter().map(|&a| rank[a as usize]).collect(),
        ..c
    }
}

/// Distinct points, counted up to `enough`.
fn distinct_points(points: &[[f64; 3]], enough: usize) -> usize {
    let mut seen = std::collections::BTreeSet::new();
    for p in points {
        seen.insert(p.map(|c| (c + 0.0).to_bits()));
        if seen.len() >= enough {
            break;
        }
    }
    seen.len()
}

/// Each goal's part: the part most of its cluster's points belong to (ties
/// to the lower part index).
fn majority(set: &PointSet, assign: &[u32], n: usize) -> Vec<u32> {
    let parts = set.parts.len().max(1);
    let mut counts = vec![0u32; n * parts];
    for (&a, &p) in assign.iter().zip(&set.part) {
        counts[a as usize * parts + p as usize] += 1;
    }
    (0..n)
        .map(|g| {
            let row = &counts[g * parts..(g + 1) * parts];
            let mut best = 0usize;
            for (i, &c) in row.iter().enumerate() {
                if c > row[best] {
                    best = i;
                }
            }
            #[allow(clippy::cast_possible_truncation)]
            let b = best as u32;
            b
        })
        .collect()
}
