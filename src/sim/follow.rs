//! The trajectory-following controller of the paper's section V: from a
//! vehicle's position and velocity and its discretised trajectory, the
//! preferred velocity of eq. (15), built from the along-track and
//! cross-track errors of eq. (12), their PD terms (13) and the
//! acceleration feed-forward (14).
//!
//! The closest waypoints x_i, x_i+1 are searched only within a window of
//! time around where the vehicle should be, so that a path that crosses or
//! returns to itself does not send the vehicle to another part of it. The
//! point ahead, x_j, is taken at the same time for every vehicle — the show
//! clock plus the look-ahead — which is what keeps the fleet in step. On a
//! hold (x_i = x_i+1, no tangent), the along-track error is the whole
//! vector to x_j and there is no cross-track term.

use crate::ir::Gains;
use crate::spline::Spline;
use crate::spline::bezier::Piece;

use crate::math::{Vec3, try_unit, unit_or};

/// How much a second between a waypoint and the clock weighs against its
/// distance in the closest-waypoint search, m/s.
pub const TIME_WEIGHT: f64 = 1.0;

/// Below this speed along a segment, m/s, the trajectory holds.
pub const HOLD_SPEED: f64 = 0.05;

/// Where a [`Path`]'s waypoints come from.
#[derive(Clone, Debug)]
enum Source<'a> {
    /// A compiled show's spline.
    Spline(&'a Spline),
    /// An imported show's Bézier pieces, on one time axis, in order (at
    /// least one).
    Pieces(&'a [Piece]),
    /// Waypoints given whole: (x, v, a) at each.
    Samples(Vec<[Vec3; 3]>),
}

/// A vehicle's trajectory sampled at a fixed step from flight time 0.
///
/// The waypoints are not stored whole: each is evaluated from the
/// trajectory when first needed, and the latest few (those of a sliding
/// window, see [`Path::slide`]) are kept in a ring, so that a fleet's
/// paths take memory in proportion to that window, not to the flight. A
/// waypoint outside the ring is evaluated again, by the same arithmetic:
/// its value never depends on what is kept.
#[derive(Clone, Debug)]
pub struct Path<'a> {
    /// Step between waypoints, s.
    pub dt: f64,
    /// The end of the trajectory, s (the last waypoint's time).
    end: f64,
    /// Waypoints: k·dt for k in 0..len, the last at `end`.
    len: usize,
    source: Source<'a>,
    /// The kept waypoints, (x, v, a); waypoint k at `k & mask`.
    ring: Vec<[Vec3; 3]>,
    mask: usize,
    /// The kept waypoints are `lo..hi`.
    lo: usize,
    hi: usize,
}

/// The waypoints of a trajectory of `end` s sampled every `dt`.
fn waypoints(dt: f64, end: f64) -> usize {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (end / dt).ceil() as usize + 1;
    n
}

