//! The exact square assignment on candidate pairs, priced against every
//! pair: what makes a 16,000-vehicle hand-over cheap.
//!
//! [`crate::lsap`]'s searches relax every remaining column at each step, so
//! a search that reaches s rows costs s·N; on a far-travelling hand-over at
//! N = 16,000 those searches took minutes. Here each row keeps a short list
//! of candidate columns — its [`CANDIDATES`] smallest reduced costs
//! c(i, j) − v_j under the starting column duals — and the searches are
//! Dijkstra's over those pairs alone, with a binary heap: a step costs its
//! row's candidates, not N.
//!
//! The restriction costs no optimality, because every candidate solution is
//! priced: once every row is matched, each row's smallest reduced cost over
//! *all* N columns is computed, in parallel, by a k-d tree over the columns
//! weighted by their duals that skips only the columns it proves dearer
//! ([`super::power`]; it replaced a scan of all N² pairs, the same answer),
//! and a row for which some column outside its list is cheaper than its
//! dual allows gets those columns, its dual lowered to the new minimum, and
//! its column freed for a new search. The loop ends when no row is
//! violated: then u_i + v_j ≤ c(i, j) for every pair (to a rounding
//! tolerance) with equality on the matched pairs — the same certificate as
//! the dense solver's, over all N² pairs.
//! A search that cannot reach a free column (the candidate pairs have no
//! perfect matching) doubles the lists of the rows it reached and starts
//! again; with every column listed it always succeeds.

use super::power::PowerTree;
use super::{Matching, Placed, Stats, augment, row_reduction_passes};
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Candidate columns per row to start with.
pub const CANDIDATES: usize = 12;

const NONE: u32 = u32::MAX;

/// Pricing rounds before giving up (each one a query of every row; two to
/// five are typical). Past it the result would not be certified, so the
/// solve reports failure and the caller falls back to the dense solver.
const MAX_ROUNDS: usize = 64;

/// Rows priced per parallel task.
const PRICE_CHUNK: usize = 64;

#[inline]
fn cost(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// A heap entry: a column's tentative distance (smallest first, ties to the
/// lower column, so that every run searches in the same order).
#[derive(Clone, Copy, PartialEq)]
struct Entry(f64, u32);

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

/// Each row's `k[i]` smallest reduced-cost columns, in parallel.
fn price(rows: &[[f64; 3]], cols: &PowerTree, k: &[usize]) -> Vec<Vec<(f64, u32)>> {
    let mut out = vec![Vec::new(); rows.len()];
    out.par_chunks_mut(PRICE_CHUNK).enumerate().for_each(|(c, chunk)| {
        for (r, o) in chunk.iter_mut().enumerate() {
            let i = c * PRICE_CHUNK + r;
            cols.smallest(&rows[i], k[i], o);
        }
    });
    out
}

/// A candidate column of a row and their cost (computed once, when it is
/// listed: the searches read it for every relaxation).
#[derive(Clone, Copy, Debug)]
struct Cand {
    j: u32,
    c: f64,
}

/// A column's Dijkstra label: together, so that a relaxation touches one
/// cache line of the column's.
#[derive(Clone, Copy, Debug)]
struct Label {
    dist: f64,
    pred: u32,
    done: bool,
}

impl Label {
    const CLEAR: Label = Label { dist: f64::INFINITY, pred: NONE, done: false };
}

/// The solver's state.
struct Priced<'a> {
    rows: &'a [[f64; 3]],
    cols: &'a [[f64; 3]],
    /// The columns, weighted by their duals as of the last pricing.
    tree: PowerTree,
    /// Candidate columns per row, each with its cost c(i, j).
    adj: Vec<Vec<Cand>>,
    /// How many smallest columns a row's pricing asks for.
    k: Vec<usize>,
    u: Vec<f64>,
    v: Vec<f64>,
    col4row: Vec<u32>,
    row4col: Vec<u32>,
    /// Dijkstra's labels, by column (reset after each search).
    labels: Vec<Label>,
    touched: Vec<u32>,
    heap: BinaryHeap<Entry>,
    tol: f64,
    stats: Stats,
}

/// Solves the square problem exactly from column duals `v` (any values:
/// the better they estimate the optimum's, the fewer rounds). `None` on
/// bad sizes, values that are not finite, or a solve that did not certify
/// within its rounds.
#[must_use]
pub fn solve(rows: &[[f64; 3]], cols: &[[f64; 3]], v: Vec<f64>) -> Option<(Matching, Stats)> {
    solve_with_candidates(rows, cols, v, CANDIDATES)
}

