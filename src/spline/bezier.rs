//! Trajectories as piecewise cubic Bézier curves, and the smallest distance
//! between two of them over an interval, bounded for every t (not sampled).
//!
//! On a piece, the difference of two cubic trajectories is a cubic per axis;
//! its squared norm is a polynomial of degree 6 whose Bernstein coefficients
//! bound it from below and above (the convex hull property). The minimum is
//! found by subdividing (de Casteljau) where the lower bound is below the
//! best value seen, until the bound and the best value agree to a tolerance:
//! the result is a certified interval [lower, upper] for the true minimum.
//! This is the foundation the verification pass builds on; any piecewise
//! polynomial of degree ≤ 3 (our B-splines, and the lines, quadratic and
//! cubic Béziers of Skybrush files) can be written in this form.

/// One cubic piece on [t0, t1]: control points per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    /// Start time, s.
    pub t0: f64,
    /// End time, s.
    pub t1: f64,
    /// Bézier control points.
    pub ctrl: [[f64; 3]; 4],
}

impl Piece {
    /// The piece of a uniform cubic B-spline with control points `p` (four)
    /// on [t0, t1]: the same curve in Bézier form.
    #[must_use]
    pub fn from_bspline(p: &[[f64; 3]; 4], t0: f64, t1: f64) -> Piece {
        let c = |a: f64, b: f64, c: f64, d: f64| -> [f64; 3] {
            std::array::from_fn(|k| (a * p[0][k] + b * p[1][k] + c * p[2][k] + d * p[3][k]) / 6.0)
        };
        Piece {
            t0,
            t1,
            ctrl: [c(1.0, 4.0, 1.0, 0.0), c(0.0, 4.0, 2.0, 0.0), c(0.0, 2.0, 4.0, 0.0), c(0.0, 1.0, 4.0, 1.0)],
        }
    }

    /// A straight line at constant speed, as a cubic.
    #[must_use]
    pub fn line(a: [f64; 3], b: [f64; 3], t0: f64, t1: f64) -> Piece {
        let at = |s: f64| -> [f64; 3] { std::array::from_fn(|k| a[k] + (b[k] - a[k]) * s) };
        Piece { t0, t1, ctrl: [a, at(1.0 / 3.0), at(2.0 / 3.0), b] }
    }

    /// Position at local parameter u in [0, 1].
    #[must_use]
    pub fn at(&self, u: f64) -> [f64; 3] {
        let s = 1.0 - u;
        let w = [s * s * s, 3.0 * s * s * u, 3.0 * s * u * u, u * u * u];
        std::array::from_fn(|k| (0..4).map(|i| w[i] * self.ctrl[i][k]).sum())
    }
}

impl Piece {
    /// A cubic Bézier piece from its control points.
    #[must_use]
    pub fn cubic(ctrl: [[f64; 3]; 4], t0: f64, t1: f64) -> Piece {
        Piece { t0, t1, ctrl }
    }

    /// A quadratic Bézier piece, raised to degree 3 (the same curve).
    #[must_use]
    pub fn quadratic(p: [[f64; 3]; 3], t0: f64, t1: f64) -> Piece {
        let mix = |a: [f64; 3], b: [f64; 3]| -> [f64; 3] { std::array::from_fn(|k| (a[k] + 2.0 * b[k]) / 3.0) };
        Piece { t0, t1, ctrl: [p[0], mix(p[0], p[1]), mix(p[2], p[1]), p[2]] }
    }

    /// The same curve on the sub-interval [s0, s1] of [t0, t1] (flight
    /// time), by two de Casteljau splits. The whole interval is returned
    /// unchanged, bit for bit.
    #[must_use]
    pub fn restrict(&self, s0: f64, s1: f64) -> Piece {
        if s0 <= self.t0 && s1 >= self.t1 {
            return *self;
        }
        let dt = self.t1 - self.t0;
        if dt <= 0.0 {
            return Piece { t0: s0, t1: s1, ..*self };
        }
        let u0 = ((s0 - self.t0) / dt).clamp(0.0, 1.0);
        let u1 = ((s1 - self.t0) / dt).clamp(0.0, 1.0);
        let parts: [[f64; 4]; 3] = std::array::from_fn(|k| {
            let c: [f64; 4] = std::array::from_fn(|i| self.ctrl[i][k]);
            // [0, u1], then its part from u0 / u1.
            let (left, _) = split_at(&c, u1);
            if u1 > 0.0 { split_at(&left, u0 / u1).1 } else { left }
        });
        let ctrl: [[f64; 3]; 4] = std::array::from_fn(|i| std::array::from_fn(|k| parts[k][i]));
        Piece { t0: s0.max(self.t0), t1: s1.min(self.t1), ctrl }
    }

    /// The first time the altitude reaches `h` (to 1e-9 of the interval),
    /// or `None` when it stays below.
    #[must_use]
    pub fn first_reaching(&self, h: f64) -> Option<f64> {
        let z: [f64; 4] = std::array::from_fn(|i| self.ctrl[i][2] - h);
        crossing(&z).map(|u| self.t0 + u * (self.t1 - self.t0))
    }

    /// The last time the altitude is at or above `h`, or `None`.
    #[must_use]
    pub fn last_reaching(&self, h: f64) -> Option<f64> {
        let z: [f64; 4] = std::array::from_fn(|i| self.ctrl[3 - i][2] - h);
        crossing(&z).map(|u| self.t1 - u * (self.t1 - self.t0))
    }
}

/// The smallest u in [0, 1] where the cubic with Bernstein coefficients
/// `c` is ≥ 0 (within 1e-9), by subdivision; `None` when it stays below.
fn crossing(c: &[f64; 4]) -> Option<f64> {
    let mut stack = vec![(*c, 0.0f64, 1.0f64)];
    while let Some((c, u0, w)) = stack.pop() {
        if c.iter().all(|&x| x < 0.0) {
            continue;
        }
        if c[0] >= 0.0 {
            return Some(u0);
        }
        if w < 1e-9 {
            return Some(u0 + w);
        }
        let (l, r) = split(&c);
        stack.push((r, u0 + 0.5 * w, 0.5 * w));
        stack.push((l, u0, 0.5 * w));
    }
    None
}

