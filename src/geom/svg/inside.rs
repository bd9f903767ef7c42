//! Point tests on a drawing under a fill rule ([`contains`],
//! [`contains_with`], [`contains_fills`]) and [`PolygonIndex`], the same
//! answer faster for many queries.

use super::{Fill, FillRule, P, Polygon};

/// Whether `p` is inside the polygons under the even-odd rule.
pub fn contains(polys: &[Polygon], p: [f64; 2]) -> bool {
    contains_with(polys, p, FillRule::EvenOdd)
}

/// Whether `p` is inside the polygons under `rule`, taking all polygons
/// together. Points exactly on an outline may go either way; NaN is outside;
/// edges with a non-finite coordinate are ignored. For many queries, build a
/// [`PolygonIndex`], which gives the same answers faster.
pub fn contains_with(polys: &[Polygon], p: [f64; 2], rule: FillRule) -> bool {
    let mut winding: i64 = 0;
    for poly in polys {
        let pts = &poly.points;
        for (i, &a) in pts.iter().enumerate() {
            let b = pts[(i + 1) % pts.len()];
            winding += crossing(a, b, p);
        }
    }
    rule.inside(winding)
}

/// Whether `p` is inside a drawing: inside one of its shapes, each under
/// its own rule. For many queries, build [`PolygonIndex::of_fills`].
pub fn contains_fills(fills: &[Fill], p: [f64; 2]) -> bool {
    fills.iter().any(|f| contains_with(&f.polygons, p, f.rule))
}

impl FillRule {
    fn inside(self, winding: i64) -> bool {
        match self {
            Self::EvenOdd => winding % 2 != 0,
            Self::NonZero => winding != 0,
        }
    }
}

/// The winding contribution of edge a→b for a ray from `p` towards +x:
/// +1 crossing upwards, -1 downwards, 0 otherwise (half-open in y).
fn crossing(a: P, b: P, p: P) -> i64 {
    if !(a.iter().chain(&b).all(|c| c.is_finite())) {
        return 0;
    }
    let left = (b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1]);
    if a[1] <= p[1] { i64::from(b[1] > p[1] && left > 0.0) } else { -i64::from(b[1] <= p[1] && left < 0.0) }
}

/// Largest number of bands of a [`PolygonIndex`].
const MAX_BANDS: usize = 1 << 16;

/// Polygons prepared for fast inside tests: their edges are bucketed in
/// horizontal bands, so a query only looks at the edges spanning its band.
/// Answers are identical to [`contains_with`].
#[derive(Debug, Clone)]
pub struct PolygonIndex {
    /// The fill rule of each group of polygons (one shape of a drawing).
    rules: Vec<FillRule>,
    /// Non-horizontal edges with finite coordinates, group by group.
    edges: Vec<[P; 2]>,
    /// Each edge's group, nondecreasing.
    group: Vec<u32>,
    /// Lowest and highest y of the edges.
    y_range: [f64; 2],
    /// Bands per unit of y.
    scale: f64,
    bands: usize,
    /// Start of each band's run in `items`, plus the end.
    starts: Vec<usize>,
    /// Edge indices, band by band.
    items: Vec<u32>,
}

/// Band of `y`: monotone in `y`, clamped to `0..n`.
fn band_of(y: f64, y0: f64, scale: f64, n: usize) -> usize {
    let f = ((y - y0) * scale).floor();
    if f >= 1.0 { (f as usize).min(n - 1) } else { 0 }
}

impl PolygonIndex {
    /// Indexes `polys` for inside tests under `rule`, all together.
    pub fn new(polys: &[Polygon], rule: FillRule) -> Self {
        Self::build(std::iter::once((rule, polys)))
    }

    /// Indexes a drawing's shapes, each under its own rule: answers are
    /// identical to [`contains_fills`].
    pub fn of_fills(fills: &[Fill]) -> Self {
        Self::build(fills.iter().map(|f| (f.rule, f.polygons.as_slice())))
    }

