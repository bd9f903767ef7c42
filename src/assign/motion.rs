//! Straight rest-to-rest moves: how long a set of vehicles needs to fly
//! from one set of positions to another within the fleet's limits, and
//! where each is along the way. The takeoff, the move to the first
//! formation, the move to the landing spots and the descent are such moves;
//! their durations are computed here, never guessed.
//!
//! Every vehicle of a move flies its own straight line on one shared
//! progress profile s(t) (0 to 1): a trapezoid of speed, accelerating at a
//! constant rate, cruising, braking at the same rate. The profile is chosen
//! so that the most constrained vehicle (its distance against each limit:
//! speed, horizontal speed, climb, descent, acceleration, vertical
//! acceleration) stays within [`PLAN_MARGIN`] of the limits; everyone
//! arrives together and at rest.

use crate::ir::Vehicle;

/// The share of each limit the planned moves use. The spline pass smooths
/// the planned positions and needs some room to do so; it then verifies the
/// actual limits.
pub const PLAN_MARGIN: f64 = 0.8;

/// The limits on the progress s of a move: its rate (1/s) and its
/// acceleration (1/s²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Largest ds/dt.
    pub rate: f64,
    /// Largest |d²s/dt²|.
    pub accel: f64,
}

/// The limits on the shared progress of straight moves `from[i] → to[i]`
/// for vehicles of type `v` (within [`PLAN_MARGIN`]); `None` when nobody
/// moves.
#[must_use]
pub fn limits(from: &[[f64; 3]], to: &[[f64; 3]], v: &Vehicle) -> Option<Limits> {
    let mut out: Option<Limits> = None;
    for (p, q) in from.iter().zip(to) {
        let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if len <= 1e-9 {
            continue;
        }
        let horiz = d[0].hypot(d[1]);
        let mut rate = v.max_speed / len;
        if horiz > 1e-12 {
            rate = rate.min(v.max_horizontal_speed / horiz);
        }
        if d[2] > 1e-12 {
            rate = rate.min(v.max_climb / d[2]);
        } else if d[2] < -1e-12 {
            rate = rate.min(v.max_descent / -d[2]);
        }
        let mut accel = v.max_accel / len;
        if d[2].abs() > 1e-12 {
            accel = accel.min(v.max_vertical_accel / d[2].abs());
        }
        let here = Limits { rate: rate * PLAN_MARGIN, accel: accel * PLAN_MARGIN };
        out = Some(match out {
            None => here,
            Some(o) => Limits { rate: o.rate.min(here.rate), accel: o.accel.min(here.accel) },
        });
    }
    out
}

/// The shortest rest-to-rest time for a progress from 0 to 1: d/v + v/a
/// when the cruise speed is reached (d ≥ v²/a), else 2√(d/a), with d = 1.
#[must_use]
pub fn min_time(l: Limits) -> f64 {
    if l.rate * l.rate <= l.accel { 1.0 / l.rate + l.rate / l.accel } else { 2.0 / l.accel.sqrt() }
}

/// Frames of `period` a move needs: its shortest time rounded up to the
/// frame grid (0 when nobody moves).
#[must_use]
pub fn frames_needed(l: Option<Limits>, period: f64) -> usize {
    let Some(l) = l else { return 0 };
    let t = min_time(l);
    if !(t.is_finite() && period > 0.0) {
        return 0;
    }
    // A hair of tolerance: a move that needs exactly k frames takes k.
    let k = (t / period - 1e-9).ceil().max(1.0);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let k = k.min(1e9) as usize;
    k
}

/// The progress profile of a move lasting `duration` (≥ the shortest time
/// for `l`): trapezoidal speed at acceleration `l.accel`, its cruise rate
/// the one that makes it arrive at exactly `duration`.
#[derive(Clone, Copy, Debug)]
pub struct Profile {
    duration: f64,
    accel: f64,
    cruise: f64,
}

impl Profile {
    /// The profile for a move of `duration` seconds under `l`.
    #[must_use]
    pub fn new(l: Limits, duration: f64) -> Self {
        let a = l.accel;
        // d = v·T − v²/a with d = 1: the smaller root.
        let disc = (a * a * duration * duration - 4.0 * a).max(0.0);
        let cruise = ((a * duration - disc.sqrt()) / 2.0).min(l.rate.max(0.0));
        Profile { duration, accel: a, cruise }
    }

