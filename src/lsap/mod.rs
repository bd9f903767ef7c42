//! The linear sum assignment problem on squared Euclidean distances: given
//! points A (rows) and B (columns, at least as many), the one-to-one
//! matching of every a to a distinct b that minimises
//! Σ |a − b|² + offset(b), where a column may carry an offset (what a
//! vehicle gives up by drawing instead of parking, for instance).
//!
//! Shortest augmenting paths with dual potentials (the Jonker–Volgenant
//! family, in the form of Crouse's algorithm): each free row in turn is
//! joined to the matching by a Dijkstra search over reduced costs, then the
//! duals are updated so that every matched pair has reduced cost 0 and every
//! other pair ≥ 0 — which is what proves the result optimal. Square problems
//! start with JV's column reduction and augmenting row reduction; other
//! problems, and warm starts, with a row reduction that keeps what the
//! previous solution (or the nearest column) already gets right.
//!
//! Costs are computed from the coordinates when needed, never stored:
//! memory is O(N), so a 10,000-vehicle hand-over needs a megabyte, not the
//! 800 MB of a dense matrix. The columns are kept as structure-of-arrays in
//! search order, so the inner loops run over contiguous memory and compile
//! to vector instructions; a cost is |a|² + |b|² − 2a·b on coordinates
//! centred on the problem, which keeps the cancellation small (relative
//! error about 1e-15 of the problem's squared extent).
//!
//! Square problems of [`LARGE`] or more go through [`priced`]; a cost that
//! is not a squared distance plus a column's constant (a weight per
//! vehicle, for instance) goes through [`general`]. Shared by the
//! assignment pass and the goals pass (which matches goals frame to frame).

pub mod general;
pub mod power;
pub mod priced;

use crate::geom::kdtree::KdTree;

const NONE: u32 = u32::MAX;

/// An optimal matching.
#[derive(Clone, Debug, PartialEq)]
pub struct Matching {
    /// `goal[i]`: the column of row i.
    pub goal: Vec<usize>,
    /// Σ |a_i − b_goal[i]|² (offsets not included).
    pub cost: f64,
    /// Row duals u and column duals v: u_i + v_j ≤ c(i, j) for every pair,
    /// with equality on matched pairs, and v_j = 0 on columns left unmatched
    /// (the certificate of optimality). c includes the column offsets.
    pub u: Vec<f64>,
    /// See `u`.
    pub v: Vec<f64>,
}

/// A previous solution to start from: a matching and its column duals.
#[derive(Clone, Copy, Debug)]
pub struct Warm<'a> {
    /// The previous `goal` (one distinct column per row).
    pub goal: &'a [usize],
    /// The previous column duals, or `None` for all zero.
    pub v: Option<&'a [f64]>,
}

/// What a solve did, for tests and benchmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Rows matched before the searches (by the reductions or the warm start).
    pub matched_early: usize,
    /// Dijkstra searches.
    pub searches: usize,
    /// Columns scanned over all searches (candidate pairs relaxed, for
    /// [`priced`]).
    pub scanned: usize,
    /// Pricing rounds ([`priced`]; 0 for the dense searches).
    pub rounds: usize,
}