/// [`solve`] with `k` candidates per row to start with (tests use few, to
/// exercise the pricing and the list growth).
#[must_use]
pub fn solve_with_candidates(rows: &[[f64; 3]], cols: &[[f64; 3]], v: Vec<f64>, k: usize) -> Option<(Matching, Stats)> {
    let n = rows.len();
    if cols.len() != n || v.len() != n || n >= NONE as usize {
        return None;
    }
    if rows.iter().chain(cols).flatten().chain(&v).any(|x| !x.is_finite()) {
        return None;
    }
    let extent = rows.iter().chain(cols).flatten().fold(1.0f64, |s, x| s.max(x.abs()));
    let tree = PowerTree::new(cols, &v)?;
    let dual = v.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    let mut s = Priced {
        rows,
        cols,
        tree,
        adj: vec![Vec::new(); n],
        k: vec![k.max(1); n],
        u: vec![0.0; n],
        v,
        col4row: vec![NONE; n],
        row4col: vec![NONE; n],
        labels: vec![Label::CLEAR; n],
        touched: Vec::new(),
        heap: BinaryHeap::new(),
        // Well above the rounding of c − v on this problem's scale, well
        // below any cost difference a show could care about.
        tol: 1e-11 * (extent * extent).max(dual),
        stats: Stats::default(),
    };
    s.run()?;
    let goal: Vec<usize> = s.col4row.iter().map(|&j| j as usize).collect();
    let total = (0..n).map(|i| cost(&rows[i], &cols[goal[i]])).sum();
    Some((Matching { goal, cost: total, u: s.u, v: s.v }, s.stats))
}