    /// Progress at time `t` (0 to 1) after the start.
    #[must_use]
    pub fn at(&self, t: f64) -> f64 {
        let (a, v, big_t) = (self.accel, self.cruise, self.duration);
        if big_t <= 0.0 || a <= 0.0 || v <= 0.0 {
            return if t >= big_t { 1.0 } else { 0.0 };
        }
        let t = t.clamp(0.0, big_t);
        let t1 = v / a;
        let s = if t < t1 {
            0.5 * a * t * t
        } else if t <= big_t - t1 {
            0.5 * a * t1 * t1 + v * (t - t1)
        } else {
            let r = big_t - t;
            1.0 - 0.5 * a * r * r
        };
        s.clamp(0.0, 1.0)
    }
}

/// `p + (q − p)·s`.
#[must_use]
pub fn lerp(p: &[f64; 3], q: &[f64; 3], s: f64) -> [f64; 3] {
    [p[0] + (q[0] - p[0]) * s, p[1] + (q[1] - p[1]) * s, p[2] + (q[2] - p[2]) * s]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vehicle() -> Vehicle {
        Vehicle {
            name: "t".into(),
            radius: 0.2,
            height: 0.3,
            max_speed: 3.0,
            max_horizontal_speed: 3.0,
            max_climb: 1.0,
            max_descent: 0.5,
            max_accel: 2.0,
            max_vertical_accel: 1.0,
            max_jerk: None,
            min_separation: 1.0,
            margin: 0.1,
            separation: crate::ir::SeparationModel::Cylinder,
            mass: 1.0,
            thrust_to_weight: 2.0,
            max_tilt: 0.5,
            attitude_time_constant: 0.1,
        }
    }

    #[test]
    fn the_profile_keeps_every_vehicle_within_its_limits() {
        let v = vehicle();
        let from = [[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [0.0, 3.0, 10.0]];
        let to = [[0.0, 0.0, 4.0], [25.0, 0.0, 0.0], [0.0, 3.0, 2.0]];
        let l = limits(&from, &to, &v).unwrap();
        let period = 0.25;
        let k = frames_needed(Some(l), period);
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * period;
        assert!(t >= min_time(l) - 1e-9 && t < min_time(l) + period);
        let prof = Profile::new(l, t);
        assert!((prof.at(0.0)).abs() < 1e-12 && (prof.at(t) - 1.0).abs() < 1e-12);
        // Finite differences of every vehicle's position: speeds and
        // accelerations within the margin of the limits.
        let dt = 1e-3;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let steps = (t / dt) as usize;
        for (p, q) in from.iter().zip(&to) {
            let pos = |s: f64| lerp(p, q, prof.at(s));
            let mut prev_v = [0.0; 3];
            for i in 1..steps {
                #[allow(clippy::cast_precision_loss)]
                let s = i as f64 * dt;
                let (a, b) = (pos(s - dt), pos(s));
                let vel = [(b[0] - a[0]) / dt, (b[1] - a[1]) / dt, (b[2] - a[2]) / dt];
                let speed = (vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2]).sqrt();
                assert!(speed <= v.max_speed * PLAN_MARGIN + 1e-6, "{speed}");
                assert!(vel[2] <= v.max_climb * PLAN_MARGIN + 1e-6, "climb {}", vel[2]);
                assert!(-vel[2] <= v.max_descent * PLAN_MARGIN + 1e-6, "descent {}", vel[2]);
                if i > 1 {
                    let acc = [(vel[0] - prev_v[0]) / dt, (vel[1] - prev_v[1]) / dt, (vel[2] - prev_v[2]) / dt];
                    let an = (acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2]).sqrt();
                    assert!(an <= v.max_accel * PLAN_MARGIN + 1e-3, "accel {an}");
                }
                prev_v = vel;
            }
        }
    }

    #[test]
    fn shortest_times_in_closed_form() {
        // Cruise reached: 1/v + v/a; not reached: 2/√a.
        assert!((min_time(Limits { rate: 0.5, accel: 1.0 }) - 2.5).abs() < 1e-12);
        assert!((min_time(Limits { rate: 10.0, accel: 4.0 }) - 1.0).abs() < 1e-12);
        assert_eq!(frames_needed(None, 0.5), 0);
        assert_eq!(frames_needed(Some(Limits { rate: 10.0, accel: 4.0 }), 0.5), 2);
        assert!(limits(&[[1.0; 3]], &[[1.0; 3]], &vehicle()).is_none());
    }
}
