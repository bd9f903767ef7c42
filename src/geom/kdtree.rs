//! The project's one k-d tree, over points in K dimensions: the goals
//! pass's k-means asks it for a point's nearest and second-nearest centre
//! ([`KdTree::nearest2`], [`KdTree::nearest_from`], [`KdTree::nearest_k`]),
//! the assignment's pricing for a row's cheapest columns, and the
//! simulation's avoidance for each vehicle's nearest neighbours within a
//! distance ([`KdTree::nearest`], [`KdTree::nearest_warm`]).
//!
//! Every answer is exact and ties go to the lower index, comparing
//! (squared distance, index) pairs, so results never depend on how the
//! tree was built, nor on the number of threads: bit for bit what a brute
//! force search gives, as the simulation's determinism needs. Each node is
//! split along the widest side of its bounding box at the median, so the
//! tree stays balanced however the points crowd; a search visits a node
//! only when its box is within the current limit. Large trees are built
//! on two threads (the same tree); the buffers are kept from one build to
//! the next.
//!
//! Also [`spatial_order`], the points in Morton order, which k-means and
//! the LSAP use to keep runs of work compact in space.

use rayon::prelude::*;

/// Leaves hold at most this many points.
const LEAF: usize = 16;

/// Subtrees of at least this many points are built on two threads.
const PARALLEL_BUILD: usize = 4096;

/// A node: the points `begin..end` (in tree order) and their bounding box;
/// its children, when it has more than [`LEAF`] points, are the next node
/// (the points at most `at` along `axis`) and `right` (those at least `at`).
#[derive(Clone, Copy, Debug)]
struct Node<const K: usize> {
    lo: [f64; K],
    hi: [f64; K],
    begin: usize,
    end: usize,
    right: usize,
    axis: usize,
    at: f64,
}

/// The tree: the points in tree order, each with its index.
#[derive(Clone, Debug)]
pub struct KdTree<const K: usize> {
    points: Vec<([f64; K], u32)>,
    nodes: Vec<Node<K>>,
}

impl<const K: usize> Default for KdTree<K> {
    fn default() -> Self {
        KdTree { points: vec![], nodes: vec![] }
    }
}

/// The nearest and second-nearest point of a query: indices and squared
/// distances (`u32::MAX` and infinity when there is no second).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest2 {
    /// The nearest point.
    pub first: u32,
    /// Its squared distance.
    pub d1: f64,
    /// The second nearest.
    pub second: u32,
    /// Its squared distance.
    pub d2: f64,
}

impl Nearest2 {
    /// No point yet.
    pub(crate) const NONE: Nearest2 =
        Nearest2 { first: u32::MAX, d1: f64::INFINITY, second: u32::MAX, d2: f64::INFINITY };

    /// Offers point `id` at squared distance `d`: the result keeps the two
    /// smallest (distance, index) pairs, whatever the order of the offers
    /// (each point is to be offered once).
    #[inline]
    pub(crate) fn offer(&mut self, id: u32, d: f64) {
        if d < self.d1 || (d == self.d1 && id < self.first) {
            self.second = self.first;
            self.d2 = self.d1;
            self.first = id;
            self.d1 = d;
        } else if d < self.d2 || (d == self.d2 && id < self.second) {
            self.second = id;
            self.d2 = d;
        }
    }
}

/// |a − b|² in K dimensions, summed in axis order (for K = 3 the bits of
/// `math::Vec3`'s `norm_squared` of the difference).
#[inline]
#[must_use]
pub fn d2<const K: usize>(a: &[f64; K], b: &[f64; K]) -> f64 {
    let mut s = 0.0;
    for i in 0..K {
        let d = a[i] - b[i];
        s += d * d;
    }
    s
}

