//! The search for the scale that fits a shape too small: the show with
//! the suggested `scale` edit, lowered as far as the IR tells (the hold
//! scaled, a move blended or morphed), and the goals pass rerun on it.

use super::fit::{FitQuery, trial_show};
use super::{GoalError, run_pass};
use crate::ir::{self, Actor, Rgb, Scene, Shape};
use crate::source::Span;

/// `shape` with `scale k` written before its last top-level `at` (what the
/// suggested edit does): the outermost translation's shape scaled about
/// its own origin; `None` when it has no translation.
fn scaled_before_at(shape: &Shape, k: f64) -> Option<Shape> {
    Some(match shape {
        Shape::Translate { offset, shape } => Shape::Translate {
            offset: *offset,
            shape: Box::new(Shape::Scale { factors: [k; 3], shape: shape.clone() }),
        },
        Shape::Rotate { angles, shape } => {
            Shape::Rotate { angles: *angles, shape: Box::new(scaled_before_at(shape, k)?) }
        }
        Shape::Scale { factors, shape } => {
            Shape::Scale { factors: *factors, shape: Box::new(scaled_before_at(shape, k)?) }
        }
        Shape::Colour { rgb, shape } => Shape::Colour { rgb: *rgb, shape: Box::new(scaled_before_at(shape, k)?) },
        Shape::Dark(shape) => Shape::Dark(Box::new(scaled_before_at(shape, k)?)),
        _ => return None,
    })
}

/// The most probes of the search for a scale that fits: from the factor
/// that brings the closest goals to the separation, 3 % more each time
/// (six probes reach 1.19 × the first).
pub(super) const MAX_SCALE_PROBES: usize = 6;

/// The scale the suggested edit writes, checked by the goals pass on the
/// same settings and seed: the keyframe's frames, its hold and the move out
/// of it, as the show with the edit lowers them ([`scaled_scene`]), the
/// first factor of at most [`MAX_SCALE_PROBES`] whose goals keep the
/// separation at this placement and bring no other placement of those
/// frames too close (`flagged`: the placements the pass found too small as
/// written, which their own searches fix). A sampled shape is not exactly
/// its scaled copy, and the goals start from the previous keyframe's and
/// follow the viewpoint: the first factor can fall a centimetre short.
/// `None`: not checked (no keyframe, beyond the budget, a move whose
/// lowering the IR cannot tell, or no probe passed).
pub(super) fn scale_that_fits(
    show: &ir::Show,
    progress: &crate::progress::Progress,
    q: &FitQuery,
    first: f64,
    flagged: &[Span],
) -> Option<f64> {
    let (k, mut trial) = trial_show(show, q.span)?;
    let original: Vec<ir::Frame> = trial.timeline.frames.clone();
    let mut factor = first;
    for _ in 0..MAX_SCALE_PROBES {
        for (f, o) in trial.timeline.frames.iter_mut().zip(&original) {
            if f.keyframe == k {
                f.scene = scaled_scene(o, &show.timeline.keyframes, q.span, factor)?;
            }
        }
        let (o, _) = run_pass(&trial, progress, &mut |_, _| {}, None, None);
        let clear = !o.errors.iter().any(|e| match e {
            GoalError::TooSmall { span: s, .. } | GoalError::TooFewPoints { span: s, .. } => {
                *s == q.span || !flagged.contains(s)
            }
            GoalError::File { .. } => true,
            GoalError::OutOfView { .. } => false,
        });
        if clear {
            return Some(factor);
        }
        factor = (factor * 103.0 - 1e-9).ceil() / 100.0;
    }
    None
}

