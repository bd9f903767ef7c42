//! Path data: the `d` attribute parsed into absolute segments, and the
//! segments flattened to closed polylines within a chord tolerance
//! ([`flatten_path`]).

use super::lex::{Lexer, PathErr, found};
use super::{MAX_CURVE_SEGMENTS, MAX_POINTS, P, Polygon, SvgError};

/// A path segment in absolute coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Seg {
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

pub(super) fn parse_path(d: &str) -> Result<Vec<Seg>, PathErr> {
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

/// Collects flattened subpaths, counting points against a budget.
pub(super) struct Flat {
    pub(super) tol: f64,
    /// The tolerance the user asked for, for error messages.
    pub(super) user_tol: f64,
    pub(super) budget: usize,
    pub(super) paths: Vec<Vec<P>>,
    pub(super) cur: Vec<P>,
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

    pub(super) fn run(&mut self, segs: &[Seg]) -> Result<(), SvgError> {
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

pub(super) fn check_tolerance(tolerance: f64) -> Result<(), SvgError> {
    if tolerance.is_finite() && tolerance > 0.0 { Ok(()) } else { Err(SvgError::BadTolerance(tolerance)) }
}

/// Turns flattened subpaths into polygons: maps each point, drops repeated
/// points and subpaths with fewer than three corners.
pub(super) fn polygons(paths: Vec<Vec<P>>, map: impl Fn(P) -> P, out: &mut Vec<Polygon>) {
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::geom::svg::fixtures::{area, flat};
    use crate::geom::svg::load_svg;
    use std::f64::consts::PI;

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
}
