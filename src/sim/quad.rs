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

/// Below this θ² (θ = 0.03 rad, a body rate of 3 rad/s over a 10 ms
/// step) the exponential map's coefficients are taken from their series:
/// the first term left out is below 2·10⁻¹⁸, under the rounding of 1.
const SERIES_THETA2: f64 = 9e-4;

/// Rodrigues: the rotation by the vector `w` (axis times angle), as a
/// matrix, I + a·K + b·K² with K = [w]× — written I(1 − b θ²) + a K +
/// b w wᵀ, since K² = w wᵀ − θ² I. At the tiny angles of a sub-step, a =
/// sin θ / θ and b = (1 − cos θ) / θ² come from their series (exact to
/// rounding, without the sine, cosine and square root).
fn exp_so3(w: Vec3) -> Mat3 {
    let t2 = w.dot(&w);
    let (a, b) = if t2 < SERIES_THETA2 {
        (
            1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0)),
            0.5 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0))),
        )
    } else {
        let th = t2.sqrt();
        let (sin, cos) = th.sin_cos();
        (sin / th, (1.0 - cos) / t2)
    };
    let d = 1.0 - b * t2;
    let (x, y, z) = (w[0], w[1], w[2]);
    let (bx, by, bz) = (b * x, b * y, b * z);
    let (ax, ay, az) = (a * x, a * y, a * z);
    Mat3::new(
        d + bx * x,
        bx * y - az,
        bx * z + ay,
        bx * y + az,
        d + by * y,
        by * z - ax,
        bx * z - ay,
        by * z + ax,
        d + bz * z,
    )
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
    let fz = clamp(p.mass * (acc[2] + G), 0.0, p.max_thrust);
    let room = (c.max_thrust2 - fz * fz).max(0.0).sqrt();
    let max_xy = (fz * c.tan_tilt).min(room);
    let fxy = [p.mass * acc[0], p.mass * acc[1]];
    // Forces of newtons: the squares neither overflow nor underflow where
    // it matters, so no `hypot`.
    let nxy = (fxy[0] * fxy[0] + fxy[1] * fxy[1]).sqrt();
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
/// tilt limit's tangent, the reciprocals of the mass and inertia) worked
/// out beforehand.
#[derive(Clone, Copy, Debug)]
pub struct Stepper<'a> {
    p: &'a Params,
    n: usize,
    h: f64,
    k: Constants,
}

/// What every sub-step works out from the parameters alone.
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
    /// 1 / mass.
    inv_mass: f64,
    /// 1 / J, per axis.
    inv_inertia: Vec3,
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
            inv_mass: 1.0 / p.mass,
            inv_inertia: Vec3::from_fn(|k, _| 1.0 / j[k]),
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
        self.steps(s, command, feed, 1, |_| wind);
    }

    /// `count` steps under one `command` and `feed`, each in the wind that
    /// `wind` gives for the state at its start (the wind's own step): a
    /// control step of the simulation. The same flight as `count` calls of
    /// [`Stepper::step`] but for the attitude's re-orthonormalisation, done
    /// once at the end rather than after every sub-step (in between, the
    /// exponential map's rotations keep it orthonormal to a few roundings).
    pub fn steps(&self, s: &mut State, command: Vec3, feed: Vec3, count: usize, mut wind: impl FnMut(&State) -> Vec3) {
        for _ in 0..count {
            let air = wind(s);
            for _ in 0..self.n {
                substep(self.p, &self.k, s, command, feed, air, self.h);
            }
        }
        s.attitude = orthonormalise(&s.attitude);
    }
}

/// `x` within `lo..=hi` (for `lo <= hi`): what `f64::clamp` gives, NaN
/// included, without its check of the bounds' order (the sub-step's bounds
/// are the vehicle's limits, ordered once and for all).
#[inline]
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

