//! An SVG document read into filled shapes: [`load_svg`] and
//! [`load_svg_fills`], the elements and their attributes, the root's
//! viewport and its clip, and lengths.

use super::lex::{Lexer, found};
use super::path::{Flat, Seg, check_tolerance, parse_path, polygons};
use super::transform::{IDENTITY, Mat, apply, mul, parse_transform, stretch};
use super::xml::{Event, Scanner, Tag};
use super::{DEFAULT_TOLERANCE, Fill, FillRule, MAX_POINTS, P, Polygon, SvgError};
use std::fmt::Write as _;

/// Reads an SVG document's filled shapes as polygons, with curves flattened
/// to within [`DEFAULT_TOLERANCE`] user units. See the module documentation
/// for what is supported.
pub fn load_svg(text: &str) -> Result<Vec<Polygon>, SvgError> {
    load_svg_with_tolerance(text, DEFAULT_TOLERANCE)
}

#[derive(Clone, Copy)]
enum Mode {
    /// Draw the children with this transform and (inherited) fill rule.
    Render(Mat, FillRule),
    Skip,
}

/// Collects what the document uses but this module cannot draw.
#[derive(Default)]
struct Unsupported {
    /// (feature, first line, count), in order of first use.
    items: Vec<(String, usize, usize)>,
}

impl Unsupported {
    fn note(&mut self, feature: String, line: usize) {
        match self.items.iter_mut().find(|(f, _, _)| *f == feature) {
            Some(item) => item.2 += 1,
            None => self.items.push((feature, line, 1)),
        }
    }

    fn into_error(self) -> Option<SvgError> {
        if self.items.is_empty() {
            return None;
        }
        let list = self
            .items
            .into_iter()
            .map(|(f, line, n)| {
                let mut s = format!("{f} on line {line}");
                if n > 1 {
                    let _ = write!(s, " and {} more", n - 1);
                }
                s
            })
            .collect();
        Some(SvgError::Unsupported(list))
    }
}

/// Like [`load_svg`], with the chord tolerance given (in user units of the
/// output, after transforms).
pub fn load_svg_with_tolerance(text: &str, tolerance: f64) -> Result<Vec<Polygon>, SvgError> {
    Ok(load_svg_fills_with_tolerance(text, tolerance)?.into_iter().flat_map(|f| f.polygons).collect())
}

/// Like [`load_svg`], keeping each shape's polygons and fill rule together
/// (see [`contains_fills`]).
pub fn load_svg_fills(text: &str) -> Result<Vec<Fill>, SvgError> {
    load_svg_fills_with_tolerance(text, DEFAULT_TOLERANCE)
}

/// Like [`load_svg_fills`], with the chord tolerance given (in units of the
/// output, after transforms and the viewBox).
pub fn load_svg_fills_with_tolerance(text: &str, tolerance: f64) -> Result<Vec<Fill>, SvgError> {
    check_tolerance(tolerance)?;
    let mut sc = Scanner { s: text, pos: 0, line: 1 };
    let mut stack: Vec<(&str, usize, Mode)> = Vec::new();
    let mut root_done = false;
    let mut seen_root = false;
    let mut unsupported = Unsupported::default();
    let mut polys = Vec::new();
    let mut budget = MAX_POINTS;
    let mut viewport = None;
    while let Some(event) = sc.next()? {
        match event {
            Event::Open(tag) => {
                if root_done {
                    return Err(sc.xml(tag.line, format!("<{}> comes after the root element has ended", tag.name)));
                }
                let local = tag.name.strip_prefix("svg:").unwrap_or(tag.name);
                let mode = match stack.last() {
                    None => {
                        if local != "svg" {
                            return Err(sc.xml(
                                tag.line,
                                format!("not an SVG document: the root element is <{}>, not <svg>", tag.name),
                            ));
                        }
                        seen_root = true;
                        let (view, size) = view_box(&tag)?;
                        viewport = size;
                        let root = (IDENTITY, FillRule::NonZero);
                        match element(&tag, "g", root, tolerance, &mut budget, &mut polys, &mut unsupported)? {
                            // The root's own transform applies after its viewBox.
                            Mode::Render(m, rule) => Mode::Render(mul(m, view), rule),
                            Mode::Skip => Mode::Skip,
                        }
                    }
                    Some((_, _, Mode::Skip)) => Mode::Skip,
                    Some(&(_, _, Mode::Render(m, rule))) => {
                        element(&tag, local, (m, rule), tolerance, &mut budget, &mut polys, &mut unsupported)?
                    }
                };
                if !tag.self_closing {
                    stack.push((tag.name, tag.line, mode));
                } else if stack.is_empty() {
                    root_done = true;
                }
            }
            Event::Close { name, line } => {
                match stack.pop() {
                    None => {
                        return Err(sc.xml(line, format!("</{name}> closes an element that was never opened")));
                    }
                    Some((open, open_line, _)) if open != name => {
                        return Err(sc.xml(line, format!("</{name}> does not match <{open}> from line {open_line}")));
                    }
                    Some(_) => {}
                }
                if stack.is_empty() {
                    root_done = true;
                }
            }
        }
    }
    if let Some((name, line, _)) = stack.last() {
        return Err(sc.xml(*line, format!("<{name}> is never closed")));
    }
    if !seen_root {
        return Err(sc.xml(1, "not an SVG document: there is no <svg> element"));
    }
    if let Some(e) = unsupported.into_error() {
        return Err(e);
    }
    if polys.is_empty() {
        return Err(SvgError::NoShapes);
    }
    if let Some([w, h]) = viewport {
        // The viewport, y flipped as the points are.
        let drawn = polys.len();
        polys = clip_fills(polys, [0.0, -h], [w, 0.0]);
        if polys.is_empty() {
            return Err(SvgError::OutsideViewport { shapes: drawn, width: w, height: h });
        }
    }
    Ok(polys)
}

