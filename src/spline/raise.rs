//! The limits a failing move would need: each limit that binds along the
//! move raised as far as it must be (consistent with the others), the
//! suggested edits of the vehicle's limits, and the limits that bind on a
//! straight move, as the messages quote them.

use super::explain::{ACCELERATION, MOVE_TIME, Need};
use crate::assign::Plan;
use crate::ir;
use crate::limits::{self, Limit};
use crate::source::Span;

/// The rate limits (m/s) and acceleration limits (m/s²) a vehicle has:
/// rows of the table of limits, in the order a vehicle lists them.
const RATE_LIMITS: [&Limit; 4] =
    [&limits::MAX_SPEED, &limits::MAX_HORIZONTAL_SPEED, &limits::MAX_CLIMB, &limits::MAX_DESCENT];
const ACCEL_LIMITS: [&Limit; 2] = [&limits::MAX_ACCEL, &limits::MAX_VERTICAL_ACCEL];

/// The vehicle's value of the limit `l` (one of [`RATE_LIMITS`] and
/// [`ACCEL_LIMITS`]), read through the table of vehicle limits.
fn limit_of(v: &ir::Vehicle, l: &Limit) -> f64 {
    limits::VehicleLimit::of_limit(l).and_then(|row| v.limit(row)).unwrap_or(f64::INFINITY)
}

