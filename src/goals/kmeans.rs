//! Lloyd's k-means, exact, accelerated with Hamerly's bounds and a k-d tree
//! over the centres; k-means++ seeding; the paper's adjusted update (eq. 3)
//! for the viewpoint optimisation.
//!
//! Every iteration is an assignment step (each point to its nearest centre)
//! and an update step. The bounds only skip distance computations that
//! cannot change an assignment, so the result is Lloyd's, point for point.
//! Work is split over threads by point, and every sum is taken in point
//! order, so the result does not depend on the number of threads.

use rayon::prelude::*;

use crate::geom::kdtree::{KdTree, Nearest2, d2, spatial_order};
use crate::rng::Rng;

/// Points per parallel task.
const CHUNK: usize = 2048;

/// Neighbours listed per centre for the local re-assignment (see [`local2`]).
const NEIGHBOURS: usize = 16;

/// The largest coordinate clustered, m: squared distances of points this
/// far apart stay finite (and far beyond any show's 100 km).
pub const MAX_COORDINATE: f64 = 1e150;

/// How the update step moves a centre.
#[derive(Clone, Copy, Debug)]
pub enum Update<'a, const K: usize> {
    /// To the mean of its points (Lloyd); an empty cluster is re-seeded at
    /// the point farthest from its centre.
    Mean,
    /// Eq. (3): `(Σ x + c·g0) / (|X_i| + c)`, anchored to `anchors` with
    /// weight `c` ≥ 0; an empty cluster stays where it is.
    Anchored {
        /// The initial centres g0.
        anchors: &'a [[f64; K]],
        /// The weight c.
        c: f64,
    },
}

/// When to stop.
#[derive(Clone, Copy, Debug)]
pub struct Stop {
    /// Iterations at most.
    pub max_iterations: usize,
    /// Stop when the objective falls by less than this fraction in one
    /// iteration (0: only on convergence or the cap).
    pub tolerance: f64,
    /// Stop when no centre moves farther than this in one iteration (0:
    /// only on convergence or the cap).
    pub min_drift: f64,
}

/// The result.
#[derive(Clone, Debug)]
pub struct Clustering<const K: usize> {
    /// The centres.
    pub centres: Vec<[f64; K]>,
    /// Each point's centre (nearest, with ties to the lower index).
    pub assign: Vec<u32>,
    /// Iterations run (assignment + update).
    pub iterations: usize,
    /// Σ |x − c(x)|², the within-cluster sum of squares (eq. 16).
    pub inertia: f64,
    /// The objective minimised: the inertia, plus c·Σ|g0 − g|² for the
    /// anchored update (eq. 1).
    pub objective: f64,
    /// The objective after each iteration's update step.
    pub history: Vec<f64>,
    /// Whether the assignment stopped changing.
    pub converged: bool,
}

/// Per-point state of Hamerly's algorithm.
#[derive(Clone, Copy)]
struct Bound {
    /// Upper bound on the distance to the assigned centre.
    upper: f64,
    /// Lower bound on the distance to every other centre.
    lower: f64,
    /// The second-nearest centre at the last exact search (`u32::MAX`:
    /// none known).
    second: u32,
}

/// Each centre's nearest other centres, for [`local2`]: row `i` of `list`
/// holds (distance, index) of up to `m` others, ascending; every centre not
/// in a row is at least as far as its last entry. The distances are those
/// when the rows were made; centres moved since by at most `slack / 2`
/// each, so any distance now is within `slack` of the listed one.
struct Neighbours {
    m: usize,
    list: Vec<(f64, u32)>,
    /// Whether a row holds every other centre.
    complete: bool,
    /// Twice the largest distance a centre can have moved since.
    slack: f64,
}

impl Neighbours {
    fn new<const K: usize>(tree: &KdTree<K>, centres: &[[f64; K]]) -> Neighbours {
        let k = centres.len();
        let m = NEIGHBOURS.min(k.saturating_sub(1));
        // Every row holds exactly m: the m + 1 nearest less the centre
        // itself (or, where centres coincide, the first m of them).
        let mut list = vec![(0.0, 0u32); k * m];
        if m > 0 {
            list.par_chunks_mut(m).zip(centres.par_iter()).enumerate().for_each_init(
                Vec::new,
                |found, (i, (row, c))| {
                    tree.nearest_k(c, m + 1, found);
                    #[allow(clippy::cast_possible_truncation)]
                    let me = i as u32;
                    for (r, &(d, j)) in row.iter_mut().zip(found.iter().filter(|e| e.1 != me)) {
                        *r = (d.sqrt(), j);
                    }
                },
            );
        }
        Neighbours { m, list, complete: m + 1 == k, slack: 0.0 }
    }
}

