//! The quadrotor: a rigid body under gravity, its rotors' collective thrust
//! and body torques (each within its limits) and linear air drag, flown by
//! the two loops of a multirotor's own controller — a velocity loop that
//! turns a commanded velocity into a thrust vector (with an integral term,
//! so steady wind is held off), and a geometric attitude loop on SO(3)
//! (Lee, Leok and McClamroch) that turns the thrust vector's direction into
//! torques. The simulation's avoidance step commands the velocity; what the
//! vehicle then does is this model's.
//!
//! Integration is fixed-step semi-implicit Euler (velocities first, then
//! positions and the attitude through the exponential map), sub-stepped so
//! that the attitude loop's natural frequency times the step stays below
//! 0.2: stable and deterministic for any step the show sets.

use crate::ir;

use crate::math::{Mat3, Rotation, Vec3, unit_or};

/// Gravity, m/s².
pub const G: f64 = 9.806_65;

/// A vehicle type's physical and control parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// Mass, kg.
    pub mass: f64,
    /// Principal moments of inertia, kg m².
    pub inertia: Vec3,
    /// Largest collective thrust, N.
    pub max_thrust: f64,
    /// Largest tilt of the thrust from the vertical, rad.
    pub max_tilt: f64,
    /// Largest body torques, N m.
    pub max_torque: Vec3,
    /// Linear drag coefficient, N per m/s of airspeed.
    pub drag: f64,
    /// Natural frequency of the attitude loop, rad/s.
    pub attitude_wn: f64,
    /// Damping ratio of the attitude loop.
    pub attitude_zeta: f64,
    /// Velocity loop proportional gain, 1/s.
    pub velocity_p: f64,
    /// Velocity loop integral gain, 1/s².
    pub velocity_i: f64,
}

impl Params {
    /// The parameters of a vehicle type: its mass, thrust-to-weight ratio,
    /// tilt limit and attitude time constant as given; the inertia of a
    /// frame of its radius (a quarter of m r² about the horizontal axes,
    /// half about the vertical); arms of 0.7 r; drag that takes a tenth of
    /// the weight at the top speed; velocity loop gains from the attitude
    /// time constant (the outer loop three times slower than the inner).
    #[must_use]
    pub fn of(v: &ir::Vehicle) -> Params {
        let m = v.mass;
        let r = v.radius.max(0.01);
        let max_thrust = v.thrust_to_weight * m * G;
        let arm = 0.7 * r;
        let tau = v.attitude_time_constant.max(1e-3);
        let velocity_p = 1.0 / (3.0 * tau);
        Params {
            mass: m,
            inertia: Vec3::new(0.25 * m * r * r, 0.25 * m * r * r, 0.5 * m * r * r),
            max_thrust,
            max_tilt: v.max_tilt,
            // Two rotors against two for roll and pitch; yaw from the rotors'
            // drag torque, a few percent of the thrust moment.
            max_torque: Vec3::new(0.5 * arm * max_thrust, 0.5 * arm * max_thrust, 0.05 * arm * max_thrust),
            drag: 0.1 * m * G / v.max_speed.max(0.1),
            attitude_wn: 2.0 / tau,
            attitude_zeta: 0.8,
            velocity_p,
            velocity_i: velocity_p * velocity_p / 4.0,
        }
    }

    /// Time constant of the velocity loop, s: how long a velocity command
    /// takes to be followed (the controller's feed-forward gain).
    #[must_use]
    pub fn velocity_time_constant(&self) -> f64 {
        1.0 / self.velocity_p
    }
}

/// One vehicle's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Position, m.
    pub position: Vec3,
    /// Velocity, m/s.
    pub velocity: Vec3,
    /// Attitude, body to world.
    pub attitude: Rotation,
    /// Body angular velocity, rad/s.
    pub rates: Vec3,
    /// The velocity loop's integral of its error, m/s · s.
    pub integral: Vec3,
    /// The height of the ground under it (its pad), m.
    pub floor: f64,
}