/// |a − b|², computed directly (for reported costs and checks).
#[inline]
fn cost(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Solves the square problem (`rows.len() == cols.len()`); `None` if the
/// sizes differ or a coordinate is not finite.
#[must_use]
pub fn solve(rows: &[[f64; 3]], cols: &[[f64; 3]]) -> Option<Matching> {
    if cols.len() != rows.len() {
        return None;
    }
    Solver::new(rows, cols, None)?.run(None).map(|(m, _)| m)
}

/// Solves a problem with at least as many columns as rows, each column with
/// an offset added to its costs (`offsets.len() == cols.len()`, or empty for
/// none). `None` on bad sizes or values that are not finite.
#[must_use]
pub fn solve_with(rows: &[[f64; 3]], cols: &[[f64; 3]], offsets: &[f64]) -> Option<Matching> {
    let off = if offsets.is_empty() { None } else { Some(offsets) };
    Solver::new(rows, cols, off)?.run(None).map(|(m, _)| m)
}

/// Solves a square problem starting from a previous solution: the pairs of
/// `warm` that are still optimal for the new costs (each row's cheapest
/// column given the previous duals) are kept, and only the others searched.
/// With the previous frame's matching and duals, a near-identity hand-over
/// costs one pass over the pairs and a few short searches. A `warm` that is
/// not a permutation of the right size is ignored.
#[must_use]
pub fn solve_warm(rows: &[[f64; 3]], cols: &[[f64; 3]], warm: Warm<'_>) -> Option<(Matching, Stats)> {
    if cols.len() != rows.len() {
        return None;
    }
    Solver::new(rows, cols, None)?.run(Some(warm))
}

/// [`solve`] or [`solve_with`], with what the solve did.
#[must_use]
pub fn solve_stats(rows: &[[f64; 3]], cols: &[[f64; 3]], offsets: &[f64]) -> Option<(Matching, Stats)> {
    let off = if offsets.is_empty() { None } else { Some(offsets) };
    Solver::new(rows, cols, off)?.run(None)
}

/// Problems at least this large are solved by [`solve_large`] from
/// [`solve`] and in the assignment pass, below it by the dense searches.
/// It was 1,024 until the pricing's power-distance tree
/// ([`power`]) made the candidate-pair solve cheaper: at 256, record_1000's
/// hand-overs and the goals pass's orderings of its 1,000 fresh goals come
/// here, with the same `goals.json` and `report.json` to the byte, and its
/// assign pass took 1.19 → 0.76 s, its goals pass 3.0 → 2.1 s (one run each,
/// in turn, 2 threads). Where between 256 and 1,024 the two cost the same
/// was not measured again.
pub const LARGE: usize = 256;

/// Solves a square problem like [`solve`], for large N: duals are first
/// estimated on a coarse problem — the points of each side in runs of
/// [`GROUP`] along a space-filling curve, each run by its centroid, solved
/// by this same function down to [`LARGE`] — and each column's dual is the
/// coarse row duals' c-transform, min over coarse rows a of c(a, b) − u_a.
/// From these duals [`priced`] solves the problem on candidate pairs
/// (each row's few cheapest columns), priced against every pair until the
/// optimality certificate holds over all of them: as exact as [`solve`],
/// with searches whose steps cost a row's candidates instead of N. Should
/// the pricing not certify within its rounds, the dense searches finish
/// from the same duals. Ties may resolve differently from [`solve`] (at
/// the same cost).
#[must_use]
pub fn solve_large(rows: &[[f64; 3]], cols: &[[f64; 3]]) -> Option<(Matching, Stats)> {
    let n = rows.len();
    if cols.len() != n {
        return None;
    }
    if n < LARGE {
        return Solver::new(rows, cols, None)?.run(None);
    }
    let v = estimate(rows, cols)?;
    // The searches over candidate pairs, priced against all; should they
    // not certify, the dense searches from the same duals (the dense
    // solver's arrays are made only then).
    priced::solve(rows, cols, v.clone()).or_else(|| {
        let mut solver = Solver::new(rows, cols, None)?;
        solver.start_v = Some(v);
        solver.run(None)
    })
}

/// Column duals for a square problem estimated from a coarse one (see
/// [`solve_large`]); `None` on bad input.
fn estimate(rows: &[[f64; 3]], cols: &[[f64; 3]]) -> Option<Vec<f64>> {
    // The coarse problem: runs of GROUP consecutive points in space-filling
    // order, each by its centroid, on both sides.
    let coarse_of = |ps: &[[f64; 3]]| -> Vec<[f64; 3]> {
        let order = crate::geom::kdtree::spatial_order(ps);
        order
            .chunks(GROUP)
            .map(|run| {
                let mut c = [0.0; 3];
                for &i in run {
                    for d in 0..3 {
                        c[d] += ps[i as usize][d];
                    }
                }
                #[allow(clippy::cast_precision_loss)]
                let len = run.len() as f64;
                c.map(|x| x / len)
            })
            .collect()
    };
    let (sub_rows, sub_cols) = (coarse_of(rows), coarse_of(cols));
    let (coarse, _) = solve_large(&sub_rows, &sub_cols)?;
    estimate_from(cols, &sub_rows, &coarse)
}

/// Column duals extended from a coarse solution (see [`solve_large`]): the
/// c-transform of the coarse row duals, v(b) = min over coarse rows a of
/// c(a, b) − u_a. At a coarse column it is that column's dual (its matched
/// pair is tight, and no pair is below); between them it interpolates
/// without the jumps of extending each column from its nearest coarse one,
/// which left twice as many rows to search. Each minimum is a query of a
/// [`power::PowerTree`] over the coarse rows weighted by their duals (the
/// same minimum as a scan of all N/8 of them), in parallel.
fn estimate_from(cols: &[[f64; 3]], sub_rows: &[[f64; 3]], coarse: &Matching) -> Option<Vec<f64>> {
    use rayon::prelude::*;
    let tree = power::PowerTree::new(sub_rows, &coarse.u)?;
    cols.par_iter()
        .map_init(Vec::new, |out, b| {
            tree.smallest(b, 1, out);
            out.first().map(|p| p.0)
        })
        .collect()
}

/// Points per coarse point in [`solve_large`]'s coarse problem.
const GROUP: usize = 8;

/// Lanes of the inner loops: independent minima that the compiler keeps in
/// vector registers. Results do not depend on it (ties go to the first
/// position whatever the lane).
const LANES: usize = 4;

/// The problem in search order.
struct Solver<'a> {
    rows: &'a [[f64; 3]],
    cols: &'a [[f64; 3]],
    offsets: Option<&'a [f64]>,
    /// Rows, centred: x, y, z scaled by −2, and |a|².
    rx: Vec<f64>,
    ry: Vec<f64>,
    rz: Vec<f64>,
    rn: Vec<f64>,
    /// Columns at search positions k, centred: x, y, z, and
    /// w = |b|² + offset − v (v the column's dual).
    cx: Vec<f64>,
    cy: Vec<f64>,
    cz: Vec<f64>,
    w: Vec<f64>,
    /// The column at position k, and the position of column j.
    id: Vec<u32>,
    pos: Vec<u32>,
    /// |b|² + offset, by column (to recover v from w).
    base: Vec<f64>,
    u: Vec<f64>,
    col4row: Vec<u32>,
    row4col: Vec<u32>,
    /// Column duals to start from (see [`solve_large`]).
    start_v: Option<Vec<f64>>,
}

