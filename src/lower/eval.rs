//! The evaluator: expressions to values, with units checked on every
//! operation, calls of shapes defined in the language, and bounded work
//! (call depth and a step budget) so that no input can hang the compiler.
//!
//! This file holds the evaluator's state, scopes and expressions; `ops` the
//! operators and modifiers, `calls` the calls of functions, shapes and
//! intrinsics, `builtins` the built-in functions.

use std::collections::{BTreeMap, BTreeSet};

use super::error::LowerError;
use super::files::ShapeFiles;
use super::intrinsics::Intrinsic;
use super::program::{Global, Program};
use super::suggest::did_you_mean;
use super::types::fmt_num;
use super::value::{Builtin, DefId, Origin, Value};
use crate::ir::Rgb;
use crate::source::Span;
use crate::stdlib;
use crate::syntax::ast::{self, BinOp, Expr, ExprKind};
use crate::units::{Dim, UnitError, parse_unit};

mod builtins;
mod calls;
mod ops;

/// Deepest nesting of shape calls.
pub const MAX_CALL_DEPTH: usize = 64;
/// Most evaluation steps for one compilation.
pub const MAX_STEPS: u64 = 20_000_000;
/// Most elements a `for` or a list may produce.
pub const MAX_LIST: i64 = 100_000;

/// A local binding.
struct Local {
    name: String,
    value: Value,
    span: Span,
    used: bool,
    /// Whether an unused binding is worth a warning.
    lint: bool,
}

enum ConstState {
    Busy,
    Done(Value),
}

/// Evaluates expressions of a program.
pub struct Eval<'p> {
    /// The program.
    pub prog: &'p Program,
    /// Problems found so far.
    pub errors: Vec<LowerError>,
    consts: BTreeMap<(usize, usize), ConstState>,
    locals: Vec<Local>,
    module: usize,
    depth: usize,
    steps: u64,
    out_of_steps: bool,
    /// Globals that were used (for lints).
    pub used: BTreeSet<(usize, usize)>,
    /// Mesh, SVG and text validation, cached per file.
    pub files: ShapeFiles,
}

impl<'p> Eval<'p> {
    /// An evaluator positioned in the main module.
    #[must_use]
    pub fn new(prog: &'p Program) -> Self {
        Self {
            prog,
            errors: vec![],
            consts: BTreeMap::new(),
            locals: vec![],
            module: prog.main,
            depth: 0,
            steps: 0,
            out_of_steps: false,
            used: BTreeSet::new(),
            files: ShapeFiles::default(),
        }
    }

    /// [`Eval::new`], reading mesh, drawing and audio files through `kept`
    /// (files unchanged since an earlier compilation are not read again).
    #[must_use]
    pub fn keeping(prog: &'p Program, kept: std::sync::Arc<super::files::FileCache>) -> Self {
        Self { files: ShapeFiles::keeping(kept), ..Self::new(prog) }
    }

    /// Runs `f` with module `m` as the scope and no locals (how a global
    /// item is evaluated wherever it is used).
    pub fn in_module<R>(&mut self, m: usize, f: impl FnOnce(&mut Self) -> R) -> R {
        let saved = std::mem::take(&mut self.locals);
        let saved_module = std::mem::replace(&mut self.module, m);
        let r = f(self);
        self.module = saved_module;
        self.locals = saved;
        r
    }

    /// Records an error; returns the error value.
    pub fn err(&mut self, e: LowerError) -> Value {
        self.errors.push(e);
        Value::Error
    }

    /// Binds a local name (a show's `let`, a loop variable, a parameter).
    pub fn bind(&mut self, name: &str, value: Value, span: Span, lint: bool) {
        self.locals.push(Local { name: name.to_string(), value, span, used: false, lint });
    }

    /// Where the local scope stands, to `unbind_to` later.
    #[must_use]
    pub fn mark(&self) -> usize {
        self.locals.len()
    }

    /// Drops locals bound since `mark`, warning about unused ones.
    pub fn unbind_to(&mut self, mark: usize) {
        for l in self.locals.drain(mark..) {
            if l.lint && !l.used && !l.name.starts_with('_') {
                self.errors.push(LowerError::Unused { name: l.name, span: l.span });
            }
        }
    }

    /// Whether a local was used (marks nothing).
    #[must_use]
    pub fn local_value(&self, name: &str) -> Option<&Value> {
        self.locals.iter().rev().find(|l| l.name == name).map(|l| &l.value)
    }

    fn step(&mut self, span: Span) -> bool {
        self.steps += 1;
        if self.steps > MAX_STEPS {
            if !self.out_of_steps {
                self.out_of_steps = true;
                self.errors.push(LowerError::Budget { limit: MAX_STEPS, span });
            }
            return false;
        }
        true
    }