impl State {
    /// At rest, level, at `position` on ground of height `floor`.
    #[must_use]
    pub fn at_rest(position: Vec3, floor: f64) -> State {
        State {
            position,
            velocity: Vec3::zeros(),
            attitude: Rotation::identity(),
            rates: Vec3::zeros(),
            integral: Vec3::zeros(),
            floor,
        }
    }

    /// Whether it sits on the ground.
    #[must_use]
    pub fn grounded(&self) -> bool {
        self.position[2] <= self.floor + 1e-9
    }
}

fn column(m: &Rotation, c: usize) -> Vec3 {
    m.matrix().column(c).into_owned()
}

/// Rodrigues: the rotation by the vector `w` (axis times angle).
fn exp_so3(w: Vec3) -> Rotation {
    let th = w.norm();
    let (a, b) = if th < 1e-8 {
        (1.0 - th * th / 6.0, 0.5 - th * th / 24.0)
    } else {
        (th.sin() / th, (1.0 - th.cos()) / (th * th))
    };
    // I + a·K + b·K², K = [w]×, each entry summed in the order written.
    let k = w.cross_matrix();
    Rotation::from_matrix_unchecked(Mat3::identity() + k * a + (k * k) * b)
}

/// Re-orthonormalises the columns (Gram–Schmidt from the thrust axis).
fn orthonormalise(m: &Rotation) -> Rotation {
    let z = unit_or(column(m, 2), Vec3::z());
    let x0 = column(m, 0);
    let x = unit_or(x0 + z * -x0.dot(&z), Vec3::x());
    let y = z.cross(&x);
    Rotation::from_matrix_unchecked(Mat3::from_columns(&[x, y, z]))
}

/// The thrust vector (world, N) the velocity loop asks for, with the
/// integral's rate of change; the vertical takes priority over the
/// horizontal within the thrust and tilt limits.
fn thrust_vector(p: &Params, c: &Constants, s: &State, command: Vec3, feed: Vec3) -> (Vec3, Vec3) {
    let e = command - s.velocity;
    // The command's own acceleration and the known drag at the commanded
    // speed (no wind assumed) are fed forward.
    let acc = e * p.velocity_p + s.integral * p.velocity_i + command * c.drag_per_mass + feed;
    let fz = (p.mass * (acc[2] + G)).clamp(0.0, p.max_thrust);
    let room = (c.max_thrust2 - fz * fz).max(0.0).sqrt();
    let max_xy = (fz * c.tan_tilt).min(room);
    let fxy = [p.mass * acc[0], p.mass * acc[1]];
    let nxy = fxy[0].hypot(fxy[1]);
    let k = if nxy > max_xy && nxy > 0.0 { max_xy / nxy } else { 1.0 };
    let saturated = k < 1.0 || fz <= 0.0 || fz >= p.max_thrust;
    // No wind-up while saturated: the integral holds.
    let di = if saturated { Vec3::zeros() } else { e };
    (Vec3::new(fxy[0] * k, fxy[1] * k, fz), di)
}

/// Advances `s` by `dt` under the velocity `command` (m/s), its rate of
/// change `feed` (m/s², fed forward, as a flight stack does with its
/// set-point generator's acceleration) and the `wind` (air velocity, m/s).
pub fn step(p: &Params, s: &mut State, command: Vec3, feed: Vec3, wind: Vec3, dt: f64) {
    Stepper::new(p, dt).step(s, command, feed, wind);
}

/// [`step`] for a fixed `dt`, what it works out once (the sub-steps, the
/// tilt limit's tangent) worked out beforehand: the same result.
#[derive(Clone, Copy, Debug)]
pub struct Stepper<'a> {
    p: &'a Params,
    n: usize,
    h: f64,
    k: Constants,
}

