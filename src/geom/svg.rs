//! SVG outlines: path data, basic shapes and transforms, flattened to closed
//! polygons for the area passes.
//!
//! [`load_svg`] scans an SVG document (a small tag and attribute scanner, not
//! a full XML parser), takes the fill region of every `<path>`, `<polygon>`,
//! `<polyline>`, `<rect>`, `<circle>` and `<ellipse>`, applies `transform`
//! attributes (all six SVG transform functions, nested through `<g>` and
//! `<a>`), flattens curves to polylines within a chord tolerance, flips Y
//! (SVG's y axis points down; the result's points up) and returns closed
//! [`Polygon`]s in the root's viewport units (see `viewBox` below).
//! [`load_svg_fills`] keeps each shape's polygons together with its
//! `fill-rule`, as SVG fills them: each shape under its own rule, the
//! drawing the union of its shapes. [`contains`] tests points with the
//! even-odd rule, [`contains_with`] with either rule, [`contains_fills`] a
//! drawing's shapes, and [`PolygonIndex`] answers the same faster for many
//! queries.
//!
//! What is deliberately not done, and how it is reported:
//!
//! * Elements that would draw something this module cannot reproduce
//!   (`<text>`, `<use>`, `<image>`, `<switch>`, `<foreignObject>`, nested
//!   `<svg>`) and the attributes `clip-path` and `mask`, and CSS transforms
//!   in `style`, make [`load_svg`] fail with [`SvgError::Unsupported`] listing
//!   them all, rather than silently give a different shape.
//! * Paint is ignored: every shape contributes its fill region whatever its
//!   `fill`, `stroke`, `opacity` or `visibility`. `display="none"` (as an
//!   attribute or in `style`) hides an element and its children.
//! * Elements that are never rendered directly (`<defs>`, `<symbol>`,
//!   `<clipPath>`, `<mask>`, `<marker>`, `<pattern>`, gradients, `<title>`,
//!   `<metadata>`, ...) and unknown or foreign-namespace elements are
//!   skipped with their children; `<line>` has no fill region.
//! * `<style>` sheets (CSS selectors) are not applied.
//! * The root `<svg>`'s `viewBox` maps user units to the viewport as SVG
//!   specifies: scaled to `width` and `height` (absolute lengths, in px;
//!   one missing or a percentage takes the viewBox's aspect ratio, both
//!   missing keep the viewBox's size) and aligned by
//!   `preserveAspectRatio` (`none`, or `xMinYMin` ... `xMaxYMax` with
//!   `meet` or `slice`). Content outside the viewport (the rectangle of
//!   `width` by `height`, or of the viewBox's size) is clipped away, as the
//!   root `<svg>` clips it. Without a `viewBox`, points are in user units,
//!   clipped to `width` by `height` when both are absolute lengths.
//! * `fill-rule` (`nonzero`, SVG's default, or `evenodd`; an attribute or
//!   in `style`, inherited through groups) applies to each shape's own
//!   subpaths; separate shapes never cancel each other.

use std::fmt::Write as _;

use thiserror::Error;

/// Default chord tolerance for [`load_svg`]: the largest distance between a
/// curve and its polyline, in user units of the output.
pub const DEFAULT_TOLERANCE: f64 = 0.01;

/// The most points [`load_svg`] produces before giving up.
pub const MAX_POINTS: usize = 10_000_000;

/// The most line segments one curve is flattened into.
const MAX_CURVE_SEGMENTS: f64 = 1_000_000.0;

type P = [f64; 2];

/// A closed polygon: the last point joins the first (it is not repeated).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Polygon {
    /// Corner points, in order.
    pub points: Vec<[f64; 2]>,
}

impl Polygon {
    /// Signed area (shoelace formula): positive when the points run
    /// counter-clockwise in a y-up frame.
    pub fn area(&self) -> f64 {
        let n = self.points.len();
        let mut twice = 0.0;
        for i in 0..n {
            let a = self.points[i];
            let b = self.points[(i + 1) % n];
            twice += a[0] * b[1] - b[0] * a[1];
        }
        0.5 * twice
    }
}

/// How overlapping outlines combine into a filled region.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FillRule {
    /// Inside when a ray from the point crosses the outlines an odd number
    /// of times (SVG `fill-rule="evenodd"`).
    #[default]
    EvenOdd,
    /// Inside when the outlines wind around the point a nonzero number of
    /// times (SVG `fill-rule="nonzero"`).
    NonZero,
}

/// One shape of a drawing: its closed subpaths and the rule that fills them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Fill {
    /// The shape's `fill-rule`.
    pub rule: FillRule,
    /// Its subpaths, flattened.
    pub polygons: Vec<Polygon>,
}

/// Why an SVG document or path could not be turned into polygons.
///
/// Line numbers are 1-based lines of the SVG file; character positions in
/// path data are 1-based within the attribute value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SvgError {
    /// The document's markup is broken, or it is not SVG.
    #[error("line {line}: {message}")]
    Xml {
        /// 1-based line number.
        line: usize,
        /// What is wrong, in words.
        message: String,
    },

    /// An attribute whose value cannot be used.
    #[error("line {line}: <{element}> attribute '{attribute}': {message}")]
    Attribute {
        /// 1-based line number of the element.
        line: usize,
        /// The element's name.
        element: String,
        /// The attribute's name.
        attribute: String,
        /// What is wrong, in words.
        message: String,
    },

    /// Path data (a `d` attribute) that does not follow the grammar.
    #[error("path data at character {position}: {message}")]
    PathData {
        /// 1-based character position in the path data.
        position: usize,
        /// What is wrong, in words.
        message: String,
    },

    /// Features that would be drawn wrongly if ignored.
    #[error(
        "the SVG uses features the compiler does not support, so its shape would come out wrong: {}; \
         convert them to paths (e.g. Inkscape's \"Object to Path\" and \"Stroke to Path\")",
        .0.join("; ")
    )]
    Unsupported(Vec<String>),

    /// A document with no filled shape.
    #[error(
        "the SVG has no filled shapes (<path>, <polygon>, <polyline>, <rect>, <circle> or <ellipse> \
         with an area)"
    )]
    NoShapes,

    /// Every filled shape lies outside the root's viewport.
    #[error(
        "all {shapes} filled shape(s) lie outside the drawing's viewport ({width} by {height} \
         from its top left corner), which clips them away; move them inside it, or widen the \
         `viewBox` (or `width` and `height`)"
    )]
    OutsideViewport {
        /// How many shapes were drawn before clipping.
        shapes: usize,
        /// The viewport's width, in its units.
        width: f64,
        /// Its height.
        height: f64,
    },

    /// Flattening would produce more than [`MAX_POINTS`] points.
    #[error(
        "flattening the curves needs more than {limit} points at a tolerance of {tolerance}; \
         use a larger tolerance or a simpler drawing"
    )]
    TooManyPoints {
        /// The limit.
        limit: usize,
        /// The tolerance in use.
        tolerance: f64,
    },

    /// A tolerance that is not a positive finite number.
    #[error("the curve tolerance must be a positive finite number, not {0}")]
    BadTolerance(f64),
}

