//! The verification pass: proves the compiled trajectories keep their
//! limits for every t, not at samples, and repairs the plan where two
//! vehicles would come too close.
//!
//! - [`bezier`]: trajectories as cubic Bézier pieces; certified extremes of
//!   one piece (speed, altitude, geofence excursion) and of a pair (the
//!   smallest distance, the smallest clearance ratio) by Bernstein bounds
//!   and subdivision.
//! - [`fleet`]: the checks over a whole fleet of piecewise trajectories of
//!   any knot times, pairs pruned window by window (sweep and prune, or a
//!   uniform grid for a solid formation).
//! - [`figures`]: the figures of the limits, one per row of a table,
//!   as the verification finds them and both reports write them.
//! - [`repair`]: separation constraints added to the trajectory QPs of the
//!   vehicles concerned, re-solved until the show is certified.
//! - This module: the pass on a compiled show — its limits and ground
//!   phases, the diagnostics that point at keyframes, and the report.

/// The Bézier pieces are the spline pass's ([`crate::spline::bezier`]); the
/// verification reads them.
pub use crate::spline::bezier;
pub mod figures;
pub mod fleet;
pub mod repair;
pub mod zones;

use miette::Diagnostic;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::assign::Plan;
use crate::ir;
use crate::source::Span;
use crate::spline::{Spline, Splines};
use bezier::{MinDistance, Piece, close_pairs, min_distance};
pub use figures::{FIGURE_ROWS, FigureRow, Figures};
pub use fleet::{Check, Figure, Limits, Model, Trajectory, Verification, Violation};
use rayon::prelude::*;

/// The horizontal speed tolerated below the navigation altitude, m/s: what
/// "moves only vertically" allows (a drift of 5 cm per second).
pub const NAV_SPEED: f64 = 0.05;

/// Which family of limits a diagnostic is about: its code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// Two vehicles too close (`showc::verify::separation`).
    Separation,
    /// A speed limit: speed, horizontal, climb, descent (`showc::verify::speed`).
    Speed,
    /// An acceleration limit, or the jerk's (`showc::verify::acceleration`).
    Acceleration,
    /// Below the lowest or above the highest altitude (`showc::verify::altitude`).
    Altitude,
    /// A sideways move below the navigation altitude (`showc::verify::nav_altitude`).
    NavAltitude,
    /// Outside a geofence (`showc::verify::geofence`).
    Geofence,
    /// Inside a keep-out volume (`showc::verify::keep_out`).
    KeepOut,
    /// Nearer an audience than the site allows (`showc::verify::audience`).
    Audience,
}

impl Family {
    /// The diagnostic code.
    #[must_use]
    pub fn code(self) -> &'static str {
        match self {
            Family::Separation => "showc::verify::separation",
            Family::Speed => "showc::verify::speed",
            Family::Acceleration => "showc::verify::acceleration",
            Family::Altitude => "showc::verify::altitude",
            Family::NavAltitude => "showc::verify::nav_altitude",
            Family::Geofence => "showc::verify::geofence",
            Family::KeepOut => "showc::verify::keep_out",
            Family::Audience => "showc::verify::audience",
        }
    }

    /// The family of a check.
    #[must_use]
    pub fn of(c: Check) -> Family {
        match c {
            Check::Separation | Check::Clearance => Family::Separation,
            Check::Speed | Check::HorizontalSpeed | Check::Climb | Check::Descent => Family::Speed,
            Check::Acceleration | Check::VerticalAcceleration | Check::Jerk => Family::Acceleration,
            Check::MinAltitude | Check::MaxAltitude => Family::Altitude,
            Check::NavAltitude => Family::NavAltitude,
            Check::Geofence => Family::Geofence,
            Check::KeepOut => Family::KeepOut,
            Check::Audience => Family::Audience,
        }
    }
}

/// A limit broken by the compiled show, for every t: one per family and
/// move, the worst instant.
#[derive(Debug, Error)]
#[error("{what}")]
pub struct VerifyError {
    /// What is broken (the code).
    pub family: Family,
    /// The whole message.
    pub what: String,
    /// The keyframe the move leads into, the one held, or the fleet.
    pub span: Span,
    /// Its label.
    pub label: String,
    /// The keyframe the move starts from, or the geofence broken.
    pub from: Option<Span>,
    /// What to change.
    pub help: String,
    /// The edits that fix it.
    pub suggestions: Vec<crate::diag::Suggestion>,
}

impl crate::diag::Suggest for VerifyError {
    fn suggestions(&self) -> Vec<crate::diag::Suggestion> {
        self.suggestions.clone()
    }
}

impl crate::diag::Finding for VerifyError {}

/// The verify pass's value: what it found, and the trajectories after the
/// repair where it changed them.
#[derive(Debug, Serialize, Deserialize)]
pub struct VerifyOutput {
    /// The verification.
    pub verified: Verified,
    /// The repaired trajectories (none when nothing was repaired).
    pub repaired: Option<Splines>,
}

/// What the verify and simulate passes read.
pub struct Input<'a> {
    /// The show.
    pub ir: &'a ir::Show,
    /// The assignment's plan.
    pub plan: &'a Plan,
    /// The trajectories (for the simulation, as verified and repaired).
    pub splines: &'a Splines,
}

/// The verify pass ([`run`]), in the stages' shape.
pub struct VerifyPass;

impl crate::stage::Pass for VerifyPass {
    const STAGE: crate::stage::Stage = crate::stage::Stage::Verify;
    type Input<'a> = Input<'a>;
    type Output = VerifyOutput;

    fn run(input: &Input<'_>, progress: &crate::progress::Progress) -> crate::stage::StageOutput<VerifyOutput> {
        crate::stage::StageOutput::from(run(input.ir, input.plan, input.splines, progress))
            .unless_cancelled(Self::STAGE, progress)
    }
}

impl From<Outcome> for crate::stage::StageOutput<VerifyOutput> {
    fn from(o: Outcome) -> Self {
        let value = o.verified.map(|verified| VerifyOutput { verified, repaired: o.repaired });
        let d = crate::diag::Diagnostics::findings(o.diagnostics);
        crate::stage::StageOutput::new(crate::stage::Stage::Verify, value, d, o.seconds)
    }
}

