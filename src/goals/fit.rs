//! A shape too small for its vehicles: the diagnostic, its help and
//! suggested edits, and the search (the goals pass rerun on a trial show)
//! for how many vehicles fit.

use super::{FrameGoals, GoalError, SceneGoals, Settings, closest_pair, push_once, run_pass, what};
use crate::ir;
use crate::source::Span;

/// Flags a frame whose emitted goals come closer than the fleet's minimum
/// separation; the first time a placement is flagged, `queries` gets what
/// the search for the count that fits needs.
pub(super) fn check_fits(
    sg: &SceneGoals,
    fg: &FrameGoals,
    f: &ir::Frame,
    primary: Option<&ir::Viewpoint>,
    s: &Settings,
    errors: &mut Vec<GoalError>,
    queries: &mut Vec<FitQuery>,
) {
    let min_sep = s.min_separation;
    let (Some(d), Some(i)) = (fg.min_spacing, fg.closest) else { return };
    // A little slack for rounding.
    if d >= min_sep * 0.999 {
        return;
    }
    let n = fg.positions.len();
    let part = sg.part.get(i).and_then(|&p| sg.set.parts.get(p as usize));
    let actor = part.and_then(|p| sg.actors.get(p.actor)).or(sg.actors.first());
    let dim = part.map_or(3, |p| p.dim.max(1));
    let volumetric_ok = closest_pair(&sg.g0).is_some_and(|(d0, _, _)| d0 >= min_sep * 0.999);
    let k = min_sep / d.max(1e-12);
    #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let estimate = ((n as f64) / k.powi(i32::from(dim))).floor().clamp(1.0, n.saturating_sub(1).max(1) as f64) as usize;
    let weight = if volumetric_ok {
        primary.and_then(|v| v.weight).map(|w| {
            format!(
                "; the volumetric goals are far enough apart, so a larger viewpoint weight (now {}) also helps",
                fmt(w)
            )
        })
    } else {
        None
    };
    let q = FitQuery {
        span: actor.map(|a| a.span).unwrap_or_default(),
        estimate,
        // Rounded up: a factor rounded to the nearest could fall short.
        scale: (d > 0.0).then(|| (k * 100.0 - 1e-9).ceil() / 100.0),
        weight: weight.unwrap_or_default(),
        checked: None,
    };
    let before = errors.len();
    let (help, suggestions) = too_small_help(&q, Fit::Estimate(q.estimate));
    push_once(
        errors,
        GoalError::TooSmall {
            what: actor.map_or_else(|| "the frame".into(), what),
            vehicles: n,
            time: fmt(f.time),
            spacing: fmt(d),
            needed: fmt(min_sep),
            span: q.span,
            help: Some(help),
            suggestions,
        },
    );
    if errors.len() > before {
        queries.push(q);
    }
}

/// What the search for the count that fits a shape needs.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub(super) struct FitQuery {
    /// The placement found too small.
    pub(super) span: Span,
    /// The count the spacing predicts (`n / k^dim`), where the search
    /// starts.
    pub(super) estimate: usize,
    /// The scale factor that brings the closest goals to the separation,
    /// rounded up (`None`: two goals coincide).
    pub(super) scale: Option<f64>,
    /// The help's note on the viewpoint's weight, if any.
    pub(super) weight: String,
    /// The scale, once the goals pass checked it.
    pub(super) checked: Option<f64>,
}

/// How many vehicles fit, as far as the search found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Fit {
    /// Not searched (yet, or the show is beyond the search's budget): the
    /// spacing's estimate, unchecked.
    Estimate(usize),
    /// `using N` on the keyframe, checked by the pass itself: that show's
    /// goals keep the separation at this placement.
    Checked {
        /// The count.
        count: usize,
        /// The keyframe's head.
        head: Span,
        /// Its `using` value, if written.
        using: Option<Span>,
    },
}

/// The help and suggestions of a shape too small: the scale (the
/// machine-applicable edit), and `using N` where the pass checked it (the
/// alternative edit, maybe-incorrect: fewer vehicles draw the keyframe).
pub(super) fn too_small_help(q: &FitQuery, fit: Fit) -> (String, Vec<crate::diag::Suggestion>) {
    use crate::diag::{Anchor, Applicability, Suggestion};
    let vehicles = |m: usize| if m == 1 { "1 vehicle".to_string() } else { format!("{m} vehicles") };
    let fewer = match fit {
        Fit::Checked { count, .. } => format!(
            "draw it with at most {} (`using {count}`, the alternative edit: the goals pass checked that {count} fit)",
            vehicles(count)
        ),
        Fit::Estimate(m) => format!("draw it with fewer vehicles (about {m}, not checked)"),
    };
    let checked = if q.checked.is_some() {
        "the suggested edit, checked by the goals pass over the keyframe's hold and the move out of it"
    } else {
        "not checked: the goals pass could not confirm a factor for the keyframe's hold and the move out of it"
    };
    let mut help = match q.scale {
        None => format!("two goals coincide: {fewer}, or make the shape larger"),
        Some(k) => format!(
            "scale the shape by {k:.2} ({checked}; a larger shape has longer moves, which the later passes check: they may then need more time or fail the simulation's tracking), or {fewer}"
        ),
    };
    help.push_str(&q.weight);
    let mut out = vec![];
    if let Some(k) = q.scale {
        let mut s = Suggestion::insert(q.span, Anchor::BeforeLastAt, format!("scale {k:.2} "));
        if q.checked.is_none() {
            s.applicability = Applicability::MaybeIncorrect;
        }
        out.push(s);
    }
    if let Fit::Checked { count, head, using } = fit {
        let mut s = match using {
            Some(u) => Suggestion::replace(u, count.to_string()),
            None => Suggestion::insert(head, Anchor::AfterKeyframeName, format!(" using {count}")),
        };
        s.applicability = Applicability::MaybeIncorrect;
        out.push(s);
    }
    (help, out)
}