// ------------------------------------------------------------- lexing ----

/// A cursor over attribute text with SVG's number and separator rules.
struct Lexer<'a> {
    s: &'a [u8],
    pos: usize,
}

impl<'a> Lexer<'a> {
    fn new(s: &'a str) -> Self {
        Self { s: s.as_bytes(), pos: 0 }
    }

    fn peek(&self) -> Option<u8> {
        self.s.get(self.pos).copied()
    }

    fn skip_wsp(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r' | b'\x0c')) {
            self.pos += 1;
        }
    }

    /// Whitespace with at most one comma in it.
    fn skip_wsp_comma(&mut self) {
        self.skip_wsp();
        if self.peek() == Some(b',') {
            self.pos += 1;
            self.skip_wsp();
        }
    }

    fn at_number(&self) -> bool {
        matches!(self.peek(), Some(b'0'..=b'9' | b'.' | b'+' | b'-'))
    }

    /// An SVG number at the cursor: `-1`, `.5`, `1e-3`, `5.`; `.5.5` is two
    /// numbers and `-1-2` too.
    fn number(&mut self) -> Option<f64> {
        let s = self.s;
        let start = self.pos;
        let digit = |i: usize| s.get(i).is_some_and(u8::is_ascii_digit);
        let mut i = start;
        if matches!(s.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let mut digits = 0;
        while digit(i) {
            i += 1;
            digits += 1;
        }
        if s.get(i) == Some(&b'.') {
            i += 1;
            while digit(i) {
                i += 1;
                digits += 1;
            }
        }
        if digits == 0 {
            return None;
        }
        if matches!(s.get(i), Some(b'e' | b'E')) {
            let mut j = i + 1;
            if matches!(s.get(j), Some(b'+' | b'-')) {
                j += 1;
            }
            if digit(j) {
                while digit(j) {
                    j += 1;
                }
                i = j;
            }
        }
        let v: f64 = std::str::from_utf8(s.get(start..i)?).ok()?.parse().ok()?;
        self.pos = i;
        Some(v)
    }
}

/// An error at a byte offset of path data, before it gets its position.
struct PathErr {
    offset: usize,
    message: String,
}

impl PathErr {
    fn into_error(self, d: &str) -> SvgError {
        let position = d.get(..self.offset).map_or(self.offset, |s| s.chars().count()) + 1;
        SvgError::PathData { position, message: self.message }
    }
}

fn found(lx: &Lexer<'_>) -> String {
    match lx.peek() {
        None => "the end".into(),
        Some(_) => {
            let rest = String::from_utf8_lossy(lx.s.get(lx.pos..).unwrap_or_default());
            match rest.chars().next() {
                Some(c) => format!("'{c}'"),
                None => "the end".into(),
            }
        }
    }
}

impl Lexer<'_> {
    fn err(&self, message: String) -> PathErr {
        PathErr { offset: self.pos, message }
    }

    /// A number after optional separators, for command `cmd`.
    fn arg(&mut self, cmd: u8) -> Result<f64, PathErr> {
        self.skip_wsp_comma();
        match self.number() {
            Some(v) if v.is_finite() => Ok(v),
            Some(_) => Err(self.err("the number is too large".into())),
            None => Err(self.err(format!("expected a number for '{}', found {}", char::from(cmd), found(self)))),
        }
    }

    fn pair(&mut self, cmd: u8) -> Result<P, PathErr> {
        Ok([self.arg(cmd)?, self.arg(cmd)?])
    }

    fn flag(&mut self) -> Result<bool, PathErr> {
        self.skip_wsp_comma();
        match self.peek() {
            Some(b'0') => {
                self.pos += 1;
                Ok(false)
            }
            Some(b'1') => {
                self.pos += 1;
                Ok(true)
            }
            _ => Err(self.err(format!("expected an arc flag (0 or 1), found {}", found(self)))),
        }
    }
}

// -------------------------------------------------------- path parsing ----

/// A path segment in absolute coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Seg {
    Move(P),
    Line(P),
    Quad(P, P),
    Cubic(P, P, P),
    Arc { r: P, rot: f64, large: bool, sweep: bool, to: P },
    Close,
}

fn add(a: P, b: P) -> P {
    [a[0] + b[0], a[1] + b[1]]
}

fn reflect(ctrl: P, about: P) -> P {
    [2.0 * about[0] - ctrl[0], 2.0 * about[1] - ctrl[1]]
}

