//! Names: where each is defined and used, across the show and every module
//! it imports (the standard library's too), from the parsed trees and each
//! module's scope as lowering built them. Go to definition, references and
//! rename read it.
//!
//! Scoping follows the language: a shape's parameters and a body's `let`s
//! and `for` variable are seen inside it; a show's `let`s in the whole show
//! block; anything else is the module's (its items and its imports).

use std::collections::BTreeMap;

use lsp_server::ErrorCode;
use lsp_types::{self as lt, Location, PrepareRenameResponse, TextEdit, Uri, WorkspaceEdit};

use super::analysis::{self, Analysis};
use super::{Ctx, Failure};
use crate::lower::program::Module;
use crate::source::Span;
use crate::syntax::ast::{self, Expr, ExprKind};

/// What a name stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Sym {
    /// An item of a module: (module, item).
    Item(usize, usize),
    /// A local (a parameter, a body's or show's `let`, a `for` variable),
    /// by the span of its defining name.
    Local(Span),
}

/// What kind of thing a symbol is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A `vehicle`.
    Vehicle,
    /// A `shape` (the language's functions).
    Shape,
    /// A module-level `let`.
    Let,
    /// A show's or a body's `let`.
    LocalLet,
    /// A shape's parameter.
    Param,
    /// A `for` variable.
    ForVar,
    /// Something else (an import, a show).
    Other,
}

/// One place a name is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Occurrence {
    /// Its span (global offsets).
    pub span: Span,
    /// What it names.
    pub sym: Sym,
    /// Whether it is the definition.
    pub def: bool,
}

/// Every name written in a program, and what each stands for.
#[derive(Debug, Default)]
pub struct Index {
    /// In the order walked.
    pub occurrences: Vec<Occurrence>,
    /// Each local's kind.
    pub locals: BTreeMap<Span, Kind>,
}

impl Index {
    /// The index of the analysis' modules.
    #[must_use]
    pub fn of(a: &Analysis) -> Index {
        let mut ix = Index::default();
        let modules = &a.modules.list;
        for (m, module) in modules.iter().enumerate() {
            let mut w = Walker { modules, module: m, scopes: vec![], ix: &mut ix };
            w.file(module);
        }
        ix
    }

    /// The occurrence whose name covers `at` (global offset), the end of a
    /// name included (where a cursor after it is).
    #[must_use]
    pub fn at(&self, at: u32) -> Option<&Occurrence> {
        self.occurrences.iter().find(|o| o.span.start <= at && at <= o.span.end)
    }

    /// Where `sym` is defined.
    #[must_use]
    pub fn definition(&self, sym: Sym) -> Option<Span> {
        self.occurrences.iter().find(|o| o.sym == sym && o.def).map(|o| o.span)
    }

    /// Every place `sym` is written.
    pub fn uses(&self, sym: Sym) -> impl Iterator<Item = &Occurrence> {
        self.occurrences.iter().filter(move |o| o.sym == sym)
    }

    /// What kind of thing `sym` is.
    #[must_use]
    pub fn kind(&self, sym: Sym, modules: &[Module]) -> Kind {
        match sym {
            Sym::Local(s) => self.locals.get(&s).copied().unwrap_or(Kind::Other),
            Sym::Item(m, i) => match modules.get(m).and_then(|md| md.ast.items.get(i)) {
                Some(ast::Item::Vehicle(_)) => Kind::Vehicle,
                Some(ast::Item::Shape(_)) => Kind::Shape,
                Some(ast::Item::Let(_)) => Kind::Let,
                _ => Kind::Other,
            },
        }
    }
}

/// The name an item defines.
#[must_use]
pub fn item_name(item: &ast::Item) -> Option<&ast::Ident> {
    match item {
        ast::Item::Vehicle(v) => Some(&v.name),
        ast::Item::Shape(s) => Some(&s.name),
        ast::Item::Let(l) => Some(&l.name),
        _ => None,
    }
}

struct Walker<'a> {
    modules: &'a [Module],
    module: usize,
    scopes: Vec<Vec<(String, Span)>>,
    ix: &'a mut Index,
}

