//! A pair's separation and clearance over a window, the windows the flight
//! is cut into, the index of which vehicles come near which per block of
//! windows, and [`closest_pair`], the exact closest approach.

use rayon::prelude::*;

use super::{Figure, Limits, Model, REL_TOL, Trajectory, tolerance};
use crate::verify::bezier::{Piece, min_clearance_ratio, min_distance};

/// The closest approach of a pair over a window, both metrics.
pub(super) struct PairResult {
    /// (lower, upper, t, interval start, interval end).
    pub(super) sep: Option<(f64, f64, f64, f64, f64)>,
    pub(super) ratio: Option<(f64, f64, f64, f64, f64)>,
}

/// One vehicle's pieces clipped to a window, and their box.
pub(super) struct Clip {
    pieces: Vec<(Piece, bool)>,
    pub(super) lo: [f64; 3],
    pub(super) hi: [f64; 3],
}

pub(super) fn clip(tr: &Trajectory, a: f64, b: f64) -> Option<Clip> {
    let start = tr.pieces.partition_point(|p| p.t1 <= a);
    let mut pieces = vec![];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (n, p) in tr.pieces.iter().enumerate().skip(start) {
        if p.t0 >= b {
            break;
        }
        let q = p.restrict(a, b);
        if q.t1 - q.t0 <= 0.0 {
            continue;
        }
        let (l, h) = q.bounds();
        for k in 0..3 {
            lo[k] = lo[k].min(l[k]);
            hi[k] = hi[k].max(h[k]);
        }
        pieces.push((q, tr.ground.get(n).copied().unwrap_or(false)));
    }
    (!pieces.is_empty()).then_some(Clip { pieces, lo, hi })
}

/// Scales a piece's axes (for the ellipsoid's metric).
fn scaled(p: &Piece, s: [f64; 3]) -> Piece {
    Piece { ctrl: p.ctrl.map(|c| [c[0] * s[0], c[1] * s[1], c[2] * s[2]]), ..*p }
}

