//! Sampling: a frame's shapes become a point set X that fills them, each
//! point with the colour of the part it lies in.
//!
//! Every shape tree is flattened into leaves (a primitive, the affine map
//! that places it, its colour). Each leaf is sampled in its own local frame
//! with a low-discrepancy sequence (Roberts' R_d) and the points are mapped
//! to the world, so a shape that only moves gives exactly the moved points,
//! and the same show always gives the same points. Solids (a shell too,
//! between its radii) are sampled as volumes, flat shapes (rectangles, discs, polygons, text, SVG drawings) as
//! areas in their plane, lines as lines and a point as itself.
//!
//! The points are shared out between leaves by measure, flat and thin parts
//! counted as if they were one vehicle spacing thick, so that a logo and a
//! solid in one frame are drawn at the same density. Where parts of a union
//! overlap, the overlap is sampled once.

use std::collections::BTreeMap;

use crate::geom::affine::Affine;
use crate::geom::assets::Assets;
use crate::geom::{mesh, svg};
use crate::ir::{Actor, Rgb, Shape};
use crate::math::{AsVec3, dist2};

/// The colour of a part that has none.
pub const DEFAULT_RGB: Rgb = Rgb::WHITE;

/// Points drawn to estimate a leaf's measure (its share of the budget).
const PROBE: u64 = 4096;

/// A part of a frame: points of one leaf share its colour and actor.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Part {
    /// LED colour, as sampled. The goals pass lights goals from the frame's
    /// own shapes instead ([`part_lights`]): a point set carried to a later
    /// frame (a hold, a rigid move) keeps the colours it was sampled in.
    pub rgb: Rgb,
    /// False where the shape is drawn with lights off.
    pub lit: bool,
    /// Index of the actor in the frame's scene.
    pub actor: usize,
    /// 3 for a solid, 2 for a flat shape, 1 for a line, 0 for a point.
    pub dim: u8,
    /// The world measure: volume (m³), area (m²), length (m) or 0.
    pub measure: f64,
}

/// A frame's point set.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct PointSet {
    /// The points, m.
    pub points: Vec<[f64; 3]>,
    /// For each point, the index of its part.
    pub part: Vec<u32>,
    /// The parts.
    pub parts: Vec<Part>,
}

/// Why a frame cannot be sampled.
#[derive(Clone, Debug, PartialEq)]
pub enum SampleError {
    /// A mesh or SVG file could not be read or used.
    File {
        /// The file.
        path: String,
        /// Why.
        reason: String,
        /// The actor it belongs to.
        actor: usize,
    },
}

/// The mesh and SVG assets of a run: those lowering stored, looked up by
/// the hash the IR names. The pass never reads a file: an IR without its
/// store (one read back from RON) gives `showc::io::changed`, not a read.
#[derive(Default)]
pub struct FileCache {
    assets: Assets,
    meshes: BTreeMap<String, Result<std::sync::Arc<MeshSolid>, String>>,
    svgs: BTreeMap<String, Result<std::sync::Arc<Vec<svg::Fill>>, String>>,
}

/// A closed mesh ready for inside tests.
pub struct MeshSolid {
    index: std::sync::Arc<mesh::MeshIndex>,
    min: [f64; 3],
    max: [f64; 3],
}

impl FileCache {
    /// A cache that takes assets from `assets` (lowering's store) only.
    #[must_use]
    pub fn with_assets(assets: Assets) -> Self {
        Self { assets, ..Self::default() }
    }

    fn mesh(&mut self, path: &str, sha256: &str) -> Result<std::sync::Arc<MeshSolid>, String> {
        let assets = &self.assets;
        self.meshes
            .entry(path.to_string())
            .or_insert_with(|| {
                let index = assets.mesh(sha256).ok_or_else(not_stored)?;
                let stats = *index.stats();
                Ok(std::sync::Arc::new(MeshSolid { index, min: stats.bbox_min, max: stats.bbox_max }))
            })
            .clone()
    }

    fn svg(&mut self, path: &str, sha256: &str) -> Result<std::sync::Arc<Vec<svg::Fill>>, String> {
        let assets = &self.assets;
        self.svgs.entry(path.to_string()).or_insert_with(|| assets.svg(sha256).ok_or_else(not_stored)).clone()
    }
}

