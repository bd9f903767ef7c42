//! [`MeshIndex`], the inside test: a closed mesh in a bounding volume
//! hierarchy, a point's winding number counted along the shortest axis ray
//! out; and [`long_cylinder`], the long mesh its benchmark and tests query.

use super::{Mesh, MeshError, MeshStats, validate_solid};

/// Most triangles in a leaf of a [`MeshIndex`]'s bounding volume hierarchy.
const LEAF: usize = 4;

/// A closed mesh prepared for fast inside tests.
///
/// The test casts a ray from the query point along one axis and sums the
/// signs of the triangles it crosses: +1 where the ray leaves through a
/// triangle (its outward normal points along the ray), -1 where it enters.
/// The sum is the winding number of the surface around the point, and the
/// point is inside when it is not zero (the nonzero rule). So a mesh made of
/// closed parts that overlap, as modelling tools export a figure built of
/// parts, is the union of its parts: the overlap is inside, not a hole as a
/// parity count would make it. A cavity modelled as an inward-facing inner
/// surface still winds to zero and stays empty.
///
/// The triangles are held in a bounding volume hierarchy (boxes split at
/// the median centroid along their longest side, at most four triangles a
/// leaf), so a ray only looks at the triangles whose boxes it meets. The ray
/// goes the shortest way out of the mesh's bounding box (of +x, -x, +y, -y,
/// +z, -z, the first of the shortest), so it stays short whichever way a
/// long mesh lies: a ray along the length of a long, dense mesh would meet
/// box after box. For a closed, consistently oriented mesh the winding
/// number does not depend on the ray, so the choice only changes the work.
///
/// Ties are broken consistently: a point whose projection (onto the plane
/// across the ray) lies exactly on a projected edge or vertex counts for the
/// triangles on one fixed side, as if it were nudged by an infinitesimal,
/// fixed offset. Edge functions are evaluated from a canonical endpoint, so
/// two triangles sharing an edge see exactly opposite values. Thus points on
/// grid lines that align with the mesh's edges and vertices (the usual case
/// for sampling lattices) are classified correctly; only points within
/// rounding error of the surface itself may go either way.
#[derive(Debug, Clone)]
pub struct MeshIndex {
    stats: MeshStats,
    /// The triangles, in the order of the hierarchy's leaves.
    tris: Vec<[[f64; 3]; 3]>,
    /// The hierarchy, root first; a node's first child follows it.
    nodes: Vec<Node>,
}

/// A node of the bounding volume hierarchy.
#[derive(Debug, Clone, Copy)]
struct Node {
    /// Smallest corner of the box of its triangles.
    lo: [f64; 3],
    /// Largest corner.
    hi: [f64; 3],
    /// A leaf: its first triangle in `tris`. Otherwise: its second child.
    first: u32,
    /// A leaf: how many triangles (at least 1). Otherwise 0.
    count: u32,
}

/// Twice the signed area of (u, v, q), positive when q is left of u→v.
/// Evaluated from the lexicographically smaller endpoint so that
/// `edge(v, u, q) == -edge(u, v, q)` exactly.
fn edge(u: [f64; 2], v: [f64; 2], q: [f64; 2]) -> f64 {
    let raw = |u: [f64; 2], v: [f64; 2]| (v[0] - u[0]) * (q[1] - u[1]) - (v[1] - u[1]) * (q[0] - u[0]);
    if u[0] < v[0] || (u[0] == v[0] && u[1] <= v[1]) { raw(u, v) } else { -raw(v, u) }
}

/// Tie-break for a point exactly on the line of edge u→v of a
/// counter-clockwise triangle: inside when nudging the point by
/// (ε, ε²) moves it to the left of the edge.
fn owns_edge(u: [f64; 2], v: [f64; 2]) -> bool {
    let (dy, dz) = (v[0] - u[0], v[1] - u[1]);
    dz < 0.0 || (dz == 0.0 && dy > 0.0)
}

