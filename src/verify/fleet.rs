//! The fleet's verification for every t: each vehicle's limits piece by
//! piece, and every pair's separation window by window, over piecewise
//! cubic trajectories of any knot times (this compiler's B-splines, or the
//! lines and Béziers of an imported show).
//!
//! Every check is certified against its limit plus a tolerance
//! ([`REL_TOL`] of the limit): a check that passes is proven for every
//! instant to within it, and a violation names an instant that is beyond
//! the limit (not only a bound that is).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::bezier::{Piece, close_boxes, min_clearance_ratio, min_distance};
use super::figures::{Figures, keep};

/// The tolerance of every check, relative to its limit: 0.01 %.
pub const REL_TOL: f64 = 1e-4;

/// The smallest tolerance of a check (for limits of 0).
pub const ABS_TOL: f64 = 1e-6;

/// How far below the navigation altitude a vehicle may move sideways, m:
/// the trajectory QP may shave a millimetre off the corner where a vehicle
/// turns from its level return to its vertical descent.
pub const NAV_ALTITUDE_TOL: f64 = 0.01;

/// The tolerance of the geofence check, m.
pub const FENCE_TOL: f64 = 1e-4;

/// Where two pieces join, a velocity change above this fraction of the
/// speed (or of 1 m/s, whichever is more) is a jump: the trajectory is not
/// differentiable there and its acceleration unbounded.
pub const JOIN_TOL: f64 = 1e-6;

/// The tolerance of a check against `limit`.
#[must_use]
pub fn tolerance(limit: f64) -> f64 {
    (REL_TOL * limit.abs()).max(ABS_TOL)
}

/// One vehicle's trajectory: contiguous cubic pieces, in time order, each
/// marked when it belongs to a ground phase.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// The pieces.
    pub pieces: Vec<Piece>,
    /// Per piece: a ground phase (rising from the pad or settling onto it).
    pub ground: Vec<bool>,
}

/// Where a ground phase ends and the last one begins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// The takeoff's ground phase ends, s (flight time).
    pub airborne: f64,
    /// The landing's ground phase begins, s.
    pub settling: f64,
}

impl Trajectory {
    /// A trajectory of pieces, none of them a ground phase.
    #[must_use]
    pub fn new(pieces: Vec<Piece>) -> Trajectory {
        let ground = vec![false; pieces.len()];
        Trajectory { pieces, ground }
    }

    /// When it starts, s.
    #[must_use]
    pub fn start(&self) -> f64 {
        self.pieces.first().map_or(0.0, |p| p.t0)
    }

    /// When it ends, s.
    #[must_use]
    pub fn end(&self) -> f64 {
        self.pieces.last().map_or(0.0, |p| p.t1)
    }

    /// Position at flight time `t` (held before the start and after the
    /// end).
    #[must_use]
    pub fn position(&self, t: f64) -> [f64; 3] {
        let Some(first) = self.pieces.first() else { return [0.0; 3] };
        let i = self.pieces.partition_point(|p| p.t1 < t).min(self.pieces.len() - 1);
        let p = if t < first.t0 { first } else { &self.pieces[i] };
        let dt = p.t1 - p.t0;
        let u = if dt > 0.0 { ((t - p.t0) / dt).clamp(0.0, 1.0) } else { 0.0 };
        p.at(u)
    }

    /// Marks the ground phases: from the start until the altitude first
    /// reaches `h`, and from the last instant it is at `h` to the end; the
    /// pieces are split there. `None` (nothing marked) when the vehicle
    /// never reaches `h`.
    pub fn mark_ground(&mut self, h: f64) -> Option<Ground> {
        let first = self.pieces.iter().find_map(|p| p.first_reaching(h))?;
        let last = self.pieces.iter().rev().find_map(|p| p.last_reaching(h))?;
        let mut pieces = Vec::with_capacity(self.pieces.len() + 2);
        let mut ground = Vec::with_capacity(self.pieces.len() + 2);
        for p in &self.pieces {
            let mut cuts = vec![p.t0];
            for c in [first, last] {
                if c > p.t0 && c < p.t1 && !cuts.contains(&c) {
                    cuts.push(c);
                }
            }
            cuts.push(p.t1);
            cuts.sort_by(f64::total_cmp);
            for w in cuts.windows(2) {
                let q = if cuts.len() == 2 { *p } else { p.restrict(w[0], w[1]) };
                let mid = 0.5 * (w[0] + w[1]);
                pieces.push(q);
                ground.push(mid < first || mid > last);
            }
        }
        self.pieces = pieces;
        self.ground = ground;
        Some(Ground { airborne: first, settling: last })
    }
}

/// How far below the ground (z = 0) a vehicle in a ground phase may dip,
/// m: the ground exemption covers vehicles on their pads, not below them.
pub const GROUND_TOLERANCE: f64 = 0.01;

/// How the vehicles' volumes are modelled for the clearance check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Model {
    /// Vertical cylinders: clear when the horizontal distance is at least
    /// `xy` (2r + m) or the vertical one at least `z` (h + m).
    Cylinder {
        /// 2r + m, m.
        xy: f64,
        /// h + m, m.
        z: f64,
    },
    /// Ellipsoids: clear when (d_xy / xy)² + (d_z / z)² ≥ 1.
    Ellipsoid {
        /// Twice the horizontal semi-axis plus the margin, m.
        xy: f64,
        /// Twice the vertical semi-axis plus the margin, m.
        z: f64,
    },
}

impl Model {
    /// Its horizontal and vertical clearance sizes, m.
    #[must_use]
    pub fn sizes(self) -> (f64, f64) {
        match self {
            Model::Cylinder { xy, z } | Model::Ellipsoid { xy, z } => (xy, z),
        }
    }
}

/// The limits a fleet is verified against. All SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// Speed (norm), m/s.
    pub speed: f64,
    /// Horizontal speed, m/s.
    pub horizontal_speed: f64,
    /// Climb rate, m/s.
    pub climb: f64,
    /// Descent rate, m/s.
    pub descent: f64,
    /// Acceleration (norm), m/s².
    pub accel: f64,
    /// Vertical acceleration, m/s².
    pub vertical_accel: f64,
    /// Jerk (norm), m/s³, if the vehicles have a limit.
    pub jerk: Option<f64>,
    /// Lowest altitude outside the ground phases, m.
    pub min_altitude: f64,
    /// Highest altitude, m.
    pub max_altitude: f64,
    /// Below it, vehicles move only vertically, m.
    pub min_nav_altitude: f64,
    /// The horizontal speed allowed below `min_nav_altitude`, m/s (what
    /// "only vertically" tolerates).
    pub nav_speed: f64,
    /// Geofences: convex polygons (x, y), counter-clockwise; a vehicle
    /// must be inside every one.
    pub fences: Vec<Vec<[f64; 2]>>,
    /// Minimum centre-to-centre distance, m.
    pub separation: f64,
    /// The clearance model.
    pub model: Model,
}