impl<'a> Solver<'a> {
    fn new(rows: &'a [[f64; 3]], cols: &'a [[f64; 3]], offsets: Option<&'a [f64]>) -> Option<Self> {
        let (m, n) = (rows.len(), cols.len());
        if m > n || n >= NONE as usize || offsets.is_some_and(|o| o.len() != n) {
            return None;
        }
        if rows.iter().chain(cols).flatten().chain(offsets.unwrap_or(&[])).any(|x| !x.is_finite()) {
            return None;
        }
        #[allow(clippy::cast_precision_loss)]
        let count = (m + n).max(1) as f64;
        let mut c = [0.0; 3];
        for p in rows.iter().chain(cols) {
            for d in 0..3 {
                c[d] += p[d];
            }
        }
        let c = c.map(|s| s / count);
        let centred = |p: &[f64; 3]| [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let norm = |p: &[f64; 3]| p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        // Finite coordinates can still overflow a squared distance (1e200
        // m): the searches need finite costs, so such a problem is refused.
        let biggest = rows.iter().chain(cols).map(|p| norm(&centred(p))).fold(0.0_f64, f64::max);
        if biggest.is_nan() || biggest >= f64::MAX / 16.0 || !c.iter().all(|x| x.is_finite()) {
            return None;
        }
        let (mut rx, mut ry, mut rz, mut rn) =
            (Vec::with_capacity(m), Vec::with_capacity(m), Vec::with_capacity(m), Vec::with_capacity(m));
        for p in rows {
            let q = centred(p);
            rx.push(-2.0 * q[0]);
            ry.push(-2.0 * q[1]);
            rz.push(-2.0 * q[2]);
            rn.push(norm(&q));
        }
        let (mut cx, mut cy, mut cz, mut base) =
            (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for (j, p) in cols.iter().enumerate() {
            let q = centred(p);
            cx.push(q[0]);
            cy.push(q[1]);
            cz.push(q[2]);
            base.push(norm(&q) + offsets.map_or(0.0, |o| o[j]));
        }
        #[allow(clippy::cast_possible_truncation)]
        let id: Vec<u32> = (0..n as u32).collect();
        Some(Solver {
            rows,
            cols,
            offsets,
            rx,
            ry,
            rz,
            rn,
            cx,
            cy,
            cz,
            w: base.clone(),
            pos: id.clone(),
            id,
            base,
            u: vec![0.0; m],
            col4row: vec![NONE; m],
            row4col: vec![NONE; n],
            start_v: None,
        })
    }

    /// The reduced-cost kernel's row constants: (−2a, |a|²).
    #[inline]
    fn row(&self, i: usize) -> ([f64; 3], f64) {
        ([self.rx[i], self.ry[i], self.rz[i]], self.rn[i])
    }

    fn run(mut self, warm: Option<Warm<'_>>) -> Option<(Matching, Stats)> {
        let (m, n) = (self.rows.len(), self.cols.len());
        let mut stats = Stats::default();
        let start_v = self.start_v.take();
        let mut free = match warm {
            _ if start_v.is_some() => {
                let free = self.dual_start(start_v.as_deref().unwrap_or(&[]));
                self.augmenting_row_reduction(free.into_iter().map(|i| i as usize).collect())
            }
            Some(w) if is_permutation(w.goal, n) && w.v.is_none_or(|v| v.len() == n) => self.warm_start(w),
            _ if m == n && self.offsets.is_none() => {
                self.column_reduction();
                let free = (0..m).filter(|&i| self.col4row[i] == NONE).collect();
                self.augmenting_row_reduction(free)
            }
            _ => self.row_reduction(),
        };
        stats.matched_early = m - free.len();
        // Dijkstra from each free row to the nearest free column.
        let mut shortest = vec![f64::INFINITY; n];
        let mut path = vec![u64::MAX; n];
        let mut sr: Vec<u32> = Vec::new();
        free.sort_unstable();
        for &cur in &free {
            stats.searches += 1;
            shortest.fill(f64::INFINITY);
            sr.clear();
            let mut rem = n;
            let mut min_val = 0.0;
            let mut i = cur;
            let sink = loop {
                sr.push(i);
                let (a, an) = self.row(i as usize);
                let b0 = min_val + an - self.u[i as usize];
                let (lowest, k) = scan(
                    b0,
                    a,
                    &self.cx[..rem],
                    &self.cy[..rem],
                    &self.cz[..rem],
                    &self.w[..rem],
                    &mut shortest[..rem],
                    &mut path[..rem],
                    u64::from(i),
                );
                stats.scanned += rem;
                if k == usize::MAX || !lowest.is_finite() {
                    return None;
                }
                min_val = lowest;
                rem -= 1;
                self.swap(k, rem, &mut shortest, &mut path);
                let j = self.id[rem];
                let r = self.row4col[j as usize];
                if r == NONE {
                    break j;
                }
                i = r;
            };
            // Duals: keep reduced costs ≥ 0, and 0 along the tree.
            self.u[cur as usize] += min_val;
            for &r in &sr {
                if r != cur {
                    let k = self.pos[self.col4row[r as usize] as usize] as usize;
                    self.u[r as usize] += min_val - shortest[k];
                }
            }
            for (w, s) in self.w[rem..].iter_mut().zip(&shortest[rem..]) {
                *w += min_val - s;
            }
            // Augment along the path back to `cur` (`path` holds rows).
            let pos = &self.pos;
            #[allow(clippy::cast_possible_truncation)]
            augment(&mut self.row4col, &mut self.col4row, sink, cur, |j| path[pos[j as usize] as usize] as u32);
        }
        // Every row is matched unless a cost was not a number; then there
        // is no matching to give (and no index to follow).
        if self.col4row.iter().any(|&j| j == NONE || j as usize >= n) {
            return None;
        }
        let goal: Vec<usize> = self.col4row.iter().map(|&j| j as usize).collect();
        let total = (0..m).map(|i| cost(&self.rows[i], &self.cols[goal[i]])).sum();
        let mut v = vec![0.0; n];
        for k in 0..n {
            let j = self.id[k] as usize;
            v[j] = self.base[j] - self.w[k];
        }
        // Centring moves no cost: u and v are the original problem's duals.
        Some((Matching { goal, cost: total, u: self.u, v }, stats))
    }

    /// Swaps search positions `a` and `b` of every per-column array.
    fn swap(&mut self, a: usize, b: usize, shortest: &mut [f64], path: &mut [u64]) {
        if a == b {
            return;
        }
        self.cx.swap(a, b);
        self.cy.swap(a, b);
        self.cz.swap(a, b);
        self.w.swap(a, b);
        self.id.swap(a, b);
        shortest.swap(a, b);
        path.swap(a, b);
        #[allow(clippy::cast_possible_truncation)]
        {
            self.pos[self.id[a] as usize] = a as u32;
            self.pos[self.id[b] as usize] = b as u32;
        }
    }

    /// Row i's dual is `h`, its smallest reduced cost, at search position
    /// `k`: it takes that column if still free, else waits in `free`.
    fn seat(&mut self, i: usize, h: f64, k: usize, free: &mut Vec<u32>) {
        self.u[i] = h;
        let j = self.id[k] as usize;
        if self.row4col[j] == NONE {
            self.assign(i, j);
        } else {
            #[allow(clippy::cast_possible_truncation)]
            free.push(i as u32);
        }
    }

    fn assign(&mut self, i: usize, j: usize) {
        #[allow(clippy::cast_possible_truncation)]
        {
            self.col4row[i] = j as u32;
            self.row4col[j] = i as u32;
        }
    }

    /// JV's column reduction: each column's dual is its smallest cost, and a
    /// column takes its nearest row if that row is still free. The duals
    /// stay feasible (u = 0, v_j = min_i c(i, j)) and matched pairs tight.
    /// The nearest rows come from a k-d tree: O(N log N), not O(N²).
    fn column_reduction(&mut self) {
        let tree = KdTree::<3>::new(self.rows);
        for j in (0..self.cols.len()).rev() {
            let near = tree.nearest2(&self.cols[j]);
            let i = near.first as usize;
            let (a, an) = self.row(i);
            // v_j = c(i, j) in the kernel's own arithmetic, so that the pair
            // is tight to the last bit.
            let k = self.pos[j] as usize;
            let c = an + self.w[k] + a[0] * self.cx[k] + a[1] * self.cy[k] + a[2] * self.cz[k];
            self.w[k] -= c;
            if self.col4row[i] == NONE {
                self.assign(i, j);
            }
        }
    }

    /// JV's augmenting row reduction, twice over the free rows: a free row
    /// takes the column of its smallest reduced cost, lowering that
    /// column's dual to the row's second smallest; the row it displaces is
    /// free again. Chains of displacements can grow long on dense random
    /// instances; past a budget of N row steps the rest is left to the
    /// searches. Leaves u such that matched pairs are tight.
    fn augmenting_row_reduction(&mut self, free: Vec<usize>) -> Vec<u32> {
        #[allow(clippy::cast_possible_truncation)]
        let free = free.into_iter().map(|i| i as u32).collect();
        let free = row_reduction_passes(free, self.cols.len(), |i| self.reduction_step(i as usize));
        self.tighten_rows();
        free
    }

    /// One step of the augmenting row reduction: free row i takes the
    /// column of its smallest reduced cost.
    fn reduction_step(&mut self, i: usize) -> Placed {
        let (a, an) = self.row(i);
        let two = two_smallest(an, a, &self.cx, &self.cy, &self.cz, &self.w);
        let Some((umin, k1)) = two.first else { return Placed::Alone };
        let (usub, k2) = two.second.unwrap_or((f64::INFINITY, usize::MAX));
        let mut k1 = k1;
        let mut i0 = self.row4col[self.id[k1] as usize];
        let lowered = umin < usub;
        if lowered {
            self.w[k1] += usub - umin;
        } else if i0 != NONE && k2 != usize::MAX {
            // A tie: take the second column instead, if that frees no row.
            k1 = k2;
            i0 = self.row4col[self.id[k2] as usize];
        }
        let j1 = self.id[k1] as usize;
        self.assign(i, j1);
        if i0 == NONE {
            return Placed::Alone;
        }
        self.col4row[i0 as usize] = NONE;
        if lowered { Placed::Again(i0) } else { Placed::Later(i0) }
    }

    /// Row duals that make every matched pair tight; free rows keep 0 (the
    /// column reduction made every c − v ≥ 0, and the row reduction only
    /// lowered v).
    fn tighten_rows(&mut self) {
        for i in 0..self.rows.len() {
            let (a, an) = self.row(i);
            let j = self.col4row[i];
            self.u[i] = if j == NONE {
                0.0
            } else {
                let k = self.pos[j as usize] as usize;
                an + self.w[k] + a[0] * self.cx[k] + a[1] * self.cy[k] + a[2] * self.cz[k]
            };
        }
    }

    /// Row reduction from v = 0: each row's dual is its smallest cost and it
    /// takes that column if still free. Valid for rectangular problems (the
    /// columns left unmatched keep v = 0). Without offsets the nearest
    /// columns come from a k-d tree.
    fn row_reduction(&mut self) -> Vec<u32> {
        let m = self.rows.len();
        let mut free = Vec::new();
        let tree = self.offsets.is_none().then(|| KdTree::<3>::new(self.cols));
        for i in 0..m {
            let (a, an) = self.row(i);
            let best = match &tree {
                Some(t) => {
                    let j = t.nearest2(&self.rows[i]).first as usize;
                    let k = self.pos[j] as usize;
                    Some((an + self.w[k] + a[0] * self.cx[k] + a[1] * self.cy[k] + a[2] * self.cz[k], k))
                }
                None => smallest(an, a, &self.cx, &self.cy, &self.cz, &self.w),
            };
            let Some((h, k)) = best else { continue };
            self.seat(i, h, k, &mut free);
        }
        free
    }

    /// Starts from column duals alone: each row's dual is its smallest
    /// reduced cost, and it takes that column if still free.
    fn dual_start(&mut self, v: &[f64]) -> Vec<u32> {
        for (j, vj) in v.iter().enumerate() {
            let k = self.pos[j] as usize;
            self.w[k] = self.base[j] - vj;
        }
        let mut free = Vec::new();
        for i in 0..self.rows.len() {
            let (a, an) = self.row(i);
            let Some((h, k)) = smallest(an, a, &self.cx, &self.cy, &self.cz, &self.w) else { continue };
            self.seat(i, h, k, &mut free);
        }
        free
    }

    /// Starts from a previous matching and column duals: row duals from the
    /// duals (each row's smallest reduced cost), keeping each previous pair
    /// that attains it.
    fn warm_start(&mut self, warm: Warm<'_>) -> Vec<u32> {
        let m = self.rows.len();
        if let Some(v) = warm.v {
            for (j, vj) in v.iter().enumerate() {
                let k = self.pos[j] as usize;
                self.w[k] = self.base[j] - vj;
            }
        }
        // With v = 0 and no offsets, a row's smallest reduced cost is its
        // nearest column's cost: a k-d tree answers it.
        let tree = (warm.v.is_none() && self.offsets.is_none()).then(|| KdTree::<3>::new(self.cols));
        let mut free = Vec::new();
        for i in 0..m {
            let (a, an) = self.row(i);
            let at = |s: &Self, k: usize| an + s.w[k] + a[0] * s.cx[k] + a[1] * s.cy[k] + a[2] * s.cz[k];
            let best = match &tree {
                Some(t) => {
                    let near = t.nearest2(&self.rows[i]);
                    let k = self.pos[near.first as usize] as usize;
                    Some(at(self, k))
                }
                None => smallest(an, a, &self.cx, &self.cy, &self.cz, &self.w).map(|(h, _)| h),
            };
            let Some(h) = best else { continue };
            let g = warm.goal[i];
            let kept = at(self, self.pos[g] as usize);
            // Equal up to the rounding of the terms (v round-trips through
            // w = |b|² − v): a pair that was tight stays kept.
            if kept <= h + 1e-12 * (an + self.base[g].abs() + 1.0) {
                self.u[i] = kept;
                self.assign(i, g);
            } else {
                self.u[i] = h;
                #[allow(clippy::cast_possible_truncation)]
                free.push(i as u32);
            }
        }
        free
    }
}

/// Augments along a search's path, from its free column `sink` back to its
/// free row `cur`: each column on it goes to the row that reached it
/// (`pred`), each of those rows leaving the column it had.
pub(crate) fn augment(row4col: &mut [u32], col4row: &mut [u32], sink: u32, cur: u32, pred: impl Fn(u32) -> u32) {
    let mut j = sink;
    loop {
        let r = pred(j);
        row4col[j as usize] = r;
        let next = col4row[r as usize];
        col4row[r as usize] = j;
        if r == cur {
            break;
        }
        j = next;
    }
}

/// What a step of the augmenting row reduction did with the row it placed.
pub(crate) enum Placed {
    /// It displaced no row (or found no column).
    Alone,
    /// It displaced this row, which bids again at once (the column's dual
    /// fell, so the two rows cannot trade it back and forth).
    Again(u32),
    /// It displaced this row at a tie, which waits for the next pass.
    Later(u32),
}

/// Jonker and Volgenant's augmenting row reduction, as a driver: two
/// passes over the free rows, `step` placing one row at a time, at most
/// `budget` steps in all (chains of displacements can grow long; past the
/// budget the rest is left to the searches). Returns the rows still free.
pub(crate) fn row_reduction_passes(
    mut free: Vec<u32>,
    mut budget: usize,
    mut step: impl FnMut(u32) -> Placed,
) -> Vec<u32> {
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
            match step(i) {
                Placed::Alone => {}
                Placed::Again(i0) => {
                    k -= 1;
                    free[k] = i0;
                }
                Placed::Later(i0) => next.push(i0),
            }
        }
        free = next;
    }
    free
}

