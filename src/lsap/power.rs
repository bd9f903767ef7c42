//! The k smallest power distances |q − p_j|² − w_j from a query q to a
//! weighted point set, exactly, without scanning every point.
//!
//! The priced solver's pricing asks it of every row against every column
//! (the column duals as weights), and the coarse-to-fine dual estimate asks
//! the smallest of every column against the coarse rows (the c-transform).
//! A scan costs N per query, N² per round: at 16,000 vehicles most of a
//! hand-over's time. Here the points are split into a k-d tree, and a node
//! is skipped when a lower bound of every power distance in it exceeds the
//! k-th smallest found so far.
//!
//! The bound. Write h_j(q) = |q|² + s_j − 2q·p_j with s_j = |p_j|² − w_j.
//! Each node keeps a plane under its points' s: a slope g (their least
//! squares fit) and the offset c = min_j (s_j − g·p_j), so that
//! s_j ≥ g·p_j + c for every point of the node, and therefore
//! h_j(q) ≥ |q|² + c + min over the node's box of (g − 2q)·p. The weights
//! of an optimal assignment's duals make s nearly a convex function of p
//! whose gradient is twice where the point's partner lies, so for the rows
//! that matter the slope g − 2q is small and the bound tight; a bound by
//! the distance to the box alone (minus the node's largest weight) would
//! be loose by the weights' spread, which for a hand-over that travels
//! 100 m is hundreds of m² across a few metres of points.
//!
//! The result is exactly the scan's: the k smallest by (value, index),
//! ascending, each value computed by the scan's formula, and a node is
//! pruned only when its bound exceeds the k-th value by more than a margin
//! that covers the bound's rounding.

use rayon::prelude::*;

/// Points per leaf.
const LEAF: usize = 16;

/// A node: its points are `start..end` of the tree's order.
#[derive(Clone, Copy, Debug)]
struct Node {
    start: u32,
    end: u32,
    /// Children (0 for a leaf: the root is never a child).
    left: u32,
    right: u32,
    lo: [f64; 3],
    hi: [f64; 3],
}

/// The plane under a node's lifted weights: s_j ≥ g·p_j + c.
#[derive(Clone, Copy, Debug, Default)]
struct Plane {
    g: [f64; 3],
    c: f64,
}

/// A k-d tree over points, with weights that can change
/// ([`PowerTree::reweigh`]) without rebuilding it.
#[derive(Clone, Debug)]
pub struct PowerTree {
    /// Coordinates in tree order.
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// The point's index, in tree order.
    index: Vec<u32>,
    /// Weights in tree order.
    w: Vec<f64>,
    nodes: Vec<Node>,
    planes: Vec<Plane>,
    /// The margin a bound must clear to prune.
    margin: f64,
}

