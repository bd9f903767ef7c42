//! A static k-d tree over a few thousand centres, answering "the two
//! nearest centres" in one descent: what Lloyd's algorithm with Hamerly's
//! bounds needs (the nearest for the assignment, the second for the bound).
//! Ties go to the lower index, so results never depend on the build order.
//! Also [`spatial_order`], the points in Morton order. Shared by the goals
//! pass (k-means) and the assignment solver ([`crate::lsap`]).

use rayon::prelude::*;

/// Points per leaf.
const LEAF: usize = 8;

#[derive(Clone, Copy, Debug)]
enum Node {
    Leaf { start: u32, end: u32 },
    Split { dim: u8, at: f64, left: u32, right: u32 },
}

/// The tree: centres permuted into leaf order.
#[derive(Clone, Debug)]
pub struct KdTree<const K: usize> {
    nodes: Vec<Node>,
    points: Vec<[f64; K]>,
    ids: Vec<u32>,
}

/// The nearest and second-nearest centre of a query: indices and squared
/// distances (`u32::MAX` and infinity when there is no second).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest2 {
    /// The nearest centre.
    pub first: u32,
    /// Its squared distance.
    pub d1: f64,
    /// The second nearest.
    pub second: u32,
    /// Its squared distance.
    pub d2: f64,
}

impl Nearest2 {
    /// No centre yet.
    pub(crate) const NONE: Nearest2 =
        Nearest2 { first: u32::MAX, d1: f64::INFINITY, second: u32::MAX, d2: f64::INFINITY };

    /// Offers centre `id` at squared distance `d`: the result keeps the two
    /// smallest (distance, index) pairs, whatever the order of the offers
    /// (each centre is to be offered once).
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

/// |a − b|² in K dimensions.
#[inline]
pub(crate) fn d2<const K: usize>(a: &[f64; K], b: &[f64; K]) -> f64 {
    let mut s = 0.0;
    for i in 0..K {
        let d = a[i] - b[i];
        s += d * d;
    }
    s
}

impl<const K: usize> KdTree<K> {
    /// Builds the tree over `centres` (any number, even none).
    #[must_use]
    pub fn new(centres: &[[f64; K]]) -> Self {
        #[allow(clippy::cast_possible_truncation)]
        let mut ids: Vec<u32> = (0..centres.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * centres.len() / LEAF + 2);
        build(centres, &mut ids, 0, &mut nodes);
        let points = ids.iter().map(|&i| centres[i as usize]).collect();
        KdTree { nodes, points, ids }
    }

    /// The two nearest centres of `q`.
    #[must_use]
    pub fn nearest2(&self, q: &[f64; K]) -> Nearest2 {
        let mut best = Nearest2::NONE;
        if !self.points.is_empty() {
            self.search(0, q, &mut best);
        }
        best
    }

    /// The nearest centre of `q` and its squared distance (ties to the lower
    /// index; `(u32::MAX, ∞)` without centres). `hint`, a centre and its
    /// squared distance `d2(centre, q)`, is where the search starts: a good
    /// one (the centre of the last assignment) prunes most of the tree; the
    /// answer is exact whatever it is.
    #[must_use]
    pub fn nearest_from(&self, q: &[f64; K], hint: Option<(u32, f64)>) -> (u32, f64) {
        let mut best = hint.unwrap_or((u32::MAX, f64::INFINITY));
        if !self.points.is_empty() {
            self.search1(0, q, &mut best);
        }
        best
    }

    /// The `m` nearest centres of `q`, ascending by (distance², index), into
    /// `out` (cleared first).
    pub fn nearest_k(&self, q: &[f64; K], m: usize, out: &mut Vec<(f64, u32)>) {
        out.clear();
        if m > 0 && !self.points.is_empty() {
            self.search_k(0, q, m, out);
        }
    }

