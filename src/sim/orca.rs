//! Optimal reciprocal collision avoidance in 3-D: each vehicle's preferred
//! velocity becomes the velocity closest to it that keeps the vehicle clear
//! of its neighbours for a time horizon, each of a pair taking half of the
//! avoidance (van den Berg, Guy, Lin and Manocha, "Reciprocal n-body
//! collision avoidance").
//!
//! Every neighbour gives a half-space of allowed velocities (its ORCA
//! plane); the new velocity minimises |v − v_pref| over their intersection
//! within the speed ball — a small linear program, solved incrementally
//! (randomisation is not needed for a handful of planes: they are taken in
//! order). When the planes leave nothing, the velocity that least violates
//! the worst of them is taken instead (the 3-D fallback, a linear program
//! one dimension up, on the planes projected onto the violated one).
//!
//! [`solve_reachable`] adds the vehicle's dynamics: the new velocity must
//! also be reachable within the step (a ball of radius a_max·dt around the
//! current one), the speed limit then kept by planes tangent to the speed
//! sphere. Neighbours come from a [`KdTree`] rebuilt every step
//! (see [`super::neighbours`], which runs a vehicle's step as the
//! simulation does).

/// A 3-vector.
pub type V3 = [f64; 3];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm2(a: V3) -> f64 {
    dot(a, a)
}

fn unit(a: V3) -> V3 {
    let n = norm2(a).sqrt();
    if n > 0.0 { scale(a, 1.0 / n) } else { a }
}

/// Below this, a squared quantity is zero.
const EPS: f64 = 1e-12;

/// Allowed velocities v: (v − point) · normal ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// A point of the plane.
    pub point: V3,
    /// Its unit normal, into the allowed side.
    pub normal: V3,
}

/// A vehicle as the avoidance sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agent {
    /// Position, m.
    pub position: V3,
    /// Current velocity, m/s.
    pub velocity: V3,
    /// Radius of its sphere, m.
    pub radius: f64,
}

/// The ORCA plane `a` must keep to with respect to `b`, for the time horizon
/// `tau` (s) and the step `dt` (s) used when they already overlap.
#[must_use]
pub fn plane(a: &Agent, b: &Agent, tau: f64, dt: f64) -> Plane {
    let rel_pos = sub(b.position, a.position);
    let rel_vel = sub(a.velocity, b.velocity);
    let dist2 = norm2(rel_pos);
    let r = a.radius + b.radius;
    let r2 = r * r;
    let (normal, u) = if dist2 > r2 {
        // The velocity obstacle: a cone truncated by a sphere of radius
        // r / tau around rel_pos / tau.
        let w = sub(rel_vel, scale(rel_pos, 1.0 / tau));
        let w2 = norm2(w);
        let d = dot(w, rel_pos);
        if d < 0.0 && d * d > r2 * w2 {
            // Nearest the sphere cap.
            let wl = w2.sqrt();
            let n = scale(w, 1.0 / wl);
            (n, scale(n, r / tau - wl))
        } else {
            // Nearest the cone's side.
            let aa = dist2;
            let bb = dot(rel_pos, rel_vel);
            let cc = norm2(rel_vel) - norm2(cross(rel_pos, rel_vel)) / (dist2 - r2);
            let t = (bb + (bb * bb - aa * cc).max(0.0).sqrt()) / aa;
            let ww = sub(rel_vel, scale(rel_pos, t));
            let wl = norm2(ww).sqrt();
            let n = if wl > 0.0 { scale(ww, 1.0 / wl) } else { unit(scale(rel_pos, -1.0)) };
            (n, scale(n, r * t - wl))
        }
    } else {
        // Already overlapping: apart within one step.
        let w = sub(rel_vel, scale(rel_pos, 1.0 / dt));
        let wl = norm2(w).sqrt();
        let n = if wl > 0.0 { scale(w, 1.0 / wl) } else { unit(scale(rel_pos, -1.0)) };
        (n, scale(n, r / dt - wl))
    };
    Plane { point: add(a.velocity, scale(u, 0.5)), normal }
}