fn parse_path(d: &str) -> Result<Vec<Seg>, PathErr> {
    let mut lx = Lexer::new(d);
    let mut segs = Vec::new();
    let mut cur = [0.0, 0.0];
    let mut start = cur;
    let mut last_cubic: Option<P> = None;
    let mut last_quad: Option<P> = None;
    loop {
        lx.skip_wsp();
        let Some(letter) = lx.peek() else { break };
        if !letter.is_ascii_alphabetic() {
            return Err(lx.err(format!("expected a command letter, found {}", found(&lx))));
        }
        if !b"MmLlHhVvCcSsQqTtAaZz".contains(&letter) {
            return Err(lx.err(format!("unknown path command '{}'", char::from(letter))));
        }
        if segs.is_empty() && !matches!(letter, b'M' | b'm') {
            return Err(lx.err(format!("path data must begin with a moveto (M or m), not '{}'", char::from(letter))));
        }
        lx.pos += 1;
        if matches!(letter, b'Z' | b'z') {
            segs.push(Seg::Close);
            cur = start;
            last_cubic = None;
            last_quad = None;
            continue;
        }
        let mut cmd = letter;
        loop {
            let base = if cmd.is_ascii_lowercase() { cur } else { [0.0, 0.0] };
            let mut next_cubic = None;
            let mut next_quad = None;
            match cmd.to_ascii_uppercase() {
                b'M' => {
                    let p = add(base, lx.pair(cmd)?);
                    segs.push(Seg::Move(p));
                    cur = p;
                    start = p;
                    // Further pairs after a moveto are linetos.
                    cmd = if cmd == b'm' { b'l' } else { b'L' };
                }
                b'L' => {
                    cur = add(base, lx.pair(cmd)?);
                    segs.push(Seg::Line(cur));
                }
                b'H' => {
                    cur = [base[0] + lx.arg(cmd)?, cur[1]];
                    segs.push(Seg::Line(cur));
                }
                b'V' => {
                    cur = [cur[0], base[1] + lx.arg(cmd)?];
                    segs.push(Seg::Line(cur));
                }
                b'C' => {
                    let c1 = add(base, lx.pair(cmd)?);
                    let c2 = add(base, lx.pair(cmd)?);
                    cur = add(base, lx.pair(cmd)?);
                    segs.push(Seg::Cubic(c1, c2, cur));
                    next_cubic = Some(c2);
                }
                b'S' => {
                    let c1 = last_cubic.map_or(cur, |c| reflect(c, cur));
                    let c2 = add(base, lx.pair(cmd)?);
                    cur = add(base, lx.pair(cmd)?);
                    segs.push(Seg::Cubic(c1, c2, cur));
                    next_cubic = Some(c2);
                }
                b'Q' => {
                    let c = add(base, lx.pair(cmd)?);
                    cur = add(base, lx.pair(cmd)?);
                    segs.push(Seg::Quad(c, cur));
                    next_quad = Some(c);
                }
                b'T' => {
                    let c = last_quad.map_or(cur, |q| reflect(q, cur));
                    cur = add(base, lx.pair(cmd)?);
                    segs.push(Seg::Quad(c, cur));
                    next_quad = Some(c);
                }
                _ => {
                    // 'A': the only command left (checked above).
                    let r = [lx.arg(cmd)?, lx.arg(cmd)?];
                    let rot = lx.arg(cmd)?;
                    let large = lx.flag()?;
                    let sweep = lx.flag()?;
                    cur = add(base, lx.pair(cmd)?);
                    segs.push(Seg::Arc { r, rot, large, sweep, to: cur });
                }
            }
            if cur.iter().any(|c| !c.is_finite()) {
                return Err(lx.err("the coordinates grow too large".into()));
            }
            last_cubic = next_cubic;
            last_quad = next_quad;
            lx.skip_wsp_comma();
            if !lx.at_number() {
                break;
            }
        }
    }
    Ok(segs)
}

// ---------------------------------------------------------- flattening ----

/// Collects flattened subpaths, counting points against a budget.
struct Flat {
    tol: f64,
    /// The tolerance the user asked for, for error messages.
    user_tol: f64,
    budget: usize,
    paths: Vec<Vec<P>>,
    cur: Vec<P>,
}

impl Flat {
    fn push(&mut self, p: P) -> Result<(), SvgError> {
        if self.budget == 0 {
            return Err(self.too_many());
        }
        self.budget -= 1;
        self.cur.push(p);
        Ok(())
    }

    fn too_many(&self) -> SvgError {
        SvgError::TooManyPoints { limit: MAX_POINTS, tolerance: self.user_tol }
    }

    fn finish(&mut self) {
        if !self.cur.is_empty() {
            self.paths.push(std::mem::take(&mut self.cur));
        }
    }

    /// Segments needed so that a curve whose second derivative is at most
    /// `bound` over a parameter interval of length `span` deviates from its
    /// chords by at most the tolerance (h²·bound/8 ≤ tol).
    fn segments(&self, bound: f64, span: f64) -> Result<usize, SvgError> {
        let n = (span * (bound / (8.0 * self.tol)).sqrt()).ceil();
        if n.is_nan() || n > MAX_CURVE_SEGMENTS || n > self.budget as f64 {
            return Err(self.too_many());
        }
        Ok((n as usize).max(1))
    }

