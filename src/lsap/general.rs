//! The linear sum assignment on any cost c(i, j), given as a function of
//! the pair: the one-to-one matching of every row to a distinct column
//! (at least as many columns as rows) that minimises Σ c(i, goal(i)).
//!
//! The squared-distance solver of the parent module computes its costs
//! from coordinates in vector lanes and needs them to be |a − b|² plus a
//! column's constant; a cost that depends on the pair in another way (the
//! energy-balanced assignment's w_j |a_i − b_j|², a vehicle's weight times
//! the squared way) goes here. Shortest augmenting paths with dual
//! potentials, one row at a time (Dijkstra over the reduced costs, the
//! duals then updated): O(M² N) evaluations of the cost, no matrix stored.
//! The result carries its duals, u_i + v_j ≤ c(i, j) with equality on
//! matched pairs and v_j = 0 on unmatched columns, which [`is_certified`]
//! checks: the proof that no other matching costs less.
//!
//! Deterministic: one thread, ties to the lowest column.

use super::{Matching, cost as dist2};

/// Solves the problem of `rows` rows and `cols` columns (`rows ≤ cols`) of
/// cost `c(i, j)`; `None` on bad sizes or a cost that is not finite.
/// `Matching::cost` is Σ c(i, goal(i)).
#[must_use]
pub fn solve(rows: usize, cols: usize, c: impl Fn(usize, usize) -> f64) -> Option<Matching> {
    if rows > cols {
        return None;
    }
    // Duals; the columns' `way` (the previous column on the search's
    // path) and the row matched to each column (`NONE` if free).
    const NONE: usize = usize::MAX;
    let mut u = vec![0.0f64; rows];
    let mut v = vec![0.0f64; cols];
    let mut row4col = vec![NONE; cols];
    let mut way = vec![NONE; cols];
    let mut dist = vec![0.0f64; cols];
    let mut done = vec![false; cols];
    for free in 0..rows {
        dist.fill(f64::INFINITY);
        done.fill(false);
        way.fill(NONE);
        // The search's tree: the current row and the column it was reached
        // by (`NONE` for the free row itself).
        let mut row = free;
        let mut from_col = NONE;
        let mut delta_total = 0.0;
        let sink = loop {
            // Relax every column not yet in the tree from `row`.
            let mut best = f64::INFINITY;
            let mut best_j = NONE;
            for j in 0..cols {
                if done[j] {
                    continue;
                }
                let cij = c(row, j);
                if !cij.is_finite() {
                    return None;
                }
                let reduced = delta_total + cij - u[row] - v[j];
                if reduced < dist[j] {
                    dist[j] = reduced;
                    way[j] = from_col;
                }
                if dist[j] < best {
                    best = dist[j];
                    best_j = j;
                }
            }
            if best_j == NONE {
                return None;
            }
            delta_total = best;
            done[best_j] = true;
            if row4col[best_j] == NONE {
                break best_j;
            }
            from_col = best_j;
            row = row4col[best_j];
        };
        // Dual update: every column in the tree, and the rows matched to
        // them (and the free row), by how much shorter their path was.
        u[free] += delta_total;
        for j in 0..cols {
            if done[j] && j != sink {
                let d = delta_total - dist[j];
                v[j] -= d;
                u[row4col[j]] += d;
            }
        }
        // Augment along the path back from the sink.
        let mut j = sink;
        loop {
            let prev = way[j];
            row4col[j] = if prev == NONE { free } else { row4col[prev] };
            if prev == NONE {
                break;
            }
            j = prev;
        }
    }
    let mut goal = vec![0; rows];
    for (j, &r) in row4col.iter().enumerate() {
        if r != NONE {
            goal[r] = j;
        }
    }
    let total = goal.iter().enumerate().map(|(i, &j)| c(i, j)).sum();
    Some(Matching { goal, cost: total, u, v })
}

/// The weighted squared-distance problem: c(i, j) = w_j |a_i − b_j|² + o_j,
/// each column (vehicle) with a weight `weights[j] > 0` and an offset
/// (`offsets.len() == cols.len()`, or empty for none). `Matching::cost` is
/// Σ w |a − b|², offsets not included, as in [`super::solve_with`]. `None`
/// on bad sizes, a weight not positive, or values that are not finite.
#[must_use]
pub fn solve_weighted(rows: &[[f64; 3]], cols: &[[f64; 3]], weights: &[f64], offsets: &[f64]) -> Option<Matching> {
    if weights.len() != cols.len() || !(offsets.is_empty() || offsets.len() == cols.len()) {
        return None;
    }
    if weights.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
        return None;
    }
    let off = |j: usize| offsets.get(j).copied().unwrap_or(0.0);
    let mut m = solve(rows.len(), cols.len(), |i, j| weights[j] * dist2(&rows[i], &cols[j]) + off(j))?;
    m.cost = m.goal.iter().enumerate().map(|(i, &j)| weights[j] * dist2(&rows[i], &cols[j])).sum();
    Some(m)
}

