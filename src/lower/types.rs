//! The types a parameter can declare, and the check of a value against one.

use super::error::LowerError;
use super::value::Value;
use crate::source::Span;
use crate::units::Dim;

/// Lowering's number format is the crate's ([`crate::text::fmt_num`]).
pub use crate::text::fmt_num;

/// A parameter's type.
#[derive(Clone, Debug, PartialEq)]
pub enum Ty {
    /// Anything.
    Any,
    /// A quantity of this dimension (`Dim::NONE`: a plain number).
    Num(Dim),
    /// A whole number ≥ 0.
    Count,
    /// A 3-vector of this dimension.
    Vec3(Dim),
    /// A 2-vector of this dimension.
    Vec2(Dim),
    /// A colour.
    Colour,
    /// A shape.
    Shape,
    /// A string.
    Str,
    /// `true` or `false`.
    Bool,
    /// A list of this.
    List(Box<Ty>),
}

/// Names of the types a shape parameter may declare.
pub const TYPE_NAMES: &[&str] = &[
    "number",
    "count",
    "length",
    "angle",
    "time",
    "speed",
    "acceleration",
    "position",
    "vector",
    "colour",
    "color",
    "shape",
    "string",
    "bool",
    "list",
    "points",
];

impl Ty {
    /// The type a declared name means.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Ty> {
        Some(match name {
            "number" => Ty::Num(Dim::NONE),
            "count" => Ty::Count,
            "length" => Ty::Num(Dim::LENGTH),
            "angle" => Ty::Num(Dim::ANGLE),
            "time" => Ty::Num(Dim::TIME),
            "speed" => Ty::Num(Dim::SPEED),
            "acceleration" => Ty::Num(Dim::ACCEL),
            "position" => Ty::Vec3(Dim::LENGTH),
            "vector" => Ty::Vec3(Dim::NONE),
            "colour" | "color" => Ty::Colour,
            "shape" => Ty::Shape,
            "string" => Ty::Str,
            "bool" => Ty::Bool,
            "list" => Ty::List(Box::new(Ty::Any)),
            "points" => Ty::List(Box::new(Ty::Vec2(Dim::LENGTH))),
            _ => return None,
        })
    }

    /// The type in words ("a length").
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Ty::Any => "a value".into(),
            Ty::Num(d) => d.describe(),
            Ty::Count => "a whole number".into(),
            Ty::Vec3(d) if *d == Dim::LENGTH => "a position (x, y, z)".into(),
            Ty::Vec3(d) => format!("a vector of 3 ({})", strip_article(&d.describe())),
            Ty::Vec2(d) => format!("a vector of 2 ({})", strip_article(&d.describe())),
            Ty::Colour => "a colour".into(),
            Ty::Shape => "a shape".into(),
            Ty::Str => "a string".into(),
            Ty::Bool => "a true/false value".into(),
            Ty::List(t) => format!("a list of {}", strip_article(&t.describe())),
        }
    }

    /// An example of a value of this type, for help lines.
    #[must_use]
    pub fn example(&self) -> String {
        match self {
            Ty::Num(d) => d.example(),
            Ty::Count => "10".into(),
            Ty::Vec3(d) if *d == Dim::LENGTH => "(0 m, 0 m, 10 m)".into(),
            Ty::Vec3(d) => format!("({e}, {e}, {e})", e = d.example()),
            Ty::Vec2(d) => format!("({e}, {e})", e = d.example()),
            Ty::Colour => "#ff8800".into(),
            Ty::Shape => "sphere(radius: 1 m)".into(),
            Ty::Str => "\"text\"".into(),
            Ty::Bool => "true".into(),
            Ty::List(t) => format!("[{}]", t.example()),
            Ty::Any => "1".into(),
        }
    }
}

fn strip_article(s: &str) -> String {
    s.trim_start_matches("an ").trim_start_matches("a ").to_string()
}

