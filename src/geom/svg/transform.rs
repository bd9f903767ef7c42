//! The affine maps of SVG's `transform` attribute: `[a, b, c, d, e, f]`,
//! their product and the six transform functions.

use super::P;
use super::lex::{Lexer, found};

/// An affine map `[a, b, c, d, e, f]`: x' = a·x + c·y + e, y' = b·x + d·y + f.
pub(super) type Mat = [f64; 6];

pub(super) const IDENTITY: Mat = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];

/// `m` after `n` (apply `n` first).
pub(super) fn mul(m: Mat, n: Mat) -> Mat {
    [
        m[0] * n[0] + m[2] * n[1],
        m[1] * n[0] + m[3] * n[1],
        m[0] * n[2] + m[2] * n[3],
        m[1] * n[2] + m[3] * n[3],
        m[0] * n[4] + m[2] * n[5] + m[4],
        m[1] * n[4] + m[3] * n[5] + m[5],
    ]
}

pub(super) fn apply(m: Mat, p: P) -> P {
    [m[0] * p[0] + m[2] * p[1] + m[4], m[1] * p[0] + m[3] * p[1] + m[5]]
}

/// The largest factor by which `m` stretches a length.
pub(super) fn stretch(m: Mat) -> f64 {
    let s = m[0] * m[0] + m[1] * m[1] + m[2] * m[2] + m[3] * m[3];
    let det = m[0] * m[3] - m[1] * m[2];
    (0.5 * (s + (s * s - 4.0 * det * det).max(0.0).sqrt())).sqrt()
}

/// Parses a `transform` attribute (matrix, translate, scale, rotate, skewX,
/// skewY, in any sequence).
pub(super) fn parse_transform(s: &str) -> Result<Mat, String> {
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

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
}