fn substep(p: &Params, c: &Constants, s: &mut State, command: Vec3, feed: Vec3, wind: Vec3, h: f64) {
    let (f, di) = thrust_vector(p, c, s, command, feed);
    s.integral += di * h;
    // Attitude: the body z axis towards the thrust vector, heading held:
    // b₂ along b₃ × x, b₁ = b₂ × b₃.
    let b3 = unit_or(f, Vec3::z());
    let b2 = unit_or(Vec3::new(0.0, b3[2], -b3[1]), Vec3::y());
    let b1 = b2.cross(&b3);
    let m = s.attitude.matrix();
    let (r0, r1, r2) = (m.column(0), m.column(1), m.column(2));
    // e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨, (R_dᵀ R)_ij = b_i · r_j.
    let er = Vec3::new(
        0.5 * (b3.dot(&r1) - b2.dot(&r2)),
        0.5 * (b1.dot(&r2) - b3.dot(&r0)),
        0.5 * (b2.dot(&r0) - b1.dot(&r1)),
    );
    let j = p.inertia;
    let w = s.rates;
    let jw = j.component_mul(&w);
    let gyro = w.cross(&jw);
    // −J ω_n² e_R − J 2 ζ ω_n ω + ω × Jω, clamped.
    let torque = Vec3::from_fn(|k, _| {
        clamp(c.stiffness[k] * er[k] - c.damping[k] * w[k] + gyro[k], -p.max_torque[k], p.max_torque[k])
    });
    // Collective thrust: the thrust vector along the body axis.
    let axis = r2.into_owned();
    let thrust = clamp(f.dot(&axis), 0.0, p.max_thrust);
    // Rigid body, semi-implicit.
    let wdot = Vec3::from_fn(|k, _| (torque[k] - gyro[k]) * c.inv_inertia[k]);
    s.rates += wdot * h;
    let air = s.velocity - wind;
    let force = axis * thrust + air * -p.drag;
    let acc = Vec3::new(force[0] * c.inv_mass, force[1] * c.inv_mass, force[2] * c.inv_mass - G);
    s.velocity += acc * h;
    s.position += s.velocity * h;
    s.attitude = Rotation::from_matrix_unchecked(m * exp_so3(s.rates * h));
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
    fn the_exponential_map_is_the_rotation_by_the_vector() {
        // Either side of the series' bound and far beyond it, along every
        // axis and a skew one: nalgebra's rotation by the scaled axis.
        for th in [0.0, 1e-9, 1e-4, 0.01, 0.0299, 0.0301, 0.1, 1.0, 3.0] {
            for axis in [Vec3::x(), Vec3::y(), Vec3::z(), Vec3::new(0.3, -0.5, 0.81).normalize()] {
                let w = axis * th;
                let ours = exp_so3(w);
                let theirs = *Rotation::new(w).matrix();
                let err = (ours - theirs).abs().max();
                assert!(err < 4.0 * f64::EPSILON, "θ {th}: {err:e}\n{ours}\n{theirs}");
                let ortho = (ours.transpose() * ours - Mat3::identity()).abs().max();
                assert!(ortho < 4.0 * f64::EPSILON, "θ {th}: not orthonormal by {ortho:e}");
            }
        }
    }

    #[test]
    fn a_control_step_is_its_sub_steps_flown_in_turn() {
        // `steps` re-orthonormalises once at the end; `step` after every
        // sub-step: the same flight to a few roundings, in a gusty wind
        // that depends on the state as the simulation's does.
        let p = params();
        let stepper = Stepper::new(&p, 0.01);
        let gust = |s: &State| Vec3::new(3.0 * (s.position[2]).sin(), -2.0, 0.5 * s.velocity[0].cos());
        let (mut a, mut b) =
            (State::at_rest(Vec3::new(0.0, 0.0, 10.0), 0.0), State::at_rest(Vec3::new(0.0, 0.0, 10.0), 0.0));
        for k in 0..400 {
            #[allow(clippy::cast_precision_loss)]
            let cmd = Vec3::new(4.0 * (k as f64 * 0.05).sin(), 2.0, -0.5);
            stepper.steps(&mut a, cmd, Vec3::zeros(), 5, gust);
            for _ in 0..5 {
                let w = gust(&b);
                stepper.step(&mut b, cmd, Vec3::zeros(), w);
            }
        }
        assert!((a.position - b.position).norm() < 1e-9, "{:?} vs {:?}", a.position, b.position);
        assert!((a.velocity - b.velocity).norm() < 1e-9, "{:?} vs {:?}", a.velocity, b.velocity);
        let m = a.attitude.matrix();
        assert!((m.transpose() * m - Mat3::identity()).abs().max() < 1e-15);
        assert!((m - b.attitude.matrix()).abs().max() < 1e-9);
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