    fn run(&mut self, segs: &[Seg]) -> Result<(), SvgError> {
        let mut cur = [0.0, 0.0];
        let mut start = cur;
        let mut open = false;
        for &seg in segs {
            match seg {
                Seg::Move(p) => {
                    self.finish();
                    self.push(p)?;
                    cur = p;
                    start = p;
                    open = true;
                    continue;
                }
                Seg::Close => {
                    self.finish();
                    cur = start;
                    open = false;
                    continue;
                }
                _ => {}
            }
            if !open {
                // Drawing after a closepath starts a new subpath there.
                self.push(start)?;
                open = true;
            }
            match seg {
                Seg::Line(p) => {
                    self.push(p)?;
                    cur = p;
                }
                Seg::Quad(c, p) if dist_to_segment(c, cur, p) <= self.tol => {
                    // The curve lies in the hull of its control points,
                    // all within the tolerance of the chord.
                    self.push(p)?;
                    cur = p;
                }
                Seg::Cubic(c1, c2, p) if dist_to_segment(c1, cur, p).max(dist_to_segment(c2, cur, p)) <= self.tol => {
                    self.push(p)?;
                    cur = p;
                }
                Seg::Quad(c, p) => {
                    let d = len([cur[0] - 2.0 * c[0] + p[0], cur[1] - 2.0 * c[1] + p[1]]);
                    let n = self.segments(2.0 * d, 1.0)?;
                    for i in 1..n {
                        let t = i as f64 / n as f64;
                        let u = 1.0 - t;
                        self.push([
                            u * u * cur[0] + 2.0 * u * t * c[0] + t * t * p[0],
                            u * u * cur[1] + 2.0 * u * t * c[1] + t * t * p[1],
                        ])?;
                    }
                    self.push(p)?;
                    cur = p;
                }
                Seg::Cubic(c1, c2, p) => {
                    let d1 = len([cur[0] - 2.0 * c1[0] + c2[0], cur[1] - 2.0 * c1[1] + c2[1]]);
                    let d2 = len([c1[0] - 2.0 * c2[0] + p[0], c1[1] - 2.0 * c2[1] + p[1]]);
                    let n = self.segments(6.0 * d1.max(d2), 1.0)?;
                    for i in 1..n {
                        let t = i as f64 / n as f64;
                        let u = 1.0 - t;
                        let (a, b, c, e) = (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
                        self.push([
                            a * cur[0] + b * c1[0] + c * c2[0] + e * p[0],
                            a * cur[1] + b * c1[1] + c * c2[1] + e * p[1],
                        ])?;
                    }
                    self.push(p)?;
                    cur = p;
                }
                Seg::Arc { r, rot, large, sweep, to } => {
                    self.arc(cur, r, rot, large, sweep, to)?;
                    cur = to;
                }
                Seg::Move(_) | Seg::Close => {}
            }
        }
        self.finish();
        Ok(())
    }

    /// An elliptical arc, per the SVG implementation notes (endpoint to
    /// centre parameterisation, with out-of-range radii scaled up).
    fn arc(&mut self, from: P, r: P, rot_deg: f64, large: bool, sweep: bool, to: P) -> Result<(), SvgError> {
        if from == to {
            return Ok(());
        }
        let (mut rx, mut ry) = (r[0].abs(), r[1].abs());
        if rx == 0.0 || ry == 0.0 {
            return self.push(to);
        }
        let phi = (rot_deg % 360.0).to_radians();
        let (sin, cos) = phi.sin_cos();
        let hx = 0.5 * (from[0] - to[0]);
        let hy = 0.5 * (from[1] - to[1]);
        let x1 = cos * hx + sin * hy;
        let y1 = -sin * hx + cos * hy;
        let lambda = (x1 / rx).powi(2) + (y1 / ry).powi(2);
        if lambda > 1.0 {
            let s = lambda.sqrt();
            rx *= s;
            ry *= s;
        }
        let (rx2, ry2) = (rx * rx, ry * ry);
        let num = rx2 * ry2 - rx2 * y1 * y1 - ry2 * x1 * x1;
        let den = rx2 * y1 * y1 + ry2 * x1 * x1;
        let mut coef = (num / den).max(0.0).sqrt();
        if large == sweep {
            coef = -coef;
        }
        let cxp = coef * rx * y1 / ry;
        let cyp = -coef * ry * x1 / rx;
        let cx = cos * cxp - sin * cyp + 0.5 * (from[0] + to[0]);
        let cy = sin * cxp + cos * cyp + 0.5 * (from[1] + to[1]);
        let th1 = ((y1 - cyp) / ry).atan2((x1 - cxp) / rx);
        let th2 = ((-y1 - cyp) / ry).atan2((-x1 - cxp) / rx);
        let mut dth = th2 - th1;
        let tau = std::f64::consts::TAU;
        if sweep && dth < 0.0 {
            dth += tau;
        } else if !sweep && dth > 0.0 {
            dth -= tau;
        }
        if ![cx, cy, th1, dth, rx, ry].iter().all(|v| v.is_finite()) {
            // Radii or coordinates so extreme that the arithmetic overflows.
            return Err(self.too_many());
        }
        let n = self.segments(rx.max(ry), dth.abs())?;
        for i in 1..n {
            let th = th1 + dth * (i as f64 / n as f64);
            let (s, c) = th.sin_cos();
            self.push([cx + rx * cos * c - ry * sin * s, cy + rx * sin * c + ry * cos * s])?;
        }
        self.push(to)
    }
}

fn len(v: P) -> f64 {
    v[0].hypot(v[1])
}

/// Distance from `p` to the segment from `a` to `b`.
fn dist_to_segment(p: P, a: P, b: P) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if l2 > 0.0 { ((ap[0] * ab[0] + ap[1] * ab[1]) / l2).clamp(0.0, 1.0) } else { 0.0 };
    len([ap[0] - t * ab[0], ap[1] - t * ab[1]])
}

fn check_tolerance(tolerance: f64) -> Result<(), SvgError> {
    if tolerance.is_finite() && tolerance > 0.0 { Ok(()) } else { Err(SvgError::BadTolerance(tolerance)) }
}

/// Turns flattened subpaths into polygons: maps each point, drops repeated
/// points and subpaths with fewer than three corners.
fn polygons(paths: Vec<Vec<P>>, map: impl Fn(P) -> P, out: &mut Vec<Polygon>) {
    for path in paths {
        let mut points: Vec<P> = Vec::with_capacity(path.len());
        for p in path {
            let q = map(p);
            if points.last() != Some(&q) {
                points.push(q);
            }
        }
        while points.len() > 1 && points.first() == points.last() {
            points.pop();
        }
        if points.len() >= 3 {
            out.push(Polygon { points });
        }
    }
}

/// Flattens SVG path data (a `d` attribute) to polygons in the path's own
/// coordinates (SVG's y-down frame; no flip, no transform), each subpath
/// closed as filling closes it.
///
/// `tolerance` is the largest distance between a curve and its polyline.
/// Subpaths with fewer than three distinct points (they fill nothing) are
/// dropped.
pub fn flatten_path(d: &str, tolerance: f64) -> Result<Vec<Polygon>, SvgError> {
    check_tolerance(tolerance)?;
    let segs = parse_path(d).map_err(|e| e.into_error(d))?;
    let mut flat = Flat { tol: tolerance, user_tol: tolerance, budget: MAX_POINTS, paths: Vec::new(), cur: Vec::new() };
    flat.run(&segs)?;
    let mut out = Vec::new();
    polygons(flat.paths, |p| p, &mut out);
    Ok(out)
}

// ---------------------------------------------------------- transforms ----

