//! The infeasibility diagnostics: the closed-form checks of the planned
//! moves before any solve, and one diagnostic per failing move, with the
//! retimed keyframe and the raised limits that make it possible.

use super::raise::{binding_limits, limit_override};
use super::{LIMIT_TOLERANCE, SOLVE_MARGIN, SplineError, Status, VehicleSpline};
use crate::assign::{Plan, Role};
use crate::ir;
use crate::limits;

/// The move a flight frame belongs to: the keyframe it leads into and the
/// one it leaves, by the plan's show frames.
fn move_at(show: &ir::Show, plan: &Plan, frame: usize) -> Option<(Option<usize>, usize)> {
    let frames = &show.timeline.frames;
    if frame < plan.show_frame0 {
        return Some((None, 0));
    }
    let s = frame - plan.show_frame0;
    let f = frames.get(s.min(frames.len().saturating_sub(1)))?;
    if s >= frames.len() {
        return None;
    }
    Some(match f.toward {
        Some(b) => (Some(f.keyframe), b),
        None => (f.keyframe.checked_sub(1), f.keyframe),
    })
}

/// A [`Need`] of time: a stop-to-stop move's, not a limit's quantity.
pub(super) const MOVE_TIME: &str = "time";

/// The acceleration's quantity (the family of both accelerations).
pub(super) const ACCELERATION: &str = limits::ACCEL_ROW.quantity;

/// What a move needs beyond a limit.
#[derive(Clone, Debug)]
pub(super) struct Need {
    /// needed / limit (> 1).
    pub(super) ratio: f64,
    pub(super) vehicle: usize,
    /// The flight frames it spans.
    pub(super) from: usize,
    pub(super) to: usize,
    /// "speed", "horizontal speed", "climb rate", "descent rate",
    /// "acceleration", "jerk" (the quantities of the table of vehicle
    /// limits), or "time" (a stop-to-stop move).
    pub(super) what: &'static str,
    pub(super) needed: f64,
    pub(super) limit: f64,
    /// For "time": the distance, m.
    distance: f64,
    /// For "time": the shortest time within the share of the limits the
    /// planned moves use (`motion::PLAN_MARGIN`), room for the spline to
    /// smooth the move, s; 0 otherwise.
    pub(super) plan_time: f64,
    /// For "time": the limits that bind, as the message quotes them.
    limits: String,
    /// The keyframe the move leads into (none: takeoff or landing).
    key: Option<usize>,
}