/// The part of each shape inside the rectangle `lo`..`hi`: every subpath
/// clipped to it (Sutherland–Hodgman), which keeps the winding number of
/// every point inside the rectangle and gives 0 outside it, so each
/// shape's fill rule still fills what it filled there. Subpaths left with
/// no area, and shapes left with none, are dropped.
fn clip_fills(fills: Vec<Fill>, lo: P, hi: P) -> Vec<Fill> {
    fills
        .into_iter()
        .filter_map(|f| {
            let polygons: Vec<Polygon> = f
                .polygons
                .into_iter()
                .filter_map(|p| {
                    let points = clip_polygon(p.points, lo, hi);
                    let q = Polygon { points };
                    (q.points.len() >= 3 && q.area() != 0.0).then_some(q)
                })
                .collect();
            (!polygons.is_empty()).then_some(Fill { rule: f.rule, polygons })
        })
        .collect()
}

/// A closed polygon clipped to the rectangle `lo`..`hi`, one side at a time.
fn clip_polygon(mut points: Vec<P>, lo: P, hi: P) -> Vec<P> {
    // (axis, bound, keep the side above it)
    for (axis, bound, above) in [(0, lo[0], true), (0, hi[0], false), (1, lo[1], true), (1, hi[1], false)] {
        if points.is_empty() {
            break;
        }
        let inside = |p: P| if above { p[axis] >= bound } else { p[axis] <= bound };
        let cross = |a: P, b: P| {
            let t = (bound - a[axis]) / (b[axis] - a[axis]);
            let mut q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            // Exactly on the side, whatever the rounding.
            q[axis] = bound;
            q
        };
        let mut out = Vec::with_capacity(points.len() + 4);
        let n = points.len();
        for i in 0..n {
            let (a, b) = (points[(i + n - 1) % n], points[i]);
            match (inside(a), inside(b)) {
                (true, true) => out.push(b),
                (true, false) => out.push(cross(a, b)),
                (false, true) => {
                    out.push(cross(a, b));
                    out.push(b);
                }
                (false, false) => {}
            }
        }
        out.dedup();
        while out.len() > 1 && out.first() == out.last() {
            out.pop();
        }
        points = out;
    }
    points
}