/// Splits Bézier coefficients at u: (left on [0, u], right on [u, 1]).
fn split_at<const N: usize>(c: &[f64; N], u: f64) -> ([f64; N], [f64; N]) {
    let mut work = *c;
    let mut left = [0.0; N];
    let mut right = [0.0; N];
    for r in 0..N {
        left[r] = work[0];
        right[N - 1 - r] = work[N - 1 - r];
        for i in 0..N - 1 - r {
            work[i] = work[i] * (1.0 - u) + work[i + 1] * u;
        }
    }
    (left, right)
}

/// Binomial coefficients up to 6.
const BINOM: [[f64; 7]; 7] = {
    let mut b = [[0.0; 7]; 7];
    let mut n = 0;
    while n < 7 {
        b[n][0] = 1.0;
        let mut k = 1;
        while k <= n {
            b[n][k] = b[n - 1][k - 1] + if k < n { b[n - 1][k] } else { 0.0 };
            k += 1;
        }
        n += 1;
    }
    b
};

/// Bernstein coefficients (degree 6) of |D(u)|², D the cubic difference
/// with control points `d`.
fn squared_norm(d: &[[f64; 3]; 4]) -> [f64; 7] {
    let mut h = [0.0; 7];
    for i in 0..4 {
        for j in 0..4 {
            let dot = d[i][0] * d[j][0] + d[i][1] * d[j][1] + d[i][2] * d[j][2];
            h[i + j] += BINOM[3][i] * BINOM[3][j] / BINOM[6][i + j] * dot;
        }
    }
    h
}

/// Splits Bézier coefficients at the middle: (left, right).
fn split<const N: usize>(c: &[f64; N]) -> ([f64; N], [f64; N]) {
    split_at(c, 0.5)
}

fn eval<const N: usize>(c: &[f64; N], u: f64) -> f64 {
    // de Casteljau.
    let mut w = *c;
    for r in 1..N {
        for i in 0..N - r {
            w[i] = w[i] * (1.0 - u) + w[i + 1] * u;
        }
    }
    w[0]
}

/// A lower bound of the squared distance between two pieces on the same
/// interval, from their Bernstein coefficients alone (no subdivision): a
/// pair whose bound is already clear needs no closer look.
#[must_use]
pub fn coarse_distance2(a: &Piece, b: &Piece, scale: [f64; 3]) -> f64 {
    let d: [[f64; 3]; 4] = std::array::from_fn(|i| std::array::from_fn(|k| (a.ctrl[i][k] - b.ctrl[i][k]) * scale[k]));
    squared_norm(&d).iter().copied().fold(f64::INFINITY, f64::min).max(0.0)
}

/// A lower bound of the squared clearance ratio of two pieces (the
/// cylinder model of [`min_clearance_ratio`]), from the Bernstein
/// coefficients alone.
#[must_use]
pub fn coarse_ratio2(a: &Piece, b: &Piece, xy: f64, z: f64) -> f64 {
    let (fh, fv) = clearance_polys(a, b, xy, z);
    let min = |c: &[f64; 7]| c.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
    min(&fh).max(min(&fv))
}

/// The squared horizontal and vertical offsets of two pieces, scaled by the
/// clearance sizes `xy` and `z`, as degree-6 Bernstein polynomials.
fn clearance_polys(a: &Piece, b: &Piece, xy: f64, z: f64) -> ([f64; 7], [f64; 7]) {
    let d: [[f64; 3]; 4] = std::array::from_fn(|i| std::array::from_fn(|k| a.ctrl[i][k] - b.ctrl[i][k]));
    let mut fh = [0.0; 7];
    let mut fv = [0.0; 7];
    for i in 0..4 {
        for j in 0..4 {
            let w = BINOM[3][i] * BINOM[3][j] / BINOM[6][i + j];
            fh[i + j] += w * (d[i][0] * d[j][0] + d[i][1] * d[j][1]) / (xy * xy);
            fv[i + j] += w * d[i][2] * d[j][2] / (z * z);
        }
    }
    (fh, fv)
}

/// The certified minimum of the distance between two pieces on the same
/// interval: `lower ≤ min_t |a(t) − b(t)| ≤ upper`, `upper − lower ≤ tol`
/// (m), with the time of `upper`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MinDistance {
    /// A lower bound of the minimum distance, m.
    pub lower: f64,
    /// A distance reached, m.
    pub upper: f64,
    /// When `upper` is reached, s.
    pub t: f64,
}

/// The minimum distance between `a` and `b` (which must share their
/// interval), to within `tol` metres.
#[must_use]
pub fn min_distance(a: &Piece, b: &Piece, tol: f64) -> MinDistance {
    let d: [[f64; 3]; 4] = std::array::from_fn(|i| std::array::from_fn(|k| a.ctrl[i][k] - b.ctrl[i][k]));
    min_of_max([squared_norm(&d)], a, tol)
}

/// The smallest value over the piece's interval of √max_k f_k(u), the f_k
/// squared quantities in Bernstein form (degree 6), bracketed to `tol`:
/// boxes are subdivided (de Casteljau) while the largest of their lower
/// bounds (each f_k's smallest coefficient) is below the best value reached
/// by more than `tol`, compared as square roots.
fn min_of_max<const K: usize>(fs: [[f64; 7]; K], a: &Piece, tol: f64) -> MinDistance {
    let value = |c: &[[f64; 7]; K], u: f64| c.iter().map(|f| eval(f, u)).fold(f64::NEG_INFINITY, f64::max);
    // Best value reached so far: the ends.
    let (e0, e1) = (value(&fs, 0.0), value(&fs, 1.0));
    let mut best = if e0 <= e1 { (e0, 0.0) } else { (e1, 1.0) };
    let mut stack = vec![(fs, 0.0f64, 1.0f64)];
    let mut lower = f64::INFINITY;
    let mut steps = 0usize;
    while let Some((c, u0, w)) = stack.pop() {
        steps += 1;
        // max_k f_k ≥ max_k min f_k on the box.
        let lo = c.iter().map(|f| f.iter().copied().fold(f64::INFINITY, f64::min).max(0.0)).fold(0.0, f64::max);
        let mid = value(&c, 0.5);
        if mid < best.0 {
            best = (mid, u0 + 0.5 * w);
        }
        // Settled: nothing here below the best by more than the tolerance,
        // or the box is tiny.
        if lo.sqrt() >= best.0.max(0.0).sqrt() - tol || w < 1e-12 || steps > 100_000 {
            lower = lower.min(lo);
            continue;
        }
        let halves = c.map(|f| split(&f));
        stack.push((halves.map(|h| h.1), u0 + 0.5 * w, 0.5 * w));
        stack.push((halves.map(|h| h.0), u0, 0.5 * w));
    }
    let upper = best.0.max(0.0).sqrt();
    let lower = lower.min(best.0).max(0.0).sqrt().min(upper);
    MinDistance { lower, upper, t: a.t0 + best.1 * (a.t1 - a.t0) }
}