/// What every sub-step works out from the parameters alone (each the same
/// operations in the same order as written out in place).
#[derive(Clone, Copy, Debug)]
struct Constants {
    /// tan(max_tilt).
    tan_tilt: f64,
    /// drag / mass.
    drag_per_mass: f64,
    /// max_thrust².
    max_thrust2: f64,
    /// −J ω_n², per axis.
    stiffness: Vec3,
    /// J 2 ζ ω_n, per axis.
    damping: Vec3,
}

impl Constants {
    fn of(p: &Params) -> Constants {
        let j = p.inertia;
        let (wn, z) = (p.attitude_wn, p.attitude_zeta);
        Constants {
            tan_tilt: p.max_tilt.tan(),
            drag_per_mass: p.drag / p.mass,
            max_thrust2: p.max_thrust * p.max_thrust,
            stiffness: Vec3::from_fn(|k, _| -j[k] * wn * wn),
            damping: Vec3::from_fn(|k, _| j[k] * 2.0 * z * wn),
        }
    }
}

impl<'a> Stepper<'a> {
    /// Steps of `dt` for a vehicle of parameters `p`.
    #[must_use]
    pub fn new(p: &'a Params, dt: f64) -> Stepper<'a> {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = ((p.attitude_wn * dt / 0.2).ceil() as usize).max(1);
        #[allow(clippy::cast_precision_loss)]
        let h = dt / n as f64;
        Stepper { p, n, h, k: Constants::of(p) }
    }

    /// [`step`]: advances `s` by the step.
    pub fn step(&self, s: &mut State, command: Vec3, feed: Vec3, wind: Vec3) {
        for _ in 0..self.n {
            substep(self.p, &self.k, s, command, feed, wind, self.h);
        }
    }
}

fn substep(p: &Params, c: &Constants, s: &mut State, command: Vec3, feed: Vec3, wind: Vec3, h: f64) {
    let (f, di) = thrust_vector(p, c, s, command, feed);
    s.integral += di * h;
    // Attitude: the body z axis towards the thrust vector, heading held.
    let b3 = unit_or(f, Vec3::z());
    let b2 = unit_or(b3.cross(&Vec3::x()), Vec3::y());
    let b1 = b2.cross(&b3);
    let rd = Mat3::from_columns(&[b1, b2, b3]);
    let r = &s.attitude;
    // e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨
    let rdt_r = rd.transpose() * r.matrix();
    let er = Vec3::new(
        0.5 * (rdt_r[(2, 1)] - rdt_r[(1, 2)]),
        0.5 * (rdt_r[(0, 2)] - rdt_r[(2, 0)]),
        0.5 * (rdt_r[(1, 0)] - rdt_r[(0, 1)]),
    );
    let j = p.inertia;
    let w = s.rates;
    let jw = j.component_mul(&w);
    let gyro = w.cross(&jw);
    // −J ω_n² e_R − J 2 ζ ω_n ω + ω × Jω, clamped.
    let torque = Vec3::from_fn(|k, _| {
        (c.stiffness[k] * er[k] - c.damping[k] * w[k] + gyro[k]).clamp(-p.max_torque[k], p.max_torque[k])
    });
    // Collective thrust: the thrust vector along the body axis.
    let thrust = f.dot(&column(r, 2)).clamp(0.0, p.max_thrust);
    // Rigid body, semi-implicit.
    let wdot = Vec3::from_fn(|k, _| (torque[k] - gyro[k]) / j[k]);
    s.rates += wdot * h;
    let air = s.velocity - wind;
    let force = column(r, 2) * thrust + air * -p.drag;
    let acc = Vec3::new(force[0] / p.mass, force[1] / p.mass, force[2] / p.mass - G);
    s.velocity += acc * h;
    s.position += s.velocity * h;
    s.attitude = orthonormalise(&(s.attitude * exp_so3(s.rates * h)));
    // The ground holds it up (and, touching it, still).
    if s.position[2] < s.floor {
        s.position[2] = s.floor;
        if s.velocity[2] < 0.0 {
            s.velocity = Vec3::zeros();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Params {
        Params::of(&crate::sim::tests::show("").fleet.vehicle)
    }

    #[test]
    fn it_hovers_on_the_ground_and_in_the_air() {
        let p = params();
        let mut s = State::at_rest(Vec3::new(0.0, 0.0, 0.0), 0.0);
        for _ in 0..500 {
            step(&p, &mut s, Vec3::zeros(), Vec3::zeros(), Vec3::zeros(), 0.01);
        }
        assert!(s.position.norm() < 1e-9 && s.velocity.norm() < 1e-9, "{s:?}");
        let mut s = State::at_rest(Vec3::new(0.0, 0.0, 10.0), 0.0);
        for _ in 0..500 {
            step(&p, &mut s, Vec3::zeros(), Vec3::zeros(), Vec3::zeros(), 0.01);
        }
        assert!((s.position[2] - 10.0).abs() < 1e-6, "{s:?}");
    }

    #[test]
    fn it_follows_a_velocity_command_and_settles_on_it() {
        let p = params();
        let mut s = State::at_rest(Vec3::new(0.0, 0.0, 10.0), 0.0);
        let cmd = Vec3::new(2.0, -1.0, 0.5);
        let tau = p.velocity_time_constant();
        let mut t = 0.0;
        let mut half = None;
        while t < 20.0 * tau {
            step(&p, &mut s, cmd, Vec3::zeros(), Vec3::zeros(), 0.01);
            t += 0.01;
            if half.is_none() && (s.velocity - cmd).norm() < 0.5 * cmd.norm() {
                half = Some(t);
            }
        }
        // Half way within about a time constant (the attitude loop first
        // tilts the thrust), and settled, the integral's overshoot gone.
        assert!(half.is_some_and(|h| h < 1.5 * tau), "half way at {half:?} s, time constant {tau} s");
        let err = (s.velocity - cmd).norm();
        assert!(err < 0.02 * cmd.norm(), "after twenty time constants: {:?}", s.velocity);
        // The thrust axis tilted forward along the horizontal command while
        // accelerating, and is near level again at a steady speed.
        assert!(column(&s.attitude, 2)[2] > p.max_tilt.cos() - 1e-9);
    }

    #[test]
    fn the_integral_holds_it_against_a_steady_wind() {
        let p = params();
        let mut s = State::at_rest(Vec3::new(0.0, 0.0, 10.0), 0.0);
        let wind = Vec3::new(-5.0, 0.0, 0.0);
        let mut drift: f64 = 0.0;
        for k in 0..3000 {
            step(&p, &mut s, Vec3::zeros(), Vec3::zeros(), wind, 0.01);
            if k > 2000 {
                drift = drift.max(s.velocity.norm());
            }
        }
        assert!(drift < 0.01, "still drifting at {drift} m/s");
        // It leans into the wind: thrust axis towards +X... against the
        // drag that pushes it to −X.
        assert!(column(&s.attitude, 2)[0] > 0.01, "{:?}", s.attitude);
    }

    #[test]
    fn tilt_and_thrust_stay_within_their_limits() {
        let p = params();
        let mut s = State::at_rest(Vec3::new(0.0, 0.0, 10.0), 0.0);
        let mut worst: f64 = 1.0;
        for _ in 0..300 {
            step(&p, &mut s, Vec3::new(30.0, 0.0, 0.0), Vec3::zeros(), Vec3::zeros(), 0.01);
            worst = worst.min(column(&s.attitude, 2)[2]);
        }
        // The attitude loop overshoots a little at most.
        assert!(worst > (p.max_tilt * 1.15).cos(), "tilted to {} deg", worst.acos().to_degrees());
        assert!(s.velocity[2].abs() < 0.2, "altitude not held: {:?}", s.velocity);
    }
}
