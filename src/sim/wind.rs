//! Wind: a steady horizontal wind plus Dryden turbulence with the
//! low-altitude parameters of MIL-F-8785C (the same as MIL-HDBK-1797's).
//!
//! **Intensities and scales.** With h the height above ground in feet,
//! clamped to 10–1000 ft, and W₂₀ the wind speed at 20 ft that names the
//! level (15 kt light, 30 kt moderate, 45 kt severe),
//!
//! - σ_w = 0.1 W₂₀, σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4;
//! - L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (ft).
//!
//! The intensities come from the level alone, as is standard practice: the
//! show's steady wind speed does not enter them (it sets the mean wind and
//! how fast the turbulence passes, below). At 1000 ft the three components
//! are isotropic (σ equal, L = 1000 ft). MIL-HDBK-1797 writes L_w = h/2
//! and transfer functions with 2L in place of L; the spectra are the same.
//!
//! **Axes.** The longitudinal gust u lies along the mean wind (the
//! horizontal direction the wind blows *towards*, `from` + π), the lateral
//! gust v across it (90° counter-clockwise of u, horizontal), the vertical
//! gust w along +z (up; the processes are symmetric, so the sign convention
//! does not matter). Without a steady wind the axes still follow `from`.
//!
//! **Spectra.** Frozen turbulence passed at speed V (in time, T = L/V):
//!
//! - H_u(s) = σ_u √(2L_u/(πV)) / (1 + T_u s): a first-order Gauss–Markov
//!   process, autocorrelation e^{−τ/T_u};
//! - H_v(s) = σ_v √(L_v/(πV)) (1 + √3 T_v s) / (1 + T_v s)², and H_w
//!   alike: autocorrelation σ²(1 − τ/(2T)) e^{−τ/T}.
//!
//! V = max(airspeed, steady wind speed, 1 m/s): the airspeed given to
//! [`Wind::step`] (the vehicle's speed through the air), but never below
//! the mean wind (a hovering vehicle sees the field blow past at the wind
//! speed), nor below 1 m/s, where Taylor's frozen-field hypothesis would
//! otherwise stretch the gusts without bound.
//!
//! **Discretisation: exact.** Each filter runs on a normalised state whose
//! output has unit stationary variance, then scaled by σ: a step of any
//! length gives the sampled values exactly the continuous statistics, and
//! a change of altitude or airspeed between steps (new σ, L, V) keeps the
//! state at its stationary distribution. With r = V dt / L and a = e^{−r}:
//!
//! - u: x ← a x + √(1 − a²) η;
//! - v, w: the cascade x₁' = (−x₁ + √(2T) n)/T, x₂' = (x₁ − x₂)/T, output
//!   y = (√3 x₁ + (1 − √3) x₂)/√2, which is H's (√3 + (1 − √3)/(1 + Ts)
//!   = (1 + √3 Ts)/(1 + Ts)) with unit variance. Its stationary
//!   covariance is P = [[1, ½], [½, ½]]; the zero-order-hold transition is
//!   Φ = a [[1, 0], [r, 1]] and the noise covariance Q = P − Φ P Φᵀ =
//!   [[g₀, g₁/2], [g₁/2, g₂/2]], gₙ = 1 − e^{−2r} Σ_{k≤n} (2r)^k/k!
//!   (computed without cancellation for small r); x ← Φ x + chol(Q) η.
//!
//! The states start from the stationary distribution, so turbulence is
//! statistically steady from t = 0. Each vehicle draws from its own stream
//! of the show's seed; the same seed and vehicle give the same wind.

use crate::ir::Turbulence;
use crate::rng::Rng;

/// Metres per foot.
const FT: f64 = 0.3048;
/// Metres per second per knot (1852 m an hour).
const KT: f64 = 1852.0 / 3600.0;
/// The lowest turbulence-passing speed, m/s.
const MIN_PASSING_SPEED: f64 = 1.0;
/// The lowest altitude of the low-altitude model, ft.
const H_MIN_FT: f64 = 10.0;
/// Its highest, ft.
const H_MAX_FT: f64 = 1000.0;
/// The RNG stream of vehicle 0's wind ("wind"); vehicle i takes this + i.
const STREAM: u64 = 0x7769_6e64 << 32;
/// Beyond this many correlation lengths per step the state is drawn afresh
/// (e^{−700} is below every f64), which keeps r·e^{−r} finite.
const R_MAX: f64 = 700.0;

/// The height of the low-altitude model, ft: `altitude_m` clamped to
/// 10–1000 ft (a NaN altitude counts as the lowest).
// max then min, not clamp: a NaN altitude becomes 10 ft.
#[allow(clippy::manual_clamp)]
fn height_ft(altitude_m: f64) -> f64 {
    (altitude_m / FT).max(H_MIN_FT).min(H_MAX_FT)
}

/// W₂₀, the wind speed at 20 ft that names a turbulence level, m/s: 15,
/// 30 and 45 kt for light, moderate and severe (0 for none).
#[must_use]
pub fn wind_at_20ft(turbulence: Turbulence) -> f64 {
    let knots = match turbulence {
        Turbulence::None => 0.0,
        Turbulence::Light => 15.0,
        Turbulence::Moderate => 30.0,
        Turbulence::Severe => 45.0,
    };
    knots * KT
}