impl PowerTree {
    /// A tree over `points` with weights `w` (one each). `None` when the
    /// sizes differ, there are no points, or a value is not finite.
    #[must_use]
    pub fn new(points: &[[f64; 3]], w: &[f64]) -> Option<PowerTree> {
        if points.is_empty() || points.len() != w.len() || points.len() >= u32::MAX as usize {
            return None;
        }
        if points.iter().flatten().chain(w).any(|v| !v.is_finite()) {
            return None;
        }
        #[allow(clippy::cast_possible_truncation)]
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF + 2);
        build(points, &mut order, 0, &mut nodes);
        let mut t = PowerTree {
            x: order.iter().map(|&i| points[i as usize][0]).collect(),
            y: order.iter().map(|&i| points[i as usize][1]).collect(),
            z: order.iter().map(|&i| points[i as usize][2]).collect(),
            index: order,
            w: vec![0.0; points.len()],
            planes: vec![Plane::default(); nodes.len()],
            nodes,
            margin: 0.0,
        };
        t.reweigh(w)?;
        Some(t)
    }

    /// New weights (by point index), the tree kept. `None` on a wrong size
    /// or a value that is not finite.
    pub fn reweigh(&mut self, w: &[f64]) -> Option<()> {
        if w.len() != self.index.len() || w.iter().any(|v| !v.is_finite()) {
            return None;
        }
        for (k, &i) in self.index.iter().enumerate() {
            self.w[k] = w[i as usize];
        }
        let extent = self.x.iter().chain(&self.y).chain(&self.z).fold(1.0f64, |m, v| m.max(v.abs()));
        let spread = self.w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // Every term of a bound or a value is at most a few times
        // extent² + spread; their rounding, a few ulps of that.
        self.margin = 1e-10 * (extent * extent + spread);
        let planes: Vec<Plane> = (0..self.nodes.len()).into_par_iter().map(|k| self.plane(&self.nodes[k])).collect();
        self.planes = planes;
        Some(())
    }

    /// The lifted weight s = |p|² − w of the point at tree position k.
    fn lifted(&self, k: usize) -> f64 {
        let (x, y, z) = (self.x[k], self.y[k], self.z[k]);
        x * x + y * y + z * z - self.w[k]
    }

    /// The plane under a node's lifted weights: the least-squares slope
    /// (ridge-regularised, so that a flat node gets a flat slope in its
    /// thin direction), the offset its smallest residual.
    fn plane(&self, n: &Node) -> Plane {
        let (a, b) = (n.start as usize, n.end as usize);
        #[allow(clippy::cast_precision_loss)]
        let len = (b - a) as f64;
        let mut mean = [0.0; 4];
        for k in a..b {
            mean[0] += self.x[k];
            mean[1] += self.y[k];
            mean[2] += self.z[k];
            mean[3] += self.lifted(k);
        }
        let mean = mean.map(|m| m / len);
        let mut cov = [[0.0; 3]; 3];
        let mut cross = [0.0; 3];
        for k in a..b {
            let d = [self.x[k] - mean[0], self.y[k] - mean[1], self.z[k] - mean[2]];
            let ds = self.lifted(k) - mean[3];
            for r in 0..3 {
                cross[r] += d[r] * ds;
                for c in 0..3 {
                    cov[r][c] += d[r] * d[c];
                }
            }
        }
        let size: f64 = (0..3).map(|d| n.hi[d] - n.lo[d]).fold(0.0, f64::max);
        let ridge = 1e-6 * len * size * size + 1e-300;
        for (d, row) in cov.iter_mut().enumerate() {
            row[d] += ridge;
        }
        let g = solve3(cov, cross).unwrap_or([0.0; 3]);
        let mut c = f64::INFINITY;
        for k in a..b {
            let r = self.lifted(k) - (g[0] * self.x[k] + g[1] * self.y[k] + g[2] * self.z[k]);
            c = c.min(r);
        }
        Plane { g, c }
    }

    /// The `k` smallest |q − p_j|² − w_j, ascending by (value, index), into
    /// `out`: exactly the k first of a scan over every point in index order
    /// that keeps the smallest by (value, index).
    pub fn smallest(&self, q: &[f64; 3], k: usize, out: &mut Vec<(f64, u32)>) {
        out.clear();
        let k = k.min(self.index.len());
        if k == 0 {
            return;
        }
        let q2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
        let mut worst = f64::INFINITY;
        // Depth first, the nearer child first; a stack of (node, bound).
        let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
        stack.push((0, f64::NEG_INFINITY));
        while let Some((id, bound)) = stack.pop() {
            if bound > worst + self.margin {
                continue;
            }
            let n = &self.nodes[id as usize];
            if n.left == 0 {
                for j in n.start as usize..n.end as usize {
                    let d = [q[0] - self.x[j], q[1] - self.y[j], q[2] - self.z[j]];
                    let h = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - self.w[j];
                    if h <= worst {
                        push(out, k, &mut worst, h, self.index[j]);
                    }
                }
                continue;
            }
            let (l, r) = (n.left, n.right);
            let (bl, br) = (self.bound(l, q, q2), self.bound(r, q, q2));
            // The nearer one popped first.
            if bl <= br {
                stack.push((r, br));
                stack.push((l, bl));
            } else {
                stack.push((l, bl));
                stack.push((r, br));
            }
        }
    }

    /// A lower bound of every power distance from q into node `id`.
    fn bound(&self, id: u32, q: &[f64; 3], q2: f64) -> f64 {
        let n = &self.nodes[id as usize];
        let p = &self.planes[id as usize];
        let mut b = q2 + p.c;
        for ((g, qd), (lo, hi)) in p.g.iter().zip(q).zip(n.lo.iter().zip(&n.hi)) {
            let s = g - 2.0 * qd;
            b += (s * lo).min(s * hi);
        }
        b
    }
}

/// Inserts (h, j) into the ascending list of the k smallest by (value,
/// index); `worst` becomes the k-th value once the list is full.
fn push(out: &mut Vec<(f64, u32)>, k: usize, worst: &mut f64, h: f64, j: u32) {
    let at = out.partition_point(|p| p.0 < h || (p.0 == h && p.1 < j));
    if at < k {
        if out.len() == k {
            out.pop();
        }
        out.insert(at, (h, j));
        if out.len() == k {
            *worst = out[k - 1].0;
        }
    }
}

