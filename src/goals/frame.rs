//! A frame's goals from its scene's: optimised for the viewpoints
//! (kept the separation apart) with their coverage costs, the same goals in
//! another frame's lights, and a morph frame's goals between two
//! keyframes'.

use super::area;
use super::kmeans::Stop;
use super::viewpoint::{self, ViewPlane};
use super::{
    Coverage, FrameGoals, MOVE_VIEW_ITERATIONS, Pair, SceneGoals, Settings, Start, ViewCost, closest_pair, sample,
};
use super::{LightSource, PartLights};
use crate::ir::{self, Actor, Rgb, Scene};

/// Colours and lights of goals lit as the parts `p.part` of `actors` (a
/// part's colour and light from [`sample::part_lights`]; a goal of no part
/// is white and lit; a dark frame is unlit).
pub(super) fn lights_of(actors: &[Actor], p: &PartLights) -> (Vec<Rgb>, Vec<bool>) {
    let parts = sample::part_lights(actors);
    p.part
        .iter()
        .map(|&k| {
            let part = parts.get(k as usize);
            (part.map_or(sample::DEFAULT_RGB, |q| q.0), !p.dark && part.is_none_or(|q| q.1))
        })
        .unzip()
}

/// A morph frame's colours and lights: goal i's colour `alpha` of the way
/// from goal i's of the earlier keyframe (lit as `a`, parts of `from`) to
/// goal i's of the later (`b`, parts of `to`), lit as the nearer end unless
/// the frame is dark; the goals only one keyframe has keep its colours,
/// unlit.
pub(super) fn morph_lights(
    from: &[Actor],
    a: &PartLights,
    to: &[Actor],
    b: &PartLights,
    alpha: f64,
    dark: bool,
) -> (Vec<Rgb>, Vec<bool>) {
    let (ca, la) = lights_of(from, a);
    let (cb, lb) = lights_of(to, b);
    let lerp = |p: &[f64; 3], q: &[f64; 3]| {
        [p[0] + (q[0] - p[0]) * alpha, p[1] + (q[1] - p[1]) * alpha, p[2] + (q[2] - p[2]) * alpha]
    };
    let common = ca.len().min(cb.len());
    let mut colours: Vec<Rgb> = ca.iter().zip(&cb).map(|(p, q)| Rgb(lerp(&p.0, &q.0))).collect();
    let mut lit: Vec<bool> = la.iter().zip(&lb).map(|(x, y)| !dark && if alpha < 0.5 { *x } else { *y }).collect();
    let longer = if ca.len() > common { &ca } else { &cb };
    colours.extend_from_slice(&longer[common..]);
    lit.extend(std::iter::repeat_n(false, longer.len() - common));
    (colours, lit)
}

/// A frame's colours and lights from where they come from (`source`) and
/// the frame's scene and darkness: what the pass computed them with, and
/// what [`super::recolour`] computes them with again. `None` when the
/// source does not fit the scene (a morph's source for a frame of actors,
/// or the other way round).
pub(super) fn frame_lights(source: &LightSource, scene: &Scene, dark: bool) -> Option<(Vec<Rgb>, Vec<bool>)> {
    match (source, scene) {
        (LightSource::Parts(p), Scene::Actors(actors)) => Some(lights_of(actors, p)),
        (LightSource::Morph { from: a, to: b }, Scene::Morph { from, to, alpha }) => {
            Some(morph_lights(from, a, to, b, *alpha, dark))
        }
        _ => None,
    }
}

/// How a scene's goals are lit in frame `f`: as their parts, in its
/// darkness.
fn parts_in(sg: &SceneGoals, f: &ir::Frame) -> PartLights {
    PartLights { part: sg.part.clone(), dark: f.dark }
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
    let parts = parts_in(sg, f);
    let (colours, lit) = lights_of(&sg.actors, &parts);
    FrameGoals {
        frame: f.index,
        time: f.time,
        colours,
        lit,
        source: LightSource::Parts(parts),
        start: sg.start,
        kmeans_iterations: 0,
        viewpoint_iterations: 0,
        ..prev.clone()
    }
}

