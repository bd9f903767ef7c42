//! The uniform cubic B-spline of the paper's eq. (4): a segment is
//! S(t) = T M x for t in [0, 1], T = [t³, t², t, 1] and x four consecutive
//! control points. Its weights and derivatives in closed form, and the
//! Gram matrix Mᵀ (∫ Tᵀ T dt) M of eq. (8).

/// The weights of the four control points at `t`: T(t) M.
#[must_use]
pub fn weights(t: f64) -> [f64; 4] {
    let s = 1.0 - t;
    [
        s * s * s / 6.0,
        (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0,
        (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
        t * t * t / 6.0,
    ]
}

/// d/dt of [`weights`] (B-spline time: one segment per unit).
#[must_use]
pub fn d_weights(t: f64) -> [f64; 4] {
    let s = 1.0 - t;
    [-s * s / 2.0, (3.0 * t * t - 4.0 * t) / 2.0, (-3.0 * t * t + 2.0 * t + 1.0) / 2.0, t * t / 2.0]
}

/// d²/dt² of [`weights`]: linear in t, so a segment's acceleration is
/// largest at one of its ends.
#[must_use]
pub fn dd_weights(t: f64) -> [f64; 4] {
    [1.0 - t, 3.0 * t - 2.0, 1.0 - 3.0 * t, t]
}

/// Mᵀ T_int M with T_int = ∫₀¹ Tᵀ T dt: ∫₀¹ (T M Δx)² dt = Δxᵀ G Δx for one
/// segment and one dimension (eq. 7–8). Exact rationals over 5040.
pub const GRAM: [[f64; 4]; 4] = [
    [20.0 / 5040.0, 129.0 / 5040.0, 60.0 / 5040.0, 1.0 / 5040.0],
    [129.0 / 5040.0, 1188.0 / 5040.0, 933.0 / 5040.0, 60.0 / 5040.0],
    [60.0 / 5040.0, 933.0 / 5040.0, 1188.0 / 5040.0, 129.0 / 5040.0],
    [1.0 / 5040.0, 60.0 / 5040.0, 129.0 / 5040.0, 20.0 / 5040.0],
];

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's M, to check the closed forms against T M.
    const M: [[f64; 4]; 4] =
        [[-1.0, 3.0, -3.0, 1.0], [3.0, -6.0, 3.0, 0.0], [-3.0, 0.0, 3.0, 0.0], [1.0, 4.0, 1.0, 0.0]];

    fn tm(t: [f64; 4]) -> [f64; 4] {
        std::array::from_fn(|j| (0..4).map(|r| t[r] * M[r][j]).sum::<f64>() / 6.0)
    }

    #[test]
    fn closed_forms_are_the_papers_matrix() {
        for i in 0..=10 {
            let t = f64::from(i) / 10.0;
            let close = |a: [f64; 4], b: [f64; 4]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-14);
            assert!(close(weights(t), tm([t * t * t, t * t, t, 1.0])));
            assert!(close(d_weights(t), tm([3.0 * t * t, 2.0 * t, 1.0, 0.0])));
            assert!(close(dd_weights(t), tm([6.0 * t, 2.0, 0.0, 0.0])));
            assert!((weights(t).iter().sum::<f64>() - 1.0).abs() < 1e-14, "partition of unity");
        }
    }

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn gram_is_the_integral_of_weight_products() {
        // Simpson's rule on a fine grid is exact enough for degree 6.
        let n = 2000;
        for a in 0..4 {
            for b in 0..4 {
                let f = |t: f64| weights(t)[a] * weights(t)[b];
                let h = 1.0 / f64::from(n);
                let mut s = f(0.0) + f(1.0);
                for i in 1..n {
                    s += f(f64::from(i) * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
                }
                assert!((s * h / 3.0 - GRAM[a][b]).abs() < 1e-12, "G[{a}][{b}]");
            }
        }
    }
}
