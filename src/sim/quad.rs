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

use nalgebra::{Matrix3, Vector3};
use simba::simd::{SimdBool, SimdPartialOrd, SimdRealField, SimdValue, WideF64x4};

use crate::math::{Mat3, Rotation, TINY, Vec3, unit_or};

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

/// Four vehicles' numbers side by side, one lane each.
pub type Wide = WideF64x4;

/// What a sub-step computes with: one vehicle's numbers (`f64`) or four
/// vehicles' side by side ([`Wide`]). The sub-step is one generic
/// function, and every operation in it is lane by lane (additions,
/// products, quotients and square roots, each rounded as the `f64` one;
/// comparisons and choices by lane), so each lane of a [`Wide`] sub-step
/// is the one-vehicle sub-step, bit for bit.
pub trait Lane: SimdRealField<Element = f64> + Copy {
    /// a = sin θ / θ and b = (1 − cos θ) / θ² of θ² = `t2`: below
    /// [`SERIES_THETA2`] from their series (exact to rounding, without the
    /// sine, cosine and square root), else from the sine and cosine.
    fn rodrigues(t2: Self) -> (Self, Self);
}

/// The series of [`Lane::rodrigues`].
#[inline]
fn rodrigues_series<T: Lane>(t2: T) -> (T, T) {
    let c = |x: f64| T::splat(x);
    let one = c(1.0);
    (
        one - t2 / c(6.0) * (one - t2 / c(20.0) * (one - t2 / c(42.0))),
        c(0.5) * (one - t2 / c(12.0) * (one - t2 / c(30.0) * (one - t2 / c(56.0)))),
    )
}

impl Lane for f64 {
    #[inline]
    fn rodrigues(t2: f64) -> (f64, f64) {
        if t2 < SERIES_THETA2 {
            rodrigues_series(t2)
        } else {
            let th = t2.sqrt();
            let (sin, cos) = th.sin_cos();
            (sin / th, (1.0 - cos) / t2)
        }
    }
}

impl Lane for Wide {
    #[inline]
    fn rodrigues(t2: Wide) -> (Wide, Wide) {
        let (mut a, mut b) = rodrigues_series(t2);
        // A lane past the series' bound (a fast turn) takes the one-vehicle
        // coefficients.
        if !t2.simd_lt(Wide::splat(SERIES_THETA2)).all() {
            for lane in 0..Wide::LANES {
                let t = t2.extract(lane);
                if t >= SERIES_THETA2 || t.is_nan() {
                    let (x, y) = f64::rodrigues(t);
                    a.replace(lane, x);
                    b.replace(lane, y);
                }
            }
        }
        (a, b)
    }
}