/// The two nearest centres of `p` found among the neighbours of its own
/// centre `a`, exactly what [`KdTree::nearest2`] gives, or `None` where the
/// neighbour list does not reach far enough (the tree then answers).
///
/// With `s` another centre, the second-nearest distance is at most
/// `t = max(|p − a|, |p − s|)`, so both nearest centres lie within `|p − a| + t`
/// of `a` (triangle inequality); a row that reaches beyond that (allowing
/// for the centres' moves since it was made) holds them.
#[inline]
fn local2<const K: usize>(p: &[f64; K], a: u32, s: u32, centres: &[[f64; K]], nb: &Neighbours) -> Option<Nearest2> {
    if s == u32::MAX || s == a || nb.m == 0 {
        return None;
    }
    let da = d2(&centres[a as usize], p);
    let ds = d2(&centres[s as usize], p);
    // A little slack for rounding: a candidate too many costs nothing.
    let reach = (da.sqrt() + da.max(ds).sqrt()) * (1.0 + 1e-9) + 1e-12;
    let mut best = Nearest2::NONE;
    best.offer(a, da);
    best.offer(s, ds);
    let row = &nb.list[a as usize * nb.m..(a as usize + 1) * nb.m];
    for &(dist, j) in row {
        if dist - nb.slack > reach {
            return Some(best);
        }
        if j != s {
            best.offer(j, d2(&centres[j as usize], p));
        }
    }
    nb.complete.then_some(best)
}

/// The squared distance from `p` to its nearest centre, found among the
/// neighbours of centre `c` (at squared distance `d` from `p`), or `None`
/// where the neighbour row does not reach far enough (the tree then
/// answers).
///
/// The nearest centre is no farther from `p` than `c`, so it lies within
/// `2·|p − c|` of `c` (triangle inequality): a row that reaches beyond that
/// holds it. The value is the minimum of the same squared distances the
/// tree would compare, so the same bits.
#[inline]
fn local1<const K: usize>(p: &[f64; K], c: u32, d: f64, centres: &[[f64; K]], nb: &Neighbours) -> Option<f64> {
    if nb.m == 0 || !d.is_finite() {
        return None;
    }
    // A little slack for rounding: a candidate too many costs nothing.
    let reach = 2.0 * d.sqrt() * (1.0 + 1e-9) + 1e-12;
    let mut best = d;
    for &(dist, j) in &nb.list[c as usize * nb.m..(c as usize + 1) * nb.m] {
        if dist - nb.slack > reach {
            return Some(best);
        }
        best = best.min(d2(p, &centres[j as usize]));
    }
    nb.complete.then_some(best)
}

/// The sum of `f(i)` over `0..n`, in a fixed order whatever the threads.
fn ordered_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let parts: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum::<f64>())
        .collect();
    parts.iter().sum()
}

/// k-means++ seeding (Arthur and Vassilvitskii): `k` centres chosen among
/// the points, each with probability proportional to its squared distance
/// to the centres already chosen. Fewer points than `k` repeat the last.
#[must_use]
pub fn kmeans_pp<const K: usize>(points: &[[f64; K]], k: usize, rng: &mut Rng) -> Vec<[f64; K]> {
    kmeans_pp_from(points, vec![], k, rng)
}

/// Points per block of the k-means++ seeding: blocks of points close in
/// space, each with the sum and the largest of its points' squared
/// distances, so that a new centre updates only the blocks it can reach and
/// a draw walks blocks before points.
const PP_BLOCK: usize = 256;

/// Prefix sums of non-negative values with point updates (a Fenwick tree):
/// the k-means++ draw in O(log n).
struct Fenwick {
    tree: Vec<f64>,
}

impl Fenwick {
    fn new(values: &[f64]) -> Fenwick {
        let n = values.len();
        let mut tree = vec![0.0; n + 1];
        for (i, v) in values.iter().enumerate() {
            tree[i + 1] += v;
            let j = (i + 1) + ((i + 1) & (i + 1).wrapping_neg());
            if j <= n {
                let t = tree[i + 1];
                tree[j] += t;
            }
        }
        Fenwick { tree }
    }

    fn add(&mut self, i: usize, delta: f64) {
        let mut j = i + 1;
        while j < self.tree.len() {
            self.tree[j] += delta;
            j += j & j.wrapping_neg();
        }
    }

    fn total(&self) -> f64 {
        let mut j = self.tree.len() - 1;
        let mut s = 0.0;
        while j > 0 {
            s += self.tree[j];
            j &= j - 1;
        }
        s
    }

    /// The first index whose running sum exceeds `target` (the last one if
    /// none does).
    fn find(&self, target: f64) -> usize {
        let n = self.tree.len() - 1;
        let mut pos = 0;
        let mut rest = target;
        let mut step = n.next_power_of_two();
        while step > 0 {
            let next = pos + step;
            if next <= n && self.tree[next] <= rest {
                pos = next;
                rest -= self.tree[next];
            }
            step >>= 1;
        }
        pos.min(n - 1)
    }
}