fn yz(p: [f64; 3]) -> [f64; 2] {
    [p[1], p[2]]
}

/// A ray along an axis: `axis` (0, 1, 2 for x, y, z) and its direction.
#[derive(Debug, Clone, Copy)]
struct Ray {
    axis: usize,
    forward: bool,
}

impl Ray {
    /// `p` in the ray's frame: (along the ray, then the two other axes in
    /// cyclic order), so that the ray runs along +x of the frame. For +x
    /// this is `p` itself.
    fn local(self, p: [f64; 3]) -> [f64; 3] {
        let k = self.axis;
        let w = if self.forward { p[k] } else { -p[k] };
        [w, p[(k + 1) % 3], p[(k + 2) % 3]]
    }

    /// Whether the ray from `p` can meet anything in the box `lo`..`hi`.
    fn meets(self, p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
        let k = self.axis;
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let ahead = if self.forward { hi[k] > p[k] } else { lo[k] < p[k] };
        ahead && p[a] >= lo[a] && p[a] <= hi[a] && p[b] >= lo[b] && p[b] <= hi[b]
    }

    /// The sign of triangle `t`'s crossing by the ray from `p`: +1 leaving
    /// the solid, -1 entering, 0 not crossed (or seen edge-on).
    fn crossing(self, t: &[[f64; 3]; 3], p: [f64; 3]) -> i64 {
        let [a, b, c] = t.map(|v| self.local(v));
        let q = self.local(p);
        if a[0].max(b[0]).max(c[0]) <= q[0] {
            return 0;
        }
        let o = edge(yz(a), yz(b), yz(c));
        // In the ray's frame the ray leaves through a triangle whose
        // projection winds counter-clockwise; the frame is a mirror image
        // of the mesh's for the negative directions.
        let (t, sign) = if o > 0.0 {
            ([a, b, c], 1)
        } else if o < 0.0 {
            ([a, c, b], -1)
        } else {
            // Edge-on triangles are never crossed.
            return 0;
        };
        if !crosses(&t, q) {
            return 0;
        }
        if self.forward { sign } else { -sign }
    }
}