/// (squared distance, index) pairs in order: by distance, then index.
#[inline]
fn below(a: (f64, usize), b: (f64, usize)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

/// What a search collects: it offers every point whose (squared distance,
/// index) is below the sink's limit, and visits a node only when its box
/// (or, with [`Sink::PLANE`], the half-space beyond its parent's split
/// plane) is within the limit's distance.
trait Sink {
    /// Whether the search prunes by the split plane alone: one subtraction
    /// a node instead of two boxes' distances, the quicker test for the
    /// one or two nearest, whose limit shrinks fast (k-means' queries);
    /// the boxes prune more for the many neighbours within a range.
    const PLANE: bool = false;
    /// The pair a point must be below to be offered.
    fn limit(&self) -> (f64, usize);
    /// A point below the limit.
    fn offer(&mut self, e: f64, j: usize);
}

impl Sink for Nearest2 {
    const PLANE: bool = true;
    fn limit(&self) -> (f64, usize) {
        (self.d2, self.second as usize)
    }
    fn offer(&mut self, e: f64, j: usize) {
        #[allow(clippy::cast_possible_truncation)]
        Nearest2::offer(self, j as u32, e);
    }
}

/// The nearest so far: (index, squared distance).
struct Best((u32, f64));

impl Sink for Best {
    const PLANE: bool = true;
    fn limit(&self) -> (f64, usize) {
        (self.0.1, self.0.0 as usize)
    }
    fn offer(&mut self, e: f64, j: usize) {
        #[allow(clippy::cast_possible_truncation)]
        let id = j as u32;
        self.0 = (id, e);
    }
}

/// A point's index as a list holds it.
trait Id: Copy {
    fn of(j: usize) -> Self;
    fn index(self) -> usize;
}

impl Id for u32 {
    #[allow(clippy::cast_possible_truncation)]
    fn of(j: usize) -> u32 {
        j as u32
    }
    fn index(self) -> usize {
        self as usize
    }
}

impl Id for usize {
    fn of(j: usize) -> usize {
        j
    }
    fn index(self) -> usize {
        self
    }
}

/// The `max` nearest, sorted, below a starting limit, one point left out.
struct Nearest<'a, I> {
    found: &'a mut Vec<(f64, I)>,
    max: usize,
    limit: (f64, usize),
    exclude: usize,
}

impl<I: Id> Sink for Nearest<'_, I> {
    fn limit(&self) -> (f64, usize) {
        self.limit
    }
    fn offer(&mut self, e: f64, j: usize) {
        if j == self.exclude {
            return;
        }
        let id = I::of(j);
        let key = |x: &(f64, I)| (x.0, x.1.index());
        // Insertion into the sorted list, its last falling off when full.
        if self.found.len() < self.max {
            self.found.push((e, id));
        }
        let mut at = self.found.len() - 1;
        while at > 0 && below((e, j), key(&self.found[at - 1])) {
            self.found[at] = self.found[at - 1];
            at -= 1;
        }
        self.found[at] = (e, id);
        if self.found.len() == self.max {
            self.limit = key(&self.found[self.max - 1]);
        }
    }
}

impl<const K: usize> KdTree<K> {
    /// The tree over `points` (any number, even none).
    #[must_use]
    pub fn new(points: &[[f64; K]]) -> Self {
        let mut t = Self::default();
        t.build(points);
        t
    }

    /// Rebuilds the tree over `points`, keeping the buffers.
    pub fn build(&mut self, points: &[[f64; K]]) {
        self.build_from(points.iter().copied());
    }

    /// Rebuilds the tree over the points `points` gives, in index order.
    pub fn build_from(&mut self, points: impl Iterator<Item = [f64; K]>) {
        self.points.clear();
        self.points.extend(points.zip(0..));
        self.nodes.clear();
        if !self.points.is_empty() {
            if self.points.len() >= PARALLEL_BUILD {
                self.nodes = split_parallel(&mut self.points, 0);
            } else {
                split(&mut self.points, 0, &mut self.nodes);
            }
        }
    }

    /// [`KdTree::build`] on this thread alone, however many the points:
    /// the same tree.
    pub fn build_sequential(&mut self, points: &[[f64; K]]) {
        self.points.clear();
        self.points.extend(points.iter().copied().zip(0..));
        self.nodes.clear();
        if !self.points.is_empty() {
            split(&mut self.points, 0, &mut self.nodes);
        }
    }

    /// The two nearest points of `q`.
    #[must_use]
    pub fn nearest2(&self, q: &[f64; K]) -> Nearest2 {
        let mut best = Nearest2::NONE;
        self.search_from_root(q, &mut best);
        best
    }

    /// The nearest point of `q` and its squared distance (ties to the lower
    /// index; `(u32::MAX, ∞)` without points). `hint`, a point and its
    /// squared distance `d2(point, q)`, is where the search starts: a good
    /// one (the centre of the last assignment) prunes most of the tree; the
    /// answer is exact whatever it is.
    #[must_use]
    pub fn nearest_from(&self, q: &[f64; K], hint: Option<(u32, f64)>) -> (u32, f64) {
        let mut best = Best(hint.unwrap_or((u32::MAX, f64::INFINITY)));
        self.search_from_root(q, &mut best);
        best.0
    }