/// The best point on `line` (point, unit direction) inside the ball of
/// `radius` and the first `count` planes.
fn lp1(planes: &[Plane], count: usize, line: (V3, V3), radius: f64, opt: V3, direction: bool) -> Option<V3> {
    let (p, d) = line;
    let dp = dot(p, d);
    let disc = dp * dp + radius * radius - norm2(p);
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let (mut left, mut right) = (-dp - s, -dp + s);
    for pl in &planes[..count] {
        let num = dot(sub(pl.point, p), pl.normal);
        let den = dot(d, pl.normal);
        if den * den <= EPS {
            if num > 0.0 {
                return None;
            }
            continue;
        }
        let t = num / den;
        if den >= 0.0 {
            left = left.max(t);
        } else {
            right = right.min(t);
        }
        if left > right {
            return None;
        }
    }
    let t =
        if direction { if dot(opt, d) > 0.0 { right } else { left } } else { dot(d, sub(opt, p)).clamp(left, right) };
    Some(add(p, scale(d, t)))
}

/// The best point on plane `k` inside the ball and the planes before it.
fn lp2(planes: &[Plane], k: usize, radius: f64, opt: V3, direction: bool) -> Option<V3> {
    let pl = planes[k];
    let dist = dot(pl.point, pl.normal);
    let r2 = radius * radius;
    if dist * dist > r2 {
        return None;
    }
    let disc_r2 = r2 - dist * dist;
    let centre = scale(pl.normal, dist);
    let mut result = if direction {
        let po = sub(opt, scale(pl.normal, dot(opt, pl.normal)));
        let l2 = norm2(po);
        if l2 <= EPS { centre } else { add(centre, scale(po, (disc_r2 / l2).sqrt())) }
    } else {
        let r = add(opt, scale(pl.normal, dot(sub(pl.point, opt), pl.normal)));
        if norm2(r) > r2 {
            let pr = sub(r, centre);
            add(centre, scale(pr, (disc_r2 / norm2(pr).max(EPS)).sqrt()))
        } else {
            r
        }
    };
    for i in 0..k {
        if dot(planes[i].normal, sub(planes[i].point, result)) > 0.0 {
            let c = cross(planes[i].normal, pl.normal);
            if norm2(c) <= EPS {
                return None;
            }
            let d = unit(c);
            let ln = cross(d, pl.normal);
            let p = add(
                pl.point,
                scale(ln, dot(sub(planes[i].point, pl.point), planes[i].normal) / dot(ln, planes[i].normal)),
            );
            result = lp1(planes, i, (p, d), radius, opt, direction)?;
        }
    }
    Some(result)
}

/// The best velocity inside the ball and every plane: (velocity, the first
/// plane that could not be kept, or `planes.len()`).
fn lp3(planes: &[Plane], radius: f64, opt: V3, direction: bool) -> (V3, usize) {
    let mut result = if direction {
        scale(opt, radius)
    } else if norm2(opt) > radius * radius {
        scale(unit(opt), radius)
    } else {
        opt
    };
    for i in 0..planes.len() {
        if dot(planes[i].normal, sub(planes[i].point, result)) > 0.0 {
            match lp2(planes, i, radius, opt, direction) {
                Some(r) => result = r,
                None => return (result, i),
            }
        }
    }
    (result, planes.len())
}

/// When the planes from `begin` on cannot all be kept: the velocity whose
/// largest violation of the planes from `hard` on is smallest, keeping to
/// the first `hard` planes (`begin >= hard`: those can be kept). `projected`
/// is scratch.
fn lp4(planes: &[Plane], hard: usize, begin: usize, radius: f64, mut result: V3, projected: &mut Vec<Plane>) -> V3 {
    let mut distance = 0.0;
    for i in begin..planes.len() {
        let pi = planes[i];
        if dot(pi.normal, sub(pi.point, result)) <= distance {
            continue;
        }
        // The first planes as they are; each later one replaced by where
        // its violation equals plane i's.
        projected.clear();
        projected.extend_from_slice(&planes[..hard]);
        for pj in &planes[hard..i] {
            let c = cross(pj.normal, pi.normal);
            let point = if norm2(c) <= EPS {
                if dot(pi.normal, pj.normal) > 0.0 {
                    continue;
                }
                scale(add(pi.point, pj.point), 0.5)
            } else {
                let ln = cross(c, pi.normal);
                add(pi.point, scale(ln, dot(sub(pj.point, pi.point), pj.normal) / dot(ln, pj.normal)))
            };
            projected.push(Plane { point, normal: unit(sub(pj.normal, pi.normal)) });
        }
        let (r, failed) = lp3(projected, radius, pi.normal, true);
        // A failure here is numerical: keep what we had.
        if failed == projected.len() {
            result = r;
        }
        distance = dot(pi.normal, sub(pi.point, result));
    }
    result
}