/// The turbulence intensities [σ_u, σ_v, σ_w] at `altitude_m` (height
/// above ground), m/s: σ_w = 0.1 W₂₀ and σ_u = σ_v = σ_w / (0.177 +
/// 0.000823 h)^0.4, h in ft clamped to 10–1000. Zero for
/// [`Turbulence::None`].
#[must_use]
pub fn intensities(turbulence: Turbulence, altitude_m: f64) -> [f64; 3] {
    parameters(turbulence, altitude_m).0
}

/// The turbulence scale lengths [L_u, L_v, L_w] at `altitude_m` (height
/// above ground), m: L_w = h and L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
/// h in ft clamped to 10–1000.
#[must_use]
pub fn scales(altitude_m: f64) -> [f64; 3] {
    parameters(Turbulence::None, altitude_m).1
}

/// [`intensities`] and [`scales`] together, with one power.
fn parameters(turbulence: Turbulence, altitude_m: f64) -> ([f64; 3], [f64; 3]) {
    let h = height_ft(altitude_m);
    // (0.177 + 0.000823 h)^0.4; the 1.2 power is its cube.
    let p = (0.177 + 0.000_823 * h).powf(0.4);
    let sigma_w = 0.1 * wind_at_20ft(turbulence);
    let l_u = h / (p * p * p) * FT;
    ([sigma_w / p, sigma_w / p, sigma_w], [l_u, l_u, h * FT])
}

/// [g₀, g₁, g₂] at x = 2r, gₙ(x) = 1 − e^{−x} Σ_{k≤n} x^k/k! (the
/// regularised lower incomplete gamma function P(n + 1, x)), accurate for
/// small x too, given a = e^{−r} and a − 1 (so e^{−x} = a²).
fn gamma_tails(r: f64, a: f64, a_minus_1: f64) -> [f64; 3] {
    let x = 2.0 * r;
    let exp_x = a * a;
    // 1 − a² = (1 − a)(1 + a), without cancellation.
    let g0 = -a_minus_1 * (1.0 + a);
    if x < 1.0 {
        // e^{−x} Σ_{k>n} x^k/k!: sums of positive terms.
        let mut term = x * x * x / 6.0;
        let mut sum = 0.0;
        let mut order = 3.0;
        while term > 0.5 * f64::EPSILON * sum {
            sum += term;
            order += 1.0;
            term *= x / order;
        }
        let g2 = exp_x * sum;
        [g0, g2 + exp_x * 0.5 * x * x, g2]
    } else {
        [g0, 1.0 - exp_x * (1.0 + x), 1.0 - exp_x * (1.0 + x + 0.5 * x * x)]
    }
}

/// a = e^{−r} and a − 1, without cancellation.
fn decay(r: f64) -> (f64, f64) {
    let a_minus_1 = (-r).exp_m1();
    (1.0 + a_minus_1, a_minus_1)
}

/// The ziggurat's layers (Marsaglia and Tsang's method, in Doornik's
/// form): 128 of equal area under the normal density's right half, the
/// base layer's right edge at [`ZIG_R`], each of area [`ZIG_V`].
const ZIG_LAYERS: usize = 128;
/// The base layer's right edge, where the tail begins.
const ZIG_R: f64 = 3.442_619_855_899;
/// Each layer's area.
const ZIG_V: f64 = 9.912_563_035_262_17e-3;

/// The ziggurat's tables: each layer's right edge x_i (x₀ the base's
/// equivalent width V / f(R), x₁ = R, x_128 = 0) and x_{i+1} / x_i. One
/// set for the program ([`Ziggurat::tables`]), worked out at its first
/// use.
#[derive(Debug)]
pub struct Ziggurat {
    x: [f64; ZIG_LAYERS + 1],
    ratio: [f64; ZIG_LAYERS],
}