impl Walker<'_> {
    fn record(&mut self, span: Span, sym: Sym, def: bool) {
        if !span.is_empty() {
            self.ix.occurrences.push(Occurrence { span, sym, def });
        }
    }

    fn bind(&mut self, id: &ast::Ident, kind: Kind) {
        if let Some(top) = self.scopes.last_mut() {
            top.push((id.name.clone(), id.span));
        }
        self.ix.locals.insert(id.span, kind);
        self.record(id.span, Sym::Local(id.span), true);
    }

    fn lookup(&self, name: &str) -> Option<Sym> {
        for scope in self.scopes.iter().rev() {
            if let Some((_, s)) = scope.iter().rev().find(|(n, _)| n == name) {
                return Some(Sym::Local(*s));
            }
        }
        let g = self.modules.get(self.module)?.scope.get(name)?;
        Some(Sym::Item(g.module, g.item))
    }

    fn use_name(&mut self, id: &ast::Ident) {
        if let Some(sym) = self.lookup(&id.name) {
            self.record(id.span, sym, false);
        }
    }

    fn file(&mut self, module: &Module) {
        for (i, item) in module.ast.items.iter().enumerate() {
            if let Some(name) = item_name(item) {
                self.record(name.span, Sym::Item(self.module, i), true);
            }
            match item {
                ast::Item::Import(imp) => self.import(imp),
                ast::Item::Vehicle(v) => {
                    if let Some(base) = &v.base {
                        self.path(base);
                    }
                    self.props(&v.props);
                }
                ast::Item::Shape(s) => {
                    self.scopes.push(vec![]);
                    for p in &s.params {
                        if let Some(d) = &p.default {
                            self.expr(d);
                        }
                        self.bind(&p.name, Kind::Param);
                    }
                    self.body(&s.body);
                    self.scopes.pop();
                }
                ast::Item::Let(l) => self.expr(&l.value),
                ast::Item::Show(show) => self.show(show),
            }
        }
    }

    /// An import's names name the items of the module imported.
    fn import(&mut self, imp: &ast::Import) {
        let Some(scope) = self.modules.get(self.module).map(|m| &m.scope) else { return };
        let names: Vec<&ast::Ident> = match (&imp.what, &imp.from) {
            (ast::ImportWhat::List(list), _) => list.iter().map(|n| &n.name).collect(),
            (ast::ImportWhat::Single, ast::ImportFrom::Path(p)) => p.last().into_iter().collect(),
            _ => vec![],
        };
        let aliases: Vec<Option<&ast::Ident>> = match &imp.what {
            ast::ImportWhat::List(list) => list.iter().map(|n| n.alias.as_ref()).collect(),
            _ => vec![None; names.len()],
        };
        for (name, alias) in names.into_iter().zip(aliases) {
            let bound = alias.unwrap_or(name);
            if let Some(g) = scope.get(&bound.name) {
                let sym = Sym::Item(g.module, g.item);
                self.record(name.span, sym, false);
                if let Some(a) = alias {
                    self.record(a.span, sym, false);
                }
            }
        }
    }

    fn path(&mut self, p: &[ast::Ident]) {
        match p {
            [one] => self.use_name(one),
            [prefix @ .., last] if !prefix.is_empty() => {
                // `std::colors::red`: the item of the module named by the
                // prefix, when the program loaded it.
                let module: String = prefix.iter().map(|i| i.name.as_str()).collect::<Vec<_>>().join("::");
                if let Some((m, md)) = self.modules.iter().enumerate().find(|(_, md)| md.name == module)
                    && let Some(&item) = md.own.get(&last.name)
                {
                    self.record(last.span, Sym::Item(m, item), false);
                }
            }
            _ => {}
        }
    }

    fn props(&mut self, b: &ast::PropBlock) {
        for p in &b.props {
            match &p.value {
                ast::PropValue::Expr(e) => self.expr(e),
                ast::PropValue::Block(inner) => self.props(inner),
            }
        }
    }

    fn body(&mut self, b: &ast::Body) {
        self.scopes.push(vec![]);
        for l in &b.lets {
            self.expr(&l.value);
            self.bind(&l.name, Kind::LocalLet);
        }
        self.expr(&b.value);
        self.scopes.pop();
    }

    fn show(&mut self, show: &ast::ShowDef) {
        self.scopes.push(vec![]);
        // A show's lets are seen in the whole show block.
        for s in &show.stmts {
            if let ast::Stmt::Let(l) = s {
                self.bind(&l.name, Kind::LocalLet);
            }
        }
        for s in &show.stmts {
            match s {
                ast::Stmt::Fleet { count, vehicle, .. } => {
                    self.expr(count);
                    self.path(vehicle);
                }
                ast::Stmt::Launch { layout, .. } | ast::Stmt::Park { layout, .. } => self.expr(layout),
                ast::Stmt::Land { layout, .. } => {
                    if let Some(l) = layout {
                        self.expr(l);
                    }
                }
                ast::Stmt::Frames { rate, .. } => self.expr(rate),
                ast::Stmt::Viewpoint(v) => {
                    for e in [Some(&v.position), v.weight.as_ref(), v.fov.as_ref(), v.eye.as_ref()]
                        .into_iter()
                        .chain([v.spacing.as_ref(), v.density.as_ref(), v.share.as_ref()])
                        .flatten()
                    {
                        self.expr(e);
                    }
                }
                ast::Stmt::Let(l) => self.expr(&l.value),
                ast::Stmt::Keyframe(k) => {
                    self.expr(&k.time);
                    for o in &k.options {
                        if let ast::KeyframeOption::Hold(e, _) | ast::KeyframeOption::Using(e, _) = o {
                            self.expr(e);
                        }
                    }
                    for p in &k.placements {
                        self.expr(&p.expr);
                    }
                }
                ast::Stmt::Music(m) => {
                    if let Some(o) = &m.offset {
                        self.expr(o);
                    }
                }
                ast::Stmt::Tempo(t) => match &t.beats {
                    ast::Beats::Tempo { rate, downbeat } => {
                        self.expr(rate);
                        if let Some(d) = downbeat {
                            self.expr(d);
                        }
                    }
                    ast::Beats::List(e) => self.expr(e),
                },
                ast::Stmt::Settings { props, .. } => self.props(props),
            }
        }
        self.scopes.pop();
    }

    fn expr(&mut self, e: &Expr) {
        match &e.kind {
            ExprKind::Path(p) => self.path(p),
            ExprKind::Call { callee, args } => {
                self.expr(callee);
                let params = self.params_of(callee);
                for a in args {
                    if let (Some(n), Some(params)) = (&a.name, &params)
                        && let Some(p) = params.iter().find(|p| p.0 == n.name)
                    {
                        self.record(n.span, Sym::Local(p.1), false);
                    }
                    self.expr(&a.value);
                }
            }
            ExprKind::Tuple(v) | ExprKind::List(v) => v.iter().for_each(|x| self.expr(x)),
            ExprKind::Paren(x) | ExprKind::Unary(_, x) | ExprKind::Field(x, _) => self.expr(x),
            ExprKind::Binary(_, a, b) => {
                self.expr(a);
                self.expr(b);
            }
            ExprKind::Modified(x, m, _) => {
                self.expr(x);
                match m {
                    ast::Modifier::At(y)
                    | ast::Modifier::Colour(y)
                    | ast::Modifier::Rotate(y)
                    | ast::Modifier::Scale(y) => {
                        self.expr(y);
                    }
                    ast::Modifier::LightsOff => {}
                }
            }
            ExprKind::If { cond, then, otherwise } => {
                self.expr(cond);
                self.body(then);
                self.body(otherwise);
            }
            ExprKind::For { var, iter, body } => {
                self.expr(iter);
                self.scopes.push(vec![]);
                self.bind(var, Kind::ForVar);
                self.body(body);
                self.scopes.pop();
            }
            _ => {}
        }
    }

    /// The parameters (name, defining span) of the shape a callee names.
    fn params_of(&self, callee: &Expr) -> Option<Vec<(String, Span)>> {
        let ExprKind::Path(p) = &callee.kind else { return None };
        let sym = match p.as_slice() {
            [one] => self.lookup(&one.name)?,
            [prefix @ .., last] => {
                let module: String = prefix.iter().map(|i| i.name.as_str()).collect::<Vec<_>>().join("::");
                let (m, md) = self.modules.iter().enumerate().find(|(_, md)| md.name == module)?;
                Sym::Item(m, *md.own.get(&last.name)?)
            }
            [] => return None,
        };
        let Sym::Item(m, i) = sym else { return None };
        let ast::Item::Shape(s) = self.modules.get(m)?.ast.items.get(i)? else { return None };
        Some(s.params.iter().map(|p| (p.name.name.clone(), p.name.span)).collect())
    }
}