/// An affine map `[a, b, c, d, e, f]`: x' = a·x + c·y + e, y' = b·x + d·y + f.
type Mat = [f64; 6];

const IDENTITY: Mat = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];

/// `m` after `n` (apply `n` first).
fn mul(m: Mat, n: Mat) -> Mat {
    [
        m[0] * n[0] + m[2] * n[1],
        m[1] * n[0] + m[3] * n[1],
        m[0] * n[2] + m[2] * n[3],
        m[1] * n[2] + m[3] * n[3],
        m[0] * n[4] + m[2] * n[5] + m[4],
        m[1] * n[4] + m[3] * n[5] + m[5],
    ]
}

fn apply(m: Mat, p: P) -> P {
    [m[0] * p[0] + m[2] * p[1] + m[4], m[1] * p[0] + m[3] * p[1] + m[5]]
}

/// The largest factor by which `m` stretches a length.
fn stretch(m: Mat) -> f64 {
    let s = m[0] * m[0] + m[1] * m[1] + m[2] * m[2] + m[3] * m[3];
    let det = m[0] * m[3] - m[1] * m[2];
    (0.5 * (s + (s * s - 4.0 * det * det).max(0.0).sqrt())).sqrt()
}

/// Parses a `transform` attribute (matrix, translate, scale, rotate, skewX,
/// skewY, in any sequence).
fn parse_transform(s: &str) -> Result<Mat, String> {
    let mut lx = Lexer::new(s);
    let mut m = IDENTITY;
    loop {
        lx.skip_wsp_comma();
        if lx.peek().is_none() {
            break;
        }
        let name_start = lx.pos;
        while lx.peek().is_some_and(|c| c.is_ascii_alphabetic()) {
            lx.pos += 1;
        }
        let name = String::from_utf8_lossy(lx.s.get(name_start..lx.pos).unwrap_or_default()).into_owned();
        if name.is_empty() {
            return Err(format!("expected a transform such as translate(...), found {}", found(&lx)));
        }
        lx.skip_wsp();
        if lx.peek() != Some(b'(') {
            return Err(format!("expected '(' after '{name}'"));
        }
        lx.pos += 1;
        let mut args = Vec::new();
        loop {
            lx.skip_wsp_comma();
            if lx.peek() == Some(b')') {
                lx.pos += 1;
                break;
            }
            match lx.number() {
                Some(v) if v.is_finite() && args.len() < 6 => args.push(v),
                Some(_) if args.len() >= 6 => {
                    return Err(format!("too many numbers in {name}(...)"));
                }
                Some(_) => return Err(format!("a number in {name}(...) is too large")),
                None => {
                    return Err(format!("expected a number or ')' in {name}(...), found {}", found(&lx)));
                }
            }
        }
        let bad = || format!("{name}(...) cannot take {} numbers", args.len());
        let t = match (name.as_str(), args.as_slice()) {
            ("matrix", &[a, b, c, d, e, f]) => [a, b, c, d, e, f],
            ("translate", &[x]) => [1.0, 0.0, 0.0, 1.0, x, 0.0],
            ("translate", &[x, y]) => [1.0, 0.0, 0.0, 1.0, x, y],
            ("scale", &[k]) => [k, 0.0, 0.0, k, 0.0, 0.0],
            ("scale", &[x, y]) => [x, 0.0, 0.0, y, 0.0, 0.0],
            ("rotate", &[a]) => rotation(a),
            ("rotate", &[a, x, y]) => mul(mul([1.0, 0.0, 0.0, 1.0, x, y], rotation(a)), [1.0, 0.0, 0.0, 1.0, -x, -y]),
            ("skewX", &[a]) => [1.0, 0.0, a.to_radians().tan(), 1.0, 0.0, 0.0],
            ("skewY", &[a]) => [1.0, a.to_radians().tan(), 0.0, 1.0, 0.0, 0.0],
            ("matrix" | "translate" | "scale" | "rotate" | "skewX" | "skewY", _) => {
                return Err(bad());
            }
            _ => return Err(format!("unknown transform '{name}'")),
        };
        m = mul(m, t);
    }
    if m.iter().all(|v| v.is_finite()) { Ok(m) } else { Err("the transform is too large".into()) }
}

fn rotation(deg: f64) -> Mat {
    let (s, c) = (deg % 360.0).to_radians().sin_cos();
    [c, s, -s, c, 0.0, 0.0]
}

// -------------------------------------------------------- XML scanning ----

/// An opening tag.
struct Tag<'a> {
    name: &'a str,
    attrs: Vec<(&'a str, String)>,
    self_closing: bool,
    line: usize,
}

impl Tag<'_> {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(n, _)| *n == name).map(|(_, v)| v.as_str())
    }
}

enum Event<'a> {
    Open(Tag<'a>),
    Close { name: &'a str, line: usize },
}

/// A minimal XML scanner: tags, attributes, comments, CDATA, processing
/// instructions and a DOCTYPE (skipped); text is ignored.
struct Scanner<'a> {
    s: &'a str,
    pos: usize,
    line: usize,
}

fn find(hay: &[u8], from: usize, needle: &[u8]) -> Option<usize> {
    hay.get(from..)?.windows(needle.len()).position(|w| w == needle).map(|i| from + i)
}

fn decode_entities(raw: &str) -> String {
    if !raw.contains('&') {
        return raw.to_owned();
    }
    let mut out = String::with_capacity(raw.len());
    let mut rest = raw;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        rest = &rest[i..];
        let decoded = rest.find(';').and_then(|j| {
            let name = &rest[1..j];
            let c = match name {
                "amp" => Some('&'),
                "lt" => Some('<'),
                "gt" => Some('>'),
                "quot" => Some('"'),
                "apos" => Some('\''),
                _ => {
                    let num = name.strip_prefix('#')?;
                    let code = match num.strip_prefix(['x', 'X']) {
                        Some(hex) => u32::from_str_radix(hex, 16).ok()?,
                        None => num.parse().ok()?,
                    };
                    char::from_u32(code)
                }
            };
            c.map(|c| (c, j))
        });
        match decoded {
            Some((c, j)) => {
                out.push(c);
                rest = &rest[j + 1..];
            }
            None => {
                // Unknown entity: kept as written; a number parse will fail.
                out.push('&');
                rest = &rest[1..];
            }
        }
    }
    out.push_str(rest);
    out
}