    /// The `m` nearest points of `q`, ascending by (distance², index), into
    /// `out` (cleared first).
    pub fn nearest_k(&self, q: &[f64; K], m: usize, out: &mut Vec<(f64, u32)>) {
        out.clear();
        if m > 0 {
            let mut sink = Nearest { found: out, max: m, limit: (f64::INFINITY, usize::MAX), exclude: usize::MAX };
            self.search_from_root(q, &mut sink);
        }
    }

    /// The closest `max` points strictly within `distance` of `point`, point
    /// `exclude` left out, nearest first (ties by index), as (squared
    /// distance, index) into `found`.
    pub fn nearest(&self, point: &[f64; K], exclude: usize, distance: f64, max: usize, found: &mut Vec<(f64, usize)>) {
        self.nearest_below(point, exclude, (distance * distance, 0), max, found);
    }

    /// [`KdTree::nearest`] of point `exclude` itself among `points` (those
    /// the tree was built over), started from a guess: `last`, distinct
    /// indices of points likely among the nearest — a vehicle's neighbours
    /// at the last step. The result is the same whatever `last` holds
    /// (indices out of range, or `exclude`, are ignored); the nearer its
    /// points, the less of the tree the search visits. `seeds` is scratch.
    #[allow(clippy::too_many_arguments)]
    pub fn nearest_warm(
        &self,
        points: &[[f64; K]],
        exclude: usize,
        distance: f64,
        max: usize,
        last: impl Iterator<Item = usize>,
        seeds: &mut Vec<(f64, usize)>,
        found: &mut Vec<(f64, usize)>,
    ) {
        let range = (distance * distance, 0);
        let point = &points[exclude];
        let limit = limit_of(|j| &points[j], points.len(), point, exclude, last, range, max, seeds);
        self.nearest_below(point, exclude, limit, max, found);
    }

    /// [`KdTree::nearest`] among the points whose (squared distance, index)
    /// is below `limit`, which the search starts from: the tighter, the
    /// less of the tree it visits.
    fn nearest_below(
        &self,
        point: &[f64; K],
        exclude: usize,
        limit: (f64, usize),
        max: usize,
        found: &mut Vec<(f64, usize)>,
    ) {
        found.clear();
        if max > 0 {
            self.search_from_root(point, &mut Nearest { found, max, limit, exclude });
        }
    }

    fn search_from_root(&self, p: &[f64; K], sink: &mut impl Sink) {
        if !self.nodes.is_empty() {
            self.search(0, p, sink);
        }
    }

    /// Offers what node `id` holds below the sink's limit.
    fn search<S: Sink>(&self, id: usize, p: &[f64; K], sink: &mut S) {
        let node = &self.nodes[id];
        if node.end - node.begin <= LEAF {
            for (q, j) in &self.points[node.begin..node.end] {
                let e = d2(q, p);
                let j = *j as usize;
                if below((e, j), sink.limit()) {
                    sink.offer(e, j);
                }
            }
            return;
        }
        let (l, r) = (id + 1, node.right);
        if S::PLANE {
            let diff = p[node.axis] - node.at;
            let (near, far) = if diff < 0.0 { (l, r) } else { (r, l) };
            self.search(near, p, sink);
            // `<=`: a point on the plane at the limit's distance may win a tie.
            if diff * diff <= sink.limit().0 {
                self.search(far, p, sink);
            }
            return;
        }
        let (dl, dr) = (box_distance2(&self.nodes[l], p), box_distance2(&self.nodes[r], p));
        let ((first, d_first), (second, d_second)) = if dl <= dr { ((l, dl), (r, dr)) } else { ((r, dr), (l, dl)) };
        // A box at exactly the limit's distance may hold a point below it.
        if d_first <= sink.limit().0 {
            self.search(first, p, sink);
            if d_second <= sink.limit().0 {
                self.search(second, p, sink);
            }
        }
    }
}