/// The scene of frame `f` (of the keyframe holding the placement `span`:
/// its hold or its move out) in the show with `scale factor` written before
/// the placement's last `at`, as lowering makes it. The hold shows the
/// scaled shape. A move blends each shape with its namesake in the next
/// keyframe where their structures match (`lower::interp::lerp_shape`),
/// else it is a morph between the two keyframes: the scale written on one
/// side turns a blended move into a morph, and can turn a morph into a
/// blend (the next keyframe's shape scaled there too). `None` when the IR
/// cannot tell which lowering gives (two different primitives, which
/// lowering may blend by their parameters) or the shape has no `at`.
fn scaled_scene(f: &ir::Frame, kfs: &[ir::Keyframe], span: Span, factor: f64) -> Option<Scene> {
    let scaled = |actors: &[Actor]| -> Option<Vec<Actor>> {
        actors
            .iter()
            .map(|a| {
                if a.span == span {
                    Some(Actor { shape: scaled_before_at(&a.shape, factor)?, ..a.clone() })
                } else {
                    Some(a.clone())
                }
            })
            .collect()
    };
    let Some(b) = f.toward else {
        return match &f.scene {
            Scene::Actors(actors) => Some(Scene::Actors(scaled(actors)?)),
            Scene::Morph { .. } => None,
        };
    };
    let (kf, next) = (kfs.get(f.keyframe)?, kfs.get(b)?);
    let alpha = kf.move_alpha(next, f.time);
    let from = scaled(&kf.actors)?;
    let morph = Scene::Morph { from: from.clone(), to: next.actors.clone(), alpha };
    let namesake = |a: &Actor| next.actors.iter().find(|b| b.name == a.name);
    if from.len() != next.actors.len() || from.iter().any(|a| namesake(a).is_none()) {
        return Some(morph);
    }
    let mut actors = Vec::with_capacity(from.len());
    let mut unknown = false;
    for a in &from {
        let original = match &f.scene {
            Scene::Actors(o) if a.span != span => o.iter().find(|x| x.span == a.span),
            _ => None,
        };
        if let Some(o) = original {
            // Not edited, and blended as written: the same blend.
            actors.push(o.clone());
            continue;
        }
        match blend_ir(&a.shape, &namesake(a)?.shape, alpha) {
            Blend::Shape(shape) => actors.push(Actor { shape, ..a.clone() }),
            Blend::Morph => return Some(morph),
            Blend::Unknown => unknown = true,
        }
    }
    (!unknown).then_some(Scene::Actors(actors))
}

/// What lowering makes of two keyframes' shapes at a point of the move
/// between them, as far as their IR tells.
enum Blend {
    /// They blend into this shape.
    Shape(Shape),
    /// Their structures differ: the move is a morph.
    Morph,
    /// Two different primitives (or files): lowering may blend their
    /// parameters or not.
    Unknown,
}

/// [`Blend`] of `a` and `b` at `t`, wrapper by wrapper as
/// `lower::interp::lerp_shape` blends them (a shape of the show's own
/// `shape` definitions is taken as its body).
fn blend_ir(a: &Shape, b: &Shape, t: f64) -> Blend {
    use crate::lower::interp::lerp3;
    if a == b {
        return Blend::Shape(a.clone());
    }
    let inner = |x: &Shape, y: &Shape, wrap: &dyn Fn(Box<Shape>) -> Shape| match blend_ir(x, y, t) {
        Blend::Shape(s) => Blend::Shape(wrap(Box::new(s))),
        other => other,
    };
    match (a, b) {
        (Shape::Translate { offset: o, shape: x }, Shape::Translate { offset: p, shape: y }) => {
            inner(x, y, &|s| Shape::Translate { offset: lerp3(*o, *p, t), shape: s })
        }
        (Shape::Rotate { angles: o, shape: x }, Shape::Rotate { angles: p, shape: y }) => {
            inner(x, y, &|s| Shape::Rotate { angles: lerp3(*o, *p, t), shape: s })
        }
        (Shape::Scale { factors: o, shape: x }, Shape::Scale { factors: p, shape: y }) => {
            inner(x, y, &|s| Shape::Scale { factors: lerp3(*o, *p, t), shape: s })
        }
        (Shape::Colour { rgb: o, shape: x }, Shape::Colour { rgb: p, shape: y }) => {
            inner(x, y, &|s| Shape::Colour { rgb: Rgb(lerp3(o.0, p.0, t)), shape: s })
        }
        (Shape::Dark(x), Shape::Dark(y)) => inner(x, y, &Shape::Dark),
        (Shape::Union(x), Shape::Union(y)) if x.len() == y.len() => {
            let mut parts = Vec::with_capacity(x.len());
            let mut unknown = false;
            for (p, q) in x.iter().zip(y) {
                match blend_ir(p, q, t) {
                    Blend::Shape(s) => parts.push(s),
                    Blend::Morph => return Blend::Morph,
                    Blend::Unknown => unknown = true,
                }
            }
            if unknown { Blend::Unknown } else { Blend::Shape(Shape::Union(parts)) }
        }
        (x, y) if is_wrapper(x) || is_wrapper(y) => Blend::Morph,
        _ => Blend::Unknown,
    }
}

/// Whether `s` is a transform, a colour, darkness or a union (what
/// lowering blends part by part), not a primitive or a file.
fn is_wrapper(s: &Shape) -> bool {
    matches!(
        s,
        Shape::Translate { .. }
            | Shape::Rotate { .. }
            | Shape::Scale { .. }
            | Shape::Colour { .. }
            | Shape::Dark(_)
            | Shape::Union(_)
    )
}