fn is_permutation(goal: &[usize], n: usize) -> bool {
    let mut seen = vec![false; n];
    goal.len() == n && goal.iter().all(|&j| j < n && !std::mem::replace(&mut seen[j], true))
}

/// `if m { a } else { b }` for an all-ones or all-zero mask, without a
/// branch: the comparisons in the searches are unpredictable, and a
/// mispredicted branch costs more than the whole step.
#[inline(always)]
fn pick(m: u64, a: f64, b: f64) -> f64 {
    f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// The mask of `c`: all ones if true.
#[inline(always)]
fn mask(c: bool) -> u64 {
    u64::from(c).wrapping_neg()
}

/// The reduced-cost term `an + w + a·c` at one column.
#[inline(always)]
fn term(an: f64, a: [f64; 3], x: f64, y: f64, z: f64, w: f64) -> f64 {
    an + w + a[0] * x + a[1] * y + a[2] * z
}

/// Fixed-size lane views of `LANES`-long chunks (no bounds checks inside).
#[inline(always)]
fn lane(x: &[f64]) -> [f64; LANES] {
    let mut out = [0.0; LANES];
    out.copy_from_slice(x);
    out
}

/// The first `full` columns (a multiple of [`LANES`]) in lanes: x, y, z, w.
#[inline(always)]
fn column_lanes<'a>(
    cx: &'a [f64],
    cy: &'a [f64],
    cz: &'a [f64],
    w: &'a [f64],
    full: usize,
) -> impl Iterator<Item = ([f64; LANES], [f64; LANES], [f64; LANES], [f64; LANES])> + 'a {
    cx[..full]
        .chunks_exact(LANES)
        .zip(cy[..full].chunks_exact(LANES))
        .zip(cz[..full].chunks_exact(LANES))
        .zip(w[..full].chunks_exact(LANES))
        .map(|(((x, y), z), w)| (lane(x), lane(y), lane(z), lane(w)))
}