/// k-means++ continued from centres already placed, up to `k` in all.
///
/// Exact k-means++ (each centre drawn among the points with probability
/// proportional to its squared distance to the nearest centre so far, the
/// points taken in their order), in about O(n log n) per pass over the
/// space rather than O(n·k): the draw descends prefix sums, and a new
/// centre updates only the points of blocks (compact in space) whose box
/// comes nearer to it than their farthest point's distance. Every step is
/// sequential in a fixed order, so the result does not depend on the
/// number of threads.
#[must_use]
pub fn kmeans_pp_from<const K: usize>(
    points: &[[f64; K]],
    mut centres: Vec<[f64; K]>,
    k: usize,
    rng: &mut Rng,
) -> Vec<[f64; K]> {
    let n = points.len();
    if n == 0 || centres.len() >= k {
        centres.resize(k, [0.0; K]);
        return centres;
    }
    if centres.is_empty() {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
        let first = ((rng.next_f64() * n as f64) as usize).min(n - 1);
        centres.push(points[first]);
    }
    let tree = KdTree::new(&centres);
    let mut dist: Vec<f64> = points.par_iter().map(|p| tree.nearest_from(p, None).1).collect();
    // Blocks of points close in space, with their boxes and the largest
    // distance in each.
    let order = spatial_order(points);
    let blocks: Vec<&[u32]> = order.chunks(PP_BLOCK).collect();
    let boxes: Vec<([f64; K], [f64; K])> = blocks
        .iter()
        .map(|b| {
            let mut lo = [f64::INFINITY; K];
            let mut hi = [f64::NEG_INFINITY; K];
            for &i in *b {
                let p = &points[i as usize];
                for d in 0..K {
                    lo[d] = lo[d].min(p[d]);
                    hi[d] = hi[d].max(p[d]);
                }
            }
            (lo, hi)
        })
        .collect();
    let farthest = |dist: &[f64], b: &[u32]| b.iter().map(|&i| dist[i as usize]).fold(0.0, f64::max);
    let far: Vec<f64> = blocks.iter().map(|b| farthest(&dist, b)).collect();
    let mut reach = BlockTree::new(&boxes, far);
    let mut sums = Fenwick::new(&dist);
    let mut visit = Vec::new();
    while centres.len() < k {
        let total = sums.total();
        let pick = if total > 0.0 && total.is_finite() {
            let i = sums.find(rng.next_f64() * total);
            // Rounding in the sums may land on a point that is a centre:
            // the nearest one after it (or before) that is not.
            if dist[i] > 0.0 { i } else { (i..n).chain((0..i).rev()).find(|&j| dist[j] > 0.0).unwrap_or(i) }
        } else {
            // Every point is already a centre: repeat.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
            let i = ((rng.next_f64() * n as f64) as usize).min(n - 1);
            i
        };
        let c = points[pick];
        centres.push(c);
        // The blocks the new centre can bring a point nearer in, in
        // their order (the sums' updates, and so their rounding, in the
        // order of a scan of every block).
        reach.reached(&c, &mut visit);
        for &b in &visit {
            for &i in blocks[b] {
                let i = i as usize;
                let nd = d2(&points[i], &c);
                if nd < dist[i] {
                    sums.add(i, nd - dist[i]);
                    dist[i] = nd;
                }
            }
            reach.set_far(b, farthest(&dist, blocks[b]));
        }
    }
    centres
}

/// The k-means++ seeding's blocks in a binary tree over their order: each
/// node holds the box of its blocks and the largest squared distance of
/// their points to the centres so far, so that a new centre passes over a
/// whole subtree whose box is no nearer than that distance (no point of it
/// comes nearer to the new centre than to its own) instead of testing each
/// of its blocks. A block's box lies in its ancestors' boxes, so the gap to
/// an ancestor's box is at most the block's, in floating point too (the
/// same monotone operations): the blocks left are exactly those a test of
/// every block leaves, in the same order, and the seeding is the same bit
/// for bit, in O(log) per centre where it reaches few blocks instead of
/// O(blocks).
struct BlockTree<const K: usize> {
    /// Leaves from `size` on (block b at `size + b`), padded to a power of
    /// two with empty boxes.
    size: usize,
    lo: Vec<[f64; K]>,
    hi: Vec<[f64; K]>,
    far: Vec<f64>,
    stack: Vec<usize>,
}

impl<const K: usize> BlockTree<K> {
    fn new(boxes: &[([f64; K], [f64; K])], far: Vec<f64>) -> BlockTree<K> {
        let size = boxes.len().next_power_of_two();
        let mut t = BlockTree {
            size,
            lo: vec![[f64::INFINITY; K]; 2 * size],
            hi: vec![[f64::NEG_INFINITY; K]; 2 * size],
            far: vec![0.0; 2 * size],
            stack: Vec::new(),
        };
        for (b, ((lo, hi), f)) in boxes.iter().zip(far).enumerate() {
            t.lo[size + b] = *lo;
            t.hi[size + b] = *hi;
            t.far[size + b] = f;
        }
        for v in (1..size).rev() {
            let (l, r) = (2 * v, 2 * v + 1);
            for d in 0..K {
                t.lo[v][d] = t.lo[l][d].min(t.lo[r][d]);
                t.hi[v][d] = t.hi[l][d].max(t.hi[r][d]);
            }
            t.far[v] = t.far[l].max(t.far[r]);
        }
        t
    }

    /// The squared distance from `c` to node `v`'s box (the block scan's
    /// arithmetic; an empty box is infinitely far).
    #[inline]
    fn gap(&self, v: usize, c: &[f64; K]) -> f64 {
        let (lo, hi) = (&self.lo[v], &self.hi[v]);
        let mut gap = 0.0;
        for ((l, h), x) in lo.iter().zip(hi).zip(c) {
            let e = (l - x).max(x - h).max(0.0);
            gap += e * e;
        }
        gap
    }