    /// Evaluates an expression.
    pub fn eval(&mut self, e: &Expr) -> Value {
        if !self.step(e.span) {
            return Value::Error;
        }
        match &e.kind {
            ExprKind::Error => Value::Error,
            ExprKind::Quantity { value, unit, .. } => self.quantity(*value, unit.as_ref(), e.span),
            ExprKind::Inf => Value::Inf,
            ExprKind::Bool(b) => Value::Bool(*b),
            ExprKind::Str(s) => Value::Str(s.clone(), Origin(e.span)),
            ExprKind::Colour(text) => match parse_colour(text) {
                Some(c) => Value::Colour(c),
                None => self.err(LowerError::BadColour { text: text.clone(), span: e.span }),
            },
            ExprKind::Path(segs) => self.path(segs, e.span),
            ExprKind::Intrinsic(id) => match Intrinsic::lookup(&id.name) {
                Some(i) => Value::Intrinsic(i),
                None => {
                    let names: Vec<&str> = Intrinsic::ALL.iter().map(|(n, _)| *n).collect();
                    let help = did_you_mean(&id.name, names.iter().copied())
                        .map(|s| format!("did you mean `@{s}`?"))
                        .or_else(|| Some(format!("the built-ins are @{}", names.join(", @"))));
                    self.err(LowerError::UnknownName { name: format!("@{}", id.name), span: e.span, help })
                }
            },
            ExprKind::Call { callee, args } => {
                let f = self.eval(callee);
                self.call(f, callee, args, e.span)
            }
            ExprKind::Tuple(items) => self.tuple(items, e.span),
            ExprKind::Paren(inner) => self.eval(inner),
            ExprKind::List(items) => {
                let v: Vec<Value> = items.iter().map(|x| self.eval(x)).collect();
                Value::List(v)
            }
            ExprKind::Binary(op, a, b) => {
                let va = self.eval(a);
                let vb = self.eval(b);
                self.binary(*op, va, vb, a.span, b.span, e.span)
            }
            ExprKind::Unary(op, a) => {
                let v = self.eval(a);
                self.unary(*op, v, e.span)
            }
            ExprKind::Field(a, f) => {
                let v = self.eval(a);
                self.field(v, f)
            }
            ExprKind::Modified(a, m, mspan) => {
                let v = self.eval(a);
                self.modify(v, m, a.span, *mspan)
            }
            ExprKind::If { cond, then, otherwise } => match self.eval(cond) {
                Value::Bool(true) => self.body(then),
                Value::Bool(false) => self.body(otherwise),
                Value::Error => Value::Error,
                other => self.err(LowerError::TypeMismatch {
                    expected: "a true/false condition".into(),
                    found: other.describe(),
                    span: cond.span,
                    help: Some("compare values: `if n > 3 { ... } else { ... }`".into()),
                }),
            },
            ExprKind::For { var, iter, body } => {
                let it = self.eval(iter);
                let items: Vec<Value> = match it {
                    Value::Range(a, b) => {
                        if b - a > MAX_LIST {
                            return self.err(LowerError::OutOfRange {
                                what: "a range".into(),
                                constraint: format!("at most {MAX_LIST} long"),
                                value: format!("{} long", b - a),
                                span: iter.span,
                                help: Some("a show needs tens or hundreds of parts, not more".into()),
                            });
                        }
                        #[allow(clippy::cast_precision_loss)]
                        (a..b.max(a)).map(|i| Value::Num(i as f64, Dim::NONE)).collect()
                    }
                    Value::List(v) => v,
                    Value::Error => return Value::Error,
                    other => {
                        return self.err(LowerError::TypeMismatch {
                            expected: "a range or a list".into(),
                            found: other.describe(),
                            span: iter.span,
                            help: Some("loop over a range: `for i in 0..8 { ... }`".into()),
                        });
                    }
                };
                let mut out = Vec::with_capacity(items.len());
                for item in items {
                    let m = self.mark();
                    self.bind(&var.name, item, var.span, false);
                    let v = self.body(body);
                    self.unbind_to(m);
                    if self.out_of_steps {
                        return Value::Error;
                    }
                    out.push(v);
                }
                Value::List(out)
            }
        }
    }

    /// Evaluates `{ let ...; value }`.
    pub fn body(&mut self, b: &ast::Body) -> Value {
        let m = self.mark();
        for l in &b.lets {
            let v = self.eval(&l.value);
            self.bind(&l.name.name, v, l.name.span, true);
        }
        let v = self.eval(&b.value);
        self.unbind_to(m);
        v
    }