/// One Dijkstra step over the remaining columns: relaxes each column's
/// label with `b0 + w + a·c` (the reduced cost through this row, plus the
/// distance to it), records the row on improvement, and returns the smallest
/// label and its first position. Branch-free, in lanes that compile to
/// vector instructions.
#[allow(clippy::too_many_arguments)]
#[inline]
fn scan(
    b0: f64,
    a: [f64; 3],
    cx: &[f64],
    cy: &[f64],
    cz: &[f64],
    w: &[f64],
    shortest: &mut [f64],
    path: &mut [u64],
    row: u64,
) -> (f64, usize) {
    let n = cx.len();
    let full = n - n % LANES;
    let mut best = [f64::INFINITY; LANES];
    let mut at = [u64::MAX; LANES];
    let mut index: [u64; LANES] = std::array::from_fn(|l| l as u64);
    let labels = shortest[..full].chunks_exact_mut(LANES).zip(path[..full].chunks_exact_mut(LANES));
    for ((x, y, z, w), (s, p)) in column_lanes(cx, cy, cz, w, full).zip(labels) {
        let mut sv = lane(s);
        let mut pv = [0u64; LANES];
        pv.copy_from_slice(p);
        for l in 0..LANES {
            let r = term(b0, a, x[l], y[l], z[l], w[l]);
            let m = mask(r < sv[l]);
            sv[l] = pick(m, r, sv[l]);
            pv[l] = (row & m) | (pv[l] & !m);
        }
        // A new lowest label is rare after the first columns: a branch
        // that predicts.
        if sv.iter().zip(&best).any(|(s, b)| s < b) {
            for l in 0..LANES {
                if sv[l] < best[l] {
                    best[l] = sv[l];
                    at[l] = index[l];
                }
            }
        }
        for i in &mut index {
            *i += LANES as u64;
        }
        s.copy_from_slice(&sv);
        p.copy_from_slice(&pv);
    }
    for k in full..n {
        let r = term(b0, a, cx[k], cy[k], cz[k], w[k]);
        if r < shortest[k] {
            shortest[k] = r;
            path[k] = row;
        }
        let l = k % LANES;
        if shortest[k] < best[l] {
            best[l] = shortest[k];
            at[l] = k as u64;
        }
    }
    merge_lanes(&best, &at)
}