impl Priced<'_> {
    fn run(&mut self) -> Option<()> {
        let n = self.rows.len();
        // Round 0: every row's dual is its smallest reduced cost; it takes
        // that column if still free.
        let lists = price(self.rows, &self.tree, &self.k);
        let mut free: Vec<u32> = Vec::new();
        for (i, list) in lists.into_iter().enumerate() {
            let (h, j) = *list.first()?;
            self.u[i] = h;
            self.adj[i] =
                list.iter().map(|p| Cand { j: p.1, c: cost(&self.rows[i], &self.cols[p.1 as usize]) }).collect();
            #[allow(clippy::cast_possible_truncation)]
            if self.row4col[j as usize] == NONE {
                self.col4row[i] = j;
                self.row4col[j as usize] = i as u32;
            } else {
                free.push(i as u32);
            }
        }
        free = self.reduce(free);
        self.stats.matched_early = n - free.len();
        for round in 0..MAX_ROUNDS {
            self.stats.rounds = round + 1;
            if round > 0 {
                free = self.reduce(free);
            }
            let mut next = 0;
            while next < free.len() {
                let cur = free[next];
                next += 1;
                while !self.search(cur) {
                    self.grow(cur, &mut free)?;
                }
            }
            free.clear();
            // Pricing: every row against every column.
            self.tree.reweigh(&self.v)?;
            let lists = price(self.rows, &self.tree, &self.k);
            for (i, list) in lists.into_iter().enumerate() {
                let (h, _) = *list.first()?;
                if h < self.u[i] - self.tol {
                    self.widen(i, &list, h, &mut free);
                }
            }
            if free.is_empty() {
                return Some(());
            }
        }
        None
    }

    /// Jonker and Volgenant's augmenting row reduction on the candidate
    /// pairs, twice over the free rows: a free row takes the column of its
    /// smallest reduced cost, lowering that column's dual to the row's
    /// second smallest; the row it displaces is free again. Duals only
    /// fall, so every pair stays feasible, and a row's dual is its smallest
    /// reduced cost over its list. Past a budget of N steps the rest is
    /// left to the searches. Returns the rows still free.
    fn reduce(&mut self, free: Vec<u32>) -> Vec<u32> {
        row_reduction_passes(free, self.rows.len(), |i| self.reduction_step(i as usize))
    }

    /// One step of [`Self::reduce`]: free row i takes its cheapest listed
    /// column.
    fn reduction_step(&mut self, i: usize) -> Placed {
        let (mut b1, mut b2) = ((f64::INFINITY, NONE), (f64::INFINITY, NONE));
        for &Cand { j, c } in &self.adj[i] {
            let h = c - self.v[j as usize];
            if h < b1.0 || (h == b1.0 && j < b1.1) {
                b2 = b1;
                b1 = (h, j);
            } else if h < b2.0 || (h == b2.0 && j < b2.1) {
                b2 = (h, j);
            }
        }
        let (h1, mut j1) = b1;
        if j1 == NONE {
            return Placed::Alone;
        }
        let mut i0 = self.row4col[j1 as usize];
        // With one candidate there is no second to lower to: the column is
        // taken at its own cost, the row it displaces waits for the next
        // pass.
        let lowered = b2.0.is_finite() && h1 < b2.0;
        if lowered {
            self.v[j1 as usize] -= b2.0 - h1;
        } else if i0 != NONE && b2.1 != NONE {
            // A tie: the second column instead, if that frees no row.
            j1 = b2.1;
            i0 = self.row4col[j1 as usize];
        }
        self.u[i] = if lowered { b2.0 } else { h1 };
        #[allow(clippy::cast_possible_truncation)]
        {
            self.col4row[i] = j1;
            self.row4col[j1 as usize] = i as u32;
        }
        if i0 == NONE {
            return Placed::Alone;
        }
        self.col4row[i0 as usize] = NONE;
        if lowered { Placed::Again(i0) } else { Placed::Later(i0) }
    }

    /// Row i's pricing found columns cheaper than its dual allows: they
    /// join its list, its dual drops to the new minimum `h`, and its column
    /// (no longer tight) is freed.
    fn widen(&mut self, i: usize, list: &[(f64, u32)], h: f64, free: &mut Vec<u32>) {
        self.add_candidates(i, list);
        self.u[i] = h;
        let j = self.col4row[i];
        if j != NONE {
            self.col4row[i] = NONE;
            self.row4col[j as usize] = NONE;
        }
        #[allow(clippy::cast_possible_truncation)]
        free.push(i as u32);
    }

    /// A search from `cur` found no free column: every row it reached asks
    /// for twice as many candidates, and those whose dual the new columns
    /// undercut are freed (`cur` itself is searched again).
    fn grow(&mut self, cur: u32, free: &mut Vec<u32>) -> Option<()> {
        let n = self.rows.len();
        let reached: Vec<u32> = std::iter::once(cur)
            .chain(self.touched.iter().filter_map(|&j| {
                let r = self.row4col[j as usize];
                (r != NONE && self.labels[j as usize].done).then_some(r)
            }))
            .collect();
        self.reset();
        self.tree.reweigh(&self.v)?;
        for &r in &reached {
            let r = r as usize;
            self.k[r] = (self.k[r] * 2).min(n);
            let mut list = Vec::new();
            self.tree.smallest(&self.rows[r], self.k[r], &mut list);
            let Some(&(h, _)) = list.first() else { continue };
            if h < self.u[r] - self.tol && r != cur as usize {
                self.widen(r, &list, h, free);
            } else {
                self.u[r] = self.u[r].min(h);
                self.add_candidates(r, &list);
            }
        }
        Some(())
    }

    /// Adds the columns of `list` that row i does not list yet.
    fn add_candidates(&mut self, i: usize, list: &[(f64, u32)]) {
        for &(_, j) in list {
            if !self.adj[i].iter().any(|c| c.j == j) {
                let c = cost(&self.rows[i], &self.cols[j as usize]);
                self.adj[i].push(Cand { j, c });
            }
        }
    }

    fn reset(&mut self) {
        for &j in &self.touched {
            let j = j as usize;
            self.labels[j] = Label::CLEAR;
        }
        self.touched.clear();
        self.heap.clear();
    }

    /// Relaxes row r's candidates at distance d.
    fn relax(&mut self, r: u32, d: f64) {
        let ur = self.u[r as usize];
        let (labels, v, touched, heap) = (&mut self.labels, &self.v, &mut self.touched, &mut self.heap);
        for &Cand { j, c } in &self.adj[r as usize] {
            let ju = j as usize;
            let l = &mut labels[ju];
            if l.done {
                continue;
            }
            // Reduced costs are ≥ 0 up to rounding; a rounding below 0
            // must not make a label smaller than the one popped.
            let nd = d + (c - ur - v[ju]).max(0.0);
            if nd < l.dist {
                if l.dist == f64::INFINITY {
                    touched.push(j);
                }
                l.dist = nd;
                l.pred = r;
                heap.push(Entry(nd, j));
            }
        }
        self.stats.scanned += self.adj[r as usize].len();
    }

    /// Dijkstra from free row `cur` over the candidate pairs to the nearest
    /// free column; on success the duals are updated and the path
    /// augmented. `false` (and nothing changed) if no free column is
    /// reachable.
    fn search(&mut self, cur: u32) -> bool {
        self.stats.searches += 1;
        self.relax(cur, 0.0);
        let mut finals: Vec<u32> = Vec::new();
        let (sink, min_val) = loop {
            let Some(Entry(d, j)) = self.heap.pop() else {
                return false;
            };
            let ju = j as usize;
            if self.labels[ju].done || d > self.labels[ju].dist {
                continue;
            }
            self.labels[ju].done = true;
            finals.push(j);
            let r = self.row4col[ju];
            if r == NONE {
                break (j, d);
            }
            self.relax(r, d);
        };
        // Duals: reduced costs stay ≥ 0 on every candidate pair, and 0
        // along the tree and the path.
        self.u[cur as usize] += min_val;
        for &j in &finals {
            let ju = j as usize;
            let delta = min_val - self.labels[ju].dist;
            if j != sink {
                let r = self.row4col[ju] as usize;
                self.u[r] += delta;
            }
            self.v[ju] -= delta;
        }
        let labels = &self.labels;
        augment(&mut self.row4col, &mut self.col4row, sink, cur, |j| labels[j as usize].pred);
        self.reset();
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsap;
    use crate::lsap::tests::points;
    use crate::rng::Rng;

    fn check(a: &[[f64; 3]], b: &[[f64; 3]], k: usize) -> Stats {
        let (m, st) = solve_with_candidates(a, b, vec![0.0; b.len()], k).unwrap();
        assert!(lsap::is_certified(a, b, &m, 1e-9), "{st:?}");
        let dense = lsap::solve(a, b).unwrap();
        assert!((m.cost - dense.cost).abs() <= 1e-9 * dense.cost.max(1.0), "{} vs {}", m.cost, dense.cost);
        st
    }

    #[test]
    fn as_exact_as_the_dense_solver() {
        // Random sets, a near-identity hand-over, a far translation (the
        // candidate lists start out all wrong) and grids full of ties.
        let a = points(300, 1, 20.0);
        let b = points(300, 2, 20.0);
        check(&a, &b, CANDIDATES);
        let mut r = Rng::new(3, 0);
        let near: Vec<[f64; 3]> = a.iter().map(|p| p.map(|x| x + (r.next_f64() - 0.5) * 2.0)).collect();
        check(&a, &near, CANDIDATES);
        let far: Vec<[f64; 3]> = a.iter().map(|p| [p[0] + 50.0, p[1], p[2] * 0.2 + 30.0]).collect();
        let st = check(&a, &far, CANDIDATES);
        assert!(st.rounds > 1, "pricing had nothing to add: {st:?}");
        let g: Vec<[f64; 3]> =
            (0..216).map(|k| [f64::from(k % 6), f64::from((k / 6) % 6), f64::from(k / 36)]).collect();
        let h: Vec<[f64; 3]> = g.iter().map(|p| [p[0] + 0.5, p[1] * 1.5, p[2]]).collect();
        check(&g, &h, CANDIDATES);
    }

    #[test]
    fn exact_from_any_starting_duals() {
        // Duals far from the optimum's: the lists start out wrong, and the
        // pricing must still reach the certificate.
        let a = points(250, 5, 30.0);
        let b = points(250, 6, 30.0);
        let mut r = Rng::new(7, 0);
        let v: Vec<f64> = (0..b.len()).map(|_| (r.next_f64() - 0.5) * 2000.0).collect();
        let (m, st) = solve(&a, &b, v).unwrap();
        assert!(lsap::is_certified(&a, &b, &m, 1e-9), "{st:?}");
        let dense = lsap::solve(&a, &b).unwrap();
        assert!((m.cost - dense.cost).abs() <= 1e-9 * dense.cost, "{} vs {}", m.cost, dense.cost);
    }

    #[test]
    fn lists_too_short_for_a_matching_grow() {
        // One candidate per row, and every row's nearest column is the same
        // one: the first searches cannot reach a free column.
        let a: Vec<[f64; 3]> = (0..60).map(|k| [0.0, 0.0, f64::from(k) * 0.01]).collect();
        let b: Vec<[f64; 3]> = (0..60).map(|k| [10.0 + f64::from(k), 0.0, 0.0]).collect();
        check(&a, &b, 1);
        check(&b, &a, 1);
    }

    #[test]
    fn refuses_bad_input() {
        assert!(solve(&[[0.0; 3]], &[], vec![]).is_none());
        assert!(solve(&[[f64::NAN, 0.0, 0.0]], &[[0.0; 3]], vec![0.0]).is_none());
        assert!(solve(&[[0.0; 3]], &[[0.0; 3]], vec![f64::INFINITY]).is_none());
        assert!(solve(&[[0.0; 3]], &[[0.0; 3]], vec![]).is_none());
    }
}