/// Why a file the IR names is not in its store: the pass never reads a
/// file, so the IR must come from lowering in this run (one read back from
/// RON carries no files), and a file lowering read differently than the IR
/// says (its hash) is not there either.
fn not_stored() -> String {
    "no file with these contents was read when the show was lowered (the file changed since the show was checked, or the IR was read back without its files): compile the show again".into()
}

/// A primitive in its local frame.
enum Prim {
    Ball {
        r: f64,
    },
    /// Solid between radius `inner` and radius `outer`.
    Shell {
        outer: f64,
        inner: f64,
    },
    Cuboid {
        half: [f64; 3],
    },
    Cylinder {
        r: f64,
        half_h: f64,
    },
    Capsule {
        a: [f64; 3],
        b: [f64; 3],
        r: f64,
    },
    Torus {
        major: f64,
        minor: f64,
    },
    Cone {
        r: f64,
        half_h: f64,
    },
    Point,
    Segment {
        a: [f64; 3],
        b: [f64; 3],
    },
    Rect {
        half: [f64; 2],
    },
    Disc {
        r: f64,
    },
    /// Filled polygons in the X-Z plane (points are (x, z)), grouped
    /// into shapes each filled by its own rule.
    Area {
        index: svg::PolygonIndex,
        min: [f64; 2],
        max: [f64; 2],
    },
    /// Lit cells of a bitmap in the X-Z plane.
    Cells {
        cell: f64,
        origin: [f64; 2],
        cols: usize,
        rows: usize,
        on: Vec<bool>,
    },
    Solid {
        mesh: std::sync::Arc<MeshSolid>,
        map: Affine,
        inv: Affine,
    },
}

impl Prim {
    fn dim(&self) -> u8 {
        match self {
            Prim::Point => 0,
            Prim::Segment { .. } => 1,
            Prim::Rect { .. } | Prim::Disc { .. } | Prim::Area { .. } | Prim::Cells { .. } => 2,
            _ => 3,
        }
    }

    /// The local bounding box.
    fn bbox(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            Prim::Ball { r } | Prim::Shell { outer: r, .. } => ([-r, -r, -r], [*r, *r, *r]),
            Prim::Cuboid { half: h } => ([-h[0], -h[1], -h[2]], *h),
            Prim::Cylinder { r, half_h } | Prim::Cone { r, half_h } => ([-r, -r, -half_h], [*r, *r, *half_h]),
            Prim::Capsule { a, b, r } => {
                let lo = [a[0].min(b[0]) - r, a[1].min(b[1]) - r, a[2].min(b[2]) - r];
                let hi = [a[0].max(b[0]) + r, a[1].max(b[1]) + r, a[2].max(b[2]) + r];
                (lo, hi)
            }
            Prim::Torus { major, minor } => {
                let o = major + minor;
                ([-o, -o, -minor], [o, o, *minor])
            }
            Prim::Point => ([0.0; 3], [0.0; 3]),
            Prim::Segment { a, b } => {
                ([a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])], [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])])
            }
            Prim::Rect { half } => ([-half[0], 0.0, -half[1]], [half[0], 0.0, half[1]]),
            Prim::Disc { r } => ([-r, 0.0, -r], [*r, 0.0, *r]),
            Prim::Area { min, max, .. } => ([min[0], 0.0, min[1]], [max[0], 0.0, max[1]]),
            Prim::Cells { cell, origin, cols, rows, .. } => {
                #[allow(clippy::cast_precision_loss)]
                let (w, h) = (*cols as f64 * cell, *rows as f64 * cell);
                ([origin[0], 0.0, origin[1]], [origin[0] + w, 0.0, origin[1] + h])
            }
            Prim::Solid { mesh, map, .. } => {
                let a = map.apply(mesh.min);
                let b = map.apply(mesh.max);
                ([a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])], [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])])
            }
        }
    }

    /// Whether a local point lies in the primitive (for flat ones: in its
    /// plane, within `eps`, and inside the outline).
    fn contains(&self, p: [f64; 3], eps: f64) -> bool {
        match self {
            Prim::Ball { r } => p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= r * r,
            Prim::Shell { outer, inner } => {
                let d2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
                d2 <= outer * outer && d2 >= inner * inner
            }
            Prim::Cuboid { half } => (0..3).all(|i| p[i].abs() <= half[i]),
            Prim::Cylinder { r, half_h } => p[2].abs() <= *half_h && p[0] * p[0] + p[1] * p[1] <= r * r,
            Prim::Capsule { a, b, r } => seg_dist2(p, *a, *b) <= r * r,
            Prim::Torus { major, minor } => {
                let q = (p[0] * p[0] + p[1] * p[1]).sqrt() - major;
                q * q + p[2] * p[2] <= minor * minor
            }
            Prim::Cone { r, half_h } => {
                if p[2].abs() > *half_h || *half_h <= 0.0 {
                    return false;
                }
                let rad = r * (half_h - p[2]) / (2.0 * half_h);
                p[0] * p[0] + p[1] * p[1] <= rad * rad
            }
            Prim::Point => p.iter().all(|c| c.abs() <= eps),
            Prim::Segment { a, b } => seg_dist2(p, *a, *b) <= eps * eps,
            Prim::Rect { half } => p[1].abs() <= eps && p[0].abs() <= half[0] && p[2].abs() <= half[1],
            Prim::Disc { r } => p[1].abs() <= eps && p[0] * p[0] + p[2] * p[2] <= r * r,
            Prim::Area { index, .. } => p[1].abs() <= eps && index.contains([p[0], p[2]]),
            Prim::Cells { cell, origin, cols, rows, on } => {
                if p[1].abs() > eps {
                    return false;
                }
                let fx = (p[0] - origin[0]) / cell;
                let fz = (p[2] - origin[1]) / cell;
                if !(fx >= 0.0 && fz >= 0.0) {
                    return false;
                }
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let (i, j) = (fx as usize, fz as usize);
                i < *cols && j < *rows && on[j * cols + i]
            }
            Prim::Solid { mesh, inv, .. } => mesh.index.contains(inv.apply(p)),
        }
    }
}

