//! The exact assignment solver against an independent one (the `lsap`
//! crate, a port of SciPy's) and as a property: always a permutation with
//! a valid dual certificate.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use showc::assign::lsap::{is_certified, solve};
use showc::geom::affine::dist2;
use showc::rng::Rng;

fn points(n: usize, seed: u64, side: f64) -> Vec<[f64; 3]> {
    let mut r = Rng::new(seed, 0);
    (0..n).map(|_| [r.next_f64() * side, r.next_f64() * side, r.next_f64() * side]).collect()
}

/// The optimal cost by the independent solver, from the dense matrix.
fn reference(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let n = a.len();
    let cost: Vec<f64> = a.iter().flat_map(|p| b.iter().map(move |q| dist2(*p, *q))).collect();
    lsap::get_assigned_cost(n, n, &cost, false).unwrap()
}

#[test]
fn same_optimum_as_an_independent_solver() {
    for (n, seed) in [(1, 1), (2, 2), (10, 3), (57, 4), (200, 5), (500, 6)] {
        let a = points(n, seed, 50.0);
        // Random instances and near-identity hand-overs.
        let mut r = Rng::new(seed, 9);
        let near: Vec<[f64; 3]> = a.iter().map(|p| p.map(|x| x + (r.next_f64() - 0.5) * 2.0)).collect();
        for b in [points(n, seed + 1000, 50.0), near] {
            let m = solve(&a, &b).unwrap();
            let want = reference(&a, &b);
            assert!((m.cost - want).abs() <= 1e-9 * want.max(1e-12), "n = {n}: {} vs {want}", m.cost);
        }
    }
}

proptest! {
    // A fixed seed unless PROPTEST_RNG_SEED is set: CI runs the same cases.
    #![proptest_config(Config {
        cases: 64,
        rng_seed: match Config::default().rng_seed {
            RngSeed::Random => RngSeed::Fixed(0x0a55_1911),
            s => s,
        },
        failure_persistence: None,
        ..Config::default()
    })]

    #[test]
    fn always_a_certified_permutation(
        seed in 0u64..1_000_000,
        n in 0usize..40,
        side in prop::sample::select(vec![0.001, 1.0, 50.0, 1e4]),
        grid in any::<bool>(),
    ) {
        // Grids give many equal costs; random points give none.
        let mk = |s: u64| -> Vec<[f64; 3]> {
            if grid {
                (0..n).map(|k| [(k % 3) as f64 * side, ((k / 3) % 3) as f64 * side, (k / 9) as f64 * side]).collect()
            } else {
                points(n, s, side)
            }
        };
        let a = mk(seed);
        let b = mk(seed + 1);
        let m = solve(&a, &b).unwrap();
        prop_assert_eq!(m.goal.len(), n);
        prop_assert!(is_certified(&a, &b, &m, 1e-9));
    }
}