impl Diagnostic for VerifyError {
    fn code<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        Some(Box::new(self.family.code()))
    }

    fn help<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        Some(Box::new(&self.help))
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        let from = match self.family {
            Family::Geofence => "this geofence",
            Family::KeepOut => "this keep-out volume",
            Family::Audience => "this audience",
            _ => "from here",
        };
        // The keyframe the move leads into (or the one held) is the primary
        // label: the snippet's `file:line:col` names it, as the message's
        // "in the move from A into B" does, not the earlier keyframe the
        // move starts from.
        let mut labels = vec![miette::LabeledSpan::new_primary_with_span(Some(self.label.clone()), self.span)];
        labels.extend(self.from.map(|f| miette::LabeledSpan::new_with_span(Some(from.to_string()), f)));
        Some(Box::new(labels.into_iter()))
    }
}

/// The ground phases the checks leave out, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exemptions {
    /// Below this altitude, at the start and the end of its flight, a
    /// vehicle is in a ground phase, m.
    pub height: f64,
    /// Vehicles with ground phases.
    pub vehicles: usize,
    /// The last instant any vehicle's takeoff ground phase ends, s.
    pub takeoff_until_s: f64,
    /// The first instant any vehicle's landing ground phase begins, s.
    pub landing_from_s: f64,
}

/// What the pass found, for the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Verified {
    /// The checks' results on the final trajectories.
    pub verification: Verification,
    /// The ground phases left out.
    pub exemptions: Exemptions,
    /// What was repaired.
    pub repair: repair::Report,
    /// The show time of flight time 0 is −`show_start`.
    pub show_start: f64,
    /// Keyframes around each violation (indices), in the violations' order.
    pub keyframes: Vec<Vec<usize>>,
    /// Time taken, s.
    pub seconds: f64,
}

/// The pass's results.
#[derive(Debug, Default)]
pub struct Outcome {
    /// The verification (none when there were no trajectories).
    pub verified: Option<Verified>,
    /// The trajectories after repair (none when nothing was repaired).
    pub repaired: Option<Splines>,
    /// The limits broken.
    pub diagnostics: Vec<VerifyError>,
    /// Time taken, s.
    pub seconds: f64,
}

/// The clearance model of a vehicle type: its volume plus margin.
#[must_use]
pub fn model_of(v: &ir::Vehicle) -> Model {
    match v.separation {
        ir::SeparationModel::Cylinder => Model::Cylinder { xy: 2.0 * v.radius + v.margin, z: v.height + v.margin },
        ir::SeparationModel::Ellipsoid { horizontal, vertical } => {
            Model::Ellipsoid { xy: 2.0 * horizontal + v.margin, z: 2.0 * vertical + v.margin }
        }
    }
}