/// Rodrigues: the rotation by the vector `w` (axis times angle), as a
/// matrix, I + a·K + b·K² with K = [w]× — written I(1 − b θ²) + a K +
/// b w wᵀ, since K² = w wᵀ − θ² I, with a and b of [`Lane::rodrigues`].
fn exp_so3<T: Lane>(w: Vector3<T>) -> Matrix3<T> {
    let t2 = w.dot(&w);
    let (a, b) = T::rodrigues(t2);
    let d = T::splat(1.0) - b * t2;
    let (x, y, z) = (w[0], w[1], w[2]);
    let (bx, by, bz) = (b * x, b * y, b * z);
    let (ax, ay, az) = (a * x, a * y, a * z);
    Matrix3::new(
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

/// `x` within `lo..=hi` (for `lo <= hi`), lane by lane: what `f64::clamp`
/// gives, NaN included, without its check of the bounds' order (the
/// sub-step's bounds are the vehicle's limits, ordered once and for all).
#[inline]
fn clamp<T: Lane>(x: T, lo: T, hi: T) -> T {
    lo.select(x.simd_lt(lo), hi.select(x.simd_gt(hi), x))
}

/// [`unit_or`], lane by lane: `v · (1/|v|)`, or `fallback` where `v` is
/// at most [`TINY`] long (or NaN).
#[inline]
fn unit_or_lanes<T: Lane>(v: Vector3<T>, fallback: Vector3<T>) -> Vector3<T> {
    let n = v.norm();
    let unit = v * (T::splat(1.0) / n);
    let has = n.simd_gt(T::splat(TINY));
    Vector3::new(unit[0].select(has, fallback[0]), unit[1].select(has, fallback[1]), unit[2].select(has, fallback[2]))
}

/// One vehicle's state in a sub-step (or four vehicles', lane by lane).
#[derive(Clone, Copy, Debug)]
struct Body<T: Lane> {
    position: Vector3<T>,
    velocity: Vector3<T>,
    attitude: Matrix3<T>,
    rates: Vector3<T>,
    integral: Vector3<T>,
    floor: T,
}

impl Body<f64> {
    fn of(s: &State) -> Body<f64> {
        Body {
            position: s.position,
            velocity: s.velocity,
            attitude: *s.attitude.matrix(),
            rates: s.rates,
            integral: s.integral,
            floor: s.floor,
        }
    }

    fn store(&self, s: &mut State) {
        s.position = self.position;
        s.velocity = self.velocity;
        s.attitude = Rotation::from_matrix_unchecked(self.attitude);
        s.rates = self.rates;
        s.integral = self.integral;
    }
}

/// Four vectors as one of four lanes.
fn wide3(v: [Vec3; 4]) -> Vector3<Wide> {
    Vector3::from_fn(|k, _| Wide::from([v[0][k], v[1][k], v[2][k], v[3][k]]))
}

/// Lane `lane` of a vector of lanes.
fn lane3(v: &Vector3<Wide>, lane: usize) -> Vec3 {
    Vec3::from_fn(|k, _| v[k].extract(lane))
}

impl Body<Wide> {
    fn of(s: &[State; 4]) -> Body<Wide> {
        let m = |r: usize, c: usize| Wide::from(std::array::from_fn::<f64, 4, _>(|l| s[l].attitude.matrix()[(r, c)]));
        Body {
            position: wide3(std::array::from_fn(|l| s[l].position)),
            velocity: wide3(std::array::from_fn(|l| s[l].velocity)),
            attitude: Matrix3::from_fn(m),
            rates: wide3(std::array::from_fn(|l| s[l].rates)),
            integral: wide3(std::array::from_fn(|l| s[l].integral)),
            floor: Wide::from(std::array::from_fn::<f64, 4, _>(|l| s[l].floor)),
        }
    }

    fn store(&self, s: &mut [State; 4]) {
        for (lane, s) in s.iter_mut().enumerate() {
            s.position = lane3(&self.position, lane);
            s.velocity = lane3(&self.velocity, lane);
            s.attitude = Rotation::from_matrix_unchecked(Mat3::from_fn(|r, c| self.attitude[(r, c)].extract(lane)));
            s.rates = lane3(&self.rates, lane);
            s.integral = lane3(&self.integral, lane);
        }
    }
}

/// What every sub-step works out from the parameters alone (in lanes of
/// `T`: the same numbers in each).
#[derive(Clone, Copy, Debug)]
struct Constants<T: Lane> {
    mass: T,
    max_thrust: T,
    velocity_p: T,
    velocity_i: T,
    /// −drag.
    neg_drag: T,
    /// tan(max_tilt).
    tan_tilt: T,
    /// drag / mass.
    drag_per_mass: T,
    /// max_thrust².
    max_thrust2: T,
    /// −J ω_n², per axis.
    stiffness: Vector3<T>,
    /// J 2 ζ ω_n, per axis.
    damping: Vector3<T>,
    /// The principal moments of inertia J.
    inertia: Vector3<T>,
    /// The largest body torques, and their negatives.
    max_torque: Vector3<T>,
    min_torque: Vector3<T>,
    /// 1 / mass.
    inv_mass: T,
    /// 1 / J, per axis.
    inv_inertia: Vector3<T>,
    /// The sub-step, s.
    h: T,
}

impl<T: Lane> Constants<T> {
    fn of(p: &Params, h: f64) -> Constants<T> {
        let j = p.inertia;
        let (wn, z) = (p.attitude_wn, p.attitude_zeta);
        let s = |x: f64| T::splat(x);
        let v = |f: &dyn Fn(usize) -> f64| Vector3::from_fn(|k, _| T::splat(f(k)));
        Constants {
            mass: s(p.mass),
            max_thrust: s(p.max_thrust),
            velocity_p: s(p.velocity_p),
            velocity_i: s(p.velocity_i),
            neg_drag: s(-p.drag),
            tan_tilt: s(p.max_tilt.tan()),
            drag_per_mass: s(p.drag / p.mass),
            max_thrust2: s(p.max_thrust * p.max_thrust),
            stiffness: v(&|k| -j[k] * wn * wn),
            damping: v(&|k| j[k] * 2.0 * z * wn),
            inertia: v(&|k| j[k]),
            max_torque: v(&|k| p.max_torque[k]),
            min_torque: v(&|k| -p.max_torque[k]),
            inv_mass: s(1.0 / p.mass),
            inv_inertia: v(&|k| 1.0 / j[k]),
            h: s(h),
        }
    }
}

/// The thrust vector (world, N) the velocity loop asks for, with the
/// integral's rate of change; the vertical takes priority over the
/// horizontal within the thrust and tilt limits.
#[inline]
fn thrust_vector<T: Lane>(
    c: &Constants<T>,
    s: &Body<T>,
    command: &Vector3<T>,
    feed: &Vector3<T>,
) -> (Vector3<T>, Vector3<T>) {
    let zero = T::splat(0.0);
    let e = command - s.velocity;
    // The command's own acceleration and the known drag at the commanded
    // speed (no wind assumed) are fed forward.
    let acc = e * c.velocity_p + s.integral * c.velocity_i + command * c.drag_per_mass + feed;
    let fz = clamp(c.mass * (acc[2] + T::splat(G)), zero, c.max_thrust);
    let rest = c.max_thrust2 - fz * fz;
    let room = rest.select(rest.simd_gt(zero), zero).simd_sqrt();
    let tilt = fz * c.tan_tilt;
    let max_xy = tilt.select(tilt.simd_le(room), room);
    let fxy = [c.mass * acc[0], c.mass * acc[1]];
    // Forces of newtons: the squares neither overflow nor underflow where
    // it matters, so no `hypot`.
    let nxy = (fxy[0] * fxy[0] + fxy[1] * fxy[1]).simd_sqrt();
    let one = T::splat(1.0);
    let k = (max_xy / nxy).select(nxy.simd_gt(max_xy) & nxy.simd_gt(zero), one);
    let saturated = k.simd_lt(one) | fz.simd_le(zero) | fz.simd_ge(c.max_thrust);
    // No wind-up while saturated: the integral holds.
    let di = Vector3::new(zero.select(saturated, e[0]), zero.select(saturated, e[1]), zero.select(saturated, e[2]));
    (Vector3::new(fxy[0] * k, fxy[1] * k, fz), di)
}

/// Advances `s` by `dt` under the velocity `command` (m/s), its rate of
/// change `feed` (m/s², fed forward, as a flight stack does with its
/// set-point generator's acceleration) and the `wind` (air velocity, m/s).
pub fn step(p: &Params, s: &mut State, command: Vec3, feed: Vec3, wind: Vec3, dt: f64) {
    Stepper::new(p, dt).step(s, command, feed, wind);
}

/// [`step`] for a fixed `dt`, what it works out once (the sub-steps, the
/// tilt limit's tangent, the reciprocals of the mass and inertia) worked
/// out beforehand, for one vehicle and for four side by side.
#[derive(Clone, Copy, Debug)]
pub struct Stepper {
    n: usize,
    one: Constants<f64>,
    four: Constants<Wide>,
}

impl Stepper {
    /// Steps of `dt` for a vehicle of parameters `p`.
    #[must_use]
    pub fn new(p: &Params, dt: f64) -> Stepper {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = ((p.attitude_wn * dt / 0.2).ceil() as usize).max(1);
        #[allow(clippy::cast_precision_loss)]
        let h = dt / n as f64;
        Stepper { n, one: Constants::of(p, h), four: Constants::of(p, h) }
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
            let mut b = Body::<f64>::of(s);
            for _ in 0..self.n {
                substep(&self.one, &mut b, &command, &feed, &air);
            }
            b.store(s);
        }
        s.attitude = orthonormalise(&s.attitude);
    }

    /// [`Stepper::steps`] for four vehicles side by side, in a wind that
    /// does not depend on their states: vehicle `l` under `command[l]` and
    /// `feed[l]`, its step `k` in the wind `air[l][k]` (`count` = the
    /// shortest of the four). Each state as `steps` leaves it, bit for bit
    /// (the one sub-step, lane by lane).
    pub fn steps4(&self, s: &mut [State; 4], command: &[Vec3; 4], feed: &[Vec3; 4], air: [&[Vec3]; 4]) {
        let count = air.iter().map(|a| a.len()).min().unwrap_or(0);
        let (cmd, ff) = (wide3(*command), wide3(*feed));
        let mut b = Body::<Wide>::of(s);
        for winds in (0..count).map(|k| std::array::from_fn(|l| air[l][k])) {
            let wind = wide3(winds);
            for _ in 0..self.n {
                substep(&self.four, &mut b, &cmd, &ff, &wind);
            }
        }
        b.store(s);
        for s in s.iter_mut() {
            s.attitude = orthonormalise(&s.attitude);
        }
    }
}

/// One integration step of the vehicle's loops and dynamics (or four
/// vehicles', lane by lane).
#[inline]
fn substep<T: Lane>(c: &Constants<T>, s: &mut Body<T>, command: &Vector3<T>, feed: &Vector3<T>, wind: &Vector3<T>) {
    let h = c.h;
    let (zero, one) = (T::splat(0.0), T::splat(1.0));
    let (f, di) = thrust_vector(c, s, command, feed);
    s.integral += di * h;
    // Attitude: the body z axis towards the thrust vector, heading held:
    // b₂ along b₃ × x, b₁ = b₂ × b₃.
    let b3 = unit_or_lanes(f, Vector3::new(zero, zero, one));
    let b2 = unit_or_lanes(Vector3::new(zero, b3[2], -b3[1]), Vector3::new(zero, one, zero));
    let b1 = b2.cross(&b3);
    let m = s.attitude;
    let (r0, r1, r2) = (m.column(0), m.column(1), m.column(2));
    // e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨, (R_dᵀ R)_ij = b_i · r_j.
    let half = T::splat(0.5);
    let er = Vector3::new(
        half * (b3.dot(&r1) - b2.dot(&r2)),
        half * (b1.dot(&r2) - b3.dot(&r0)),
        half * (b2.dot(&r0) - b1.dot(&r1)),
    );
    let w = s.rates;
    let jw = c.inertia.component_mul(&w);
    let gyro = w.cross(&jw);
    // −J ω_n² e_R − J 2 ζ ω_n ω + ω × Jω, clamped.
    let torque = Vector3::from_fn(|k, _| {
        clamp(c.stiffness[k] * er[k] - c.damping[k] * w[k] + gyro[k], c.min_torque[k], c.max_torque[k])
    });
    // Collective thrust: the thrust vector along the body axis.
    let axis = r2.into_owned();
    let thrust = clamp(f.dot(&axis), zero, c.max_thrust);
    // Rigid body, semi-implicit.
    let wdot = Vector3::from_fn(|k, _| (torque[k] - gyro[k]) * c.inv_inertia[k]);
    s.rates += wdot * h;
    let air = s.velocity - wind;
    let force = axis * thrust + air * c.neg_drag;
    let acc = Vector3::new(force[0] * c.inv_mass, force[1] * c.inv_mass, force[2] * c.inv_mass - T::splat(G));
    s.velocity += acc * h;
    s.position += s.velocity * h;
    s.attitude = m * exp_so3(s.rates * h);
    // The ground holds it up (and, touching it, still).
    let below = s.position[2].simd_lt(s.floor);
    s.position[2] = s.floor.select(below, s.position[2]);
    let stop = below & s.velocity[2].simd_lt(zero);
    s.velocity = Vector3::new(
        zero.select(stop, s.velocity[0]),
        zero.select(stop, s.velocity[1]),
        zero.select(stop, s.velocity[2]),
    );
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

    /// Four vehicles flown side by side are each the vehicle flown alone,
    /// bit for bit, whatever each lane does: sitting on the ground and
    /// pushed into it, climbing at full thrust, tilted to the limit by a
    /// fast horizontal command, spun past the exponential map's series
    /// bound, in gusts of its own; and a lane that is NaN leaves the others
    /// alone.
    #[test]
    fn four_vehicles_side_by_side_fly_as_each_alone() {
        let p = params();
        let stepper = Stepper::new(&p, 0.01);
        let spun = State { rates: Vec3::new(9.0, -4.0, 2.0), ..State::at_rest(Vec3::new(3.0, 1.0, 20.0), 0.0) };
        let starts = [
            State::at_rest(Vec3::new(0.0, 0.0, 0.0), 0.0),
            State::at_rest(Vec3::new(2.0, 0.0, 10.0), 0.0),
            State::at_rest(Vec3::new(-2.0, 5.0, 30.0), 1.0),
            spun,
        ];
        let commands = |k: usize| -> [Vec3; 4] {
            #[allow(clippy::cast_precision_loss)]
            let t = k as f64 * 0.05;
            [
                Vec3::new(0.0, 0.0, -3.0),
                Vec3::new(0.5 * t.sin(), 0.0, 40.0),
                Vec3::new(30.0 * (2.0 * t).cos(), -20.0, -1.0),
                Vec3::new(-1.0, 2.0 * t.cos(), 0.5),
            ]
        };
        let gust = |l: usize, k: usize, j: usize| {
            #[allow(clippy::cast_precision_loss)]
            let x = (l * 31 + k * 7 + j) as f64;
            Vec3::new(4.0 * (0.3 * x).sin(), -3.0 + (0.11 * x).cos(), 0.7 * (0.05 * x).sin())
        };
        let check = |starts: [State; 4], nan_lane: Option<usize>| {
            let mut four = starts;
            let mut alone = starts;
            let mut feed = [Vec3::zeros(); 4];
            for k in 0..300 {
                let mut c = commands(k);
                if let Some(l) = nan_lane {
                    c[l] = Vec3::new(f64::NAN, 0.0, 0.0);
                }
                let air: Vec<Vec<Vec3>> = (0..4).map(|l| (0..5).map(|j| gust(l, k, j)).collect()).collect();
                stepper.steps4(&mut four, &c, &feed, [&air[0], &air[1], &air[2], &air[3]]);
                for l in 0..4 {
                    let mut j = 0;
                    stepper.steps(&mut alone[l], c[l], feed[l], 5, |_| {
                        j += 1;
                        air[l][j - 1]
                    });
                }
                for l in 0..4 {
                    if Some(l) == nan_lane {
                        continue;
                    }
                    let (a, b) = (four[l], alone[l]);
                    let bits = |s: &State| -> Vec<u64> {
                        s.position
                            .iter()
                            .chain(&s.velocity)
                            .chain(s.attitude.matrix().iter())
                            .chain(&s.rates)
                            .chain(&s.integral)
                            .map(|x| x.to_bits())
                            .collect()
                    };
                    assert_eq!(bits(&a), bits(&b), "lane {l} at step {k}: {a:?} against {b:?}");
                }
                feed = c.map(|v| v * 0.1);
            }
            four
        };
        let end = check(starts, None);
        assert!(end[0].grounded(), "lane 0 left the ground: {:?}", end[0]);
        assert!(end[1].position[2] > 30.0, "lane 1 did not climb: {:?}", end[1]);
        let end = check(starts, Some(2));
        assert!(end[2].position[0].is_nan(), "the NaN lane flew: {:?}", end[2]);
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