/// The certified smallest clearance ratio of two vehicles modelled as
/// vertical cylinders (the contract's `min_clearance_ratio`): the minimum
/// over t of max(d_xy / (2r + m), |d_z| / (h + m)), ≥ 1 when the cylinders
/// plus the margin never touch. `xy` = 2r + m and `z` = h + m; the result
/// is bracketed to `tol` (in ratio units) like [`min_distance`].
#[must_use]
pub fn min_clearance_ratio(a: &Piece, b: &Piece, xy: f64, z: f64, tol: f64) -> MinDistance {
    let (fh, fv) = clearance_polys(a, b, xy, z);
    min_of_max([fh, fv], a, tol)
}

/// The certified maximum of a polynomial in Bernstein form on [0, 1]:
/// `lower ≤ max ≤ upper`, `upper − lower ≤ tol`, `at` where `lower` is
/// reached.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Max {
    /// A value reached.
    pub lower: f64,
    /// An upper bound.
    pub upper: f64,
    /// Where `lower` is reached (0 to 1).
    pub at: f64,
}

/// The maximum of the polynomial with Bernstein coefficients `c`, to `tol`.
#[must_use]
pub fn max_of<const N: usize>(c: &[f64; N], tol: f64) -> Max {
    let (e0, e1) = (c[0], c[N - 1]);
    let mut best = if e0 >= e1 { (e0, 0.0) } else { (e1, 1.0) };
    let mut upper = f64::NEG_INFINITY;
    let mut stack = vec![(*c, 0.0f64, 1.0f64)];
    let mut steps = 0usize;
    while let Some((c, u0, w)) = stack.pop() {
        steps += 1;
        let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mid = eval(&c, 0.5);
        if mid > best.0 {
            best = (mid, u0 + 0.5 * w);
        }
        if hi <= best.0 + tol || w < 1e-12 || steps > 100_000 {
            upper = upper.max(hi);
            continue;
        }
        let (l, r) = split(&c);
        stack.push((r, u0 + 0.5 * w, 0.5 * w));
        stack.push((l, u0, 0.5 * w));
    }
    Max { lower: best.0, upper: upper.max(best.0), at: best.1 }
}