/// Checks `v` against `ty`; the diagnostic points at `span`.
///
/// # Errors
/// A unit, type or range error.
pub fn check(v: Value, ty: &Ty, span: Span) -> Result<Value, LowerError> {
    match (ty, &v) {
        (_, Value::Error) | (Ty::Any, _) => Ok(v),
        (Ty::Num(d), Value::Num(_, vd)) => {
            if vd == d {
                Ok(v)
            } else {
                Err(unit_error(*d, *vd, span))
            }
        }
        (Ty::Count, Value::Num(x, vd)) => {
            if *vd != Dim::NONE {
                return Err(LowerError::UnitMismatch {
                    expected: "a whole number".into(),
                    found: vd.describe(),
                    span,
                    help: Some("a count has no unit".into()),
                });
            }
            if x.fract() != 0.0 {
                return Err(LowerError::NotInteger { what: "a count".into(), value: fmt_num(*x), span });
            }
            if *x < 0.0 {
                return Err(LowerError::OutOfRange {
                    what: "a count".into(),
                    constraint: "0 or more".into(),
                    value: fmt_num(*x),
                    span,
                    help: None,
                });
            }
            Ok(v)
        }
        (Ty::Vec3(d), Value::Vector(c, vd)) | (Ty::Vec2(d), Value::Vector(c, vd)) => {
            let n = if matches!(ty, Ty::Vec3(_)) { 3 } else { 2 };
            if c.len() != n {
                return Err(LowerError::TypeMismatch {
                    expected: ty.describe(),
                    found: v.describe(),
                    span,
                    help: Some(format!("write `{}`", ty.example())),
                });
            }
            if vd == d { Ok(v) } else { Err(unit_error(*d, *vd, span)) }
        }
        (Ty::Colour, Value::Colour(_))
        | (Ty::Shape, Value::Shape(_))
        | (Ty::Str, Value::Str(..))
        | (Ty::Bool, Value::Bool(_)) => Ok(v),
        (Ty::List(t), Value::List(items)) => {
            let mut out = Vec::with_capacity(items.len());
            for it in items {
                out.push(check(it.clone(), t, span)?);
            }
            Ok(Value::List(out))
        }
        (Ty::Num(d) | Ty::Vec3(d) | Ty::Vec2(d), Value::Num(_, vd) | Value::Vector(_, vd)) if vd != d => {
            Err(unit_error(*d, *vd, span))
        }
        _ => Err(LowerError::TypeMismatch {
            expected: ty.describe(),
            found: v.describe(),
            span,
            help: Some(format!("for example `{}`", ty.example())),
        }),
    }
}

/// The error for a quantity of dimension `found` where `expected` is needed.
#[must_use]
pub fn unit_error(expected: Dim, found: Dim, span: Span) -> LowerError {
    if found == Dim::NONE {
        LowerError::MissingUnit {
            expected: expected.describe(),
            span,
            help: Some(format!("write it with a unit, for example `{}`", expected.example())),
        }
    } else {
        LowerError::UnitMismatch {
            expected: expected.describe(),
            found: found.describe(),
            span,
            help: Some(format!("{} is written like `{}`", expected.describe(), expected.example())),
        }
    }
}

/// A quantity as diagnostics print it, with the unit of its dimension.
#[must_use]
pub fn fmt_quantity(x: f64, d: Dim) -> String {
    let unit = match d {
        Dim::NONE => "",
        Dim::LENGTH => " m",
        Dim::TIME => " s",
        Dim::SPEED => " m/s",
        Dim::ACCEL => " m/s²",
        Dim::FREQUENCY => " Hz",
        Dim::MASS => " kg",
        Dim::FORCE => " N",
        Dim::ANGLE => return format!("{} deg", fmt_num(x.to_degrees())),
        _ => return format!("{} {d}", fmt_num(x)),
    };
    format!("{}{unit}", fmt_num(x))
}
