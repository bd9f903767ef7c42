//! The abstract syntax tree of a `.show` file. Every node carries its
//! source span; nothing here is resolved or checked (that is `lower`'s job).

use serde::{Deserialize, Serialize};

use crate::source::Span;

/// A name with its span.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ident {
    /// The name.
    pub name: String,
    /// Where it is written.
    pub span: Span,
}

/// A parsed file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct File {
    /// Its items, in source order.
    pub items: Vec<Item>,
    /// The whole file.
    pub span: Span,
}

/// A top-level item.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Item {
    /// `import ...`
    Import(Import),
    /// `vehicle NAME { ... }`
    Vehicle(VehicleDef),
    /// `shape NAME(params) { ... }`
    Shape(ShapeDef),
    /// `let NAME = expr`
    Let(Let),
    /// `show "title" { ... }`
    Show(ShowDef),
}

impl Item {
    /// The item's span.
    #[must_use]
    pub fn span(&self) -> Span {
        match self {
            Item::Import(i) => i.span,
            Item::Vehicle(v) => v.span,
            Item::Shape(s) => s.span,
            Item::Let(l) => l.span,
            Item::Show(s) => s.span,
        }
    }
}

/// Where an import comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ImportFrom {
    /// `std::shapes`, or `std::shapes::sphere` when no list follows.
    Path(Vec<Ident>),
    /// `"relative/file.show"`
    File(StringLit),
}

/// Which names an import brings into scope.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ImportWhat {
    /// The last segment of the path is itself the name (`import std::shapes::sphere`).
    Single,
    /// `::*`
    Glob(Span),
    /// `::{a, b as c}`
    List(Vec<ImportName>),
}

/// `name` or `name as alias` in an import list.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImportName {
    /// The name in the module.
    pub name: Ident,
    /// The name in this file, if different.
    pub alias: Option<Ident>,
}

/// An `import` item.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Import {
    /// The module.
    pub from: ImportFrom,
    /// The names.
    pub what: ImportWhat,
    /// The whole item.
    pub span: Span,
}

/// A string literal (escapes resolved).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StringLit {
    /// The value.
    pub value: String,
    /// The literal, quotes included.
    pub span: Span,
}

/// `vehicle NAME (: BASE)? { props }`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleDef {
    /// Its name.
    pub name: Ident,
    /// The vehicle it starts from, if any.
    pub base: Option<Vec<Ident>>,
    /// Its properties.
    pub props: PropBlock,
    /// The whole item.
    pub span: Span,
}

/// `{ key value ... }`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PropBlock {
    /// The properties, in source order.
    pub props: Vec<Prop>,
    /// Braces included.
    pub span: Span,
}

/// `key value` or `key { ... }`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prop {
    /// The key.
    pub key: Ident,
    /// The value.
    pub value: PropValue,
    /// The whole property.
    pub span: Span,
}

/// A property's value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum PropValue {
    /// An expression.
    Expr(Expr),
    /// A nested block.
    Block(PropBlock),
}

/// `shape NAME(params) { body }`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeDef {
    /// Its name.
    pub name: Ident,
    /// Its parameters.
    pub params: Vec<Param>,
    /// Its body.
    pub body: Body,
    /// The whole item.
    pub span: Span,
}

/// `name (: type)? (= default)?`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// Its name.
    pub name: Ident,
    /// Its declared type, if any.
    pub ty: Option<Ident>,
    /// Its default, if any.
    pub default: Option<Expr>,
    /// The whole parameter.
    pub span: Span,
}

/// `{ let ...  expr }`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// The bindings, in order.
    pub lets: Vec<Let>,
    /// The value.
    pub value: Box<Expr>,
    /// Braces included.
    pub span: Span,
}

/// `let NAME = expr`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Let {
    /// The name bound.
    pub name: Ident,
    /// The value.
    pub value: Expr,
    /// The whole binding.
    pub span: Span,
}

/// `show "title" { ... }`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShowDef {
    /// The title.
    pub title: StringLit,
    /// The statements, in order.
    pub stmts: Vec<Stmt>,
    /// The whole item.
    pub span: Span,
}

