//! Reading `{ key value ... }` blocks: unknown and repeated keys are
//! reported, values are checked against their dimension and range.

use std::collections::BTreeMap;

use super::error::LowerError;
use super::eval::Eval;
use super::suggest::did_you_mean;
use super::types::{Ty, check, fmt_quantity};
use super::value::Value;
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind, PropValue};
use crate::units::Dim;

/// The properties of one block, by key, with the ones read marked.
pub struct Props<'a> {
    /// The block's name, for messages.
    pub block: String,
    /// The block's span.
    pub span: Span,
    single: BTreeMap<&'a str, &'a ast::Prop>,
    repeated: BTreeMap<&'a str, Vec<&'a ast::Prop>>,
}

/// What range a number must be in.
#[derive(Clone, Copy)]
pub enum Range {
    /// Any finite value.
    Any,
    /// Greater than 0.
    Positive,
    /// 0 or more.
    NonNegative,
    /// Within [lo, hi].
    Within(f64, f64),
    /// A row of the domain table.
    Limit(&'static crate::limits::Limit),
}

impl<'a> Props<'a> {
    /// Splits a block into its known keys; reports unknown keys and keys
    /// given twice (except those in `repeatable`).
    pub fn new(ev: &mut Eval<'_>, block: &str, props: &'a ast::PropBlock, known: &[&str], repeatable: &[&str]) -> Self {
        let mut single: BTreeMap<&str, &ast::Prop> = BTreeMap::new();
        let mut repeated: BTreeMap<&str, Vec<&ast::Prop>> = BTreeMap::new();
        for p in &props.props {
            let key = p.key.name.as_str();
            if repeatable.contains(&key) {
                repeated.entry(key).or_default().push(p);
                continue;
            }
            if !known.contains(&key) {
                let all: Vec<&str> = known.iter().chain(repeatable).copied().collect();
                let help = did_you_mean(key, all.iter().copied())
                    .map(|s| format!("did you mean `{s}`?"))
                    .or_else(|| Some(format!("`{block}` takes: {}", all.join(", "))));
                ev.errors.push(LowerError::UnknownProperty {
                    block: block.into(),
                    key: key.into(),
                    span: p.key.span,
                    help,
                });
                continue;
            }
            if let Some(first) = single.get(key) {
                ev.errors.push(LowerError::DuplicateStatement {
                    what: key.into(),
                    span: p.key.span,
                    first: first.key.span,
                });
                continue;
            }
            single.insert(key, p);
        }
        Self { block: block.into(), span: props.span, single, repeated }
    }

    /// The property, if given.
    #[must_use]
    pub fn get(&self, key: &str) -> Option<&'a ast::Prop> {
        self.single.get(key).copied()
    }