/// The box of `points` and, when it holds more than [`LEAF`], the axis to
/// split it along (its widest side, the first of equals) with `points`
/// partitioned at the median along it.
#[allow(clippy::type_complexity)]
fn partition<const K: usize>(points: &mut [([f64; K], u32)]) -> ([f64; K], [f64; K], Option<(usize, usize, f64)>) {
    let (mut lo, mut hi) = ([f64::INFINITY; K], [f64::NEG_INFINITY; K]);
    for (p, _) in points.iter() {
        for k in 0..K {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if points.len() <= LEAF {
        return (lo, hi, None);
    }
    let mut axis = 0;
    for k in 1..K {
        if hi[k] - lo[k] > hi[axis] - lo[axis] {
            axis = k;
        }
    }
    let mid = points.len() / 2;
    points.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    (lo, hi, Some((mid, axis, points[mid].0[axis])))
}

/// Adds the node of `points` (which start at `begin` in tree order) and its
/// subtree to `nodes`; returns its index.
fn split<const K: usize>(points: &mut [([f64; K], u32)], begin: usize, nodes: &mut Vec<Node<K>>) -> usize {
    let end = begin + points.len();
    let (lo, hi, cut) = partition(points);
    let id = nodes.len();
    let (axis, at) = cut.map_or((0, 0.0), |c| (c.1, c.2));
    nodes.push(Node { lo, hi, begin, end, right: 0, axis, at });
    if let Some((mid, _, _)) = cut {
        let (left, right) = points.split_at_mut(mid);
        split(left, begin, nodes);
        nodes[id].right = split(right, begin + mid, nodes);
    }
    id
}

/// [`split`] into a new list of nodes, its halves built in parallel while
/// large: the same nodes in the same order.
fn split_parallel<const K: usize>(points: &mut [([f64; K], u32)], begin: usize) -> Vec<Node<K>> {
    if points.len() < PARALLEL_BUILD {
        let mut nodes = vec![];
        split(points, begin, &mut nodes);
        return nodes;
    }
    let end = begin + points.len();
    let (lo, hi, cut) = partition(points);
    let Some((mid, axis, at)) = cut else {
        return vec![Node { lo, hi, begin, end, right: 0, axis: 0, at: 0.0 }];
    };
    let (left, right) = points.split_at_mut(mid);
    let (l, r) = rayon::join(|| split_parallel(left, begin), || split_parallel(right, begin + mid));
    let mut nodes = Vec::with_capacity(1 + l.len() + r.len());
    nodes.push(Node { lo, hi, begin, end, right: 1 + l.len(), axis, at });
    let shift = |n: &Node<K>, by: usize| Node { right: if n.right == 0 { 0 } else { n.right + by }, ..*n };
    nodes.extend(l.iter().map(|n| shift(n, 1)));
    nodes.extend(r.iter().map(|n| shift(n, 1 + l.len())));
    nodes
}

/// The squared distance from `p` to the node's box.
#[inline]
#[allow(clippy::needless_range_loop)]
fn box_distance2<const K: usize>(n: &Node<K>, p: &[f64; K]) -> f64 {
    let mut s = 0.0;
    for k in 0..K {
        let gap = (n.lo[k] - p[k]).max(p[k] - n.hi[k]).max(0.0);
        s += gap * gap;
    }
    s
}

/// The search limit for the `max` nearest of `count` points (`position`
/// of each) to `p`, `exclude` left out, within `range`: the `max`-th
/// (squared distance, index) among the candidates `last` when they hold
/// `max` within range (every one of the `max` nearest is at most that), or
/// else `range`.
#[allow(clippy::too_many_arguments)]
fn limit_of<'a, const K: usize>(
    position: impl Fn(usize) -> &'a [f64; K],
    count: usize,
    p: &[f64; K],
    exclude: usize,
    last: impl Iterator<Item = usize>,
    range: (f64, usize),
    max: usize,
    seeds: &mut Vec<(f64, usize)>,
) -> (f64, usize) {
    seeds.clear();
    seeds.extend(
        last.filter(|&j| j < count && j != exclude).map(|j| (d2(position(j), p), j)).filter(|&c| below(c, range)),
    );
    if max == 0 || seeds.len() < max {
        return range;
    }
    // Every one of the `max` nearest is at most the `max`-th seed.
    let (_, &mut (e, j), _) = seeds.select_nth_unstable_by(max - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    (e, j + 1)
}

/// Each point's closest `max` others strictly within `distance`, nearest
/// first (ties by index), itself excluded.
#[must_use]
pub fn neighbours<const K: usize>(positions: &[[f64; K]], distance: f64, max: usize) -> Vec<Vec<usize>> {
    use rayon::prelude::*;
    let tree = KdTree::new(positions);
    positions
        .par_iter()
        .enumerate()
        .map_init(Vec::new, |found, (i, p)| {
            tree.nearest(p, i, distance, max, found);
            found.iter().map(|e| e.1).collect()
        })
        .collect()
}

/// The points' indices in space-filling-curve (Morton) order, ties by index:
/// consecutive runs of it are compact in space.
pub(crate) fn spatial_order<const K: usize>(points: &[[f64; K]]) -> Vec<u32> {
    let mut lo = [f64::INFINITY; K];
    let mut hi = [f64::NEG_INFINITY; K];
    for p in points {
        for d in 0..K {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let bits = (63 / K.max(1)).min(21);
    #[allow(clippy::cast_precision_loss)]
    let cells = ((1u64 << bits) - 1) as f64;
    let code = |p: &[f64; K]| -> u64 {
        let mut q = [0u64; K];
        for d in 0..K {
            let span = hi[d] - lo[d];
            let u = if span > 0.0 { ((p[d] - lo[d]) / span).clamp(0.0, 1.0) } else { 0.0 };
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let c = (u * cells) as u64;
            q[d] = c;
        }
        let mut m = 0u64;
        for bit in (0..bits).rev() {
            for c in &q {
                m = (m << 1) | ((c >> bit) & 1);
            }
        }
        m
    };
    #[allow(clippy::cast_possible_truncation)]
    let mut keyed: Vec<(u64, u32)> = points.par_iter().enumerate().map(|(i, p)| (code(p), i as u32)).collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn brute<const K: usize>(c: &[[f64; K]], q: &[f64; K]) -> Nearest2 {
        let mut b = Nearest2::NONE;
        for (i, p) in c.iter().enumerate() {
            #[allow(clippy::cast_possible_truncation)]
            b.offer(i as u32, d2(p, q));
        }
        b
    }

    #[test]
    fn a_sequential_build_is_the_parallel_one() {
        let mut rng = Rng::new(5, 0);
        let c: Vec<[f64; 3]> =
            (0..3 * PARALLEL_BUILD).map(|_| [rng.next_f64(), rng.next_f64(), (rng.next_f64() * 9.0).floor()]).collect();
        let (mut a, mut b) = (KdTree::default(), KdTree::default());
        a.build(&c);
        b.build_sequential(&c);
        // Debug shows every field of every node and point, bit for bit
        // (shortest round-trip decimals).
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        assert!(a.nodes.len() > 2 * PARALLEL_BUILD / LEAF);
    }

    #[test]
    fn agrees_with_brute_force() {
        let mut rng = Rng::new(3, 0);
        for n in [0usize, 1, 2, 7, 8, 9, 100, 1000] {
            let c: Vec<[f64; 3]> = (0..n).map(|_| [rng.next_f64(), rng.next_f64(), rng.next_f64() * 0.1]).collect();
            let t = KdTree::new(&c);
            for _ in 0..300 {
                let q = [rng.next_f64() * 1.2 - 0.1, rng.next_f64(), rng.next_f64()];
                assert_eq!(t.nearest2(&q), brute(&c, &q), "n = {n}");
            }
        }
    }

    #[test]
    fn nearest_from_and_nearest_k_agree_with_brute_force() {
        let mut rng = Rng::new(4, 0);
        for n in [1usize, 2, 9, 300] {
            let c: Vec<[f64; 2]> = (0..n).map(|_| [rng.next_f64(), (rng.next_f64() * 8.0).floor()]).collect();
            let t = KdTree::new(&c);
            let mut all: Vec<(f64, u32)> = vec![];
            let mut got = vec![];
            for h in 0..200u32 {
                let q = [rng.next_f64(), (rng.next_f64() * 8.0).floor() + 0.5];
                let b = brute(&c, &q);
                let hint = (h as usize % n) as u32;
                assert_eq!(t.nearest_from(&q, Some((hint, d2(&c[hint as usize], &q)))), (b.first, b.d1));
                assert_eq!(t.nearest_from(&q, None), (b.first, b.d1));
                all.clear();
                #[allow(clippy::cast_possible_truncation)]
                all.extend(c.iter().enumerate().map(|(i, p)| (d2(p, &q), i as u32)));
                all.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                for m in [1usize, 5, 17] {
                    t.nearest_k(&q, m, &mut got);
                    assert_eq!(got[..], all[..m.min(n)], "n = {n}, m = {m}");
                }
            }
        }
    }

    #[test]
    fn ties_go_to_the_lower_index() {
        // Four centres at the same place and a grid with many equal distances.
        let mut c = vec![[1.0, 1.0]; 4];
        for i in 0..10 {
            for j in 0..10 {
                c.push([f64::from(i), f64::from(j)]);
            }
        }
        let t = KdTree::new(&c);
        for q in [[1.0, 1.0], [0.5, 0.5], [4.5, 4.5], [9.0, 0.5]] {
            assert_eq!(t.nearest2(&q), brute(&c, &q), "{q:?}");
        }
        assert_eq!(t.nearest2(&[1.0, 1.0]).first, 0);
        assert_eq!(t.nearest2(&[1.0, 1.0]).second, 1);
    }

    fn random_in_cube(r: &mut Rng, half: f64) -> [f64; 3] {
        [(r.next_f64() - 0.5) * 2.0 * half, (r.next_f64() - 0.5) * 2.0 * half, (r.next_f64() - 0.5) * 2.0 * half]
    }

    fn brute_force(pts: &[[f64; 3]], i: usize, distance: f64, max: usize) -> Vec<usize> {
        let mut all: Vec<(f64, usize)> = (0..pts.len())
            .filter(|&j| j != i)
            .map(|j| (d2(&pts[j], &pts[i]), j))
            .filter(|e| e.0 < distance * distance)
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.truncate(max);
        all.into_iter().map(|e| e.1).collect()
    }

    #[test]
    fn the_neighbours_within_a_distance_are_brute_forces() {
        let mut r = Rng::new(91, 0);
        let pts: Vec<[f64; 3]> =
            (0..400).map(|_| [r.next_f64() * 50.0, r.next_f64() * 50.0, r.next_f64() * 10.0]).collect();
        for (i, got) in neighbours(&pts, 6.0, 10).iter().enumerate() {
            assert_eq!(got, &brute_force(&pts, i, 6.0, 10));
        }
        // A crowd: every point within range of most others.
        let crowd: Vec<[f64; 3]> = (0..300).map(|_| random_in_cube(&mut r, 3.0)).collect();
        for (i, got) in neighbours(&crowd, 15.0, 10).iter().enumerate() {
            assert_eq!(got, &brute_force(&crowd, i, 15.0, 10));
        }
        // Past the parallel build's size, and warm-started from any guess.
        let many: Vec<[f64; 3]> = (0..5000).map(|_| random_in_cube(&mut r, 30.0)).collect();
        let tree = KdTree::new(&many);
        let (mut seeds, mut found) = (vec![], vec![]);
        for i in (0..many.len()).step_by(37) {
            let want = brute_force(&many, i, 8.0, 10);
            let guesses = [i + 1, i * 7 % 5000, 9999, i, want.first().copied().unwrap_or(0)];
            for take in [0, 2, 5] {
                tree.nearest_warm(&many, i, 8.0, 10, guesses.iter().copied().take(take), &mut seeds, &mut found);
                assert_eq!(found.iter().map(|e| e.1).collect::<Vec<_>>(), want);
            }
            tree.nearest_warm(&many, i, 8.0, 10, want.iter().copied(), &mut seeds, &mut found);
            assert_eq!(found.iter().map(|e| e.1).collect::<Vec<_>>(), want);
        }
    }

    #[test]
    fn neighbours_tie_by_index() {
        // A lattice with repeated points: many equal distances.
        #[allow(clippy::cast_precision_loss)]
        let pts: Vec<[f64; 3]> =
            (0..500).map(|k| [(k % 7) as f64, ((k / 7) % 5) as f64, ((k / 35) % 3) as f64]).collect();
        for (distance, max) in [(1.0, 10), (1.5, 30), (4.0, 7), (10.0, 0)] {
            for (i, got) in neighbours(&pts, distance, max).iter().enumerate() {
                assert_eq!(got, &brute_force(&pts, i, distance, max), "{i} {distance} {max}");
            }
        }
        assert!(neighbours::<3>(&[], 1.0, 3).is_empty());
    }
}