/// The most probes of the search for the count that fits: a bisection
/// between 1 and the vehicles drawing the shape, started at the spacing's
/// estimate (12 probes settle 4,096 counts).
pub(super) const MAX_FIT_PROBES: usize = 12;

/// The most work one probe may do, in vehicles × frames that run k-means
/// (a keyframe's first frame and every frame of a move; a hold repeats its
/// first frame's goals): a probe reruns the goals pass over the frames up to
/// the end of the keyframe's move out, so the searches cost at most
/// [`MAX_FIT_PROBES`] +
/// [`MAX_SCALE_PROBES`](super::scale::MAX_SCALE_PROBES) such passes for
/// each shape too small. 5,000 is a 12 s move of 28 vehicles at 10 Hz, or 5
/// frames of 1,000; beyond it the help gives the spacing's estimate,
/// unchecked, and the scale unchecked (the old k-means search for the
/// count, 10 fresh k-means of 1,000 goals, took minutes on such a show).
const MAX_FIT_WORK: usize = 5_000;

/// The keyframe whose placement `span` is, and the show cut after the end
/// of that keyframe's frames (its hold and the move out of it) for the
/// trial runs of the searches; `None` when no keyframe holds the placement
/// or the trial is beyond [`MAX_FIT_WORK`].
pub(super) fn trial_show(show: &ir::Show, span: Span) -> Option<(usize, ir::Show)> {
    let k = keyframe_of(show, span)?;
    let keep = |f: &&ir::Frame| f.keyframe <= k;
    let frames: Vec<ir::Frame> = show.timeline.frames.iter().take_while(keep).cloned().collect();
    let work: usize = frames
        .iter()
        .enumerate()
        .filter(|(i, f)| {
            let prev = i.checked_sub(1).and_then(|j| frames.get(j));
            f.toward.is_some() || prev.is_none_or(|p| p.keyframe != f.keyframe || p.toward.is_some())
        })
        .map(|(_, f)| f.vehicles)
        .sum();
    (work <= MAX_FIT_WORK)
        .then(|| (k, ir::Show { timeline: ir::Timeline { frames, ..show.timeline.clone() }, ..show.clone() }))
}

/// The keyframe that holds the placement `span`.
pub(super) fn keyframe_of(show: &ir::Show, span: Span) -> Option<usize> {
    show.timeline.keyframes.iter().position(|kf| kf.actors.iter().any(|a| a.span == span))
}

/// `using m` on keyframe `k`: its count and its frames', as the timeline
/// sets them (a move uses the larger of its two keyframes' counts).
pub(super) fn set_using(show: &mut ir::Show, k: usize, m: usize) {
    let Some(kf) = show.timeline.keyframes.get_mut(k) else { return };
    kf.vehicles = m;
    let counts: Vec<usize> = show.timeline.keyframes.iter().map(|kf| kf.vehicles).collect();
    let count = |i: usize| counts.get(i).copied().unwrap_or(0);
    for f in &mut show.timeline.frames {
        f.vehicles = match f.toward {
            Some(b) => count(f.keyframe).max(count(b)),
            None => count(f.keyframe),
        };
    }
}

/// Whether the goals pass, run on `trial`, finds the placement `span` (and
/// every one of `also`) far enough apart.
fn passes_at(trial: &ir::Show, progress: &crate::progress::Progress, span: Span, also: &[Span]) -> bool {
    let (o, _) = run_pass(trial, progress, &mut |_, _| {}, None, None);
    !o.errors.iter().any(|e| match e {
        GoalError::TooSmall { span: s, .. } | GoalError::TooFewPoints { span: s, .. } => *s == span || also.contains(s),
        GoalError::File { .. } => true,
        GoalError::OutOfView { .. } => false,
    })
}

/// How many vehicles the keyframe of the placement `q.span` can use so
/// that the goals pass, on the same settings and seed, finds the
/// placement's goals far enough apart: the pass rerun on the show with
/// that keyframe's `using` changed (the frames up to the end of its move
/// out: later frames do not change earlier goals), the largest count found
/// by bisection within [`MAX_FIT_PROBES`] probes. `show` carries the counts
/// found for the placements before (`settled`), which must stay apart too.
pub(super) fn count_that_fits(
    show: &ir::Show,
    progress: &crate::progress::Progress,
    q: &FitQuery,
    settled: &[Span],
) -> Fit {
    let unchecked = Fit::Estimate(q.estimate);
    let kfs = &show.timeline.keyframes;
    let Some((k, mut trial)) = trial_show(show, q.span) else { return unchecked };
    if kfs[k].vehicles < 2 {
        return unchecked;
    }
    let mut fits = |m: usize| {
        set_using(&mut trial, k, m);
        passes_at(&trial, progress, q.span, settled)
    };
    // `lo` fits (once probed), `hi` does not.
    let (mut lo, mut hi) = (0usize, kfs[k].vehicles);
    let mut probe = q.estimate.clamp(1, hi - 1);
    for _ in 0..MAX_FIT_PROBES {
        if fits(probe) {
            lo = probe;
        } else {
            hi = probe;
        }
        if hi - lo <= 1 || hi <= 1 {
            break;
        }
        probe = if lo == 0 { (hi / 2).max(1) } else { lo + (hi - lo) / 2 };
    }
    if lo == 0 {
        return unchecked;
    }
    Fit::Checked { count: lo, head: kfs[k].span, using: kfs[k].using_span }
}

fn fmt(x: f64) -> String {
    let s = format!("{x:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}