fn seg_dist2(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = b.vec3() - a.vec3();
    let len2 = ab.dot(&ab);
    let t = if len2 > 0.0 { ((p.vec3() - a.vec3()).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    dist2(p, (a.vec3() + ab * t).into())
}

/// A primitive placed in the world.
struct Leaf {
    prim: Prim,
    to_world: Affine,
    /// `None` when the map is singular (a shape scaled to nothing).
    to_local: Option<Affine>,
    rgb: Rgb,
    lit: bool,
    actor: usize,
    /// World bounding box (of the local box's corners).
    min: [f64; 3],
    max: [f64; 3],
    /// Tolerance of flat and zero-volume inside tests, in local units.
    eps: f64,
}

impl Leaf {
    fn contains_world(&self, p: [f64; 3]) -> bool {
        let slack = 1e-9 * (1.0 + (self.max.vec3() - self.min.vec3()).norm());
        if (0..3).any(|i| p[i] < self.min[i] - slack || p[i] > self.max[i] + slack) {
            return false;
        }
        self.to_local.is_some_and(|inv| self.prim.contains(inv.apply(p), self.eps))
    }
}

struct Walk<'a> {
    files: &'a mut FileCache,
    leaves: Vec<Leaf>,
    actor: usize,
    error: Option<SampleError>,
}

/// What [`walk_leaves`] gives each leaf: the leaf, the map that places it,
/// its colour (if any) and whether it is lit.
type LeafVisit<'a> = dyn FnMut(&Shape, Affine, Option<Rgb>, bool) + 'a;

/// The one walk of a shape tree: `visit` is given every leaf (a primitive
/// or a file) in order, with the map that places it in the world, the
/// colour nearest it (inner colours win) and whether it is lit (inside a
/// `dark`, it is not). Sampling builds its parts from these leaves, and the
/// goals pass finds a frame's colours again from them without sampling
/// ([`part_lights`]): part k of a point set is leaf k of this walk.
fn walk_leaves(s: &Shape, map: Affine, rgb: Option<Rgb>, lit: bool, visit: &mut LeafVisit<'_>) {
    match s {
        Shape::Union(parts) => {
            for p in parts {
                walk_leaves(p, map, rgb, lit, visit);
            }
        }
        Shape::Translate { offset, shape } => {
            walk_leaves(shape, map.then_after(&Affine::translation(*offset)), rgb, lit, visit);
        }
        Shape::Rotate { angles, shape } => {
            walk_leaves(shape, map.then_after(&Affine::rotation(*angles)), rgb, lit, visit)
        }
        Shape::Scale { factors, shape } => {
            walk_leaves(shape, map.then_after(&Affine::scaling(*factors)), rgb, lit, visit)
        }
        Shape::Colour { rgb: c, shape } => walk_leaves(shape, map, Some(*c), lit, visit),
        Shape::Dark(shape) => walk_leaves(shape, map, rgb, false, visit),
        leaf => visit(leaf, map, rgb, lit),
    }
}

/// The colour and light of each part of a scene (part k of its point set,
/// in the order [`sample`] makes them), found by walking its shapes without
/// sampling a point: a part with no colour is [`DEFAULT_RGB`].
#[must_use]
pub fn part_lights(actors: &[Actor]) -> Vec<(Rgb, bool)> {
    let mut out = vec![];
    for a in actors {
        walk_leaves(&a.shape, Affine::IDENTITY, None, true, &mut |_, _, rgb, lit| {
            out.push((rgb.unwrap_or(DEFAULT_RGB), lit));
        });
    }
    out
}

impl Walk<'_> {
    /// A leaf of [`walk_leaves`], placed by `map`.
    fn leaf(&mut self, s: &Shape, map: Affine, rgb: Option<Rgb>, lit: bool) {
        let prim = match s {
            // Not leaves: [`walk_leaves`] goes through them.
            Shape::Union(_)
            | Shape::Translate { .. }
            | Shape::Rotate { .. }
            | Shape::Scale { .. }
            | Shape::Colour { .. }
            | Shape::Dark(_) => return,
            Shape::Sphere { radius } => Prim::Ball { r: *radius },
            Shape::Shell { outer, inner } => Prim::Shell { outer: *outer, inner: *inner },
            Shape::Box { size } => Prim::Cuboid { half: size.map(|x| x / 2.0) },
            Shape::Cylinder { radius, height } => Prim::Cylinder { r: *radius, half_h: height / 2.0 },
            Shape::Capsule { from, to, radius } => Prim::Capsule { a: *from, b: *to, r: *radius },
            Shape::Torus { major, minor } => Prim::Torus { major: *major, minor: *minor },
            Shape::Cone { radius, height } => Prim::Cone { r: *radius, half_h: height / 2.0 },
            Shape::Point => Prim::Point,
            Shape::Line { from, to } => Prim::Segment { a: *from, b: *to },
            Shape::Rect { size } => Prim::Rect { half: [size[0] / 2.0, size[1] / 2.0] },
            Shape::Disc { radius } => Prim::Disc { r: *radius },
            Shape::Polygon { points } => {
                let poly = svg::Polygon { points: points.clone() };
                area(vec![svg::Fill { rule: svg::FillRule::EvenOdd, polygons: vec![poly] }])
            }
            Shape::Text { text, size } => text_cells(text, *size),
            Shape::Svg { path, sha256, height } => match self.files.svg(path, sha256) {
                Ok(polys) => svg_area(&polys, *height),
                Err(reason) => return self.fail(path, reason),
            },
            Shape::Mesh { path, sha256, size, centre, .. } => match self.files.mesh(path, sha256) {
                Ok(m) => solid(m, *size, *centre),
                Err(reason) => return self.fail(path, reason),
            },
        };
        let (lo, hi) = prim.bbox();
        let (mut min, mut max) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for k in 0..8 {
            let c = [
                if k & 1 == 0 { lo[0] } else { hi[0] },
                if k & 2 == 0 { lo[1] } else { hi[1] },
                if k & 4 == 0 { lo[2] } else { hi[2] },
            ];
            let w = map.apply(c);
            for i in 0..3 {
                min[i] = min[i].min(w[i]);
                max[i] = max[i].max(w[i]);
            }
        }
        let eps = 1e-9 * (1.0 + (hi.vec3() - lo.vec3()).norm());
        self.leaves.push(Leaf {
            prim,
            to_world: map,
            to_local: map.inverse(),
            rgb: rgb.unwrap_or(DEFAULT_RGB),
            lit,
            actor: self.actor,
            min,
            max,
            eps,
        });
    }

    fn fail(&mut self, path: &str, reason: String) {
        if self.error.is_none() {
            self.error = Some(SampleError::File { path: path.to_string(), reason, actor: self.actor });
        }
    }
}