impl Piece {
    /// The velocity's Bézier control points (degree 2), per unit of u.
    fn hodograph(&self) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|k| 3.0 * (self.ctrl[i + 1][k] - self.ctrl[i][k])))
    }

    /// Bernstein coefficients (degree 4) of the squared speed over the axes
    /// `axes`, m²/s².
    fn squared_speed(&self, axes: &[usize]) -> [f64; 5] {
        let h = self.hodograph();
        let dt = (self.t1 - self.t0).max(f64::MIN_POSITIVE);
        let mut c = [0.0; 5];
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = axes.iter().map(|&k| h[i][k] * h[j][k]).sum();
                c[i + j] += BINOM[2][i] * BINOM[2][j] / BINOM[4][i + j] * dot / (dt * dt);
            }
        }
        c
    }

    fn max_norm(&self, axes: &[usize], tol: f64) -> Max {
        let c = self.squared_speed(axes);
        // In squared units: with v₀ the larger speed at the ends (the
        // maximum is at least that), a bracket of 2·v₀·tol + tol² in v² is
        // one of at most tol + tol² / 2v₀ in v.
        let v0 = c[0].max(c[4]).max(0.0).sqrt();
        let m = max_of(&c, 2.0 * v0 * tol + tol * tol);
        Max { lower: m.lower.max(0.0).sqrt(), upper: m.upper.max(0.0).sqrt(), at: m.at }
    }

    /// Upper bounds of the speed, horizontal speed, climb and descent rates
    /// on the piece, from the Bernstein coefficients alone (m/s): a piece
    /// whose bounds are below what is known needs no closer look.
    #[must_use]
    pub fn coarse_speeds(&self) -> [f64; 4] {
        let top = |c: [f64; 5]| c.iter().copied().fold(0.0f64, f64::max).sqrt();
        let h = self.hodograph();
        let dt = (self.t1 - self.t0).max(f64::MIN_POSITIVE);
        let up = h.iter().map(|v| v[2] / dt).fold(f64::NEG_INFINITY, f64::max);
        let down = h.iter().map(|v| -v[2] / dt).fold(f64::NEG_INFINITY, f64::max);
        [top(self.squared_speed(&[0, 1, 2])), top(self.squared_speed(&[0, 1])), up, down]
    }

    /// The largest speed on the piece, m/s, certified to `tol` (m/s).
    #[must_use]
    pub fn max_speed(&self, tol: f64) -> Max {
        self.max_norm(&[0, 1, 2], tol)
    }

    /// The largest horizontal speed, m/s, certified to `tol`.
    #[must_use]
    pub fn max_horizontal_speed(&self, tol: f64) -> Max {
        self.max_norm(&[0, 1], tol)
    }

    /// The largest vertical velocity upwards (`sign` = 1) or downwards
    /// (`sign` = −1), m/s, certified to `tol`.
    #[must_use]
    pub fn max_vertical_speed(&self, sign: f64, tol: f64) -> Max {
        let h = self.hodograph();
        let dt = (self.t1 - self.t0).max(f64::MIN_POSITIVE);
        let c: [f64; 3] = std::array::from_fn(|i| sign * h[i][2] / dt);
        max_of(&c, tol)
    }

    /// The largest acceleration norm and vertical acceleration magnitude,
    /// with where (local parameter): the acceleration is linear in u, so
    /// both are convex and largest at an end — exact, no tolerance.
    #[must_use]
    pub fn max_acceleration(&self) -> ((f64, f64), (f64, f64)) {
        let (a0, a1) = (self.acceleration(0.0), self.acceleration(1.0));
        let n = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let norm = if n(a1) > n(a0) { (n(a1), 1.0) } else { (n(a0), 0.0) };
        let vert = if a1[2].abs() > a0[2].abs() { (a1[2].abs(), 1.0) } else { (a0[2].abs(), 0.0) };
        (norm, vert)
    }

    /// The jerk, m/s³: constant on a cubic piece, 6 (p₃ − 3p₂ + 3p₁ − p₀)
    /// / T³ (T the piece's duration), so its norm is the piece's maximum
    /// exactly.
    #[must_use]
    pub fn jerk(&self) -> [f64; 3] {
        let t = self.t1 - self.t0;
        let c = &self.ctrl;
        std::array::from_fn(|d| 6.0 * (c[3][d] - 3.0 * c[2][d] + 3.0 * c[1][d] - c[0][d]) / (t * t * t))
    }

    /// The largest value of the linear function n·(x, y) − c over the piece
    /// (n a unit normal of a geofence edge pointing outwards: > 0 is
    /// outside), certified to `tol`.
    #[must_use]
    pub fn max_outside(&self, n: [f64; 2], c: f64, tol: f64) -> Max {
        let f: [f64; 4] = std::array::from_fn(|i| n[0] * self.ctrl[i][0] + n[1] * self.ctrl[i][1] - c);
        max_of(&f, tol)
    }

    /// The largest horizontal speed while below altitude `h`: a vehicle
    /// below its navigation altitude moves only vertically. Certified to
    /// `tol`: `upper` bounds the horizontal speed at every instant the
    /// altitude is below `h − tol_z`; `lower` is reached at an instant below
    /// `h`. `None` when the piece never goes below `h − tol_z`.
    #[must_use]
    pub fn max_horizontal_speed_below(&self, h: f64, tol_z: f64, tol: f64) -> Option<Max> {
        let z: [f64; 4] = std::array::from_fn(|i| self.ctrl[i][2]);
        let v = self.squared_speed(&[0, 1]);
        let est = v.iter().copied().fold(0.0f64, f64::max).sqrt();
        let tol2 = 2.0 * est * tol + tol * tol;
        let mut best: Option<(f64, f64)> = None;
        let mut upper = f64::NEG_INFINITY;
        let mut stack = vec![(z, v, 0.0f64, 1.0f64)];
        let mut steps = 0usize;
        while let Some((z, v, u0, w)) = stack.pop() {
            steps += 1;
            let zmin = z.iter().copied().fold(f64::INFINITY, f64::min);
            if zmin >= h - tol_z {
                continue;
            }
            let vmax = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            // Values reached inside the box, where it is below h.
            for (x, zc, vc) in [(0.0, z[0], v[0]), (1.0, z[3], v[4]), (0.5, eval(&z, 0.5), eval(&v, 0.5))] {
                if zc < h && best.is_none_or(|b| vc > b.0) {
                    best = Some((vc, u0 + x * w));
                }
            }
            let reached = best.map_or(f64::NEG_INFINITY, |b| b.0);
            if vmax <= reached + tol2 || w < 1e-9 || steps > 100_000 {
                upper = upper.max(vmax);
                continue;
            }
            let (zl, zr) = split(&z);
            let (vl, vr) = split(&v);
            stack.push((zr, vr, u0 + 0.5 * w, 0.5 * w));
            stack.push((zl, vl, u0, 0.5 * w));
        }
        if upper == f64::NEG_INFINITY {
            return None;
        }
        let (lo, at) = best.unwrap_or((0.0, 0.0));
        Some(Max { lower: lo.max(0.0).sqrt(), upper: upper.max(lo).max(0.0).sqrt(), at })
    }

    /// The largest and smallest altitude on the piece (certified to `tol`).
    #[must_use]
    pub fn altitude_range(&self, tol: f64) -> (Max, Max) {
        let z: [f64; 4] = std::array::from_fn(|i| self.ctrl[i][2]);
        let neg: [f64; 4] = z.map(|x| -x);
        let low = max_of(&neg, tol);
        (max_of(&z, tol), Max { lower: -low.lower, upper: -low.upper, at: low.at })
    }

    /// Velocity at local parameter u, m/s.
    #[must_use]
    pub fn velocity(&self, u: f64) -> [f64; 3] {
        let dt = (self.t1 - self.t0).max(f64::MIN_POSITIVE);
        let w = 1.0 - u;
        std::array::from_fn(|k| {
            let d = [
                self.ctrl[1][k] - self.ctrl[0][k],
                self.ctrl[2][k] - self.ctrl[1][k],
                self.ctrl[3][k] - self.ctrl[2][k],
            ];
            3.0 * (w * w * d[0] + 2.0 * w * u * d[1] + u * u * d[2]) / dt
        })
    }

    /// Acceleration at local parameter u, m/s² (linear in u).
    #[must_use]
    pub fn acceleration(&self, u: f64) -> [f64; 3] {
        let dt = (self.t1 - self.t0).max(f64::MIN_POSITIVE);
        std::array::from_fn(|k| {
            let a0 = 6.0 * (self.ctrl[2][k] - 2.0 * self.ctrl[1][k] + self.ctrl[0][k]);
            let a1 = 6.0 * (self.ctrl[3][k] - 2.0 * self.ctrl[2][k] + self.ctrl[1][k]);
            (a0 + (a1 - a0) * u) / (dt * dt)
        })
    }

    /// The axis-aligned box holding the piece (its control points' hull).
    #[must_use]
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for c in &self.ctrl {
            for k in 0..3 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        (lo, hi)
    }
}

/// Pairs of pieces (by index) whose boxes come within `gap` of each other
/// ([`close_boxes`] on their control points' boxes).
#[must_use]
pub fn close_pairs(pieces: &[Piece], gap: f64) -> Vec<(usize, usize)> {
    let boxes: Vec<Option<([f64; 3], [f64; 3])>> = pieces.iter().map(|p| Some(p.bounds())).collect();
    close_boxes(&boxes, [gap; 3])
}

