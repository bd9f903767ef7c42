//! The built-in functions (`sin`, `sqrt`, `min`, `rgb`, `union`, …): each
//! family checks its arguments and computes its value, and every bad
//! argument is a diagnostic at its span. `grid` binds its arguments by
//! name and lives with the layouts.

use super::{Eval, add_mismatch, hsv};
use crate::ir::Rgb;
use crate::lower::error::LowerError;
use crate::lower::types::{Ty, check, fmt_num};
use crate::lower::value::{Builtin, ShapeVal, Value};
use crate::source::Span;
use crate::syntax::ast::{self, BinOp};
use crate::units::Dim;

/// A call of a built-in, its arguments evaluated.
struct Call {
    b: Builtin,
    name: &'static str,
    span: Span,
    vals: Vec<(Value, Span)>,
}

impl Eval<'_> {
    pub(super) fn call_builtin(&mut self, b: Builtin, args: &[ast::Arg], span: Span) -> Value {
        if b == Builtin::Grid {
            return self.grid(args, span);
        }
        let name = b.name();
        if let Some(a) = args.iter().find(|a| a.name.is_some()) {
            return self.err(LowerError::UnknownArgument {
                callee: name.to_string(),
                name: a.name.as_ref().map(|n| n.name.clone()).unwrap_or_default(),
                span: a.span,
                help: Some(format!("`{name}` takes its arguments by position")),
            });
        }
        let vals: Vec<(Value, Span)> = args.iter().map(|a| (self.eval(&a.value), a.value.span)).collect();
        if vals.iter().any(|(v, _)| matches!(v, Value::Error)) {
            return Value::Error;
        }
        let c = Call { b, name, span, vals };
        match b {
            Builtin::Sin | Builtin::Cos | Builtin::Tan => self.trig(&c),
            Builtin::Asin | Builtin::Acos => self.inverse_trig(&c),
            Builtin::Atan2 => self.atan2(&c),
            Builtin::Sqrt => self.sqrt(&c),
            Builtin::Abs | Builtin::Floor | Builtin::Ceil | Builtin::Round => self.rounding(&c),
            Builtin::Min | Builtin::Max => self.extremum(&c),
            Builtin::Len => self.len(&c),
            Builtin::Lerp => self.lerp(&c),
            Builtin::Rgb => self.rgb(&c),
            Builtin::Hsv => self.hsv(&c),
            Builtin::Union => self.union(c),
            Builtin::Grid => Value::Error,
        }
    }

    /// Whether `c` has `n` arguments; a diagnostic if not.
    fn arity(&mut self, c: &Call, n: usize) -> bool {
        let given = c.vals.len();
        if given == n {
            return true;
        }
        let e = if given > n {
            LowerError::TooManyArguments { callee: c.name.to_string(), max: n, given, span: c.vals[n].1, help: None }
        } else {
            LowerError::MissingArgument {
                callee: c.name.to_string(),
                name: format!("argument {}", given + 1),
                span: c.span,
                help: Some(format!("`{}` takes {n} argument{}", c.name, if n == 1 { "" } else { "s" })),
            }
        };
        self.errors.push(e);
        false
    }

    /// Argument `i` as a number of dimension `d`; a diagnostic if not.
    fn number(&mut self, c: &Call, i: usize, d: Dim) -> Option<f64> {
        match check(c.vals[i].0.clone(), &Ty::Num(d), c.vals[i].1) {
            Ok(Value::Num(x, _)) => Some(x),
            Ok(_) => None,
            Err(e) => {
                self.errors.push(e);
                None
            }
        }
    }

    /// The `n` arguments of `c` as numbers of dimension `d`.
    fn numbers<const N: usize>(&mut self, c: &Call, d: [Dim; N]) -> Option<[f64; N]> {
        if !self.arity(c, N) {
            return None;
        }
        let mut out = [0.0; N];
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = self.number(c, i, d[i])?;
        }
        Some(out)
    }

    /// `x`, a plain number, if it is finite; a diagnostic if not.
    fn finite(&mut self, c: &Call, x: f64) -> Value {
        if x.is_finite() {
            Value::Num(x, Dim::NONE)
        } else {
            self.err(LowerError::NotFinite {
                what: format!("`{}(...)`", c.name),
                span: c.span,
                value: fmt_num(x),
                help: Some("the argument is outside the function's domain".into()),
            })
        }
    }

    /// A diagnostic: argument `i` is `found` where `expected` was wanted.
    fn mismatch(&mut self, c: &Call, i: usize, expected: &str) -> Value {
        let found = c.vals[i].0.describe();
        self.err(LowerError::TypeMismatch { expected: expected.into(), found, span: c.vals[i].1, help: None })
    }

    /// A diagnostic: argument `i` is outside `constraint`.
    fn outside(&mut self, c: &Call, i: usize, what: String, constraint: &str, x: f64) -> Value {
        self.err(LowerError::OutOfRange {
            what,
            constraint: constraint.into(),
            value: fmt_num(x),
            span: c.vals[i].1,
            help: None,
        })
    }

    fn trig(&mut self, c: &Call) -> Value {
        let Some([x]) = self.numbers(c, [Dim::ANGLE]) else {
            return Value::Error;
        };
        let r = match c.b {
            Builtin::Sin => x.sin(),
            Builtin::Cos => x.cos(),
            _ => x.tan(),
        };
        self.finite(c, r)
    }

    fn inverse_trig(&mut self, c: &Call) -> Value {
        let Some([x]) = self.numbers(c, [Dim::NONE]) else {
            return Value::Error;
        };
        if !(-1.0..=1.0).contains(&x) {
            return self.outside(c, 0, format!("the argument of `{}`", c.name), "from -1 to 1", x);
        }
        Value::Num(if c.b == Builtin::Asin { x.asin() } else { x.acos() }, Dim::ANGLE)
    }

    fn atan2(&mut self, c: &Call) -> Value {
        if !self.arity(c, 2) {
            return Value::Error;
        }
        let (Value::Num(y, dy), Value::Num(x, dx)) = (&c.vals[0].0, &c.vals[1].0) else {
            return self.err(LowerError::TypeMismatch {
                expected: "two numbers".into(),
                found: format!("{} and {}", c.vals[0].0.describe(), c.vals[1].0.describe()),
                span: c.span,
                help: None,
            });
        };
        if dy != dx {
            return self.err(add_mismatch(BinOp::Eq, *dy, *dx, c.vals[1].1));
        }
        Value::Num(y.atan2(*x), Dim::ANGLE)
    }

    fn sqrt(&mut self, c: &Call) -> Value {
        if !self.arity(c, 1) {
            return Value::Error;
        }
        let Value::Num(x, d) = c.vals[0].0 else {
            return self.mismatch(c, 0, "a number");
        };
        if x < 0.0 {
            return self.outside(c, 0, "the argument of `sqrt`".into(), "0 or more", x);
        }
        match d.sqrt() {
            Some(r) => Value::Num(x.sqrt(), r),
            None => self.err(LowerError::UnitMismatch {
                expected: "a quantity with a square root (m², s², or a plain number)".into(),
                found: d.describe(),
                span: c.vals[0].1,
                help: None,
            }),
        }
    }

    fn rounding(&mut self, c: &Call) -> Value {
        if !self.arity(c, 1) {
            return Value::Error;
        }
        let Value::Num(x, d) = c.vals[0].0 else {
            return self.mismatch(c, 0, "a number");
        };
        let r = match c.b {
            Builtin::Abs => x.abs(),
            Builtin::Floor => x.floor(),
            Builtin::Ceil => x.ceil(),
            _ => x.round(),
        };
        Value::Num(r, d)
    }

    /// `min` and `max`, of their arguments or of one list.
    fn extremum(&mut self, c: &Call) -> Value {
        let items: Vec<(Value, Span)> = match c.vals.as_slice() {
            [(Value::List(l), s)] => l.iter().map(|v| (v.clone(), *s)).collect(),
            _ => c.vals.clone(),
        };
        let mut best: Option<(f64, Dim)> = None;
        for (v, s) in &items {
            match (v, best) {
                (Value::Num(x, d), None) => best = Some((*x, *d)),
                (Value::Num(x, d), Some((y, d0))) => {
                    if *d != d0 {
                        return self.err(add_mismatch(BinOp::Eq, d0, *d, *s));
                    }
                    let take = if c.b == Builtin::Min { *x < y } else { *x > y };
                    if take {
                        best = Some((*x, *d));
                    }
                }
                (other, _) => {
                    return self.err(LowerError::TypeMismatch {
                        expected: "numbers".into(),
                        found: other.describe(),
                        span: *s,
                        help: None,
                    });
                }
            }
        }
        match best {
            Some((x, d)) => Value::Num(x, d),
            None => self.err(LowerError::MissingArgument {
                callee: c.name.to_string(),
                name: "a value".into(),
                span: c.span,
                help: Some(format!("`{}(a, b, ...)` needs at least one number", c.name)),
            }),
        }
    }

    fn len(&mut self, c: &Call) -> Value {
        if !self.arity(c, 1) {
            return Value::Error;
        }
        match &c.vals[0].0 {
            #[allow(clippy::cast_precision_loss)]
            Value::List(l) => Value::Num(l.len() as f64, Dim::NONE),
            #[allow(clippy::cast_precision_loss)]
            Value::Range(a, b) => Value::Num((b - a).max(0) as f64, Dim::NONE),
            _ => self.mismatch(c, 0, "a list"),
        }
    }

    fn lerp(&mut self, c: &Call) -> Value {
        if !self.arity(c, 3) {
            return Value::Error;
        }
        let Some(t) = self.number(c, 2, Dim::NONE) else {
            return Value::Error;
        };
        match crate::lower::interp::lerp_value(&c.vals[0].0, &c.vals[1].0, t) {
            Some(v) => v,
            None => self.err(LowerError::TypeMismatch {
                expected: "two numbers, vectors or colours of the same kind".into(),
                found: format!("{} and {}", c.vals[0].0.describe(), c.vals[1].0.describe()),
                span: c.span,
                help: None,
            }),
        }
    }

    fn rgb(&mut self, c: &Call) -> Value {
        let Some(rgb) = self.numbers(c, [Dim::NONE; 3]) else {
            return Value::Error;
        };
        for (i, &x) in rgb.iter().enumerate() {
            if !(0.0..=255.0).contains(&x) {
                return self.outside(c, i, "a colour channel".into(), "from 0 to 255", x);
            }
        }
        Value::Colour(Rgb(rgb.map(|x| x / 255.0)))
    }

    fn hsv(&mut self, c: &Call) -> Value {
        let Some([h, s, v]) = self.numbers(c, [Dim::ANGLE, Dim::NONE, Dim::NONE]) else {
            return Value::Error;
        };
        for (x, i) in [(s, 1), (v, 2)] {
            if !(0.0..=1.0).contains(&x) {
                return self.outside(c, i, "saturation and value".into(), "from 0 to 1", x);
            }
        }
        Value::Colour(hsv(h, s, v))
    }

    /// `union(a, b, ...)` of shapes, or of lists of shapes.
    fn union(&mut self, c: Call) -> Value {
        let mut parts = Vec::new();
        let mut flat: Vec<(Value, Span)> = Vec::new();
        for (v, s) in c.vals {
            match v {
                Value::List(items) => flat.extend(items.into_iter().map(|x| (x, s))),
                other => flat.push((other, s)),
            }
        }
        for (v, s) in flat {
            match v {
                Value::Shape(sh) => parts.push(sh),
                Value::Error => return Value::Error,
                other => {
                    return self.err(LowerError::TypeMismatch {
                        expected: "shapes".into(),
                        found: other.describe(),
                        span: s,
                        help: Some("`union(a, b, ...)` joins shapes".into()),
                    });
                }
            }
        }
        if parts.is_empty() {
            return self.err(LowerError::MissingArgument {
                callee: "union".into(),
                name: "a shape".into(),
                span: c.span,
                help: Some("`union(a, b, ...)` needs at least one shape".into()),
            });
        }
        Value::Shape(ShapeVal::Union(parts))
    }
}