    fn quantity(&mut self, value: f64, unit: Option<&(String, Span)>, span: Span) -> Value {
        if !value.is_finite() {
            return Value::Error;
        }
        let Some((u, uspan)) = unit else {
            return Value::Num(value, Dim::NONE);
        };
        match parse_unit(u) {
            Ok((scale, dim)) => Value::Num(value * scale, dim),
            Err(UnitError::Unknown { name, offset, suggestion }) => {
                #[allow(clippy::cast_possible_truncation)]
                let s = Span::new(uspan.start + offset as u32, uspan.start + (offset + name.len()) as u32);
                let known: Vec<&str> = crate::units::unit_names().collect();
                let help = match suggestion {
                    Some(sug) => format!("did you mean `{sug}`? Units are {}", known.join(", ")),
                    None => format!("units are {} (and combinations such as m/s, m/s²)", known.join(", ")),
                };
                let _ = span;
                self.err(LowerError::UnknownUnit { unit: name, span: s, help: Some(help) })
            }
            Err(UnitError::BadPower { term }) => self.err(LowerError::UnknownUnit {
                unit: term,
                span: *uspan,
                help: Some("a unit's power is a small whole number: m², s^-1, m^3".into()),
            }),
        }
    }

    fn path(&mut self, segs: &[ast::Ident], span: Span) -> Value {
        match segs {
            [one] => self.lookup(&one.name, one.span),
            [first, .., last] if first.name == "std" => {
                let module: Vec<&str> = segs[..segs.len() - 1].iter().map(|s| s.name.as_str()).collect();
                let module = module.join("::");
                let found = self.prog.modules.iter().position(|m| m.name == module);
                match found.and_then(|m| self.prog.modules[m].own.get(&last.name).map(|&i| (m, i))) {
                    Some((m, i)) => self.global(Global { module: m, item: i, span }, span),
                    None => {
                        let help = if stdlib::source(&module).is_some() {
                            Some(format!("import it first: `import {module}::{}`", last.name))
                        } else {
                            Some(format!("the standard library has {}", stdlib::module_names().join(", ")))
                        };
                        self.err(LowerError::UnknownName { name: segs_name(segs), span, help })
                    }
                }
            }
            _ => self.err(LowerError::UnknownName {
                name: segs_name(segs),
                span,
                help: Some("import the name and use it alone: `import std::shapes::sphere`, then `sphere(...)`".into()),
            }),
        }
    }

    /// Looks a name up: locals, then the module's scope, then built-ins.
    pub fn lookup(&mut self, name: &str, span: Span) -> Value {
        if let Some(l) = self.locals.iter_mut().rev().find(|l| l.name == name) {
            l.used = true;
            return l.value.clone();
        }
        if let Some(&g) = self.prog.modules[self.module].scope.get(name) {
            return self.global(g, span);
        }
        if let Some(b) = Builtin::lookup(name) {
            return Value::Builtin(b);
        }
        let help = self.unknown_help(name);
        self.err(LowerError::UnknownName { name: name.to_string(), span, help })
    }

    fn unknown_help(&self, name: &str) -> Option<String> {
        let mut candidates: Vec<&str> = self.locals.iter().map(|l| l.name.as_str()).collect();
        candidates.extend(self.prog.modules[self.module].scope.keys().map(String::as_str));
        candidates.extend(Builtin::ALL.iter().map(|(n, _)| *n));
        if let Some(s) = did_you_mean(name, candidates.iter().copied()) {
            return Some(format!("did you mean `{s}`?"));
        }
        if let Some(module) = stdlib::exporter(name) {
            return Some(format!("`{name}` is in the standard library: add `import {module}::{name}`"));
        }
        let std_names = stdlib::all_exports();
        if let Some((module, s)) = std_names.iter().find(|(_, n)| did_you_mean(name, [*n]).is_some()) {
            return Some(format!("did you mean `{s}`? It is in `{module}`: add `import {module}::{s}`"));
        }
        None
    }

    /// The value of a global item.
    pub fn global(&mut self, g: Global, span: Span) -> Value {
        self.used.insert((g.module, g.item));
        let id = DefId { module: g.module, item: g.item };
        match &self.prog.modules[g.module].ast.items[g.item] {
            ast::Item::Vehicle(_) => Value::Vehicle(id),
            ast::Item::Shape(_) => Value::ShapeDef(id),
            ast::Item::Let(l) => {
                match self.consts.get(&(g.module, g.item)) {
                    Some(ConstState::Done(v)) => return v.clone(),
                    Some(ConstState::Busy) => {
                        return self.err(LowerError::DefinitionCycle { name: l.name.name.clone(), span });
                    }
                    None => {}
                }
                self.consts.insert((g.module, g.item), ConstState::Busy);
                let saved = std::mem::take(&mut self.locals);
                let saved_module = std::mem::replace(&mut self.module, g.module);
                let v = self.eval(&l.value);
                self.module = saved_module;
                self.locals = saved;
                self.consts.insert((g.module, g.item), ConstState::Done(v.clone()));
                v
            }
            _ => Value::Error,
        }
    }