/// A statement of a show.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// A viewpoint's clauses make its variant the largest; statements are few
// (one per line of a show), so they are not boxed.
#[allow(clippy::large_enum_variant)]
pub enum Stmt {
    /// `fleet N × vehicle`
    Fleet {
        /// How many.
        count: Expr,
        /// Which vehicle.
        vehicle: Vec<Ident>,
        /// The statement.
        span: Span,
    },
    /// `launch LAYOUT`
    Launch {
        /// The layout.
        layout: Expr,
        /// The statement.
        span: Span,
    },
    /// `land (at LAYOUT)?`
    Land {
        /// Where, if not at the launch positions.
        layout: Option<Expr>,
        /// The statement.
        span: Span,
    },
    /// `park LAYOUT`
    Park {
        /// The layout.
        layout: Expr,
        /// The statement.
        span: Span,
    },
    /// `frames RATE`
    Frames {
        /// A frequency or a period.
        rate: Expr,
        /// The statement.
        span: Span,
    },
    /// `viewpoint NAME? (at POS | area AREA) (weight W)? (fov A)? (eye H)?
    /// (spacing S | density D)?`
    Viewpoint(Viewpoint),
    /// `let NAME = expr`
    Let(Let),
    /// `at T "name" options { placements }`
    Keyframe(Keyframe),
    /// `music "FILE" (offset T)?`: the soundtrack.
    Music(Music),
    /// `tempo R (meter N/D)? (downbeat T)?` or `beats [T, …] (meter N/D)?`:
    /// where the bars and beats are.
    Tempo(Tempo),
    /// `NAME { props }` such as `site { ... }`
    Settings {
        /// The block's name.
        name: Ident,
        /// Its properties.
        props: PropBlock,
        /// The statement.
        span: Span,
    },
}

impl Stmt {
    /// The statement's span.
    #[must_use]
    pub fn span(&self) -> Span {
        match self {
            Stmt::Fleet { span, .. }
            | Stmt::Launch { span, .. }
            | Stmt::Land { span, .. }
            | Stmt::Park { span, .. }
            | Stmt::Frames { span, .. }
            | Stmt::Settings { span, .. } => *span,
            Stmt::Viewpoint(v) => v.span,
            Stmt::Music(m) => m.span,
            Stmt::Tempo(t) => t.span,
            Stmt::Let(l) => l.span,
            Stmt::Keyframe(k) => k.span,
        }
    }
}

/// A viewpoint statement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Viewpoint {
    /// Its name, if any.
    pub name: Option<Ident>,
    /// Its position (`at POS`), or its area of seats (`area AREA`) when
    /// `area` is set.
    pub position: Expr,
    /// Its weight ĉ, if given.
    pub weight: Option<Expr>,
    /// Its field of view, if given.
    pub fov: Option<Expr>,
    /// The statement.
    pub span: Span,
    /// Whether `position` is an area (`area rect(…)` / `area polygon(…)`)
    /// rather than a point.
    #[serde(default)]
    pub area: bool,
    /// An area's eye height (`eye H`), if given.
    #[serde(default)]
    pub eye: Option<Expr>,
    /// An area's seat spacing (`spacing S`), if given.
    #[serde(default)]
    pub spacing: Option<Expr>,
    /// An area's seat density (`density D`, seats per m²), if given.
    #[serde(default)]
    pub density: Option<Expr>,
    /// Its share of the audience (`share S`), if given.
    #[serde(default)]
    pub share: Option<Expr>,
}

/// A `music` statement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Music {
    /// The audio file, relative to the show's file.
    pub path: StringLit,
    /// The show time at which the track's start plays, if given.
    pub offset: Option<Expr>,
    /// The statement.
    pub span: Span,
}

/// Where a show's beats are: a tempo or a list.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Beats {
    /// `tempo R (downbeat T)?`: evenly spaced beats.
    Tempo {
        /// The tempo (beats per minute).
        rate: Expr,
        /// The first downbeat, in track time, if given.
        downbeat: Option<Expr>,
    },
    /// `beats [T, …]`: each beat's track time.
    List(Expr),
}

/// A `tempo` or `beats` statement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tempo {
    /// The beats.
    pub beats: Beats,
    /// The meter as written (`4/4`), if given.
    pub meter: Option<Meter>,
    /// The statement.
    pub span: Span,
}

/// A meter (time signature) such as `3/4`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Meter {
    /// Beats per bar, as written.
    pub beats: String,
    /// The note value of a beat, as written.
    pub unit: String,
    /// The signature.
    pub span: Span,
    /// The whole `meter N/D` clause.
    pub clause: Span,
}

/// A keyframe's time counted in bars or beats (`at bar 9`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MusicalUnit {
    /// `bar N`: the first beat of bar N (bar 1 beat 1 is the first downbeat).
    Bar,
    /// `beat N`: beat N counted from 1 at the first downbeat.
    Beat,
}

/// How a keyframe's time is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TimeAnchor {
    /// `at T`: absolute show time.
    At,
    /// `after D`: D after the previous keyframe (after its hold).
    After,
}