/// The closed-form checks of the planned positions, before any solve:
/// every step of the show against the speed limits (a spline that stays
/// near its goals cannot be faster than them on average), and every move
/// between two stops (holds, the first and the last frame) against the
/// shortest rest-to-rest time, d/v + v/a or 2√(d/a).
fn closed_form(show: &ir::Show, plan: &Plan) -> Vec<Need> {
    let v = &show.fleet.vehicle;
    let period = plan.frame_period;
    let over = 1.0 + LIMIT_TOLERANCE;
    let mut out = vec![];
    let show_frames = show.timeline.frames.len();
    let (s0, s1) = (plan.show_frame0, plan.show_frame0 + show_frames - 1);
    // What the audience sees: steps that end drawing (a vehicle flying to or
    // from its park position has no goal to keep up with; the verification
    // pass checks where it goes).
    let visible = |t: &crate::assign::Track, k: usize| matches!(t.roles[k], Role::Draw | Role::Move);
    // The speed limits, by the table's rows (their quantities name them).
    let speeds: Vec<(&limits::VehicleLimit, f64)> = limits::VEHICLE_LIMITS
        .iter()
        .filter(|row| row.limit.dim == crate::units::Dim::SPEED)
        .filter_map(|row| Some((row, v.limit(row)?)))
        .collect();
    for (i, t) in plan.tracks.iter().enumerate() {
        let g = &t.positions;
        for k in s0..s1 {
            if !visible(t, k + 1) {
                continue;
            }
            let d: [f64; 3] = std::array::from_fn(|c| (g[k + 1][c] - g[k][c]) / period);
            let checks = speeds.iter().map(|&(row, limit)| (row.quantity, row.axis.of(d), limit));
            for (what, needed, limit) in checks {
                if needed > limit * over {
                    let key = move_at(show, plan, k + 1).map(|m| m.1);
                    out.push(Need {
                        ratio: needed / limit,
                        vehicle: i,
                        from: k,
                        to: k + 1,
                        what,
                        needed,
                        limit,
                        distance: 0.0,
                        plan_time: 0.0,
                        limits: String::new(),
                        key,
                    });
                }
            }
        }
    }
    // Stops: the first show frame, each keyframe with a hold (its frame and
    // the end of the hold), the last show frame.
    let kfs = &show.timeline.keyframes;
    let first_of = |kf: usize| show.timeline.frames.iter().position(|f| f.keyframe == kf && f.toward.is_none());
    let last_of = |kf: usize| show.timeline.frames.iter().rposition(|f| f.keyframe == kf && f.toward.is_none());
    for b in 1..kfs.len() {
        let a = b - 1;
        let stops_a = kfs[a].hold > 0.0 || a == 0;
        let stops_b = kfs[b].hold > 0.0 || b + 1 == kfs.len();
        if !(stops_a && stops_b) {
            continue;
        }
        let (Some(fa), Some(fb)) = (last_of(a), first_of(b)) else { continue };
        #[allow(clippy::cast_precision_loss)]
        let dur = (fb - fa) as f64 * period;
        for (i, t) in plan.tracks.iter().enumerate() {
            if !(visible(t, s0 + fa) && visible(t, s0 + fb)) {
                continue;
            }
            let (p, q) = (t.positions[s0 + fa], t.positions[s0 + fb]);
            let d = crate::math::dist2(p, q).sqrt();
            // The straight line's own limits: a vertical move is bound by
            // the climb or descent rate and the vertical acceleration.
            let Some(lp) = crate::assign::motion::limits(&[p], &[q], v) else { continue };
            let m = crate::assign::motion::PLAN_MARGIN;
            let full = crate::assign::motion::Limits { rate: lp.rate / m, accel: lp.accel / m, jerk: lp.jerk / m };
            // With a jerk limit, the S-curve's time (at least (32 d / j)^(1/3),
            // jerk +j, −j, −j, +j a quarter each, whatever the other limits).
            let need = crate::assign::motion::min_time(full);
            let plan_time = crate::assign::motion::min_time(lp);
            if need > dur * over {
                out.push(Need {
                    ratio: need / dur,
                    vehicle: i,
                    from: s0 + fa,
                    to: s0 + fb,
                    what: MOVE_TIME,
                    needed: need,
                    limit: dur,
                    distance: d,
                    plan_time,
                    limits: binding_limits(v, p, q),
                    key: Some(b),
                });
            }
        }
    }
    out
}

/// One diagnostic per failing move: the vehicle that needs the most, what
/// it needs against the limit, and the change that makes it possible.
pub(super) fn explain(show: &ir::Show, plan: &Plan, vehicles: &[VehicleSpline]) -> Vec<SplineError> {
    let mut needs = closed_form(show, plan);
    // A spline that failed without a closed-form reason: where it exceeds.
    for (i, s) in vehicles.iter().enumerate() {
        if s.status == Status::Failed && !needs.iter().any(|n| n.vehicle == i) {
            if let Some(e) = s.excess.first() {
                // Named by its family (a speed, an acceleration, the jerk).
                let what = limits::VehicleLimit::of_check(e.check)
                    .and_then(limits::VehicleLimit::family)
                    .map_or(limits::SPEED_ROW.quantity, |row| row.quantity);
                needs.push(Need {
                    ratio: e.value / e.limit,
                    vehicle: i,
                    from: e.segment,
                    to: e.segment + 1,
                    what,
                    needed: e.value,
                    limit: e.limit,
                    distance: 0.0,
                    plan_time: 0.0,
                    limits: String::new(),
                    key: if e.segment < plan.show_frame0 {
                        None
                    } else {
                        move_at(show, plan, e.segment + 1).map(|m| m.1)
                    },
                });
            }
        }
    }
    let mut out = vec![];
    for (i, s) in vehicles.iter().enumerate() {
        if s.status == Status::Failed && s.excess.is_empty() && !needs.iter().any(|n| n.vehicle == i) {
            out.push(SplineError::Infeasible {
                what: format!(
                    "no trajectory could be computed for vehicle {i} (the solver stopped with {})",
                    s.solver_status
                ),
                span: show.spans.fleet,
                label: "this fleet".into(),
                from: None,
                help: Some(
                    "this is a bug of showc if the show's moves are within the limits: please report the show".into(),
                ),
                suggestions: vec![],
            });
        }
    }
    // The worst need of each move (keyed by the keyframe it leads into).
    let mut worst: Vec<(Option<usize>, Need)> = vec![];
    for n in needs {
        let key = n.key;
        match worst.iter_mut().find(|w| w.0 == key) {
            Some(w) if n.ratio > w.1.ratio => w.1 = n,
            Some(_) => {}
            None => worst.push((key, n)),
        }
    }
    let retimed = retime(show, plan, &worst);
    let raised = limit_override(show, plan, &worst);
    out.extend(worst.into_iter().map(|(key, n)| diagnose(show, plan, key, &n, &retimed, raised.as_ref())));
    out
}