/// A polygon's corners counter-clockwise, whichever way they were written.
#[must_use]
pub fn counter_clockwise(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = points.len();
    let area: f64 = (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    let mut p = points.to_vec();
    if area < 0.0 {
        p.reverse();
    }
    p
}

/// The show's limits, as the verifier reads them.
#[must_use]
pub fn limits(show: &ir::Show) -> Limits {
    let v = &show.fleet.vehicle;
    let model = model_of(v);
    let fences = show.site.geofence.iter().map(|f| counter_clockwise(&f.points)).collect();
    Limits {
        speed: v.max_speed,
        horizontal_speed: v.max_horizontal_speed,
        climb: v.max_climb,
        descent: v.max_descent,
        accel: v.max_accel,
        vertical_accel: v.max_vertical_accel,
        jerk: v.max_jerk,
        min_altitude: show.site.min_altitude,
        max_altitude: show.site.max_altitude,
        min_nav_altitude: show.site.min_nav_altitude,
        nav_speed: NAV_SPEED,
        fences,
        keep_out: show
            .site
            .keep_out
            .iter()
            .map(|k| zones::KeepOut {
                region: zones::Region::new(k.points.clone()),
                floor: k.floor,
                ceiling: k.ceiling,
            })
            .collect(),
        audience: show
            .site
            .audience_distance
            .map(|d| (show.viewpoints.iter().map(|v| zones::Region::new(v.footprint())).collect(), d)),
        separation: v.min_separation,
        model,
    }
}

/// The height below which a vehicle rising from its pad, or settling onto
/// it, is in a ground phase: the site's `min_altitude`, or the vehicle's
/// height plus its margin if higher (a vehicle that low is still in its
/// pad's ground effect) — but never above the altitude at which the
/// compiler's takeoff turns level (the larger of `min_nav_altitude` and
/// `min_altitude`): level flight is never exempt.
#[must_use]
pub fn ground_height(show: &ir::Show) -> f64 {
    let v = &show.fleet.vehicle;
    let level = show.site.min_nav_altitude.max(show.site.min_altitude);
    show.site.min_altitude.max(v.height + v.margin).min(level)
}

/// A spline as a trajectory of Bézier pieces.
#[must_use]
pub fn trajectory(s: &Spline) -> Trajectory {
    Trajectory::new((0..s.segments()).map(|k| s.piece(k)).collect())
}

/// The fleet's trajectories with their ground phases marked.
#[must_use]
pub fn fleet_of(splines: &Splines, height: f64) -> (Vec<Trajectory>, Exemptions) {
    let (fleet, grounds) = grounded_fleet(splines, height);
    (fleet, exemptions(&grounds, height))
}

/// The fleet's trajectories with their ground phases marked, and each
/// vehicle's ground phases.
#[must_use]
pub fn grounded_fleet(splines: &Splines, height: f64) -> (Vec<Trajectory>, Vec<Option<fleet::Ground>>) {
    splines
        .vehicles
        .par_iter()
        .map(|v| {
            let mut t = trajectory(&v.spline);
            let g = t.mark_ground(height);
            (t, g)
        })
        .unzip()
}

/// The exemptions of vehicles with these ground phases (below `height`).
#[must_use]
pub fn exemptions(grounds: &[Option<fleet::Ground>], height: f64) -> Exemptions {
    let mut ex = Exemptions { height, vehicles: 0, takeoff_until_s: 0.0, landing_from_s: f64::INFINITY };
    for g in grounds.iter().flatten() {
        ex.vehicles += 1;
        ex.takeoff_until_s = ex.takeoff_until_s.max(g.airborne);
        ex.landing_from_s = ex.landing_from_s.min(g.settling);
    }
    if ex.vehicles == 0 {
        ex.landing_from_s = 0.0;
    }
    ex
}

/// The keyframes around flight time `t`: the one before and the one after
/// (a hold's keyframe alone; the first before the show, the last after).
#[must_use]
pub fn keyframes_around(show: &ir::Show, plan: &Plan, t: f64) -> Vec<usize> {
    let kfs = &show.timeline.keyframes;
    if kfs.is_empty() {
        return vec![];
    }
    let s = t - plan.show_start();
    let eps = 1e-9;
    let Some(a) = kfs.iter().rposition(|k| k.time <= s + eps) else { return vec![0] };
    if s <= kfs[a].time + kfs[a].hold + eps || a + 1 == kfs.len() {
        return vec![a];
    }
    vec![a, a + 1]
}

/// The limit's name in the fleet's or site's terms, its unit, and the
/// diagnostic family.
/// A vehicle limit's check reads its row of the table.
fn describe(c: Check) -> (&'static str, &'static str, &'static str) {
    if let Some(row) = crate::limits::VehicleLimit::of_check(c.name()) {
        return (row.name(), row.unit_symbol(), row.quantity);
    }
    match c {
        Check::Separation
        | Check::Speed
        | Check::HorizontalSpeed
        | Check::Climb
        | Check::Descent
        | Check::Acceleration
        | Check::VerticalAcceleration
        | Check::Jerk => ("a vehicle limit", "", "value"),
        Check::Clearance => ("the vehicles' volumes plus margin", "", "clearance ratio"),
        Check::MinAltitude => ("min_altitude", "m", "altitude"),
        Check::MaxAltitude => ("max_altitude", "m", "altitude"),
        Check::NavAltitude => ("min_nav_altitude", "m/s", "horizontal speed below the navigation altitude"),
        Check::Geofence => ("the geofence", "m", "distance outside"),
        Check::KeepOut => ("the keep-out volume", "m", "distance inside"),
        Check::Audience => ("audience_distance", "m", "distance from the audience"),
    }
}

fn fmt(x: f64) -> String {
    crate::text::fmt_num((x * 1000.0).round() / 1000.0)
}

/// One diagnostic per check and move: the worst violation, with how many
/// others the move has.
#[must_use]
pub fn diagnose(show: &ir::Show, plan: &Plan, v: &Verification, keys: &[Vec<usize>]) -> Vec<VerifyError> {
    // Worst per (family, keyframes).
    let family = Family::of;
    let severity = |x: &Violation| match x.check {
        Check::Separation | Check::Clearance | Check::MinAltitude => (x.limit - x.value) / x.limit.abs().max(1e-9),
        Check::Geofence => x.value,
        Check::KeepOut => -x.value,
        Check::Audience => x.limit - x.value,
        _ => (x.value - x.limit) / x.limit.abs().max(1e-9),
    };
    // A velocity jump (an infinite acceleration at a join) is spoken of by
    // how much the velocity changes, and listed apart from the pieces whose
    // own acceleration breaks the limit, as `showc verify` lists them.
    let jump = |x: &Violation| {
        (x.check == Check::Acceleration && x.value.is_infinite()).then(|| {
            v.jumps
                .iter()
                .find(|j| x.vehicles.first() == Some(&j.drone) && j.t_s == x.t_s)
                .map_or(f64::INFINITY, |j| j.dv)
        })
    };
    let rank = |x: &Violation| jump(x).unwrap_or_else(|| severity(x));
    // family, keys, a jump, worst index, count
    let mut groups: Vec<(Family, Vec<usize>, bool, usize, usize)> = vec![];
    for (n, x) in v.violations.iter().enumerate() {
        let k = keys.get(n).cloned().unwrap_or_default();
        let f = family(x.check);
        let j = jump(x).is_some();
        match groups.iter_mut().find(|g| g.0 == f && g.1 == k && g.2 == j) {
            Some(g) => {
                g.4 += 1;
                if rank(x) > rank(&v.violations[g.3]) {
                    g.3 = n;
                }
            }
            None => groups.push((f, k, j, n, 1)),
        }
    }
    let kfs = &show.timeline.keyframes;
    groups
        .into_iter()
        .map(|(f, k, _, n, count)| {
            let x = &v.violations[n];
            let (limit_name, unit, what) = describe(x.check);
            let show_t = x.t_s - plan.show_start();
            let place = match k.as_slice() {
                [a, b] => format!("in the move from {} into {}", kfs[*a].label(), kfs[*b].label()),
                [a] if show_t < kfs[*a].time => format!("during the takeoff, before {}", kfs[*a].label()),
                [a] if show_t > kfs[*a].time + kfs[*a].hold + 1e-9 => {
                    format!("during the landing, after {}", kfs[*a].label())
                }
                [a] => format!("at {}", kfs[*a].label()),
                _ => String::new(),
            };
            let who = match x.vehicles.as_slice() {
                [i, j] => format!("vehicles {i} and {j}"),
                [i] => format!("vehicle {i}"),
                _ => "the fleet".into(),
            };
            let value = match x.check {
                _ if let Some(dv) = jump(x) => format!(
                    "changes velocity at once, by {} m/s at a join of its trajectory (an unbounded acceleration)",
                    fmt(dv)
                ),
                Check::Separation => format!("come {} m apart (centre to centre)", fmt(x.value)),
                Check::Clearance => format!(
                    "come closer than their volumes and margin allow (clearance ratio {}, below 1)",
                    fmt(x.value)
                ),
                Check::MinAltitude => format!("is at {} m", fmt(x.value)),
                Check::MaxAltitude => format!("is at {} m", fmt(x.value)),
                Check::NavAltitude => format!("moves horizontally at {} m/s", fmt(x.value)),
                Check::Geofence => format!("is {} m outside geofence {}", fmt(x.value), x.fence.unwrap_or(0) + 1),
                Check::KeepOut => format!(
                    "is {} m inside keep-out volume {}",
                    fmt(-x.value),
                    x.fence.unwrap_or(0) + 1
                ),
                Check::Audience => format!(
                    "comes within {} m of the audience of viewpoint {}",
                    fmt(x.value.max(0.0)),
                    x.fence.and_then(|k| show.viewpoints.get(k)).map_or("?", |v| v.name.as_str())
                ),
                _ => format!("reaches {} {unit} of {what}", fmt(x.value)),
            };
            let against = match x.check {
                Check::Clearance => String::new(),
                Check::Geofence | Check::KeepOut => String::new(),
                Check::Audience => format!(" (horizontally), nearer than the site's audience_distance of {} m", fmt(x.limit)),
                Check::NavAltitude => format!(
                    " below the site's min_nav_altitude of {} m (only vertical moves, up to {} m/s across, are allowed there)",
                    fmt(show.site.min_nav_altitude),
                    fmt(x.limit)
                ),
                Check::MinAltitude | Check::MaxAltitude => format!(", beyond the site's {limit_name} of {} m", fmt(x.limit)),
                _ => format!(", beyond the fleet's {limit_name} of {} {unit}", fmt(x.limit)),
            };
            let others = if count > 1 { format!(" ({} more in this move)", count - 1) } else { String::new() };
            let between =
                if x.from_s < x.to_s { format!(", between {} s and {} s", fmt(x.from_s), fmt(x.to_s)) } else { String::new() };
            let message = format!(
                "{who} {value} at {} s (show time {} s{between}){against}, {place}{others}",
                fmt(x.t_s),
                fmt(show_t),
            );
            let (span, label, from) = match k.as_slice() {
                [a, b] => (kfs[*b].span, "here".to_string(), Some(kfs[*a].span)),
                [a] => (kfs[*a].span, "here".to_string(), None),
                _ => (show.spans.fleet, "this fleet".to_string(), None),
            };
            let help = match f {
                Family::Separation => "showc could not move the two apart within the vehicles' limits: give this move more time (move the keyframe later), use fewer vehicles, or make the shapes larger",
                Family::Speed | Family::Acceleration => "give this move more time (move the keyframe later), or raise the limit if the vehicles can fly it",
                Family::Altitude => "move or scale the shape so that it stays within the site's altitudes",
                Family::NavAltitude => "below min_nav_altitude vehicles may only climb or descend, and showc flies its own takeoff and landing vertically: keep the shapes above min_nav_altitude (raise this one, or lower min_nav_altitude)",
                Family::Geofence => "move or scale the shape so that it stays inside the geofence",
                Family::KeepOut if k.len() == 2 => "the vehicles fly from one keyframe to the next in a smooth, nearly straight path, which crosses the volume: add a keyframe between them whose shape is beside or above the volume, to lead the fleet around it",
                Family::KeepOut => "move or scale the shape so that it stays out of the keep-out volume",
                Family::Audience if k.len() == 2 => "the move between these keyframes comes too near the audience: add a keyframe between them whose shape is further away, or move the shapes away from the audience",
                Family::Audience => "move or scale the shape so that it stays the site's audience_distance from every audience",
            }
            .to_string();
            let from = match f {
                Family::Geofence => x.fence.and_then(|i| show.site.geofence.get(i)).map(|g| g.span),
                Family::KeepOut => x.fence.and_then(|i| show.site.keep_out.get(i)).map(|g| g.span),
                Family::Audience => x.fence.and_then(|i| show.viewpoints.get(i)).map(|g| g.span),
                _ => from,
            };
            let held = matches!(k.as_slice(), [a] if show_t >= kfs[*a].time - 1e-9 && show_t <= kfs[*a].time + kfs[*a].hold + 1e-9);
            let mut e = VerifyError { family: f, what: message, span, label, from, help, suggestions: vec![] };
            if let Some(&i) = x.vehicles.first() {
                // A vehicle outside the fence on its pad: the pads are to blame.
                if x.check == Check::Geofence
                    && let Some(fence) = x.fence.and_then(|n| show.site.geofence.get(n))
                    && let Some(pad) = plan.tracks.get(i).and_then(|t| t.positions.first())
                    && outside(fence, [pad[0], pad[1]]).0 > 1e-6
                {
                    let (d, _) = outside(fence, [pad[0], pad[1]]);
                    e.what = format!(
                        "the launch pad of vehicle {i}, at ({} m, {} m), is {} m outside geofence {}: its takeoff starts outside the fence",
                        fmt(pad[0]),
                        fmt(pad[1]),
                        fmt(d),
                        x.fence.unwrap_or(0) + 1
                    );
                    e.span = show.spans.launch.unwrap_or(show.spans.fleet);
                    e.label = "these pads".into();
                    e.help = "move the launch layout (its `at`) or make it smaller so that every pad is inside the geofence, or widen the geofence".into();
                } else if x.check == Check::NavAltitude
                    && let [a] = k.as_slice()
                    && let Some((text, dz)) = raise_fix(show, plan, *a)
                {
                    e.help = format!(
                        "below min_nav_altitude vehicles may only climb or descend, and showc flies its own takeoff and landing vertically: raise this shape by {} m so that all of it is above min_nav_altitude (the suggested edit), or lower min_nav_altitude",
                        fmt(dz)
                    );
                    e.suggestions = text;
                } else if held && let [a] = k.as_slice() {
                    let fix = shift_fix(show, plan, x, i, *a);
                    if let Some((text, shift)) = fix {
                        e.help = format!(
                            "move the shape by ({} m, {} m, {} m) so that it stays {} (the suggested edit appends the move to its placement; a shape moved elsewhere may meet another check), or scale it",
                            fmt(shift[0]),
                            fmt(shift[1]),
                            fmt(shift[2]),
                            match f {
                                Family::Geofence => "inside the geofence",
                                Family::KeepOut => "out of the keep-out volume",
                                Family::Audience => "the site's audience_distance from the audience",
                                _ => "within the site's altitudes",
                            }
                        );
                        e.suggestions = text;
                    }
                }
            }
            e
        })
        .collect()
}

/// Where the repair stopped at its budget with pairs still too close, the
/// separation diagnostics say so, and name every pair left (the first
/// dozen, and how many more).
fn stopped_short(diagnostics: &mut [VerifyError], report: &repair::Report, v: &Verification) {
    let Some(because) = report.stopped_because() else { return };
    let mut left: Vec<[usize; 2]> = v
        .violations
        .iter()
        .filter(|x| matches!(x.check, Check::Separation | Check::Clearance))
        .filter_map(|x| match x.vehicles.as_slice() {
            [i, j] => Some([*i, *j]),
            _ => None,
        })
        .collect();
    left.sort_unstable();
    left.dedup();
    let shown: Vec<String> = left.iter().take(12).map(|[i, j]| format!("{i}–{j}")).collect();
    let more = if left.len() > 12 { format!(" and {} more", left.len() - 12) } else { String::new() };
    let note = format!(
        "; {because}, leaving {} pair{} too close: {}{more}",
        left.len(),
        if left.len() == 1 { "" } else { "s" },
        shown.join(", ")
    );
    for d in diagnostics.iter_mut().filter(|d| d.family == Family::Separation) {
        d.what.push_str(&note);
    }
}

/// How far `p` is outside the convex `fence` (≤ 0 inside) and the outward
/// unit normal of the edge it is furthest beyond.
fn outside(fence: &ir::Fence, p: [f64; 2]) -> (f64, [f64; 2]) {
    let n = fence.points.len();
    let mut worst = (f64::NEG_INFINITY, [0.0, 0.0]);
    for k in 0..n {
        let (a, b) = (fence.points[k], fence.points[(k + 1) % n]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = ex.hypot(ey);
        if len <= 1e-12 {
            continue;
        }
        // Counter-clockwise corners: the outside is to the right of each edge.
        let normal = [ey / len, -ex / len];
        let d = (p[0] - a[0]) * normal[0] + (p[1] - a[1]) * normal[1];
        if d > worst.0 {
            worst = (d, normal);
        }
    }
    worst
}

/// The move of the keyframe's only shape that clears an altitude or
/// geofence violation at a hold: the amount beyond the limit plus 0.1 m,
/// rounded up to 0.1 m, as a suggestion that appends `at (…)` to the
/// placement (a world translation, whatever the modifiers before it).
/// `None` for a keyframe of several shapes (which one to move is the
/// designer's choice) or another check.
fn shift_fix(
    show: &ir::Show,
    plan: &Plan,
    x: &Violation,
    vehicle: usize,
    key: usize,
) -> Option<(Vec<crate::diag::Suggestion>, [f64; 3])> {
    let kf = show.timeline.keyframes.get(key)?;
    let [actor] = kf.actors.as_slice() else { return None };
    let up = clearing;
    let shift = match x.check {
        Check::MaxAltitude => [0.0, 0.0, -up(x.value - x.limit)],
        Check::MinAltitude => [0.0, 0.0, up(x.limit - x.value)],
        Check::Geofence => {
            let fence = show.site.geofence.get(x.fence?)?;
            let track = plan.tracks.get(vehicle)?;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let k = ((x.t_s / plan.frame_period).round().max(0.0) as usize).min(track.positions.len().checked_sub(1)?);
            let p = track.positions[k];
            let (_, normal) = outside(fence, [p[0], p[1]]);
            let d = up(x.value);
            [-normal[0] * d, -normal[1] * d, 0.0]
        }
        Check::KeepOut | Check::Audience => {
            let track = plan.tracks.get(vehicle)?;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let k = ((x.t_s / plan.frame_period).round().max(0.0) as usize).min(track.positions.len().checked_sub(1)?);
            let here = track.positions[k];
            let all: Vec<[f64; 3]> = plan.tracks.iter().filter_map(|t| t.positions.get(k).copied()).collect();
            let lim = limits(show);
            if x.check == Check::KeepOut {
                let ko = lim.keep_out.get(x.fence?)?;
                clearing_shift(&all, &|p| ko.clearance(p), 0.0, away_from(&ko.region, here, true))?
            } else {
                let (audiences, d) = lim.audience.as_ref()?;
                let r = audiences.get(x.fence?)?;
                clearing_shift(&all, &|p| r.signed_distance([p[0], p[1]]), *d, away_from(r, here, false))?
            }
        }
        _ => return None,
    };
    Some((move_edit(actor, shift), shift))
}

/// The edit that appends the move `shift` (m, to 0.1 m) to `actor`'s
/// placement: a world translation, whatever the modifiers before it.
fn move_edit(actor: &ir::Actor, shift: [f64; 3]) -> Vec<crate::diag::Suggestion> {
    let r = |v: f64| {
        let v = (v * 10.0).round() / 10.0;
        crate::text::fmt_num(if v == 0.0 { 0.0 } else { v })
    };
    let text = format!(" at ({} m, {} m, {} m)", r(shift[0]), r(shift[1]), r(shift[2]));
    let end = crate::source::Span::new(actor.span.end, actor.span.end);
    vec![crate::diag::Suggestion::insert(end, crate::diag::Anchor::Replace, text)]
}

/// The amount a shape moves to clear a limit it is `d` beyond: `d` plus
/// 0.1 m, rounded up to 0.1 m.
fn clearing(d: f64) -> f64 {
    ((d + 0.1) * 10.0 - 1e-9).ceil() / 10.0
}

/// The goals of every held keyframe against the site, as soon as the goals
/// pass has made them: a held formation's vehicles stay at its goals, so a
/// goal above `max_altitude` or outside a geofence (beyond the
/// verification's tolerances) is a violation the verification would report
/// after planning the whole flight. One diagnostic per keyframe and
/// family (the verification's codes), at the worst goal, with the move
/// that clears it for a keyframe of one shape.
#[must_use]
pub fn goals_on_site(show: &ir::Show, goals: &crate::goals::Goals) -> Vec<VerifyError> {
    let kfs = &show.timeline.keyframes;
    let ceiling = show.site.max_altitude;
    // The site's keep-out volumes and audiences, made once for every hold.
    let lim = limits(show);
    let mut out = vec![];
    for (k, kf) in kfs.iter().enumerate() {
        let Some(i) = show.timeline.frames.iter().position(|f| f.keyframe == k && f.toward.is_none() && f.hold) else {
            continue;
        };
        let Some(g) = goals.frames.get(i) else { continue };
        let t = fmt(g.time);
        let one = match kf.actors.as_slice() {
            [actor] => Some(actor),
            _ => None,
        };
        let top = g.positions.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max);
        if top > ceiling + fleet::tolerance(ceiling) {
            let dz = clearing(top - ceiling);
            let (help, suggestions) = match one {
                Some(a) => (
                    format!(
                        "move the shape by (0 m, 0 m, -{} m) so that it stays within the site's altitudes (the suggested edit appends the move to its placement; a shape moved elsewhere may meet another check), or scale it",
                        fmt(dz)
                    ),
                    move_edit(a, [0.0, 0.0, -dz]),
                ),
                None => (
                    format!(
                        "lower or scale the shapes by at least {} m so that they stay within the site's altitudes",
                        fmt(dz)
                    ),
                    vec![],
                ),
            };
            out.push(VerifyError {
                family: Family::Altitude,
                what: format!(
                    "the goals of {} reach {} m at show time {t} s, beyond the site's max_altitude of {} m (found by the goals pass, before the trajectories are planned)",
                    kf.label(),
                    fmt(top),
                    fmt(ceiling)
                ),
                span: kf.span,
                label: "here".into(),
                from: None,
                help,
                suggestions,
            });
        }
        for (n, fence) in show.site.geofence.iter().enumerate() {
            let ccw = ir::Fence { points: counter_clockwise(&fence.points), span: fence.span };
            let worst = g
                .positions
                .iter()
                .map(|p| outside(&ccw, [p[0], p[1]]))
                .fold((f64::NEG_INFINITY, [0.0, 0.0]), |a, b| if b.0 > a.0 { b } else { a });
            if worst.0 <= fleet::FENCE_TOL {
                continue;
            }
            let d = clearing(worst.0);
            let shift = [-worst.1[0] * d, -worst.1[1] * d, 0.0];
            let (help, suggestions) = match one {
                Some(a) => (
                    format!(
                        "move the shape by ({} m, {} m, 0 m) so that it stays inside the geofence (the suggested edit appends the move to its placement; a shape moved elsewhere may meet another check), or scale it",
                        fmt((shift[0] * 10.0).round() / 10.0),
                        fmt((shift[1] * 10.0).round() / 10.0)
                    ),
                    move_edit(a, shift),
                ),
                None => (
                    format!("move or scale the shapes by at least {} m so that they stay inside the geofence", fmt(d)),
                    vec![],
                ),
            };
            out.push(VerifyError {
                family: Family::Geofence,
                what: format!(
                    "a goal of {} is {} m outside geofence {} at show time {t} s (found by the goals pass, before the trajectories are planned)",
                    kf.label(),
                    fmt(worst.0),
                    n + 1
                ),
                span: kf.span,
                label: "here".into(),
                from: Some(fence.span),
                help,
                suggestions,
            });
        }
        out.extend(zones_on_hold(show, &lim, kf, &g.positions, g.time));
    }
    out
}

/// The keep-out volumes and audiences against the goals of a held
/// keyframe (at show time `t`): one diagnostic per volume or audience, at
/// the worst goal, with the move that clears every goal for a keyframe of
/// one shape.
fn zones_on_hold(show: &ir::Show, lim: &Limits, kf: &ir::Keyframe, goals: &[[f64; 3]], t: f64) -> Vec<VerifyError> {
    let mut out = vec![];
    let one = match kf.actors.as_slice() {
        [actor] => Some(actor),
        _ => None,
    };
    let mut zone = |family: Family,
                    clear: &dyn Fn([f64; 3]) -> f64,
                    need: f64,
                    away: &dyn Fn([f64; 3]) -> [f64; 3],
                    what: String,
                    from: Span| {
        let worst =
            goals.iter().map(|&p| (clear(p), p)).fold((f64::INFINITY, [0.0; 3]), |a, b| if b.0 < a.0 { b } else { a });
        if worst.0 >= need - fleet::FENCE_TOL {
            return;
        }
        let fix = one.and_then(|a| clearing_shift(goals, clear, need, away(worst.1)).map(|s| (a, s)));
        let (help, suggestions) = match fix {
            Some((a, shift)) => (
                format!(
                    "move the shape by ({} m, {} m, {} m) so that it stays {} (the suggested edit appends the move to its placement; a shape moved elsewhere may meet another check), or scale it",
                    fmt(shift[0]),
                    fmt(shift[1]),
                    fmt(shift[2]),
                    if family == Family::KeepOut {
                        "out of the keep-out volume"
                    } else {
                        "the site's audience_distance from the audience"
                    },
                ),
                move_edit(a, shift),
            ),
            None => (
                format!(
                    "move or scale the shapes so that they stay {}",
                    if family == Family::KeepOut {
                        "out of the keep-out volume"
                    } else {
                        "the site's audience_distance from the audience"
                    }
                ),
                vec![],
            ),
        };
        out.push(VerifyError {
            family,
            what: format!(
                "a goal of {} {what} at show time {} s (found by the goals pass, before the trajectories are planned)",
                kf.label(),
                fmt(t)
            ),
            span: kf.span,
            label: "here".into(),
            from: Some(from),
            help,
            suggestions,
        });
    };
    for (n, (ko, ir_ko)) in lim.keep_out.iter().zip(&show.site.keep_out).enumerate() {
        let clear = |p: [f64; 3]| ko.clearance(p);
        let away = |p: [f64; 3]| away_from(&ko.region, p, true);
        let depth = goals.iter().map(|&p| -ko.clearance(p)).fold(f64::NEG_INFINITY, f64::max);
        zone(
            Family::KeepOut,
            &clear,
            0.0,
            &away,
            format!("is {} m inside keep-out volume {}", fmt(depth), n + 1),
            ir_ko.span,
        );
    }
    if let Some((audiences, d)) = &lim.audience {
        for (region, vp) in audiences.iter().zip(&show.viewpoints) {
            let clear = |p: [f64; 3]| region.signed_distance([p[0], p[1]]);
            let away = |p: [f64; 3]| away_from(region, p, false);
            let near = goals.iter().map(|&p| clear(p)).fold(f64::INFINITY, f64::min);
            zone(
                Family::Audience,
                &clear,
                *d,
                &away,
                format!(
                    "is {} m from the audience of viewpoint {} (horizontally), nearer than the site's audience_distance of {} m",
                    fmt(near.max(0.0)),
                    vp.name,
                    fmt(*d)
                ),
                vp.span,
            );
        }
    }
    out
}

/// The horizontal unit direction that takes `p` away from `region`: from
/// the region's nearest boundary point to `p` outside it, the other way
/// inside (`inside_out`: a point inside a polygon leaves by its nearest
/// edge).
fn away_from(region: &zones::Region, p: [f64; 3], inside_out: bool) -> [f64; 3] {
    let q = region.nearest([p[0], p[1]]);
    let (mut dx, mut dy) = (p[0] - q[0], p[1] - q[1]);
    if inside_out && region.contains([p[0], p[1]]) {
        (dx, dy) = (-dx, -dy);
    }
    let len = dx.hypot(dy);
    if len < 1e-9 {
        // On the boundary (or at a point audience): away from the
        // corners' centre.
        let c = region.corners();
        #[allow(clippy::cast_precision_loss)]
        let n = c.len().max(1) as f64;
        let (cx, cy) = (c.iter().map(|c| c[0]).sum::<f64>() / n, c.iter().map(|c| c[1]).sum::<f64>() / n);
        let (ex, ey) = (p[0] - cx, p[1] - cy);
        let l = ex.hypot(ey);
        return if l < 1e-9 { [1.0, 0.0, 0.0] } else { [ex / l, ey / l, 0.0] };
    }
    [dx / len, dy / len, 0.0]
}

/// The move along `dir` (a unit vector), as [`move_edit`] writes it (each
/// part to 0.1 m), after which every point keeps `clear(p) ≥ need` with
/// 0.05 m to spare; `None` if no move within 10 km does.
fn clearing_shift(points: &[[f64; 3]], clear: &dyn Fn([f64; 3]) -> f64, need: f64, dir: [f64; 3]) -> Option<[f64; 3]> {
    let rounded = |s: f64| dir.map(|d| (d * s * 10.0).round() / 10.0);
    let deficit = |shift: [f64; 3]| {
        points
            .iter()
            .map(|p| need + 0.05 - clear([p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]]))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let mut s = 0.0;
    for _ in 0..2000 {
        let shift = rounded(s);
        let d = deficit(shift);
        if d <= 0.0 && s > 0.0 {
            return Some(shift);
        }
        s += d.max(0.1);
        if s > 10_000.0 {
            return None;
        }
    }
    None
}

/// Raises the keyframe's only shape so that its lowest goal is 0.5 m above
/// min_nav_altitude (rounded up to 0.1 m).
fn raise_fix(show: &ir::Show, plan: &Plan, key: usize) -> Option<(Vec<crate::diag::Suggestion>, f64)> {
    let kf = show.timeline.keyframes.get(key)?;
    let [actor] = kf.actors.as_slice() else { return None };
    let f = show.timeline.frames.iter().position(|f| f.keyframe == key && f.toward.is_none())?;
    let k = plan.show_frame0 + f;
    let low = plan
        .tracks
        .iter()
        .filter(|t| matches!(t.roles.get(k), Some(crate::assign::Role::Draw)))
        .filter_map(|t| t.positions.get(k).map(|p| p[2]))
        .fold(f64::INFINITY, f64::min);
    if !low.is_finite() {
        return None;
    }
    let dz = ((show.site.min_nav_altitude + 0.5 - low) * 10.0 - 1e-9).ceil() / 10.0;
    if dz <= 0.0 {
        return None;
    }
    let text = format!(" at (0 m, 0 m, {} m)", crate::text::fmt_num(dz));
    let end = crate::source::Span::new(actor.span.end, actor.span.end);
    Some((vec![crate::diag::Suggestion::insert(end, crate::diag::Anchor::Replace, text)], dz))
}

/// Runs the pass: verifies, repairs what is too close, verifies again.
#[must_use]
pub fn run(show: &ir::Show, plan: &Plan, splines: &Splines, progress: &crate::progress::Progress) -> Outcome {
    let started = std::time::Instant::now();
    let lim = limits(show);
    let height = ground_height(show);
    let (fleet, mut grounds) = grounded_fleet(splines, height);
    let exemptions = exemptions(&grounds, height);
    let mut session = fleet::Session::new(fleet, &lim).observed(progress);
    let first = session.verify_all();
    // Cancelled: no repair, no diagnostic (the pass gives nothing).
    if progress.is_cancelled() {
        let seconds = started.elapsed().as_secs_f64();
        return Outcome { verified: None, repaired: None, diagnostics: vec![], seconds };
    }
    let (verification, exemptions, report, repaired) =
        if first.violations.iter().any(|v| matches!(v.check, Check::Separation | Check::Clearance)) {
            let r = repair::repair(show, plan, splines, first, &mut session, &mut grounds, height, progress);
            (r.verification, r.exemptions.unwrap_or(exemptions), r.report, r.splines)
        } else {
            (first, exemptions, repair::Report::default(), None)
        };
    let keyframes: Vec<Vec<usize>> =
        verification.violations.iter().map(|v| keyframes_around(show, plan, v.t_s)).collect();
    let mut diagnostics = diagnose(show, plan, &verification, &keyframes);
    stopped_short(&mut diagnostics, &report, &verification);
    let seconds = started.elapsed().as_secs_f64();
    Outcome {
        verified: Some(Verified {
            verification,
            exemptions,
            repair: report,
            show_start: plan.show_start(),
            keyframes,
            seconds,
        }),
        repaired,
        diagnostics,
        seconds,
    }
}

/// The most violations listed in `report.json` (all are counted).
pub const REPORT_VIOLATIONS: usize = 1000;

/// `report.json`'s `verification` section (fields in key order): the
/// certified figures, the violations with the keyframes around them, the
/// exempt ground phases and the repair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerificationReport {
    /// The exempt ground phases: takeoff then landing (none when no
    /// vehicle has one).
    pub exemptions: Vec<Exemption>,
    /// The figures of the limits (`max_accel_mps2` … `min_separation_m`),
    /// each `null` when there is none, but the jerk's left out without a
    /// jerk limit.
    #[serde(flatten)]
    pub figures: Figures,
    /// Pairs of vehicles checked.
    pub pairs_checked: usize,
    /// Pairs left out while both were in a ground phase.
    pub pairs_exempt: usize,
    /// Whether every check passed.
    pub passed: bool,
    /// What the repair did.
    pub repair: repair::Report,
    /// The relative tolerance of the certified bounds.
    pub tolerance_rel: f64,
    /// The first [`REPORT_VIOLATIONS`] violations.
    pub violations: Vec<ReportedViolation>,
    /// How many violations there are in all.
    pub violations_total: usize,
}

