//! The evaluator: expressions to values, with units checked on every
//! operation, calls of shapes defined in the language, and bounded work
//! (call depth and a step budget) so that no input can hang the compiler.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use super::error::LowerError;
use super::files::ShapeFiles;
use super::intrinsics::Intrinsic;
use super::program::{Global, Program};
use super::suggest::did_you_mean;
use super::types::{TYPE_NAMES, Ty, check, fmt_num, unit_error};
use super::value::{Builtin, DefId, LayoutVal, Origin, ShapeVal, Value};
use crate::ir::{Rgb, Shape};
use crate::source::Span;
use crate::stdlib;
use crate::syntax::ast::{self, BinOp, Expr, ExprKind, Modifier, UnOp};
use crate::units::{Dim, UnitError, parse_unit};

mod builtins;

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

    #[allow(clippy::too_many_lines)]
    fn binary(&mut self, op: BinOp, a: Value, b: Value, sa: Span, sb: Span, span: Span) -> Value {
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

    fn unary(&mut self, op: UnOp, v: Value, span: Span) -> Value {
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

    fn field(&mut self, v: Value, f: &ast::Ident) -> Value {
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

    fn modify(&mut self, v: Value, m: &Modifier, target: Span, mspan: Span) -> Value {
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
                        constraint: super::props::limit_text(&crate::limits::ANGLE, Dim::ANGLE),
                        value: super::types::fmt_quantity(bad, Dim::ANGLE),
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

    /// Calls a function value with arguments.
    pub fn call(&mut self, f: Value, callee: &Expr, args: &[ast::Arg], span: Span) -> Value {
        match f {
            Value::Error => {
                // The callee is unknown or failed; its arguments may hold
                // mistakes of their own.
                for a in args {
                    let _ = self.eval(&a.value);
                }
                Value::Error
            }
            Value::ShapeDef(id) => self.call_shape(id, args, span),
            Value::Builtin(b) => self.call_builtin(b, args, span),
            Value::Intrinsic(i) => self.call_intrinsic(i, args, span),
            Value::Shape(s) if has_instance(&s) => self.recall(s, args, span),
            other => {
                let name = match &callee.kind {
                    ExprKind::Path(p) => segs_name(p),
                    _ => "this".into(),
                };
                let help = match other {
                    Value::Shape(_) => Some(format!("`{name}` is already a shape: use it without parentheses")),
                    Value::Vehicle(_) => Some("vehicles are used in `fleet N × vehicle`".into()),
                    _ => None,
                };
                self.err(LowerError::NotCallable { name, what: other.describe(), span: callee.span, help })
            }
        }
    }

    /// Binds arguments to named parameters: positional first, then named.
    /// Returns one slot per parameter (`None`: not given).
    fn bind_args(
        &mut self,
        callee: &str,
        params: &[&str],
        args: &[ast::Arg],
        span: Span,
    ) -> Option<Vec<Option<(Value, Span)>>> {
        let mut slots: Vec<Option<(Value, Span)>> = vec![None; params.len()];
        let mut ok = true;
        let mut positional = 0;
        for a in args {
            let v = self.eval(&a.value);
            match &a.name {
                None => {
                    if positional >= params.len() {
                        self.errors.push(LowerError::TooManyArguments {
                            callee: callee.to_string(),
                            max: params.len(),
                            given: args.iter().filter(|a| a.name.is_none()).count(),
                            span: a.span,
                            help: Some(signature(callee, params)),
                        });
                        return None;
                    }
                    slots[positional] = Some((v, a.value.span));
                    positional += 1;
                }
                Some(n) => match params.iter().position(|p| *p == n.name) {
                    Some(i) if slots[i].is_some() => {
                        self.errors.push(LowerError::DuplicateArgument { name: n.name.clone(), span: n.span });
                        ok = false;
                    }
                    Some(i) => slots[i] = Some((v, a.value.span)),
                    None => {
                        let help = did_you_mean(&n.name, params.iter().copied())
                            .map(|s| format!("did you mean `{s}`? {}", signature(callee, params)))
                            .or_else(|| Some(signature(callee, params)));
                        self.errors.push(LowerError::UnknownArgument {
                            callee: callee.to_string(),
                            name: n.name.clone(),
                            span: n.span,
                            help,
                        });
                        ok = false;
                    }
                },
            }
        }
        let _ = span;
        ok.then_some(slots)
    }

    fn call_shape(&mut self, id: DefId, args: &[ast::Arg], span: Span) -> Value {
        let ast::Item::Shape(def) = &self.prog.modules[id.module].ast.items[id.item] else {
            return Value::Error;
        };
        let names: Vec<&str> = def.params.iter().map(|p| p.name.name.as_str()).collect();
        let Some(slots) = self.bind_args(&def.name.name, &names, args, span) else {
            return Value::Error;
        };
        let mut given = Vec::with_capacity(slots.len());
        for (p, slot) in def.params.iter().zip(slots) {
            given.push(slot.map(|(v, s)| (v, s, p)));
        }
        // Check types in the caller's terms, then evaluate defaults and the
        // body in the definition's module.
        let saved = std::mem::take(&mut self.locals);
        let saved_module = std::mem::replace(&mut self.module, id.module);
        let before = self.errors.len();
        let result = self.apply_shape(id, def, given, span);
        self.module = saved_module;
        self.locals = saved;
        self.show_at_call(id, saved_module, before, span);
        result
    }

    /// A problem found inside the standard library (a radius that is not
    /// positive, reaching `@sphere` through `sphere`) is shown at the call
    /// in the user's file, `span`: that is where it can be changed.
    fn show_at_call(&mut self, id: DefId, caller: usize, before: usize, span: Span) {
        if self.is_stdlib(id.module) && !self.is_stdlib(caller) {
            let std_file = self.prog.modules[id.module].file;
            for e in &mut self.errors[before..] {
                let at = e.span_mut();
                if self.prog.sources.file_of(at.start) == Some(std_file) {
                    *at = span;
                }
            }
        }
    }

    fn is_stdlib(&self, module: usize) -> bool {
        let m = &self.prog.modules[module];
        m.dir.is_none() && stdlib::source(&m.name).is_some()
    }

    fn apply_shape(
        &mut self,
        id: DefId,
        def: &'p ast::ShapeDef,
        given: Vec<Option<(Value, Span, &'p ast::Param)>>,
        span: Span,
    ) -> Value {
        if self.depth >= MAX_CALL_DEPTH {
            return self.err(LowerError::TooDeep { limit: MAX_CALL_DEPTH, span });
        }
        let mut values = Vec::with_capacity(def.params.len());
        let mut ok = true;
        for (p, g) in def.params.iter().zip(given) {
            let ty = match &p.ty {
                None => Ty::Any,
                Some(t) => match Ty::from_name(&t.name) {
                    Some(ty) => ty,
                    None => {
                        let help = did_you_mean(&t.name, TYPE_NAMES.iter().copied())
                            .map(|s| format!("did you mean `{s}`?"))
                            .or_else(|| Some(format!("the types are {}", TYPE_NAMES.join(", "))));
                        self.errors.push(LowerError::UnknownType { name: t.name.clone(), span: t.span, help });
                        ok = false;
                        Ty::Any
                    }
                },
            };
            let (v, vspan) = match g {
                Some((v, s, _)) => (v, s),
                None => match &p.default {
                    Some(d) => (self.eval(d), d.span),
                    None => {
                        let help = Some(format!("give it: `{}({}: {})`", def.name.name, p.name.name, ty.example()));
                        self.errors.push(LowerError::MissingArgument {
                            callee: def.name.name.clone(),
                            name: p.name.name.clone(),
                            span,
                            help,
                        });
                        ok = false;
                        (Value::Error, span)
                    }
                },
            };
            let v = match check(v, &ty, vspan) {
                Ok(v) => v,
                Err(e) => {
                    self.errors.push(e);
                    ok = false;
                    Value::Error
                }
            };
            self.bind(&p.name.name, v.clone(), p.name.span, false);
            values.push(v);
        }
        if !ok || values.iter().any(|v| matches!(v, Value::Error)) {
            return Value::Error;
        }
        self.depth += 1;
        let out = self.body(&def.body);
        self.depth -= 1;
        match out {
            Value::Shape(s) => Value::Shape(ShapeVal::Instance {
                def: id,
                name: def.name.name.clone(),
                args: values,
                body: Box::new(s),
            }),
            Value::List(items) if items.iter().all(|v| matches!(v, Value::Shape(_))) => {
                let parts = items.into_iter().filter_map(|v| if let Value::Shape(s) = v { Some(s) } else { None });
                Value::Shape(ShapeVal::Instance {
                    def: id,
                    name: def.name.name.clone(),
                    args: values,
                    body: Box::new(ShapeVal::Union(parts.collect())),
                })
            }
            Value::Error => Value::Error,
            other => self.err(LowerError::TypeMismatch {
                expected: format!("a shape from `{}`", def.name.name),
                found: other.describe(),
                span: def.body.value.span,
                help: Some("a shape definition ends in a shape, for example `union(a, b)`".into()),
            }),
        }
    }

    /// Calls a configured shape again with some parameters changed
    /// (`walker(stride: 20 deg)` where `walker = human(height: 10 m) color
    /// #fff`): the other arguments and the modifiers around the call stay.
    fn recall(&mut self, s: ShapeVal, args: &[ast::Arg], span: Span) -> Value {
        let wrap = |v: Value, f: &dyn Fn(Box<ShapeVal>) -> ShapeVal| match v {
            Value::Shape(inner) => Value::Shape(f(Box::new(inner))),
            other => other,
        };
        match s {
            ShapeVal::Instance { def, args: old, .. } => {
                let ast::Item::Shape(d) = &self.prog.modules[def.module].ast.items[def.item] else {
                    return Value::Error;
                };
                let names: Vec<&str> = d.params.iter().map(|p| p.name.name.as_str()).collect();
                let Some(slots) = self.bind_args(&d.name.name, &names, args, span) else { return Value::Error };
                let new: Vec<(Value, Span)> = old.into_iter().zip(slots).map(|(o, n)| n.unwrap_or((o, span))).collect();
                self.reapply_spanned(def, new, span)
            }
            ShapeVal::Translate(o, inner) => wrap(self.recall(*inner, args, span), &|b| ShapeVal::Translate(o, b)),
            ShapeVal::Rotate(a, inner) => wrap(self.recall(*inner, args, span), &|b| ShapeVal::Rotate(a, b)),
            ShapeVal::Scale(k, inner) => wrap(self.recall(*inner, args, span), &|b| ShapeVal::Scale(k, b)),
            ShapeVal::Colour(c, inner) => wrap(self.recall(*inner, args, span), &|b| ShapeVal::Colour(c, b)),
            ShapeVal::Dark(inner) => wrap(self.recall(*inner, args, span), &ShapeVal::Dark),
            ShapeVal::Prim(_) | ShapeVal::Union(_) => Value::Error,
        }
    }

    /// Re-evaluates a shape definition with given argument values (used to
    /// interpolate a keyframe by its parameters).
    pub fn reapply(&mut self, id: DefId, args: Vec<Value>, span: Span) -> Value {
        self.reapply_spanned(id, args.into_iter().map(|v| (v, span)).collect(), span)
    }

    fn reapply_spanned(&mut self, id: DefId, args: Vec<(Value, Span)>, span: Span) -> Value {
        let ast::Item::Shape(def) = &self.prog.modules[id.module].ast.items[id.item] else {
            return Value::Error;
        };
        let given = def.params.iter().zip(args).map(|(p, (v, s))| Some((v, s, p))).collect();
        let saved = std::mem::take(&mut self.locals);
        let saved_module = std::mem::replace(&mut self.module, id.module);
        let before = self.errors.len();
        let out = self.apply_shape(id, def, given, span);
        self.module = saved_module;
        self.locals = saved;
        self.show_at_call(id, saved_module, before, span);
        out
    }

    fn call_intrinsic(&mut self, i: Intrinsic, args: &[ast::Arg], span: Span) -> Value {
        let params = i.params();
        let names: Vec<&str> = params.iter().map(|p| p.0).collect();
        let name = i.name();
        let Some(slots) = self.bind_args(&name, &names, args, span) else {
            return Value::Error;
        };
        let mut nums = Vec::new();
        let mut strs = Vec::new();
        let mut points = Vec::new();
        let mut flag = true;
        // Where each number of `nums` is written (for checks across them).
        let mut num_spans = Vec::new();
        for ((pname, ty, positive), slot) in params.iter().zip(slots) {
            let Some((v, vs)) = slot else {
                if *ty == Ty::Bool {
                    continue;
                }
                return self.err(LowerError::MissingArgument {
                    callee: name.clone(),
                    name: (*pname).to_string(),
                    span,
                    help: Some(format!("give it: `{name}({pname}: {})`", ty.example())),
                });
            };
            match check(v, ty, vs) {
                Ok(Value::Num(x, d)) => {
                    if *positive && x <= 0.0 {
                        return self.err(LowerError::OutOfRange {
                            what: format!("`{pname}`"),
                            constraint: "greater than 0".into(),
                            value: super::types::fmt_quantity(x, Dim::LENGTH),
                            span: vs,
                            help: Some(format!("a shape's {pname} is a positive length")),
                        });
                    }
                    if d == Dim::LENGTH && x.abs() > crate::limits::MAX_DISTANCE_M {
                        return self.err(LowerError::OutOfRange {
                            what: format!("`{pname}`"),
                            constraint: format!("at most {} m", fmt_num(crate::limits::MAX_DISTANCE_M)),
                            value: super::types::fmt_quantity(x, Dim::LENGTH),
                            span: vs,
                            help: Some("a shape is drawn within 100 km of the origin: make it smaller".into()),
                        });
                    }
                    nums.push(x);
                    num_spans.push(vs);
                }
                Ok(Value::Vector(c, d)) => {
                    if d == Dim::LENGTH && !within_reach(&c) {
                        return self.err(far_away(&format!("`{pname}`"), &c, vs));
                    }
                    if *positive && c.iter().any(|x| *x <= 0.0) {
                        return self.err(LowerError::OutOfRange {
                            what: format!("every part of `{pname}`"),
                            constraint: "greater than 0".into(),
                            value: format!("({})", c.iter().map(|x| fmt_num(*x)).collect::<Vec<_>>().join(", ")),
                            span: vs,
                            help: None,
                        });
                    }
                    num_spans.extend(std::iter::repeat_n(vs, c.len()));
                    nums.extend(c);
                }
                Ok(Value::Str(s, Origin(at))) => strs.push((s, vs, at)),
                Ok(Value::Bool(b)) => flag = b,
                Ok(Value::List(items)) => {
                    for it in items {
                        if let Value::Vector(c, _) = it {
                            points.push([c[0], c[1]]);
                        }
                    }
                    if points.len() < 3 {
                        return self.err(LowerError::OutOfRange {
                            what: "a polygon".into(),
                            constraint: "at least 3 corners".into(),
                            value: format!("{} corners", points.len()),
                            span: vs,
                            help: None,
                        });
                    }
                }
                Ok(_) => return Value::Error,
                Err(e) => return self.err(e),
            }
        }
        if i == Intrinsic::Shell
            && let (Some(&outer), Some(&inner), Some(&at)) = (nums.first(), nums.get(1), num_spans.get(1))
        {
            let bad = if inner < 0.0 {
                Some(("at least 0".to_string(), "the hollow's radius is 0 (a ball) or more"))
            } else if inner >= outer {
                Some((
                    format!("less than `outer` ({})", super::types::fmt_quantity(outer, Dim::LENGTH)),
                    "a shell is solid between `inner` and `outer`: make `inner` the smaller radius",
                ))
            } else {
                None
            };
            if let Some((constraint, help)) = bad {
                return self.err(LowerError::OutOfRange {
                    what: "`inner`".into(),
                    constraint,
                    value: super::types::fmt_quantity(inner, Dim::LENGTH),
                    span: at,
                    help: Some(help.into()),
                });
            }
        }
        let dir = self.prog.modules[self.module].dir.clone();
        let shape = match i {
            Intrinsic::Polygon => Shape::Polygon { points },
            Intrinsic::Text => {
                // Reported at the string where it is written, not at the
                // intrinsic call inside std::shapes.
                let Some((text, _, written)) = strs.into_iter().next() else {
                    return Value::Error;
                };
                if let Err(e) = self.files.check_text(&text, written) {
                    return self.err(e);
                }
                Shape::Text { text, size: nums.first().copied().unwrap_or(1.0) }
            }
            Intrinsic::Svg | Intrinsic::Mesh => {
                let Some((file, _, written)) = strs.into_iter().next() else {
                    return Value::Error;
                };
                // Relative to the file the name is written in, and reported
                // there: `mesh("gem.obj")` in a show means the show's folder,
                // even though std::shapes makes the intrinsic call.
                let dir = self.prog.module_of_span(written).and_then(|m| self.prog.modules[m].dir.clone()).or(dir);
                let fs = written;
                let path = resolve(dir.as_ref(), &file);
                let size = nums.first().copied().unwrap_or(1.0);
                let res = if i == Intrinsic::Svg {
                    self.files.check_svg(&path, &file, fs).map(|sha256| Shape::Svg {
                        path: path.to_string_lossy().into_owned(),
                        sha256,
                        height: size,
                    })
                } else {
                    self.files.check_mesh(&path, &file, fs).map(|(format, sha256)| Shape::Mesh {
                        path: path.to_string_lossy().into_owned(),
                        format,
                        sha256,
                        size: Some(size),
                        centre: flag,
                    })
                };
                match res {
                    Ok(s) => s,
                    Err(e) => return self.err(e),
                }
            }
            _ => match i.build(&nums) {
                Some(s) => s,
                None => return Value::Error,
            },
        };
        Value::Shape(ShapeVal::Prim(shape))
    }

    fn grid(&mut self, args: &[ast::Arg], span: Span) -> Value {
        let names = ["spacing", "rows", "cols"];
        let Some(slots) = self.bind_args("grid", &names, args, span) else {
            return Value::Error;
        };
        let mut it = slots.into_iter();
        let spacing = match it.next().flatten() {
            None => {
                return self.err(LowerError::MissingArgument {
                    callee: "grid".into(),
                    name: "spacing".into(),
                    span,
                    help: Some("give it: `grid(spacing: 2 m)`".into()),
                });
            }
            Some((Value::Num(x, Dim::LENGTH), _)) => [x, x],
            Some((Value::Vector(c, Dim::LENGTH), _)) if c.len() == 2 => [c[0], c[1]],
            Some((v, s)) => {
                let e = match v {
                    Value::Num(_, d) | Value::Vector(_, d) if d != Dim::LENGTH => unit_error(Dim::LENGTH, d, s),
                    Value::Error => return Value::Error,
                    other => LowerError::TypeMismatch {
                        expected: "a length or (x, y) lengths".into(),
                        found: other.describe(),
                        span: s,
                        help: Some("`grid(spacing: 2 m)` or `grid(spacing: (2 m, 3 m))`".into()),
                    },
                };
                return self.err(e);
            }
        };
        let spacing_span =
            args.iter().find(|a| a.name.as_ref().is_some_and(|n| n.name == "spacing")).map_or(span, |a| a.span);
        if let Some(far) = spacing.iter().find(|x| **x > crate::limits::SPACING.max) {
            return self.err(LowerError::OutOfRange {
                what: "a grid's spacing".into(),
                constraint: crate::limits::SPACING.range_text(),
                value: format!("{} m", fmt_num(*far)),
                span: spacing_span,
                help: Some("pads are metres apart: a spacing of 1 to 10 m suits most fleets".into()),
            });
        }
        if spacing.iter().any(|x| *x <= 0.0) {
            return self.err(LowerError::OutOfRange {
                what: "a grid's spacing".into(),
                constraint: "greater than 0".into(),
                value: format!("{} m", fmt_num(spacing[0].min(spacing[1]))),
                span: spacing_span,
                help: Some("vehicles on the ground need room: a spacing of at least twice their radius".into()),
            });
        }
        let mut dims = [None, None];
        for (slot, d) in it.zip(dims.iter_mut()) {
            if let Some((v, s)) = slot {
                match check(v, &Ty::Count, s) {
                    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                    Ok(Value::Num(x, _)) if (1.0..=1e6).contains(&x) => *d = Some(x as usize),
                    Ok(Value::Num(x, _)) => {
                        return self.err(LowerError::OutOfRange {
                            what: "a grid's rows and columns".into(),
                            constraint: "from 1 to 1000000".into(),
                            value: fmt_num(x),
                            span: s,
                            help: None,
                        });
                    }
                    Ok(_) => return Value::Error,
                    Err(e) => return self.err(e),
                }
            }
        }
        Value::Layout(LayoutVal::Grid { rows: dims[0], cols: dims[1], spacing, origin: [0.0; 3], span })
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

/// The angles of a rotation value (one about Z, or three).
fn angles_of(v: &Value) -> Vec<f64> {
    match v {
        Value::Num(x, _) => vec![*x],
        Value::Vector(c, _) => c.clone(),
        _ => vec![],
    }
}

/// Whether a shape is a call of a definition under modifiers only.
fn has_instance(s: &ShapeVal) -> bool {
    match s {
        ShapeVal::Instance { .. } => true,
        ShapeVal::Translate(_, i)
        | ShapeVal::Rotate(_, i)
        | ShapeVal::Scale(_, i)
        | ShapeVal::Colour(_, i)
        | ShapeVal::Dark(i) => has_instance(i),
        ShapeVal::Prim(_) | ShapeVal::Union(_) => false,
    }
}

/// Resolves a file path relative to a module's folder.
fn resolve(dir: Option<&PathBuf>, file: &str) -> PathBuf {
    match dir {
        Some(d) => d.join(file),
        None => PathBuf::from(file),
    }
}

fn segs_name(segs: &[ast::Ident]) -> String {
    segs.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join("::")
}

fn signature(callee: &str, params: &[&str]) -> String {
    format!("`{callee}` takes: {}", if params.is_empty() { "nothing".to_string() } else { params.join(", ") })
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