/// [`solve`] within the ball of `radius` around the origin, the first `hard`
/// planes kept whenever they can be (when they cannot, every plane is
/// weighed alike).
fn solve_in(planes: &[Plane], hard: usize, preferred: V3, radius: f64, projected: &mut Vec<Plane>) -> V3 {
    let (result, failed) = lp3(planes, radius, preferred, false);
    if failed == planes.len() {
        result
    } else {
        lp4(planes, if failed < hard { 0 } else { hard }, failed, radius, result, projected)
    }
}

/// The velocity nearest `preferred` within `max_speed` that keeps to every
/// plane, or, when none does, the one that least violates them.
#[must_use]
pub fn solve(planes: &[Plane], preferred: V3, max_speed: f64) -> V3 {
    solve_in(planes, 0, preferred, max_speed, &mut vec![])
}

/// How far above `max_speed` (relatively) [`solve_reachable`] may leave the
/// speed before it stops adding tangent planes.
const SPEED_TOLERANCE: f64 = 1e-4;

/// At most this many tangent planes approximate the speed sphere.
const MAX_CUTS: usize = 16;

/// [`solve`] for a vehicle whose velocity can change by at most `max_dv`
/// (a_max·dt) within the step: the velocity nearest `preferred` within the
/// ball of radius `max_dv` around `current` and within `max_speed` that
/// keeps to every plane, or, when none does, the one of that set that least
/// violates them.
///
/// The reachable ball is the linear program's own (shifted to be centred at
/// the origin); the speed ball, where it matters (|current| + max_dv >
/// max_speed), is approximated by planes tangent to it: first at the
/// direction of the reachable ball's fastest point, then, while the result
/// is faster than `max_speed` by more than a relative 1e-4, at the
/// direction of the result (at most 16). Those planes are kept whenever the
/// reachable ball leaves room within `max_speed`: only the neighbours'
/// planes are weighed in the fallback. A current velocity so far above
/// `max_speed` that the whole ball is beyond it gives the slowest reachable
/// velocity.
#[must_use]
pub fn solve_reachable(planes: &[Plane], preferred: V3, max_speed: f64, current: V3, max_dv: f64) -> V3 {
    solve_reachable_in(planes, preferred, max_speed, current, max_dv, &mut vec![], &mut vec![])
}

/// [`solve_reachable`] with its scratch: `shifted` for the shifted planes,
/// `projected` for the fallback.
fn solve_reachable_in(
    planes: &[Plane],
    preferred: V3,
    max_speed: f64,
    current: V3,
    max_dv: f64,
    shifted: &mut Vec<Plane>,
    projected: &mut Vec<Plane>,
) -> V3 {
    let speed = norm2(current).sqrt();
    if max_dv >= speed + max_speed {
        // The speed ball lies within the reachable one.
        return solve_in(planes, 0, preferred, max_speed, projected);
    }
    if speed - max_dv >= max_speed {
        return scale(current, (speed - max_dv) / speed);
    }
    // Relative to `current`, the reachable ball is centred at the origin.
    shifted.clear();
    shifted.extend(planes.iter().map(|p| Plane { point: sub(p.point, current), normal: p.normal }));
    let preferred = sub(preferred, current);
    if speed + max_dv <= max_speed {
        // The reachable ball lies within the speed ball.
        return add(solve_in(shifted, 0, preferred, max_dv, projected), current);
    }
    // The speed sphere's tangent plane at the unit u, v·u <= max_speed; these
    // come first, the hard planes.
    let tangent = |u: V3| Plane { point: sub(scale(u, max_speed), current), normal: scale(u, -1.0) };
    shifted.insert(0, tangent(scale(current, 1.0 / speed)));
    let mut hard = 1;
    loop {
        let v = add(solve_in(shifted, hard, preferred, max_dv, projected), current);
        let s = norm2(v).sqrt();
        if hard == MAX_CUTS || s <= max_speed * (1.0 + SPEED_TOLERANCE) {
            return v;
        }
        shifted.insert(hard, tangent(scale(v, 1.0 / s)));
        hard += 1;
    }
}

/// The linear programs' scratch, kept from one call to the next so that a
/// fleet's step allocates nothing per vehicle.
#[derive(Clone, Debug, Default)]
pub struct Solver {
    shifted: Vec<Plane>,
    projected: Vec<Plane>,
}