/// The smallest (value, position) over lanes: the lowest value, ties to the
/// first position.
#[inline]
fn merge_lanes(best: &[f64; LANES], at: &[u64; LANES]) -> (f64, usize) {
    let mut out = (f64::INFINITY, u64::MAX);
    for l in 0..LANES {
        if best[l] < out.0 || (best[l] == out.0 && at[l] < out.1) {
            out = (best[l], at[l]);
        }
    }
    #[allow(clippy::cast_possible_truncation)]
    (out.0, if out.1 == u64::MAX { usize::MAX } else { out.1 as usize })
}

/// The smallest `an + w + a·c` over all columns and its first position.
fn smallest(an: f64, a: [f64; 3], cx: &[f64], cy: &[f64], cz: &[f64], w: &[f64]) -> Option<(f64, usize)> {
    two_smallest(an, a, cx, cy, cz, w).first
}

/// The two smallest (value, position) pairs of `an + w + a·c`, in order.
struct Two {
    first: Option<(f64, usize)>,
    second: Option<(f64, usize)>,
}

fn two_smallest(an: f64, a: [f64; 3], cx: &[f64], cy: &[f64], cz: &[f64], w: &[f64]) -> Two {
    let n = cx.len();
    let full = n - n % LANES;
    let mut b1 = [f64::INFINITY; LANES];
    let mut k1 = [u64::MAX; LANES];
    let mut b2 = [f64::INFINITY; LANES];
    let mut k2 = [u64::MAX; LANES];
    let mut index: [u64; LANES] = std::array::from_fn(|l| l as u64);
    for (x, y, z, w) in column_lanes(cx, cy, cz, w, full) {
        let h: [f64; LANES] = std::array::from_fn(|l| term(an, a, x[l], y[l], z[l], w[l]));
        // Rarely true once a few columns are seen: a branch that predicts.
        if h.iter().zip(&b2).any(|(h, b)| h < b) {
            for l in 0..LANES {
                let k = index[l];
                if h[l] < b1[l] {
                    b2[l] = b1[l];
                    k2[l] = k1[l];
                    b1[l] = h[l];
                    k1[l] = k;
                } else if h[l] < b2[l] {
                    b2[l] = h[l];
                    k2[l] = k;
                }
            }
        }
        for i in &mut index {
            *i += LANES as u64;
        }
    }
    for k in full..n {
        let h = term(an, a, cx[k], cy[k], cz[k], w[k]);
        let l = k % LANES;
        if h < b1[l] {
            b2[l] = b1[l];
            k2[l] = k1[l];
            b1[l] = h;
            k1[l] = k as u64;
        } else if h < b2[l] {
            b2[l] = h;
            k2[l] = k as u64;
        }
    }
    // The two smallest (value, position) pairs over the lanes' candidates.
    let mut cands = [(f64::INFINITY, u64::MAX); 2 * LANES];
    for l in 0..LANES {
        cands[2 * l] = (b1[l], k1[l]);
        cands[2 * l + 1] = (b2[l], k2[l]);
    }
    cands.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    #[allow(clippy::cast_possible_truncation)]
    let get = |c: (f64, u64)| (c.1 != u64::MAX).then_some((c.0, c.1 as usize));
    Two { first: get(cands[0]), second: get(cands[1]) }
}