/// A frame's goals from its scene's: optimised for the viewpoints,
/// with their coverage costs. `in_move` is a frame inside a move (between
/// two keyframes), whose viewpoint optimisation runs at most
/// [`MOVE_VIEW_ITERATIONS`] iterations. Also gives the primary point
/// viewpoint's assignment of the points (a hint for the next frame's).
pub(super) fn finish(
    f: &ir::Frame,
    sg: &SceneGoals,
    primary: Option<&ir::Viewpoint>,
    views: &[ir::Viewpoint],
    s: &Settings,
    in_move: bool,
) -> (FrameGoals, Option<Vec<u32>>) {
    let points = &sg.set.points;
    // Each viewpoint's view of the points, once (the primary's first).
    let planes: Vec<Option<ViewPlane>> = views.iter().map(|v| ViewPlane::of(points, v)).collect();
    let plane = primary.and(planes.first().copied().flatten());
    let mut positions = sg.g0.clone();
    let mut viewpoint_iterations = 0;
    let mut blend = None;
    let mut closest = None;
    let mut view_assign = None;
    let stop = if in_move {
        Stop { max_iterations: s.stop.max_iterations.min(MOVE_VIEW_ITERATIONS), ..s.stop }
    } else {
        s.stop
    };
    // What the primary view sees of the points: its optimisation and its
    // two costs share one projection (the same numbers as three).
    let primary_seen = std::cell::OnceCell::new();
    let seen_of = |pl: &ViewPlane| primary_seen.get_or_init(|| viewpoint::SeenPoints::of(points, pl));
    let optimised = match targets(points, views, &planes, s, in_move) {
        Target::None => None,
        // One point viewpoint: the paper's optimisation in its image.
        Target::Point(i, v, pl) => {
            // The first assignment starts from the last frame's view of
            // these points, or from the volumetric one.
            let hint = sg.view_assign.as_deref().map_or(sg.assign.as_slice(), Vec::as_slice);
            let own = viewpoint::SeenPoints::of;
            let seen = if i == 0 { seen_of(&pl) } else { &own(points, &pl) };
            let o = viewpoint::optimise_seen(
                seen,
                points,
                &sg.g0,
                sg.view_init.as_deref(),
                Some(hint),
                &pl,
                v.weight.unwrap_or(f64::INFINITY),
                stop,
                Some(s.progress),
            );
            viewpoint_iterations = o.clustering.iterations;
            if i == 0 {
                view_assign = Some(o.assign);
            }
            Some(o.goals)
        }
        // Seats (one area's, or several viewpoints'): their expected view,
        // each goal in its plane facing the axis.
        Target::Seats(seats, axis) => {
            let o =
                area::optimise_until(points, &sg.g0, sg.view_init.as_deref(), &seats, &axis, stop, Some(s.progress));
            viewpoint_iterations = o.iterations;
            Some(o.goals)
        }
    };
    if let Some(goals) = optimised {
        let (safe, lambda, pair) = keep_apart(&sg.g0, &goals, s.min_separation);
        positions = safe;
        blend = Some(lambda);
        closest = Some(pair);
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
            if let Some(a) = s.areas.get(i).and_then(Option::as_ref) {
                let (cost_2d, seats) = area_cost(points, &positions, a, v.fov, in_move, hint3);
                return Some(ViewCost { viewpoint: v.name.clone(), cost_2d, seats });
            }
            planes[i].map(|pl| ViewCost {
                viewpoint: v.name.clone(),
                cost_2d: if i == 0 {
                    viewpoint::cost_2d_seen(seen_of(&pl), &positions, &pl, hint)
                } else {
                    viewpoint::cost_2d_from(points, &positions, &pl, hint)
                },
                seats: None,
            })
        })
        .collect();
    let primary_area = s.areas.first().and_then(Option::as_ref);
    // Without a viewpoint optimisation the goals are the volumetric ones,
    // and so are their costs: computed once.
    let optimised = positions != sg.g0;
    let volumetric_3d = viewpoint::cost_3d_from(points, &sg.g0, hint3);
    let volumetric_2d = match (optimised, view_costs.first(), primary_area) {
        (false, Some(primary), _) => plane.as_ref().map(|_| primary.cost_2d),
        (true, _, Some(a)) => primary.map(|v| area_cost(points, &sg.g0, a, v.fov, in_move, hint3).0),
        _ => plane.as_ref().map(|pl| viewpoint::cost_2d_seen(seen_of(pl), &sg.g0, pl, hint3)),
    };
    let coverage = Coverage {
        cost_3d: Some(if optimised { viewpoint::cost_3d_from(points, &positions, hint3) } else { volumetric_3d }),
        cost_2d: view_costs.first().map(|v| v.cost_2d),
        cost_3d_volumetric: Some(volumetric_3d),
        cost_2d_volumetric: volumetric_2d,
        views: view_costs,
    };
    let parts = parts_in(sg, f);
    let (colours, lit) = lights_of(&sg.actors, &parts);
    let fg = FrameGoals {
        frame: f.index,
        time: f.time,
        positions,
        colours,
        lit,
        source: LightSource::Parts(parts),
        points: points.len(),
        start: sg.start,
        kmeans_iterations: sg.iterations,
        viewpoint_iterations,
        viewpoint_blend: blend,
        min_spacing: closest.map(|(d, _, _)| d),
        closest: closest.map(|(_, i, _)| i),
        coverage,
    };
    (fg, view_assign)
}