/// The limits a straight move along `d` needs so that its own limits (the
/// smallest of the rate limits along the line, and of the acceleration
/// limits) grow by `s` and `s²`: a rest-to-rest move within them then
/// takes 1/s of its time. Each limit that binds along the line below that
/// is raised to it; the others are kept.
fn raise_along(v: &ir::Vehicle, d: [f64; 3], s: f64, out: &mut Vec<(&'static Limit, f64)>) {
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if len <= 1e-9 || !s.is_finite() || s <= 1.0 {
        return;
    }
    let horiz = d[0].hypot(d[1]) / len;
    let vert = d[2].abs() / len;
    // Each limit's share of the motion along the line (0: not bound), in
    // the order of [`RATE_LIMITS`] and [`ACCEL_LIMITS`].
    let [speed, horizontal, climb, descent] = RATE_LIMITS;
    let [accel, vertical] = ACCEL_LIMITS;
    let rates = [
        (speed, 1.0),
        (horizontal, horiz),
        (climb, if d[2] > 0.0 { vert } else { 0.0 }),
        (descent, if d[2] < 0.0 { vert } else { 0.0 }),
    ];
    let accels = [(accel, 1.0), (vertical, vert)];
    for (rows, factor) in [(&rates[..], s), (&accels[..], s * s)] {
        // The line's own limit: the smallest of limit / share.
        let along = rows
            .iter()
            .filter(|(_, share)| *share > 1e-9)
            .map(|&(l, share)| limit_of(v, l) / share)
            .fold(f64::INFINITY, f64::min);
        if !along.is_finite() {
            continue;
        }
        let want = along * factor;
        for &(l, share) in rows {
            let need = want * share;
            if share > 1e-9 && need > limit_of(v, l) {
                push_max(out, l, need);
            }
        }
    }
}

fn push_max(out: &mut Vec<(&'static Limit, f64)>, limit: &'static Limit, value: f64) {
    match out.iter_mut().find(|(l, _)| l.name == limit.name) {
        Some(x) => x.1 = x.1.max(value),
        None => out.push((limit, value)),
    }
}

/// The factor k by which the jerk limit alone must grow for a planned move
/// under `lp` to take at most `time`: `None` when the rate and acceleration
/// limits alone already need that long (or a factor past 10⁶ would). The
/// S-curve's time falls as the jerk limit grows, so bisection finds it.
fn jerk_alone(lp: crate::assign::motion::Limits, time: f64) -> Option<f64> {
    use crate::assign::motion::{Limits, min_time};
    let with = |k: f64| min_time(Limits { jerk: lp.jerk * k, ..lp });
    if with(1e6) > time {
        return None;
    }
    if with(1.0) <= time {
        return Some(1.0);
    }
    let (mut lo, mut hi) = (1.0_f64, 1e6_f64);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if with(mid) > time { lo = mid } else { hi = mid }
    }
    Some(hi)
}

/// The alternative to more time: a vehicle with higher limits, written in
/// the show (never in the standard library). Each failing move's limits
/// along its line are raised by what it lacks: the planned share of the
/// new limits (`motion::PLAN_MARGIN`) flies it in the time it has (a
/// rest-to-rest move: its rate limit × s, its acceleration × s², s the
/// time it needs within that share over the time it has; a step: s its
/// speed over the limit, over that share). The limits then kept
/// consistent (a component at most `max_speed`, the vertical acceleration
/// at most `max_accel`), rounded up to 0.1; `None` past a limit's range.
/// The edits: where the show defines the vehicle, its properties (the
/// written value replaced, or the property added after the last one);
/// otherwise a vehicle extending the fleet's, inserted before the show,
/// and the fleet flying it. The values and the edit text, for the help.
pub(super) fn limit_override(
    show: &ir::Show,
    plan: &Plan,
    worst: &[(Option<usize>, Need)],
) -> Option<(Vec<crate::diag::Suggestion>, String)> {
    use crate::diag::{Anchor, Applicability, Suggestion};
    let v = &show.fleet.vehicle;
    let m = crate::assign::motion::PLAN_MARGIN;
    let mut raise: Vec<(&'static Limit, f64)> = vec![];
    for (_, n) in worst {
        let track = plan.tracks.get(n.vehicle)?;
        let (p, q) = (track.positions.get(n.from)?, track.positions.get(n.to)?);
        let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        if n.what == limits::JERK_ROW.quantity {
            // Jerk alone: the limit raised to what the move needs, over the
            // planned share.
            push_max(&mut raise, &limits::MAX_JERK, n.needed / m);
            continue;
        }
        if let (Some(j), MOVE_TIME, Some(lp)) = (v.max_jerk, n.what, crate::assign::motion::limits(&[*p], &[*q], v)) {
            // Bound with the jerk: the planned S-curve (within the planned
            // share of each limit) must fit the time the move has.
            if let Some(k) = jerk_alone(lp, n.limit) {
                // The jerk limit alone raised, when the rate and
                // acceleration limits leave room: the smallest factor that
                // fits.
                push_max(&mut raise, &limits::MAX_JERK, j * k);
            } else {
                // Else every limit scaled as time is: rates × s, accelerations
                // × s², the jerk × s³ fly the same S-curve s times faster.
                let s = crate::assign::motion::min_time(lp) / n.limit.max(1e-9);
                push_max(&mut raise, &limits::MAX_JERK, j * s.powi(3));
                raise_along(v, d, s, &mut raise);
            }
            continue;
        }
        let s = match n.what {
            MOVE_TIME => n.plan_time / n.limit.max(1e-9),
            ACCELERATION => (n.ratio / m).sqrt(),
            _ => n.ratio / m,
        };
        raise_along(v, d, s, &mut raise);
    }
    if raise.is_empty() {
        return None;
    }
    // Consistent: the components within the overall limits.
    let get = |raise: &[(&Limit, f64)], l: &Limit| {
        raise.iter().find(|(n, _)| n.name == l.name).map_or(limit_of(v, l), |x| x.1)
    };
    let [speed, components @ ..] = RATE_LIMITS;
    let [accel, vertical] = ACCEL_LIMITS;
    let top = components.iter().map(|l| get(&raise, l)).fold(0.0, f64::max);
    if top > v.max_speed {
        push_max(&mut raise, speed, top);
    }
    let va = get(&raise, vertical);
    if va > v.max_accel {
        push_max(&mut raise, accel, va);
    }
    let order = |l: &Limit| RATE_LIMITS.iter().chain(&ACCEL_LIMITS).position(|x| x.name == l.name).unwrap_or(9);
    raise.sort_by_key(|(l, _)| order(l));
    let mut props = vec![];
    for (range, value) in &raise {
        let value = ((value * 10.0) - 1e-9).ceil() / 10.0;
        if !value.is_finite() || value > range.max {
            return None;
        }
        let (name, unit) = (range.name, range.unit);
        props.push((name, format!("{name} {} {unit}", crate::text::fmt_num(value))));
    }
    let edit = &show.spans.vehicle_edit;
    let maybe = |mut s: Suggestion| {
        s.applicability = Applicability::MaybeIncorrect;
        s
    };
    let mut out = vec![];
    let text = props.iter().map(|(_, t)| t.as_str()).collect::<Vec<_>>().join(", ");
    if edit.local {
        let mut added = vec![];
        for (name, t) in &props {
            match edit.props.iter().find(|(k, _)| k == name) {
                Some((_, span)) => out.push(maybe(Suggestion::replace(*span, t.clone()))),
                None => added.push(t.as_str()),
            }
        }
        if !added.is_empty() {
            let list = added.join(", ");
            out.push(maybe(match edit.props.last() {
                Some((_, last)) => {
                    Suggestion::insert(Span::new(last.end, last.end), Anchor::Replace, format!(", {list}"))
                }
                None => Suggestion::insert(
                    Span::new(edit.body.start + 1, edit.body.start + 1),
                    Anchor::Replace,
                    format!(" {list} "),
                ),
            }));
        }
        Some((out, format!("`{text}` in `vehicle {}`", v.name)))
    } else {
        let name = format!("fast_{}", v.name);
        let item = format!("vehicle {name} : {} {{ {text} }}\n\n", edit.path);
        let at = show.spans.show.start;
        out.push(maybe(Suggestion::insert(Span::new(at, at), Anchor::Replace, item)));
        out.push(maybe(Suggestion::replace(edit.fleet_path, name.clone())));
        Some((out, format!("`{text}` in a vehicle `{name}` that extends `{}`, flown by the fleet", edit.path)))
    }
}

/// The limits a straight rest-to-rest move from `p` to `q` is bound by, in
/// words: its speed limit (max_speed, max_horizontal_speed, max_climb or
/// max_descent, whichever is smallest along the line) and its acceleration
/// limit (max_accel or max_vertical_accel).
pub(super) fn binding_limits(v: &ir::Vehicle, p: [f64; 3], q: [f64; 3]) -> String {
    let fmt = |x: f64| crate::text::fmt_num((x * 100.0).round() / 100.0);
    let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
    let horiz = d[0].hypot(d[1]);
    let mut speed = (limits::MAX_SPEED.name, v.max_speed, v.max_speed);
    let mut candidates = vec![];
    if horiz > 1e-9 {
        candidates.push((
            limits::MAX_HORIZONTAL_SPEED.name,
            v.max_horizontal_speed,
            v.max_horizontal_speed * len / horiz,
        ));
    }
    if d[2] > 1e-9 {
        candidates.push((limits::MAX_CLIMB.name, v.max_climb, v.max_climb * len / d[2]));
    } else if d[2] < -1e-9 {
        candidates.push((limits::MAX_DESCENT.name, v.max_descent, v.max_descent * len / -d[2]));
    }
    for c in candidates {
        if c.2 < speed.2 {
            speed = c;
        }
    }
    let mut accel = (limits::MAX_ACCEL.name, v.max_accel, v.max_accel);
    if d[2].abs() > 1e-9 {
        let along = v.max_vertical_accel * len / d[2].abs();
        if along < accel.2 {
            accel = (limits::MAX_VERTICAL_ACCEL.name, v.max_vertical_accel, along);
        }
    }
    let text = format!("{} {} m/s and {} {} m/s²", speed.0, fmt(speed.1), accel.0, fmt(accel.1));
    match v.max_jerk {
        Some(j) => format!("{text} (and {} {} {})", limits::MAX_JERK.name, fmt(j), limits::MAX_JERK.unit),
        None => text,
    }
}