impl Ziggurat {
    /// The tables (worked out once).
    #[must_use]
    pub fn tables() -> &'static Ziggurat {
        static TABLES: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
        TABLES.get_or_init(|| {
            let mut x = [0.0; ZIG_LAYERS + 1];
            let mut f = (-0.5 * ZIG_R * ZIG_R).exp();
            x[0] = ZIG_V / f;
            x[1] = ZIG_R;
            for i in 2..ZIG_LAYERS {
                x[i] = (-2.0 * (ZIG_V / x[i - 1] + f).ln()).sqrt();
                f = (-0.5 * x[i] * x[i]).exp();
            }
            let ratio = std::array::from_fn(|i| x[i + 1] / x[i]);
            Ziggurat { x, ratio }
        })
    }

    /// One draw's layer and signed uniform: the low 7 bits of 64 and
    /// the top 53 (disjoint bits, so independent), the uniform in [−1, 1)
    /// exact in an f64.
    #[inline]
    fn layer(rng: &mut Rng) -> (usize, f64) {
        let bits = rng.next_u64();
        #[allow(clippy::cast_precision_loss)]
        let u = ((bits >> 11) as f64) * (2.0 / 9_007_199_254_740_992.0) - 1.0;
        #[allow(clippy::cast_possible_truncation)]
        let i = (bits & 0x7F) as usize;
        (i, u)
    }

    /// A standard normal number by the ziggurat method: one 64-bit draw
    /// gives the layer and a signed uniform; inside the layer's rectangle
    /// under the density (98.8 % of the draws) that is all. Otherwise the
    /// wedge is sampled by rejection against the density, and the base
    /// layer's overhang from the tail beyond R (Marsaglia's tail method).
    /// The same distribution as [`Rng::next_normal`]'s polar method, from
    /// other draws, at a fraction of its cost (no logarithm, square root or
    /// division on the fast path).
    #[inline]
    pub fn normal(&self, rng: &mut Rng) -> f64 {
        let (i, u) = Ziggurat::layer(rng);
        if u.abs() < self.ratio[i] {
            return u * self.x[i];
        }
        self.beyond(rng, i, u)
    }

    /// [`Ziggurat::normal`] when its first draw `(i, u)` fell outside the
    /// layer's rectangle: the wedge, the tail, or a draw again.
    #[cold]
    #[inline(never)]
    fn beyond(&self, rng: &mut Rng, mut i: usize, mut u: f64) -> f64 {
        loop {
            if i == 0 {
                // The tail beyond R, on the side of u's sign.
                loop {
                    let a = (1.0 - rng.next_f64()).ln() / ZIG_R;
                    let b = (1.0 - rng.next_f64()).ln();
                    if -2.0 * b >= a * a {
                        return if u < 0.0 { a - ZIG_R } else { ZIG_R - a };
                    }
                }
            }
            // The wedge between x_{i+1} and x_i: accept under the density.
            let x = u * self.x[i];
            let f0 = (-0.5 * (self.x[i] * self.x[i] - x * x)).exp();
            let f1 = (-0.5 * (self.x[i + 1] * self.x[i + 1] - x * x)).exp();
            if f1 + rng.next_f64() * (f0 - f1) < 1.0 {
                return x;
            }
            (i, u) = Ziggurat::layer(rng);
            if u.abs() < self.ratio[i] {
                return u * self.x[i];
            }
        }
    }
}

/// A standard normal number by the ziggurat method
/// ([`Ziggurat::normal`] with [`Ziggurat::tables`]).
#[must_use]
pub fn ziggurat_normal(rng: &mut Rng) -> f64 {
    Ziggurat::tables().normal(rng)
}

/// How a [`Wind`] draws its normal numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Normals {
    /// [`Rng::next_normal`] (the polar method).
    Polar,
    /// [`Ziggurat::normal`]: the same distribution, other draws, cheaper.
    Ziggurat,
}

/// A standard normal number: from the ziggurat `zig` when there is one,
/// else by the polar method.
#[inline]
fn draw(rng: &mut Rng, zig: Option<&Ziggurat>) -> f64 {
    match zig {
        Some(z) => z.normal(rng),
        None => rng.next_normal(),
    }
}

/// One exact step of the unit-variance first-order Gauss–Markov process:
/// x ← a x + √(1 − a²) η, given a and √(1 − a²) ([`Coefficients::first`]).
fn first_order_at(x: f64, (a, q_sqrt): (f64, f64), rng: &mut Rng, how: Option<&Ziggurat>) -> f64 {
    a * x + q_sqrt * draw(rng, how)
}

/// The first-order step's a = e^{−r} and √(1 − a²), given [`decay`] of r.
fn first_order_coefficients((a, a_minus_1): (f64, f64)) -> (f64, f64) {
    // 1 − a², the noise variance.
    let q = -a_minus_1 * (1.0 + a);
    (a, q.sqrt())
}

/// A step of the normalised second-order (Dryden v, w) state worked out
/// from r = V dt / L: a = e^{−r}, r, and the Cholesky factor of its noise
/// covariance (l₁₁, l₂₁, l₂₂).
#[derive(Clone, Copy, Debug, PartialEq)]
struct SecondOrder {
    a: f64,
    r: f64,
    l11: f64,
    l21: f64,
    l22: f64,
}

impl SecondOrder {
    /// The step of r, given [`decay`] of r.
    fn of(r: f64, (a, a_minus_1): (f64, f64)) -> SecondOrder {
        let [g0, g1, g2] = gamma_tails(r, a, a_minus_1);
        // Cholesky of Q = [[g₀, g₁/2], [g₁/2, g₂/2]] (g₀ = 0 only when r = 0).
        let l11 = g0.sqrt();
        let l21 = if l11 > 0.0 { 0.5 * g1 / l11 } else { 0.0 };
        let l22 = (0.5 * g2 - l21 * l21).max(0.0).sqrt();
        SecondOrder { a, r, l11, l21, l22 }
    }

    /// One exact step of the state `x`.
    fn step(&self, x: [f64; 2], rng: &mut Rng, how: Option<&Ziggurat>) -> [f64; 2] {
        let n1 = draw(rng, how);
        let n2 = draw(rng, how);
        [self.a * x[0] + self.l11 * n1, self.a * (self.r * x[0] + x[1]) + self.l21 * n1 + self.l22 * n2]
    }
}

/// What a step of the turbulence works out from its length, the altitude
/// and the airspeed before it draws anything: the intensities, and each
/// filter's decay and noise factors ([`Wind::coefficients`]). A step with
/// them ([`Wind::step_with`]) is exact for those parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    /// [σ_u, σ_v, σ_w], m/s.
    sigma: [f64; 3],
    /// The u filter's a and √(1 − a²).
    first: (f64, f64),
    /// The v filter's step.
    v: SecondOrder,
    /// The w filter's step.
    w: SecondOrder,
}