impl MeshIndex {
    /// Validates `mesh` as a solid (see [`validate_solid`]) and builds the
    /// index.
    pub fn new(mesh: &Mesh) -> Result<Self, MeshError> {
        let stats = validate_solid(mesh)?;
        let corners = |t: &[u32; 3]| t.map(|i| mesh.vertices[i as usize]);
        // Centroids (times 3) with the triangle's number: the build orders
        // these, contiguous, and breaks ties by number, so the hierarchy is
        // a function of the mesh alone.
        let mut items: Vec<([f64; 3], u32)> = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let [a, b, c] = corners(t);
                // Fits: validation refuses more than MAX_TRIANGLES.
                ([a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]], i as u32)
            })
            .collect();
        let mut nodes: Vec<Node> = Vec::with_capacity(2 * items.len() / LEAF + 1);
        let empty = Node { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], first: 0, count: 0 };
        // (range of `items`, the node whose second child this is).
        let mut stack: Vec<(usize, usize, Option<usize>)> = vec![(0, items.len(), None)];
        while let Some((start, end, parent)) = stack.pop() {
            let at = nodes.len();
            if let Some(parent) = parent {
                if let Some(n) = nodes.get_mut(parent) {
                    n.first = at as u32;
                }
            }
            let len = end - start;
            if len <= LEAF {
                // `start` and `len` fit in u32 (at most MAX_TRIANGLES).
                nodes.push(Node { first: start as u32, count: len.max(1) as u32, ..empty });
                continue;
            }
            let slice = &mut items[start..end];
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for (c, _) in slice.iter() {
                for k in 0..3 {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            let mut axis = 0;
            for k in 1..3 {
                if hi[k] - lo[k] > hi[axis] - lo[axis] {
                    axis = k;
                }
            }
            let mid = len / 2;
            slice.select_nth_unstable_by(mid, |x, y| x.0[axis].total_cmp(&y.0[axis]).then(x.1.cmp(&y.1)));
            nodes.push(empty);
            // The first child is built next, so it lands at `at + 1`.
            stack.push((start + mid, end, Some(at)));
            stack.push((start, start + mid, None));
        }
        // The order alone, so that the centroids are freed before the
        // triangles are copied (memory peaks here).
        let order: Vec<u32> = items.iter().map(|&(_, i)| i).collect();
        drop(items);
        let tris: Vec<[[f64; 3]; 3]> = order.iter().map(|&i| corners(&mesh.triangles[i as usize])).collect();
        drop(order);
        // Boxes, children before parents (every child comes after its
        // parent).
        for i in (0..nodes.len()).rev() {
            let n = nodes[i];
            let (mut lo, mut hi) = (n.lo, n.hi);
            let mut grow = |l: [f64; 3], h: [f64; 3]| {
                for k in 0..3 {
                    lo[k] = lo[k].min(l[k]);
                    hi[k] = hi[k].max(h[k]);
                }
            };
            if n.count > 0 {
                let from = n.first as usize;
                for t in tris.get(from..from + n.count as usize).unwrap_or_default() {
                    for v in t {
                        grow(*v, *v);
                    }
                }
            } else {
                for c in [i + 1, n.first as usize] {
                    if let Some(child) = nodes.get(c) {
                        grow(child.lo, child.hi);
                    }
                }
            }
            nodes[i].lo = lo;
            nodes[i].hi = hi;
        }
        Ok(Self { stats, tris, nodes })
    }

    /// The solid's statistics, from validation.
    pub fn stats(&self) -> &MeshStats {
        &self.stats
    }

    /// Whether `p` is inside the solid: its [winding number](Self::winding)
    /// is not zero. Points outside the bounding box and non-finite points
    /// are outside; points on the surface may go either way.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        self.winding(p) != 0
    }

    /// The winding number of the surface around `p`: how many times the
    /// surface wraps it, counted with orientation (1 inside one part, 2
    /// where two parts overlap, 0 outside or in a cavity). 0 for points
    /// outside the bounding box and non-finite points.
    pub fn winding(&self, p: [f64; 3]) -> i64 {
        let (lo, hi) = (self.stats.bbox_min, self.stats.bbox_max);
        if !(0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]) {
            return 0;
        }
        self.winding_along(p, Self::shortest_way_out(p, lo, hi))
    }

    /// Of the six axis directions, the first of those leaving the box
    /// `lo`..`hi` soonest from `p`.
    fn shortest_way_out(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> Ray {
        let mut best = (f64::INFINITY, Ray { axis: 0, forward: true });
        for axis in 0..3 {
            for (forward, d) in [(true, hi[axis] - p[axis]), (false, p[axis] - lo[axis])] {
                if d < best.0 {
                    best = (d, Ray { axis, forward });
                }
            }
        }
        best.1
    }

    /// The winding number around `p` counted along `ray`.
    fn winding_along(&self, p: [f64; 3], ray: Ray) -> i64 {
        self.winding_counted(p, ray).0
    }

    /// [`Self::winding_along`], and how many nodes it looked at.
    fn winding_counted(&self, p: [f64; 3], ray: Ray) -> (i64, usize) {
        let mut visited = 0usize;
        let mut winding = 0i64;
        // Median splits halve every range, so the depth is at most
        // log2(MAX_TRIANGLES) + 1 < 64.
        let mut stack = [0u32; 64];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let i = stack[top];
            let Some(n) = self.nodes.get(i as usize) else { continue };
            visited += 1;
            if !ray.meets(p, n.lo, n.hi) {
                continue;
            }
            if n.count > 0 {
                let from = n.first as usize;
                for t in self.tris.get(from..from + n.count as usize).unwrap_or_default() {
                    winding += ray.crossing(t, p);
                }
            } else if top + 2 <= stack.len() {
                stack[top] = n.first;
                stack[top + 1] = i + 1;
                top += 2;
            }
        }
        (winding, visited)
    }
}

