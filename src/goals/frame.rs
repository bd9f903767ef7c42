//! A frame's goals from its scene's: optimised for the primary viewpoint
//! (kept the separation apart) with their coverage costs, the same goals in
//! another frame's lights, and a morph frame's goals between two
//! keyframes'.

use super::kmeans::Stop;
use super::viewpoint::{self, ViewPlane};
use super::{
    Coverage, FrameGoals, MOVE_VIEW_ITERATIONS, Pair, SceneGoals, Settings, Start, ViewCost, closest_pair, sample,
};
use crate::ir::{self, Rgb};

/// Colours and lights of goals from their parts (a dark frame is unlit).
fn lights(sg: &SceneGoals, dark: bool) -> (Vec<Rgb>, Vec<bool>) {
    sg.part
        .iter()
        .map(|&p| {
            let part = sg.set.parts.get(p as usize);
            (part.map_or(sample::DEFAULT_RGB, |q| q.rgb), !dark && part.is_none_or(|q| q.lit))
        })
        .unzip()
}

/// The frame goals of a scene that repeats an earlier keyframe of `known`
/// (its goals, in this frame's lights); `None` for any other scene.
pub(super) fn repeated(
    sg: &SceneGoals,
    f: &ir::Frame,
    known: &[Option<(SceneGoals, FrameGoals)>],
) -> Option<FrameGoals> {
    sg.repeats.and_then(|k| known.get(k)?.as_ref()).map(|(_, kg)| relabel(kg, f, sg))
}

/// The goals of `prev` — the previous frame's for a frame that shows the
/// same shapes, an earlier keyframe's for one that repeats its points —
/// in this frame's colours and lights.
pub(super) fn relabel(prev: &FrameGoals, f: &ir::Frame, sg: &SceneGoals) -> FrameGoals {
    let (colours, lit) = lights(sg, f.dark);
    FrameGoals {
        frame: f.index,
        time: f.time,
        colours,
        lit,
        start: sg.start,
        kmeans_iterations: 0,
        viewpoint_iterations: 0,
        ..prev.clone()
    }
}

/// A frame's goals from its scene's: optimised for the primary viewpoint,
/// with their coverage costs. `in_move` is a frame inside a move (between
/// two keyframes), whose viewpoint optimisation runs at most
/// [`MOVE_VIEW_ITERATIONS`] iterations.
pub(super) fn finish(
    f: &ir::Frame,
    sg: &SceneGoals,
    primary: Option<&ir::Viewpoint>,
    views: &[ir::Viewpoint],
    s: &Settings,
    in_move: bool,
) -> FrameGoals {
    let points = &sg.set.points;
    let plane = primary.and_then(|v| ViewPlane::of(points, v));
    let mut positions = sg.g0.clone();
    let mut viewpoint_iterations = 0;
    let mut blend = None;
    let mut closest = None;
    let mut view_assign = None;
    if let (Some(v), Some(plane)) = (primary, plane.as_ref()) {
        if let Some(c_hat) = v.weight {
            let stop = if in_move {
                Stop { max_iterations: s.stop.max_iterations.min(MOVE_VIEW_ITERATIONS), ..s.stop }
            } else {
                s.stop
            };
            let o = viewpoint::optimise_until(
                points,
                &sg.g0,
                sg.view_init.as_deref(),
                plane,
                c_hat,
                stop,
                Some(s.progress),
            );
            viewpoint_iterations = o.clustering.iterations;
            view_assign = Some(o.assign);
            let (safe, lambda, pair) = keep_apart(&sg.g0, &o.goals, s.min_separation);
            positions = safe;
            blend = Some(lambda);
            closest = Some(pair);
        }
    }
    let closest = closest.unwrap_or_else(|| closest_pair(&positions));
    // The costs' nearest-goal searches start from the assignments known:
    // the volumetric one, and the primary viewpoint's in its plane.
    let hint3 = Some(sg.assign.as_slice());
    let view_costs: Vec<ViewCost> = views
        .iter()
        .enumerate()
        .filter_map(|(i, v)| {
            let hint = if i == 0 { view_assign.as_deref().or(hint3) } else { hint3 };
            ViewPlane::of(points, v).map(|pl| ViewCost {
                viewpoint: v.name.clone(),
                cost_2d: viewpoint::cost_2d_from(points, &positions, &pl, hint),
            })
        })
        .collect();
    // Without a viewpoint optimisation the goals are the volumetric ones,
    // and so are their costs: computed once.
    let optimised = positions != sg.g0;
    let volumetric_3d = viewpoint::cost_3d_from(points, &sg.g0, hint3);
    let volumetric_2d = match (optimised, view_costs.first()) {
        (false, Some(primary)) => plane.as_ref().map(|_| primary.cost_2d),
        _ => plane.as_ref().map(|pl| viewpoint::cost_2d_from(points, &sg.g0, pl, hint3)),
    };
    let coverage = Coverage {
        cost_3d: Some(if optimised { viewpoint::cost_3d_from(points, &positions, hint3) } else { volumetric_3d }),
        cost_2d: view_costs.first().map(|v| v.cost_2d),
        cost_3d_volumetric: Some(volumetric_3d),
        cost_2d_volumetric: volumetric_2d,
        views: view_costs,
    };
    let (colours, lit) = lights(sg, f.dark);
    FrameGoals {
        frame: f.index,
        time: f.time,
        positions,
        colours,
        lit,
        points: points.len(),
        start: sg.start,
        kmeans_iterations: sg.iterations,
        viewpoint_iterations,
        viewpoint_blend: blend,
        min_spacing: closest.map(|(d, _, _)| d),
        closest: closest.map(|(_, i, _)| i),
        coverage,
    }
}