/// Pairs of boxes within `gap` (per axis) of each other: lower index
/// first, sorted. `None` boxes take no part.
///
/// Sweep and prune along the axis on which the boxes are spread widest (a
/// formation in a vertical plane is swept along its width, not across
/// it) tests each box against those level with it along that axis. That
/// is cheap for a flat or thin formation, and grows with the boxes in a
/// slab across a solid one (at 16,000 vehicles, most of the
/// verification's time): where the slabs would hold more than
/// [`SWEEP_TESTS`] boxes per box on average (counted on the sorted boxes
/// before testing any), a uniform grid finds the same pairs instead. Each
/// box, grown by `gap` on its upper side, is listed in the cells it
/// overlaps (cells as large as a grown box on average), the boxes sharing
/// a cell are tested, and a pair is kept in the one cell that holds the
/// lower corner of the two grown boxes' intersection. A box that spans
/// more than [`MAX_CELLS`] cells is tested against every other box.
#[must_use]
pub fn close_boxes(boxes: &[Option<([f64; 3], [f64; 3])>], gap: [f64; 3]) -> Vec<(usize, usize)> {
    let mut order: Vec<usize> = (0..boxes.len()).filter(|&i| boxes[i].is_some()).collect();
    let lo = |i: usize| boxes[i].map_or([0.0; 3], |b| b.0);
    let hi = |i: usize| boxes[i].map_or([0.0; 3], |b| b.1);
    let spread = |k: usize| {
        let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
        for &i in &order {
            a = a.min(lo(i)[k]);
            b = b.max(hi(i)[k]);
        }
        (b - a) / gap[k].max(f64::MIN_POSITIVE)
    };
    let axis = (0..3).fold(0, |best, k| if spread(k) > spread(best) { k } else { best });
    order.sort_by(|&a, &b| lo(a)[axis].total_cmp(&lo(b)[axis]).then(a.cmp(&b)));
    // How many tests the sweep would make: per box, the later boxes level
    // with it along the axis.
    let starts: Vec<f64> = order.iter().map(|&i| lo(i)[axis]).collect();
    let tests: usize = order
        .iter()
        .enumerate()
        .map(|(n, &i)| starts[n + 1..].partition_point(|&x| x <= hi(i)[axis] + gap[axis]))
        .sum();
    if tests > SWEEP_TESTS * order.len() {
        return grid_pairs(boxes, gap);
    }
    let mut out = vec![];
    for (n, &i) in order.iter().enumerate() {
        let (li, hi_i) = (lo(i), hi(i));
        for &j in &order[n + 1..] {
            let lj = lo(j);
            if lj[axis] > hi_i[axis] + gap[axis] {
                break;
            }
            let hj = hi(j);
            if (0..3).all(|k| lj[k] <= hi_i[k] + gap[k] && li[k] <= hj[k] + gap[k]) {
                out.push((i.min(j), i.max(j)));
            }
        }
    }
    out.sort_unstable();
    out
}

/// The sweep's tests per box above which [`close_boxes`] uses the grid.
pub const SWEEP_TESTS: usize = 64;

/// [`close_boxes`] on a uniform grid.
fn grid_pairs(boxes: &[Option<([f64; 3], [f64; 3])>], gap: [f64; 3]) -> Vec<(usize, usize)> {
    let grown: Vec<(usize, [f64; 3], [f64; 3])> = boxes
        .iter()
        .enumerate()
        .filter_map(|(i, b)| b.map(|(lo, hi)| (i, lo, std::array::from_fn(|k| hi[k] + gap[k]))))
        .collect();
    let mut out = vec![];
    if grown.len() < 2 {
        return out;
    }
    let overlap =
        |a: &([f64; 3], [f64; 3]), b: &([f64; 3], [f64; 3])| (0..3).all(|k| b.0[k] <= a.1[k] && a.0[k] <= b.1[k]);
    // Cells: per axis, the grown boxes' mean size (at least the gap), from
    // the lowest corner.
    let mut origin = [f64::INFINITY; 3];
    let mut mean = [0.0; 3];
    for (_, lo, hi) in &grown {
        for k in 0..3 {
            origin[k] = origin[k].min(lo[k]);
            mean[k] += hi[k] - lo[k];
        }
    }
    #[allow(clippy::cast_precision_loss)]
    let cell: [f64; 3] = std::array::from_fn(|k| (mean[k] / grown.len() as f64).max(gap[k]).max(f64::MIN_POSITIVE));
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let at =
        |x: f64, k: usize| -> u32 { ((x - origin[k]) / cell[k]).floor().clamp(0.0, f64::from(u32::MAX - 1)) as u32 };
    let mut listed: Vec<([u32; 3], u32)> = Vec::with_capacity(grown.len() * 8);
    let mut large: Vec<u32> = vec![];
    for (g, (_, lo, hi)) in grown.iter().enumerate() {
        let a: [u32; 3] = std::array::from_fn(|k| at(lo[k], k));
        let b: [u32; 3] = std::array::from_fn(|k| at(hi[k], k));
        let span: u64 = (0..3).map(|k| u64::from(b[k] - a[k]) + 1).product();
        #[allow(clippy::cast_possible_truncation)]
        let g = g as u32;
        if span > MAX_CELLS {
            large.push(g);
            continue;
        }
        for x in a[0]..=b[0] {
            for y in a[1]..=b[1] {
                for z in a[2]..=b[2] {
                    listed.push(([x, y, z], g));
                }
            }
        }
    }
    listed.sort_unstable();
    let mut run = 0;
    while run < listed.len() {
        let key = listed[run].0;
        let end = run + listed[run..].iter().take_while(|e| e.0 == key).count();
        for (n, &(_, gi)) in listed[run..end].iter().enumerate() {
            let (i, li, hi_i) = grown[gi as usize];
            for &(_, gj) in &listed[run + n + 1..end] {
                let (j, lj, hj) = grown[gj as usize];
                if !overlap(&(li, hi_i), &(lj, hj)) {
                    continue;
                }
                // The intersection's lower corner is in this cell: the one
                // cell that keeps the pair.
                let corner: [u32; 3] = std::array::from_fn(|k| at(li[k].max(lj[k]), k));
                if corner == key {
                    out.push((i.min(j), i.max(j)));
                }
            }
        }
        run = end;
    }
    // The boxes too large for the grid, against every other box (each pair
    // once: with a listed box, or with a later large one).
    let is_large = {
        let mut m = vec![false; grown.len()];
        for &g in &large {
            m[g as usize] = true;
        }
        m
    };
    for &g in &large {
        let (i, li, hi_i) = grown[g as usize];
        for (h, &(j, lj, hj)) in grown.iter().enumerate() {
            // A large box before this one (or this one) has had its pair.
            #[allow(clippy::cast_possible_truncation)]
            if is_large[h] && h as u32 <= g {
                continue;
            }
            if overlap(&(li, hi_i), &(lj, hj)) {
                out.push((i.min(j), i.max(j)));
            }
        }
    }
    out.sort_unstable();
    out
}

