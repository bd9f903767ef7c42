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
    let mut work = *c;
    let mut left = [0.0; N];
    let mut right = [0.0; N];
    for r in 0..N {
        left[r] = work[0];
        right[N - 1 - r] = work[N - 1 - r];
        for i in 0..N - 1 - r {
            work[i] = 0.5 * (work[i] + work[i + 1]);
        }
    }
    (left, right)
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
    let h = squared_norm(&d);
    // Best value reached so far: the ends.
    let (e0, e1) = (h[0], h[6]);
    let mut best = if e0 <= e1 { (e0, 0.0) } else { (e1, 1.0) };
    // Boxes (coefficients, u0, width) whose lower bound is below best.
    let mut stack = vec![(h, 0.0f64, 1.0f64)];
    let mut lower = f64::INFINITY;
    let mut steps = 0usize;
    while let Some((c, u0, w)) = stack.pop() {
        steps += 1;
        let lo = c.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
        let mid = eval(&c, 0.5);
        if mid < best.0 {
            best = (mid, u0 + 0.5 * w);
        }
        // Settled: nothing here below the best by more than the tolerance
        // (compared as distances), or the box is tiny.
        if lo.sqrt() >= best.0.max(0.0).sqrt() - tol || w < 1e-12 || steps > 100_000 {
            lower = lower.min(lo);
            continue;
        }
        let (l, r) = split(&c);
        stack.push((r, u0 + 0.5 * w, 0.5 * w));
        stack.push((l, u0, 0.5 * w));
    }
    let upper = best.0.max(0.0).sqrt();
    let lower = lower.min(best.0).max(0.0).sqrt().min(upper);
    MinDistance { lower, upper, t: a.t0 + best.1 * (a.t1 - a.t0) }
}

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
}