impl Solver {
    /// [`solve_reachable`], with this scratch: the same result.
    pub fn solve_reachable(&mut self, planes: &[Plane], preferred: V3, max_speed: f64, current: V3, max_dv: f64) -> V3 {
        solve_reachable_in(planes, preferred, max_speed, current, max_dv, &mut self.shifted, &mut self.projected)
    }
}

/// One vehicle's new velocity among its neighbours.
#[must_use]
pub fn new_velocity(a: &Agent, neighbours: &[Agent], preferred: V3, max_speed: f64, tau: f64, dt: f64) -> V3 {
    let planes: Vec<Plane> = neighbours.iter().map(|b| plane(a, b, tau, dt)).collect();
    solve(&planes, preferred, max_speed)
}

/// [`new_velocity`] for a vehicle whose velocity can change by at most
/// `max_dv` (a_max·dt) within the step (see [`solve_reachable`]).
#[must_use]
pub fn new_velocity_reachable(
    a: &Agent,
    neighbours: &[Agent],
    preferred: V3,
    max_speed: f64,
    tau: f64,
    dt: f64,
    max_dv: f64,
) -> V3 {
    let planes: Vec<Plane> = neighbours.iter().map(|b| plane(a, b, tau, dt)).collect();
    solve_reachable(&planes, preferred, max_speed, a.velocity, max_dv)
}

/// Leaves of the k-d tree hold at most this many points.
const LEAF: usize = 16;

/// A node of the k-d tree: the points `begin..end` (in tree order) and
/// their bounding box; its children, when it has more than [`LEAF`] points,
/// are the next node and `right`.
#[derive(Clone, Copy, Debug)]
struct Node {
    lo: V3,
    hi: V3,
    begin: usize,
    end: usize,
    right: usize,
}

/// A k-d tree over points for the nearest neighbours within a distance
/// (the reference implementation's: built again for every step, each node
/// split along the widest side of its box — here at the median, so the
/// tree stays balanced however the points crowd). Its buffers are kept
/// from one build to the next.
#[derive(Clone, Debug, Default)]
pub struct KdTree {
    /// The points in tree order, each with its index.
    points: Vec<(V3, usize)>,
    nodes: Vec<Node>,
}

impl KdTree {
    /// The tree over `points`.
    #[must_use]
    pub fn new(points: &[V3]) -> Self {
        let mut t = Self::default();
        t.build(points);
        t
    }

    /// Rebuilds the tree over `points`.
    pub fn build(&mut self, points: &[V3]) {
        self.build_from(points.iter().copied());
    }