/// What a frame's goals are optimised for.
enum Target<'v> {
    /// Nothing: no viewpoint with a finite weight sees the frame.
    None,
    /// One point viewpoint (its index and plane).
    Point(usize, &'v ir::Viewpoint, ViewPlane),
    /// Seats: one area's, or those of several viewpoints, each weighing
    /// its viewpoint's share of the audience shared among its seats; and
    /// the axis the goals move across.
    Seats(Vec<area::Seat>, ViewPlane),
}

/// The viewpoints the goals are optimised for: every one with a finite
/// weight ĉ that has a view of the points, each weighing its share
/// (`share`, 1 unless written) over the shares of those, an area's shared
/// among its optimisation seats by theirs (`planes`: each viewpoint's
/// view of the points).
fn targets<'v>(
    points: &[[f64; 3]],
    views: &'v [ir::Viewpoint],
    planes: &[Option<ViewPlane>],
    s: &Settings,
    in_move: bool,
) -> Target<'v> {
    let chosen: Vec<(usize, &ir::Viewpoint, ViewPlane)> = views
        .iter()
        .zip(planes)
        .enumerate()
        .filter(|(_, (v, _))| v.optimised())
        .filter_map(|(i, (v, pl))| pl.map(|pl| (i, v, pl)))
        .collect();
    let seats_of = |i: usize, v: &ir::Viewpoint, share: f64| -> Vec<area::Seat> {
        let c_hat = v.weight.unwrap_or(f64::INFINITY);
        let eyes: Vec<([f64; 3], f64)> = match s.areas.get(i).and_then(Option::as_ref) {
            Some(a) => a.optimised(in_move).iter().map(|(e, w)| (*e, w * share)).collect(),
            None => vec![(v.position, share)],
        };
        area::seats_of(points, &eyes, v.fov, c_hat)
    };
    match chosen.as_slice() {
        [] => Target::None,
        [(i, v, pl)] if s.areas.get(*i).is_none_or(Option::is_none) => Target::Point(*i, v, *pl),
        [(i, v, pl)] => Target::Seats(seats_of(*i, v, 1.0), *pl),
        many => {
            let total: f64 = many.iter().map(|(_, v, _)| v.share()).sum();
            let seats: Vec<area::Seat> = many.iter().flat_map(|(i, v, _)| seats_of(*i, v, v.share() / total)).collect();
            let fov = many.iter().map(|(_, v, _)| v.fov).fold(0.0, f64::max);
            match area::common_axis(points, &seats, fov) {
                Some(axis) => Target::Seats(seats, axis),
                None => Target::None,
            }
        }
    }
}

/// An area's 2-D cost of `goals`: at a keyframe or a hold, the mean over
/// every seat with the seats' figures; in a move's frame (seen for one
/// frame period, and as many as the move has), the weighted mean over the
/// move's optimisation seats, without figures. Each point's nearest-goal
/// search starts at `hint` (the volumetric assignment).
fn area_cost(
    points: &[[f64; 3]],
    goals: &[[f64; 3]],
    a: &super::AreaSeats,
    fov: f64,
    in_move: bool,
    hint: Option<&[u32]>,
) -> (f64, Option<area::SeatCosts>) {
    if in_move {
        let seats = a.optimised(true);
        let eyes: Vec<[f64; 3]> = seats.iter().map(|c| c.0).collect();
        let costs = area::seat_costs_from(points, goals, &eyes, fov, hint);
        return (costs.iter().zip(seats).map(|(c, s)| c * s.1).sum(), None);
    }
    let seats = area::SeatCosts::of(&area::seat_costs_from(points, goals, &a.all, fov, hint));
    (seats.map_or(0.0, |c| c.mean), seats)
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
/// The colours and lights are the frame's own ([`frame_lights`]: the parts
/// of the morph's two scenes as `a` and `b` were lit).
pub(super) fn morph(f: &ir::Frame, a: &FrameGoals, b: &FrameGoals, alpha: f64) -> FrameGoals {
    let lerp = |p: &[f64; 3], q: &[f64; 3]| {
        [p[0] + (q[0] - p[0]) * alpha, p[1] + (q[1] - p[1]) * alpha, p[2] + (q[2] - p[2]) * alpha]
    };
    let common = a.positions.len().min(b.positions.len());
    let mut positions: Vec<[f64; 3]> = a.positions.iter().zip(&b.positions).map(|(p, q)| lerp(p, q)).collect();
    let longer = if a.positions.len() > common { a } else { b };
    positions.extend_from_slice(&longer.positions[common..]);
    let source = LightSource::Morph { from: a.source.parts(), to: b.source.parts() };
    let (colours, lit) = frame_lights(&source, &f.scene, f.dark).unwrap_or_default();
    FrameGoals {
        frame: f.index,
        time: f.time,
        positions,
        colours,
        lit,
        source,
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