impl<'a> Scanner<'a> {
    fn bytes(&self) -> &'a [u8] {
        self.s.as_bytes()
    }

    fn advance_to(&mut self, to: usize) {
        let to = to.min(self.s.len());
        let skipped = self.bytes().get(self.pos..to).unwrap_or_default();
        self.line += skipped.iter().filter(|&&b| b == b'\n').count();
        self.pos = to;
    }

    fn xml(&self, line: usize, message: impl Into<String>) -> SvgError {
        SvgError::Xml { line, message: message.into() }
    }

    /// Skips past `end`, starting at `from`; an error if it never comes.
    fn skip_past(&mut self, from: usize, end: &[u8], what: &str) -> Result<(), SvgError> {
        let line = self.line;
        match find(self.bytes(), from, end) {
            Some(i) => {
                self.advance_to(i + end.len());
                Ok(())
            }
            None => Err(self.xml(line, format!("{what} is never closed"))),
        }
    }

    fn next(&mut self) -> Result<Option<Event<'a>>, SvgError> {
        loop {
            let b = self.bytes();
            let Some(lt) = find(b, self.pos, b"<") else {
                self.advance_to(b.len());
                return Ok(None);
            };
            self.advance_to(lt);
            let rest = b.get(lt..).unwrap_or_default();
            if rest.starts_with(b"<!--") {
                self.skip_past(lt + 4, b"-->", "a comment")?;
            } else if rest.starts_with(b"<![CDATA[") {
                self.skip_past(lt + 9, b"]]>", "a CDATA section")?;
            } else if rest.starts_with(b"<?") {
                self.skip_past(lt + 2, b"?>", "a processing instruction")?;
            } else if rest.starts_with(b"<!") {
                self.skip_doctype(lt)?;
            } else if rest.starts_with(b"</") {
                let line = self.line;
                let Some(gt) = find(b, lt, b">") else {
                    return Err(self.xml(line, "a closing tag is never finished"));
                };
                let name = self.s.get(lt + 2..gt).unwrap_or_default().trim();
                self.advance_to(gt + 1);
                return Ok(Some(Event::Close { name, line }));
            } else {
                return self.open_tag(lt).map(Some);
            }
        }
    }

    fn skip_doctype(&mut self, lt: usize) -> Result<(), SvgError> {
        let b = self.bytes();
        let line = self.line;
        let mut depth = 0usize;
        let mut quote: Option<u8> = None;
        let mut i = lt + 2;
        while let Some(&c) = b.get(i) {
            match (quote, c) {
                (Some(q), _) if c == q => quote = None,
                (Some(_), _) => {}
                (None, b'"' | b'\'') => quote = Some(c),
                (None, b'[') => depth += 1,
                (None, b']') => depth = depth.saturating_sub(1),
                (None, b'>') if depth == 0 => {
                    self.advance_to(i + 1);
                    return Ok(());
                }
                _ => {}
            }
            i += 1;
        }
        Err(self.xml(line, "a <!DOCTYPE ...> declaration is never closed"))
    }

    fn open_tag(&mut self, lt: usize) -> Result<Event<'a>, SvgError> {
        let b = self.bytes();
        let line = self.line;
        let is_name_end = |c: u8| c.is_ascii_whitespace() || c == b'/' || c == b'>';
        let mut i = lt + 1;
        while b.get(i).is_some_and(|&c| !is_name_end(c)) {
            i += 1;
        }
        let name = self.s.get(lt + 1..i).unwrap_or_default();
        if name.is_empty() || name.starts_with(|c: char| !(c.is_alphabetic() || c == '_' || c == ':')) {
            return Err(self.xml(line, "a '<' that does not start a tag (write &lt; in text)"));
        }
        let unclosed = |s: &Self| s.xml(line, format!("the tag <{name}> is never closed"));
        let mut attrs = Vec::new();
        loop {
            while b.get(i).is_some_and(u8::is_ascii_whitespace) {
                i += 1;
            }
            match b.get(i) {
                None => return Err(unclosed(self)),
                Some(b'>') => {
                    self.advance_to(i + 1);
                    return Ok(Event::Open(Tag { name, attrs, self_closing: false, line }));
                }
                Some(b'/') => {
                    if b.get(i + 1) != Some(&b'>') {
                        return Err(self.xml(line, format!("a stray '/' in the tag <{name}>")));
                    }
                    self.advance_to(i + 2);
                    return Ok(Event::Open(Tag { name, attrs, self_closing: true, line }));
                }
                Some(_) => {}
            }
            let a = i;
            while b.get(i).is_some_and(|&c| !(c.is_ascii_whitespace() || c == b'=' || c == b'>' || c == b'/')) {
                i += 1;
            }
            let attr = self.s.get(a..i).unwrap_or_default();
            while b.get(i).is_some_and(u8::is_ascii_whitespace) {
                i += 1;
            }
            if b.get(i) != Some(&b'=') {
                return Err(
                    self.xml(line, format!("the attribute '{attr}' of <{name}> has no value (write {attr}=\"...\")"))
                );
            }
            i += 1;
            while b.get(i).is_some_and(u8::is_ascii_whitespace) {
                i += 1;
            }
            let quote = match b.get(i) {
                Some(&q @ (b'"' | b'\'')) => q,
                None => return Err(unclosed(self)),
                Some(_) => {
                    return Err(self.xml(line, format!("the value of '{attr}' in <{name}> must be in quotes")));
                }
            };
            let Some(close) = find(b, i + 1, &[quote]) else {
                return Err(unclosed(self));
            };
            let value = decode_entities(self.s.get(i + 1..close).unwrap_or_default());
            if !attrs.iter().any(|(n, _)| *n == attr) {
                attrs.push((attr, value));
            }
            i = close + 1;
        }
    }
}

// ----------------------------------------------------------- documents ----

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