/// A keyframe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Keyframe {
    /// `at` or `after`.
    pub anchor: TimeAnchor,
    /// The time or delay.
    pub time: Expr,
    /// `bar` or `beat` before the time, with its span: the time is then a
    /// count of bars or beats, not seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub musical: Option<(MusicalUnit, Span)>,
    /// Its name (a cue), if any.
    pub name: Option<StringLit>,
    /// Its options, in source order.
    pub options: Vec<KeyframeOption>,
    /// What it shows.
    pub placements: Vec<Placement>,
    /// The span of `at T` (what diagnostics point at).
    pub head: Span,
    /// The whole keyframe.
    pub span: Span,
}

/// An option of a keyframe's header.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum KeyframeOption {
    /// `ease NAME`: how the move into this keyframe is timed.
    Ease(Ident, Span),
    /// `hold D`: the formation stays still for D.
    Hold(Expr, Span),
    /// `using N`: only N vehicles draw this keyframe.
    Using(Expr, Span),
    /// `spare park|dark`: what the others do.
    Spare(Ident, Span),
    /// `dark`: the move into this keyframe is flown with lights off.
    Dark(Span),
}

/// A shape placed in a keyframe, optionally labelled (`hero: cube(...)`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// The label, if any.
    pub label: Option<Ident>,
    /// The shape.
    pub expr: Expr,
    /// The whole placement.
    pub span: Span,
}

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^`
    Pow,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `==`
    Eq,
    /// `!=`
    Ne,
    /// `and`
    And,
    /// `or`
    Or,
    /// `..`
    Range,
}

impl BinOp {
    /// How the operator is written.
    #[must_use]
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::And => "and",
            BinOp::Or => "or",
            BinOp::Range => "..",
        }
    }
}

/// Unary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum UnOp {
    /// `-`
    Neg,
    /// `not`
    Not,
}

/// A shape modifier written after a value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Modifier {
    /// `at POS`
    At(Box<Expr>),
    /// `color C`
    Colour(Box<Expr>),
    /// `rotate ANGLE` or `rotate (rx, ry, rz)`
    Rotate(Box<Expr>),
    /// `scale K` or `scale (kx, ky, kz)`
    Scale(Box<Expr>),
    /// `lights off`
    LightsOff,
}

impl Modifier {
    /// The keyword that introduces it.
    #[must_use]
    pub fn keyword(&self) -> &'static str {
        match self {
            Modifier::At(_) => "at",
            Modifier::Colour(_) => "color",
            Modifier::Rotate(_) => "rotate",
            Modifier::Scale(_) => "scale",
            Modifier::LightsOff => "lights off",
        }
    }
}

/// An argument of a call.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Arg {
    /// The name, for a named argument.
    pub name: Option<Ident>,
    /// The value.
    pub value: Expr,
    /// The whole argument.
    pub span: Span,
}

/// An expression.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Expr {
    /// What kind of expression.
    pub kind: ExprKind,
    /// Where.
    pub span: Span,
}

/// The kinds of expression.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ExprKind {
    /// A number, with its unit as written (`3`, `3 m/s`).
    Quantity {
        /// The number.
        value: f64,
        /// The number as written (for `fmt`).
        text: String,
        /// The unit as written, with its span.
        unit: Option<(String, Span)>,
    },
    /// `inf`
    Inf,
    /// `true` or `false`
    Bool(bool),
    /// `"..."`
    Str(String),
    /// `#rrggbb` as written.
    Colour(String),
    /// A name or `a::b` path.
    Path(Vec<Ident>),
    /// `@name`: a built-in.
    Intrinsic(Ident),
    /// `f(args)`
    Call {
        /// What is called.
        callee: Box<Expr>,
        /// The arguments.
        args: Vec<Arg>,
    },
    /// `(a, b, c)`
    Tuple(Vec<Expr>),
    /// `(a)`
    Paren(Box<Expr>),
    /// `[a, b]`
    List(Vec<Expr>),
    /// `a op b`
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `op a`
    Unary(UnOp, Box<Expr>),
    /// `a.x`
    Field(Box<Expr>, Ident),
    /// `a at p`, `a color c`, ...
    Modified(Box<Expr>, Modifier, Span),
    /// `if c { a } else { b }`
    If {
        /// The condition.
        cond: Box<Expr>,
        /// Taken when true.
        then: Body,
        /// Taken when false (an `if` is a body of one expression).
        otherwise: Body,
    },
    /// `for i in range { body }`: a list.
    For {
        /// The loop variable.
        var: Ident,
        /// What it ranges over.
        iter: Box<Expr>,
        /// The value per element.
        body: Body,
    },
    /// Stands in for an expression that failed to parse (already reported).
    Error,
}