/// A ground phase left out of some checks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Exemption {
    /// Below this altitude a vehicle is in the phase, m.
    pub below_m: f64,
    /// The checks it is exempt from.
    pub checks: Vec<Check>,
    /// The landing phase: from this flight time on, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_s: Option<f64>,
    /// Which phase.
    pub phase: GroundPhase,
    /// The takeoff phase: until this flight time, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until_s: Option<f64>,
    /// Vehicles with the phase.
    pub vehicles: usize,
    /// Why it is exempt, for people.
    pub why: String,
}

/// A ground phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GroundPhase {
    /// Rising from the pad.
    Takeoff,
    /// Settling onto the landing spot.
    Landing,
}

/// A violation as the report lists it: the [`Violation`] and the keyframes
/// around it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportedViolation {
    /// What.
    pub check: Check,
    /// For geofences: which (0-based, in the order written); `null`
    /// otherwise.
    pub fence: Option<usize>,
    /// The stretch beyond the limit, s.
    pub from_s: f64,
    /// The keyframes around it.
    pub keyframes: Vec<KeyframeRef>,
    /// The limit.
    pub limit: f64,
    /// The worst instant, s.
    pub t_s: f64,
    /// The stretch's end, s.
    pub to_s: f64,
    /// The value at the worst instant.
    pub value: f64,
    /// The vehicle, or the pair.
    pub vehicles: Vec<usize>,
}