/// The closest approach of two clipped vehicles over a window. A piece
/// pair whose coarse bound (Bernstein coefficients, no subdivision) is
/// already clear of the limit and of the window's best so far (`floor`:
/// distance and ratio) is certified by that bound alone.
pub(super) fn pair(
    a: &Clip,
    b: &Clip,
    lim: &Limits,
    floor: (f64, f64),
    exempt: &mut usize,
    checked: &mut usize,
) -> PairResult {
    let mut out = PairResult { sep: None, ratio: None };
    let (xy, z) = lim.model.sizes();
    let tol_sep = tolerance(lim.separation) / 4.0;
    let (mut i, mut j) = (0, 0);
    while i < a.pieces.len() && j < b.pieces.len() {
        let (pa, ga) = &a.pieces[i];
        let (pb, gb) = &b.pieces[j];
        let (s0, s1) = (pa.t0.max(pb.t0), pa.t1.min(pb.t1));
        if s1 > s0 {
            if *ga && *gb {
                *exempt += 1;
            } else {
                *checked += 1;
                let (qa, qb) = (pa.restrict(s0, s1), pb.restrict(s0, s1));
                let best_sep = out.sep.map_or(floor.0, |s| s.1.min(floor.0));
                let clear_sep = (lim.separation - 4.0 * tol_sep).max(best_sep);
                if crate::verify::bezier::coarse_distance2(&qa, &qb, [1.0; 3]).sqrt() < clear_sep {
                    let d = min_distance(&qa, &qb, tol_sep);
                    // The smallest lower bound decides; the smallest value
                    // reached (and where) is the figure.
                    let lower = out.sep.map_or(d.lower, |s| s.0.min(d.lower));
                    if out.sep.is_none_or(|s| d.upper < s.1) {
                        out.sep = Some((lower, d.upper, d.t, s0, s1));
                    } else if let Some(s) = out.sep.as_mut() {
                        s.0 = lower;
                    }
                }
                let best_ratio = out.ratio.map_or(floor.1, |s| s.1.min(floor.1));
                let clear_ratio = (1.0 - REL_TOL).max(best_ratio);
                let (coarse, exact) = match lim.model {
                    Model::Cylinder { .. } => (crate::verify::bezier::coarse_ratio2(&qa, &qb, xy, z), None),
                    Model::Ellipsoid { .. } => {
                        let s = [1.0 / xy, 1.0 / xy, 1.0 / z];
                        (crate::verify::bezier::coarse_distance2(&qa, &qb, s), Some(s))
                    }
                };
                if coarse.sqrt() < clear_ratio {
                    let r = match exact {
                        None => min_clearance_ratio(&qa, &qb, xy, z, REL_TOL / 4.0),
                        Some(s) => min_distance(&scaled(&qa, s), &scaled(&qb, s), REL_TOL / 4.0),
                    };
                    let lower = out.ratio.map_or(r.lower, |s| s.0.min(r.lower));
                    if out.ratio.is_none_or(|s| r.upper < s.1) {
                        out.ratio = Some((lower, r.upper, r.t, s0, s1));
                    } else if let Some(s) = out.ratio.as_mut() {
                        s.0 = lower;
                    }
                }
            }
        }
        if pa.t1 <= pb.t1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// The trajectory held at its first and last positions over [start, end],
/// and how many hold pieces that put before and after it.
pub(super) fn padded(mut t: Trajectory, start: f64, end: f64) -> (Trajectory, usize, usize) {
    let (Some(first), Some(last)) = (t.pieces.first().copied(), t.pieces.last().copied()) else {
        return (t, 0, 0);
    };
    let (mut lead, mut trail) = (0, 0);
    if first.t0 > start {
        let p = first.ctrl[0];
        let g = t.ground.first().copied().unwrap_or(false);
        t.pieces.insert(0, Piece::line(p, p, start, first.t0));
        t.ground.insert(0, g);
        lead = 1;
    }
    if last.t1 < end {
        let p = last.ctrl[3];
        let g = t.ground.last().copied().unwrap_or(false);
        t.pieces.push(Piece::line(p, p, last.t1, end));
        t.ground.push(g);
        trail = 1;
    }
    (t, lead, trail)
}

/// The pair gap, in units of the larger of the separation and the
/// clearance sizes.
pub(super) const GAP: f64 = 1.5;

/// The window length for pair checks: the trajectories' typical piece
/// (their median duration), so that a vehicle has one or a few pieces in a
/// window and its box stays tight.
pub(super) fn window_of(fleet: &[&Trajectory]) -> f64 {
    let mut d: Vec<f64> =
        fleet.iter().flat_map(|t| t.pieces.iter().map(|p| p.t1 - p.t0)).filter(|d| *d > 0.0).collect();
    if d.is_empty() {
        return 1.0;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    m.clamp(1e-3, 60.0)
}

/// The windows the flight is cut into for the pair checks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Grid {
    pub(super) start: f64,
    pub(super) end: f64,
    pub(super) width: f64,
    pub(super) windows: usize,
}

impl Grid {
    /// Window `k`'s interval.
    #[allow(clippy::cast_precision_loss)]
    pub(super) fn window(&self, k: usize) -> (f64, f64) {
        let a = self.start + k as f64 * self.width;
        (a, if k + 1 == self.windows { self.end } else { self.start + (k + 1) as f64 * self.width })
    }

    /// Block `b`'s windows.
    pub(super) fn block(&self, b: usize) -> std::ops::Range<usize> {
        b * BLOCK..((b + 1) * BLOCK).min(self.windows)
    }

    pub(super) fn blocks(&self) -> usize {
        self.windows.div_ceil(BLOCK)
    }

    /// Block `b`'s interval.
    pub(super) fn span(&self, b: usize) -> (f64, f64) {
        let r = self.block(b);
        (self.window(r.start).0, self.window(r.end - 1).1)
    }
}

/// Windows per block of the neighbour index.
const BLOCK: usize = 8;

/// An axis-aligned box.
pub(crate) type Aabb = ([f64; 3], [f64; 3]);

/// Whether two boxes come within `gap` of each other on every axis (what
/// [`close_boxes`] pairs).
pub(crate) fn within(a: &Aabb, b: &Aabb, gap: [f64; 3]) -> bool {
    (0..3).all(|k| b.0[k] <= a.1[k] + gap[k] && a.0[k] <= b.1[k] + gap[k])
}

/// The box of the pieces of `tr` that overlap [a, b) (whole pieces: it holds
/// every piece [`clip`] makes of them).
pub(super) fn span_box(tr: &Trajectory, a: f64, b: f64) -> Option<Aabb> {
    let start = tr.pieces.partition_point(|p| p.t1 <= a);
    let mut out: Option<Aabb> = None;
    for p in tr.pieces.iter().skip(start) {
        if p.t0 >= b {
            break;
        }
        let (l, h) = p.bounds();
        let o = out.get_or_insert((l, h));
        for k in 0..3 {
            o.0[k] = o.0[k].min(l[k]);
            o.1[k] = o.1[k].max(h[k]);
        }
    }
    out
}

/// Every vehicle's box per block of time, each block's sorted along its
/// widest axis: a vehicle's possible neighbours in a block are found by two
/// binary searches and a scan of the vehicles whose boxes overlap its own
/// along that axis, not by a look at the whole fleet.
#[derive(Clone, Debug)]
pub(crate) struct BoxIndex {
    n: usize,
    /// Block-major: `boxes[b * n + i]`.
    boxes: Vec<Option<Aabb>>,
    /// Per block: the vehicles with a box, by their boxes' low ends.
    order: Vec<Vec<u32>>,
    /// Per block: the axis sorted on, and the widest box along it.
    axis: Vec<(usize, f64)>,
}

impl BoxIndex {
    /// The index of `n` boxes in each of `blocks` blocks, `f(i, b)`.
    pub(crate) fn build(n: usize, blocks: usize, f: &(dyn Fn(usize, usize) -> Option<Aabb> + Sync)) -> BoxIndex {
        type Block = (Vec<Option<Aabb>>, Vec<u32>, (usize, f64));
        let per: Vec<Block> = (0..blocks)
            .into_par_iter()
            .map(|b| {
                let boxes: Vec<Option<Aabb>> = (0..n).map(|i| f(i, b)).collect();
                let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
                for bx in boxes.iter().flatten() {
                    for k in 0..3 {
                        lo[k] = lo[k].min(bx.0[k]);
                        hi[k] = hi[k].max(bx.1[k]);
                    }
                }
                let axis = (0..3).fold(0, |best, k| if hi[k] - lo[k] > hi[best] - lo[best] { k } else { best });
                let width = boxes.iter().flatten().map(|bx| bx.1[axis] - bx.0[axis]).fold(0.0, f64::max);
                #[allow(clippy::cast_possible_truncation)]
                let mut order: Vec<u32> = (0..n).filter(|&i| boxes[i].is_some()).map(|i| i as u32).collect();
                let low = |i: u32| boxes[i as usize].map_or(0.0, |bx| bx.0[axis]);
                order.sort_by(|&a, &b| low(a).total_cmp(&low(b)).then(a.cmp(&b)));
                (boxes, order, (axis, width))
            })
            .collect();
        let mut out = BoxIndex { n, boxes: Vec::with_capacity(n * blocks), order: vec![], axis: vec![] };
        for (boxes, order, axis) in per {
            out.boxes.extend(boxes);
            out.order.push(order);
            out.axis.push(axis);
        }
        out
    }

    /// The box of vehicle `i` in block `b`, as indexed.
    pub(crate) fn get(&self, i: usize, b: usize) -> Option<Aabb> {
        self.boxes.get(b * self.n + i).copied().flatten()
    }

    /// The vehicles whose indexed boxes in block `b` come within `gap` of
    /// `q` (and a hair more, for rounding), in no particular order.
    pub(crate) fn near(&self, b: usize, q: &Aabb, gap: [f64; 3], out: &mut Vec<usize>) {
        let (Some(order), Some(&(axis, width))) = (self.order.get(b), self.axis.get(b)) else { return };
        let gap = gap.map(|g| g + 1e-9 * (1.0 + g));
        let boxes = &self.boxes[b * self.n..(b + 1) * self.n];
        let low = |i: u32| boxes[i as usize].map_or(0.0, |bx| bx.0[axis]);
        let top = q.1[axis] + gap[axis];
        let bottom = q.0[axis] - gap[axis] - width;
        let last = order.partition_point(|&j| low(j) <= top);
        let first = order.partition_point(|&j| low(j) < bottom);
        for &j in &order[first..last.max(first)] {
            if let Some(bx) = &boxes[j as usize]
                && within(bx, q, gap)
            {
                out.push(j as usize);
            }
        }
    }
}

/// The smallest centre distance over every pair and every instant, exactly
/// (to `tol` m), with no pruning: each pair's pieces are cut at both
/// trajectories' joins and each common interval bounded. Quadratic in the
/// fleet; for files checked on their own, where [`verify`]'s figure is
/// left empty when no pair comes within its gap. A trajectory that starts
/// late or ends early holds its place meanwhile.
#[must_use]
pub fn closest_pair(fleet: &[Trajectory], tol: f64) -> Option<Figure> {
    let start = fleet.iter().map(Trajectory::start).fold(f64::INFINITY, f64::min);
    let end = fleet.iter().map(Trajectory::end).fold(f64::NEG_INFINITY, f64::max);
    if fleet.len() < 2 || end <= start || !end.is_finite() {
        return None;
    }
    let padded: Vec<Trajectory> = fleet.iter().map(|t| padded(t.clone(), start, end).0).collect();
    let pairs: Vec<(usize, usize)> = (0..fleet.len()).flat_map(|i| (i + 1..fleet.len()).map(move |j| (i, j))).collect();
    let best = pairs
        .par_iter()
        .filter_map(|&(i, j)| {
            let (a, b) = (&padded[i].pieces, &padded[j].pieces);
            let (mut x, mut y) = (0, 0);
            let mut best: Option<(f64, f64)> = None;
            while x < a.len() && y < b.len() {
                let (t0, t1) = (a[x].t0.max(b[y].t0), a[x].t1.min(b[y].t1));
                if t1 > t0 {
                    let m = crate::verify::bezier::min_distance(&a[x].restrict(t0, t1), &b[y].restrict(t0, t1), tol);
                    if best.is_none_or(|(d, _)| m.upper < d) {
                        best = Some((m.upper, m.t));
                    }
                }
                if a[x].t1 <= b[y].t1 {
                    x += 1;
                } else {
                    y += 1;
                }
            }
            best.map(|(d, t)| (d, t, i, j))
        })
        .min_by(|p, q| p.0.total_cmp(&q.0).then(p.2.cmp(&q.2)).then(p.3.cmp(&q.3)))?;
    Some(Figure { value: best.0, limit: None, vehicles: vec![best.2, best.3], t_s: best.1 })
}