/// The unit-variance Dryden v/w output of a normalised second-order state.
fn second_order_output(x: [f64; 2]) -> f64 {
    let s3 = 3.0_f64.sqrt();
    (s3 * x[0] + (1.0 - s3) * x[1]) * std::f64::consts::FRAC_1_SQRT_2
}

/// One vehicle's wind: the steady wind and its own Dryden turbulence state.
#[derive(Clone, Debug)]
pub struct Wind {
    /// The steady wind velocity, m/s (horizontal).
    steady: [f64; 3],
    /// Its speed, m/s.
    speed: f64,
    /// The horizontal unit vector the wind blows towards (the u axis).
    along: [f64; 2],
    /// The level.
    turbulence: Turbulence,
    /// This vehicle's stream.
    rng: Rng,
    /// The ziggurat its steps' normal numbers are drawn from, if not by
    /// the polar method.
    zig: Option<&'static Ziggurat>,
    /// The normalised u state.
    u: f64,
    /// The normalised v state.
    v: [f64; 2],
    /// The normalised w state.
    w: [f64; 2],
}

impl Wind {
    /// The wind of `vehicle`: a steady `steady_speed` (m/s) blowing from
    /// `from` (rad, counter-clockwise from +X; it blows towards `from` + π)
    /// and `turbulence` drawn from `seed`'s stream for this vehicle. The
    /// turbulence starts at its stationary distribution; with
    /// [`Turbulence::None`] no random number is drawn.
    #[must_use]
    pub fn new(steady_speed: f64, from: f64, turbulence: Turbulence, seed: u64, vehicle: usize) -> Wind {
        let along = [-from.cos(), -from.sin()];
        let mut rng = Rng::new(seed, STREAM.wrapping_add(vehicle as u64));
        let (mut u, mut v, mut w) = (0.0, [0.0; 2], [0.0; 2]);
        if turbulence != Turbulence::None {
            // Stationary: x₁ ~ N(0, 1), x₂ | x₁ ~ N(x₁/2, 1/4).
            let stationary = |rng: &mut Rng| {
                let x1 = rng.next_normal();
                [x1, 0.5 * x1 + 0.5 * rng.next_normal()]
            };
            u = rng.next_normal();
            v = stationary(&mut rng);
            w = stationary(&mut rng);
        }
        Wind {
            steady: [steady_speed * along[0], steady_speed * along[1], 0.0],
            speed: steady_speed.abs(),
            along,
            turbulence,
            rng,
            zig: None,
            u,
            v,
            w,
        }
    }

    /// The same wind with its steps' normal numbers drawn as `how` says
    /// (from the same stream; the stationary start is drawn by
    /// [`Wind::new`] either way): [`Normals::Ziggurat`] gives turbulence
    /// of the same statistics from other draws.
    #[must_use]
    pub fn drawing(mut self, how: Normals) -> Wind {
        self.zig = match how {
            Normals::Polar => None,
            Normals::Ziggurat => Some(Ziggurat::tables()),
        };
        self
    }

    /// The steady wind velocity, m/s (world frame, horizontal).
    #[must_use]
    pub fn steady(&self) -> [f64; 3] {
        self.steady
    }

    /// Advances the turbulence by `dt` seconds (a negative or NaN `dt`
    /// counts as 0) at `altitude_m` above ground with the vehicle moving
    /// through the air at `airspeed` (m/s), and returns the wind velocity
    /// there and then: steady plus turbulence, m/s, world frame, z up.
    /// [`Turbulence::None`] returns exactly the steady wind.
    pub fn step(&mut self, dt: f64, altitude_m: f64, airspeed: f64) -> [f64; 3] {
        match self.coefficients(dt, altitude_m, airspeed) {
            Some(c) => self.step_with(&c),
            None => self.steady,
        }
    }

    /// What [`Wind::step`] works out from `dt`, `altitude_m` and
    /// `airspeed` before it draws (`None` for [`Turbulence::None`]): a step
    /// with them is [`Wind::step_with`], and several steps of the same
    /// length at nearly the same altitude and airspeed may share them.
    #[must_use]
    pub fn coefficients(&self, dt: f64, altitude_m: f64, airspeed: f64) -> Option<Coefficients> {
        if self.turbulence == Turbulence::None {
            return None;
        }
        let passing = airspeed.max(self.speed).max(MIN_PASSING_SPEED);
        // Not passing × max(dt, 0): ∞ × 0 would be NaN.
        let distance = if dt > 0.0 { passing * dt } else { 0.0 };
        let (sigma, [l_u, l_v, l_w]) = parameters(self.turbulence, altitude_m);
        let r = |l: f64| (distance / l).min(R_MAX);
        // L_u = L_v: one decay for both (the same as two).
        let (r_u, r_v, r_w) = (r(l_u), r(l_v), r(l_w));
        let d_u = decay(r_u);
        let d_v = if r_v.to_bits() == r_u.to_bits() { d_u } else { decay(r_v) };
        Some(Coefficients {
            sigma,
            first: first_order_coefficients(d_u),
            v: SecondOrder::of(r_v, d_v),
            w: SecondOrder::of(r_w, decay(r_w)),
        })
    }