/// The viewpoint's goals, pulled back toward the volumetric goals as far as
/// needed to keep them the fleet's separation apart: `g0 + λ·(opt − g0)`
/// with the largest λ in [0, 1] (to 1/256) that does. Moving goals in the
/// image plane and back to their depth can bring two goals closer in 3-D
/// than the volumetric coverage had them; a show must not fly them so.
/// When G0 itself is too dense, λ = 1 (the check reports the shape).
fn keep_apart(g0: &[[f64; 3]], opt: &[[f64; 3]], min_sep: f64) -> (Vec<[f64; 3]>, f64, Option<Pair>) {
    let at = |l: f64| -> Vec<[f64; 3]> {
        g0.iter()
            .zip(opt)
            .map(|(a, b)| [a[0] + l * (b[0] - a[0]), a[1] + l * (b[1] - a[1]), a[2] + l * (b[2] - a[2])])
            .collect()
    };
    let apart = |pair: &Option<Pair>| pair.is_none_or(|(d, _, _)| d >= min_sep);
    let full = closest_pair(opt);
    if apart(&full) {
        return (opt.to_vec(), 1.0, full);
    }
    let start = closest_pair(g0);
    if !apart(&start) {
        return (opt.to_vec(), 1.0, full);
    }
    // Bisection on λ; `best` is the last blend found apart, with its pair.
    let (mut lo, mut hi) = (0.0, 1.0);
    let mut best = (g0.to_vec(), start);
    for _ in 0..8 {
        let mid = f64::midpoint(lo, hi);
        let g = at(mid);
        let pair = closest_pair(&g);
        if apart(&pair) {
            lo = mid;
            best = (g, pair);
        } else {
            hi = mid;
        }
    }
    (best.0, lo, best.1)
}

/// A morph frame: each goal between its place in the earlier keyframe and
/// its place in the later one (the later goals were warm-started from the
/// earlier, so goal i of one becomes goal i of the other). Where the two
/// keyframes use different numbers of vehicles, the goals only one of them
/// has stay where that keyframe has them, unlit: those vehicles are spare
/// in the other keyframe, and the assignment pass takes them to their place.
pub(super) fn morph(f: &ir::Frame, a: &FrameGoals, b: &FrameGoals, alpha: f64) -> FrameGoals {
    let lerp = |p: &[f64; 3], q: &[f64; 3]| {
        [p[0] + (q[0] - p[0]) * alpha, p[1] + (q[1] - p[1]) * alpha, p[2] + (q[2] - p[2]) * alpha]
    };
    let common = a.positions.len().min(b.positions.len());
    let mut positions: Vec<[f64; 3]> = a.positions.iter().zip(&b.positions).map(|(p, q)| lerp(p, q)).collect();
    let mut colours: Vec<Rgb> = a.colours.iter().zip(&b.colours).map(|(p, q)| Rgb(lerp(&p.0, &q.0))).collect();
    let mut lit: Vec<bool> =
        a.lit.iter().zip(&b.lit).map(|(x, y)| !f.dark && if alpha < 0.5 { *x } else { *y }).collect();
    let longer = if a.positions.len() > common { a } else { b };
    positions.extend_from_slice(&longer.positions[common..]);
    colours.extend_from_slice(&longer.colours[common..]);
    lit.extend(std::iter::repeat_n(false, longer.positions.len() - common));
    FrameGoals {
        frame: f.index,
        time: f.time,
        positions,
        colours,
        lit,
        points: 0,
        start: Start::Morph,
        kmeans_iterations: 0,
        viewpoint_iterations: 0,
        viewpoint_blend: None,
        min_spacing: None,
        closest: None,
        coverage: Coverage {
            cost_3d: None,
            cost_2d: None,
            cost_3d_volumetric: None,
            cost_2d_volumetric: None,
            views: vec![],
        },
    }
}
