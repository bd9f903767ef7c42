//! The compiler's one source of randomness: a small, fast, seeded generator
//! (SplitMix64), so that every random choice is a pure function of the
//! show's seed and the same show gives the same bytes everywhere.

/// SplitMix64 (Steele, Lea and Flood): 64 bits of state, full period.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator for `seed`, mixed with `stream` so that independent uses
    /// of one seed (sampling, seeding, per frame) do not correlate.
    #[must_use]
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut r = Rng(seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
        let _ = r.next_u64();
        r
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        // 53 random bits: exact in an f64.
        #[allow(clippy::cast_precision_loss)]
        let x = (self.next_u64() >> 11) as f64;
        x * (1.0 / 9_007_199_254_740_992.0)
    }

    /// A standard normal number (mean 0, variance 1), by Marsaglia's polar
    /// method: a uniform point (x, y) of the unit disc (by rejection from
    /// the square, π/4 of the draws accepted), s = x² + y², gives
    /// x √(−2 ln s / s). The method's second normal, y √(−2 ln s / s), is
    /// dropped, so the generator keeps no spare: each call takes a whole
    /// number of pairs of [`Rng::next_u64`]s (2.55 on average).
    pub fn next_normal(&mut self) -> f64 {
        loop {
            let x = 2.0 * self.next_f64() - 1.0;
            let y = 2.0 * self.next_f64() - 1.0;
            let s = x * x + y * y;
            // s = 0 has no logarithm; s ≥ 1 lies outside the disc.
            if s > 0.0 && s < 1.0 {
                return x * (-2.0 * s.ln() / s).sqrt();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_uniform() {
        let a: Vec<u64> = {
            let mut r = Rng::new(7, 1);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let mut r = Rng::new(7, 1);
        assert_eq!(a, (0..4).map(|_| r.next_u64()).collect::<Vec<_>>());
        let mut other = Rng::new(7, 2);
        assert_ne!(a[0], other.next_u64());
        let mut r = Rng::new(1, 0);
        let n = 100_000;
        let mean = (0..n).map(|_| r.next_f64()).sum::<f64>() / f64::from(n);
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
    }

    #[test]
    fn normal_has_unit_variance() {
        let mut r = Rng::new(11, 4);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| r.next_normal()).collect();
        let mean = xs.iter().sum::<f64>() / f64::from(n);
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / f64::from(n - 1);
        // Standard errors: 0.0022 for the mean, 0.0032 for the variance.
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.015, "{var}");
        // The shape too: P(|X| < 1) = 0.6827, P(|X| < 2) = 0.9545.
        let within = |k: f64| xs.iter().filter(|x| x.abs() < k).map(|_| 1.0).sum::<f64>() / f64::from(n);
        assert!((within(1.0) - 0.6827).abs() < 0.005, "{}", within(1.0));
        assert!((within(2.0) - 0.9545).abs() < 0.003, "{}", within(2.0));
        let mut again = Rng::new(11, 4);
        assert!(xs[..8].iter().all(|&x| x.to_bits() == again.next_normal().to_bits()));
    }
}