/// The root's viewBox transform (user units to viewport units), from its
/// `viewBox`, `width`, `height` and `preserveAspectRatio`, and the
/// viewport's size (width, height) where it is known: from the `viewBox`
/// (and the sizes), or from an absolute `width` and `height` without one.
fn view_box(tag: &Tag<'_>) -> Result<(Mat, Option<[f64; 2]>), SvgError> {
    let attr_err = |attribute: &str, message: String| SvgError::Attribute {
        line: tag.line,
        element: tag.name.to_owned(),
        attribute: attribute.to_owned(),
        message,
    };
    // An absolute length, or None for a missing, `auto` or percentage one.
    let size = |name: &str| -> Result<Option<f64>, SvgError> {
        match tag.attr(name).map(str::trim) {
            None | Some("auto") => Ok(None),
            Some(t) if t.ends_with('%') => Ok(None),
            Some(t) => match parse_length(t) {
                Ok(n) if n > 0.0 => Ok(Some(n)),
                Ok(_) => Err(attr_err(name, format!("'{t}' must be positive"))),
                Err(m) => Err(attr_err(name, m)),
            },
        }
    };
    let Some(vb) = tag.attr("viewBox") else {
        let viewport = size("width")?.zip(size("height")?).map(|(w, h)| [w, h]);
        return Ok((IDENTITY, viewport));
    };
    let mut lx = Lexer::new(vb);
    let mut v = [0.0; 4];
    for (k, slot) in v.iter_mut().enumerate() {
        lx.skip_wsp_comma();
        *slot = match lx.number() {
            Some(n) if n.is_finite() => n,
            _ => {
                return Err(attr_err(
                    "viewBox",
                    format!(
                        "'{}' is not four numbers (min-x, min-y, width, height): number {} is missing",
                        vb.trim(),
                        k + 1
                    ),
                ));
            }
        };
    }
    lx.skip_wsp_comma();
    if lx.peek().is_some() {
        return Err(attr_err("viewBox", format!("'{}' has more than four numbers", vb.trim())));
    }
    let [x, y, w, h] = v;
    if !(w > 0.0 && h > 0.0) {
        return Err(attr_err("viewBox", format!("'{}': its width and height must be positive", vb.trim())));
    }
    let (vw, vh) = match (size("width")?, size("height")?) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => (a, a * h / w),
        (None, Some(b)) => (b * w / h, b),
        (None, None) => (w, h),
    };
    let par = tag.attr("preserveAspectRatio").unwrap_or("xMidYMid meet").trim();
    let mut words = par.split_ascii_whitespace();
    let mut align = words.next().unwrap_or("xMidYMid");
    if align == "defer" {
        align = words.next().unwrap_or("xMidYMid");
    }
    let slice = match words.next() {
        None | Some("meet") => false,
        Some("slice") => true,
        Some(other) => {
            return Err(attr_err("preserveAspectRatio", format!("'{other}' is neither 'meet' nor 'slice'")));
        }
    };
    let (sx, sy) = (vw / w, vh / h);
    if align == "none" {
        return Ok(([sx, 0.0, 0.0, sy, -x * sx, -y * sy], Some([vw, vh])));
    }
    let frac = |c: &str| match c {
        "Min" => Some(0.0),
        "Mid" => Some(0.5),
        "Max" => Some(1.0),
        _ => None,
    };
    let parsed = align
        .strip_prefix('x')
        .and_then(|r| r.get(..3).zip(r.get(3..)))
        .and_then(|(ax, rest)| Some((frac(ax)?, frac(rest.strip_prefix('Y')?)?)));
    let Some((fx, fy)) = parsed else {
        return Err(attr_err(
            "preserveAspectRatio",
            format!("'{align}' is not 'none' or one of xMinYMin ... xMaxYMax"),
        ));
    };
    let k = if slice { sx.max(sy) } else { sx.min(sy) };
    let tx = -x * k + fx * (vw - w * k);
    let ty = -y * k + fy * (vh - h * k);
    Ok(([k, 0.0, 0.0, k, tx, ty], Some([vw, vh])))
}

/// Handles one element under a rendered parent with transform `parent`:
/// draws it if it is a shape, and says how to treat its children.
#[allow(clippy::too_many_arguments)]
fn element(
    tag: &Tag<'_>,
    local: &str,
    (parent, parent_rule): (Mat, FillRule),
    tolerance: f64,
    budget: &mut usize,
    polys: &mut Vec<Fill>,
    unsupported: &mut Unsupported,
) -> Result<Mode, SvgError> {
    const SHAPES: [&str; 6] = ["path", "rect", "circle", "ellipse", "polygon", "polyline"];
    let renders = SHAPES.contains(&local) || matches!(local, "g" | "a");
    if !renders {
        if matches!(local, "svg" | "use" | "image" | "text" | "switch" | "foreignObject") {
            let what = if local == "svg" { "a nested <svg>".to_owned() } else { format!("<{local}>") };
            unsupported.note(what, tag.line);
        }
        // Everything else (defs, symbol, clipPath, title, line, unknown
        // and foreign elements) draws no fill here.
        return Ok(Mode::Skip);
    }
    // Presentation that changes geometry.
    let mut hidden = tag.attr("display").is_some_and(|v| v.trim() == "none");
    let mut rule_written = tag.attr("fill-rule").map(|v| ("fill-rule", v.trim().to_owned()));
    for name in ["clip-path", "mask"] {
        if tag.attr(name).is_some_and(|v| v.trim() != "none") {
            unsupported.note(format!("the '{name}' attribute"), tag.line);
        }
    }
    if let Some(style) = tag.attr("style") {
        for decl in style.split(';') {
            let Some((k, v)) = decl.split_once(':') else {
                continue;
            };
            let (k, v) = (k.trim(), v.trim());
            match k {
                "display" if v == "none" => hidden = true,
                // The style attribute wins over the presentation attribute.
                "fill-rule" => rule_written = Some(("style", v.to_owned())),
                "transform" => unsupported.note("a CSS transform in 'style'".into(), tag.line),
                "clip-path" | "mask" if v != "none" => {
                    unsupported.note(format!("'{k}' in 'style'"), tag.line);
                }
                _ => {}
            }
        }
    }
    if hidden {
        return Ok(Mode::Skip);
    }
    let attr_err = |attribute: &str, message: String| SvgError::Attribute {
        line: tag.line,
        element: tag.name.to_owned(),
        attribute: attribute.to_owned(),
        message,
    };
    let own = match tag.attr("transform") {
        Some(t) => parse_transform(t).map_err(|m| attr_err("transform", m))?,
        None => IDENTITY,
    };
    let m = mul(parent, own);
    let rule = match rule_written.as_ref().map(|(a, v)| (*a, v.as_str())) {
        None | Some((_, "inherit")) => parent_rule,
        Some((_, "nonzero")) => FillRule::NonZero,
        Some((_, "evenodd")) => FillRule::EvenOdd,
        Some((attribute, other)) => {
            return Err(attr_err(attribute, format!("fill-rule '{other}' is neither 'nonzero' nor 'evenodd'")));
        }
    };
    if !SHAPES.contains(&local) {
        return Ok(Mode::Render(m, rule));
    }

    let segs = shape_segments(tag, local, &attr_err)?;
    if segs.is_empty() {
        return Ok(Mode::Skip);
    }
    let s = stretch(m);
    if !(s.is_finite() && s > 0.0) {
        // Collapsed by scale(0) or the like: draws nothing.
        return Ok(Mode::Skip);
    }
    let mut flat =
        Flat { tol: tolerance / s, user_tol: tolerance, budget: *budget, paths: Vec::new(), cur: Vec::new() };
    flat.run(&segs)?;
    *budget = flat.budget;
    let mut fill = Fill { rule, polygons: Vec::new() };
    polygons(
        flat.paths,
        |p| {
            let q = apply(m, p);
            [q[0], -q[1]]
        },
        &mut fill.polygons,
    );
    if !fill.polygons.is_empty() {
        polys.push(fill);
    }
    Ok(Mode::Skip)
}