/// Whether the +x ray from `p` crosses triangle `t` (projection CCW).
fn crosses(t: &[[f64; 3]; 3], p: [f64; 3]) -> bool {
    let q = yz(p);
    let [a, b, c] = t.map(yz);
    let mut w = [0.0; 3];
    for (k, (u, v)) in [(b, c), (c, a), (a, b)].into_iter().enumerate() {
        let e = edge(u, v, q);
        if e < 0.0 || (e == 0.0 && !owns_edge(u, v)) {
            return false;
        }
        w[k] = e;
    }
    let sum = w[0] + w[1] + w[2];
    if sum.is_nan() || sum <= 0.0 {
        return false;
    }
    let x = (w[0] * t[0][0] + w[1] * t[1][0] + w[2] * t[2][0]) / sum;
    x > p[0]
}

/// A long thin cylinder along x (a mesh the inside test's benchmark and
/// tests query: long along one axis, dense across), `segments` around and about square
/// triangles, `ratio` times as long as it is wide (radius 1). Each ring is
/// turned half a segment from the last, so that no side triangle is seen
/// edge-on along x (as a scanned or modelled rod is not exactly straight).
#[must_use]
pub fn long_cylinder(segments: u32, ratio: f64) -> Mesh {
    let step = 2.0 * std::f64::consts::PI / f64::from(segments);
    let length = 2.0 * ratio;
    let rings = (length / step).ceil().max(1.0) as u32;
    let mut vertices = Vec::new();
    for i in 0..=rings {
        let x = length * f64::from(i) / f64::from(rings);
        let turn = if i % 2 == 0 { 0.0 } else { 0.5 * step };
        for j in 0..segments {
            let a = f64::from(j) * step + turn;
            vertices.push([x, a.cos(), a.sin()]);
        }
    }
    let at = |i: u32, j: u32| i * segments + j % segments;
    let mut triangles = Vec::new();
    for i in 0..rings {
        for j in 0..segments {
            // Outward: counter-clockwise seen from outside.
            if i % 2 == 0 {
                triangles.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
                triangles.push([at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)]);
            } else {
                triangles.push([at(i, j), at(i + 1, j + 1), at(i + 1, j)]);
                triangles.push([at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
            }
        }
    }
    let c0 = vertices.len() as u32;
    vertices.push([0.0, 0.0, 0.0]);
    let c1 = vertices.len() as u32;
    vertices.push([length, 0.0, 0.0]);
    for j in 0..segments {
        triangles.push([c0, at(0, j + 1), at(0, j)]);
        triangles.push([c1, at(rings, j), at(rings, j + 1)]);
    }
    Mesh { vertices, triangles }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::geom::mesh::fixtures::{cube, tetra};
    use crate::math::AsVec3;
    use std::collections::HashMap;

    #[test]
    fn inside_points() {
        let idx = MeshIndex::new(&cube()).unwrap();
        // A lattice that hits the cube's edges, vertices and face diagonals
        // in projection exactly.
        for i in -2..=6 {
            for j in -2..=6 {
                for k in -2..=6 {
                    let p = [f64::from(i) * 0.25, f64::from(j) * 0.25, f64::from(k) * 0.25];
                    let strictly_in = p.iter().all(|&c| c > 0.0 && c < 1.0);
                    let strictly_out = p.iter().any(|&c| !(0.0..=1.0).contains(&c));
                    if strictly_in {
                        assert!(idx.contains(p), "{p:?}");
                    }
                    if strictly_out {
                        assert!(!idx.contains(p), "{p:?}");
                    }
                }
            }
        }
        assert!(!idx.contains([f64::NAN, 0.5, 0.5]));
        let t = MeshIndex::new(&tetra()).unwrap();
        assert!(t.contains([0.1, 0.1, 0.1]));
        assert!(t.contains([0.3, 0.3, 0.3]));
        assert!(!t.contains([0.34, 0.34, 0.34]));
        assert!(!t.contains([0.5, 0.5, 0.1]));
        assert!(!t.contains([-0.1, 0.1, 0.1]));
    }

    /// A UV sphere of radius 1 with `n` rings: closed, outward.
    fn sphere(n: u32) -> Mesh {
        let mut vertices = vec![[0.0, 0.0, 1.0]];
        let seg = 2 * n;
        for i in 1..n {
            let th = std::f64::consts::PI * f64::from(i) / f64::from(n);
            for j in 0..seg {
                let ph = 2.0 * std::f64::consts::PI * f64::from(j) / f64::from(seg);
                vertices.push([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]);
            }
        }
        vertices.push([0.0, 0.0, -1.0]);
        let bottom = vertices.len() as u32 - 1;
        let at = |i: u32, j: u32| 1 + (i - 1) * seg + (j % seg);
        let mut triangles = Vec::new();
        for j in 0..seg {
            triangles.push([0, at(1, j), at(1, j + 1)]);
            triangles.push([bottom, at(n - 1, j + 1), at(n - 1, j)]);
        }
        for i in 1..n - 1 {
            for j in 0..seg {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        Mesh { vertices, triangles }
    }

    #[test]
    fn many_queries_on_a_sphere() {
        let m = sphere(64);
        let idx = MeshIndex::new(&m).unwrap();
        let v = idx.stats().volume;
        assert!((v - 4.0 / 3.0 * std::f64::consts::PI).abs() < 0.01, "{v}");
        // 200k points on a lattice (deterministic), away from the surface.
        let mut inside = 0usize;
        let n = 58;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let p = [i, j, k].map(|c| -1.1 + 2.2 * f64::from(c) / f64::from(n - 1));
                    let r = p.vec3().norm();
                    let got = idx.contains(p);
                    if r < 0.99 {
                        assert!(got, "{p:?}");
                    } else if r > 1.0 {
                        assert!(!got, "{p:?}");
                    }
                    inside += usize::from(got);
                }
            }
        }
        assert!(inside > 0);
    }

    /// The boundary of a union of unit voxels, each square face split into
    /// two triangles (alternating diagonals), welded by coordinates.
    fn voxels(cells: &[[i32; 3]]) -> Mesh {
        let mut ids: HashMap<[i32; 3], u32> = HashMap::new();
        let mut mesh = Mesh::default();
        let mut id = |p: [i32; 3], mesh: &mut Mesh| {
            *ids.entry(p).or_insert_with(|| {
                mesh.vertices.push(p.map(f64::from));
                mesh.vertices.len() as u32 - 1
            })
        };
        for (n, &c) in cells.iter().enumerate() {
            for a in 0..3 {
                let (u, v) = ((a + 1) % 3, (a + 2) % 3);
                for side in [0, 1] {
                    let mut nb = c;
                    nb[a] += if side == 1 { 1 } else { -1 };
                    if cells.contains(&nb) {
                        continue;
                    }
                    let mut base = c;
                    base[a] += side;
                    let corner = |du: i32, dv: i32| {
                        let mut p = base;
                        p[u] += du;
                        p[v] += dv;
                        p
                    };
                    let mut q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)];
                    if side == 0 {
                        q.reverse();
                    }
                    let q = q.map(|p| id(p, &mut mesh));
                    if (n + a) % 2 == 0 {
                        mesh.triangles.push([q[0], q[1], q[2]]);
                        mesh.triangles.push([q[0], q[2], q[3]]);
                    } else {
                        mesh.triangles.push([q[1], q[2], q[3]]);
                        mesh.triangles.push([q[1], q[3], q[0]]);
                    }
                }
            }
        }
        mesh
    }

    #[test]
    fn voxel_ring_with_exact_ties() {
        // A 3x3 ring with a hole through it (genus 1), a tower on one
        // corner and a bump underneath: concave, with many projected edges
        // and vertices on the query lattice.
        let mut cells = Vec::new();
        for x in 0..3 {
            for y in 0..3 {
                if (x, y) != (1, 1) {
                    cells.push([x, y, 0]);
                }
            }
        }
        cells.push([0, 0, 1]);
        cells.push([0, 0, 2]);
        cells.push([2, 1, -1]);
        let m = voxels(&cells);
        let idx = MeshIndex::new(&m).unwrap();
        assert!((idx.stats().volume - cells.len() as f64).abs() < 1e-12);
        let filled = |p: [f64; 3]| cells.contains(&p.map(|c| c.floor() as i32));
        let mut checked = 0;
        for i in -4..=16 {
            for j in -4..=16 {
                for k in -8..=16 {
                    let p = [i, j, k].map(|c| f64::from(c) * 0.25);
                    let mut probes = [false; 8];
                    for (n, probe) in probes.iter_mut().enumerate() {
                        let d = [n & 1, (n >> 1) & 1, (n >> 2) & 1].map(|b| if b == 1 { 0.01 } else { -0.01 });
                        *probe = filled([p[0] + d[0], p[1] + d[1], p[2] + d[2]]);
                    }
                    if probes.iter().all(|&b| b) {
                        assert!(idx.contains(p), "{p:?} should be inside");
                        checked += 1;
                    } else if probes.iter().all(|&b| !b) {
                        assert!(!idx.contains(p), "{p:?} should be outside");
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 5000, "{checked}");
    }

    #[test]
    fn rotated_cube_matches_analytic() {
        let (a, b) = (0.7f64, 0.3f64);
        let rot = |p: [f64; 3]| {
            // Rotate about z by a, then about x by b.
            let (sa, ca) = a.sin_cos();
            let (sb, cb) = b.sin_cos();
            let q = [ca * p[0] - sa * p[1], sa * p[0] + ca * p[1], p[2]];
            [q[0], cb * q[1] - sb * q[2], sb * q[1] + cb * q[2]]
        };
        let unrot = |p: [f64; 3]| {
            let (sa, ca) = a.sin_cos();
            let (sb, cb) = b.sin_cos();
            let q = [p[0], cb * p[1] + sb * p[2], -sb * p[1] + cb * p[2]];
            [ca * q[0] + sa * q[1], -sa * q[0] + ca * q[1], q[2]]
        };
        let mut m = cube();
        for v in &mut m.vertices {
            *v = rot(*v);
        }
        let idx = MeshIndex::new(&m).unwrap();
        // A deterministic pseudo-random point cloud.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..100_000 {
            let p = [next() * 3.0 - 1.5, next() * 3.0 - 1.5, next() * 3.0 - 0.5];
            let q = unrot(p);
            let margin = q.iter().map(|&c| c.min(1.0 - c)).fold(f64::INFINITY, f64::min);
            if margin.abs() > 1e-9 {
                assert_eq!(idx.contains(p), margin > 0.0, "{p:?}");
            }
        }
    }

    /// Two closed parts in one mesh: `b` moved by `offset` and appended.
    fn two_parts(a: &Mesh, b: &Mesh, offset: [f64; 3], flip_b: bool) -> Mesh {
        let mut m = a.clone();
        let base = m.vertices.len() as u32;
        m.vertices.extend(b.vertices.iter().map(|p| [p[0] + offset[0], p[1] + offset[1], p[2] + offset[2]]));
        m.triangles.extend(b.triangles.iter().map(|t| {
            let t = t.map(|i| i + base);
            if flip_b { [t[0], t[2], t[1]] } else { t }
        }));
        m
    }

    #[test]
    fn overlapping_parts_are_their_union() {
        let s = sphere(24);
        let m = two_parts(&s, &s, [1.0, 0.3, 0.2], false);
        let idx = MeshIndex::new(&m).unwrap();
        // In the overlap (inside both): winding 2, inside. Parity would
        // call it outside.
        for p in [[0.5, 0.15, 0.1], [0.6, 0.2, 0.0], [0.4, 0.1, 0.2]] {
            assert_eq!(idx.winding(p), 2, "{p:?}");
            assert!(idx.contains(p), "{p:?}");
        }
        // In one part only.
        assert_eq!(idx.winding([-0.5, 0.0, 0.0]), 1);
        assert_eq!(idx.winding([1.6, 0.3, 0.2]), 1);
        // Outside both.
        assert_eq!(idx.winding([0.5, 1.2, -0.9]), 0);
        assert!(!idx.contains([0.5, 1.2, -0.9]));
    }

    /// The winding number along +x by brute force: every triangle, the
    /// sign of each the ray crosses.
    fn brute_winding(m: &Mesh, p: [f64; 3]) -> i64 {
        let ray = Ray { axis: 0, forward: true };
        m.triangles.iter().map(|t| ray.crossing(&t.map(|i| m.vertices[i as usize]), p)).sum()
    }

    #[test]
    fn every_ray_gives_the_same_winding() {
        // Overlapping parts (winding 2) around a cavity (winding 0), the
        // cavity's sphere coarser than the outer ones.
        let s = sphere(16);
        let mut inner = sphere(8);
        for p in &mut inner.vertices {
            *p = p.map(|c| c * 0.4);
        }
        let m = two_parts(&two_parts(&s, &s, [0.9, 0.2, -0.1], false), &inner, [0.0; 3], true);
        let idx = MeshIndex::new(&m).unwrap();
        let (lo, hi) = (idx.stats().bbox_min, idx.stats().bbox_max);
        let mut state = 0x1234_5678_9abc_def1_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut seen = [0usize; 3];
        for _ in 0..3000 {
            let p = [0, 1, 2].map(|k| lo[k] + (hi[k] - lo[k]) * next());
            let w = brute_winding(&m, p);
            for axis in 0..3 {
                for forward in [true, false] {
                    assert_eq!(idx.winding_along(p, Ray { axis, forward }), w, "{p:?} {axis} {forward}");
                }
            }
            assert_eq!(idx.winding(p), w, "{p:?}");
            seen[w.clamp(0, 2) as usize] += 1;
        }
        assert!(seen.iter().all(|&n| n > 50), "{seen:?}");
    }

    #[test]
    fn a_long_mesh_is_queried_across_not_along() {
        let m = long_cylinder(16, 300.0);
        let idx = MeshIndex::new(&m).unwrap();
        assert!(m.triangles.len() > 40_000, "{}", m.triangles.len());
        let (mut across, mut along) = (0usize, 0usize);
        let n = 400;
        for k in 0..n {
            // Points inside, spread along the length.
            let p = [600.0 * (k as f64 + 0.5) / n as f64, 0.3, -0.2];
            let ray = MeshIndex::shortest_way_out(p, idx.stats().bbox_min, idx.stats().bbox_max);
            assert_ne!(ray.axis, 0);
            let (w, visited) = idx.winding_counted(p, ray);
            assert_eq!(w, 1);
            across += visited;
            let (w, visited) = idx.winding_counted(p, Ray { axis: 0, forward: true });
            assert_eq!(w, 1);
            along += visited;
        }
        // Across, a query looks at a few dozen nodes wherever it is; along
        // the length, at every box between it and the end.
        assert!(across / n < 100, "{}", across / n);
        assert!(along > 20 * across, "{along} vs {across}");
    }

    #[test]
    fn inward_inner_surface_is_a_cavity() {
        let outer = sphere(24);
        let mut inner = sphere(12);
        for p in &mut inner.vertices {
            *p = p.map(|c| c * 0.5);
        }
        let m = two_parts(&outer, &inner, [0.0; 3], true);
        let idx = MeshIndex::new(&m).unwrap();
        assert_eq!(idx.winding([0.1, 0.05, 0.0]), 0);
        assert!(!idx.contains([0.1, 0.05, 0.0]));
        assert_eq!(idx.winding([0.75, 0.0, 0.05]), 1);
    }
}