    fn tuple(&mut self, items: &[Expr], span: Span) -> Value {
        let vals: Vec<Value> = items.iter().map(|x| self.eval(x)).collect();
        if vals.iter().any(|v| matches!(v, Value::Error)) {
            return Value::Error;
        }
        if !(2..=3).contains(&vals.len()) {
            return self.err(LowerError::TypeMismatch {
                expected: "a vector of 2 or 3 numbers".into(),
                found: format!("{} values in parentheses", vals.len()),
                span,
                help: Some("write a position as (x, y, z) and a flat point as (x, y)".into()),
            });
        }
        let mut dim = None;
        let mut comps = Vec::with_capacity(vals.len());
        for (v, e) in vals.iter().zip(items) {
            match v {
                Value::Num(x, d) => {
                    match dim {
                        None => dim = Some(*d),
                        Some(d0) if d0 == Dim::NONE && *d != Dim::NONE => {
                            // `(0, 0 m, 10 m)`: the plain first part is the
                            // one missing its unit.
                            let first = items.first().map_or(span, |f| f.span);
                            let help = Some(format!(
                                "every part of a vector has the same unit, and the next is {}: give this one a unit too (like `{}`)",
                                d.describe(),
                                d.example()
                            ));
                            return self.err(LowerError::MissingUnit { expected: d.describe(), span: first, help });
                        }
                        Some(d0) if d0 != *d => {
                            let help = Some(format!(
                                "every part of a vector has the same unit; the first is {}",
                                d0.describe()
                            ));
                            let err = if *d == Dim::NONE {
                                LowerError::MissingUnit { expected: d0.describe(), span: e.span, help }
                            } else {
                                LowerError::UnitMismatch {
                                    expected: d0.describe(),
                                    found: d.describe(),
                                    span: e.span,
                                    help,
                                }
                            };
                            return self.err(err);
                        }
                        Some(_) => {}
                    }
                    comps.push(*x);
                }
                other => {
                    return self.err(LowerError::TypeMismatch {
                        expected: "a number".into(),
                        found: other.describe(),
                        span: e.span,
                        help: Some("a vector holds numbers: (0 m, 0 m, 10 m)".into()),
                    });
                }
            }
        }
        Value::Vector(comps, dim.unwrap_or(Dim::NONE))
    }
}

/// Whether a position is within the domain's reach of the origin.
fn within_reach(c: &[f64]) -> bool {
    crate::math::hypot_len(c) <= crate::limits::MAX_DISTANCE_M
}

/// The error for a position (or a vector of lengths) beyond the domain.
fn far_away(what: &str, c: &[f64], span: Span) -> LowerError {
    LowerError::OutOfRange {
        what: what.into(),
        constraint: format!("within {} m (100 km) of the origin", fmt_num(crate::limits::MAX_DISTANCE_M)),
        value: format!(
            "({}), {} m away",
            c.iter().map(|x| format!("{} m", fmt_num(*x))).collect::<Vec<_>>().join(", "),
            fmt_num(crate::math::hypot_len(c))
        ),
        span,
        help: Some("a show is flown within 100 km of its origin: check the units and the exponent".into()),
    }
}

fn segs_name(segs: &[ast::Ident]) -> String {
    segs.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join("::")
}

fn add_mismatch(op: BinOp, a: Dim, b: Dim, span: Span) -> LowerError {
    let help = Some(format!("`{}` needs both sides of one kind; the left is {}", op.symbol(), a.describe()));
    if b == Dim::NONE {
        LowerError::MissingUnit { expected: a.describe(), span, help }
    } else {
        LowerError::UnitMismatch { expected: a.describe(), found: b.describe(), span, help }
    }
}

/// `#rgb` or `#rrggbb` to 0-1 channels.
#[must_use]
pub fn parse_colour(text: &str) -> Option<Rgb> {
    let hex = text.strip_prefix('#')?;
    if !hex.chars().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    let chan = |s: &str| u8::from_str_radix(s, 16).ok().map(|v| f64::from(v) / 255.0);
    match hex.len() {
        6 => Some(Rgb([chan(&hex[0..2])?, chan(&hex[2..4])?, chan(&hex[4..6])?])),
        3 => {
            let d = |i: usize| chan(&hex[i..=i].repeat(2));
            Some(Rgb([d(0)?, d(1)?, d(2)?]))
        }
        _ => None,
    }
}

fn hsv(h: f64, s: f64, v: f64) -> Rgb {
    let h = h.to_degrees().rem_euclid(360.0) / 60.0;
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let m = v - c;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    Rgb([r + m, g + m, b + m])
}
