//! Values of the evaluator: what an expression of a show evaluates to.

use crate::ir::{self, Rgb, Shape};
use crate::source::Span;
use crate::units::Dim;

/// Identifies a shape definition: module index and item index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DefId {
    /// The module.
    pub module: usize,
    /// The item in it.
    pub item: usize,
}

/// A shape as the evaluator keeps it: like [`ir::Shape`], but a call of a
/// shape defined in the language keeps its arguments, so that a keyframe
/// can be interpolated by its parameters (a walking figure's stride) rather
/// than by its parts.
#[derive(Clone, Debug, PartialEq)]
pub enum ShapeVal {
    /// A primitive.
    Prim(Shape),
    /// A shape defined in the language, called with these arguments.
    Instance {
        /// The definition.
        def: DefId,
        /// Its name, for messages.
        name: String,
        /// Every parameter's value, in order.
        args: Vec<Value>,
        /// The evaluated body.
        body: Box<ShapeVal>,
    },
    /// A union.
    Union(Vec<ShapeVal>),
    /// Translated.
    Translate([f64; 3], Box<ShapeVal>),
    /// Rotated (X, then Y, then Z).
    Rotate([f64; 3], Box<ShapeVal>),
    /// Scaled.
    Scale([f64; 3], Box<ShapeVal>),
    /// Coloured.
    Colour(Rgb, Box<ShapeVal>),
    /// Lights off.
    Dark(Box<ShapeVal>),
}

impl ShapeVal {
    /// The IR shape (calls flattened to their bodies).
    #[must_use]
    pub fn to_ir(&self) -> Shape {
        match self {
            ShapeVal::Prim(s) => s.clone(),
            ShapeVal::Instance { body, .. } => body.to_ir(),
            ShapeVal::Union(v) => Shape::Union(v.iter().map(ShapeVal::to_ir).collect()),
            ShapeVal::Translate(o, s) => Shape::Translate { offset: *o, shape: Box::new(s.to_ir()) },
            ShapeVal::Rotate(a, s) => Shape::Rotate { angles: *a, shape: Box::new(s.to_ir()) },
            ShapeVal::Scale(f, s) => Shape::Scale { factors: *f, shape: Box::new(s.to_ir()) },
            ShapeVal::Colour(c, s) => Shape::Colour { rgb: *c, shape: Box::new(s.to_ir()) },
            ShapeVal::Dark(s) => Shape::Dark(Box::new(s.to_ir())),
        }
    }
}

/// A launch, landing or parking layout before it is sized to the fleet.
#[derive(Clone, Debug, PartialEq)]
pub enum LayoutVal {
    /// A grid; rows and columns chosen for the fleet if not given.
    Grid {
        /// Rows, if given.
        rows: Option<usize>,
        /// Columns, if given.
        cols: Option<usize>,
        /// Spacing (x, y), m.
        spacing: [f64; 2],
        /// Where its first corner is, m.
        origin: [f64; 3],
        /// Where `grid(...)` is written.
        span: Span,
    },
    /// Explicit positions.
    Points(Vec<[f64; 3]>, Span),
}

impl LayoutVal {
    /// The layout moved by `o`.
    #[must_use]
    pub fn translated(self, o: [f64; 3]) -> Self {
        match self {
            LayoutVal::Grid { rows, cols, spacing, origin, span } => LayoutVal::Grid {
                rows,
                cols,
                spacing,
                origin: [origin[0] + o[0], origin[1] + o[1], origin[2] + o[2]],
                span,
            },
            LayoutVal::Points(p, s) => {
                LayoutVal::Points(p.into_iter().map(|q| [q[0] + o[0], q[1] + o[1], q[2] + o[2]]).collect(), s)
            }
        }
    }
}

/// A callable thing that is not a user shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Builtin {
    /// `sin(angle)`
    Sin,
    /// `cos(angle)`
    Cos,
    /// `tan(angle)`
    Tan,
    /// `asin(x)` → angle
    Asin,
    /// `acos(x)` → angle
    Acos,
    /// `atan2(y, x)` → angle
    Atan2,
    /// `sqrt(x)`
    Sqrt,
    /// `abs(x)`
    Abs,
    /// `min(a, b, ...)`
    Min,
    /// `max(a, b, ...)`
    Max,
    /// `floor(x)`
    Floor,
    /// `ceil(x)`
    Ceil,
    /// `round(x)`
    Round,
    /// `len(list)`
    Len,
    /// `lerp(a, b, t)`
    Lerp,
    /// `rgb(r, g, b)` with 0-255 channels
    Rgb,
    /// `hsv(h, s, v)`
    Hsv,
    /// `union(shapes...)`
    Union,
    /// `grid(rows:, cols:, spacing:)`
    Grid,
}