/// Checks a matching's certificate for the cost `c`: distinct columns,
/// u_i + v_j ≤ c(i, j) for every pair and equality on matched pairs (to
/// `tol` relative to the largest cost's size), v_j = 0 on unmatched
/// columns. O(M·N).
#[must_use]
pub fn is_certified(rows: usize, cols: usize, c: impl Fn(usize, usize) -> f64, m: &Matching, tol: f64) -> bool {
    if m.goal.len() != rows || m.u.len() != rows || m.v.len() != cols {
        return false;
    }
    let mut seen = vec![false; cols];
    for &j in &m.goal {
        if j >= cols || seen[j] {
            return false;
        }
        seen[j] = true;
    }
    let mut scale = 1.0f64;
    for i in 0..rows {
        for j in 0..cols {
            scale = scale.max(c(i, j).abs());
        }
    }
    for (j, &used) in seen.iter().enumerate() {
        if !used && m.v[j].abs() > tol * scale {
            return false;
        }
    }
    for i in 0..rows {
        for j in 0..cols {
            let slack = c(i, j) - m.u[i] - m.v[j];
            if slack < -tol * scale || (j == m.goal[i] && slack.abs() > tol * scale) {
                return false;
            }
        }
    }
    true
}

/// [`is_certified`] for [`solve_weighted`]'s cost.
#[must_use]
pub fn is_certified_weighted(
    rows: &[[f64; 3]],
    cols: &[[f64; 3]],
    weights: &[f64],
    offsets: &[f64],
    m: &Matching,
    tol: f64,
) -> bool {
    let off = |j: usize| offsets.get(j).copied().unwrap_or(0.0);
    weights.len() == cols.len()
        && is_certified(rows.len(), cols.len(), |i, j| weights[j] * dist2(&rows[i], &cols[j]) + off(j), m, tol)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsap::tests::points;
    use crate::rng::Rng;

    /// The optimum of `c` by trying every injection of rows into columns.
    fn brute(rows: usize, cols: usize, c: &dyn Fn(usize, usize) -> f64) -> f64 {
        fn go(i: usize, rows: usize, cols: usize, c: &dyn Fn(usize, usize) -> f64, used: &mut [bool], acc: f64) -> f64 {
            if i == rows {
                return acc;
            }
            let mut best = f64::INFINITY;
            for j in 0..cols {
                if !used[j] {
                    used[j] = true;
                    best = best.min(go(i + 1, rows, cols, c, used, acc + c(i, j)));
                    used[j] = false;
                }
            }
            best
        }
        go(0, rows, cols, c, &mut vec![false; cols], 0.0)
    }

    #[test]
    fn weighted_against_every_injection_and_certified() {
        for rows in 0..=6 {
            for extra in 0..=2 {
                for seed in 0..10 {
                    let a = points(rows, seed, 10.0);
                    let b = points(rows + extra, seed + 70, 10.0);
                    let mut r = Rng::new(seed, 5);
                    let w: Vec<f64> = b.iter().map(|_| 0.2 + 3.0 * r.next_f64()).collect();
                    let off: Vec<f64> = b.iter().map(|_| -40.0 * r.next_f64()).collect();
                    for o in [&[][..], &off[..]] {
                        let m = solve_weighted(&a, &b, &w, o).unwrap();
                        let c = |i: usize, j: usize| w[j] * dist2(&a[i], &b[j]) + o.get(j).copied().unwrap_or(0.0);
                        let want = brute(a.len(), b.len(), &c);
                        let got: f64 = m.goal.iter().enumerate().map(|(i, &j)| c(i, j)).sum();
                        assert!(
                            (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                            "{rows}+{extra} #{seed}: {got} vs {want}"
                        );
                        assert!(is_certified_weighted(&a, &b, &w, o, &m, 1e-9), "{rows}+{extra} #{seed}");
                    }
                }
            }
        }
    }

    #[test]
    fn any_cost_against_every_permutation() {
        // A cost no geometry gives: random, with ties.
        for n in 1..=6 {
            for seed in 0..10 {
                let mut r = Rng::new(seed, 9);
                let table: Vec<f64> = (0..n * n).map(|_| (r.next_f64() * 6.0).floor()).collect();
                let c = |i: usize, j: usize| table[i * n + j];
                let m = solve(n, n, c).unwrap();
                assert!((m.cost - brute(n, n, &c)).abs() < 1e-12, "n {n} #{seed}");
                assert!(is_certified(n, n, c, &m, 1e-12));
            }
        }
    }

    #[test]
    fn unit_weights_give_the_distance_optimum() {
        let a = points(60, 3, 30.0);
        let b = points(60, 4, 30.0);
        let d = crate::lsap::solve(&a, &b).unwrap();
        let m = solve_weighted(&a, &b, &vec![1.0; b.len()], &[]).unwrap();
        assert!((m.cost - d.cost).abs() <= 1e-9 * d.cost);
        assert!(is_certified_weighted(&a, &b, &vec![1.0; b.len()], &[], &m, 1e-9));
    }

    #[test]
    fn a_certificate_is_refused_when_wrong() {
        let a = points(5, 1, 10.0);
        let b = points(5, 2, 10.0);
        let w = vec![1.0, 2.0, 0.5, 1.5, 1.0];
        let mut m = solve_weighted(&a, &b, &w, &[]).unwrap();
        assert!(is_certified_weighted(&a, &b, &w, &[], &m, 1e-9));
        m.goal.swap(0, 1);
        assert!(!is_certified_weighted(&a, &b, &w, &[], &m, 1e-9));
    }

    #[test]
    fn refuses_bad_input() {
        assert!(solve(2, 1, |_, _| 0.0).is_none());
        assert!(solve(1, 1, |_, _| f64::NAN).is_none());
        assert!(solve_weighted(&[[0.0; 3]], &[[0.0; 3]], &[0.0], &[]).is_none());
        assert!(solve_weighted(&[[0.0; 3]], &[[0.0; 3]], &[1.0, 1.0], &[]).is_none());
        assert!(solve_weighted(&[[0.0; 3]], &[[0.0; 3]], &[1.0], &[1.0, 2.0]).is_none());
    }
}