/// What a check is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Check {
    /// Centre-to-centre distance.
    Separation,
    /// The vehicles' volumes plus margin.
    Clearance,
    /// Speed (norm).
    Speed,
    /// Horizontal speed.
    HorizontalSpeed,
    /// Climb rate.
    Climb,
    /// Descent rate.
    Descent,
    /// Acceleration (norm).
    Acceleration,
    /// Vertical acceleration.
    VerticalAcceleration,
    /// Jerk (norm).
    Jerk,
    /// Below the lowest altitude.
    MinAltitude,
    /// Above the highest altitude.
    MaxAltitude,
    /// A horizontal move below the navigation altitude.
    NavAltitude,
    /// Outside a geofence.
    Geofence,
}

impl Check {
    /// Its name in reports and messages.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Check::Separation => "separation",
            Check::Clearance => "clearance",
            Check::Speed => "speed",
            Check::HorizontalSpeed => "horizontal_speed",
            Check::Climb => "climb",
            Check::Descent => "descent",
            Check::Acceleration => "acceleration",
            Check::VerticalAcceleration => "vertical_acceleration",
            Check::Jerk => crate::limits::JERK_CHECK,
            Check::MinAltitude => "min_altitude",
            Check::MaxAltitude => "max_altitude",
            Check::NavAltitude => "nav_altitude",
            Check::Geofence => "geofence",
        }
    }
}

/// A measured figure: its worst value over the fleet and flight, where
/// (vehicles) and when. It is also the report's figure object (`limit`,
/// `t_s`, `value`, `vehicles`, fields in key order) wherever a figure has a
/// place and a time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Figure {
    /// The limit (none for figures without one).
    pub limit: Option<f64>,
    /// When, s (flight time).
    pub t_s: f64,
    /// The value reached.
    pub value: f64,
    /// The vehicle, or the pair.
    pub vehicles: Vec<usize>,
}

/// A limit broken: the worst instant of one vehicle's (or pair's)
/// contiguous stretch beyond it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Violation {
    /// What.
    pub check: Check,
    /// The vehicle, or the pair (lower index first).
    pub vehicles: Vec<usize>,
    /// The worst instant, s.
    pub t_s: f64,
    /// The stretch beyond the limit, s: the pieces (or windows) in which
    /// the limit is broken.
    pub from_s: f64,
    /// Its end, s.
    pub to_s: f64,
    /// The value at the worst instant.
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// For geofences: which (0-based, in the order written).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fence: Option<usize>,
}

/// What verification found.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// The worst value of every check that has a figure: the smallest
    /// separation (outside exempt ground phases) and clearance ratio (≥ 1
    /// is clear), the largest speeds, accelerations and jerk (none without
    /// a jerk limit), the lowest altitude outside the ground phases, the
    /// highest, and the smallest distance inside the geofences (negative:
    /// outside).
    pub figures: Figures,
    /// Every limit broken, in time order. A velocity jump is an
    /// acceleration violation of its own (value infinite, at one instant),
    /// never merged with the pieces beside it.
    pub violations: Vec<Violation>,
    /// Every velocity jump at a join, by vehicle and time: what each
    /// infinite acceleration violation is, in m/s.
    pub jumps: Vec<Jump>,
    /// Pairs of pieces whose distance was bounded.
    pub pairs_checked: usize,
    /// Pairs skipped because both vehicles were in a ground phase.
    pub pairs_exempt: usize,
}

impl Verification {
    /// True when no limit is broken.
    #[must_use]
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }
}

/// Violations of one subject and check, merged over contiguous stretches.
struct Stretches {
    open: Option<Violation>,
    done: Vec<Violation>,
}

impl Stretches {
    fn new() -> Stretches {
        Stretches { open: None, done: vec![] }
    }

    /// A piece [t0, t1] whose worst instant `t` is `value` beyond `limit`
    /// (`worse` says which of two values is worse).
    fn add(&mut self, v: Violation, worse: fn(f64, f64) -> bool) {
        if let Some(o) = self.open.as_mut()
            && o.check == v.check
            && o.vehicles == v.vehicles
            && o.fence == v.fence
            && (v.from_s - o.to_s).abs() <= 1e-9 * (1.0 + o.to_s.abs())
        {
            o.to_s = v.to_s;
            if worse(v.value, o.value) {
                o.value = v.value;
                o.t_s = v.t_s;
            }
            return;
        }
        if let Some(o) = self.open.take() {
            self.done.push(o);
        }
        self.open = Some(v);
    }

    fn finish(mut self) -> Vec<Violation> {
        if let Some(o) = self.open.take() {
            self.done.push(o);
        }
        self.done
    }
}

fn greater(a: f64, b: f64) -> bool {
    a > b
}

fn less(a: f64, b: f64) -> bool {
    a < b
}

/// Where a jump of velocity is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum JumpKind {
    /// Where two pieces meet.
    Join,
    /// An airborne trajectory's first instant: it starts moving.
    Start,
    /// An airborne trajectory's last instant: it ends moving.
    End,
}

/// A velocity that changes at once: an unbounded acceleration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Jump {
    /// The vehicle.
    pub drone: usize,
    /// Where.
    pub kind: JumpKind,
    /// When, s.
    pub t_s: f64,
    /// By how much the velocity changes, m/s.
    pub dv: f64,
    /// The altitude there, m.
    pub z: f64,
}

impl Jump {
    /// The acceleration violation it is: infinite, at its instant.
    #[must_use]
    pub fn violation(&self, limit: f64) -> Violation {
        Violation {
            check: Check::Acceleration,
            vehicles: vec![self.drone],
            t_s: self.t_s,
            from_s: self.t_s,
            to_s: self.t_s,
            value: f64::INFINITY,
            limit,
            fence: None,
        }
    }
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// One vehicle's accelerations, each violation once: every velocity jump
/// (at each join, and, above `ground` m, where the trajectory starts or
/// ends moving), and, apart from them, every stretch of contiguous pieces
/// whose own acceleration breaks `limit`, with its worst value. A jump is
/// never merged with the pieces beside it, so a piece that breaks the limit
/// itself is listed with its figure whether or not its ends jump.
#[must_use]
pub fn accelerations(i: usize, pieces: &[Piece], limit: f64, ground: f64) -> (Vec<Jump>, Vec<Violation>) {
    let mut jumps = vec![];
    let mut st = Stretches::new();
    let timed: Vec<&Piece> = pieces.iter().filter(|p| p.t1 - p.t0 > 1e-12).collect();
    let tol = tolerance(limit);
    let mut last: Option<[f64; 3]> = None;
    for p in &timed {
        // A velocity that jumps where two pieces join (straight segments
        // meeting at an angle, say) needs an unbounded acceleration.
        let v0 = p.velocity(0.0);
        if let Some(e) = last {
            let dv = norm3([v0[0] - e[0], v0[1] - e[1], v0[2] - e[2]]);
            if dv > JOIN_TOL * norm3(v0).max(1.0) {
                jumps.push(Jump { drone: i, kind: JumpKind::Join, t_s: p.t0, dv, z: p.at(0.0)[2] });
            }
        }
        last = Some(p.velocity(1.0));
        let ((a, u), _) = p.max_acceleration();
        if a > limit + tol {
            let v = Violation {
                check: Check::Acceleration,
                vehicles: vec![i],
                t_s: p.t0 + u * (p.t1 - p.t0),
                from_s: p.t0,
                to_s: p.t1,
                value: a,
                limit,
                fence: None,
            };
            st.add(v, greater);
        }
    }
    let moving = |v: [f64; 3]| norm3(v) > JOIN_TOL * norm3(v).max(1.0);
    if let (Some(first), Some(end)) = (timed.first(), timed.last()) {
        let (v, z) = (first.velocity(0.0), first.at(0.0)[2]);
        if moving(v) && z > ground {
            jumps.insert(0, Jump { drone: i, kind: JumpKind::Start, t_s: first.t0, dv: norm3(v), z });
        }
        let (v, z) = (end.velocity(1.0), end.at(1.0)[2]);
        if moving(v) && z > ground {
            jumps.push(Jump { drone: i, kind: JumpKind::End, t_s: end.t1, dv: norm3(v), z });
        }
    }
    (jumps, st.finish())
}

/// The figures and violations of one vehicle.
#[derive(Default)]
struct Own {
    figs: Figures,
    violations: Vec<Violation>,
    jumps: Vec<Jump>,
}

/// Outward unit normals and offsets of a counter-clockwise convex polygon's
/// edges: n·p − c > 0 is outside.
fn edges(poly: &[[f64; 2]]) -> Vec<([f64; 2], f64)> {
    let n = poly.len();
    (0..n)
        .filter_map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            (len > 0.0).then(|| {
                let nrm = [dy / len, -dx / len];
                (nrm, nrm[0] * a[0] + nrm[1] * a[1])
            })
        })
        .collect()
}