/// Checks a matching's certificate: distinct columns, u_i + v_j ≤ c(i, j)
/// for every pair (to `tol` relative to the squared extent), equality on
/// matched pairs, and v_j = 0 on unmatched columns (≤ 0 is what a
/// rectangular problem's duals need; 0 with equality). O(M·N).
#[must_use]
pub fn is_certified(rows: &[[f64; 3]], cols: &[[f64; 3]], m: &Matching, tol: f64) -> bool {
    is_certified_with(rows, cols, &[], m, tol)
}

/// [`is_certified`] with column offsets.
#[must_use]
pub fn is_certified_with(rows: &[[f64; 3]], cols: &[[f64; 3]], offsets: &[f64], m: &Matching, tol: f64) -> bool {
    let n = cols.len();
    if m.goal.len() != rows.len() || m.u.len() != rows.len() || m.v.len() != n {
        return false;
    }
    let mut seen = vec![false; n];
    for &j in &m.goal {
        if j >= n || seen[j] {
            return false;
        }
        seen[j] = true;
    }
    let off = |j: usize| offsets.get(j).copied().unwrap_or(0.0);
    let extent = rows.iter().chain(cols).flatten().fold(1.0f64, |s, x| s.max(x.abs()));
    let scale = extent.powi(2) + offsets.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    for (j, &used) in seen.iter().enumerate() {
        if !used && m.v[j].abs() > tol * scale {
            return false;
        }
    }
    for (i, a) in rows.iter().enumerate() {
        for (j, b) in cols.iter().enumerate() {
            let slack = cost(a, b) + off(j) - m.u[i] - m.v[j];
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
pub(crate) mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn coordinates_whose_squares_overflow_are_refused_not_indexed() {
        // Regression: a goal at 1e200 m made every cost infinite and the
        // matching indexed column u32::MAX (a panic).
        let rows = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1e200, 10.0]];
        let cols = [[0.0, 0.0, 0.0], [0.0, 1e200, 10.0], [2.0, 0.0, 0.0]];
        assert!(solve(&rows, &cols).is_none());
        assert!(solve_with(&rows, &cols, &[]).is_none());
        assert!(solve_large(&rows, &cols).is_none());
        assert!(solve(&[[1e308, 0.0, 0.0]], &[[-1e308, 0.0, 0.0]]).is_none());
    }

    /// `n` random points in a cube of `side`.
    pub(crate) fn points(n: usize, seed: u64, side: f64) -> Vec<[f64; 3]> {
        let mut r = Rng::new(seed, 0);
        (0..n).map(|_| [r.next_f64() * side, r.next_f64() * side, r.next_f64() * side]).collect()
    }

    /// The optimum by trying every injection of rows into columns.
    fn brute(a: &[[f64; 3]], b: &[[f64; 3]], off: &[f64]) -> f64 {
        fn go(i: usize, a: &[[f64; 3]], b: &[[f64; 3]], off: &[f64], used: &mut Vec<bool>, acc: f64, best: &mut f64) {
            if i == a.len() {
                *best = best.min(acc);
                return;
            }
            for j in 0..b.len() {
                if !used[j] {
                    used[j] = true;
                    let o = off.get(j).copied().unwrap_or(0.0);
                    go(i + 1, a, b, off, used, acc + cost(&a[i], &b[j]) + o, best);
                    used[j] = false;
                }
            }
        }
        let mut best = f64::INFINITY;
        go(0, a, b, off, &mut vec![false; b.len()], 0.0, &mut best);
        best
    }

    fn with_offsets(a: &[[f64; 3]], m: &Matching, off: &[f64]) -> f64 {
        m.cost + (0..a.len()).map(|i| off.get(m.goal[i]).copied().unwrap_or(0.0)).sum::<f64>()
    }

    #[test]
    fn optimal_against_every_permutation() {
        for n in 0..=8 {
            for seed in 0..12 {
                let a = points(n, seed, 10.0);
                let b = points(n, seed + 100, 10.0);
                let m = solve(&a, &b).unwrap();
                let want = brute(&a, &b, &[]);
                assert!((m.cost - want).abs() <= 1e-9 * want.max(1.0), "n {n} seed {seed}: {} vs {want}", m.cost);
                assert!(is_certified(&a, &b, &m, 1e-9));
            }
        }
    }

    #[test]
    fn rectangular_with_offsets_against_every_injection() {
        for rows in 0..=5 {
            for extra in 0..=3 {
                for seed in 0..8 {
                    let a = points(rows, seed, 10.0);
                    let b = points(rows + extra, seed + 50, 10.0);
                    let mut r = Rng::new(seed, 3);
                    let off: Vec<f64> = b.iter().map(|_| -30.0 * r.next_f64()).collect();
                    for o in [&[][..], &off[..]] {
                        let m = solve_with(&a, &b, o).unwrap();
                        let want = brute(&a, &b, o);
                        let got = with_offsets(&a, &m, o);
                        assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "{rows}+{extra}: {got} vs {want}");
                        assert!(is_certified_with(&a, &b, o, &m, 1e-9), "{rows}+{extra} seed {seed}");
                    }
                }
            }
        }
    }

    #[test]
    fn warm_starts_keep_what_still_holds() {
        let a = points(300, 31, 40.0);
        let mut r = Rng::new(32, 0);
        let b: Vec<[f64; 3]> = a.iter().map(|p| p.map(|x| x + (r.next_f64() - 0.5) * 2.0)).collect();
        let cold = solve(&a, &b).unwrap();
        let identity: Vec<usize> = (0..a.len()).collect();
        // From the identity with zero duals, and from the optimum itself.
        let (m, st) = solve_warm(&a, &b, Warm { goal: &identity, v: None }).unwrap();
        assert!(is_certified(&a, &b, &m, 1e-9));
        assert!((m.cost - cold.cost).abs() <= 1e-9 * cold.cost);
        assert!(st.matched_early > a.len() / 2, "{st:?}");
        let (m, st) = solve_warm(&a, &b, Warm { goal: &cold.goal, v: Some(&cold.v) }).unwrap();
        assert_eq!(st.searches, 0, "the optimum needs no search");
        assert!((m.cost - cold.cost).abs() <= 1e-9 * cold.cost);
        // A perturbed problem from the previous optimum.
        let c: Vec<[f64; 3]> = b.iter().map(|p| p.map(|x| x + (r.next_f64() - 0.5) * 0.2)).collect();
        let (m, _) = solve_warm(&a, &c, Warm { goal: &cold.goal, v: Some(&cold.v) }).unwrap();
        assert!(is_certified(&a, &c, &m, 1e-9));
        assert!((m.cost - solve(&a, &c).unwrap().cost).abs() <= 1e-9 * m.cost);
        // Not a permutation: ignored.
        let (m, _) = solve_warm(&a, &b, Warm { goal: &vec![0; a.len()], v: None }).unwrap();
        assert!((m.cost - cold.cost).abs() <= 1e-9 * cold.cost);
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
    fn large_solves_are_certified_on_a_launch_grid_to_a_ball() {
        // The record shows' takeoff: a grid of pads at one altitude to a
        // ball of goals above it, each vehicle travelling far (long cold
        // searches). The estimated duals must not cost optimality.
        let n = 1600;
        let grid: Vec<[f64; 3]> = (0..n).map(|k| [2.0 * f64::from(k % 40), 2.0 * f64::from(k / 40), 5.0]).collect();
        let mut r = Rng::new(41, 0);
        let mut ball = Vec::with_capacity(n as usize);
        while ball.len() < n as usize {
            let p = [r.next_f64() * 2.0 - 1.0, r.next_f64() * 2.0 - 1.0, r.next_f64() * 2.0 - 1.0];
            if p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= 1.0 {
                ball.push([40.0 + 18.0 * p[0], 40.0 + 18.0 * p[1], 60.0 + 18.0 * p[2]]);
            }
        }
        for (a, b) in [(&ball, &grid), (&grid, &ball)] {
            let (m, st) = solve_large(a, b).unwrap();
            assert!(is_certified(a, b, &m, 1e-9), "{st:?}");
            let dense = solve(a, b).unwrap();
            assert!((m.cost - dense.cost).abs() <= 1e-9 * dense.cost, "{} vs {}", m.cost, dense.cost);
        }
    }

    #[test]
    fn refuses_bad_input() {
        assert!(solve(&[[0.0; 3]], &[]).is_none());
        assert!(solve(&[[f64::NAN, 0.0, 0.0]], &[[0.0; 3]]).is_none());
        assert!(solve_with(&[[0.0; 3]; 2], &[[0.0; 3]], &[]).is_none());
        assert!(solve_with(&[[0.0; 3]], &[[0.0; 3]], &[1.0, 2.0]).is_none());
        assert!(solve_with(&[[0.0; 3]], &[[0.0; 3]], &[f64::INFINITY]).is_none());
    }
}
