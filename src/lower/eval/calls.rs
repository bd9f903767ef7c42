//! The evaluator's calls: function values applied to arguments, shapes
//! defined in the language (bound, applied and re-applied), the intrinsics
//! and the `grid` layout.

use crate::ir::Shape;
use crate::lower::error::LowerError;
use crate::lower::intrinsics::Intrinsic;
use crate::lower::suggest::did_you_mean;
use crate::lower::types::{TYPE_NAMES, Ty, check, fmt_num, unit_error};
use crate::lower::value::{DefId, LayoutVal, Origin, ShapeVal, Value};
use crate::source::Span;
use crate::stdlib;
use crate::syntax::ast::{self, Expr, ExprKind};
use crate::units::Dim;
use std::path::PathBuf;

use super::{Eval, MAX_CALL_DEPTH, far_away, segs_name, within_reach};

impl<'p> Eval<'p> {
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
                            value: crate::lower::types::fmt_quantity(x, Dim::LENGTH),
                            span: vs,
                            help: Some(format!("a shape's {pname} is a positive length")),
                        });
                    }
                    if d == Dim::LENGTH && x.abs() > crate::limits::MAX_DISTANCE_M {
                        return self.err(LowerError::OutOfRange {
                            what: format!("`{pname}`"),
                            constraint: format!("at most {} m", fmt_num(crate::limits::MAX_DISTANCE_M)),
                            value: crate::lower::types::fmt_quantity(x, Dim::LENGTH),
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
                    format!("less than `outer` ({})", crate::lower::types::fmt_quantity(outer, Dim::LENGTH)),
                    "a shell is solid between `inner` and `outer`: make `inner` the smaller radius",
                ))
            } else {
                None
            };
            if let Some((constraint, help)) = bad {
                return self.err(LowerError::OutOfRange {
                    what: "`inner`".into(),
                    constraint,
                    value: crate::lower::types::fmt_quantity(inner, Dim::LENGTH),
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

    pub(super) fn grid(&mut self, args: &[ast::Arg], span: Span) -> Value {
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

fn signature(callee: &str, params: &[&str]) -> String {
    format!("`{callee}` takes: {}", if params.is_empty() { "nothing".to_string() } else { params.join(", ") })
}