#[allow(clippy::too_many_lines)]
fn own(i: usize, pieces: &[Piece], ground: &[bool], lim: &Limits, fences: &[Vec<([f64; 2], f64)>]) -> Own {
    let mut o = Own::default();
    // One open stretch per check (and fence): a check broken on consecutive
    // pieces is one violation, whatever other checks do meanwhile.
    let mut st = Stretched::default();
    let subject = vec![i];
    let fig = |value: f64, limit: Option<f64>, t: f64| Figure { value, limit, vehicles: vec![i], t_s: t };
    let viol = |check: Check, p: &Piece, t: f64, value: f64, limit: f64, fence: Option<usize>| Violation {
        check,
        vehicles: subject.clone(),
        t_s: t,
        from_s: p.t0,
        to_s: p.t1,
        value,
        limit,
        fence,
    };
    for (n, p) in pieces.iter().enumerate() {
        // A piece of no duration is a point the pieces around it reach.
        if (p.t1 - p.t0).partial_cmp(&1e-12) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        let ground = ground.get(n).copied().unwrap_or(false);
        let time = |u: f64| p.t0 + u * (p.t1 - p.t0);
        // Maxima of the velocity: speed, horizontal, climb, descent. A piece
        // whose coarse bound is within the limit and below the vehicle's
        // largest value so far can change neither: it is not subdivided.
        let coarse = p.coarse_speeds();
        let maxima: [(Check, f64, &dyn Fn() -> super::bezier::Max); 4] = [
            (Check::Speed, lim.speed, &|| p.max_speed(tolerance(lim.speed) / 4.0)),
            (Check::HorizontalSpeed, lim.horizontal_speed, &|| {
                p.max_horizontal_speed(tolerance(lim.horizontal_speed) / 4.0)
            }),
            (Check::Climb, lim.climb, &|| p.max_vertical_speed(1.0, tolerance(lim.climb) / 4.0)),
            (Check::Descent, lim.descent, &|| p.max_vertical_speed(-1.0, tolerance(lim.descent) / 4.0)),
        ];
        for (n, (check, limit, exact)) in maxima.into_iter().enumerate() {
            let known = o.figs.get(check).map_or(f64::NEG_INFINITY, |x| x.value);
            if coarse[n] <= known && coarse[n] <= limit + tolerance(limit) {
                continue;
            }
            let m = exact();
            o.figs.keep(check, fig(m.lower.max(0.0), Some(limit), time(m.at)));
            if m.upper > limit + tolerance(limit) {
                st.add(viol(check, p, time(m.at), m.lower, limit, None), greater);
            }
        }
        // The acceleration's violations (jumps and stretches) come from
        // `accelerations`, below; the vertical one's from here.
        let ((a, ua), (az, uz)) = p.max_acceleration();
        o.figs.keep(Check::Acceleration, fig(a, Some(lim.accel), time(ua)));
        o.figs.keep(Check::VerticalAcceleration, fig(az, Some(lim.vertical_accel), time(uz)));
        if az > lim.vertical_accel + tolerance(lim.vertical_accel) {
            st.add(viol(Check::VerticalAcceleration, p, time(uz), az, lim.vertical_accel, None), greater);
        }
        // Jerk, where limited: constant on the piece, exact.
        if let Some(limit) = lim.jerk {
            let j = norm3(p.jerk());
            o.figs.keep(Check::Jerk, fig(j, Some(limit), time(0.5)));
            if j > limit + tolerance(limit) {
                st.add(viol(Check::Jerk, p, time(0.5), j, limit, None), greater);
            }
        }
        // Altitude: the highest always, the lowest outside ground phases.
        let (top, bottom) = p.altitude_range(tolerance(lim.max_altitude) / 4.0);
        o.figs.keep(Check::MaxAltitude, fig(top.lower, Some(lim.max_altitude), time(top.at)));
        if top.upper > lim.max_altitude + tolerance(lim.max_altitude) {
            st.add(viol(Check::MaxAltitude, p, time(top.at), top.lower, lim.max_altitude, None), greater);
        }
        if !ground {
            // `bottom` is a maximum of −z: lower is reached, upper bounds.
            o.figs.keep(Check::MinAltitude, fig(bottom.lower, Some(lim.min_altitude), time(bottom.at)));
            if bottom.upper < lim.min_altitude - tolerance(lim.min_altitude) {
                st.add(viol(Check::MinAltitude, p, time(bottom.at), bottom.lower, lim.min_altitude, None), less);
            }
        } else if bottom.upper < -GROUND_TOLERANCE {
            // A ground phase is exempt from `min_altitude` because the
            // vehicle is on (or just above) its pad or spot: never below the
            // ground itself.
            o.figs.keep(Check::MinAltitude, fig(bottom.lower, Some(0.0), time(bottom.at)));
            st.add(viol(Check::MinAltitude, p, time(bottom.at), bottom.lower, 0.0, None), less);
        }
        // Only vertical moves below the navigation altitude.
        let tz = NAV_ALTITUDE_TOL;
        if let Some(m) = p.max_horizontal_speed_below(lim.min_nav_altitude, tz, tolerance(lim.nav_speed) / 4.0)
            && m.upper > lim.nav_speed + tolerance(lim.nav_speed)
        {
            st.add(viol(Check::NavAltitude, p, time(m.at), m.lower, lim.nav_speed, None), greater);
        }
        // Geofences: the largest excursion over every edge.
        for (k, fence) in fences.iter().enumerate() {
            let mut worst = (f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0);
            for &(nrm, c) in fence {
                let m = p.max_outside(nrm, c, FENCE_TOL / 4.0);
                if m.upper > worst.1 {
                    worst = (m.lower, m.upper, m.at);
                }
            }
            if worst.1 == f64::NEG_INFINITY {
                continue;
            }
            o.figs.keep(Check::Geofence, fig(-worst.0, Some(0.0), time(worst.2)));
            if worst.1 > FENCE_TOL {
                st.add(viol(Check::Geofence, p, time(worst.2), worst.0, 0.0, Some(k)), greater);
            }
        }
    }
    o.violations = st.finish();
    // Every jump and every stretch of pieces beyond the limit, each once;
    // a trajectory here starts and ends where it was given (no airborne
    // start or end is judged).
    let (jumps, stretches) = accelerations(i, pieces, lim.accel, f64::INFINITY);
    o.violations.extend(jumps.iter().map(|j| j.violation(lim.accel)));
    o.violations.extend(stretches);
    o.jumps = jumps;
    o
}