/// The global offset of the main file's local byte `offset`.
fn global_at(a: &Analysis, offset: usize) -> Option<u32> {
    a.global(offset, offset).map(|s| s.start)
}

/// Go to definition.
#[must_use]
pub fn definition(c: &Ctx<'_>, offset: usize) -> Option<Location> {
    let ix = Index::of(c.analysis);
    let o = ix.at(global_at(c.analysis, offset)?)?;
    let def = ix.definition(o.sym)?;
    c.analysis.location(c.uri, def, c.enc)
}

/// Every place the name at `offset` is written (its definition too when
/// asked), in the show and every module it imports.
#[must_use]
pub fn references(c: &Ctx<'_>, offset: usize, declaration: bool) -> Option<Vec<Location>> {
    let ix = Index::of(c.analysis);
    let o = ix.at(global_at(c.analysis, offset)?)?;
    let out: Vec<Location> = ix
        .uses(o.sym)
        .filter(|u| declaration || !u.def)
        .filter_map(|u| c.analysis.location(c.uri, u.span, c.enc))
        .collect();
    Some(out)
}

/// Whether a symbol may be renamed: a `let` or a shape (the language's
/// functions), a parameter or `for` variable, defined outside the standard
/// library. Why not, when not.
fn renamable(c: &Ctx<'_>, ix: &Index, sym: Sym) -> Result<Span, Failure> {
    let refuse = |why: &str| Err((ErrorCode::RequestFailed, why.to_string()));
    let Some(def) = ix.definition(sym) else { return refuse("this name is not defined in the show or its imports") };
    let sources = &c.analysis.compiled.sources;
    let file = sources.file_of(def.start).map(|f| sources.file(f).name.clone()).unwrap_or_default();
    if file.starts_with("std::") || is_stdlib(c.uri) {
        return refuse(&format!(
            "`{}` is defined in the standard library ({file}), which cannot be renamed",
            sources.text(def)
        ));
    }
    match ix.kind(sym, &c.analysis.modules.list) {
        Kind::Let | Kind::Shape | Kind::LocalLet | Kind::Param | Kind::ForVar => Ok(def),
        Kind::Vehicle => refuse("only lets and shapes are renamed (a vehicle's name is its type's)"),
        Kind::Other => refuse("only lets and shapes are renamed"),
    }
}