impl<'a> Path<'a> {
    fn new(source: Source<'a>, dt: f64, end: f64, len: usize) -> Path<'a> {
        Path { dt, end, len, source, ring: vec![], mask: 0, lo: 0, hi: 0 }
    }

    /// The spline sampled every `dt` up to `end` (s) inclusive.
    #[must_use]
    pub fn of(s: &'a Spline, dt: f64, end: f64) -> Path<'a> {
        Path::new(Source::Spline(s), dt, end, waypoints(dt, end))
    }

    /// Pieces (on one time axis, in order) sampled every `dt` from 0 to
    /// `end`: before the first piece the trajectory waits at its start,
    /// after the last at its end.
    #[must_use]
    pub fn of_pieces(pieces: &'a [Piece], dt: f64, end: f64) -> Path<'a> {
        if pieces.is_empty() {
            return Path::sampled(dt, vec![Vec3::zeros()], vec![Vec3::zeros()], vec![Vec3::zeros()]);
        }
        Path::new(Source::Pieces(pieces), dt, end, waypoints(dt, end))
    }

    /// Waypoints given whole: x_k, and the trajectory's velocity and
    /// acceleration there, every `dt` from 0 (the shortest of the three
    /// sets the length).
    #[must_use]
    pub fn sampled(dt: f64, x: Vec<Vec3>, v: Vec<Vec3>, a: Vec<Vec3>) -> Path<'a> {
        let w: Vec<[Vec3; 3]> = x.into_iter().zip(v).zip(a).map(|((x, v), a)| [x, v, a]).collect();
        let len = w.len();
        #[allow(clippy::cast_precision_loss)]
        let end = len.saturating_sub(1) as f64 * dt;
        Path::new(Source::Samples(w), dt, end, len)
    }

    /// Waypoints: k·dt for k in `0..len()`.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there is no waypoint (only of waypoints given whole, none).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Waypoint `k` evaluated: (x, v, a).
    fn eval(&self, k: usize) -> [Vec3; 3] {
        #[allow(clippy::cast_precision_loss)]
        let t = (k as f64 * self.dt).min(self.end);
        match &self.source {
            Source::Spline(s) => s.state(t).map(Vec3::from),
            Source::Pieces(pieces) => {
                let (Some(first), Some(last)) = (pieces.first(), pieces.last()) else {
                    return [Vec3::zeros(); 3];
                };
                if t <= first.t0 {
                    [first.ctrl[0].into(), Vec3::zeros(), Vec3::zeros()]
                } else if t >= last.t1 {
                    [last.ctrl[3].into(), Vec3::zeros(), Vec3::zeros()]
                } else {
                    let i = pieces.partition_point(|q| q.t1 < t).min(pieces.len() - 1);
                    let q = &pieces[i];
                    let u = ((t - q.t0) / (q.t1 - q.t0).max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
                    [q.at(u).into(), q.velocity(u).into(), q.acceleration(u).into()]
                }
            }
            Source::Samples(w) => w.get(k).copied().unwrap_or([Vec3::zeros(); 3]),
        }
    }

    /// Waypoint `k` (< `len()`): from the ring when kept there.
    #[inline]
    fn get(&self, k: usize) -> [Vec3; 3] {
        if k >= self.lo && k < self.hi { self.ring[k & self.mask] } else { self.eval(k) }
    }

    /// Keeps the waypoints of times `from` to `to` (s, clamped to the
    /// trajectory) in the ring, evaluating those not yet kept; earlier
    /// ones may be let go. Called with a window moving forward, each
    /// waypoint is evaluated once.
    pub fn slide(&mut self, from: f64, to: f64) {
        if matches!(self.source, Source::Samples(_)) || self.len == 0 {
            return;
        }
        let last = self.len - 1;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let lo = ((from / self.dt).floor().max(0.0) as usize).min(last);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let hi = ((to / self.dt).ceil().max(0.0) as usize).min(last) + 1;
        if hi <= lo {
            return;
        }
        if hi - lo > self.ring.len() {
            let cap = (hi - lo).next_power_of_two();
            self.ring = vec![[Vec3::zeros(); 3]; cap];
            self.mask = cap - 1;
            (self.lo, self.hi) = (lo, lo);
        }
        if lo < self.lo || lo > self.hi {
            // Back in time, or past what is kept: start again from `lo`.
            (self.lo, self.hi) = (lo, lo);
        }
        let cap = self.ring.len();
        while self.hi < hi {
            let k = self.hi;
            self.ring[k & self.mask] = self.eval(k);
            self.hi += 1;
            self.lo = self.lo.max(self.hi.saturating_sub(cap));
        }
    }

    /// Waypoint x_k (at k·dt), m.
    #[must_use]
    #[inline]
    pub fn x(&self, k: usize) -> Vec3 {
        self.get(k)[0]
    }

    /// The trajectory's velocity at waypoint k, m/s.
    #[must_use]
    #[inline]
    pub fn v(&self, k: usize) -> Vec3 {
        self.get(k)[1]
    }

    /// The trajectory's acceleration at waypoint k, m/s².
    #[must_use]
    #[inline]
    pub fn a(&self, k: usize) -> Vec3 {
        self.get(k)[2]
    }

    /// The first waypoint, m.
    #[must_use]
    pub fn first(&self) -> Vec3 {
        self.x(0)
    }

    /// The last waypoint, m.
    #[must_use]
    pub fn last(&self) -> Vec3 {
        self.x(self.len.saturating_sub(1))
    }

    /// The waypoint index at time `t` (clamped).
    #[must_use]
    pub fn index(&self, t: f64) -> usize {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let k = (t / self.dt).round().max(0.0) as usize;
        k.min(self.len.saturating_sub(1))
    }

    /// The position at time `t`, linear between waypoints.
    #[must_use]
    pub fn position(&self, t: f64) -> Vec3 {
        let last = self.len.saturating_sub(1);
        let u = (t / self.dt).clamp(0.0, last as f64);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let k = (u.floor() as usize).min(last.saturating_sub(1));
        #[allow(clippy::cast_precision_loss)]
        let f = u - k as f64;
        let (a, b) = (self.x(k), self.x((k + 1).min(last)));
        a + (b - a) * f
    }
}

/// The controller's view of one step, for the figures.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// The preferred velocity v_pref of eq. (15), m/s.
    pub preferred: Vec3,
    /// The closest waypoint's index i.
    pub closest: usize,
    /// Along-track error e_at, m.
    pub along: f64,
    /// Cross-track error e_ct, m.
    pub cross: f64,
}

/// The segment i in `lo..hi` of least cost |position − segment|² + lag²
/// (lag: |i − k|·dt·TIME_WEIGHT), the lowest i among equal costs; `k`
/// clamped to the last segment when no cost is finite.
///
/// The same as scanning `lo..hi` in order and keeping the first strictly
/// smaller cost, but searched outwards from `k`: a segment's cost is at
/// least its lag², which grows with |i − k|, so the search stops once the
/// lag² alone exceeds the best cost found (usually after a few segments
/// rather than the window's eighty).
fn closest_segment(path: &Path<'_>, k: usize, lo: usize, hi: usize, position: Vec3) -> usize {
    let last = path.len().saturating_sub(1);
    let cost = |i: usize, lag2: f64| {
        let (a, b) = (path.x(i), path.x(i + 1));
        let ab = b - a;
        let l2 = ab.dot(&ab);
        let s = if l2 > 0.0 { ((position - a).dot(&ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
        let d = position - (a + ab * s);
        d.dot(&d) + lag2
    };
    // (cost, i); only a finite cost replaces the default, as in the scan.
    let mut best = (f64::INFINITY, k.min(last.saturating_sub(1)));
    let mut found = false;
    let consider = |best: &mut (f64, usize), found: &mut bool, c: f64, i: usize| {
        if c < best.0 || (*found && c == best.0 && i < best.1) {
            *best = (c, i);
            *found = true;
        }
    };
    for delta in 0.. {
        #[allow(clippy::cast_precision_loss)]
        let lag = (delta as f64) * path.dt * TIME_WEIGHT;
        let lag2 = lag * lag;
        if lag2 > best.0 {
            break;
        }
        // The two segments `delta` from k (below first: the lower index).
        let below = k.checked_sub(delta).filter(|&i| i >= lo && i < hi);
        let above = k.checked_add(delta).filter(|&i| delta > 0 && i >= lo && i < hi);
        if (k < delta || k - delta < lo) && k + delta >= hi {
            break;
        }
        if let Some(i) = below {
            consider(&mut best, &mut found, cost(i, lag2), i);
        }
        if let Some(i) = above {
            consider(&mut best, &mut found, cost(i, lag2), i);
        }
    }
    best.1
}

/// The preferred velocity of a vehicle at `position` with `velocity` at
/// show clock `t` (flight time, s), the closest waypoints searched within
/// `window` s of `t`.
#[must_use]
pub fn preferred(path: &Path<'_>, g: &Gains, t: f64, window: f64, position: Vec3, velocity: Vec3) -> Command {
    let last = path.len().saturating_sub(1);
    let k = path.index(t);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let w = (window / path.dt).ceil() as usize;
    let (lo, hi) = (k.saturating_sub(w), (k + w).min(last));
    // The closest segment [x_i, x_i+1] within the window, each second
    // away from the clock counting as TIME_WEIGHT metres: where the path
    // passes the same place twice (a move that reverses, a crossing), the
    // pass nearer in time wins.
    let i = closest_segment(path, k, lo.min(last.saturating_sub(1)), hi.min(last), position);
    let xi = path.x(i);
    let xj = path.position(t + g.lookahead);
    let ai = path.a(i);
    let ff = ai * g.feed_forward;
    let step = path.x((i + 1).min(last)) - xi;
    // Slower than this along the segment is a hold: its direction is
    // numerical noise, not a tangent.
    let moving = step.norm() > HOLD_SPEED * path.dt;
    let Some(ti) = try_unit(step).filter(|_| moving) else {
        // A hold: PD towards x_j.
        let e = xj - position;
        let v = e * g.along_p + velocity * -g.along_d + ff;
        return Command { preferred: v, closest: i, along: e.norm(), cross: 0.0 };
    };
    let vi = path.v(i).dot(&ti).max(0.0);
    // n_i: perpendicular to t_i, in the plane of t_i and the vehicle.
    let off = xi - position;
    let perp = off + ti * -off.dot(&ti);
    let ni = unit_or(perp, Vec3::zeros());
    let e_at = (xj - position).dot(&ti);
    let de_at = vi - velocity.dot(&ti);
    let e_ct = off.dot(&ni);
    let de_ct = -velocity.dot(&ni);
    let u_at = g.along_p * e_at + g.along_d * de_at;
    let u_ct = g.cross_p * e_ct + g.cross_d * de_ct;
    let v = ti * (vi + u_at) + ni * u_ct + ff;
    Command { preferred: v, closest: i, along: e_at, cross: e_ct }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Along +X at 2 m/s for 10 s, as waypoints.
    fn line() -> (Vec<Vec3>, Vec<Vec3>, Vec<Vec3>) {
        let n = 101;
        (
            (0..n).map(|k| Vec3::new(0.2 * f64::from(k), 0.0, 10.0)).collect(),
            vec![Vec3::new(2.0, 0.0, 0.0); n as usize],
            vec![Vec3::zeros(); n as usize],
        )
    }

    fn line_path() -> Path<'static> {
        let (x, v, a) = line();
        Path::sampled(0.1, x, v, a)
    }

    fn gains() -> Gains {
        Gains::default()
    }

    #[test]
    fn on_the_trajectory_and_in_step_it_asks_for_the_trajectory_velocity() {
        let p = line_path();
        let g = Gains { lookahead: 0.0, ..gains() };
        let c = preferred(&p, &g, 3.0, 1.0, Vec3::new(6.0, 0.0, 10.0), Vec3::new(2.0, 0.0, 0.0));
        assert!((c.preferred - Vec3::new(2.0, 0.0, 0.0)).norm() < 1e-9, "{c:?}");
    }

    #[test]
    fn behind_it_speeds_up_and_off_to_the_side_it_steers_back() {
        let p = line_path();
        let g = Gains { lookahead: 0.0, ..gains() };
        let c = preferred(&p, &g, 3.0, 1.0, Vec3::new(5.0, 1.0, 10.0), Vec3::new(2.0, 0.0, 0.0));
        assert!(c.preferred[0] > 2.0, "not catching up: {c:?}");
        assert!(c.preferred[1] < 0.0, "not steering back: {c:?}");
        assert!((c.along - 1.0).abs() < 1e-9 && (c.cross - 1.0).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn the_window_keeps_it_on_its_own_part_of_a_path_that_returns() {
        // Out along +X for 5 s and back: at t = 1 s the vehicle near x = 2
        // follows the outbound leg, not the return one that passes there
        // at t = 9 s.
        let (mut x, mut v, a) = line();
        for k in 50..x.len() {
            x[k] = Vec3::new(0.2 * (100 - k) as f64, 0.0, 10.0);
            v[k] = Vec3::new(-2.0, 0.0, 0.0);
        }
        let p = Path::sampled(0.1, x, v, a);
        let c = preferred(&p, &gains(), 1.0, 1.0, Vec3::new(2.0, 0.0, 10.0), Vec3::new(2.0, 0.0, 0.0));
        assert!(c.closest < 20 && c.preferred[0] > 0.0, "{c:?}");
        let c = preferred(&p, &gains(), 9.0, 1.0, Vec3::new(2.0, 0.0, 10.0), Vec3::new(-2.0, 0.0, 0.0));
        assert!(c.closest > 80 && c.preferred[0] < 0.0, "{c:?}");
    }

    #[test]
    fn on_a_hold_it_returns_to_the_point() {
        let p =
            Path::sampled(0.1, vec![Vec3::new(1.0, 2.0, 3.0); 50], vec![Vec3::zeros(); 50], vec![Vec3::zeros(); 50]);
        let c = preferred(&p, &gains(), 2.0, 1.0, Vec3::new(1.0, 2.0, 2.0), Vec3::zeros());
        assert!(c.preferred[2] > 0.0 && c.preferred[0].abs() < 1e-12, "{c:?}");
    }

    #[test]
    fn the_ring_gives_the_waypoints_as_evaluated() {
        let s = Spline {
            period: 0.5,
            control: (0..12).map(|k| [f64::from(k).sin(), f64::from(k * k) * 0.1, 10.0 + f64::from(k)]).collect(),
        };
        let end = 0.5 * 9.0;
        let whole = Path::of(&s, 0.05, end);
        let mut p = Path::of(&s, 0.05, end);
        assert_eq!(p.len(), whole.len());
        let mut t = 0.0;
        while t < end + 1.0 {
            p.slide(t - 0.6, t + 0.7);
            for k in 0..p.len() {
                assert_eq!(p.get(k), whole.eval(k), "k = {k} at t = {t}");
            }
            assert_eq!(p.position(t + 0.01), whole.position(t + 0.01));
            t += 0.05;
        }
        // Back in time, and a jump ahead.
        p.slide(0.0, 3.0);
        p.slide(4.0, 4.2);
        for k in 0..p.len() {
            assert_eq!(p.get(k), whole.eval(k), "k = {k}");
        }
    }

    #[test]
    fn pieces_before_and_after_wait_at_their_ends() {
        let q = Piece { t0: 1.0, t1: 2.0, ctrl: [[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]] };
        let pieces = [q];
        let mut p = Path::of_pieces(&pieces, 0.1, 3.0);
        p.slide(0.0, 3.0);
        assert_eq!(p.len(), 31);
        assert_eq!((p.first(), p.v(0)), (Vec3::zeros(), Vec3::zeros()));
        assert_eq!((p.last(), p.v(30)), (Vec3::new(3.0, 0.0, 0.0), Vec3::zeros()));
        assert!((p.x(15)[0] - 1.5).abs() < 1e-9 && p.v(15)[0] > 0.0);
        let none = Path::of_pieces(&[], 0.1, 3.0);
        assert_eq!((none.len(), none.first()), (1, Vec3::zeros()));
    }
}