/// Stretches by check and fence.
#[derive(Default)]
struct Stretched {
    open: std::collections::BTreeMap<(Check, Option<usize>), Stretches>,
}

impl Stretched {
    fn add(&mut self, v: Violation, worse: fn(f64, f64) -> bool) {
        self.open.entry((v.check, v.fence)).or_insert_with(Stretches::new).add(v, worse);
    }

    fn finish(self) -> Vec<Violation> {
        self.open.into_values().flat_map(Stretches::finish).collect()
    }
}

/// The closest approach of a pair over a window, both metrics.
struct PairResult {
    /// (lower, upper, t, interval start, interval end).
    sep: Option<(f64, f64, f64, f64, f64)>,
    ratio: Option<(f64, f64, f64, f64, f64)>,
}

/// One vehicle's pieces clipped to a window, and their box.
struct Clip {
    pieces: Vec<(Piece, bool)>,
    lo: [f64; 3],
    hi: [f64; 3],
}

fn clip(tr: &Trajectory, a: f64, b: f64) -> Option<Clip> {
    let start = tr.pieces.partition_point(|p| p.t1 <= a);
    let mut pieces = vec![];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (n, p) in tr.pieces.iter().enumerate().skip(start) {
        if p.t0 >= b {
            break;
        }
        let q = p.restrict(a, b);
        if q.t1 - q.t0 <= 0.0 {
            continue;
        }
        let (l, h) = q.bounds();
        for k in 0..3 {
            lo[k] = lo[k].min(l[k]);
            hi[k] = hi[k].max(h[k]);
        }
        pieces.push((q, tr.ground.get(n).copied().unwrap_or(false)));
    }
    (!pieces.is_empty()).then_some(Clip { pieces, lo, hi })
}

/// Scales a piece's axes (for the ellipsoid's metric).
fn scaled(p: &Piece, s: [f64; 3]) -> Piece {
    Piece { ctrl: p.ctrl.map(|c| [c[0] * s[0], c[1] * s[1], c[2] * s[2]]), ..*p }
}

