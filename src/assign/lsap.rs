//! The linear sum assignment problem on squared Euclidean distances: given
//! points A (the vehicles' positions) and B (the goals), the one-to-one
//! matching of every a to a distinct b that minimises Σ |a − b|².
//!
//! Shortest augmenting paths with dual potentials (the Jonker–Volgenant
//! family, in the form of Crouse's algorithm): each row in turn is joined to
//! the matching by a Dijkstra search over reduced costs, then the duals are
//! updated so that every matched pair has reduced cost 0 and every other
//! pair ≥ 0 — which is what proves the result optimal. Costs are computed
//! from the coordinates when needed, never stored: memory is O(N), so a
//! 10,000-vehicle hand-over needs kilobytes, not the 800 MB of a dense
//! matrix.

/// An optimal matching.
#[derive(Clone, Debug, PartialEq)]
pub struct Matching {
    /// `goal[i]`: the column (goal) of row (vehicle) i.
    pub goal: Vec<usize>,
    /// Σ |a_i − b_goal[i]|².
    pub cost: f64,
    /// Row duals u and column duals v: u_i + v_j ≤ c(i, j) for every pair,
    /// with equality on matched pairs (the certificate of optimality).
    pub u: Vec<f64>,
    /// See `u`.
    pub v: Vec<f64>,
}