// ------------------------------------------------------------- inside ----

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
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn flat(d: &str) -> Vec<Polygon> {
        flatten_path(d, 1e-4).unwrap_or_else(|e| panic!("{d}: {e}"))
    }

    fn area(polys: &[Polygon]) -> f64 {
        polys.iter().map(|p| p.area().abs()).sum()
    }

    fn pts(d: &str) -> Vec<[f64; 2]> {
        flat(d).into_iter().flat_map(|p| p.points).collect()
    }

    #[test]
    fn lines_absolute_and_relative() {
        let square = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        for d in [
            "M0 0 L2 0 L2 2 L0 2 Z",
            "M0,0 2,0 2,2 0,2z",
            "m0 0 l2 0 l0 2 l-2 0 z",
            "m0 0 2 0 0 2 -2 0",
            "M0 0 H2 V2 H0 Z",
            "M 0 0 h 2 v 2 h -2 z",
            "M0 0h2v2h-2V0",
        ] {
            assert_eq!(pts(d), square, "{d}");
        }
        // Two subpaths; drawing after z restarts at the subpath start.
        let two = flat("M0 0 h1 v1 h-1 z l-1 0 0 -1 z M5 5 h1 v1 z");
        assert_eq!(two.len(), 3);
        assert_eq!(two[1].points, vec![[0.0, 0.0], [-1.0, 0.0], [-1.0, -1.0]]);
        // A relative moveto after z is relative to the subpath start.
        let after = flat("M10 10 h1 v1 z m1 1 h1 v1 z");
        assert_eq!(after[1].points[0], [11.0, 11.0]);
    }

    #[test]
    fn number_forms() {
        assert_eq!(pts("M.5.5L1e-3-2 3-4z"), vec![[0.5, 0.5], [0.001, -2.0], [3.0, -4.0]]);
        assert_eq!(pts("M-1-2 L+3.0E1,5. 1 1"), vec![[-1.0, -2.0], [30.0, 5.0], [1.0, 1.0]]);
        assert_eq!(pts("M0 0L1e2 0 0 1E+2"), vec![[0.0, 0.0], [100.0, 0.0], [0.0, 100.0]]);
    }

    #[test]
    fn quadratic_and_smooth_quadratic() {
        // The region under y = 1 - (x-1)^2 ... as a parabola through the
        // control point (1, 2): area 2/3 * base 2 * height 1.
        let a = area(&flat("M0 0 Q1 2 2 0 Z"));
        assert!((a - 4.0 / 3.0).abs() < 1e-3, "{a}");
        assert_eq!(flat("M0 0 Q 1 1 2 0 T 4 0 Z"), flat("M0 0 Q1 1 2 0 Q 3 -1 4 0 Z"));
        assert_eq!(flat("m0 0 q 1 1 2 0 t 2 0 z"), flat("M0 0 Q1 1 2 0 Q 3 -1 4 0 Z"));
        // T without a previous Q uses the current point: a straight line,
        // which flattens to its chord.
        assert_eq!(pts("M0 0 T 4 0 L 4 4"), vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]]);
        assert_eq!(pts("M0 0 C 1 0 3 0 4 0 L 4 4"), pts("M0 0 L 4 0 4 4"));
        // Repeated T reflects the previous T's control point.
        assert_eq!(flat("M0 0 Q1 1 2 0 T4 0 6 0Z"), flat("M0 0 Q1 1 2 0 Q3 -1 4 0 Q5 1 6 0Z"));
    }

    #[test]
    fn cubic_and_smooth_cubic() {
        // x = 3t^2 - 2t^3, y = 3t(1-t): enclosed area 0.6.
        let a = area(&flat("M0 0 C0 1 1 1 1 0 Z"));
        assert!((a - 0.6).abs() < 1e-3, "{a}");
        assert_eq!(flat("M0 0 C0 1 1 1 1 0 S 2 -1 2 0"), flat("M0 0 C0 1 1 1 1 0 C1 -1 2 -1 2 0"));
        assert_eq!(flat("M0 0 c0 1 1 1 1 0 s 1 -1 1 0"), flat("M0 0 C0 1 1 1 1 0 C1 -1 2 -1 2 0"));
        // S after a non-cubic: first control point is the current point.
        assert_eq!(flat("M0 0 L1 0 S 2 1 2 0"), flat("M0 0 L1 0 C1 0 2 1 2 0"));
        // Every flattened point lies on the curve, within tolerance of the chord.
        let p = pts("M0 0 C0 1 1 1 1 0");
        assert!(p.len() > 10);
        for q in &p {
            assert!(q[1] >= -1e-12 && q[1] <= 0.75 + 1e-12);
        }
    }

    #[test]
    fn arcs() {
        // A full circle from two half arcs: area pi.
        let c = flat("M-1 0 A1 1 0 0 1 1 0 A1 1 0 0 1 -1 0 Z");
        assert!((area(&c) - PI).abs() < 1e-3, "{}", area(&c));
        let c = flat("M-1 0 a1 1 0 1 0 2 0 a1 1 0 1 0 -2 0 z");
        assert!((area(&c) - PI).abs() < 1e-3, "{}", area(&c));
        // Radii too small are scaled up: a half circle of radius 1.
        let h = flat("M0 0 A0.1 0.1 0 0 1 2 0 Z");
        assert!((area(&h) - PI / 2.0).abs() < 1e-3, "{}", area(&h));
        // Flags: large arc of a circle of radius 1 through (0,0), (1,1)...
        let small = area(&flat("M1 0 A1 1 0 0 1 0 1 Z"));
        let large = area(&flat("M1 0 A1 1 0 1 1 0 1 Z"));
        assert!((small - (PI / 4.0 - 0.5)).abs() < 1e-3, "{small}");
        assert!((large - (3.0 * PI / 4.0 + 0.5)).abs() < 1e-3, "{large}");
        // Compact flags and a rotated ellipse (area 2 pi).
        let e = flat("M2,0a2,1 0 10-4,0a2,1 0 10 4,0z");
        assert!((area(&e) - 2.0 * PI).abs() < 2e-3, "{}", area(&e));
        let k = 3f64.sqrt();
        let rot = flat(&format!("M{k} 1 A2 1 30 0 1 {} -1 A2 1 30 0 1 {k} 1Z", -k));
        assert!((area(&rot) - 2.0 * PI).abs() < 2e-3, "{}", area(&rot));
        // Zero radius is a straight line; equal endpoints draw nothing.
        assert_eq!(pts("M0 0 A0 1 0 0 1 3 0 L3 3"), vec![[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]);
        assert_eq!(pts("M0 0 L1 0 A1 1 0 0 1 1 0 L1 1"), vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
        // The default tolerance keeps a radius-100 circle within 1e-3 relative.
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg"><circle cx="5" cy="5" r="100"/></svg>"#;
        let a = area(&load_svg(svg).unwrap());
        assert!((a / (PI * 1e4) - 1.0).abs() < 1e-3, "{a}");
    }

    #[test]
    fn path_errors() {
        let err = |d: &str| flatten_path(d, 0.01).unwrap_err().to_string();
        assert_eq!(err("L 1 2"), "path data at character 1: path data must begin with a moveto (M or m), not 'L'");
        assert_eq!(err("M 1"), "path data at character 4: expected a number for 'M', found the end");
        assert_eq!(err("M 1 2 X 3"), "path data at character 7: unknown path command 'X'");
        assert!(err("M0 0 A1 1 0 2 1 1 1").contains("arc flag"));
        assert!(err("M0 0 L 1e999 0").contains("too large"));
        assert!(err("M0 0 Z 1 2").contains("expected a command letter"));
        assert!(err("M0 0 L 1,,2").contains("expected a number"));
        assert!(err("M0 0 L 1 2 #").contains("expected a command letter, found '#'"));
        assert!(err("M0 0 L1 1 é").contains("character 11"));
        assert_eq!(flatten_path("M0 0", -1.0), Err(SvgError::BadTolerance(-1.0)));
        assert!(flatten_path("", 0.1).unwrap().is_empty());
        assert!(matches!(
            flatten_path("M0 0 C 1e300 1e300 -1e300 1e300 1 0", 1e-3),
            Err(SvgError::TooManyPoints { .. })
        ));
    }

    // No viewBox and no size, so nothing is clipped: shapes lie at
    // negative x and past x = 100.
    const DOC: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd" [
  <!ENTITY x "y">
]>
<!-- a comment with <path d="M0 0 h9 v9 z"/> in it -->
<svg xmlns="http://www.w3.org/2000/svg">
  <title>test &amp; such</title>
  <defs><path id="hidden" d="M0 0 h50 v50 h-50 z"/></defs>
  <path d='M0 0 H10 V10 H0 Z' fill="none" stroke="black"/>
  <g transform="translate(100, 0)">
    <rect x="0" y="0" width="10" height="20"/>
    <g transform="scale(2)"><polygon points="0,0 1,0 1,1"/></g>
  </g>
  <rect x="0" y="50" width="10" height="10" rx="2"/>
  <circle cx="50" cy="50" r="5"></circle>
  <ellipse cx="0" cy="0" rx="2" ry="1" transform="rotate(90)"/>
  <polyline points="0 0, 3 0, 3 3"/>
  <line x1="0" y1="0" x2="9" y2="9"/>
  <path d="M0 0 h1 v1 z" display="none"/>
  <g style="display: none"><rect width="5" height="5"/></g>
  <sodipodi:namedview xmlns:sodipodi="x"><inkscape:grid/></sodipodi:namedview>
  <![CDATA[ <rect width="1000" height="1000"/> ]]>
</svg>
"#;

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
    fn transform_functions() {
        let close = |a: Mat, b: Mat| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(parse_transform("matrix(1 2 3 4 5 6)").unwrap(), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]));
        assert!(close(parse_transform("translate(3)").unwrap(), [1.0, 0.0, 0.0, 1.0, 3.0, 0.0]));
        assert!(close(parse_transform("scale(2,3)").unwrap(), [2.0, 0.0, 0.0, 3.0, 0.0, 0.0]));
        assert!(close(parse_transform("rotate(90)").unwrap(), [0.0, 1.0, -1.0, 0.0, 0.0, 0.0]));
        let r = parse_transform("rotate(90 1 1)").unwrap();
        assert!(close(
            [apply(r, [2.0, 1.0])[0], apply(r, [2.0, 1.0])[1], 0.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 0.0, 0.0, 0.0, 0.0]
        ));
        assert!(close(parse_transform("skewX(45)").unwrap(), [1.0, 0.0, 1.0, 1.0, 0.0, 0.0]));
        assert!(close(parse_transform("skewY(45)").unwrap(), [1.0, 1.0, 0.0, 1.0, 0.0, 0.0]));
        // Lists apply right to left: translate after scale.
        let t = parse_transform(" translate(10,0) , scale(2) ").unwrap();
        assert_eq!(apply(t, [1.0, 1.0]), [12.0, 2.0]);
        assert!(parse_transform("spin(3)").unwrap_err().contains("unknown transform"));
        assert!(parse_transform("rotate(1 2)").unwrap_err().contains("cannot take 2"));
        assert!(parse_transform("scale(2").is_err());
        assert!(parse_transform("scale(1e308) scale(1e308)").unwrap_err().contains("too large"));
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

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn random_path_data_never_panics(d in "[MmLlHhVvCcSsQqTtAaZz0-9 .,eE+-]{0,60}") {
            if let Ok(polys) = flatten_path(&d, 0.01) {
                let _ = contains(&polys, [0.5, 0.5]);
            }
        }

        #[test]
        fn random_documents_never_panic(body in "[<>/=\"' a-z0-9!?\\[\\]&;#-]{0,120}") {
            let _ = load_svg(&body);
            let _ = load_svg(&format!("<svg>{body}</svg>"));
            let _ = load_svg(&format!("<svg><path d=\"{body}\"/></svg>"));
        }

        #[test]
        fn truncated_documents_never_panic(cut in 0usize..2000) {
            let end = DOC.char_indices().map(|(i, _)| i).rfind(|&i| i <= cut).unwrap_or(0);
            let r = load_svg(&DOC[..end]);
            // Cut anywhere before the closing tag, the document is incomplete.
            if end < DOC.trim_end().len() - "</svg>".len() {
                prop_assert!(r.is_err());
            }
        }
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