    fn build<'a>(groups: impl Iterator<Item = (FillRule, &'a [Polygon])>) -> Self {
        let mut edges = Vec::new();
        let mut group = Vec::new();
        let mut rules = Vec::new();
        for (rule, polys) in groups {
            let g = u32::try_from(rules.len()).unwrap_or(u32::MAX);
            rules.push(rule);
            for poly in polys {
                let pts = &poly.points;
                for (i, &a) in pts.iter().enumerate() {
                    let b = pts[(i + 1) % pts.len()];
                    // Horizontal and non-finite edges never count.
                    if a[1] != b[1] && a.iter().chain(&b).all(|c| c.is_finite()) {
                        edges.push([a, b]);
                        group.push(g);
                    }
                }
            }
        }
        let lo = edges.iter().map(|e| e[0][1].min(e[1][1])).fold(f64::INFINITY, f64::min);
        let hi = edges.iter().map(|e| e[0][1].max(e[1][1])).fold(f64::NEG_INFINITY, f64::max);
        let height = hi - lo;
        let mut bands = edges.len().clamp(1, MAX_BANDS);
        let budget = 8 * edges.len() + 1024;
        loop {
            let scale = if height > 0.0 && height.is_finite() { bands as f64 / height } else { 0.0 };
            let span = |e: &[P; 2]| {
                (band_of(e[0][1].min(e[1][1]), lo, scale, bands), band_of(e[0][1].max(e[1][1]), lo, scale, bands))
            };
            let refs: usize = edges
                .iter()
                .map(|e| {
                    let (b0, b1) = span(e);
                    b1.saturating_sub(b0) + 1
                })
                .sum();
            if refs > budget && bands > 1 {
                bands /= 2;
                continue;
            }
            let mut starts = vec![0usize; bands + 1];
            for e in &edges {
                let (b0, b1) = span(e);
                for b in b0..=b1 {
                    starts[b + 1] += 1;
                }
            }
            for i in 0..bands {
                starts[i + 1] += starts[i];
            }
            let mut fill = starts.clone();
            let mut items = vec![0u32; starts[bands]];
            for (i, e) in edges.iter().enumerate() {
                let (b0, b1) = span(e);
                let i = u32::try_from(i).unwrap_or(u32::MAX);
                for b in b0..=b1 {
                    items[fill[b]] = i;
                    fill[b] += 1;
                }
            }
            return Self { rules, edges, group, y_range: [lo, hi], scale, bands, starts, items };
        }
    }

    /// Whether `p` is inside, exactly as [`contains_with`] (or, for
    /// [`Self::of_fills`], [`contains_fills`]) would answer.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        if !(p[1] >= self.y_range[0] && p[1] <= self.y_range[1]) {
            return false;
        }
        let b = band_of(p[1], self.y_range[0], self.scale, self.bands);
        let (Some(&s), Some(&e)) = (self.starts.get(b), self.starts.get(b + 1)) else {
            return false;
        };
        // A band's edges come in group order: sum each group's winding.
        let mut winding = 0;
        let mut current: Option<u32> = None;
        let inside = |g: Option<u32>, w: i64| g.and_then(|g| self.rules.get(g as usize)).is_some_and(|r| r.inside(w));
        for &i in self.items.get(s..e).unwrap_or_default() {
            let (Some(&[a, b]), Some(&g)) = (self.edges.get(i as usize), self.group.get(i as usize)) else {
                continue;
            };
            if current != Some(g) {
                if inside(current, winding) {
                    return true;
                }
                current = Some(g);
                winding = 0;
            }
            winding += crossing(a, b, p);
        }
        inside(current, winding)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::geom::svg::fixtures::{DOC, flat};
    use crate::geom::svg::load_svg_with_tolerance;

    #[test]
    fn fill_rules() {
        // Two nested squares drawn the same way round.
        let polys = flat("M0 0 H4 V4 H0 Z M1 1 H3 V3 H1 Z");
        assert!(contains(&polys, [0.5, 0.5]));
        assert!(!contains(&polys, [2.0, 2.0]));
        assert!(contains_with(&polys, [2.0, 2.0], FillRule::NonZero));
        // The inner one reversed makes a hole under both rules.
        let holed = flat("M0 0 H4 V4 H0 Z M1 1 V3 H3 V1 Z");
        assert!(!contains_with(&holed, [2.0, 2.0], FillRule::NonZero));
        assert!(contains_with(&holed, [0.5, 2.0], FillRule::NonZero));
        assert!(!contains(&polys, [5.0, 2.0]));
        assert!(!contains(&polys, [f64::NAN, 2.0]));
        assert!(!contains(&[], [0.0, 0.0]));
        // A circle: points well inside and outside.
        let c = flat("M-1 0 A1 1 0 0 1 1 0 A1 1 0 0 1 -1 0 Z");
        assert!(contains(&c, [0.0, 0.0]));
        assert!(contains(&c, [0.7, 0.7]));
        assert!(!contains(&c, [0.71, 0.71]));
    }

    #[test]
    fn polygon_index_agrees_with_contains() {
        let mut polys = load_svg_with_tolerance(DOC, 0.01).unwrap();
        polys.extend(flat("M0 0 L10 3 L2 8 L5 -4 L8 8 Z M1 1 h2 v2 h-2 z"));
        polys.push(Polygon { points: vec![[0.0, 0.0], [f64::NAN, 1.0], [f64::INFINITY, 2.0], [1.0, 5.0]] });
        for rule in [FillRule::EvenOdd, FillRule::NonZero] {
            let idx = PolygonIndex::new(&polys, rule);
            let mut state = 0x9e37_79b9_7f4a_7c15_u64;
            let mut next = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let mut inside = 0;
            for n in 0..50_000 {
                let p = if n % 2 == 0 {
                    [next() * 130.0 - 10.0, next() * 80.0 - 70.0]
                } else {
                    // On the lattice of the shapes' corners.
                    [(next() * 24.0).floor() * 0.5, -(next() * 24.0).floor() * 0.5]
                };
                let want = contains_with(&polys, p, rule);
                assert_eq!(idx.contains(p), want, "{p:?}");
                inside += usize::from(want);
            }
            assert!(inside > 1000);
            assert!(!idx.contains([f64::NAN, 0.0]));
        }
        assert!(!PolygonIndex::new(&[], FillRule::NonZero).contains([0.0, 0.0]));
    }
}