fn area(fills: Vec<svg::Fill>) -> Prim {
    let (mut min, mut max) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in fills.iter().flat_map(|f| &f.polygons) {
        for q in &p.points {
            for i in 0..2 {
                min[i] = min[i].min(q[i]);
                max[i] = max[i].max(q[i]);
            }
        }
    }
    if !min[0].is_finite() {
        min = [0.0; 2];
        max = [0.0; 2];
    }
    let index = svg::PolygonIndex::of_fills(&fills);
    Prim::Area { index, min, max }
}

/// An SVG drawing in the X-Z plane: y flipped (SVG's y points down), scaled
/// to `height`, centred.
fn svg_area(fills: &[svg::Fill], height: f64) -> Prim {
    let (mut min, mut max) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in fills.iter().flat_map(|f| &f.polygons) {
        for q in &p.points {
            for i in 0..2 {
                min[i] = min[i].min(q[i]);
                max[i] = max[i].max(q[i]);
            }
        }
    }
    let tall = max[1] - min[1];
    let k = if tall > 0.0 && tall.is_finite() { height / tall } else { 1.0 };
    let cx = (min[0] + max[0]) / 2.0;
    let cy = (min[1] + max[1]) / 2.0;
    let place = |p: &svg::Polygon| svg::Polygon {
        points: p.points.iter().map(|q| [(q[0] - cx) * k, -(q[1] - cy) * k]).collect(),
    };
    let placed =
        fills.iter().map(|f| svg::Fill { rule: f.rule, polygons: f.polygons.iter().map(place).collect() }).collect();
    area(placed)
}