/// The most grid cells a box of [`close_boxes`] is listed in.
pub const MAX_CELLS: u64 = 64;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_piece(r: &mut Rng, scale: f64) -> Piece {
        let ctrl = std::array::from_fn(|_| std::array::from_fn(|_| (r.next_f64() - 0.5) * scale));
        Piece { t0: 0.0, t1: 1.0, ctrl }
    }

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    /// The jerk formula 6 (p₃ − 3p₂ + 3p₁ − p₀) / T³ against the third
    /// finite difference of the position (exact for a cubic: Δ³x = x‴ h³),
    /// on pieces of several durations, and against the acceleration's
    /// slope.
    #[test]
    fn jerk_is_the_third_difference_of_the_position() {
        let mut r = Rng::new(7, 0);
        for (n, t) in [0.1, 0.5, 1.0, 3.0].into_iter().cycle().take(40).enumerate() {
            let mut p = random_piece(&mut r, 10.0);
            p.t0 = n as f64;
            p.t1 = p.t0 + t;
            let j = p.jerk();
            let h = 0.25;
            let (x0, x1, x2, x3) = (p.at(0.1), p.at(0.1 + h), p.at(0.1 + 2.0 * h), p.at(0.1 + 3.0 * h));
            let dt = h * t;
            for d in 0..3 {
                let fd = (x3[d] - 3.0 * x2[d] + 3.0 * x1[d] - x0[d]) / (dt * dt * dt);
                assert!((fd - j[d]).abs() <= 1e-9 * j[d].abs().max(1.0), "{fd} vs {}", j[d]);
                let slope = (p.acceleration(1.0)[d] - p.acceleration(0.0)[d]) / t;
                assert!((slope - j[d]).abs() <= 1e-9 * j[d].abs().max(1.0), "{slope} vs {}", j[d]);
            }
        }
    }

    #[test]
    fn bspline_pieces_are_the_same_curve() {
        let p = [[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [3.0, 1.0, 1.0], [4.0, 4.0, 2.0]];
        let piece = Piece::from_bspline(&p, 0.0, 1.0);
        for i in 0..=20 {
            let u = f64::from(i) / 20.0;
            let w = crate::spline::basis::weights(u);
            let want: [f64; 3] = std::array::from_fn(|k| (0..4).map(|j| w[j] * p[j][k]).sum());
            assert!(dist(piece.at(u), want) < 1e-12);
        }
    }

    #[test]
    fn the_certified_minimum_brackets_dense_sampling_and_fine_search() {
        // Thousands of random pairs: the lower bound is never above what
        // sampling at 1 kHz finds, and the distance reached is within the
        // tolerance of the true minimum (a fine local search around the
        // best sample).
        let mut r = Rng::new(77, 0);
        let tol = 1e-4;
        for _ in 0..3000 {
            let a = random_piece(&mut r, 10.0);
            let b = random_piece(&mut r, 10.0);
            let m = min_distance(&a, &b, tol);
            let mut sampled = f64::INFINITY;
            let mut at = 0.0;
            for i in 0..=1000 {
                let u = f64::from(i) / 1000.0;
                let d = dist(a.at(u), b.at(u));
                if d < sampled {
                    sampled = d;
                    at = u;
                }
            }
            assert!(m.lower <= sampled + 1e-12, "lower {} above sampled {sampled}", m.lower);
            // Fine search around the best sample.
            let mut fine = sampled;
            for i in 0..=2000 {
                let u = (at - 1e-3 + f64::from(i) * 1e-6).clamp(0.0, 1.0);
                fine = fine.min(dist(a.at(u), b.at(u)));
            }
            assert!(m.upper <= fine + tol + 1e-9, "upper {} vs true {fine}", m.upper);
            assert!(m.lower >= fine - tol - 1e-9, "lower {} far below true {fine}", m.lower);
            let reached = dist(a.at((m.t - a.t0) / (a.t1 - a.t0)), b.at((m.t - b.t0) / (b.t1 - b.t0)));
            assert!((reached - m.upper).abs() < 1e-9, "the time given reaches the distance given");
        }
    }

    #[test]
    fn crossing_lines_touch_between_samples() {
        // Two vehicles swapping places through one point: 0 m apart half
        // way, 10 m apart at both ends.
        let a = Piece::line([0.0, 0.0, 0.0], [10.0, 0.0, 0.0], 0.0, 2.0);
        let b = Piece::line([10.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0, 2.0);
        let m = min_distance(&a, &b, 1e-6);
        assert!(m.upper < 1e-5 && (m.t - 1.0).abs() < 1e-3, "{m:?}");
    }

    #[test]
    fn speed_and_altitude_extremes_bracket_dense_sampling() {
        let mut r = Rng::new(78, 0);
        for _ in 0..2000 {
            let mut a = random_piece(&mut r, 10.0);
            a.t1 = 0.5 + r.next_f64();
            let m = a.max_speed(1e-6);
            let (top, bottom) = a.altitude_range(1e-9);
            let dt = a.t1 - a.t0;
            let mut sampled = 0.0f64;
            let (mut zmax, mut zmin) = (f64::NEG_INFINITY, f64::INFINITY);
            for i in 0..=1000 {
                let u = f64::from(i) / 1000.0;
                let h = 1e-6;
                let (p, q) = (a.at((u - h).max(0.0)), a.at((u + h).min(1.0)));
                let span = ((u + h).min(1.0) - (u - h).max(0.0)) * dt;
                sampled = sampled.max(dist(p, q) / span);
                zmax = zmax.max(a.at(u)[2]);
                zmin = zmin.min(a.at(u)[2]);
            }
            assert!(m.upper + 1e-4 >= sampled, "speed bound {} below sampled {sampled}", m.upper);
            assert!(m.upper - m.lower < 1e-5, "{m:?}");
            assert!(top.upper >= zmax - 1e-9 && bottom.upper <= zmin + 1e-9, "altitude {top:?} {bottom:?}");
        }
    }

    /// The velocity from the derivative of the Bernstein form.
    fn velocity(a: &Piece, u: f64) -> [f64; 3] {
        let dt = a.t1 - a.t0;
        let c = &a.ctrl;
        std::array::from_fn(|k| {
            3.0 * ((1.0 - u).powi(2) * (c[1][k] - c[0][k])
                + 2.0 * (1.0 - u) * u * (c[2][k] - c[1][k])
                + u * u * (c[3][k] - c[2][k]))
                / dt
        })
    }

    /// Velocity and acceleration by central differences of the curve.
    fn sampled_derivatives(a: &Piece, u: f64) -> ([f64; 3], [f64; 3]) {
        let dt = a.t1 - a.t0;
        let h = 1e-5;
        let (u0, u1) = ((u - h).max(0.0), (u + h).min(1.0));
        let (p, q) = (a.at(u0), a.at(u1));
        let v = std::array::from_fn(|k| (q[k] - p[k]) / ((u1 - u0) * dt));
        let (um, up) = ((u - 1e-3).max(0.0), (u + 1e-3).min(1.0));
        let mid = 0.5 * (um + up);
        let (pm, pc, pp) = (a.at(um), a.at(mid), a.at(up));
        let hh = 0.5 * (up - um) * dt;
        let acc = std::array::from_fn(|k| (pp[k] - 2.0 * pc[k] + pm[k]) / (hh * hh));
        (v, acc)
    }

    #[test]
    fn velocity_and_acceleration_maxima_bracket_dense_sampling() {
        // Thousands of random pieces: every certified maximum is at least
        // what sampling at 1 kHz finds (less the differencing error), and
        // within its tolerance of the largest value a fine search finds.
        let mut r = Rng::new(81, 0);
        for _ in 0..2000 {
            let mut a = random_piece(&mut r, 10.0);
            a.t1 = 0.5 + r.next_f64() * 2.0;
            let tol = 1e-6;
            let h = a.max_horizontal_speed(tol);
            let up = a.max_vertical_speed(1.0, tol);
            let down = a.max_vertical_speed(-1.0, tol);
            let ((acc, _), (vacc, _)) = a.max_acceleration();
            let (mut sh, mut su, mut sd, mut sa, mut sv) =
                (0.0f64, f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
            for i in 0..=1000 {
                let u = f64::from(i) / 1000.0;
                let v = velocity(&a, u);
                sh = sh.max(v[0].hypot(v[1]));
                su = su.max(v[2]);
                sd = sd.max(-v[2]);
                let acc_u = a.acceleration(u);
                sa = sa.max((acc_u[0].powi(2) + acc_u[1].powi(2) + acc_u[2].powi(2)).sqrt());
                sv = sv.max(acc_u[2].abs());
            }
            for (name, m, sampled) in [("horizontal", h, sh), ("climb", up, su), ("descent", down, sd)] {
                assert!(m.upper + 1e-4 >= sampled, "{name}: bound {} below sampled {sampled}", m.upper);
                assert!(
                    m.lower <= sampled + 1e-3 && m.upper - m.lower <= 2.0 * tol + 1e-9,
                    "{name}: {m:?} vs {sampled}"
                );
            }
            // The acceleration's maximum is exact (an end of the piece).
            assert!(acc + 1e-9 >= sa && acc <= sa + 1e-9, "accel {acc} vs {sa}");
            assert!(vacc + 1e-9 >= sv && vacc <= sv + 1e-9);
            // And central differences of the curve agree with it.
            let (_, fd) = sampled_derivatives(&a, 0.5);
            let exact = a.acceleration(0.5);
            assert!((0..3).all(|k| (fd[k] - exact[k]).abs() < 1e-3 * (1.0 + exact[k].abs())));
        }
    }

    #[test]
    fn restricted_pieces_are_the_same_curve() {
        let mut r = Rng::new(82, 0);
        for _ in 0..500 {
            let mut a = random_piece(&mut r, 10.0);
            a.t1 = 1.0 + r.next_f64();
            let s0 = a.t0 + r.next_f64() * 0.5;
            let s1 = s0 + r.next_f64() * (a.t1 - s0);
            let b = a.restrict(s0, s1);
            for i in 0..=20 {
                let t = s0 + (s1 - s0) * f64::from(i) / 20.0;
                let ua = (t - a.t0) / (a.t1 - a.t0);
                let ub = if s1 > s0 { (t - s0) / (s1 - s0) } else { 0.0 };
                assert!(dist(a.at(ua), b.at(ub)) < 1e-9);
            }
        }
        // Quadratics and lines raised to cubics are the same curves.
        let q = Piece::quadratic([[0.0, 0.0, 0.0], [1.0, 2.0, 0.0], [2.0, 0.0, 1.0]], 0.0, 1.0);
        let mid = q.at(0.5);
        assert!(dist(mid, [1.0, 1.0, 0.25]) < 1e-12);
    }

    #[test]
    fn crossings_of_an_altitude_are_found_from_both_ends() {
        let a = Piece::line([0.0, 0.0, 0.0], [0.0, 0.0, 4.0], 0.0, 4.0);
        assert!((a.first_reaching(1.0).unwrap() - 1.0).abs() < 1e-8);
        assert!((a.last_reaching(1.0).unwrap() - 4.0).abs() < 1e-8, "always above after");
        let down = Piece::line([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], 0.0, 4.0);
        assert!((down.last_reaching(1.0).unwrap() - 3.0).abs() < 1e-8);
        assert!(down.first_reaching(5.0).is_none());
    }

    #[test]
    fn sideways_speed_below_an_altitude_is_bounded_only_there() {
        // Climbing from 0 to 4 m over 4 s while drifting at 1 m/s: below 2 m
        // (the first 2 s) the sideways speed is 1 m/s.
        let a = Piece::line([0.0, 0.0, 0.0], [4.0, 0.0, 4.0], 0.0, 4.0);
        let m = a.max_horizontal_speed_below(2.0, 0.0, 1e-6).unwrap();
        assert!((m.lower - 1.0).abs() < 1e-6 && (m.upper - 1.0).abs() < 1e-5);
        assert!(a.at(m.at)[2] < 2.0);
        // Entirely above: nothing to bound.
        let b = Piece::line([0.0, 0.0, 3.0], [4.0, 0.0, 4.0], 0.0, 4.0);
        assert!(b.max_horizontal_speed_below(2.0, 0.0, 1e-6).is_none());
        // Vertical below it: zero.
        let c = Piece::line([1.0, 1.0, 0.0], [1.0, 1.0, 4.0], 0.0, 4.0);
        assert!(c.max_horizontal_speed_below(2.0, 0.0, 1e-6).unwrap().upper < 1e-9);
    }

    #[test]
    fn geofence_excursions_are_certified() {
        let mut r = Rng::new(83, 0);
        for _ in 0..1000 {
            let a = random_piece(&mut r, 10.0);
            let th = r.next_f64() * std::f64::consts::TAU;
            let n = [th.cos(), th.sin()];
            let c = r.next_f64() - 0.5;
            let m = a.max_outside(n, c, 1e-6);
            let mut sampled = f64::NEG_INFINITY;
            for i in 0..=1000 {
                let p = a.at(f64::from(i) / 1000.0);
                sampled = sampled.max(n[0] * p[0] + n[1] * p[1] - c);
            }
            assert!(m.upper + 1e-12 >= sampled && m.lower <= sampled + 1e-4 && m.upper - m.lower <= 1e-6 + 1e-12);
        }
    }

    #[test]
    fn the_grid_finds_exactly_the_pairs_of_boxes_within_the_gap() {
        // Against testing every pair: small and large boxes, boxes exactly
        // the gap apart (a pair), flat boxes, missing ones.
        let mut r = Rng::new(81, 0);
        for round in 0..40 {
            let n = 50 + round * 10;
            let boxes: Vec<Option<([f64; 3], [f64; 3])>> = (0..n)
                .map(|i| {
                    if i % 17 == 5 {
                        return None;
                    }
                    let a = [r.next_f64() * 60.0, r.next_f64() * 60.0, r.next_f64() * 20.0];
                    let size = if i % 23 == 0 {
                        40.0
                    } else if i % 7 == 0 {
                        0.0
                    } else {
                        3.0
                    };
                    let b = [a[0] + r.next_f64() * size, a[1] + r.next_f64() * size, a[2] + r.next_f64() * size];
                    Some((a, b))
                })
                .collect();
            let mut boxes = boxes;
            // Two boxes exactly the gap apart along x, and level.
            boxes.push(Some(([100.0, 0.0, 0.0], [101.0, 1.0, 1.0])));
            boxes.push(Some(([103.0, 0.0, 0.0], [104.0, 1.0, 1.0])));
            let gap = [2.0, 2.0, 1.5];
            let mut want = vec![];
            for i in 0..boxes.len() {
                for j in i + 1..boxes.len() {
                    if let (Some(a), Some(b)) = (boxes[i], boxes[j])
                        && (0..3).all(|k| b.0[k] <= a.1[k] + gap[k] && a.0[k] <= b.1[k] + gap[k])
                    {
                        want.push((i, j));
                    }
                }
            }
            assert_eq!(close_boxes(&boxes, gap), want, "round {round}");
            assert_eq!(grid_pairs(&boxes, gap), want, "round {round}");
            assert!(want.contains(&(boxes.len() - 2, boxes.len() - 1)));
        }
    }

    #[test]
    fn a_solid_formation_takes_the_grid_and_the_same_pairs() {
        // 2,000 boxes in a ball 1.5 apart: a slab across it holds hundreds,
        // so the grid answers, with the sweep's pairs.
        let mut r = Rng::new(82, 0);
        let mut boxes = vec![];
        while boxes.len() < 2000 {
            let p = [r.next_f64() * 2.0 - 1.0, r.next_f64() * 2.0 - 1.0, r.next_f64() * 2.0 - 1.0];
            if p.iter().map(|x| x * x).sum::<f64>() <= 1.0 {
                let a = p.map(|x| x * 12.0);
                boxes.push(Some((a, a.map(|x| x + 0.8 * r.next_f64()))));
            }
        }
        let gap = [1.5; 3];
        let starts = {
            let mut v: Vec<f64> = boxes.iter().map(|b| b.map_or(0.0, |b| b.0[0])).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let level: usize = (0..starts.len()).map(|n| starts[n + 1..].partition_point(|&x| x <= starts[n] + 2.3)).sum();
        assert!(level > SWEEP_TESTS * boxes.len(), "{level}");
        let mut want = vec![];
        for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                let (a, b) = (boxes[i].unwrap(), boxes[j].unwrap());
                if (0..3).all(|k| b.0[k] <= a.1[k] + gap[k] && a.0[k] <= b.1[k] + gap[k]) {
                    want.push((i, j));
                }
            }
        }
        assert_eq!(close_boxes(&boxes, gap), want);
    }

    #[test]
    fn the_pruning_finds_every_close_pair() {
        let mut r = Rng::new(79, 0);
        let pieces: Vec<Piece> = (0..300)
            .map(|_| {
                let a = [r.next_f64() * 100.0, r.next_f64() * 100.0, r.next_f64() * 30.0];
                let b = [a[0] + r.next_f64() * 3.0, a[1] + r.next_f64() * 3.0, a[2] + r.next_f64()];
                Piece::line(a, b, 0.0, 1.0)
            })
            .collect();
        let pairs = close_pairs(&pieces, 2.0);
        // Every pair closer than 2 m is among them.
        for i in 0..pieces.len() {
            for j in i + 1..pieces.len() {
                if min_distance(&pieces[i], &pieces[j], 1e-6).lower < 2.0 {
                    assert!(pairs.binary_search(&(i, j)).is_ok(), "missed ({i}, {j})");
                }
            }
        }
        assert!(pairs.len() < pieces.len() * 10, "pruning prunes: {}", pairs.len());
    }

    #[test]
    fn the_cylinder_clearance_brackets_dense_sampling() {
        let mut r = Rng::new(80, 0);
        let (xy, z) = (0.9, 0.9);
        for _ in 0..2000 {
            let a = random_piece(&mut r, 6.0);
            let b = random_piece(&mut r, 6.0);
            let m = min_clearance_ratio(&a, &b, xy, z, 1e-5);
            let ratio = |u: f64| {
                let (p, q) = (a.at(u), b.at(u));
                ((p[0] - q[0]).hypot(p[1] - q[1]) / xy).max((p[2] - q[2]).abs() / z)
            };
            let mut sampled = f64::INFINITY;
            for i in 0..=1000 {
                sampled = sampled.min(ratio(f64::from(i) / 1000.0));
            }
            assert!(m.lower <= sampled + 1e-12, "{m:?} vs {sampled}");
            assert!(m.upper <= sampled + 1e-5 + 1e-9, "{m:?} vs {sampled}");
            assert!((ratio((m.t - a.t0) / (a.t1 - a.t0)) - m.upper).abs() < 1e-9);
        }
    }
}