/// The outline of a shape element as path segments (empty: draws nothing).
fn shape_segments(
    tag: &Tag<'_>,
    local: &str,
    attr_err: &dyn Fn(&str, String) -> SvgError,
) -> Result<Vec<Seg>, SvgError> {
    let length = |name: &str| -> Result<Option<f64>, SvgError> {
        match tag.attr(name) {
            None => Ok(None),
            Some(v) if v.trim() == "auto" => Ok(None),
            Some(v) => parse_length(v).map(Some).map_err(|m| attr_err(name, m)),
        }
    };
    let non_negative = |name: &str| -> Result<Option<f64>, SvgError> {
        match length(name)? {
            Some(v) if v < 0.0 => Err(attr_err(name, format!("{v} is negative"))),
            other => Ok(other),
        }
    };
    let ellipse = |c: P, rx: f64, ry: f64| {
        let r = [rx, ry];
        let arc = |to| Seg::Arc { r, rot: 0.0, large: false, sweep: true, to };
        vec![Seg::Move([c[0] + rx, c[1]]), arc([c[0] - rx, c[1]]), arc([c[0] + rx, c[1]]), Seg::Close]
    };
    Ok(match local {
        "path" => match tag.attr("d") {
            Some(d) => parse_path(d).map_err(|e| {
                let SvgError::PathData { position, message } = e.into_error(d) else {
                    return attr_err("d", "invalid path data".into());
                };
                attr_err("d", format!("at character {position}: {message}"))
            })?,
            None => Vec::new(),
        },
        "polygon" | "polyline" => {
            let points = tag.attr("points").unwrap_or_default();
            let mut lx = Lexer::new(points);
            let mut nums = Vec::new();
            loop {
                lx.skip_wsp_comma();
                if lx.peek().is_none() {
                    break;
                }
                match lx.number() {
                    Some(v) if v.is_finite() => nums.push(v),
                    _ => {
                        return Err(attr_err("points", format!("expected a number, found {}", found(&lx))));
                    }
                }
            }
            if nums.len() % 2 != 0 {
                return Err(attr_err("points", format!("{} numbers do not make x,y pairs", nums.len())));
            }
            let mut segs: Vec<Seg> = nums
                .chunks_exact(2)
                .enumerate()
                .map(|(i, p)| {
                    let p = [p[0], p[1]];
                    if i == 0 { Seg::Move(p) } else { Seg::Line(p) }
                })
                .collect();
            if !segs.is_empty() {
                segs.push(Seg::Close);
            }
            segs
        }
        "rect" => {
            let x = length("x")?.unwrap_or(0.0);
            let y = length("y")?.unwrap_or(0.0);
            let w = non_negative("width")?.unwrap_or(0.0);
            let h = non_negative("height")?.unwrap_or(0.0);
            let (rx, ry) = match (non_negative("rx")?, non_negative("ry")?) {
                (None, None) => (0.0, 0.0),
                (Some(r), None) | (None, Some(r)) => (r, r),
                (Some(rx), Some(ry)) => (rx, ry),
            };
            let (rx, ry) = (rx.min(0.5 * w), ry.min(0.5 * h));
            if w == 0.0 || h == 0.0 {
                Vec::new()
            } else if rx == 0.0 || ry == 0.0 {
                vec![
                    Seg::Move([x, y]),
                    Seg::Line([x + w, y]),
                    Seg::Line([x + w, y + h]),
                    Seg::Line([x, y + h]),
                    Seg::Close,
                ]
            } else {
                let arc = |to| Seg::Arc { r: [rx, ry], rot: 0.0, large: false, sweep: true, to };
                vec![
                    Seg::Move([x + rx, y]),
                    Seg::Line([x + w - rx, y]),
                    arc([x + w, y + ry]),
                    Seg::Line([x + w, y + h - ry]),
                    arc([x + w - rx, y + h]),
                    Seg::Line([x + rx, y + h]),
                    arc([x, y + h - ry]),
                    Seg::Line([x, y + ry]),
                    arc([x + rx, y]),
                    Seg::Close,
                ]
            }
        }
        "circle" => {
            let c = [length("cx")?.unwrap_or(0.0), length("cy")?.unwrap_or(0.0)];
            match non_negative("r")? {
                Some(r) if r > 0.0 => ellipse(c, r, r),
                _ => Vec::new(),
            }
        }
        _ => {
            // "ellipse"; a missing or auto radius takes the other's value.
            let c = [length("cx")?.unwrap_or(0.0), length("cy")?.unwrap_or(0.0)];
            match (non_negative("rx")?, non_negative("ry")?) {
                (Some(rx), Some(ry)) if rx > 0.0 && ry > 0.0 => ellipse(c, rx, ry),
                (Some(r), None) | (None, Some(r)) if r > 0.0 => ellipse(c, r, r),
                _ => Vec::new(),
            }
        }
    })
}