    /// Advances the turbulence by the step `c` stands for and returns the
    /// wind velocity then: [`Wind::step`] with its coefficients worked out
    /// beforehand (the same bits).
    pub fn step_with(&mut self, c: &Coefficients) -> [f64; 3] {
        self.u = first_order_at(self.u, c.first, &mut self.rng, self.zig);
        self.v = c.v.step(self.v, &mut self.rng, self.zig);
        self.w = c.w.step(self.w, &mut self.rng, self.zig);
        let gust = self.gust(c.sigma);
        [self.steady[0] + gust[0], self.steady[1] + gust[1], self.steady[2] + gust[2]]
    }

    /// The turbulence alone at the current state, world frame, m/s, with
    /// the intensities `sigma` = [σ_u, σ_v, σ_w].
    fn gust(&self, sigma: [f64; 3]) -> [f64; 3] {
        let [s_u, s_v, s_w] = sigma;
        let u = s_u * self.u;
        let v = s_v * second_order_output(self.v);
        let w = s_w * second_order_output(self.w);
        // Lateral: z × along, 90° counter-clockwise of the wind's heading.
        let [ax, ay] = self.along;
        [u * ax - v * ay, u * ay + v * ax, w]
    }
}

#[cfg(test)]
// Exact comparisons are the point where they appear: determinism, and the
// steady wind returned untouched.
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;
    const ALTITUDE: f64 = 30.0;
    const AIRSPEED: f64 = 5.0;
    const VEHICLES: usize = 40;
    const STEPS: usize = 100_000;

    /// Ensemble sums of gust components (u, v, w) = (−x, −y, z).
    struct Sums {
        /// Σ x², per component.
        squares: [f64; 3],
        /// How many samples.
        count: f64,
        /// Per lag, per component: Σ x(t) x(t + lag) and Σ (x(t)² + x(t +
        /// lag)²)/2.
        lagged: Vec<[[f64; 2]; 3]>,
    }

    impl Sums {
        /// The root mean square of `component` (the processes have zero
        /// mean).
        fn rms(&self, component: usize) -> f64 {
            (self.squares[component] / self.count).sqrt()
        }

        /// The autocorrelation of `component` at the `lag`-th lag.
        fn rho(&self, lag: usize, component: usize) -> f64 {
            let [cross, square] = self.lagged[lag][component];
            cross / square
        }
    }

    /// The sums over `vehicles` independent runs of `steps` steps at
    /// `altitude` of `seed`'s wind blowing from +X with no steady speed,
    /// with the autocorrelation sums at `lags` (in steps).
    fn sums(
        turbulence: Turbulence,
        altitude: f64,
        (seed, how): (u64, Normals),
        vehicles: usize,
        steps: usize,
        lags: &[usize],
    ) -> Sums {
        let mut out = Sums { squares: [0.0; 3], count: 0.0, lagged: vec![[[0.0; 2]; 3]; lags.len()] };
        for vehicle in 0..vehicles {
            let mut wind = Wind::new(0.0, 0.0, turbulence, seed, vehicle).drawing(how);
            let series: Vec<[f64; 3]> = (0..steps)
                .map(|_| {
                    let g = wind.step(DT, altitude, AIRSPEED);
                    [-g[0], -g[1], g[2]]
                })
                .collect();
            for x in &series {
                for (square, xc) in out.squares.iter_mut().zip(x) {
                    *square += xc * xc;
                }
                out.count += 1.0;
            }
            for (lag, sums) in lags.iter().zip(&mut out.lagged) {
                for (a, b) in series.iter().zip(&series[*lag..]) {
                    for c in 0..3 {
                        sums[c][0] += a[c] * b[c];
                        sums[c][1] += 0.5 * (a[c] * a[c] + b[c] * b[c]);
                    }
                }
            }
        }
        out
    }

    #[test]
    fn parameters_follow_the_standard() {
        // At 1000 ft: isotropic, L = 1000 ft.
        let top = 1000.0 * FT;
        let s = intensities(Turbulence::Moderate, top);
        for x in s {
            assert!((x - 0.1 * 30.0 * KT).abs() < 1e-12, "{s:?}");
        }
        for l in scales(top) {
            assert!((l - top).abs() < 1e-9);
        }
        // Light at 20 ft: σ_w = 1.5 kt, σ_u = σ_w / 0.19346^0.4.
        let s = intensities(Turbulence::Light, 20.0 * FT);
        assert!((s[2] - 1.5 * 0.514_444).abs() < 1e-5, "{s:?}");
        assert!((s[0] - s[2] / (0.177 + 0.000_823 * 20.0_f64).powf(0.4)).abs() < 1e-12);
        let l = scales(20.0 * FT);
        assert!((l[2] - 20.0 * FT).abs() < 1e-12);
        assert!((l[0] - 20.0 * FT / 0.193_46_f64.powf(1.2)).abs() < 1e-9, "{l:?}");
        // Clamped below 10 ft and above 1000 ft; none is calm.
        assert_eq!(scales(0.0), scales(10.0 * FT));
        assert_eq!(scales(f64::NAN), scales(10.0 * FT));
        assert_eq!(intensities(Turbulence::Severe, 5000.0), intensities(Turbulence::Severe, top));
        assert_eq!(intensities(Turbulence::None, 30.0), [0.0; 3]);
        // Severe is three times light.
        let (light, severe) = (intensities(Turbulence::Light, 30.0), intensities(Turbulence::Severe, 30.0));
        assert!(light.iter().zip(severe).all(|(l, s)| (3.0 * l - s).abs() < 1e-12));
    }

    #[test]
    fn gamma_tails_match_their_closed_form() {
        let tails = |r: f64| {
            let (a, a_minus_1) = decay(r);
            gamma_tails(r, a, a_minus_1)
        };
        for r in [0.005_f64, 0.05, 0.25, 0.4999, 0.5, 1.0, 5.0, 400.0] {
            let (x, e): (f64, f64) = (2.0 * r, (-2.0 * r).exp());
            let want = [1.0 - e, 1.0 - e * (1.0 + x), 1.0 - e * (1.0 + x + 0.5 * x * x)];
            let got = tails(r);
            // The closed form loses ~ε/want to cancellation.
            for (g, w) in got.iter().zip(want) {
                assert!((g - w).abs() <= 1e-15 + 1e-12 * w, "{r}: {got:?} {want:?}");
            }
        }
        // For small x the leading terms x^{n+1}/(n+1)!, where the closed
        // form has cancelled away.
        let [g0, g1, g2] = tails(0.5e-4);
        assert!((g0 / 1e-4 - 1.0).abs() < 1e-4 && (g1 / 0.5e-8 - 1.0).abs() < 1e-4, "{g0} {g1}");
        assert!((g2 / (1e-12 / 6.0) - 1.0).abs() < 1e-4, "{g2}");
        assert_eq!(tails(0.0), [0.0; 3]);
    }

    #[test]
    fn standard_deviations_match_sigma() {
        // Moderate, 40 vehicles × 1000 s at 30 m, V = 5 m/s: 1300
        // correlation times of u and v (T = 30.5 s), 6500 of w (6.1 s). The
        // estimates' standard errors (measured over 20 other seeds) are
        // 2 % (u), 1.1 % (v), 0.6 % (w); the bounds are 4–7 of them. (This
        // seed's σ_u comes out 4.3 % low.)
        // The ziggurat's draws (the simulation's) within the same bounds.
        let sigma = intensities(Turbulence::Moderate, ALTITUDE);
        for how in [Normals::Polar, Normals::Ziggurat] {
            let sums = sums(Turbulence::Moderate, ALTITUDE, (2024, how), VEHICLES, STEPS, &[]);
            for (axis, want) in sigma.into_iter().enumerate() {
                let got = sums.rms(axis);
                assert!(
                    (got / want - 1.0).abs() < [0.08, 0.08, 0.03][axis],
                    "{how:?}, axis {axis}: {got} vs σ = {want}"
                );
            }
        }
        // Light and severe run the same normalised states, scaled by 1/2 and
        // 3/2 (W₂₀ = 15 and 45 kt against 30): their standard deviations
        // are moderate's times those, to rounding.
        let mut runs = [Turbulence::Light, Turbulence::Moderate, Turbulence::Severe]
            .map(|level| Wind::new(0.0, 0.0, level, 2024, 0));
        for _ in 0..10_000 {
            let [light, moderate, severe] = runs.each_mut().map(|w| w.step(DT, ALTITUDE, AIRSPEED));
            for c in 0..3 {
                assert!((light[c] - 0.5 * moderate[c]).abs() <= 1e-12 * moderate[c].abs().max(1.0));
                assert!((severe[c] - 1.5 * moderate[c]).abs() <= 1e-12 * moderate[c].abs().max(1.0));
            }
        }
    }

    #[test]
    fn autocorrelation_has_the_dryden_shape() {
        // Moderate at 3 m (10 ft), V = 5 m/s: T_u = T_v = 4.6 s, T_w =
        // 0.61 s; 40 vehicles × 1000 s. The standard errors (measured over
        // 20 other seeds) are 0.008 (u), 0.006 (v), 0.003 (w, w at 2T, u
        // at 1 s); the bounds are 4–6 of them. (This seed's first 40
        // vehicles draw u 3–4 standard errors low, ρ_u − e^{−1} = −0.021
        // and −0.010 at 1 s; over 200 vehicles the bias is +0.0007.)
        let altitude = 3.0;
        let [l_u, l_v, l_w] = scales(altitude);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let lag = |l: f64| (l / AIRSPEED / DT).round() as usize;
        let lags = [lag(l_u), lag(l_v), lag(l_w), lag(2.0 * l_w), 100];
        // The same bounds for the ziggurat's draws (the simulation's).
        for how in [Normals::Polar, Normals::Ziggurat] {
            dryden_shape(&sums(Turbulence::Moderate, altitude, (2024, how), VEHICLES, STEPS, &lags), l_u);
        }
    }

    /// The autocorrelations `autocorrelation_has_the_dryden_shape` asks for.
    fn dryden_shape(sums: &Sums, l_u: f64) {
        // u at lag L/V: e^{−1}.
        let e1 = (-1.0_f64).exp();
        let rho_u = sums.rho(0, 0);
        assert!((rho_u - e1).abs() < 0.04, "{rho_u}");
        // v and w at lag L/V: (1 − 1/2) e^{−1}; w at 2L/V: 0 (the lateral
        // correlation crosses zero there).
        let rho_v = sums.rho(1, 1);
        assert!((rho_v - 0.5 * e1).abs() < 0.04, "{rho_v}");
        let rho_w = sums.rho(2, 2);
        assert!((rho_w - 0.5 * e1).abs() < 0.015, "{rho_w}");
        let rho_w2 = sums.rho(3, 2);
        assert!(rho_w2.abs() < 0.015, "{rho_w2}");
        // And u at a short lag, 1 s: e^{−V τ/L}.
        let rho_short = sums.rho(4, 0);
        assert!((rho_short - (-AIRSPEED * 1.0 / l_u).exp()).abs() < 0.015, "{rho_short}");
    }

    #[test]
    fn the_ziggurat_draws_the_standard_normal() {
        // 10⁶ draws: the mean, variance and fourth moment (standard errors
        // 0.001, 0.0014, 0.01), the shares beyond 1, 2 and 3 (0.3173,
        // 0.0455, 0.0027: errors 0.0005, 0.0002, 0.00005) and beyond the
        // base layer's edge R = 3.4426 (the tail's own sampler: 5.76e-4,
        // error 2.4e-5), each side alike; the bounds are 5 errors.
        let mut rng = Rng::new(5, 9);
        let n = 1_000_000;
        let xs: Vec<f64> = (0..n).map(|_| ziggurat_normal(&mut rng)).collect();
        #[allow(clippy::cast_precision_loss)]
        let share = |f: &dyn Fn(f64) -> bool| xs.iter().filter(|&&x| f(x)).count() as f64 / f64::from(n);
        let moment = |k: i32| xs.iter().map(|x| x.powi(k)).sum::<f64>() / f64::from(n);
        assert!(moment(1).abs() < 0.005, "mean {}", moment(1));
        assert!((moment(2) - 1.0).abs() < 0.007, "variance {}", moment(2));
        assert!((moment(4) - 3.0).abs() < 0.05, "fourth moment {}", moment(4));
        for (beyond, want, err) in [(1.0, 0.317_31, 5e-4), (2.0, 0.045_50, 2.1e-4), (3.0, 0.002_70, 5.2e-5)] {
            let got = share(&|x: f64| x.abs() > beyond);
            assert!((got - want).abs() < 5.0 * err, "beyond {beyond}: {got} vs {want}");
        }
        let (hi, lo) = (share(&|x: f64| x > ZIG_R), share(&|x: f64| x < -ZIG_R));
        assert!((hi - 2.88e-4).abs() < 5.0 * 1.7e-5 && (lo - 2.88e-4).abs() < 5.0 * 1.7e-5, "tails {hi}, {lo}");
        // Deterministic: the same stream, the same draws.
        let mut again = Rng::new(5, 9);
        assert!(xs[..1000].iter().all(|&x| x.to_bits() == ziggurat_normal(&mut again).to_bits()));
    }

    #[test]
    fn steady_wind_blows_away_from_its_origin() {
        let mut from_x = Wind::new(5.0, 0.0, Turbulence::None, 1, 0);
        let g = from_x.step(DT, ALTITUDE, AIRSPEED);
        assert!((g[0] + 5.0).abs() < 1e-12 && g[1].abs() < 1e-12 && g[2] == 0.0, "{g:?}");
        let from_y = Wind::new(3.0, std::f64::consts::FRAC_PI_2, Turbulence::None, 1, 0);
        let s = from_y.steady();
        assert!(s[0].abs() < 1e-12 && (s[1] + 3.0).abs() < 1e-12 && s[2] == 0.0, "{s:?}");
        // With turbulence the mean is the steady wind: 100 vehicles × 200 s
        // at 1 m altitude (T_u = 5.8 s at the 4 m/s wind), moderate (σ_u =
        // 3.0 m/s: the mean's standard error is 0.07 m/s), from the
        // south-west.
        let from = 1.25 * std::f64::consts::PI;
        let mut mean = [0.0; 3];
        let mut n = 0.0;
        for vehicle in 0..100 {
            let mut wind = Wind::new(4.0, from, Turbulence::Moderate, 9, vehicle);
            for _ in 0..2000 {
                let g = wind.step(0.1, 1.0, 0.0);
                for (m, x) in mean.iter_mut().zip(g) {
                    *m += x;
                }
                n += 1.0;
            }
        }
        let mean = mean.map(|m| m / n);
        let c = 4.0 * std::f64::consts::FRAC_1_SQRT_2;
        assert!((mean[0] - c).abs() < 0.3 && (mean[1] - c).abs() < 0.3 && mean[2].abs() < 0.3, "{mean:?}");
    }

    #[test]
    fn turbulence_components_follow_the_mean_wind() {
        // From +Y (blowing towards −y): u along −y, v along z × (−ŷ) = +x̂.
        let mut wind = Wind::new(2.0, std::f64::consts::FRAC_PI_2, Turbulence::Severe, 5, 0);
        let sigma = intensities(Turbulence::Severe, ALTITUDE);
        let [s_u, s_v, s_w] = sigma;
        // [√2, √2] is a unit output (√3 x₁ + (1 − √3) x₂ = x₁ when x₁ = x₂).
        let unit = [std::f64::consts::SQRT_2; 2];
        for (state, want) in [
            ((1.0, [0.0; 2], [0.0; 2]), [0.0, -s_u, 0.0]),
            ((0.0, unit, [0.0; 2]), [s_v, 0.0, 0.0]),
            ((0.0, [0.0; 2], unit), [0.0, 0.0, s_w]),
        ] {
            (wind.u, wind.v, wind.w) = state;
            let got = wind.gust(sigma);
            assert!(got.iter().zip(want).all(|(x, y)| (x - y).abs() < 1e-12), "{got:?} {want:?}");
        }
    }

    #[test]
    fn coefficients_held_over_a_control_step_change_the_gusts_by_little() {
        // A vehicle climbing at 5 m/s and speeding up through the air: the
        // simulation works the filters out at each control step's start
        // and holds them over its five sub-steps. The same draws, so the
        // gusts differ only by how far the parameters moved in 50 ms.
        let (mut fresh, mut held) =
            (Wind::new(3.0, 0.0, Turbulence::Moderate, 9, 4), Wind::new(3.0, 0.0, Turbulence::Moderate, 9, 4));
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        let steady = fresh.steady();
        for k in 0..2000 {
            let at = |s: usize| {
                #[allow(clippy::cast_precision_loss)]
                let t = (5 * k + s) as f64 * DT;
                (5.0 + 5.0 * t, 2.0 + 0.2 * t)
            };
            let (h0, v0) = at(0);
            let c = held.coefficients(DT, h0, v0).unwrap_or_else(|| panic!("no turbulence"));
            for s in 0..5 {
                let (h, v) = at(s);
                let a = fresh.step(DT, h, v);
                let b = held.step_with(&c);
                if k == 0 && s == 0 {
                    // The first step is the same step.
                    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
                }
                for i in 0..3 {
                    worst = worst.max((a[i] - b[i]).abs());
                    scale = scale.max((a[i] - steady[i]).abs());
                }
            }
        }
        // Gusts of metres per second (moderate turbulence), the held
        // filters' within a hundredth of them of the fresh filters'.
        assert!(scale > 1.0, "{scale}");
        assert!(worst < 0.01 * scale, "held coefficients moved a gust by {worst} m/s of {scale}");
        assert!(worst > 0.0, "held coefficients changed nothing: the test tests nothing");
    }

    #[test]
    fn deterministic_per_vehicle() {
        let sequence = |seed, vehicle| {
            let mut wind = Wind::new(2.0, 0.3, Turbulence::Light, seed, vehicle);
            (0..100).map(|i| wind.step(DT, 10.0 + f64::from(i), 3.0)).collect::<Vec<_>>()
        };
        let a = sequence(7, 3);
        let bits = |s: &[[f64; 3]]| s.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&sequence(7, 3)));
        for other in [sequence(7, 4), sequence(8, 3)] {
            assert!(a.iter().zip(&other).all(|(x, y)| x.iter().zip(y).all(|(p, q)| p != q)));
        }
    }

    #[test]
    fn no_turbulence_is_exactly_steady() {
        let mut wind = Wind::new(6.5, 2.0, Turbulence::None, 3, 1);
        let steady = wind.steady();
        assert_eq!(steady, [-6.5 * 2.0_f64.cos(), -6.5 * 2.0_f64.sin(), 0.0]);
        for i in 0..1000 {
            let t = f64::from(i);
            assert_eq!(wind.step(0.01 * t, t, 0.1 * t).map(f64::to_bits), steady.map(f64::to_bits));
        }
    }

    #[test]
    fn odd_steps_stay_finite_and_stationary() {
        // dt of 0, negative, NaN and huge; altitude and airspeed NaN or
        // infinite: the wind stays finite, and a huge step draws afresh.
        let mut wind = Wind::new(1.0, 0.0, Turbulence::Severe, 4, 0);
        let before = wind.step(0.0, 30.0, 5.0);
        assert_eq!(wind.step(0.0, 30.0, 5.0), before);
        assert_eq!(wind.step(-1.0, 30.0, 5.0), before);
        assert_eq!(wind.step(f64::NAN, 30.0, 5.0), before);
        for (dt, h, v) in
            [(1e9, 30.0, 5.0), (0.01, f64::NAN, f64::NAN), (0.01, f64::INFINITY, f64::INFINITY), (1e-12, 0.0, 0.0)]
        {
            assert!(wind.step(dt, h, v).iter().all(|x| x.is_finite()), "{dt} {h} {v}");
        }
        // A long step keeps the stationary variance (exact discretisation):
        // 4000 vehicles, one 2 s step each (3.3 T), w at 3 m.
        let sigma = intensities(Turbulence::Severe, 3.0)[2];
        let mut sum = 0.0;
        for vehicle in 0..4000 {
            let mut wind = Wind::new(0.0, 0.0, Turbulence::Severe, 6, vehicle);
            sum += wind.step(2.0, 3.0, 5.0)[2].powi(2);
        }
        let got = (sum / 4000.0).sqrt();
        assert!((got / sigma - 1.0).abs() < 0.05, "{got} {sigma}");
    }
}