/// |a − b|²: `geom::affine::dist2`, by reference. The searches spend their
/// time here, and this form measured 15–30 % faster in `benches/lsap.rs`
/// than calling `dist2` (which takes the points by value).
#[inline]
fn cost(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Solves the square problem (`rows.len() == cols.len()`); `None` if the
/// sizes differ or a coordinate is not finite.
#[must_use]
pub fn solve(rows: &[[f64; 3]], cols: &[[f64; 3]]) -> Option<Matching> {
    let n = rows.len();
    if cols.len() != n || rows.iter().chain(cols).flatten().any(|x| !x.is_finite()) {
        return None;
    }
    let mut u = vec![0.0; n];
    let mut v = vec![0.0; n];
    // col4row[i]: the column of row i; row4col[j]: the row of column j.
    let mut col4row = vec![usize::MAX; n];
    let mut row4col = vec![usize::MAX; n];
    let mut shortest = vec![f64::INFINITY; n];
    let mut path = vec![usize::MAX; n];
    let mut remaining: Vec<usize> = Vec::with_capacity(n);
    let mut sr: Vec<usize> = Vec::with_capacity(n);
    let mut sc: Vec<usize> = Vec::with_capacity(n);
    // Column reduction (Jonker and Volgenant): each column's dual is its
    // smallest cost, and a column takes its nearest row if that row is
    // still free. The duals stay feasible (u = 0, v_j = min_i c(i, j)) and
    // matched pairs tight, so only the rows left free need a search.
    for j in (0..n).rev() {
        let b = &cols[j];
        let mut best = (f64::INFINITY, usize::MAX);
        for (i, a) in rows.iter().enumerate() {
            let c = cost(a, b);
            // Ties to a free row, then the lower index.
            if c < best.0 || (c == best.0 && col4row[i] == usize::MAX && col4row[best.1] != usize::MAX) {
                best = (c, i);
            }
        }
        v[j] = best.0;
        if col4row[best.1] == usize::MAX {
            col4row[best.1] = j;
            row4col[j] = best.1;
        }
    }
    let mut free: Vec<usize> = (0..n).filter(|&i| col4row[i] == usize::MAX).collect();
    // Augmenting row reduction (JV), twice over the free rows: a free row
    // takes the column of its smallest reduced cost, lowering that column's
    // dual to the row's second smallest; the row it displaces is free again.
    // Chains of displacements can grow long on dense random instances; past
    // a budget of n row steps the rest is left to the searches below.
    let mut budget = n;
    for _ in 0..2 {
        let mut k = 0;
        let mut next = Vec::with_capacity(free.len());
        while k < free.len() {
            if budget == 0 {
                next.extend_from_slice(&free[k..]);
                break;
            }
            budget -= 1;
            let i = free[k];
            k += 1;
            let a = &rows[i];
            let (mut umin, mut j1) = (f64::INFINITY, usize::MAX);
            let (mut usub, mut j2) = (f64::INFINITY, usize::MAX);
            for (j, b) in cols.iter().enumerate() {
                let h = cost(a, b) - v[j];
                if h < usub {
                    if h >= umin {
                        usub = h;
                        j2 = j;
                    } else {
                        usub = umin;
                        j2 = j1;
                        umin = h;
                        j1 = j;
                    }
                }
            }
            if j1 == usize::MAX {
                return None;
            }
            let mut i0 = row4col[j1];
            let lowered = umin < usub;
            if lowered {
                v[j1] -= usub - umin;
            } else if i0 != usize::MAX && j2 != usize::MAX {
                // A tie: take the second column instead, if that frees no row.
                j1 = j2;
                i0 = row4col[j2];
            }
            col4row[i] = j1;
            row4col[j1] = i;
            if i0 != usize::MAX {
                col4row[i0] = usize::MAX;
                if lowered {
                    // Try the displaced row again at once.
                    k -= 1;
                    free[k] = i0;
                } else {
                    next.push(i0);
                }
            }
        }
        free = next;
    }
    // Row duals that make every matched pair tight; free rows start at 0
    // (every reduced cost c − v is ≥ 0).
    for (i, a) in rows.iter().enumerate() {
        let j = col4row[i];
        u[i] = if j == usize::MAX { 0.0 } else { cost(a, &cols[j]) - v[j] };
    }
    for cur in free {
        // Dijkstra from row `cur` to the nearest free column.
        shortest.fill(f64::INFINITY);
        remaining.clear();
        remaining.extend((0..n).rev());
        sr.clear();
        sc.clear();
        let mut min_val = 0.0;
        let mut i = cur;
        let sink = loop {
            sr.push(i);
            let mut lowest = f64::INFINITY;
            let mut index = usize::MAX;
            let a = &rows[i];
            let ui = u[i];
            for (k, &j) in remaining.iter().enumerate() {
                let r = min_val + cost(a, &cols[j]) - ui - v[j];
                if r < shortest[j] {
                    path[j] = i;
                    shortest[j] = r;
                }
                // Prefer a free column on ties: the search ends sooner.
                if shortest[j] < lowest || (shortest[j] == lowest && row4col[j] == usize::MAX) {
                    lowest = shortest[j];
                    index = k;
                }
            }
            if index == usize::MAX || !lowest.is_finite() {
                return None;
            }
            min_val = lowest;
            let j = remaining.swap_remove(index);
            sc.push(j);
            if row4col[j] == usize::MAX {
                break j;
            }
            i = row4col[j];
        };
        // Duals: keep reduced costs ≥ 0, and 0 along the tree.
        u[cur] += min_val;
        for &r in &sr {
            if r != cur {
                u[r] += min_val - shortest[col4row[r]];
            }
        }
        for &j in &sc {
            v[j] -= min_val - shortest[j];
        }
        // Augment along the path back to `cur`.
        let mut j = sink;
        loop {
            let r = path[j];
            row4col[j] = r;
            let next = col4row[r];
            col4row[r] = j;
            if r == cur {
                break;
            }
            j = next;
        }
    }
    let total = (0..n).map(|i| cost(&rows[i], &cols[col4row[i]])).sum();
    Some(Matching { goal: col4row, cost: total, u, v })
}

/// Checks a matching's certificate: a permutation, u_i + v_j ≤ c(i, j) for
/// every pair (to `tol` relative) and equality on matched pairs. O(N²).
#[must_use]
pub fn is_certified(rows: &[[f64; 3]], cols: &[[f64; 3]], m: &Matching, tol: f64) -> bool {
    let n = rows.len();
    let mut seen = vec![false; n];
    for &j in &m.goal {
        if j >= n || seen[j] {
            return false;
        }
        seen[j] = true;
    }
    let scale = rows.iter().chain(cols).flatten().fold(1.0f64, |s, x| s.max(x.abs())).powi(2);
    for (i, a) in rows.iter().enumerate() {
        for (j, b) in cols.iter().enumerate() {
            let slack = cost(a, b) - m.u[i] - m.v[j];
            if slack < -tol * scale {
                return false;
            }
            if j == m.goal[i] && slack.abs() > tol * scale {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn points(n: usize, seed: u64, side: f64) -> Vec<[f64; 3]> {
        let mut r = Rng::new(seed, 0);
        (0..n).map(|_| [r.next_f64() * side, r.next_f64() * side, r.next_f64() * side]).collect()
    }

    /// The optimum by trying every permutation.
    fn brute(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
        fn go(i: usize, a: &[[f64; 3]], b: &[[f64; 3]], used: &mut Vec<bool>, acc: f64, best: &mut f64) {
            if i == a.len() {
                *best = best.min(acc);
                return;
            }
            for j in 0..b.len() {
                if !used[j] {
                    used[j] = true;
                    go(i + 1, a, b, used, acc + cost(&a[i], &b[j]), best);
                    used[j] = false;
                }
            }
        }
        let mut best = f64::INFINITY;
        go(0, a, b, &mut vec![false; b.len()], 0.0, &mut best);
        best
    }

    #[test]
    fn optimal_against_every_permutation() {
        for n in 0..=8 {
            for seed in 0..12 {
                let a = points(n, seed, 10.0);
                let b = points(n, seed + 100, 10.0);
                let m = solve(&a, &b).unwrap();
                let want = brute(&a, &b);
                assert!((m.cost - want).abs() <= 1e-9 * want.max(1.0), "n {n} seed {seed}: {} vs {want}", m.cost);
                assert!(is_certified(&a, &b, &m, 1e-9));
            }
        }
    }

    #[test]
    fn certified_on_larger_instances_and_ties() {
        for (n, side) in [(50, 50.0), (300, 50.0), (200, 1.0)] {
            let a = points(n, 7, side);
            let b = points(n, 8, side);
            let m = solve(&a, &b).unwrap();
            assert!(is_certified(&a, &b, &m, 1e-9), "n {n}");
        }
        // Every point the same: any permutation is optimal, cost 0.
        let same = vec![[1.0, 2.0, 3.0]; 20];
        let m = solve(&same, &same).unwrap();
        assert_eq!(m.cost, 0.0);
        assert!(is_certified(&same, &same, &m, 1e-12));
        // Identical sets match to themselves.
        let a = points(100, 9, 20.0);
        let m = solve(&a, &a).unwrap();
        assert_eq!(m.cost, 0.0);
    }

    #[test]
    fn certified_on_near_identity_hand_overs() {
        // Consecutive frames: every goal near one vehicle, with crossings.
        let a = points(400, 21, 30.0);
        let mut r = Rng::new(22, 0);
        let b: Vec<[f64; 3]> = a.iter().map(|p| p.map(|x| x + (r.next_f64() - 0.5) * 3.0)).collect();
        let m = solve(&a, &b).unwrap();
        assert!(is_certified(&a, &b, &m, 1e-9));
        // Grid points: many equal costs.
        let g: Vec<[f64; 3]> =
            (0..125).map(|k| [f64::from(k % 5), f64::from((k / 5) % 5), f64::from(k / 25)]).collect();
        let h: Vec<[f64; 3]> = g.iter().map(|p| [p[0] + 0.5, p[1], p[2]]).collect();
        let m = solve(&g, &h).unwrap();
        assert!(is_certified(&g, &h, &m, 1e-9));
        assert!((m.cost - 125.0 * 0.25).abs() < 1e-9, "{}", m.cost);
    }

    #[test]
    fn refuses_bad_input() {
        assert!(solve(&[[0.0; 3]], &[]).is_none());
        assert!(solve(&[[f64::NAN, 0.0, 0.0]], &[[0.0; 3]]).is_none());
    }
}