/// A keyframe named by a violation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeRef {
    /// Its line in the show.
    pub line: usize,
    /// Its name, if any.
    pub name: Option<String>,
    /// Its show time, s.
    pub show_time_s: f64,
}

/// The report's `verification` section.
#[must_use]
pub fn report(show: &ir::Show, v: &Verified) -> VerificationReport {
    let r = &v.verification;
    let kfs = &show.timeline.keyframes;
    let violations = r
        .violations
        .iter()
        .zip(&v.keyframes)
        .take(REPORT_VIOLATIONS)
        .map(|(x, k)| ReportedViolation {
            check: x.check,
            fence: x.fence,
            from_s: x.from_s,
            keyframes: k
                .iter()
                .map(|&i| KeyframeRef { line: kfs[i].line, name: kfs[i].name.clone(), show_time_s: kfs[i].time })
                .collect(),
            limit: x.limit,
            t_s: x.t_s,
            to_s: x.to_s,
            value: x.value,
            vehicles: x.vehicles.clone(),
        })
        .collect();
    let e = &v.exemptions;
    let ground = vec![Check::MinAltitude, Check::Separation, Check::Clearance];
    let exemptions = if e.vehicles == 0 {
        vec![]
    } else {
        vec![
            Exemption {
                below_m: e.height,
                checks: ground.clone(),
                from_s: None,
                phase: GroundPhase::Takeoff,
                until_s: Some(e.takeoff_until_s),
                vehicles: e.vehicles,
                why: "a vehicle rising from its pad is below the lowest altitude, and beside its neighbours' pads (laid out by the launch layout); pairs are left out only while both are in a ground phase".into(),
            },
            Exemption {
                below_m: e.height,
                checks: ground,
                from_s: Some(e.landing_from_s),
                phase: GroundPhase::Landing,
                until_s: None,
                vehicles: e.vehicles,
                why: "a vehicle settling onto its landing spot, as at takeoff".into(),
            },
        ]
    };
    VerificationReport {
        exemptions,
        figures: r.figures.clone(),
        pairs_checked: r.pairs_checked,
        pairs_exempt: r.pairs_exempt,
        passed: r.passed(),
        repair: v.repair.clone(),
        tolerance_rel: fleet::REL_TOL,
        violations,
        violations_total: r.violations.len(),
    }
}

