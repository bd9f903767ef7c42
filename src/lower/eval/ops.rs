//! The evaluator's operators: binary and unary operations with their units
//! checked, field access, and the modifiers (`at`, `rotate`, `scale`,
//! `color`, ...) applied to shapes.

use crate::lower::error::LowerError;
use crate::lower::types::{Ty, check, fmt_num, unit_error};
use crate::lower::value::{ShapeVal, Value};
use crate::source::Span;
use crate::syntax::ast::{self, BinOp, Modifier, UnOp};
use crate::units::Dim;

use super::{Eval, add_mismatch, far_away, within_reach};

impl Eval<'_> {
    #[allow(clippy::too_many_lines)]
    pub(super) fn binary(&mut self, op: BinOp, a: Value, b: Value, sa: Span, sb: Span, span: Span) -> Value {
        use Value::{Bool, Colour, Error, Num, Vector};
        let mismatch = |this: &mut Self, expected: String, found: &Value, at: Span, help: Option<String>| {
            this.err(LowerError::TypeMismatch { expected, found: found.describe(), span: at, help })
        };
        let v = match (op, &a, &b) {
            (_, Error, _) | (_, _, Error) => return Error,
            // `inf` is a weight (`weight inf`), not a number to compute with:
            // `inf - inf` would be NaN.
            (BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Pow, Value::Inf, _)
            | (BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Pow, _, Value::Inf) => {
                let num = |v: &Value| match v {
                    Value::Inf => Some(f64::INFINITY),
                    Num(x, _) => Some(*x),
                    _ => None,
                };
                let value = match (num(&a), num(&b)) {
                    (Some(x), Some(y)) => fmt_num(match op {
                        BinOp::Add => x + y,
                        BinOp::Sub => x - y,
                        BinOp::Mul => x * y,
                        BinOp::Div => x / y,
                        _ => x.powf(y),
                    }),
                    _ => "no number".into(),
                };
                return self.err(LowerError::NotFinite {
                    what: "this value".into(),
                    span,
                    value,
                    help: Some("`inf` only stands for an unbounded viewpoint weight (`weight inf`); compute with finite numbers".into()),
                });
            }
            (BinOp::Add | BinOp::Sub, Num(x, dx), Num(y, dy)) => {
                if dx != dy {
                    return self.err(add_mismatch(op, *dx, *dy, sb));
                }
                Num(if op == BinOp::Add { x + y } else { x - y }, *dx)
            }
            (BinOp::Add | BinOp::Sub, Vector(x, dx), Vector(y, dy)) => {
                if x.len() != y.len() {
                    return mismatch(self, format!("a vector of {}", x.len()), &b, sb, None);
                }
                if dx != dy {
                    return self.err(add_mismatch(op, *dx, *dy, sb));
                }
                let s = if op == BinOp::Add { 1.0 } else { -1.0 };
                Vector(x.iter().zip(y).map(|(p, q)| p + s * q).collect(), *dx)
            }
            (BinOp::Mul, Num(x, dx), Num(y, dy)) => Num(x * y, dx.times(*dy)),
            (BinOp::Mul, Num(k, dk), Vector(v, dv)) | (BinOp::Mul, Vector(v, dv), Num(k, dk)) => {
                Vector(v.iter().map(|c| c * k).collect(), dv.times(*dk))
            }
            (BinOp::Mul, Colour(c), Num(k, d)) | (BinOp::Mul, Num(k, d), Colour(c)) if *d == Dim::NONE => {
                Colour(c.map(|x| (x * k).clamp(0.0, 1.0)))
            }
            (BinOp::Div, Num(x, dx), Num(y, dy)) => {
                if *y == 0.0 {
                    return self.err(LowerError::NotFinite {
                        what: "this division".into(),
                        span,
                        value: "a division by zero".into(),
                        help: Some("the divisor is 0 here; divide by a value that is not 0".into()),
                    });
                }
                Num(x / y, dx.per(*dy))
            }
            (BinOp::Div, Vector(v, dv), Num(k, dk)) => {
                if *k == 0.0 {
                    return self.err(LowerError::NotFinite {
                        what: "this division".into(),
                        span,
                        value: "a division by zero".into(),
                        help: Some("the divisor is 0 here; divide by a value that is not 0".into()),
                    });
                }
                Vector(v.iter().map(|c| c / k).collect(), dv.per(*dk))
            }
            (BinOp::Pow, Num(x, dx), Num(n, dn)) => {
                if *dn != Dim::NONE {
                    return self.err(LowerError::UnitMismatch {
                        expected: "a plain number".into(),
                        found: dn.describe(),
                        span: sb,
                        help: Some("an exponent has no unit".into()),
                    });
                }
                if *dx == Dim::NONE {
                    Num(x.powf(*n), Dim::NONE)
                } else if n.fract() == 0.0 && n.abs() <= 4.0 {
                    #[allow(clippy::cast_possible_truncation)]
                    let k = *n as i8;
                    Num(x.powi(i32::from(k)), dx.pow(k))
                } else if *n == 0.5 {
                    match dx.sqrt() {
                        Some(d) => Num(x.sqrt(), d),
                        None => {
                            return self.err(LowerError::UnitMismatch {
                                expected: "a quantity with a square root".into(),
                                found: dx.describe(),
                                span: sa,
                                help: None,
                            });
                        }
                    }
                } else {
                    return self.err(LowerError::UnitMismatch {
                        expected: "a whole exponent from -4 to 4 for a quantity with a unit".into(),
                        found: format!("the exponent {}", fmt_num(*n)),
                        span: sb,
                        help: Some("raise plain numbers to any power; quantities with units to whole powers".into()),
                    });
                }
            }
            (BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne, Num(x, dx), Num(y, dy)) => {
                if dx != dy {
                    return self.err(add_mismatch(op, *dx, *dy, sb));
                }
                Bool(match op {
                    BinOp::Lt => x < y,
                    BinOp::Le => x <= y,
                    BinOp::Gt => x > y,
                    BinOp::Ge => x >= y,
                    BinOp::Eq => x == y,
                    _ => x != y,
                })
            }
            (BinOp::Eq, x, y) => Bool(x == y),
            (BinOp::Ne, x, y) => Bool(x != y),
            (BinOp::And, Bool(x), Bool(y)) => Bool(*x && *y),
            (BinOp::Or, Bool(x), Bool(y)) => Bool(*x || *y),
            (BinOp::Range, Num(x, dx), Num(y, dy)) => {
                for (v, d, s) in [(x, dx, sa), (y, dy, sb)] {
                    if *d != Dim::NONE {
                        return self.err(LowerError::UnitMismatch {
                            expected: "a whole number".into(),
                            found: d.describe(),
                            span: s,
                            help: Some("a range counts: `0..8`".into()),
                        });
                    }
                    if v.fract() != 0.0 || v.abs() > 1e12 {
                        return self.err(LowerError::NotInteger {
                            what: "a range's end".into(),
                            value: fmt_num(*v),
                            span: s,
                        });
                    }
                }
                #[allow(clippy::cast_possible_truncation)]
                Value::Range(*x as i64, *y as i64)
            }
            (BinOp::And | BinOp::Or, x, y) => {
                let (bad, at) = if matches!(x, Bool(_)) { (y, sb) } else { (x, sa) };
                return mismatch(self, "a true/false value".into(), bad, at, None);
            }
            _ => {
                return self.err(LowerError::TypeMismatch {
                    expected: format!("values that `{}` applies to", op.symbol()),
                    found: format!("{} {} {}", a.describe(), op.symbol(), b.describe()),
                    span,
                    help: None,
                });
            }
        };
        match v {
            Num(x, _) if !x.is_finite() => self.err(LowerError::NotFinite {
                what: "this value".into(),
                span,
                value: fmt_num(x),
                help: Some("the numbers are too large; use smaller values".into()),
            }),
            Vector(ref c, _) if c.iter().any(|x| !x.is_finite()) => self.err(LowerError::NotFinite {
                what: "this vector".into(),
                span,
                value: "a non-finite component".into(),
                help: None,
            }),
            v => v,
        }
    }

    pub(super) fn unary(&mut self, op: UnOp, v: Value, span: Span) -> Value {
        match (op, v) {
            (_, Value::Error) => Value::Error,
            (UnOp::Neg, Value::Num(x, d)) => Value::Num(-x, d),
            (UnOp::Neg, Value::Vector(c, d)) => Value::Vector(c.iter().map(|x| -x).collect(), d),
            (UnOp::Not, Value::Bool(b)) => Value::Bool(!b),
            (op, v) => self.err(LowerError::TypeMismatch {
                expected: if op == UnOp::Neg { "a number or a vector".into() } else { "a true/false value".into() },
                found: v.describe(),
                span,
                help: None,
            }),
        }
    }

    pub(super) fn field(&mut self, v: Value, f: &ast::Ident) -> Value {
        match (&v, f.name.as_str()) {
            (Value::Error, _) => Value::Error,
            (Value::Vector(c, d), "x") => Value::Num(c[0], *d),
            (Value::Vector(c, d), "y") => Value::Num(c[1], *d),
            (Value::Vector(c, d), "z") if c.len() == 3 => Value::Num(c[2], *d),
            (Value::Colour(c), "r") => Value::Num(c.r(), Dim::NONE),
            (Value::Colour(c), "g") => Value::Num(c.g(), Dim::NONE),
            (Value::Colour(c), "b") => Value::Num(c.b(), Dim::NONE),
            _ => self.err(LowerError::TypeMismatch {
                expected: "a vector (.x, .y, .z) or a colour (.r, .g, .b)".into(),
                found: format!("{} with field `.{}`", v.describe(), f.name),
                span: f.span,
                help: None,
            }),
        }
    }

    pub(super) fn modify(&mut self, v: Value, m: &Modifier, target: Span, mspan: Span) -> Value {
        // The argument is evaluated even when the target failed, so that a
        // mistake in it is reported too.
        let arg = match m {
            Modifier::At(a) | Modifier::Colour(a) | Modifier::Rotate(a) | Modifier::Scale(a) => {
                Some((self.eval(a), a.span))
            }
            Modifier::LightsOff => None,
        };
        if matches!(v, Value::Error) || matches!(arg, Some((Value::Error, _))) {
            return Value::Error;
        }
        if let (Modifier::At(_), Value::Layout(l), Some((p, ps))) = (m, &v, &arg) {
            return match check(p.clone(), &Ty::Vec3(Dim::LENGTH), *ps) {
                Ok(Value::Vector(c, _)) if !within_reach(&c) => self.err(far_away("a position", &c, *ps)),
                Ok(Value::Vector(c, _)) => Value::Layout(l.clone().translated([c[0], c[1], c[2]])),
                Ok(_) => Value::Error,
                Err(e) => self.err(e),
            };
        }
        let Value::Shape(shape) = v else {
            return self.err(LowerError::TypeMismatch {
                expected: format!("a shape (for `{}`)", m.keyword()),
                found: v.describe(),
                span: target,
                help: Some(format!(
                    "`{}` applies to shapes{}",
                    m.keyword(),
                    if matches!(m, Modifier::At(_)) { " and layouts" } else { "" }
                )),
            });
        };
        let inner = Box::new(shape);
        let out = match (m, arg) {
            (Modifier::At(_), Some((p, ps))) => match check(p, &Ty::Vec3(Dim::LENGTH), ps) {
                Ok(Value::Vector(c, _)) if !within_reach(&c) => return self.err(far_away("a position", &c, ps)),
                Ok(Value::Vector(c, _)) => ShapeVal::Translate([c[0], c[1], c[2]], inner),
                Ok(_) => return Value::Error,
                Err(e) => return self.err(e),
            },
            (Modifier::Colour(_), Some((c, cs))) => match check(c, &Ty::Colour, cs) {
                Ok(Value::Colour(c)) => ShapeVal::Colour(c, inner),
                Ok(_) => return Value::Error,
                Err(e) => return self.err(e),
            },
            (Modifier::Rotate(_), Some((a, s))) => match a {
                Value::Num(_, Dim::ANGLE) | Value::Vector(_, Dim::ANGLE)
                    if angles_of(&a).iter().any(|x| !crate::limits::ANGLE.contains(*x)) =>
                {
                    let bad =
                        angles_of(&a).into_iter().find(|x| !crate::limits::ANGLE.contains(*x)).unwrap_or(f64::NAN);
                    return self.err(LowerError::OutOfRange {
                        what: "a rotation".into(),
                        constraint: crate::lower::props::limit_text(&crate::limits::ANGLE, Dim::ANGLE),
                        value: crate::lower::types::fmt_quantity(bad, Dim::ANGLE),
                        span: s,
                        help: Some("an angle is a turn: write it between -360 deg and 360 deg".into()),
                    });
                }
                Value::Num(x, Dim::ANGLE) => ShapeVal::Rotate([0.0, 0.0, x], inner),
                Value::Vector(c, Dim::ANGLE) if c.len() == 3 => ShapeVal::Rotate([c[0], c[1], c[2]], inner),
                Value::Num(_, d) | Value::Vector(_, d) if d != Dim::ANGLE => {
                    let mut e = unit_error(Dim::ANGLE, d, s);
                    if let LowerError::MissingUnit { help, .. } | LowerError::UnitMismatch { help, .. } = &mut e {
                        *help = Some("rotate by an angle about Z (`rotate 30 deg`) or by angles about X, Y, Z (`rotate (0 deg, 90 deg, 0 deg)`)".into());
                    }
                    return self.err(e);
                }
                other => {
                    return self.err(LowerError::TypeMismatch {
                        expected: "an angle or (x, y, z) angles".into(),
                        found: other.describe(),
                        span: s,
                        help: Some("`rotate 30 deg` or `rotate (0 deg, 90 deg, 0 deg)`".into()),
                    });
                }
            },
            (Modifier::Scale(_), Some((k, s))) => {
                let f = match k {
                    Value::Num(x, Dim::NONE) => [x, x, x],
                    Value::Vector(c, Dim::NONE) if c.len() == 3 => [c[0], c[1], c[2]],
                    // (A plain vector of the wrong length is a type error below.)
                    Value::Num(_, d) | Value::Vector(_, d) if d != Dim::NONE => {
                        return self.err(LowerError::UnitMismatch {
                            expected: "a plain factor".into(),
                            found: d.describe(),
                            span: s,
                            help: Some("scale by a factor without unit: `scale 2` or `scale (1, 1, 2)`".into()),
                        });
                    }
                    other => {
                        return self.err(LowerError::TypeMismatch {
                            expected: "a factor or (x, y, z) factors".into(),
                            found: other.describe(),
                            span: s,
                            help: Some("`scale 2` or `scale (1, 1, 2)`".into()),
                        });
                    }
                };
                if let Some(bad) = f.iter().find(|x| **x <= 0.0) {
                    return self.err(LowerError::OutOfRange {
                        what: "a scale factor".into(),
                        constraint: "greater than 0".into(),
                        value: fmt_num(*bad),
                        span: s,
                        help: Some("to mirror a shape, rotate it by 180 deg instead".into()),
                    });
                }
                if let Some(bad) = f.iter().find(|x| !crate::limits::SCALE.contains(**x)) {
                    return self.err(LowerError::OutOfRange {
                        what: "a scale factor".into(),
                        constraint: crate::limits::SCALE.range_text(),
                        value: fmt_num(*bad),
                        span: s,
                        help: Some(
                            "a show is flown within 100 km: scale by at most a million, or size the shape itself"
                                .into(),
                        ),
                    });
                }
                ShapeVal::Scale(f, inner)
            }
            (Modifier::LightsOff, _) => ShapeVal::Dark(inner),
            _ => return Value::Error,
        };
        let _ = mspan;
        Value::Shape(out)
    }
}

/// The angles of a rotation value (one about Z, or three).
fn angles_of(v: &Value) -> Vec<f64> {
    match v {
        Value::Num(x, _) => vec![*x],
        Value::Vector(c, _) => c.clone(),
        _ => vec![],
    }
}