/// The show retimed so that every failing move gets the time it needs:
/// each keyframe's new show time (`None`: unchanged). A move needs its
/// duration × the worst ratio of its speeds (speeds scale with 1/T) or,
/// between two stops, the shortest rest-to-rest time within the planned
/// share of the limits; rounded up to the frame grid. Every later keyframe
/// moves by as much, so that the moves after a lengthened one keep their
/// time (a fix here never shortens the next move).
fn retime(show: &ir::Show, plan: &Plan, worst: &[(Option<usize>, Need)]) -> Vec<Option<f64>> {
    let period = plan.frame_period;
    let kfs = &show.timeline.keyframes;
    let mut extra = vec![0.0; kfs.len()];
    for (key, n) in worst {
        let Some(b) = *key else { continue };
        let (_, dur, need_dur) = move_times(show, period, b, n);
        extra[b] = f64::max(extra[b], need_dur - dur);
    }
    let mut shift = 0.0;
    let mut out = vec![None; kfs.len()];
    for (k, kf) in kfs.iter().enumerate() {
        shift += extra[k];
        if shift > 0.0 {
            out[k] = Some(kf.time + shift);
        }
    }
    out
}

/// A move into keyframe `b`: its start (the end of the previous
/// keyframe's hold), its duration and the duration it needs, on the frame
/// grid.
fn move_times(show: &ir::Show, period: f64, b: usize, n: &Need) -> (f64, f64, f64) {
    let kfs = &show.timeline.keyframes;
    let a = b.checked_sub(1).map(|a| &kfs[a]);
    let start = a.map_or(0.0, |a| a.time + a.hold);
    let dur = (kfs[b].time - start).max(period);
    let want = (dur * n.ratio).max(n.plan_time);
    let mut need_dur = ((want / period - 1e-9).ceil() * period).max(dur + period);
    if n.what != MOVE_TIME && n.limit > 0.0 {
        // The steps sample the move's ease on the frame grid: the fastest
        // step of N frames is the largest rise of the eased progress
        // between two frames, which does not scale exactly with 1/N. Grow
        // N until that step is within the limit.
        let ease = kfs[b].ease;
        #[allow(clippy::cast_precision_loss)]
        let peak = |frames: usize| {
            let f = frames.max(1) as f64;
            (0..frames.max(1)).map(|j| ease.apply((j as f64 + 1.0) / f) - ease.apply(j as f64 / f)).fold(0.0, f64::max)
        };
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n0 = (dur / period).round().max(1.0) as usize;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let mut frames = (need_dur / period).round().max(1.0) as usize;
        let p0 = peak(n0);
        while p0 > 0.0 && n.needed * peak(frames) / p0 > n.limit * (1.0 - SOLVE_MARGIN) && frames < n0 * 1000 {
            frames += 1;
        }
        #[allow(clippy::cast_precision_loss)]
        let grown = frames as f64 * period;
        need_dur = need_dur.max(grown);
    }
    (start, dur, need_dur)
}

