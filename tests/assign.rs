//! The exact assignment solver against an independent one (the `lsap`
//! crate, a port of SciPy's) and as a property: always a permutation with
//! a valid dual certificate.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use showc::assign::lsap::{Warm, is_certified, is_certified_with, solve, solve_warm, solve_with};
use showc::math::dist2;
use showc::rng::Rng;

fn points(n: usize, seed: u64, side: f64) -> Vec<[f64; 3]> {
    let mut r = Rng::new(seed, 0);
    (0..n).map(|_| [r.next_f64() * side, r.next_f64() * side, r.next_f64() * side]).collect()
}

/// The optimal cost by the independent solver, from the dense matrix.
fn reference(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    reference_with(a, b, &[])
}

/// The same with column offsets, and as many columns as `b` has.
fn reference_with(a: &[[f64; 3]], b: &[[f64; 3]], off: &[f64]) -> f64 {
    let cost: Vec<f64> = a
        .iter()
        .flat_map(|p| b.iter().enumerate().map(move |(j, q)| dist2(*p, *q) + off.get(j).copied().unwrap_or(0.0)))
        .collect();
    lsap::get_assigned_cost(a.len(), b.len(), &cost, false).unwrap()
}

/// A matching's cost with the offsets of its columns.
fn with_offsets(m: &showc::assign::lsap::Matching, off: &[f64]) -> f64 {
    m.cost + m.goal.iter().map(|&j| off.get(j).copied().unwrap_or(0.0)).sum::<f64>()
}

#[test]
fn rectangular_with_offsets_same_optimum_as_an_independent_solver() {
    // Fewer goals than vehicles, each vehicle with what it costs to stay
    // out (the assignment pass's spares): the rows are the goals.
    for (rows, cols, seed) in [(1, 3, 1), (10, 10, 2), (40, 57, 3), (150, 200, 4), (300, 500, 5)] {
        let a = points(rows, seed, 50.0);
        let b = points(cols, seed + 1000, 50.0);
        let mut r = Rng::new(seed, 5);
        let off: Vec<f64> = (0..cols).map(|_| -400.0 * r.next_f64()).collect();
        for o in [&[][..], &off[..]] {
            let m = solve_with(&a, &b, o).unwrap();
            let want = reference_with(&a, &b, o);
            let got = with_offsets(&m, o);
            assert!((got - want).abs() <= 1e-9 * want.abs().max(1e-12), "{rows}×{cols}: {got} vs {want}");
            assert!(is_certified_with(&a, &b, o, &m, 1e-9), "{rows}×{cols}");
        }
    }
}

#[test]
fn warm_starts_reach_the_same_optimum() {
    for (n, seed) in [(50, 1), (300, 2)] {
        let a = points(n, seed, 50.0);
        let mut r = Rng::new(seed, 7);
        let b: Vec<[f64; 3]> = a.iter().map(|p| p.map(|x| x + (r.next_f64() - 0.5) * 4.0)).collect();
        let first = solve(&a, &b).unwrap();
        let moved: Vec<[f64; 3]> = a.iter().map(|p| p.map(|x| x + (r.next_f64() - 0.5) * 0.5)).collect();
        let want = reference(&moved, &b);
        let identity: Vec<usize> = (0..n).collect();
        for warm in [Warm { goal: &first.goal, v: Some(&first.v) }, Warm { goal: &identity, v: None }] {
            let (m, _) = solve_warm(&moved, &b, warm).unwrap();
            assert!((m.cost - want).abs() <= 1e-9 * want, "n = {n}: {} vs {want}", m.cost);
            assert!(is_certified(&moved, &b, &m, 1e-9));
        }
    }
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
        // Rectangular, with offsets: distinct columns, certified.
        let wide: Vec<[f64; 3]> = b.iter().chain(&a).copied().collect();
        let off: Vec<f64> = (0..wide.len()).map(|j| -side * side * ((j * 7 + seed as usize) % 5) as f64).collect();
        let m = solve_with(&a, &wide, &off).unwrap();
        prop_assert_eq!(m.goal.len(), n);
        prop_assert!(is_certified_with(&a, &wide, &off, &m, 1e-9));
    }
}