/// Text in the built-in font: lit cells, a capital `size` tall, centred.
fn text_cells(text: &str, size: f64) -> Prim {
    let cells = crate::geom::font::layout(text).unwrap_or_default();
    #[allow(clippy::cast_precision_loss)]
    let cell = size / crate::geom::font::ROWS as f64;
    let (mut min, mut max) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in &cells {
        for i in 0..2 {
            min[i] = min[i].min(c[i] - 0.5);
            max[i] = max[i].max(c[i] + 0.5);
        }
    }
    if cells.is_empty() {
        return Prim::Cells { cell, origin: [0.0; 2], cols: 0, rows: 0, on: vec![] };
    }
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let (cols, rows) = ((max[0] - min[0]).round() as usize, (max[1] - min[1]).round() as usize);
    let mut on = vec![false; cols * rows];
    for c in &cells {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let (i, j) = ((c[0] - 0.5 - min[0]).round() as usize, (c[1] - 0.5 - min[1]).round() as usize);
        if i < cols && j < rows {
            on[j * cols + i] = true;
        }
    }
    #[allow(clippy::cast_precision_loss)]
    let origin = [-(cols as f64) * cell / 2.0, -(rows as f64) * cell / 2.0];
    Prim::Cells { cell, origin, cols, rows, on }
}

/// A mesh scaled so that its largest extent is `size`, centred if asked.
fn solid(m: std::sync::Arc<MeshSolid>, size: Option<f64>, centre: bool) -> Prim {
    let ext = (0..3).map(|i| m.max[i] - m.min[i]).fold(0.0, f64::max);
    let k = match size {
        Some(s) if ext > 0.0 => s / ext,
        _ => 1.0,
    };
    let c = if centre { (0..3).map(|i| (m.min[i] + m.max[i]) / 2.0).collect::<Vec<_>>() } else { vec![0.0; 3] };
    // local (metres) = k · (file − c)
    let map = Affine::scaling([k; 3]).then_after(&Affine::translation([-c[0], -c[1], -c[2]]));
    let inv = map.inverse().unwrap_or(Affine::IDENTITY);
    Prim::Solid { mesh: m, map, inv }
}

/// Roberts' R_d sequence: the n-th point in [0, 1)^d.
fn roberts(n: u64, d: usize) -> [f64; 3] {
    // φ_d, the positive root of x^(d+1) = x + 1.
    const PHI: [f64; 3] = [1.618_033_988_749_895, 1.324_717_957_244_746, 1.220_744_084_605_759_5];
    let phi = PHI[d.clamp(1, 3) - 1];
    let mut out = [0.0; 3];
    let mut a = 1.0;
    #[allow(clippy::cast_precision_loss)]
    let nf = n as f64;
    for o in out.iter_mut().take(d) {
        a /= phi;
        *o = (0.5 + nf * a).fract();
    }
    out
}