    fn build_from(&mut self, points: impl Iterator<Item = V3>) {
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

    /// The closest `max` points strictly within `distance` of `point`, point
    /// `exclude` left out, nearest first (ties by index), as (squared
    /// distance, index) into `found`.
    pub fn nearest(&self, point: V3, exclude: usize, distance: f64, max: usize, found: &mut Vec<(f64, usize)>) {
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
        points: &[V3],
        exclude: usize,
        distance: f64,
        max: usize,
        last: impl Iterator<Item = usize>,
        seeds: &mut Vec<(f64, usize)>,
        found: &mut Vec<(f64, usize)>,
    ) {
        let range = (distance * distance, 0);
        let point = points[exclude];
        let limit = limit_of(|j| points[j], points.len(), point, exclude, last, range, max, seeds);
        self.nearest_below(point, exclude, limit, max, found);
    }

    /// [`KdTree::nearest`] among the points whose (squared distance, index)
    /// is below `limit`, which the search starts from: the tighter, the
    /// less of the tree it visits.
    fn nearest_below(&self, point: V3, exclude: usize, limit: (f64, usize), max: usize, found: &mut Vec<(f64, usize)>) {
        found.clear();
        if max > 0 && !self.nodes.is_empty() {
            let mut limit = limit;
            self.search(0, point, exclude, &mut limit, max, found);
        }
    }

    /// Adds what node `id` holds below `limit` to `found`; once `found`
    /// holds `max`, the limit is its last.
    fn search(
        &self,
        id: usize,
        p: V3,
        exclude: usize,
        limit: &mut (f64, usize),
        max: usize,
        found: &mut Vec<(f64, usize)>,
    ) {
        let node = &self.nodes[id];
        if node.end - node.begin <= LEAF {
            for &(q, j) in &self.points[node.begin..node.end] {
                let e = norm2(sub(q, p));
                if !below((e, j), *limit) || j == exclude {
                    continue;
                }
                // Insertion into the sorted list, its last falling off when full.
                if found.len() < max {
                    found.push((e, j));
                }
                let mut at = found.len() - 1;
                while at > 0 && below((e, j), found[at - 1]) {
                    found[at] = found[at - 1];
                    at -= 1;
                }
                found[at] = (e, j);
                if found.len() == max {
                    *limit = found[max - 1];
                }
            }
            return;
        }
        let (l, r) = (id + 1, node.right);
        let (dl, dr) = (box_distance2(&self.nodes[l], p), box_distance2(&self.nodes[r], p));
        let ((first, d_first), (second, d_second)) = if dl <= dr { ((l, dl), (r, dr)) } else { ((r, dr), (l, dl)) };
        // A box at exactly the limit's distance may hold a point below it.
        if d_first <= limit.0 {
            self.search(first, p, exclude, limit, max, found);
            if d_second <= limit.0 {
                self.search(second, p, exclude, limit, max, found);
            }
        }
    }
}

/// Subtrees of at least this many points are built on two threads (the
/// same tree).
const PARALLEL_BUILD: usize = 4096;

/// The box of `points` and, when it holds more than [`LEAF`], the axis to
/// split it along (its widest side) with `points` partitioned at the median
/// along it.
fn partition(points: &mut [(V3, usize)]) -> (V3, V3, Option<usize>) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (p, _) in points.iter() {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if points.len() <= LEAF {
        return (lo, hi, None);
    }
    let side = |k: usize| hi[k] - lo[k];
    let axis = if side(0) >= side(1) && side(0) >= side(2) {
        0
    } else if side(1) >= side(2) {
        1
    } else {
        2
    };
    let mid = points.len() / 2;
    points.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    (lo, hi, Some(mid))
}

/// Adds the node of `points` (which start at `begin` in tree order) and its
/// subtree to `nodes`; returns its index.
fn split(points: &mut [(V3, usize)], begin: usize, nodes: &mut Vec<Node>) -> usize {
    let end = begin + points.len();
    let (lo, hi, mid) = partition(points);
    let id = nodes.len();
    nodes.push(Node { lo, hi, begin, end, right: 0 });
    if let Some(mid) = mid {
        let (left, right) = points.split_at_mut(mid);
        split(left, begin, nodes);
        nodes[id].right = split(right, begin + mid, nodes);
    }
    id
}

/// [`split`] into a new list of nodes, its halves built in parallel while
/// large: the same nodes in the same order.
fn split_parallel(points: &mut [(V3, usize)], begin: usize) -> Vec<Node> {
    if points.len() < PARALLEL_BUILD {
        let mut nodes = vec![];
        split(points, begin, &mut nodes);
        return nodes;
    }
    let end = begin + points.len();
    let (lo, hi, mid) = partition(points);
    let Some(mid) = mid else {
        return vec![Node { lo, hi, begin, end, right: 0 }];
    };
    let (left, right) = points.split_at_mut(mid);
    let (l, r) = rayon::join(|| split_parallel(left, begin), || split_parallel(right, begin + mid));
    let mut nodes = Vec::with_capacity(1 + l.len() + r.len());
    nodes.push(Node { lo, hi, begin, end, right: 1 + l.len() });
    let shift = |n: &Node, by: usize| Node { right: if n.right == 0 { 0 } else { n.right + by }, ..*n };
    nodes.extend(l.iter().map(|n| shift(n, 1)));
    nodes.extend(r.iter().map(|n| shift(n, 1 + l.len())));
    nodes
}

/// (squared distance, index) pairs in order: by distance, then index.
fn below(a: (f64, usize), b: (f64, usize)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

/// The squared distance from `p` to the node's box.
fn box_distance2(n: &Node, p: V3) -> f64 {
    let gap = |k: usize| (n.lo[k] - p[k]).max(p[k] - n.hi[k]).max(0.0);
    let (x, y, z) = (gap(0), gap(1), gap(2));
    x * x + y * y + z * z
}

/// Each point's closest `max` others strictly within `distance`, nearest
/// first (ties by index), itself excluded.
#[must_use]
pub fn neighbours(positions: &[V3], distance: f64, max: usize) -> Vec<Vec<usize>> {
    use rayon::prelude::*;
    let tree = KdTree::new(positions);
    positions
        .par_iter()
        .enumerate()
        .map_init(Vec::new, |found, (i, &p)| {
            tree.nearest(p, i, distance, max, found);
            found.iter().map(|e| e.1).collect()
        })
        .collect()
}

/// The search limit for the `max` nearest of `count` points (`position`
/// of each) to `p`, `exclude` left out, within `range`: the `max`-th
/// (squared distance, index) among the candidates `last` when they hold
/// `max` within range (every one of the `max` nearest is at most that), or
/// else `range`.
#[allow(clippy::too_many_arguments)]
fn limit_of(
    position: impl Fn(usize) -> V3,
    count: usize,
    p: V3,
    exclude: usize,
    last: impl Iterator<Item = usize>,
    range: (f64, usize),
    max: usize,
    seeds: &mut Vec<(f64, usize)>,
) -> (f64, usize) {
    seeds.clear();
    seeds.extend(
        last.filter(|&j| j < count && j != exclude)
            .map(|j| (norm2(sub(position(j), p)), j))
            .filter(|&c| below(c, range)),
    );
    if max == 0 || seeds.len() < max {
        return range;
    }
    // Every one of the `max` nearest is at most the `max`-th seed.
    let (_, &mut (e, j), _) = seeds.select_nth_unstable_by(max - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    (e, j + 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_in_cube(r: &mut Rng, half: f64) -> V3 {
        [(r.next_f64() - 0.5) * 2.0 * half, (r.next_f64() - 0.5) * 2.0 * half, (r.next_f64() - 0.5) * 2.0 * half]
    }

    /// Up to eight random planes, each allowing `inside` with a margin in
    /// [0, 1) (so that the planes leave room) when `feasible`, or passing
    /// anywhere near it otherwise.
    fn random_planes(r: &mut Rng, inside: V3, feasible: bool) -> Vec<Plane> {
        let n = 1 + (r.next_f64() * 8.0) as usize;
        (0..n)
            .map(|_| {
                let normal = unit(random_in_cube(r, 0.5));
                let margin = if feasible { r.next_f64() } else { (r.next_f64() - 0.5) * 2.0 };
                Plane { point: sub(inside, scale(normal, margin)), normal }
            })
            .collect()
    }

    fn worst_violation(planes: &[Plane], v: V3) -> f64 {
        planes.iter().map(|p| dot(sub(p.point, v), p.normal)).fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn the_result_keeps_every_plane_it_can_and_is_nearest() {
        // Random feasible sets (the origin is allowed): the result keeps
        // every plane and the ball, and no sampled allowed velocity is
        // nearer the preferred one.
        let mut r = Rng::new(90, 0);
        for _ in 0..500 {
            let planes = random_planes(&mut r, [0.0; 3], true);
            let pref = random_in_cube(&mut r, 3.0);
            let v = solve(&planes, pref, 2.0);
            assert!(norm2(v) <= 4.0 + 1e-9);
            assert!(worst_violation(&planes, v) <= 1e-9, "plane broken");
            let best = norm2(sub(v, pref));
            for _ in 0..200 {
                let c = random_in_cube(&mut r, 2.0);
                if norm2(c) <= 4.0 && worst_violation(&planes, c) <= 0.0 {
                    assert!(norm2(sub(c, pref)) >= best - 1e-9, "a nearer allowed velocity exists");
                }
            }
        }
    }

    #[test]
    fn when_nothing_keeps_every_plane_the_violation_is_least() {
        let mut r = Rng::new(92, 0);
        let mut infeasible = 0;
        for _ in 0..500 {
            let planes = random_planes(&mut r, [0.0; 3], false);
            let v = solve(&planes, random_in_cube(&mut r, 3.0), 2.0);
            assert!(norm2(v) <= 4.0 + 1e-9);
            let worst = worst_violation(&planes, v);
            if worst <= 1e-9 {
                continue;
            }
            infeasible += 1;
            for _ in 0..200 {
                let c = random_in_cube(&mut r, 2.0);
                if norm2(c) <= 4.0 {
                    assert!(worst_violation(&planes, c) >= worst - 1e-9, "a less violating velocity exists");
                }
            }
        }
        assert!(infeasible > 50, "{infeasible}");
    }

    #[test]
    fn infeasible_planes_give_the_least_violation() {
        // Two opposite planes that leave nothing: the velocity half way.
        let planes = [
            Plane { point: [1.0, 0.0, 0.0], normal: [1.0, 0.0, 0.0] },
            Plane { point: [-1.0, 0.0, 0.0], normal: [-1.0, 0.0, 0.0] },
        ];
        let v = solve(&planes, [0.3, 0.0, 0.0], 5.0);
        assert!(v[0].abs() < 1e-9, "{v:?}");
        // And within reach of a current velocity that allows it.
        let v = solve_reachable(&planes, [0.3, 0.0, 0.0], 5.0, [0.5, 0.2, 0.0], 1.0);
        assert!(v[0].abs() < 1e-9 && norm2(sub(v, [0.5, 0.2, 0.0])) <= 1.0 + 1e-9, "{v:?}");
    }

    /// A random case for [`solve_reachable`]: (current, max_dv, max_speed).
    fn random_dynamics(r: &mut Rng) -> (V3, f64, f64) {
        let max_speed = 1.0 + 2.0 * r.next_f64();
        let current = scale(unit(random_in_cube(r, 0.5)), max_speed * r.next_f64().sqrt());
        (current, 0.05 + r.next_f64() * max_speed, max_speed)
    }

    #[test]
    fn the_reachable_result_keeps_the_planes_the_ball_and_the_speed_and_is_nearest() {
        let mut r = Rng::new(93, 0);
        for _ in 0..500 {
            let (current, max_dv, max_speed) = random_dynamics(&mut r);
            // The planes allow the current velocity, so the set is not empty.
            let planes = random_planes(&mut r, current, true);
            let pref = random_in_cube(&mut r, 2.0 * max_speed);
            let v = solve_reachable(&planes, pref, max_speed, current, max_dv);
            assert!(norm2(sub(v, current)) <= max_dv * max_dv * (1.0 + 1e-9) + 1e-12, "out of reach");
            assert!(norm2(v).sqrt() <= max_speed * (1.0 + 1e-3), "too fast: {} > {max_speed}", norm2(v).sqrt());
            assert!(worst_violation(&planes, v) <= 1e-9, "plane broken");
            let best = norm2(sub(v, pref));
            for _ in 0..300 {
                let c = add(current, random_in_cube(&mut r, max_dv));
                if norm2(sub(c, current)) <= max_dv * max_dv
                    && norm2(c) <= max_speed * max_speed
                    && worst_violation(&planes, c) <= 0.0
                {
                    assert!(norm2(sub(c, pref)) >= best - 1e-9, "a nearer allowed velocity exists");
                }
            }
        }
    }

    #[test]
    fn the_reachable_fallback_keeps_the_ball_and_the_speed_and_violates_least() {
        let mut r = Rng::new(94, 0);
        let mut infeasible = 0;
        for _ in 0..500 {
            let (current, max_dv, max_speed) = random_dynamics(&mut r);
            let planes = random_planes(&mut r, current, false);
            let v = solve_reachable(&planes, random_in_cube(&mut r, 2.0 * max_speed), max_speed, current, max_dv);
            assert!(norm2(sub(v, current)) <= max_dv * max_dv * (1.0 + 1e-9) + 1e-12, "out of reach");
            assert!(norm2(v).sqrt() <= max_speed * (1.0 + 1e-3), "too fast: {} > {max_speed}", norm2(v).sqrt());
            let worst = worst_violation(&planes, v);
            if worst <= 1e-9 {
                continue;
            }
            infeasible += 1;
            for _ in 0..300 {
                let c = add(current, random_in_cube(&mut r, max_dv));
                if norm2(sub(c, current)) <= max_dv * max_dv && norm2(c) <= max_speed * max_speed {
                    assert!(worst_violation(&planes, c) >= worst - 1e-9, "a less violating velocity exists");
                }
            }
        }
        assert!(infeasible > 50, "{infeasible}");
    }

    #[test]
    fn the_reachable_set_is_the_reference_one_when_it_does_not_bind() {
        let mut r = Rng::new(95, 0);
        for _ in 0..200 {
            let planes = random_planes(&mut r, [0.0; 3], true);
            let pref = random_in_cube(&mut r, 3.0);
            let current = random_in_cube(&mut r, 1.0);
            // A ball around the current velocity that holds the speed ball.
            let v = solve_reachable(&planes, pref, 2.0, current, 2.0 + norm2(current).sqrt());
            assert_eq!(v, solve(&planes, pref, 2.0));
        }
        // Beyond the speed limit by more than the reach: the slowest reachable.
        let v = solve_reachable(&[], [3.0, 0.0, 0.0], 1.0, [2.0, 0.0, 0.0], 0.5);
        assert!((v[0] - 1.5).abs() < 1e-12 && v[1] == 0.0 && v[2] == 0.0, "{v:?}");
    }

    /// Two vehicles fly head on to each other's start; the closest they come
    /// and where they end.
    fn head_on(max_dv: Option<f64>) -> (f64, [V3; 2], f64) {
        let radius = 0.5;
        let mut p = [[-10.0, 0.0, 0.0], [10.0, 0.0, 0.01]];
        let mut v = [[0.0; 3]; 2];
        let goal = [[10.0, 0.0, 0.0], [-10.0, 0.0, 0.0]];
        let dt = 0.1;
        let (mut closest, mut largest_dv) = (f64::INFINITY, 0.0f64);
        for _ in 0..400 {
            let agents: Vec<Agent> = (0..2).map(|i| Agent { position: p[i], velocity: v[i], radius }).collect();
            let mut next = [[0.0; 3]; 2];
            for i in 0..2 {
                let to = sub(goal[i], p[i]);
                let pref = if norm2(to) > 1.0 { unit(to) } else { to };
                let other = &agents[1 - i..2 - i];
                next[i] = match max_dv {
                    None => new_velocity(&agents[i], other, pref, 1.5, 5.0, dt),
                    Some(dv) => new_velocity_reachable(&agents[i], other, pref, 1.5, 5.0, dt, dv),
                };
            }
            for i in 0..2 {
                largest_dv = largest_dv.max(norm2(sub(next[i], v[i])).sqrt());
                v[i] = next[i];
                p[i] = add(p[i], scale(v[i], dt));
            }
            closest = closest.min(norm2(sub(p[0], p[1])).sqrt());
        }
        let off = [norm2(sub(p[0], goal[0])).sqrt(), norm2(sub(p[1], goal[1])).sqrt()];
        assert!(off[0] < 0.5 && off[1] < 0.5, "{p:?}");
        assert!(closest >= 2.0 * radius - 1e-6, "they touched: {closest}");
        (closest, p, largest_dv)
    }

    #[test]
    fn two_vehicles_head_on_pass_each_other_clear() {
        head_on(None);
    }

    #[test]
    fn two_vehicles_head_on_pass_each_other_clear_with_an_acceleration_limit() {
        // 1 m/s² at 0.1 s steps.
        let (_, _, largest_dv) = head_on(Some(0.1));
        assert!(largest_dv <= 0.1 + 1e-9, "{largest_dv}");
    }

    fn brute_force(pts: &[V3], i: usize, distance: f64, max: usize) -> Vec<usize> {
        let mut all: Vec<(f64, usize)> = (0..pts.len())
            .filter(|&j| j != i)
            .map(|j| (norm2(sub(pts[j], pts[i])), j))
            .filter(|e| e.0 < distance * distance)
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.truncate(max);
        all.into_iter().map(|e| e.1).collect()
    }

    #[test]
    fn the_tree_finds_the_closest_neighbours_as_brute_force_does() {
        let mut r = Rng::new(91, 0);
        let pts: Vec<V3> = (0..400).map(|_| [r.next_f64() * 50.0, r.next_f64() * 50.0, r.next_f64() * 10.0]).collect();
        for (i, got) in neighbours(&pts, 6.0, 10).iter().enumerate() {
            assert_eq!(got, &brute_force(&pts, i, 6.0, 10));
        }
        // A crowd: every point within range of most others.
        let crowd: Vec<V3> = (0..300).map(|_| random_in_cube(&mut r, 3.0)).collect();
        for (i, got) in neighbours(&crowd, 15.0, 10).iter().enumerate() {
            assert_eq!(got, &brute_force(&crowd, i, 15.0, 10));
        }
    }

    #[test]
    fn ties_go_by_index() {
        // A lattice with repeated points: many equal distances.
        let pts: Vec<V3> = (0..500).map(|k| [(k % 7) as f64, ((k / 7) % 5) as f64, ((k / 35) % 3) as f64]).collect();
        for (distance, max) in [(1.0, 10), (1.5, 30), (4.0, 7), (10.0, 0)] {
            for (i, got) in neighbours(&pts, distance, max).iter().enumerate() {
                assert_eq!(got, &brute_force(&pts, i, distance, max), "{i} {distance} {max}");
            }
        }
        assert!(neighbours(&[], 1.0, 3).is_empty());
    }
}