/// The closest two vehicles come, certified.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    /// The minimum distance, bracketed.
    pub distance: MinDistance,
    /// The two vehicles, lower index first.
    pub vehicles: [usize; 2],
}

/// The certified smallest centre-to-centre distance between any two of the
/// splines (all on the same knots) over the whole flight, looking at pairs
/// whose control-point boxes come within `radius` on a segment: exact to
/// `tol` when the minimum is below `radius`, `None` when no pair comes
/// that close.
#[must_use]
pub fn min_separation(splines: &[Spline], radius: f64, tol: f64) -> Option<Closest> {
    let segments = splines.iter().map(Spline::segments).min().unwrap_or(0);
    let found: Vec<Closest> = (0..segments)
        .into_par_iter()
        .filter_map(|seg| {
            let pieces: Vec<Piece> = splines.iter().map(|s| s.piece(seg)).collect();
            let mut best: Option<Closest> = None;
            for (i, j) in close_pairs(&pieces, radius) {
                let d = min_distance(&pieces[i], &pieces[j], tol);
                if best.is_none_or(|b| d.upper < b.distance.upper) {
                    best = Some(Closest { distance: d, vehicles: [i, j] });
                }
            }
            best
        })
        .collect();
    found.into_iter().fold(None, |acc: Option<Closest>, c| match acc {
        Some(a) if (a.distance.upper, a.vehicles) <= (c.distance.upper, c.vehicles) => Some(a),
        _ => Some(c),
    })
}