/// Where a rename at `offset` would apply, or why it cannot.
///
/// # Errors
/// The name cannot be renamed (in the standard library, or not a let or
/// shape).
pub fn prepare_rename(c: &Ctx<'_>, offset: usize) -> Result<Option<PrepareRenameResponse>, Failure> {
    let ix = Index::of(c.analysis);
    let Some(o) = global_at(c.analysis, offset).and_then(|g| ix.at(g)).copied() else { return Ok(None) };
    renamable(c, &ix, o.sym)?;
    let Some((s, e)) = c.analysis.local(o.span) else { return Ok(None) };
    Ok(Some(PrepareRenameResponse::Range(c.doc.range(s, e, c.enc))))
}

/// Renames the let or shape at `offset` everywhere it is written under
/// that name (an import's alias keeps its own name).
///
/// # Errors
/// The name cannot be renamed, or `new` is not a name.
pub fn rename(c: &Ctx<'_>, offset: usize, new: &str) -> Result<Option<WorkspaceEdit>, Failure> {
    let ix = Index::of(c.analysis);
    let Some(o) = global_at(c.analysis, offset).and_then(|g| ix.at(g)).copied() else { return Ok(None) };
    let def = renamable(c, &ix, o.sym)?;
    if !is_name(new) {
        return Err((
            ErrorCode::InvalidParams,
            format!("`{new}` is not a name: a letter or `_`, then letters, digits or `_`, and no keyword"),
        ));
    }
    let sources = &c.analysis.compiled.sources;
    let old = sources.text(def).to_string();
    // A Uri caches its parse inside; no key here is changed once made.
    #[allow(clippy::mutable_key_type)]
    let mut changes: BTreeMap<Uri, Vec<TextEdit>> = BTreeMap::new();
    for u in ix.uses(o.sym) {
        if sources.text(u.span) != old {
            continue;
        }
        if let Some(loc) = c.analysis.location(c.uri, u.span, c.enc) {
            changes.entry(loc.uri).or_default().push(TextEdit { range: loc.range, new_text: new.to_string() });
        }
    }
    Ok(Some(WorkspaceEdit { changes: Some(changes.into_iter().collect()), ..WorkspaceEdit::default() }))
}

/// Whether `s` can name something: an identifier that is no keyword.
#[must_use]
pub fn is_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !crate::syntax::KEYWORDS.contains(&s)
}

/// The protocol's range of a span in the main file, if it is there.
#[must_use]
pub fn local_range(c: &Ctx<'_>, span: Span) -> Option<lt::Range> {
    let (s, e) = c.analysis.local(span)?;
    Some(c.doc.range(s, e, c.enc))
}

/// The standard library's file address, when a location is in it.
#[must_use]
pub fn is_stdlib(uri: &Uri) -> bool {
    analysis::uri_path(uri).is_some_and(|p| super::stdlib_dir().is_some_and(|d| p.starts_with(d)))
}