    fn search1(&self, node: usize, q: &[f64; K], best: &mut (u32, f64)) {
        match self.nodes[node] {
            Node::Leaf { start, end } => {
                for i in start as usize..end as usize {
                    let d = d2(&self.points[i], q);
                    let id = self.ids[i];
                    if d < best.1 || (d == best.1 && id < best.0) {
                        *best = (id, d);
                    }
                }
            }
            Node::Split { dim, at, left, right } => {
                let diff = q[dim as usize] - at;
                let (near, far) = if diff < 0.0 { (left, right) } else { (right, left) };
                self.search1(near as usize, q, best);
                if diff * diff <= best.1 {
                    self.search1(far as usize, q, best);
                }
            }
        }
    }

    fn search_k(&self, node: usize, q: &[f64; K], m: usize, out: &mut Vec<(f64, u32)>) {
        match self.nodes[node] {
            Node::Leaf { start, end } => {
                for i in start as usize..end as usize {
                    let e = (d2(&self.points[i], q), self.ids[i]);
                    let worse = |x: &(f64, u32)| x.0 > e.0 || (x.0 == e.0 && x.1 > e.1);
                    if out.len() < m || out.last().is_some_and(worse) {
                        let at = out.iter().position(worse).unwrap_or(out.len());
                        out.insert(at, e);
                        out.truncate(m);
                    }
                }
            }
            Node::Split { dim, at, left, right } => {
                let diff = q[dim as usize] - at;
                let (near, far) = if diff < 0.0 { (left, right) } else { (right, left) };
                self.search_k(near as usize, q, m, out);
                if out.len() < m || out.last().is_some_and(|w| diff * diff <= w.0) {
                    self.search_k(far as usize, q, m, out);
                }
            }
        }
    }

    fn search(&self, node: usize, q: &[f64; K], best: &mut Nearest2) {
        match self.nodes[node] {
            Node::Leaf { start, end } => {
                for i in start as usize..end as usize {
                    best.offer(self.ids[i], d2(&self.points[i], q));
                }
            }
            Node::Split { dim, at, left, right } => {
                let diff = q[dim as usize] - at;
                let (near, far) = if diff < 0.0 { (left, right) } else { (right, left) };
                self.search(near as usize, q, best);
                // `<=`: a centre on the plane at the same distance may win a tie.
                if diff * diff <= best.d2 {
                    self.search(far as usize, q, best);
                }
            }
        }
    }
}

/// Builds the subtree over `ids[..]` (positions `offset..`) and returns its
/// node index.
fn build<const K: usize>(centres: &[[f64; K]], ids: &mut [u32], offset: usize, nodes: &mut Vec<Node>) -> u32 {
    #[allow(clippy::cast_possible_truncation)]
    let me = nodes.len() as u32;
    #[allow(clippy::cast_possible_truncation)]
    if ids.len() <= LEAF {
        nodes.push(Node::Leaf { start: offset as u32, end: (offset + ids.len()) as u32 });
        return me;
    }
    // Split the widest dimension at the median.
    let mut lo = [f64::INFINITY; K];
    let mut hi = [f64::NEG_INFINITY; K];
    for &i in ids.iter() {
        let p = &centres[i as usize];
        for d in 0..K {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let dim = (0..K).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])).then(b.cmp(&a))).unwrap_or(0);
    let mid = ids.len() / 2;
    ids.select_nth_unstable_by(mid, |&a, &b| {
        centres[a as usize][dim].total_cmp(&centres[b as usize][dim]).then(a.cmp(&b))
    });
    let at = centres[ids[mid] as usize][dim];
    #[allow(clippy::cast_possible_truncation)]
    nodes.push(Node::Split { dim: dim as u8, at, left: 0, right: 0 });
    let (l, r) = ids.split_at_mut(mid);
    let left = build(centres, l, offset, nodes);
    let right = build(centres, r, offset + mid, nodes);
    nodes[me as usize] = Node::Split { dim: dim as u8, at, left, right };
    me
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
}