/// A length attribute in user units: a number, optionally with an absolute
/// unit (px, in, cm, mm, pt, pc, Q).
fn parse_length(v: &str) -> Result<f64, String> {
    let t = v.trim();
    let mut lx = Lexer::new(t);
    let n = match lx.number() {
        Some(n) if n.is_finite() => n,
        Some(_) => return Err(format!("'{t}' is too large")),
        None => return Err(format!("'{t}' is not a length")),
    };
    let unit = t.get(lx.pos..).unwrap_or_default().trim();
    let per = match unit {
        "" | "px" => 1.0,
        "in" => 96.0,
        "cm" => 96.0 / 2.54,
        "mm" => 96.0 / 25.4,
        "Q" => 96.0 / 101.6,
        "pt" => 96.0 / 72.0,
        "pc" => 16.0,
        _ => {
            return Err(format!(
                "the unit '{unit}' is not supported; use plain numbers (user units) or \
                 px, mm, cm, in, pt or pc"
            ));
        }
    };
    let value = n * per;
    if value.is_finite() { Ok(value) } else { Err(format!("'{t}' is too large")) }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::geom::svg::fixtures::DOC;
    use crate::geom::svg::xml::decode_entities;
    use crate::geom::svg::{PolygonIndex, contains, contains_fills, contains_with};
    use std::f64::consts::PI;

    #[test]
    fn document_shapes_and_transforms() {
        let polys = load_svg_with_tolerance(DOC, 1e-4).unwrap();
        let areas: Vec<f64> = polys.iter().map(|p| p.area().abs()).collect();
        assert_eq!(polys.len(), 7, "{areas:?}");
        // The path: y flipped.
        assert_eq!(polys[0].points, vec![[0.0, 0.0], [10.0, 0.0], [10.0, -10.0], [0.0, -10.0]]);
        // Translated rect.
        assert_eq!(polys[1].points, vec![[100.0, 0.0], [110.0, 0.0], [110.0, -20.0], [100.0, -20.0]]);
        // Translate then scale: the triangle doubles.
        assert_eq!(polys[2].points, vec![[100.0, 0.0], [102.0, 0.0], [102.0, -2.0]]);
        // Rounded rect: 100 - (4 - pi) * 4.
        assert!((areas[3] - (100.0 - (4.0 - PI) * 4.0)).abs() < 1e-3, "{}", areas[3]);
        assert!((areas[4] / (25.0 * PI) - 1.0).abs() < 1e-4, "{}", areas[4]);
        assert!((areas[5] - 2.0 * PI).abs() < 1e-3);
        // The rotated ellipse stands upright.
        let ys = polys[5].points.iter().map(|p| p[1].abs()).fold(0.0, f64::max);
        assert!((ys - 2.0).abs() < 1e-9, "{ys}");
        assert!((areas[6] - 4.5).abs() < 1e-12);
        assert!(contains(&polys, [5.0, -5.0]));
        assert!(!contains(&polys, [5.0, 5.0]));
        assert!(contains(&polys, [50.0, -50.0]));
        assert!(contains(&polys, [105.0, -10.0]));
        // The scaled triangle overlaps the rect, both drawn the same way round.
        assert!(!contains(&polys, [101.5, -0.5]));
        assert!(contains_with(&polys, [101.5, -0.5], FillRule::NonZero));
    }

    #[test]
    fn document_errors() {
        let svg = |body: &str| format!("<svg xmlns=\"http://www.w3.org/2000/svg\">\n{body}\n</svg>");
        let err = |text: &str| load_svg(text).unwrap_err().to_string();
        assert!(err("<html><path d='M0 0 h1 v1 z'/></html>").contains("root element is <html>"));
        assert_eq!(err("just text"), "line 1: not an SVG document: there is no <svg> element");
        assert_eq!(err("<svg>\n<g>\n</svg>"), "line 3: </svg> does not match <g> from line 2");
        assert_eq!(err("<svg>\n<g>"), "line 2: <g> is never closed");
        assert!(err("<svg><path d='M0 0 h1 v1 z></svg>").contains("<path> is never closed"));
        assert!(err("<svg><!-- oops </svg>").contains("comment is never closed"));
        assert_eq!(
            err(&svg("<path d=\"M0 0 L 1\"/>")),
            "line 2: <path> attribute 'd': at character 9: expected a number for 'L', found the end"
        );
        assert!(err(&svg("<rect width='-1' height='2'/>")).contains("negative"));
        assert!(err(&svg("<rect width='10%' height='2'/>")).contains("unit '%'"));
        assert!(err(&svg("<polygon points='1 2 3'/>")).contains("3 numbers"));
        assert!(err(&svg("<g transform='rotate(1 2)'><rect width='1' height='1'/></g>")).contains("transform"));
        assert_eq!(err(&svg("<line x2='5' y2='5'/>")), SvgError::NoShapes.to_string());
        let e = err(&svg(
            "<text>Hi</text><rect width='1' height='1' clip-path='url(#c)'/>\n<text>x</text><use href='#a'/><svg/>",
        ));
        assert!(e.contains("<text> on line 2 and 1 more"), "{e}");
        assert!(e.contains("'clip-path' attribute on line 2"), "{e}");
        assert!(e.contains("<use> on line 3"), "{e}");
        assert!(e.contains("nested <svg> on line 3"), "{e}");
        assert!(err(&svg("<rect width='1' height='1' style='transform: rotate(3deg)'/>")).contains("CSS transform"));
        assert!(err("<svg a></svg>").contains("has no value"));
        assert!(err("<svg a=b></svg>").contains("quotes"));
        assert!(err("<svg></svg><svg></svg>").contains("after the root"));
        assert!(err("<svg></g>").contains("does not match"));
        assert!(err("</svg>").contains("never opened"));
        assert_eq!(load_svg_with_tolerance("<svg/>", 0.0), Err(SvgError::BadTolerance(0.0)));
    }

    #[test]
    fn lengths_and_entities() {
        assert_eq!(parse_length(" 2.5 ").unwrap(), 2.5);
        assert_eq!(parse_length("1in").unwrap(), 96.0);
        assert_eq!(parse_length("3px").unwrap(), 3.0);
        assert!((parse_length("25.4mm").unwrap() - 96.0).abs() < 1e-12);
        assert!(parse_length("1em").is_err());
        assert!(parse_length("abc").is_err());
        assert_eq!(decode_entities("a&amp;b&#65;&#x42;&lt;&bogus;&"), "a&bAB<&bogus;&");
        let polys = load_svg("<svg><path d=\"M0 0&#32;h1 v1z\"/></svg>").unwrap();
        assert_eq!(polys.len(), 1);
    }

    /// A pentagram drawn as one self-crossing path: its centre pentagon is
    /// wound twice.
    fn pentagram(rule_attr: &str) -> String {
        let pts: Vec<String> = (0..5)
            .map(|k| {
                let a = PI / 2.0 + f64::from(k * 2) * 2.0 * PI / 5.0;
                format!("{:.6},{:.6}", 50.0 + 40.0 * a.cos(), 50.0 - 40.0 * a.sin())
            })
            .collect();
        format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100"><path {rule_attr} d="M{} Z"/></svg>"#,
            pts.join(" L")
        )
    }

    #[test]
    fn fill_rule_of_a_pentagram() {
        // SVG's default is nonzero: the centre is filled.
        for attr in ["", r#"fill-rule="nonzero""#, r#"style="fill-rule: nonzero""#] {
            let fills = load_svg_fills(&pentagram(attr)).unwrap();
            assert_eq!(fills[0].rule, FillRule::NonZero, "{attr}");
            assert!(contains_fills(&fills, [50.0, -50.0]), "{attr}");
            assert!(PolygonIndex::of_fills(&fills).contains([50.0, -50.0]), "{attr}");
            // A point of the star is inside either way.
            assert!(contains_fills(&fills, [50.0, -15.0]), "{attr}");
        }
        for attr in [
            r#"fill-rule="evenodd""#,
            r#"style="fill-rule:evenodd""#,
            r#"fill-rule="nonzero" style="fill-rule:evenodd""#,
        ] {
            let fills = load_svg_fills(&pentagram(attr)).unwrap();
            assert_eq!(fills[0].rule, FillRule::EvenOdd, "{attr}");
            assert!(!contains_fills(&fills, [50.0, -50.0]), "{attr}");
            assert!(!PolygonIndex::of_fills(&fills).contains([50.0, -50.0]), "{attr}");
            assert!(contains_fills(&fills, [50.0, -15.0]), "{attr}");
        }
        // Inherited from a group, and overridden below it.
        let doc = pentagram("").replace("<path", r#"<g fill-rule="evenodd"><path"#).replace("</svg>", "</g></svg>");
        assert!(!contains_fills(&load_svg_fills(&doc).unwrap(), [50.0, -50.0]));
        let doc = doc.replace("<path", r#"<path fill-rule="inherit""#);
        assert!(!contains_fills(&load_svg_fills(&doc).unwrap(), [50.0, -50.0]));
        let bad = pentagram(r#"fill-rule="odd""#);
        let e = load_svg_fills(&bad).unwrap_err();
        assert!(matches!(&e, SvgError::Attribute { attribute, .. } if attribute == "fill-rule"), "{e}");
    }

    #[test]
    fn separate_shapes_never_cancel() {
        // Two overlapping squares, each even-odd: their overlap is in both.
        let doc = r#"<svg xmlns="http://www.w3.org/2000/svg" fill-rule="evenodd">
            <rect width="10" height="10"/><rect x="5" y="5" width="10" height="10"/></svg>"#;
        let fills = load_svg_fills(doc).unwrap();
        assert_eq!(fills.len(), 2);
        assert!(contains_fills(&fills, [7.0, -7.0]));
        assert!(PolygonIndex::of_fills(&fills).contains([7.0, -7.0]));
        assert!(!PolygonIndex::of_fills(&fills).contains([12.0, -2.0]));
    }

    #[test]
    fn content_outside_the_viewport_is_clipped() {
        let fills = |root: &str, body: &str| {
            load_svg_fills(&format!(r#"<svg xmlns="http://www.w3.org/2000/svg" {root}>{body}</svg>"#))
        };
        let area = |f: &[Fill]| f.iter().flat_map(|f| &f.polygons).map(|p| p.area().abs()).sum::<f64>();
        // Half of a rect sticks out left of the viewBox: that half is cut.
        let f = fills(r#"viewBox="0 0 100 100""#, r#"<rect x="-50" y="10" width="100" height="20"/>"#).unwrap();
        assert!((area(&f) - 50.0 * 20.0).abs() < 1e-9, "{}", area(&f));
        assert!(contains_fills(&f, [25.0, -20.0]));
        assert!(!contains_fills(&f, [-25.0, -20.0]));
        // Beyond the bottom and the right, too.
        let f = fills(r#"viewBox="0 0 100 100""#, r#"<rect x="90" y="90" width="30" height="30"/>"#).unwrap();
        assert!((area(&f) - 100.0).abs() < 1e-9, "{}", area(&f));
        // `meet` letterboxes a square viewBox in a wide viewport: the bands
        // beside it are in the viewport, kept; past the viewport is cut.
        // Scale 5, shifted 100 right: user x -20..0 is viewport 0..100.
        let root = r#"viewBox="0 0 40 40" width="400" height="200""#;
        let f = fills(root, r#"<rect x="-30" y="0" width="30" height="10"/>"#).unwrap();
        assert!((area(&f) - 100.0 * 50.0).abs() < 1e-6, "{}", area(&f));
        // `slice` fills the viewport with the viewBox: its overflow is cut
        // (scale 10, the viewBox's y 0..40 shown as 0..200: y 20..40 is out).
        let root = r#"viewBox="0 0 40 40" width="400" height="200" preserveAspectRatio="xMidYMin slice""#;
        let f = fills(root, r#"<rect x="0" y="0" width="40" height="40"/>"#).unwrap();
        assert!((area(&f) - 400.0 * 200.0).abs() < 1e-6, "{}", area(&f));
        // Without a viewBox, width and height clip; without them, nothing does.
        let f = fills(r#"width="10" height="10""#, r#"<rect x="5" y="5" width="10" height="10"/>"#).unwrap();
        assert!((area(&f) - 25.0).abs() < 1e-9, "{}", area(&f));
        let f = fills("", r#"<rect x="-5" y="-5" width="10" height="10"/>"#).unwrap();
        assert!((area(&f) - 100.0).abs() < 1e-9, "{}", area(&f));
        // A clipped pentagram keeps its fill rule: nonzero fills the centre,
        // evenodd leaves it empty, in the part that is kept.
        let star = "M50 0 L79.4 90.5 L2.4 34.5 L97.6 34.5 L20.6 90.5 Z";
        for (rule, centre) in [("nonzero", true), ("evenodd", false)] {
            let body = format!(r#"<path fill-rule="{rule}" d="{star}"/>"#);
            let f = fills(r#"viewBox="0 0 100 55""#, &body).unwrap();
            assert_eq!(contains_fills(&f, [50.0, -45.0]), centre, "{rule}");
            assert!(contains_fills(&f, [50.0, -10.0]), "{rule}");
            assert!(!contains_fills(&f, [25.0, -80.0]), "{rule}");
        }
        // Everything outside: refused, saying so.
        let e = fills(r#"viewBox="0 0 10 10""#, r#"<circle cx="50" cy="50" r="5"/>"#).unwrap_err();
        assert!(matches!(e, SvgError::OutsideViewport { shapes: 1, .. }), "{e}");
        assert!(e.to_string().contains("outside the drawing's viewport"), "{e}");
    }

    #[test]
    fn view_box_maps_user_units() {
        let square = |root: &str| {
            let doc = format!(
                r#"<svg xmlns="http://www.w3.org/2000/svg" {root}><rect x="10" y="10" width="10" height="10"/></svg>"#
            );
            let polys = load_svg(&doc).unwrap();
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for q in &polys[0].points {
                for i in 0..2 {
                    lo[i] = lo[i].min(q[i]);
                    hi[i] = hi[i].max(q[i]);
                }
            }
            // Back to SVG's y-down for reading.
            [lo[0], -hi[1], hi[0], -lo[1]]
        };
        let close = |a: [f64; 4], b: [f64; 4]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9);
        // No viewBox: user units.
        assert!(close(square(""), [10.0, 10.0, 20.0, 20.0]));
        // viewBox without a size: its own size, shifted to its origin.
        assert!(close(square(r#"viewBox="10 10 40 40""#), [0.0, 0.0, 10.0, 10.0]));
        // Scaled to width and height (px), uniformly.
        assert!(close(square(r#"viewBox="0 0 40 40" width="400" height="400""#), [100.0, 100.0, 200.0, 200.0]));
        // One length given: the other follows the aspect ratio; mm are px.
        let mm = 96.0 / 25.4;
        let got = square(r#"viewBox="0 0 40 20" width="40mm""#);
        assert!(close(got, [10.0 * mm, 10.0 * mm, 20.0 * mm, 20.0 * mm]), "{got:?}");
        // meet (the default) centres the smaller scale: 400x200 viewport,
        // 40x40 viewBox, scale 5, shifted 100 right.
        let got = square(r#"viewBox="0 0 40 40" width="400" height="200""#);
        assert!(close(got, [150.0, 50.0, 200.0, 100.0]), "{got:?}");
        let got = square(r#"viewBox="0 0 40 40" width="400" height="200" preserveAspectRatio="xMinYMax meet""#);
        assert!(close(got, [50.0, 50.0, 100.0, 100.0]), "{got:?}");
        // slice takes the larger scale; none stretches.
        let got = square(r#"viewBox="0 0 40 40" width="400" height="200" preserveAspectRatio="xMidYMin slice""#);
        assert!(close(got, [100.0, 100.0, 200.0, 200.0]), "{got:?}");
        let got = square(r#"viewBox="0 0 40 40" width="400" height="200" preserveAspectRatio="none""#);
        assert!(close(got, [100.0, 50.0, 200.0, 100.0]), "{got:?}");
        // The root's transform applies after the viewBox.
        let got = square(r#"viewBox="0 0 40 40" width="400" height="400" transform="translate(1 2)""#);
        assert!(close(got, [101.0, 102.0, 201.0, 202.0]), "{got:?}");
        for bad in [
            r#"viewBox="0 0 0 10""#,
            r#"viewBox="0 0 10""#,
            r#"viewBox="0 0 1 1 1""#,
            r#"viewBox="0 0 1 1" preserveAspectRatio="xMidYMid cover""#,
            r#"viewBox="0 0 1 1" preserveAspectRatio="middle""#,
        ] {
            let doc = format!(r#"<svg xmlns="http://www.w3.org/2000/svg" {bad}><rect width="1" height="1"/></svg>"#);
            assert!(matches!(load_svg(&doc), Err(SvgError::Attribute { .. })), "{bad}");
        }
    }
}