    /// Every occurrence of a repeatable property.
    #[must_use]
    pub fn all(&self, key: &str) -> Vec<&'a ast::Prop> {
        self.repeated.get(key).cloned().unwrap_or_default()
    }

    /// The expression of a property, reporting a block where a value is needed.
    pub fn expr(&self, ev: &mut Eval<'_>, key: &str) -> Option<&'a ast::Expr> {
        let p = self.get(key)?;
        expr_of(ev, p)
    }

    /// A nested block, reporting a value where a block is needed.
    pub fn block(&self, ev: &mut Eval<'_>, key: &str) -> Option<&'a ast::PropBlock> {
        let p = self.get(key)?;
        block_of(ev, p)
    }

    /// A quantity of dimension `dim` in `range`, or `default`.
    pub fn num(&self, ev: &mut Eval<'_>, key: &str, dim: Dim, range: Range, default: f64) -> f64 {
        self.num_opt(ev, key, dim, range).unwrap_or(default)
    }

    /// A quantity, if given and valid.
    pub fn num_opt(&self, ev: &mut Eval<'_>, key: &str, dim: Dim, range: Range) -> Option<f64> {
        let e = self.expr(ev, key)?;
        number(ev, e, key, dim, range)
    }

    /// A quantity that must be given.
    pub fn required(&self, ev: &mut Eval<'_>, key: &str, dim: Dim, range: Range) -> Option<f64> {
        if self.get(key).is_none() {
            ev.errors.push(LowerError::MissingProperty {
                block: self.block.clone(),
                key: key.into(),
                // The block's `{`: the whole block would be many lines.
                span: Span::new(self.span.start, self.span.start + 1),
                help: Some(format!("add `{key} {}`", dim.example())),
            });
            return None;
        }
        self.num_opt(ev, key, dim, range)
    }

    /// A whole number in `lo..=hi`, or `default`.
    pub fn count(&self, ev: &mut Eval<'_>, key: &str, lo: u64, hi: u64, default: u64) -> u64 {
        let Some(e) = self.expr(ev, key) else {
            return default;
        };
        count(ev, e, key, lo, hi).unwrap_or(default)
    }

    /// A word among `choices`, or `default`.
    pub fn word(&self, ev: &mut Eval<'_>, key: &str, what: &str, choices: &[&str], default: &'static str) -> String {
        let Some(e) = self.expr(ev, key) else {
            return default.into();
        };
        word(ev, e, what, choices).unwrap_or_else(|| default.into())
    }
}

/// The expression of a property.
pub fn expr_of<'a>(ev: &mut Eval<'_>, p: &'a ast::Prop) -> Option<&'a ast::Expr> {
    match &p.value {
        PropValue::Expr(e) => Some(e),
        PropValue::Block(b) => {
            ev.errors.push(LowerError::TypeMismatch {
                expected: format!("a value for `{}`", p.key.name),
                found: "a block".into(),
                span: b.span,
                help: Some(format!("write `{} VALUE`", p.key.name)),
            });
            None
        }
    }
}

/// The nested block of a property.
pub fn block_of<'a>(ev: &mut Eval<'_>, p: &'a ast::Prop) -> Option<&'a ast::PropBlock> {
    match &p.value {
        PropValue::Block(b) => Some(b),
        PropValue::Expr(e) => {
            ev.errors.push(LowerError::TypeMismatch {
                expected: format!("a block `{} {{ ... }}`", p.key.name),
                found: "a value".into(),
                span: e.span,
                help: None,
            });
            None
        }
    }
}

/// Evaluates `e` as a quantity of `dim` within `range`.
pub fn number(ev: &mut Eval<'_>, e: &ast::Expr, what: &str, dim: Dim, range: Range) -> Option<f64> {
    let v = ev.eval(e);
    let x = match check(v, &Ty::Num(dim), e.span) {
        Ok(Value::Num(x, _)) => x,
        Ok(_) => return None,
        Err(err) => {
            ev.errors.push(err);
            return None;
        }
    };
    let (ok, constraint) = match range {
        Range::Any => (true, String::new()),
        Range::Positive => (x > 0.0, "greater than 0".into()),
        Range::NonNegative => (x >= 0.0, "0 or more".into()),
        Range::Within(lo, hi) => {
            ((lo..=hi).contains(&x), format!("from {} to {}", fmt_quantity(lo, dim), fmt_quantity(hi, dim)))
        }
        Range::Limit(l) => (l.contains(x), limit_text(l, dim)),
    };
    if !ok {
        ev.errors.push(LowerError::OutOfRange {
            what: quote_key(what),
            constraint,
            value: fmt_quantity(x, dim),
            span: e.span,
            help: None,
        });
        return None;
    }
    Some(x)
}

/// A limit's range in words, in the show's units (degrees for angles).
pub fn limit_text(l: &crate::limits::Limit, dim: Dim) -> String {
    if l.min_inclusive {
        format!("from {} to {}", fmt_quantity(l.min, dim), fmt_quantity(l.max, dim))
    } else {
        format!("greater than {} and at most {}", fmt_quantity(l.min, dim), fmt_quantity(l.max, dim))
    }
}

/// A property's key in backquotes (`seed`); a description in words ("the
/// fleet's size") as it is.
fn quote_key(what: &str) -> String {
    if what.contains(' ') { what.to_string() } else { format!("`{what}`") }
}

/// Evaluates `e` as a whole number within `lo..=hi`.
pub fn count(ev: &mut Eval<'_>, e: &ast::Expr, what: &str, lo: u64, hi: u64) -> Option<u64> {
    let v = ev.eval(e);
    // A plain number is checked here, against this count's own range and
    // in its own words; anything else by the general check.
    let checked = match v {
        Value::Num(x, d) if d == Dim::NONE && x.fract() != 0.0 => {
            ev.errors.push(LowerError::NotInteger {
                what: quote_key(what),
                value: super::types::fmt_num(x),
                span: e.span,
            });
            return None;
        }
        Value::Num(x, d) if d == Dim::NONE => Ok(Value::Num(x, d)),
        other => check(other, &Ty::Count, e.span),
    };
    match checked {
        #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        Ok(Value::Num(x, _)) => {
            if x < lo as f64 || x > hi as f64 {
                ev.errors.push(LowerError::OutOfRange {
                    what: quote_key(what),
                    constraint: format!("from {lo} to {hi}"),
                    value: super::types::fmt_num(x),
                    span: e.span,
                    help: None,
                });
                return None;
            }
            Some(x as u64)
        }
        Ok(_) => None,
        Err(err) => {
            ev.errors.push(err);
            None
        }
    }
}

/// Reads a bare word among `choices`.
pub fn word(ev: &mut Eval<'_>, e: &ast::Expr, what: &str, choices: &[&str]) -> Option<String> {
    let name = match &e.kind {
        ExprKind::Path(p) if p.len() == 1 => p[0].name.clone(),
        ExprKind::Str(s) => s.clone(),
        _ => {
            ev.errors.push(LowerError::TypeMismatch {
                expected: format!("a {what} ({})", choices.join(", ")),
                found: "an expression".into(),
                span: e.span,
                help: None,
            });
            return None;
        }
    };
    if choices.contains(&name.as_str()) {
        return Some(name);
    }
    let help = did_you_mean(&name, choices.iter().copied())
        .map(|s| format!("did you mean `{s}`? The choices are {}", choices.join(", ")))
        .or_else(|| Some(format!("the choices are {}", choices.join(", "))));
    ev.errors.push(LowerError::UnknownChoice { word: name, what: what.into(), span: e.span, help });
    None
}