/// The closest approach of two clipped vehicles over a window. A piece
/// pair whose coarse bound (Bernstein coefficients, no subdivision) is
/// already clear of the limit and of the window's best so far (`floor`:
/// distance and ratio) is certified by that bound alone.
fn pair(a: &Clip, b: &Clip, lim: &Limits, floor: (f64, f64), exempt: &mut usize, checked: &mut usize) -> PairResult {
    let mut out = PairResult { sep: None, ratio: None };
    let (xy, z) = lim.model.sizes();
    let tol_sep = tolerance(lim.separation) / 4.0;
    let (mut i, mut j) = (0, 0);
    while i < a.pieces.len() && j < b.pieces.len() {
        let (pa, ga) = &a.pieces[i];
        let (pb, gb) = &b.pieces[j];
        let (s0, s1) = (pa.t0.max(pb.t0), pa.t1.min(pb.t1));
        if s1 > s0 {
            if *ga && *gb {
                *exempt += 1;
            } else {
                *checked += 1;
                let (qa, qb) = (pa.restrict(s0, s1), pb.restrict(s0, s1));
                let best_sep = out.sep.map_or(floor.0, |s| s.1.min(floor.0));
                let clear_sep = (lim.separation - 4.0 * tol_sep).max(best_sep);
                if super::bezier::coarse_distance2(&qa, &qb, [1.0; 3]).sqrt() < clear_sep {
                    let d = min_distance(&qa, &qb, tol_sep);
                    // The smallest lower bound decides; the smallest value
                    // reached (and where) is the figure.
                    let lower = out.sep.map_or(d.lower, |s| s.0.min(d.lower));
                    if out.sep.is_none_or(|s| d.upper < s.1) {
                        out.sep = Some((lower, d.upper, d.t, s0, s1));
                    } else if let Some(s) = out.sep.as_mut() {
                        s.0 = lower;
                    }
                }
                let best_ratio = out.ratio.map_or(floor.1, |s| s.1.min(floor.1));
                let clear_ratio = (1.0 - REL_TOL).max(best_ratio);
                let (coarse, exact) = match lim.model {
                    Model::Cylinder { .. } => (super::bezier::coarse_ratio2(&qa, &qb, xy, z), None),
                    Model::Ellipsoid { .. } => {
                        let s = [1.0 / xy, 1.0 / xy, 1.0 / z];
                        (super::bezier::coarse_distance2(&qa, &qb, s), Some(s))
                    }
                };
                if coarse.sqrt() < clear_ratio {
                    let r = match exact {
                        None => min_clearance_ratio(&qa, &qb, xy, z, REL_TOL / 4.0),
                        Some(s) => min_distance(&scaled(&qa, s), &scaled(&qb, s), REL_TOL / 4.0),
                    };
                    let lower = out.ratio.map_or(r.lower, |s| s.0.min(r.lower));
                    if out.ratio.is_none_or(|s| r.upper < s.1) {
                        out.ratio = Some((lower, r.upper, r.t, s0, s1));
                    } else if let Some(s) = out.ratio.as_mut() {
                        s.0 = lower;
                    }
                }
            }
        }
        if pa.t1 <= pb.t1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// The trajectory held at its first and last positions over [start, end],
/// and how many hold pieces that put before and after it.
fn padded(mut t: Trajectory, start: f64, end: f64) -> (Trajectory, usize, usize) {
    let (Some(first), Some(last)) = (t.pieces.first().copied(), t.pieces.last().copied()) else {
        return (t, 0, 0);
    };
    let (mut lead, mut trail) = (0, 0);
    if first.t0 > start {
        let p = first.ctrl[0];
        let g = t.ground.first().copied().unwrap_or(false);
        t.pieces.insert(0, Piece::line(p, p, start, first.t0));
        t.ground.insert(0, g);
        lead = 1;
    }
    if last.t1 < end {
        let p = last.ctrl[3];
        let g = t.ground.last().copied().unwrap_or(false);
        t.pieces.push(Piece::line(p, p, last.t1, end));
        t.ground.push(g);
        trail = 1;
    }
    (t, lead, trail)
}

/// The pair gap, in units of the larger of the separation and the
/// clearance sizes.
const GAP: f64 = 1.5;

/// The window length for pair checks: the trajectories' typical piece
/// (their median duration), so that a vehicle has one or a few pieces in a
/// window and its box stays tight.
fn window_of(fleet: &[&Trajectory]) -> f64 {
    let mut d: Vec<f64> =
        fleet.iter().flat_map(|t| t.pieces.iter().map(|p| p.t1 - p.t0)).filter(|d| *d > 0.0).collect();
    if d.is_empty() {
        return 1.0;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    m.clamp(1e-3, 60.0)
}

/// Verifies a fleet against its limits, for every t.
#[must_use]
pub fn verify(fleet: &[Trajectory], lim: &Limits) -> Verification {
    Session::new(fleet.to_vec(), lim).verify_all()
}

/// The checks of the vehicles marked in `only` (their own limits, and every
/// pair with one of them), against the whole fleet: what changes when only
/// they have moved. The figures are over those checks alone.
#[must_use]
pub fn verify_only(fleet: &[Trajectory], lim: &Limits, only: &[bool]) -> Verification {
    Session::new(fleet.to_vec(), lim).verify_moved(only)
}

/// The windows the flight is cut into for the pair checks.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Grid {
    start: f64,
    end: f64,
    width: f64,
    windows: usize,
}

impl Grid {
    /// Window `k`'s interval.
    #[allow(clippy::cast_precision_loss)]
    fn window(&self, k: usize) -> (f64, f64) {
        let a = self.start + k as f64 * self.width;
        (a, if k + 1 == self.windows { self.end } else { self.start + (k + 1) as f64 * self.width })
    }

    /// Block `b`'s windows.
    fn block(&self, b: usize) -> std::ops::Range<usize> {
        b * BLOCK..((b + 1) * BLOCK).min(self.windows)
    }

    fn blocks(&self) -> usize {
        self.windows.div_ceil(BLOCK)
    }

    /// Block `b`'s interval.
    fn span(&self, b: usize) -> (f64, f64) {
        let r = self.block(b);
        (self.window(r.start).0, self.window(r.end - 1).1)
    }
}

/// Windows per block of the neighbour index.
const BLOCK: usize = 8;

/// An axis-aligned box.
pub(crate) type Aabb = ([f64; 3], [f64; 3]);

/// Whether two boxes come within `gap` of each other on every axis (what
/// [`close_boxes`] pairs).
pub(crate) fn within(a: &Aabb, b: &Aabb, gap: [f64; 3]) -> bool {
    (0..3).all(|k| b.0[k] <= a.1[k] + gap[k] && a.0[k] <= b.1[k] + gap[k])
}

/// The box of the pieces of `tr` that overlap [a, b) (whole pieces: it holds
/// every piece [`clip`] makes of them).
fn span_box(tr: &Trajectory, a: f64, b: f64) -> Option<Aabb> {
    let start = tr.pieces.partition_point(|p| p.t1 <= a);
    let mut out: Option<Aabb> = None;
    for p in tr.pieces.iter().skip(start) {
        if p.t0 >= b {
            break;
        }
        let (l, h) = p.bounds();
        let o = out.get_or_insert((l, h));
        for k in 0..3 {
            o.0[k] = o.0[k].min(l[k]);
            o.1[k] = o.1[k].max(h[k]);
        }
    }
    out
}

/// Every vehicle's box per block of time, each block's sorted along its
/// widest axis: a vehicle's possible neighbours in a block are found by two
/// binary searches and a scan of the vehicles whose boxes overlap its own
/// along that axis, not by a look at the whole fleet.
#[derive(Clone, Debug)]
pub(crate) struct BoxIndex {
    n: usize,
    /// Block-major: `boxes[b * n + i]`.
    boxes: Vec<Option<Aabb>>,
    /// Per block: the vehicles with a box, by their boxes' low ends.
    order: Vec<Vec<u32>>,
    /// Per block: the axis sorted on, and the widest box along it.
    axis: Vec<(usize, f64)>,
}

impl BoxIndex {
    /// The index of `n` boxes in each of `blocks` blocks, `f(i, b)`.
    pub(crate) fn build(n: usize, blocks: usize, f: &(dyn Fn(usize, usize) -> Option<Aabb> + Sync)) -> BoxIndex {
        type Block = (Vec<Option<Aabb>>, Vec<u32>, (usize, f64));
        let per: Vec<Block> = (0..blocks)
            .into_par_iter()
            .map(|b| {
                let boxes: Vec<Option<Aabb>> = (0..n).map(|i| f(i, b)).collect();
                let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
                for bx in boxes.iter().flatten() {
                    for k in 0..3 {
                        lo[k] = lo[k].min(bx.0[k]);
                        hi[k] = hi[k].max(bx.1[k]);
                    }
                }
                let axis = (0..3).fold(0, |best, k| if hi[k] - lo[k] > hi[best] - lo[best] { k } else { best });
                let width = boxes.iter().flatten().map(|bx| bx.1[axis] - bx.0[axis]).fold(0.0, f64::max);
                #[allow(clippy::cast_possible_truncation)]
                let mut order: Vec<u32> = (0..n).filter(|&i| boxes[i].is_some()).map(|i| i as u32).collect();
                let low = |i: u32| boxes[i as usize].map_or(0.0, |bx| bx.0[axis]);
                order.sort_by(|&a, &b| low(a).total_cmp(&low(b)).then(a.cmp(&b)));
                (boxes, order, (axis, width))
            })
            .collect();
        let mut out = BoxIndex { n, boxes: Vec::with_capacity(n * blocks), order: vec![], axis: vec![] };
        for (boxes, order, axis) in per {
            out.boxes.extend(boxes);
            out.order.push(order);
            out.axis.push(axis);
        }
        out
    }

    /// The box of vehicle `i` in block `b`, as indexed.
    pub(crate) fn get(&self, i: usize, b: usize) -> Option<Aabb> {
        self.boxes.get(b * self.n + i).copied().flatten()
    }

    /// The vehicles whose indexed boxes in block `b` come within `gap` of
    /// `q` (and a hair more, for rounding), in no particular order.
    pub(crate) fn near(&self, b: usize, q: &Aabb, gap: [f64; 3], out: &mut Vec<usize>) {
        let (Some(order), Some(&(axis, width))) = (self.order.get(b), self.axis.get(b)) else { return };
        let gap = gap.map(|g| g + 1e-9 * (1.0 + g));
        let boxes = &self.boxes[b * self.n..(b + 1) * self.n];
        let low = |i: u32| boxes[i as usize].map_or(0.0, |bx| bx.0[axis]);
        let top = q.1[axis] + gap[axis];
        let bottom = q.0[axis] - gap[axis] - width;
        let last = order.partition_point(|&j| low(j) <= top);
        let first = order.partition_point(|&j| low(j) < bottom);
        for &j in &order[first..last.max(first)] {
            if let Some(bx) = &boxes[j as usize]
                && within(bx, q, gap)
            {
                out.push(j as usize);
            }
        }
    }
}

/// A fleet kept for verification: its trajectories (held at their first and
/// last positions over the whole flight), the windows of the pair checks,
/// and an index of where every vehicle is per block of windows. The first
/// [`Session::verify_all`] checks everything; after [`Session::update`]s
/// of a few vehicles, [`Session::verify_moved`] checks what involves them,
/// at a cost that follows them and their neighbours, not the fleet.
#[derive(Clone, Debug)]
pub struct Session<'l> {
    lim: &'l Limits,
    fences: Vec<Vec<([f64; 2], f64)>>,
    /// Padded trajectories, and how many hold pieces were put before and
    /// after each (the vehicle's own checks are of the rest).
    fleet: Vec<(Trajectory, usize, usize)>,
    grid: Option<Grid>,
    gap: [f64; 3],
    index: Option<BoxIndex>,
    /// Per vehicle: its boxes per block since it was last updated (the
    /// index holds the boxes it had when the session began).
    current: std::collections::BTreeMap<usize, Vec<Option<Aabb>>>,
    /// An update no longer fits the windows: everything is checked again.
    stale: bool,
}

impl<'l> Session<'l> {
    /// A session on `fleet` against `lim`.
    #[must_use]
    pub fn new(fleet: Vec<Trajectory>, lim: &'l Limits) -> Session<'l> {
        let fences = lim.fences.iter().map(|f| edges(f)).collect();
        let (xy, z) = lim.model.sizes();
        let gap = [GAP * lim.separation.max(xy), GAP * lim.separation.max(xy), GAP * lim.separation.max(z)];
        let start = fleet.iter().map(Trajectory::start).fold(f64::INFINITY, f64::min);
        let end = fleet.iter().map(Trajectory::end).fold(f64::NEG_INFINITY, f64::max);
        let timed = fleet.len() >= 2 && end > start && end.is_finite() && start.is_finite();
        let fleet: Vec<(Trajectory, usize, usize)> =
            fleet.into_par_iter().map(|t| if timed { padded(t, start, end) } else { (t, 0, 0) }).collect();
        let grid = timed.then(|| {
            let refs: Vec<&Trajectory> = fleet.iter().map(|t| &t.0).collect();
            let width = window_of(&refs);
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let windows = (((end - start) / width).ceil() as usize).max(1);
            Grid { start, end, width, windows }
        });
        Session { lim, fences, fleet, grid, gap, index: None, current: std::collections::BTreeMap::new(), stale: false }
    }

    /// The limits checked.
    #[must_use]
    pub fn limits(&self) -> &'l Limits {
        self.lim
    }

    /// The trajectories (held over the whole flight).
    #[must_use]
    pub fn trajectory(&self, i: usize) -> Option<&Trajectory> {
        self.fleet.get(i).map(|t| &t.0)
    }

    /// Vehicle `i` now flies `t`.
    pub fn update(&mut self, i: usize, t: Trajectory) {
        let Some(slot) = self.fleet.get_mut(i) else { return };
        let Some(grid) = self.grid else {
            *slot = (t, 0, 0);
            return;
        };
        if t.start() < grid.start || t.end() > grid.end {
            self.stale = true;
        }
        *slot = padded(t, grid.start, grid.end);
        let tr = &slot.0;
        let boxes = (0..grid.blocks())
            .map(|b| {
                let (a, z) = grid.span(b);
                span_box(tr, a, z)
            })
            .collect();
        self.current.insert(i, boxes);
    }

    /// Checks the whole fleet (and indexes it for later partial checks).
    pub fn verify_all(&mut self) -> Verification {
        if let Some(grid) = self.grid.filter(|_| self.index.is_none() || self.stale) {
            let fleet = &self.fleet;
            self.index = Some(BoxIndex::build(fleet.len(), grid.blocks(), &|i, b| {
                let (a, z) = grid.span(b);
                span_box(&fleet[i].0, a, z)
            }));
            self.current.clear();
            self.stale = false;
        }
        self.check(None)
    }

    /// The checks of the vehicles marked in `moved` (their own limits, and
    /// every pair with one of them), against the whole fleet as it flies
    /// now: exactly the violations a whole check finds that involve them.
    /// The figures are over those checks alone.
    #[must_use]
    pub fn verify_moved(&self, moved: &[bool]) -> Verification {
        self.check(Some(moved))
    }

    #[allow(clippy::too_many_lines)]
    fn check(&self, only: Option<&[bool]>) -> Verification {
        let marked = |i: usize| only.is_none_or(|m| m.get(i).copied().unwrap_or(false));
        let lim = self.lim;
        let owns: Vec<Own> = self
            .fleet
            .par_iter()
            .enumerate()
            .map(|(i, (t, lead, trail))| {
                if marked(i) {
                    let n = t.pieces.len() - trail;
                    let ground = t.ground.get(*lead..n.min(t.ground.len())).unwrap_or(&[]);
                    own(i, &t.pieces[*lead..n], ground, lim, &self.fences)
                } else {
                    Own::default()
                }
            })
            .collect();
        let mut out = Verification::default();
        let mut violations = vec![];
        for o in owns {
            out.figures.merge(o.figs);
            violations.extend(o.violations);
            out.jumps.extend(o.jumps);
        }
        // Pairs, window by window. The gap prunes pairs that cannot come
        // within the separation or touch; a pair beyond it is clear by at
        // least the gap, so the figures are exact below it (above it, they
        // are the closest of the pairs within the gap, or none).
        if let Some(grid) = self.grid {
            let partial = match (only, &self.index) {
                (Some(m), Some(index)) if !self.stale => Some((m, index)),
                _ => None,
            };
            let per: Vec<Found> = match partial {
                // Block by block: the pairs of a moved vehicle are among the
                // vehicles whose boxes come near its box over the block;
                // each window then pairs those whose clips come within the
                // gap, as the whole check would.
                Some((moved, index)) => (0..grid.blocks())
                    .into_par_iter()
                    .flat_map_iter(|b| {
                        let pairs = self.candidates(index, b, moved);
                        let mut involved: Vec<usize> = pairs.iter().flat_map(|&(i, j)| [i, j]).collect();
                        involved.sort_unstable();
                        involved.dedup();
                        grid.block(b)
                            .map(|k| {
                                let (a, z) = grid.window(k);
                                let clips: Vec<Option<Clip>> =
                                    involved.iter().map(|&i| clip(&self.fleet[i].0, a, z)).collect();
                                let at = |i: usize| involved.binary_search(&i).ok().and_then(|n| clips[n].as_ref());
                                let close = pairs.iter().copied().filter(|&(i, j)| match (at(i), at(j)) {
                                    (Some(ci), Some(cj)) => within(&(ci.lo, ci.hi), &(cj.lo, cj.hi), self.gap),
                                    _ => false,
                                });
                                window_pairs(close, &at, lim)
                            })
                            .collect::<Vec<Found>>()
                    })
                    .collect(),
                None => (0..grid.windows)
                    .into_par_iter()
                    .map(|k| {
                        let (a, b) = grid.window(k);
                        let clips: Vec<Option<Clip>> = self.fleet.iter().map(|t| clip(&t.0, a, b)).collect();
                        let boxes: Vec<Option<Aabb>> = clips.iter().map(|c| c.as_ref().map(|c| (c.lo, c.hi))).collect();
                        let close = close_boxes(&boxes, self.gap).into_iter().filter(|&(i, j)| marked(i) || marked(j));
                        window_pairs(close, &|i: usize| clips[i].as_ref(), lim)
                    })
                    .collect(),
            };
            let mut sep = vec![];
            let mut clr = vec![];
            let (mut sep_f, mut clr_f) = (None, None);
            let (mut exempt, mut checked) = (0, 0);
            for (sv, cv, sf, cf, e, c) in per {
                sep.extend(sv);
                clr.extend(cv);
                if let Some(f) = sf {
                    keep(&mut sep_f, f, false);
                }
                if let Some(f) = cf {
                    keep(&mut clr_f, f, false);
                }
                exempt += e;
                checked += c;
            }
            out.figures.set(Check::Separation, sep_f);
            out.figures.set(Check::Clearance, clr_f);
            out.pairs_checked = checked;
            out.pairs_exempt = exempt;
            // Window by window, merged per pair over contiguous windows.
            for mut list in [sep, clr] {
                list.sort_by(|a, b| a.vehicles.cmp(&b.vehicles).then(a.from_s.total_cmp(&b.from_s)));
                let mut st = Stretches::new();
                for v in list {
                    st.add(v, less);
                }
                violations.extend(st.finish());
            }
        }
        violations
            .sort_by(|a, b| a.t_s.total_cmp(&b.t_s).then(a.check.cmp(&b.check)).then(a.vehicles.cmp(&b.vehicles)));
        out.violations = violations;
        out
    }

    /// The box of vehicle `i` in block `b` as it flies now.
    fn box_of(&self, index: &BoxIndex, i: usize, b: usize) -> Option<Aabb> {
        match self.current.get(&i) {
            Some(boxes) => boxes.get(b).copied().flatten(),
            None => index.get(i, b),
        }
    }

    /// The pairs with a moved vehicle whose boxes come within the gap over
    /// block `b` (lower index first, sorted): a superset of those whose
    /// clips do in any of its windows, since a box holds every clip of it.
    fn candidates(&self, index: &BoxIndex, b: usize, moved: &[bool]) -> Vec<(usize, usize)> {
        let mut out = vec![];
        let mut near = vec![];
        for (m, _) in moved.iter().enumerate().filter(|(_, m)| **m) {
            let Some(q) = self.box_of(index, m, b) else { continue };
            near.clear();
            index.near(b, &q, self.gap, &mut near);
            // The index's boxes of updated vehicles are old: theirs are
            // looked at one by one.
            near.retain(|j| !self.current.contains_key(j));
            let gap = self.gap.map(|g| g + 1e-9 * (1.0 + g));
            near.extend(
                self.current
                    .keys()
                    .copied()
                    .filter(|&j| self.box_of(index, j, b).is_some_and(|bx| within(&bx, &q, gap))),
            );
            out.extend(near.iter().filter(|&&j| j != m).map(|&j| (m.min(j), m.max(j))));
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// A window's pair results: separation and clearance violations, their
/// figures, piece pairs exempt and checked.
type Found = (Vec<Violation>, Vec<Violation>, Option<Figure>, Option<Figure>, usize, usize);

/// The pairs `close` of one window (sorted), their clips by `clip_of`.
fn window_pairs<'c>(
    close: impl Iterator<Item = (usize, usize)>,
    clip_of: &dyn Fn(usize) -> Option<&'c Clip>,
    lim: &Limits,
) -> Found {
    let (mut sep_v, mut clr_v) = (vec![], vec![]);
    let (mut sep_f, mut clr_f) = (None, None);
    let (mut exempt, mut checked) = (0, 0);
    for (i, j) in close {
        let (Some(ci), Some(cj)) = (clip_of(i), clip_of(j)) else { continue };
        let floor = (
            sep_f.as_ref().map_or(f64::INFINITY, |f: &Figure| f.value),
            clr_f.as_ref().map_or(f64::INFINITY, |f: &Figure| f.value),
        );
        let r = pair(ci, cj, lim, floor, &mut exempt, &mut checked);
        let mk = |check, (_, upper, t, s0, s1): (f64, f64, f64, f64, f64), limit| Violation {
            check,
            vehicles: vec![i, j],
            t_s: t,
            from_s: s0,
            to_s: s1,
            value: upper,
            limit,
            fence: None,
        };
        if let Some(s) = r.sep {
            keep(&mut sep_f, Figure { value: s.1, limit: Some(lim.separation), vehicles: vec![i, j], t_s: s.2 }, false);
            if s.0 < lim.separation - tolerance(lim.separation) {
                sep_v.push(mk(Check::Separation, s, lim.separation));
            }
        }
        if let Some(s) = r.ratio {
            keep(&mut clr_f, Figure { value: s.1, limit: Some(1.0), vehicles: vec![i, j], t_s: s.2 }, false);
            if s.0 < 1.0 - REL_TOL {
                clr_v.push(mk(Check::Clearance, s, 1.0));
            }
        }
    }
    (sep_v, clr_v, sep_f, clr_f, exempt, checked)
}

/// The smallest centre distance over every pair and every instant, exactly
/// (to `tol` m), with no pruning: each pair's pieces are cut at both
/// trajectories' joins and each common interval bounded. Quadratic in the
/// fleet; for files checked on their own, where [`verify`]'s figure is
/// left empty when no pair comes within its gap. A trajectory that starts
/// late or ends early holds its place meanwhile.
#[must_use]
pub fn closest_pair(fleet: &[Trajectory], tol: f64) -> Option<Figure> {
    let start = fleet.iter().map(Trajectory::start).fold(f64::INFINITY, f64::min);
    let end = fleet.iter().map(Trajectory::end).fold(f64::NEG_INFINITY, f64::max);
    if fleet.len() < 2 || end <= start || !end.is_finite() {
        return None;
    }
    let padded: Vec<Trajectory> = fleet.iter().map(|t| padded(t.clone(), start, end).0).collect();
    let pairs: Vec<(usize, usize)> = (0..fleet.len()).flat_map(|i| (i + 1..fleet.len()).map(move |j| (i, j))).collect();
    let best = pairs
        .par_iter()
        .filter_map(|&(i, j)| {
            let (a, b) = (&padded[i].pieces, &padded[j].pieces);
            let (mut x, mut y) = (0, 0);
            let mut best: Option<(f64, f64)> = None;
            while x < a.len() && y < b.len() {
                let (t0, t1) = (a[x].t0.max(b[y].t0), a[x].t1.min(b[y].t1));
                if t1 > t0 {
                    let m = super::bezier::min_distance(&a[x].restrict(t0, t1), &b[y].restrict(t0, t1), tol);
                    if best.is_none_or(|(d, _)| m.upper < d) {
                        best = Some((m.upper, m.t));
                    }
                }
                if a[x].t1 <= b[y].t1 {
                    x += 1;
                } else {
                    y += 1;
                }
            }
            best.map(|(d, t)| (d, t, i, j))
        })
        .min_by(|p, q| p.0.total_cmp(&q.0).then(p.2.cmp(&q.2)).then(p.3.cmp(&q.3)))?;
    Some(Figure { value: best.0, limit: None, vehicles: vec![best.2, best.3], t_s: best.1 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn limits() -> Limits {
        Limits {
            speed: 10.0,
            horizontal_speed: 10.0,
            climb: 5.0,
            descent: 5.0,
            accel: 5.0,
            vertical_accel: 5.0,
            jerk: None,
            min_altitude: 1.0,
            max_altitude: 100.0,
            min_nav_altitude: 2.0,
            nav_speed: 0.05,
            fences: vec![vec![[-80.0, -80.0], [80.0, -80.0], [80.0, 80.0], [-80.0, 80.0]]],
            separation: 1.0,
            model: Model::Cylinder { xy: 0.8, z: 0.5 },
        }
    }

    #[test]
    fn a_jump_and_the_piece_beside_it_are_two_violations() {
        // From rest, 8 m/s² for 1 s (beyond the 5 m/s² limit), then a hold:
        // the velocity drops from 8 m/s to 0 at the join.
        let a = 8.0;
        let speed_up = Piece::quadratic([[0.0, 0.0, 10.0], [0.0, 0.0, 10.0], [0.5 * a, 0.0, 10.0]], 0.0, 1.0);
        let hold = Piece::line([0.5 * a, 0.0, 10.0], [0.5 * a, 0.0, 10.0], 1.0, 2.0);
        let v = verify(&[Trajectory::new(vec![speed_up, hold])], &limits());
        let acc: Vec<&Violation> = v.violations.iter().filter(|x| x.check == Check::Acceleration).collect();
        assert_eq!(acc.len(), 2, "{acc:#?}");
        let jump = acc.iter().find(|x| x.value.is_infinite()).unwrap();
        assert_eq!((jump.t_s, jump.from_s, jump.to_s), (1.0, 1.0, 1.0));
        let piece = acc.iter().find(|x| x.value.is_finite()).unwrap();
        assert!((piece.value - a).abs() < 1e-9, "{piece:?}");
        assert_eq!((piece.from_s, piece.to_s), (0.0, 1.0));
        assert_eq!(v.jumps.len(), 1);
        assert_eq!((v.jumps[0].kind, v.jumps[0].t_s), (JumpKind::Join, 1.0));
        assert!((v.jumps[0].dv - a).abs() < 1e-9, "{:?}", v.jumps[0]);
        // The same from the shared function, which also judges an airborne
        // end (none here: the hold ends at rest).
        let (jumps, stretches) = accelerations(0, &[speed_up, hold], 5.0, 0.0);
        assert_eq!(jumps, v.jumps);
        assert_eq!(stretches.len(), 1);
    }

    /// A vehicle through `points`, one every 0.5 s from `t0`, each a line
    /// (so that speed jumps at the joins are caught too).
    fn through(points: &[[f64; 3]], t0: f64) -> Trajectory {
        #[allow(clippy::cast_precision_loss)]
        let pieces = points
            .windows(2)
            .enumerate()
            .map(|(k, w)| Piece::line(w[0], w[1], t0 + 0.5 * k as f64, t0 + 0.5 * (k + 1) as f64))
            .collect();
        Trajectory::new(pieces)
    }

    /// A grid of 12 × 12 vehicles 2 m apart at 10 m, wandering a little, over
    /// 60 s.
    fn grid(r: &mut Rng) -> Vec<Vec<[f64; 3]>> {
        (0..144)
            .map(|i| {
                #[allow(clippy::cast_precision_loss)]
                let (x, y) = ((i % 12) as f64 * 2.0, (i / 12) as f64 * 2.0);
                (0..=120).map(|_| [x + 0.3 * (r.next_f64() - 0.5), y + 0.3 * (r.next_f64() - 0.5), 10.0]).collect()
            })
            .collect()
    }

    fn involving(v: &Verification, moved: &[bool]) -> Vec<Violation> {
        v.violations.iter().filter(|x| x.vehicles.iter().any(|&i| moved[i])).cloned().collect()
    }

    #[test]
    fn partial_checks_after_updates_find_what_a_whole_check_finds() {
        let lim = limits();
        let mut r = Rng::new(7, 0);
        let mut paths = grid(&mut r);
        let fleet: Vec<Trajectory> = paths.iter().map(|p| through(p, 0.0)).collect();
        let mut session = Session::new(fleet, &lim);
        let first = session.verify_all();
        assert!(first.violations.iter().all(|x| !matches!(x.check, Check::Separation | Check::Clearance)));
        let mut found = 0;
        for round in 0..6 {
            let mut moved = vec![false; paths.len()];
            // A few vehicles fly somewhere else for a while: onto a far
            // vehicle late in the flight (a neighbour they never had), onto
            // each other, or back.
            for _ in 0..4 {
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let (a, b) = ((r.next_f64() * 144.0) as usize % 144, (r.next_f64() * 144.0) as usize % 144);
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let at = 10 + (r.next_f64() * 100.0) as usize;
                let target = paths[b][at];
                let near = [target[0] + 0.2, target[1], target[2] + 0.1 * f64::from(round)];
                paths[a][at.saturating_sub(3)..(at + 3).min(120)].fill(near);
                moved[a] = true;
                session.update(a, through(&paths[a], 0.0));
            }
            let part = session.verify_moved(&moved);
            let whole = Session::new(paths.iter().map(|p| through(p, 0.0)).collect(), &lim).verify_all();
            assert_eq!(part.violations, involving(&whole, &moved), "round {round}");
            found += part.violations.iter().filter(|x| x.check == Check::Separation).count();
            // The session's whole check is the fresh one's.
            assert_eq!(session.verify_all(), whole, "round {round}");
        }
        assert!(found > 0);
    }

    #[test]
    fn a_vehicle_moved_next_to_a_far_one_late_in_the_flight_is_caught() {
        let lim = limits();
        let a: Vec<[f64; 3]> = (0..=120).map(|_| [0.0, 0.0, 10.0]).collect();
        let b: Vec<[f64; 3]> = (0..=120).map(|_| [50.0, 0.0, 10.0]).collect();
        let mut session = Session::new(vec![through(&a, 0.0), through(&b, 0.0)], &lim);
        assert!(session.verify_all().passed());
        // Vehicle 0 flies to within 0.5 m of vehicle 1 at the very end.
        #[allow(clippy::cast_precision_loss)]
        let moved_a: Vec<[f64; 3]> = (0..=120).map(|k| [(k as f64 / 120.0) * 49.5, 0.0, 10.0]).collect();
        session.update(0, through(&moved_a, 0.0));
        let part = session.verify_moved(&[true, false]);
        assert!(part.violations.iter().any(|x| x.check == Check::Separation && x.vehicles == vec![0, 1]));
        // And only vehicle 1 moved is the same pair seen from the other side.
        let other = session.verify_moved(&[false, true]);
        assert_eq!(
            other.violations.iter().filter(|x| x.check == Check::Separation).collect::<Vec<_>>(),
            part.violations.iter().filter(|x| x.check == Check::Separation).collect::<Vec<_>>()
        );
    }
}