/// The n-th candidate of a leaf, in local coordinates.
fn candidate(prim: &Prim, lo: [f64; 3], hi: [f64; 3], n: u64) -> [f64; 3] {
    match prim {
        Prim::Point => [0.0; 3],
        Prim::Segment { a, b } => {
            let t = roberts(n, 1)[0];
            (a.vec3() + (b.vec3() - a.vec3()) * t).into()
        }
        _ if prim.dim() == 2 => {
            let u = roberts(n, 2);
            [lo[0] + u[0] * (hi[0] - lo[0]), 0.0, lo[2] + u[1] * (hi[2] - lo[2])]
        }
        _ => {
            let u = roberts(n, 3);
            [lo[0] + u[0] * (hi[0] - lo[0]), lo[1] + u[1] * (hi[1] - lo[1]), lo[2] + u[2] * (hi[2] - lo[2])]
        }
    }
}

fn world_measure(leaf: &Leaf, inside_fraction: f64) -> f64 {
    let (lo, hi) = leaf.prim.bbox();
    let m = &leaf.to_world;
    match leaf.prim.dim() {
        0 => 0.0,
        1 => {
            if let Prim::Segment { a, b } = leaf.prim {
                (m.apply(b).vec3() - m.apply(a).vec3()).norm()
            } else {
                0.0
            }
        }
        2 => (hi[0] - lo[0]) * (hi[2] - lo[2]) * inside_fraction * m.xz_area_factor(),
        _ => (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]) * inside_fraction * m.det().abs(),
    }
}