    /// The blocks whose box comes nearer to `c` than their farthest
    /// point's distance, in increasing order, into `out`.
    fn reached(&mut self, c: &[f64; K], out: &mut Vec<usize>) {
        out.clear();
        let mut stack = std::mem::take(&mut self.stack);
        stack.clear();
        stack.push(1);
        while let Some(v) = stack.pop() {
            // No point of the node's blocks comes nearer than the gap:
            // none of them is nearer to `c` than to its centre.
            if self.gap(v, c) >= self.far[v] {
                continue;
            }
            if v >= self.size {
                out.push(v - self.size);
            } else {
                // The right child below the left: the left's blocks first.
                stack.push(2 * v + 1);
                stack.push(2 * v);
            }
        }
        self.stack = stack;
    }

    /// Block `b`'s largest distance is now `f` (never larger than before).
    fn set_far(&mut self, b: usize, f: f64) {
        let mut v = self.size + b;
        self.far[v] = f;
        while v > 1 {
            v /= 2;
            self.far[v] = self.far[2 * v].max(self.far[2 * v + 1]);
        }
    }
}

/// Runs Lloyd's algorithm from `init` (one centre per cluster).
#[must_use]
pub fn lloyd<const K: usize>(
    points: &[[f64; K]],
    init: Vec<[f64; K]>,
    update: Update<'_, K>,
    stop: Stop,
) -> Clustering<K> {
    lloyd_until(points, init, update, stop, None)
}

/// [`lloyd`], which also stops before an iteration once `progress` is
/// cancelled (the result is then of the iterations run, and not converged).
#[must_use]
pub fn lloyd_until<const K: usize>(
    points: &[[f64; K]],
    init: Vec<[f64; K]>,
    update: Update<'_, K>,
    stop: Stop,
    progress: Option<&crate::progress::Progress>,
) -> Clustering<K> {
    lloyd_hinted(points, init, None, update, stop, progress)
}