/// Splits `order[..]` (positions `base..` of the tree's order) at the median
/// of its widest axis, recursively; returns the node's id.
fn build(points: &[[f64; 3]], order: &mut [u32], base: usize, nodes: &mut Vec<Node>) -> u32 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in order.iter() {
        for d in 0..3 {
            lo[d] = lo[d].min(points[i as usize][d]);
            hi[d] = hi[d].max(points[i as usize][d]);
        }
    }
    #[allow(clippy::cast_possible_truncation)]
    let id = nodes.len() as u32;
    #[allow(clippy::cast_possible_truncation)]
    nodes.push(Node { start: base as u32, end: (base + order.len()) as u32, left: 0, right: 0, lo, hi });
    if order.len() <= LEAF {
        return id;
    }
    let axis = (0..3).fold(0, |a, d| if hi[d] - lo[d] > hi[a] - lo[a] { d } else { a });
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        points[a as usize][axis].total_cmp(&points[b as usize][axis]).then(a.cmp(&b))
    });
    let (left, right) = order.split_at_mut(mid);
    let l = build(points, left, base, nodes);
    let r = build(points, right, base + mid, nodes);
    nodes[id as usize].left = l;
    nodes[id as usize].right = r;
    id
}

/// Solves the 3×3 system m x = r (nalgebra's LU); `None` when it is
/// singular or the answer is not finite.
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let m = crate::math::Mat3::from_fn(|i, j| m[i][j]);
    let x = m.lu().solve(&crate::math::Vec3::from(r))?;
    x.iter().all(|v| v.is_finite()).then(|| x.into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The scan the tree replaces.
    fn scan(q: &[f64; 3], p: &[[f64; 3]], w: &[f64], k: usize) -> Vec<(f64, u32)> {
        let mut out = vec![];
        let mut worst = f64::INFINITY;
        for (j, b) in p.iter().enumerate() {
            let d = [q[0] - b[0], q[1] - b[1], q[2] - b[2]];
            let h = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - w[j];
            if h <= worst {
                #[allow(clippy::cast_possible_truncation)]
                push(&mut out, k.min(p.len()), &mut worst, h, j as u32);
            }
        }
        out
    }

    fn cloud(n: usize, seed: u64, scale: f64) -> Vec<[f64; 3]> {
        let mut r = Rng::new(seed, 1);
        (0..n).map(|_| [scale * r.next_f64(), scale * r.next_f64(), scale * r.next_f64()]).collect()
    }

    #[test]
    fn it_finds_what_the_scan_finds() {
        // Zero weights (plain k nearest), random weights, weights like an
        // assignment's duals (a far translation: w = |p|² − 2 p·t + noise),
        // a flat grid (every point at one height) with ties everywhere.
        let p = cloud(2000, 3, 50.0);
        let mut r = Rng::new(5, 2);
        let zero = vec![0.0; p.len()];
        let random: Vec<f64> = p.iter().map(|_| 400.0 * r.next_f64()).collect();
        let t = [120.0, -40.0, 30.0];
        let duals: Vec<f64> =
            p.iter().map(|b| 2.0 * (b[0] * t[0] + b[1] * t[1] + b[2] * t[2]) + 3.0 * r.next_f64()).collect();
        let mut grid = vec![];
        for i in 0..40 {
            for j in 0..40 {
                grid.push([2.0 * f64::from(i), 2.0 * f64::from(j), 5.0]);
            }
        }
        let grid_w = vec![1.0; grid.len()];
        let queries = cloud(200, 7, 60.0);
        for (pts, w) in [(&p, &zero), (&p, &random), (&p, &duals), (&grid, &grid_w)] {
            let tree = PowerTree::new(pts, w).unwrap();
            let mut out = vec![];
            for k in [1, 3, 12, 100] {
                for q in queries.iter().chain(pts.iter().take(50)) {
                    tree.smallest(q, k, &mut out);
                    assert_eq!(out, scan(q, pts, w, k), "k {k} q {q:?}");
                }
            }
        }
    }

    #[test]
    fn new_weights_give_the_new_answer() {
        let p = cloud(500, 11, 20.0);
        let w0 = vec![0.0; p.len()];
        let mut r = Rng::new(13, 4);
        let w1: Vec<f64> = p.iter().map(|_| 100.0 * r.next_f64()).collect();
        let mut tree = PowerTree::new(&p, &w0).unwrap();
        tree.reweigh(&w1).unwrap();
        let mut out = vec![];
        for q in cloud(50, 17, 25.0) {
            tree.smallest(&q, 5, &mut out);
            assert_eq!(out, scan(&q, &p, &w1, 5));
        }
        assert!(tree.reweigh(&w1[1..]).is_none());
        assert!(PowerTree::new(&p, &w1[1..]).is_none());
        assert!(PowerTree::new(&[], &[]).is_none());
        assert!(PowerTree::new(&[[f64::NAN, 0.0, 0.0]], &[0.0]).is_none());
    }
}