impl Builtin {
    /// Every global built-in, by name.
    pub const ALL: &'static [(&'static str, Builtin)] = &[
        ("sin", Builtin::Sin),
        ("cos", Builtin::Cos),
        ("tan", Builtin::Tan),
        ("asin", Builtin::Asin),
        ("acos", Builtin::Acos),
        ("atan2", Builtin::Atan2),
        ("sqrt", Builtin::Sqrt),
        ("abs", Builtin::Abs),
        ("min", Builtin::Min),
        ("max", Builtin::Max),
        ("floor", Builtin::Floor),
        ("ceil", Builtin::Ceil),
        ("round", Builtin::Round),
        ("len", Builtin::Len),
        ("lerp", Builtin::Lerp),
        ("rgb", Builtin::Rgb),
        ("hsv", Builtin::Hsv),
        ("union", Builtin::Union),
        ("grid", Builtin::Grid),
    ];

    /// The built-in with this name.
    #[must_use]
    pub fn lookup(name: &str) -> Option<Builtin> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|(_, b)| *b)
    }

    /// Its name.
    #[must_use]
    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|(_, b)| *b == self).map_or("?", |(n, _)| n)
    }
}

/// Where a string literal was written. Not part of the value: two equal
/// strings are equal wherever they come from.
#[derive(Clone, Copy, Debug)]
pub struct Origin(pub Span);

impl PartialEq for Origin {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// A value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A quantity (SI) with its dimension.
    Num(f64, Dim),
    /// A vector of 2 or 3 quantities of one dimension.
    Vector(Vec<f64>, Dim),
    /// `true` or `false`.
    Bool(bool),
    /// A string, with where it was written (a relative file name in it
    /// is resolved from that file's folder, wherever it is used).
    Str(String, Origin),
    /// A colour.
    Colour(Rgb),
    /// A list.
    List(Vec<Value>),
    /// `a..b`: whole numbers from a (inclusive) to b (exclusive).
    Range(i64, i64),
    /// A shape.
    Shape(ShapeVal),
    /// A launch/landing/park layout.
    Layout(LayoutVal),
    /// A shape definition (callable).
    ShapeDef(DefId),
    /// A built-in function.
    Builtin(Builtin),
    /// An intrinsic primitive (`@sphere`).
    Intrinsic(super::intrinsics::Intrinsic),
    /// A vehicle type.
    Vehicle(DefId),
    /// `inf`.
    Inf,
    /// A bare word used as a choice (`moderate`, `cylinder`).
    Word(String),
    /// Stands for a value whose evaluation failed (already reported).
    Error,
}

impl Value {
    /// What kind of value this is, in words.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Value::Num(_, d) => d.describe(),
            Value::Vector(v, d) if *d == Dim::NONE => {
                format!("a vector of {} plain numbers", v.len())
            }
            Value::Vector(v, d) => {
                format!("a vector of {} ({})", v.len(), d.describe().trim_start_matches("a ").trim_start_matches("an "))
            }
            Value::Bool(_) => "a true/false value".into(),
            Value::Str(..) => "a string".into(),
            Value::Colour(_) => "a colour".into(),
            Value::List(_) => "a list".into(),
            Value::Range(..) => "a range".into(),
            Value::Shape(_) => "a shape".into(),
            Value::Layout(_) => "a layout".into(),
            Value::ShapeDef(_) => "a shape definition".into(),
            Value::Builtin(_) | Value::Intrinsic(_) => "a function".into(),
            Value::Vehicle(_) => "a vehicle".into(),
            Value::Inf => "`inf`".into(),
            Value::Word(w) => format!("the word `{w}`"),
            Value::Error => "an invalid value".into(),
        }
    }
}

/// Converts a shape to the IR (for tests and callers outside `lower`).
#[must_use]
pub fn shape_to_ir(s: &ShapeVal) -> ir::Shape {
    s.to_ir()
}