/// [`lloyd_until`] whose initial assignment starts from `hint`: per point,
/// a centre it is likely nearest to (such as the assignment of the frame
/// before, moved with the shape). A point's two nearest centres are then
/// looked for among its hint's nearest centres first, the k-d tree
/// answering where those do not reach; the assignment, and so the whole
/// result, is the same whatever the hint holds (indices out of range are
/// ignored), only faster for a good one.
#[must_use]
#[allow(clippy::too_many_lines)]
pub fn lloyd_hinted<const K: usize>(
    points: &[[f64; K]],
    init: Vec<[f64; K]>,
    hint: Option<&[u32]>,
    update: Update<'_, K>,
    stop: Stop,
    progress: Option<&crate::progress::Progress>,
) -> Clustering<K> {
    let k = init.len();
    let n = points.len();
    let mut centres = init;
    let mut assign = vec![0u32; n];
    let mut bounds = vec![Bound { upper: 0.0, lower: 0.0, second: u32::MAX }; n];
    let mut history = Vec::new();
    let mut converged = false;
    if k == 0 || n == 0 {
        return Clustering { centres, assign, iterations: 0, inertia: 0.0, objective: 0.0, history, converged: true };
    }
    // A squared distance must be a finite number for the nearest centre to
    // exist (a point at 1e200 m has none): such input is not clustered, and
    // the result says so (not converged, infinite inertia) instead of
    // indexing with "no centre".
    if !points.iter().chain(&centres).flatten().all(|x| x.abs() < MAX_COORDINATE) {
        return Clustering {
            centres,
            assign,
            iterations: 0,
            inertia: f64::INFINITY,
            objective: f64::INFINITY,
            history,
            converged: false,
        };
    }
    // The neighbour rows, kept while the centres move little: made again
    // once they may have moved a quarter of the mean half gap. A hinted
    // start makes them for the initial centres, and the first iteration
    // keeps them (with the centres' moves as slack).
    let mut nb: Option<Neighbours> = None;
    // Initial assignment: exact two nearest centres.
    {
        let tree = KdTree::new(&centres);
        let hint = hint.filter(|_| k > 1);
        if hint.is_some() {
            nb = Some(Neighbours::new(&tree, &centres));
        }
        let rows = nb.as_ref();
        let centres = &centres;
        assign.par_chunks_mut(CHUNK).zip(bounds.par_chunks_mut(CHUNK)).enumerate().for_each(|(c, (a, b))| {
            for (j, (ai, bi)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
                let p = &points[c * CHUNK + j];
                // The hint and its nearest other centre: the two nearest
                // lie within reach of the hint's row, or the tree answers.
                let local = hint.and_then(|h| h.get(c * CHUNK + j)).zip(rows).and_then(|(&h, nb)| {
                    let s = nb.list.get((h as usize).checked_mul(nb.m)?)?.1;
                    local2(p, h, s, centres, nb)
                });
                let nn = local.unwrap_or_else(|| tree.nearest2(p));
                *ai = nn.first;
                *bi = Bound { upper: nn.d1.sqrt(), lower: nn.d2.sqrt(), second: nn.second };
            }
        });
    }
    let mut iterations = 0;
    let mut previous = f64::INFINITY;
    let mut half_gap = vec![0.0; k];
    loop {
        if iterations >= stop.max_iterations || progress.is_some_and(crate::progress::Progress::is_cancelled) {
            break;
        }
        iterations += 1;
        // Update step: sums in point order.
        let mut sums = vec![[0.0; K]; k];
        let mut counts = vec![0usize; k];
        for (p, &a) in points.iter().zip(&assign) {
            let s = &mut sums[a as usize];
            for d in 0..K {
                s[d] += p[d];
            }
            counts[a as usize] += 1;
        }
        let old = centres.clone();
        for i in 0..k {
            match update {
                Update::Mean => {
                    if counts[i] > 0 {
                        #[allow(clippy::cast_precision_loss)]
                        let m = counts[i] as f64;
                        centres[i] = sums[i].map(|s| s / m);
                    }
                }
                Update::Anchored { anchors, c } => {
                    #[allow(clippy::cast_precision_loss)]
                    let m = counts[i] as f64 + c;
                    if m > 0.0 {
                        let g0 = anchors[i];
                        let mut g = [0.0; K];
                        for d in 0..K {
                            g[d] = (sums[i][d] + c * g0[d]) / m;
                        }
                        centres[i] = g;
                    }
                }
            }
        }
        // Empty clusters (Lloyd only): re-seed at the points farthest from
        // their centres, in a fixed order.
        let mut reseeded = false;
        if matches!(update, Update::Mean) {
            let empty: Vec<usize> = (0..k).filter(|&i| counts[i] == 0).collect();
            if !empty.is_empty() {
                let mut far: Vec<(f64, usize)> =
                    (0..n).map(|j| (d2(&points[j], &centres[assign[j] as usize]), j)).collect();
                far.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                let mut taken = 0;
                for &e in &empty {
                    // Take a point whose cluster keeps at least one other.
                    while taken < far.len() {
                        let (_, j) = far[taken];
                        taken += 1;
                        let a = assign[j] as usize;
                        if counts[a] > 1 {
                            counts[a] -= 1;
                            counts[e] = 1;
                            centres[e] = points[j];
                            #[allow(clippy::cast_possible_truncation)]
                            {
                                assign[j] = e as u32;
                            }
                            bounds[j] = Bound { upper: 0.0, lower: 0.0, second: u32::MAX };
                            reseeded = true;
                            break;
                        }
                    }
                }
                if reseeded {
                    // Re-seeding moved points between clusters: means again.
                    let mut sums = vec![[0.0; K]; k];
                    let mut counts = vec![0usize; k];
                    for (p, &a) in points.iter().zip(&assign) {
                        for d in 0..K {
                            sums[a as usize][d] += p[d];
                        }
                        counts[a as usize] += 1;
                    }
                    for i in 0..k {
                        if counts[i] > 0 {
                            #[allow(clippy::cast_precision_loss)]
                            let m = counts[i] as f64;
                            centres[i] = sums[i].map(|s| s / m);
                        }
                    }
                }
            }
        }
        let objective = objective_of(points, &assign, &centres, update);
        history.push(objective);
        // Drifts, and the largest two (a point's own centre is excluded
        // from its lower bound's drift).
        let drift: Vec<f64> = (0..k).map(|i| d2(&old[i], &centres[i]).sqrt()).collect();
        let (mut m1, mut m1i, mut m2) = (0.0f64, usize::MAX, 0.0f64);
        for (i, &d) in drift.iter().enumerate() {
            if d > m1 {
                m2 = m1;
                m1 = d;
                m1i = i;
            } else if d > m2 {
                m2 = d;
            }
        }
        if m1 == 0.0 && !reseeded {
            converged = true;
            break;
        }
        let settled = m1 < stop.min_drift && !reseeded;
        // Assignment step with bounds.
        let tree = KdTree::new(&centres);
        half_gap.par_iter_mut().zip(&centres).for_each(|(h, c)| *h = tree.nearest2(c).d2.sqrt() / 2.0);
        #[allow(clippy::cast_precision_loss)]
        let keep = half_gap.iter().sum::<f64>() / k as f64 / 4.0;
        match nb.as_mut() {
            Some(old) if !reseeded && old.slack + 2.0 * m1 <= 2.0 * keep => old.slack += 2.0 * m1,
            _ => nb = Some(Neighbours::new(&tree, &centres)),
        }
        let Some(rows) = nb.as_ref() else { break };
        let changed: usize = assign
            .par_chunks_mut(CHUNK)
            .zip(bounds.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (a, b))| {
                let mut changed = 0;
                for (j, (ai, bi)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
                    let own = *ai as usize;
                    bi.upper += drift[own];
                    bi.lower -= if own == m1i { m2 } else { m1 };
                    let limit = half_gap[own].max(bi.lower);
                    if bi.upper <= limit {
                        continue;
                    }
                    let p = &points[c * CHUNK + j];
                    bi.upper = d2(p, &centres[own]).sqrt();
                    if bi.upper <= limit {
                        continue;
                    }
                    let nn = local2(p, *ai, bi.second, &centres, rows).unwrap_or_else(|| tree.nearest2(p));
                    if nn.first != *ai {
                        changed += 1;
                    }
                    *ai = nn.first;
                    *bi = Bound { upper: nn.d1.sqrt(), lower: nn.d2.sqrt(), second: nn.second };
                }
                changed
            })
            .sum();
        if changed == 0 && !reseeded {
            // The centres are the update of this assignment: a fixed point.
            converged = true;
            break;
        }
        if settled
            || (stop.tolerance > 0.0
                && previous.is_finite()
                && previous - objective <= stop.tolerance * objective.abs())
        {
            break;
        }
        previous = objective;
    }
    // `assign` is exact for the final centres: the last assignment step
    // ran against them (bounds only skip points whose centre cannot change).
    let inertia = ordered_sum(n, |j| d2(&points[j], &centres[assign[j] as usize]));
    let objective = objective_of(points, &assign, &centres, update);
    Clustering { centres, assign, iterations, inertia, objective, history, converged }
}