fn diagnose(
    show: &ir::Show,
    plan: &Plan,
    key: Option<usize>,
    n: &Need,
    retimed: &[Option<f64>],
    raised: Option<&(Vec<crate::diag::Suggestion>, String)>,
) -> SplineError {
    let fmt = |x: f64| crate::text::fmt_num((x * 100.0).round() / 100.0);
    let period = plan.frame_period;
    let (t0, t1) = (plan.time(n.from), plan.time(n.to));
    // Show time: the plan knows the flight time of show time 0.
    let show_t = |t: f64| t - plan.show_start();
    // The limit by the quantity's name in the table ("time": a move's).
    let (unit, limit_name) = crate::limits::VEHICLE_LIMITS
        .iter()
        .find(|l| l.quantity == n.what)
        .map_or(("s", limits::MAX_SPEED.name), |l| (l.unit_symbol(), l.name()));
    let Some(b) = key else {
        return SplineError::Infeasible {
            what: format!(
                "vehicle {} cannot follow its takeoff or landing between {} s and {} s: it needs {} {unit} of {}, and the fleet's {limit_name} is {} {unit}",
                n.vehicle,
                fmt(t0),
                fmt(t1),
                fmt(n.needed),
                n.what,
                fmt(n.limit)
            ),
            span: show.spans.fleet,
            label: "this fleet".into(),
            from: None,
            help: Some(
                "the takeoff and landing are timed from the vehicle's limits: check that they are consistent".into(),
            ),
            suggestions: vec![],
        };
    };
    let kfs = &show.timeline.keyframes;
    let kb = &kfs[b];
    let a = b.checked_sub(1).map(|a| &kfs[a]);
    let (start, dur, need_dur) = move_times(show, period, b, n);
    // The move's start may itself move (an earlier move retimed).
    let new_start = a.and_then(|a| retimed.get(a.index).copied().flatten().map(|t| t + a.hold)).unwrap_or(start);
    let need_t = retimed.get(b).copied().flatten().unwrap_or(new_start + need_dur);
    let name = kb.label();
    let what = if n.what == MOVE_TIME {
        format!(
            "vehicle {} cannot fly the move into {name}: it stops at both ends and flies {} m in {} s (flight time {} s to {} s, show time {} s to {} s); with {} that takes at least {} s",
            n.vehicle,
            fmt(n.distance),
            fmt(n.limit),
            fmt(t0),
            fmt(t1),
            fmt(show_t(t0)),
            fmt(show_t(t1)),
            n.limits,
            fmt(n.needed)
        )
    } else {
        format!(
            "vehicle {} cannot fly the move into {name}: between {} s and {} s (show time {} s to {} s) it needs {} {unit} of {}, and the fleet's {limit_name} is {} {unit}",
            n.vehicle,
            fmt(t0),
            fmt(t1),
            fmt(show_t(t0)),
            fmt(show_t(t1)),
            fmt(n.needed),
            n.what,
            fmt(n.limit)
        )
    };
    // The alternative: higher limits, in a vehicle of the show's own.
    let raise = match raised {
        Some((_, text)) => format!(
            "; or, if the vehicles can fly it, give them higher limits: {text} (the alternative edit; every move is then planned, verified and simulated again with them, which may find more)"
        ),
        None => String::new(),
    };
    let later = retimed.iter().skip(b + 1).filter(|t| t.is_some()).count();
    let also = if later > 0 {
        format!(
            "; the {later} later keyframe{} move{} with it, so that their moves keep their time",
            if later == 1 { "" } else { "s" },
            if later == 1 { "s" } else { "" }
        )
    } else {
        String::new()
    };
    let mut suggestions: Vec<crate::diag::Suggestion> = retimed
        .iter()
        .enumerate()
        .filter_map(|(k, t)| {
            t.map(|t| crate::diag::Suggestion::replace(kfs[k].span, format!("at {} s", crate::text::fmt_num(t))))
        })
        .collect();
    if let Some((edits, _)) = raised {
        suggestions.extend(edits.iter().cloned());
    }
    SplineError::Infeasible {
        what,
        span: kb.span,
        label: "needs more time".into(),
        from: a.map(|a| a.span),
        help: Some(format!(
            "move this keyframe to {} s (the move then has {} s instead of {} s){also}{raise}",
            crate::text::fmt_num(need_t),
            crate::text::fmt_num(need_t - new_start),
            crate::text::fmt_num(dur),
        )),
        suggestions,
    }
}