/// Samples the actors of one scene into about `target` points; `pitch`
/// (the fleet's minimum separation) weighs flat and thin parts against
/// solids.
///
/// # Errors
/// A mesh or SVG file cannot be read (or changed since it was checked).
pub fn sample(actors: &[Actor], target: usize, pitch: f64, files: &mut FileCache) -> Result<PointSet, SampleError> {
    let mut walk = Walk { files, leaves: vec![], actor: 0, error: None };
    for (i, a) in actors.iter().enumerate() {
        walk.actor = i;
        walk_leaves(&a.shape, Affine::IDENTITY, None, true, &mut |s, map, rgb, lit| walk.leaf(s, map, rgb, lit));
    }
    if let Some(e) = walk.error {
        return Err(e);
    }
    let leaves = walk.leaves;
    // Each leaf's measure, from the fraction of probe points inside it.
    let mut fractions = Vec::with_capacity(leaves.len());
    let mut parts = Vec::with_capacity(leaves.len());
    for leaf in &leaves {
        let (lo, hi) = leaf.prim.bbox();
        let f = match leaf.prim.dim() {
            0 | 1 => 1.0,
            _ => {
                let hits =
                    (0..PROBE).filter(|&n| leaf.prim.contains(candidate(&leaf.prim, lo, hi, n), leaf.eps)).count();
                #[allow(clippy::cast_precision_loss)]
                let f = hits as f64 / PROBE as f64;
                f
            }
        };
        fractions.push(f);
        let measure = world_measure(leaf, f);
        parts.push(Part { rgb: leaf.rgb, lit: leaf.lit, actor: leaf.actor, dim: leaf.prim.dim(), measure });
    }
    let weight = |p: &Part| -> f64 {
        let w = match p.dim {
            0 => pitch.powi(3),
            1 => p.measure * pitch * pitch,
            2 => p.measure * pitch,
            _ => p.measure,
        };
        if w.is_finite() { w } else { 0.0 }
    };
    let total: f64 = parts.iter().map(weight).sum();
    let mut out = PointSet { parts, ..PointSet::default() };
    for (li, leaf) in leaves.iter().enumerate() {
        let part = &out.parts[li];
        if leaf.to_local.is_none() {
            continue;
        }
        let want = if part.dim == 0 {
            1
        } else if total > 0.0 {
            #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let n = (target as f64 * weight(part) / total).round() as usize;
            n.max(1)
        } else {
            1
        };
        let (lo, hi) = leaf.prim.bbox();
        let f = fractions[li].max(1e-3);
        #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let max_draws = ((want as f64 / f) * 3.0) as u64 + 4 * want as u64 + PROBE;
        let dim = part.dim;
        let mut got = 0usize;
        let mut n = 0u64;
        // A point is drawn by the leaf of highest dimension that holds it,
        // and among equals by the first.
        let covers = |k: usize, other: &Leaf| {
            let dk = other.prim.dim();
            dk > dim || (dk == dim && k < li)
        };
        // `got` counts points inside this leaf, kept or not, so that the
        // density is the same in and out of overlaps.
        while got < want && n < max_draws {
            let local = candidate(&leaf.prim, lo, hi, n);
            n += 1;
            if !leaf.prim.contains(local, leaf.eps) {
                continue;
            }
            got += 1;
            let w = leaf.to_world.apply(local);
            if leaves.iter().enumerate().any(|(k, o)| k != li && covers(k, o) && o.contains_world(w)) {
                continue;
            }
            out.points.push(w);
            #[allow(clippy::cast_possible_truncation)]
            out.part.push(li as u32);
            if dim == 0 {
                break;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;
    use crate::source::Span;

    fn actor(shape: Shape) -> Actor {
        Actor { name: "a".into(), shape, span: Span::default() }
    }

    fn run(shapes: Vec<Shape>, target: usize) -> PointSet {
        let actors: Vec<Actor> = shapes.into_iter().map(actor).collect();
        sample(&actors, target, 1.0, &mut FileCache::default()).unwrap()
    }

    #[test]
    fn a_sphere_is_filled_evenly_and_deterministically() {
        let s = run(vec![Shape::Sphere { radius: 2.0 }], 5000);
        assert!((4900..=5100).contains(&s.points.len()), "{}", s.points.len());
        assert!(s.points.iter().all(|p| p.vec3().norm() <= 2.0 + 1e-12));
        // Half the volume of a ball lies within r / 2^(1/3).
        let inner = s.points.iter().filter(|p| p.vec3().norm() <= 2.0 / 2f64.cbrt()).count();
        #[allow(clippy::cast_precision_loss)]
        let frac = inner as f64 / s.points.len() as f64;
        assert!((frac - 0.5).abs() < 0.02, "{frac}");
        let measure = s.parts[0].measure;
        assert!((measure / (4.0 / 3.0 * std::f64::consts::PI * 8.0) - 1.0).abs() < 0.03, "{measure}");
        assert_eq!(run(vec![Shape::Sphere { radius: 2.0 }], 5000).points, s.points);
    }

    #[test]
    fn a_shell_is_filled_between_its_radii() {
        let (outer, inner) = (3.0f64, 2.0f64);
        let s = run(vec![Shape::Shell { outer, inner }], 8000);
        assert!((7800..=8200).contains(&s.points.len()), "{}", s.points.len());
        assert!(s.points.iter().all(|p| (inner - 1e-12..=outer + 1e-12).contains(&p.vec3().norm())));
        // Solid, not a surface: the fraction within a middle radius is
        // that of the volume, (r³ − inner³) / (outer³ − inner³).
        let mid = 2.5f64;
        let within = s.points.iter().filter(|p| p.vec3().norm() <= mid).count();
        #[allow(clippy::cast_precision_loss)]
        let frac = within as f64 / s.points.len() as f64;
        let want = (mid.powi(3) - inner.powi(3)) / (outer.powi(3) - inner.powi(3));
        assert!((frac - want).abs() < 0.02, "{frac} against {want}");
        // Evenly around: each octant holds an eighth.
        for o in 0..8 {
            let side = |p: &[f64; 3], d: usize| (p[d] >= 0.0) == (o >> d & 1 == 1);
            let n = s.points.iter().filter(|p| (0..3).all(|d| side(p, d))).count();
            #[allow(clippy::cast_precision_loss)]
            let f = n as f64 / s.points.len() as f64;
            assert!((f - 0.125).abs() < 0.01, "octant {o}: {f}");
        }
        let measure = s.parts[0].measure;
        let volume = 4.0 / 3.0 * std::f64::consts::PI * (outer.powi(3) - inner.powi(3));
        assert!((measure / volume - 1.0).abs() < 0.03, "{measure} against {volume}");
        // A shell with no hollow is the ball.
        let ball = run(vec![Shape::Sphere { radius: outer }], 2000);
        assert_eq!(run(vec![Shape::Shell { outer, inner: 0.0 }], 2000).points, ball.points);
    }

    #[test]
    fn moving_a_shape_moves_its_points_exactly() {
        let ball = Shape::Colour { rgb: Rgb([1.0, 0.0, 0.0]), shape: Box::new(Shape::Sphere { radius: 1.0 }) };
        let a = run(vec![ball.clone()], 800);
        let b = run(vec![Shape::Translate { offset: [5.0, 0.0, 2.0], shape: Box::new(ball) }], 800);
        assert_eq!(a.points.len(), b.points.len());
        for (p, q) in a.points.iter().zip(&b.points) {
            assert!(dist2((p.vec3() + Vec3::new(5.0, 0.0, 2.0)).into(), *q) < 1e-24);
        }
        assert_eq!(b.parts[0].rgb, Rgb([1.0, 0.0, 0.0]));
    }

    #[test]
    fn flat_shapes_lie_in_their_plane() {
        let s = run(vec![Shape::Disc { radius: 3.0 }], 1000);
        assert!(s.points.iter().all(|p| p[1] == 0.0 && p[0] * p[0] + p[2] * p[2] <= 9.0));
        let text = run(vec![Shape::Text { text: "HI".into(), size: 7.0 }], 2000);
        assert!(text.points.len() > 1500);
        // A capital is 7 m tall, centred: z within ±3.5 m.
        assert!(text.points.iter().all(|p| p[2].abs() <= 3.5 + 1e-9 && p[1] == 0.0));
        let turned = run(
            vec![Shape::Rotate {
                angles: [std::f64::consts::FRAC_PI_2, 0.0, 0.0],
                shape: Box::new(Shape::Rect { size: [2.0, 2.0] }),
            }],
            500,
        );
        assert!(turned.points.iter().all(|p| p[2].abs() < 1e-12));
    }

    #[test]
    fn zero_volume_shapes_are_what_they_are() {
        let p = run(vec![Shape::Translate { offset: [1.0, 2.0, 3.0], shape: Box::new(Shape::Point) }], 100);
        assert_eq!(p.points, vec![[1.0, 2.0, 3.0]]);
        let l = run(vec![Shape::Line { from: [0.0; 3], to: [10.0, 0.0, 0.0] }], 100);
        assert_eq!(l.points.len(), 100);
        assert!(l.points.iter().all(|q| q[1] == 0.0 && q[2] == 0.0 && (0.0..=10.0).contains(&q[0])));
    }

    #[test]
    fn overlaps_are_sampled_once_and_density_is_shared_by_measure() {
        // Two unit cubes overlapping by half: 1.5 m³ in all.
        let cube = || Shape::Box { size: [1.0, 1.0, 1.0] };
        let s = run(
            vec![Shape::Union(vec![cube(), Shape::Translate { offset: [0.5, 0.0, 0.0], shape: Box::new(cube()) }])],
            3000,
        );
        let in_overlap = s.points.iter().filter(|p| p[0] >= 0.0 && p[0] <= 0.5).count();
        #[allow(clippy::cast_precision_loss)]
        let frac = in_overlap as f64 / s.points.len() as f64;
        assert!((frac - 1.0 / 3.0).abs() < 0.03, "{frac}");
        assert!((2150..=2350).contains(&s.points.len()), "{}", s.points.len());
        // A 1 m³ box and a 1 m² square one pitch thick get equal shares.
        let two = run(
            vec![
                cube(),
                Shape::Translate { offset: [5.0, 0.0, 0.0], shape: Box::new(Shape::Rect { size: [1.0, 1.0] }) },
            ],
            2000,
        );
        let flat = two.points.iter().filter(|p| p[0] > 3.0).count();
        assert!((900..=1100).contains(&flat), "{flat}");
    }

    #[test]
    fn colours_follow_their_parts_and_dark_wins() {
        let red = Shape::Colour { rgb: Rgb([1.0, 0.0, 0.0]), shape: Box::new(Shape::Sphere { radius: 1.0 }) };
        let s = run(
            vec![Shape::Colour {
                rgb: Rgb([0.0, 0.0, 1.0]),
                shape: Box::new(Shape::Union(vec![
                    red,
                    Shape::Dark(Box::new(Shape::Translate {
                        offset: [4.0, 0.0, 0.0],
                        shape: Box::new(Shape::Sphere { radius: 1.0 }),
                    })),
                ])),
            }],
            1000,
        );
        assert_eq!(s.parts[0].rgb, Rgb([1.0, 0.0, 0.0]));
        assert!(s.parts[0].lit);
        assert_eq!(s.parts[1].rgb, Rgb([0.0, 0.0, 1.0]));
        assert!(!s.parts[1].lit);
    }
}