/// Σ over points of the squared distance to the nearest centre (eq. 16):
/// what [`lloyd`] with no iteration gives as its inertia, bit for bit, with
/// a one-nearest search. `hint` (per point, a centre it is likely nearest
/// to, such as an earlier assignment) makes the search shorter; it never
/// changes the result.
#[must_use]
pub fn inertia<const K: usize>(points: &[[f64; K]], centres: &[[f64; K]], hint: Option<&[u32]>) -> f64 {
    if centres.is_empty() || points.is_empty() {
        return 0.0;
    }
    let tree = KdTree::new(centres);
    // Each centre's nearest others: a point's nearest centre is looked for
    // among its hint's first (no farther from the hint than twice the
    // point's distance to it); a point nearer its hint than half the way to
    // the hint's nearest other centre needs no other distance (Elkan's
    // lemma). The tree answers where a row does not reach.
    let rows = match hint {
        Some(_) if centres.len() > 1 => Some(Neighbours::new(&tree, centres)),
        _ => None,
    };
    ordered_sum(points.len(), |j| {
        let p = &points[j];
        let h = hint
            .and_then(|h| h.get(j))
            .filter(|&&c| (c as usize) < centres.len())
            .map(|&c| (c, d2(&centres[c as usize], p)));
        if let Some((c, d)) = h
            && let Some(nearest) = rows.as_ref().and_then(|nb| local1(p, c, d, centres, nb))
        {
            return nearest;
        }
        let (c, _) = tree.nearest_from(p, h);
        d2(p, &centres[c as usize])
    })
}

fn objective_of<const K: usize>(
    points: &[[f64; K]],
    assign: &[u32],
    centres: &[[f64; K]],
    update: Update<'_, K>,
) -> f64 {
    let inertia = ordered_sum(points.len(), |j| d2(&points[j], &centres[assign[j] as usize]));
    match update {
        Update::Mean => inertia,
        Update::Anchored { anchors, c } => {
            inertia + c * centres.iter().zip(anchors).map(|(g, g0)| d2(g, g0)).sum::<f64>()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_beyond_the_arithmetic_are_not_clustered_and_do_not_panic() {
        // Regression: points at 1e200 m have no finite distance to any
        // centre; the assignment indexed "no centre" (u32::MAX).
        let pts: Vec<[f64; 3]> = (0..40).map(|i| [f64::from(i), 1e200, 10.0]).collect();
        let init = vec![pts[0], pts[7], pts[20]];
        let stop = Stop { max_iterations: 10, tolerance: 0.0, min_drift: 0.0 };
        let c = lloyd(&pts, init, Update::Mean, stop);
        assert!(!c.converged && c.inertia.is_infinite());
        assert_eq!(c.centres.len(), 3);
    }

    fn blob(n: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut r = Rng::new(seed, 0);
        (0..n).map(|_| [r.next_f64() * 10.0, r.next_f64() * 10.0, r.next_f64() * 4.0]).collect()
    }

    /// k-means++ as written by Arthur and Vassilvitskii: every point's
    /// distance updated for every centre, the draw a scan of all points.
    fn naive_pp(points: &[[f64; 3]], mut centres: Vec<[f64; 3]>, k: usize, rng: &mut Rng) -> Vec<[f64; 3]> {
        let n = points.len();
        if centres.is_empty() {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
            let first = ((rng.next_f64() * n as f64) as usize).min(n - 1);
            centres.push(points[first]);
        }
        let pts = points;
        let mut dist: Vec<f64> =
            pts.iter().map(|p| centres.iter().map(|c| d2(p, c)).fold(f64::INFINITY, f64::min)).collect();
        while centres.len() < k {
            let total: f64 = dist.iter().sum();
            let target = rng.next_f64() * total;
            let mut acc = 0.0;
            let mut chosen = n - 1;
            for (i, d) in dist.iter().enumerate() {
                acc += d;
                if acc > target {
                    chosen = i;
                    break;
                }
            }
            let c = pts[chosen];
            centres.push(c);
            for (d, p) in dist.iter_mut().zip(pts) {
                *d = d.min(d2(p, &c));
            }
        }
        centres
    }

    #[test]
    fn the_block_tree_leaves_the_blocks_a_scan_leaves() {
        // Boxes of random blocks, random farthest distances (some zero), and
        // centres inside, beside and far from them: the tree's blocks are
        // those whose gap is below their distance, in order, also after
        // their distances shrink.
        let mut r = Rng::new(11, 3);
        for nb in [1usize, 2, 7, 64, 129] {
            let boxes: Vec<([f64; 3], [f64; 3])> = (0..nb)
                .map(|_| {
                    let lo = [r.next_f64() * 20.0, r.next_f64() * 20.0, r.next_f64() * 5.0];
                    (lo, [lo[0] + r.next_f64() * 3.0, lo[1] + r.next_f64() * 3.0, lo[2] + r.next_f64()])
                })
                .collect();
            let mut far: Vec<f64> = (0..nb).map(|b| if b % 5 == 0 { 0.0 } else { r.next_f64() * 30.0 }).collect();
            let mut tree = BlockTree::new(&boxes, far.clone());
            let mut got = vec![];
            for round in 0..50 {
                let c = [r.next_f64() * 30.0 - 5.0, r.next_f64() * 30.0 - 5.0, r.next_f64() * 8.0 - 1.0];
                let scan: Vec<usize> = (0..nb)
                    .filter(|&b| {
                        let (lo, hi) = boxes[b];
                        let mut gap = 0.0;
                        for d in 0..3 {
                            let e = (lo[d] - c[d]).max(c[d] - hi[d]).max(0.0);
                            gap += e * e;
                        }
                        gap < far[b]
                    })
                    .collect();
                tree.reached(&c, &mut got);
                assert_eq!(got, scan, "{nb} blocks, round {round}");
                for &b in &scan {
                    far[b] *= r.next_f64();
                    tree.set_far(b, far[b]);
                }
            }
        }
    }

    #[test]
    fn blocked_seeding_draws_what_plain_k_means_pp_draws() {
        for (n, k, warm, seed) in [(3000, 120, 0, 1), (5000, 400, 0, 2), (700, 699, 0, 3), (4000, 300, 150, 4)] {
            let pts = blob(n, seed);
            let start: Vec<[f64; 3]> = pts.iter().step_by(n / warm.max(1)).take(warm).copied().collect();
            let ours = kmeans_pp_from(&pts, start.clone(), k, &mut Rng::new(seed, 7));
            let theirs = naive_pp(&pts, start, k, &mut Rng::new(seed, 7));
            assert_eq!(ours.len(), k);
            // The same draws, centre for centre: blocks only skip updates
            // that change nothing (the sums differ only in rounding).
            let same = ours.iter().zip(&theirs).take_while(|(a, b)| a == b).count();
            assert!(same == k, "n {n} k {k}: the first {same} centres agree");
        }
    }

    /// Plain Lloyd, no bounds, no tree: the reference.
    fn naive(points: &[[f64; 3]], mut c: Vec<[f64; 3]>, iters: usize) -> (Vec<[f64; 3]>, Vec<u32>) {
        let nearest = |c: &[[f64; 3]], p: &[f64; 3]| {
            let mut best = (f64::INFINITY, 0u32);
            for (i, q) in c.iter().enumerate() {
                let d = d2(p, q);
                if d < best.0 {
                    #[allow(clippy::cast_possible_truncation)]
                    {
                        best = (d, i as u32);
                    }
                }
            }
            best.1
        };
        let mut a: Vec<u32> = points.iter().map(|p| nearest(&c, p)).collect();
        for _ in 0..iters {
            let mut s = vec![[0.0; 3]; c.len()];
            let mut m = vec![0usize; c.len()];
            for (p, &i) in points.iter().zip(&a) {
                for d in 0..3 {
                    s[i as usize][d] += p[d];
                }
                m[i as usize] += 1;
            }
            for i in 0..c.len() {
                if m[i] > 0 {
                    #[allow(clippy::cast_precision_loss)]
                    let k = m[i] as f64;
                    c[i] = s[i].map(|x| x / k);
                }
            }
            a = points.iter().map(|p| nearest(&c, p)).collect();
        }
        (c, a)
    }

    #[test]
    fn bounds_change_nothing() {
        let pts = blob(20_000, 1);
        let init = kmeans_pp(&pts, 64, &mut Rng::new(9, 0));
        let fast = lloyd(&pts, init.clone(), Update::Mean, Stop { max_iterations: 15, tolerance: 0.0, min_drift: 0.0 });
        let (c, a) = naive(&pts, init, fast.iterations);
        assert_eq!(fast.assign, a);
        for (x, y) in fast.centres.iter().zip(&c) {
            assert!(d2(x, y) < 1e-20);
        }
    }

    #[test]
    fn a_hinted_start_changes_nothing() {
        // The first assignment looked for among the hint's nearest centres
        // is the tree's, whatever the hint: right (the assignment the
        // centres had), shifted to a neighbour, wrong, out of range.
        for (dims, n, k, seed) in [(2usize, 20_000, 300, 1u64), (3, 12_000, 200, 2), (2, 500, 2, 3)] {
            let pts: Vec<[f64; 3]> =
                blob(n, seed).iter().map(|p| [p[0], p[1], if dims == 3 { p[2] } else { 0.0 }]).collect();
            let init = kmeans_pp(&pts, k, &mut Rng::new(seed, 5));
            let stop = Stop { max_iterations: 12, tolerance: 0.0, min_drift: 0.0 };
            let anchored = Update::Anchored { anchors: &init, c: 3.0 };
            for update in [Update::Mean, anchored] {
                let plain = lloyd(&pts, init.clone(), update, stop);
                let tree = KdTree::new(&init);
                let right: Vec<u32> = pts.iter().map(|p| tree.nearest2(p).first).collect();
                let second: Vec<u32> = pts.iter().map(|p| tree.nearest2(p).second).collect();
                #[allow(clippy::cast_possible_truncation)]
                let wrong: Vec<u32> = (0..n).map(|j| (j * 7 % k) as u32).collect();
                for hint in [right, second, wrong, vec![u32::MAX; n], vec![0; 3]] {
                    let h = lloyd_hinted(&pts, init.clone(), Some(&hint), update, stop, None);
                    assert_eq!(h.assign, plain.assign);
                    assert_eq!(h.centres, plain.centres);
                    assert_eq!(h.iterations, plain.iterations);
                    assert_eq!(h.history, plain.history);
                    assert_eq!(h.objective.to_bits(), plain.objective.to_bits());
                }
            }
        }
    }

    #[test]
    fn inertia_is_the_zero_iteration_inertia() {
        let pts = blob(20_000, 6);
        let c = kmeans_pp(&pts, 300, &mut Rng::new(3, 0));
        let stop = Stop { max_iterations: 0, tolerance: 0.0, min_drift: 0.0 };
        let want = lloyd(&pts, c.clone(), Update::Mean, stop).inertia;
        let hint: Vec<u32> = (0..pts.len()).map(|i| (i * 7 % 300) as u32).collect();
        assert_eq!(inertia(&pts, &c, None).to_bits(), want.to_bits());
        assert_eq!(inertia(&pts, &c, Some(&hint)).to_bits(), want.to_bits());
        assert_eq!(inertia(&pts, &c, Some(&[9999])).to_bits(), want.to_bits());
        assert_eq!(inertia(&pts, &[], None), 0.0);
        // Right hints take the no-search path; second-nearest hints are
        // close enough to tempt a loose one, and must not.
        let tree = KdTree::new(&c);
        let (first, second): (Vec<u32>, Vec<u32>) = pts
            .iter()
            .map(|p| {
                let nn = tree.nearest2(p);
                (nn.first, nn.second)
            })
            .unzip();
        assert_eq!(inertia(&pts, &c, Some(&first)).to_bits(), want.to_bits());
        assert_eq!(inertia(&pts, &c, Some(&second)).to_bits(), want.to_bits());
    }

    #[test]
    fn the_cost_never_increases_and_nothing_is_nan() {
        let pts = blob(5000, 2);
        let init = kmeans_pp(&pts, 50, &mut Rng::new(1, 0));
        let r = lloyd(&pts, init, Update::Mean, Stop { max_iterations: 100, tolerance: 0.0, min_drift: 0.0 });
        assert!(r.history.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-12)), "{:?}", r.history);
        assert!(r.converged);
        assert!(r.centres.iter().flatten().all(|x| x.is_finite()));
    }

    #[test]
    fn empty_clusters_are_reseeded() {
        // Every centre starts at the same corner: all but one are empty.
        let pts = blob(1000, 3);
        let r = lloyd(
            &pts,
            vec![[100.0, 100.0, 100.0]; 10],
            Update::Mean,
            Stop { max_iterations: 50, tolerance: 0.0, min_drift: 0.0 },
        );
        let mut used = vec![0; 10];
        for &a in &r.assign {
            used[a as usize] += 1;
        }
        assert!(used.iter().all(|&u| u > 0), "{used:?}");
        assert!(r.centres.iter().flatten().all(|x| x.is_finite()));
    }

    #[test]
    fn anchored_update_is_between_its_limits() {
        let pts: Vec<[f64; 2]> = blob(4000, 4).iter().map(|p| [p[0], p[1]]).collect();
        let g0 = kmeans_pp(&pts, 20, &mut Rng::new(2, 0));
        let stop = Stop { max_iterations: 200, tolerance: 0.0, min_drift: 0.0 };
        // c → ∞ keeps the anchors.
        let inf = lloyd(&pts, g0.clone(), Update::Anchored { anchors: &g0, c: 1e15 }, stop);
        for (a, b) in inf.centres.iter().zip(&g0) {
            assert!(d2(a, b) < 1e-12);
        }
        // c = 0 is plain k-means.
        let zero = lloyd(&pts, g0.clone(), Update::Anchored { anchors: &g0, c: 0.0 }, stop);
        let mean = lloyd(&pts, g0.clone(), Update::Mean, stop);
        assert!((zero.inertia - mean.inertia).abs() <= 1e-9 * mean.inertia);
        // In between, eq. (1) never increases.
        let mid = lloyd(&pts, g0.clone(), Update::Anchored { anchors: &g0, c: 100.0 }, stop);
        assert!(mid.history.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-12)), "{:?}", mid.history);
        assert!(mid.inertia >= zero.inertia * (1.0 - 1e-9));
    }

    #[test]
    fn the_same_on_any_number_of_threads() {
        let pts = blob(30_000, 5);
        let init = kmeans_pp(&pts, 100, &mut Rng::new(4, 0));
        let stop = Stop { max_iterations: 10, tolerance: 0.0, min_drift: 0.0 };
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let a = one.install(|| lloyd(&pts, init.clone(), Update::Mean, stop));
        let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let b = three.install(|| lloyd(&pts, init.clone(), Update::Mean, stop));
        assert_eq!(a.assign, b.assign);
        assert_eq!(a.centres, b.centres);
        assert_eq!(a.inertia.to_bits(), b.inertia.to_bits());
    }
}
