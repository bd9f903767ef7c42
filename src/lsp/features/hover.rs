//! Hover: what the thing under the cursor is. A quantity's SI value and
//! dimension; a name's definition (a shape's signature and doc comment, a
//! vehicle's limits, a let's value, a parameter's type and default); a
//! keyframe head's show time, flight time and vehicle count; a keyword's
//! meaning. Everything comes from the analysis (the trees, the index of
//! names, the IR) and the last check: nothing is compiled or read here.

use lsp_types::{Hover, HoverContents, MarkupContent, MarkupKind};

use crate::ir;
use crate::lsp::Ctx;
use crate::lsp::analysis::Analysis;
use crate::lsp::nav::{Index, Kind, Sym};
use crate::source::Span;
use crate::syntax::ast::{self, Expr, ExprKind};
use crate::units::{Dim, parse_unit};

/// What the cursor at `offset` is.
#[must_use]
pub fn hover(c: &Ctx<'_>, offset: usize) -> Option<Hover> {
    let a = c.analysis;
    let g = a.global(offset, offset)?.start;
    let (text, span) = hover_text(c, g)?;
    let range = a.local(span).map(|(s, e)| c.doc.range(s, e, c.enc));
    Some(Hover { contents: HoverContents::Markup(MarkupContent { kind: MarkupKind::Markdown, value: text }), range })
}

fn hover_text(c: &Ctx<'_>, g: u32) -> Option<(String, Span)> {
    let a = c.analysis;
    let ix = Index::of(a);
    if let Some(o) = ix.at(g) {
        if let Some(t) = name_text(a, &ix, o.sym) {
            return Some((t, o.span));
        }
    }
    if let Some(t) = module_hover(a, g) {
        return Some(t);
    }
    if let Some((i, k)) = keyframes(a).into_iter().find(|(_, k)| k.head.start <= g && g <= k.head.end) {
        return Some((keyframe_text(c, i, k), k.head));
    }
    let mut found: Option<&Expr> = None;
    if let Some(m) = main_module(a) {
        each_expr(&m.ast, &mut |e| {
            if matches!(e.kind, ExprKind::Quantity { .. }) && e.span.start <= g && g <= e.span.end {
                found = Some(e);
            }
        });
    }
    if let Some(e) = found
        && let ExprKind::Quantity { value, text, unit } = &e.kind
    {
        return Some((quantity_text(*value, text, unit.as_ref().map(|u| u.0.as_str())), e.span));
    }
    // A keyword: the word under the cursor, outside comments and strings.
    let (s, e) = a.local(Span::new(g, g))?;
    let text = c.doc.text();
    let (ws, we) = word_at(text, s.max(e));
    let word = text.get(ws..we)?;
    let line_start = text[..ws].rfind('\n').map_or(0, |i| i + 1);
    if in_comment_or_string(&text[line_start..ws]) {
        return None;
    }
    let doc = keyword_doc(word)?;
    Some((format!("```show\n{word}\n```\n{doc}"), a.global(ws, we)?))
}

/// A module named in an import path (`shapes` of `import std::shapes::sphere`):
/// what it is, and a standard library module's opening comment.
fn module_hover(a: &Analysis, g: u32) -> Option<(String, Span)> {
    let m = main_module(a)?;
    for item in &m.ast.items {
        let ast::Item::Import(imp) = item else { continue };
        if !(imp.span.start <= g && g <= imp.span.end) {
            continue;
        }
        match &imp.from {
            ast::ImportFrom::Path(p) => {
                let modules =
                    if matches!(imp.what, ast::ImportWhat::Single) { p.len().saturating_sub(1) } else { p.len() };
                let i = p[..modules].iter().position(|id| id.span.start <= g && g <= id.span.end)?;
                let name: Vec<&str> = p[..=i].iter().map(|id| id.name.as_str()).collect();
                let name = name.join("::");
                let text = match crate::stdlib::source(&name) {
                    Some(src) => {
                        let doc = super::module_doc(src);
                        format!("```show\n{name}\n```\nstandard library module\n\n{}", doc.join("\n"))
                    }
                    None if name == "std" => {
                        "```show\nstd\n```\nthe standard library: `std::shapes`, `std::vehicles`, `std::colors`"
                            .to_string()
                    }
                    None => format!("```show\n{name}\n```\nmodule"),
                };
                return Some((text, p[i].span));
            }
            ast::ImportFrom::File(f) => {
                if f.span.start <= g && g <= f.span.end {
                    return Some((format!("imported file `{}`, relative to this show's folder", f.value), f.span));
                }
            }
        }
    }
    None
}

/// The main module, when the analysis has one.
#[must_use]
pub(super) fn main_module(a: &Analysis) -> Option<&crate::lower::program::Module> {
    a.modules.list.get(a.modules.main)
}

/// The main file's keyframes in order, each with its index.
#[must_use]
pub(super) fn keyframes(a: &Analysis) -> Vec<(usize, &ast::Keyframe)> {
    let Some(m) = main_module(a) else { return vec![] };
    m.ast
        .items
        .iter()
        .filter_map(|i| if let ast::Item::Show(s) = i { Some(s) } else { None })
        .flat_map(|s| s.stmts.iter())
        .filter_map(|s| if let ast::Stmt::Keyframe(k) = s { Some(k) } else { None })
        .enumerate()
        .collect()
}

/// The IR's keyframe written at `k` (its head's span), when the show lowered.
#[must_use]
pub(super) fn ir_keyframe<'a>(a: &'a Analysis, k: &ast::Keyframe) -> Option<&'a ir::Keyframe> {
    a.compiled.ir.as_ref()?.timeline.keyframes.iter().find(|x| x.span == k.head)
}

/// A keyframe's show time: the IR's, else the last check's of the same
/// place in the list, else its literal.
#[must_use]
pub(super) fn show_time(c: &Ctx<'_>, i: usize, k: &ast::Keyframe) -> Option<f64> {
    if let Some(x) = ir_keyframe(c.analysis, k) {
        return Some(x.time);
    }
    if let Some(x) = c.checked.and_then(|r| r.keyframes.get(i)) {
        return Some(x.show_s);
    }
    match (&k.anchor, &k.musical, &k.time.kind) {
        (ast::TimeAnchor::At, None, ExprKind::Quantity { value, unit, .. }) => {
            let (scale, dim) = parse_unit(&unit.as_ref()?.0).ok()?;
            (dim == Dim::TIME).then_some(value * scale)
        }
        _ => None,
    }
}

/// The mark on figures of the last check once the text changed.
pub(super) const STALE: &str = "from the last check, before your latest edit";

fn keyframe_text(c: &Ctx<'_>, i: usize, k: &ast::Keyframe) -> String {
    let a = c.analysis;
    let head = a.compiled.sources.text(k.head).trim();
    let mut out = match &k.name {
        Some(n) => format!("**Keyframe {}** `{head}` \"{}\"\n\n", i + 1, n.value),
        None => format!("**Keyframe {}** `{head}`\n\n", i + 1),
    };
    match show_time(c, i, k) {
        Some(t) => out.push_str(&format!("- show time: {} s\n", num(t))),
        None => out.push_str("- show time: not known (the show does not lower)\n"),
    }
    let checked = c.checked.and_then(|r| r.keyframes.get(i).map(|x| (r, x)));
    match checked {
        Some((r, x)) => {
            let mark = if r.stale { format!(" ({STALE})") } else { String::new() };
            match x.flight_s {
                Some(f) => out.push_str(&format!("- flight time: {} s{mark}\n", num(f))),
                None => out.push_str(&format!("- flight time: not known (the assignment did not run){mark}\n")),
            }
        }
        None => out.push_str("- flight time: save the show to check it\n"),
    }
    let vehicles = ir_keyframe(a, k).map(|x| x.vehicles).or_else(|| checked.map(|(_, x)| x.vehicles));
    if let Some(n) = vehicles {
        let of = a.compiled.ir.as_ref().map(|s| format!(" of {}", s.fleet.count)).unwrap_or_default();
        out.push_str(&format!("- vehicles: {n}{of}\n"));
    }
    out
}

/// A number with four significant digits, trailing zeros dropped.
#[must_use]
pub(super) fn num(v: f64) -> String {
    if !v.is_finite() {
        return if v.is_nan() {
            "NaN".into()
        } else if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor();
    // Up to 3 decimals above 1, more for small values (4 significant).
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let decimals = (3.0 - mag).clamp(0.0, 12.0) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" { "0".into() } else { s }
}

/// The SI unit a dimension is said in, and its word.
#[must_use]
pub(super) fn si(dim: Dim) -> (String, String) {
    let named = [
        (Dim::LENGTH, "m"),
        (Dim::TIME, "s"),
        (Dim::SPEED, "m/s"),
        (Dim::ACCEL, "m/s²"),
        (Dim::JERK, "m/s³"),
        (Dim::ANGLE, "rad"),
        (Dim::FREQUENCY, "Hz"),
        (Dim::MASS, "kg"),
        (Dim::FORCE, "N"),
        (Dim::ANGULAR_SPEED, "rad/s"),
        (Dim::AREA, "m²"),
        (Dim::ENERGY, "J"),
        (Dim::POWER, "W"),
        (Dim::NONE, ""),
    ];
    let unit = named.iter().find(|(d, _)| *d == dim).map_or_else(|| dim.to_string(), |(_, u)| (*u).to_string());
    let word = dim.describe();
    let word = word.strip_prefix("a ").or_else(|| word.strip_prefix("an ")).unwrap_or(&word).to_string();
    (unit, word)
}

/// A quantity as written and in SI: `12 km/h` → `3.333 m/s (speed)`.
#[must_use]
pub(super) fn quantity_text(value: f64, text: &str, unit: Option<&str>) -> String {
    let written = match unit {
        Some(u) if u.starts_with('°') => format!("{text}{u}"),
        Some(u) => format!("{text} {u}"),
        None => text.to_string(),
    };
    let parsed = match unit {
        Some(u) => parse_unit(u),
        None => Ok((1.0, Dim::NONE)),
    };
    match parsed {
        Ok((scale, dim)) => {
            let (u, word) = si(dim);
            let v = value * scale;
            let mut line =
                if u.is_empty() { format!("{} ({word})", num(v)) } else { format!("{} {u} ({word})", num(v)) };
            if dim == Dim::ANGLE {
                line.push_str(&format!(" = {}°", num(v.to_degrees())));
            }
            if dim == Dim::TIME && v.abs() >= 60.0 {
                #[allow(clippy::cast_possible_truncation)]
                let whole = v.abs().floor() as i64;
                line.push_str(&format!(" = {}:{:02}", whole / 60, whole % 60));
            }
            if dim == Dim::ENERGY {
                line.push_str(&format!(" = {} Wh", num(v / 3600.0)));
            }
            format!("`{written}` = **{line}**")
        }
        Err(_) => format!("`{written}`: the unit `{}` is not known", unit.unwrap_or("")),
    }
}

/// The `//` lines right above a span in its file (a blank line, or a line
/// of dashes, ends them; the corpus' `// expect:` lines are not part).
#[must_use]
pub(super) fn doc_comment(a: &Analysis, span: Span) -> String {
    let sources = &a.compiled.sources;
    let Some(id) = sources.file_of(span.start) else { return String::new() };
    let f = sources.file(id);
    doc_above(&f.text, (span.start - f.base) as usize)
}

/// The `//` lines right above the line holding byte `at` of `text`.
#[must_use]
pub(super) fn doc_above(text: &str, at: usize) -> String {
    let before = text.get(..at).unwrap_or("");
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let mut lines = vec![];
    for line in before[..line_start].lines().rev() {
        let t = line.trim();
        let Some(body) = t.strip_prefix("//") else { break };
        let body = body.strip_prefix(' ').unwrap_or(body);
        if body.starts_with("expect:") || (!body.is_empty() && body.chars().all(|c| c == '-' || c == ' ')) {
            break;
        }
        lines.push(body.to_string());
    }
    lines.reverse();
    lines.join("\n").trim().to_string()
}

/// The module an item is defined in, by name (`std::shapes`, a path).
fn module_name(a: &Analysis, m: usize) -> String {
    a.modules.list.get(m).map(|md| md.name.clone()).unwrap_or_default()
}

/// A shape's signature as written: `shape sphere(radius: length = 1 m)`.
#[must_use]
pub(super) fn signature(a: &Analysis, s: &ast::ShapeDef) -> String {
    let params: Vec<String> = s.params.iter().map(|p| param_text(a, p)).collect();
    format!("shape {}({})", s.name.name, params.join(", "))
}

/// A parameter as written: `radius: length = 1 m`.
#[must_use]
pub(super) fn param_text(a: &Analysis, p: &ast::Param) -> String {
    let mut out = p.name.name.clone();
    if let Some(t) = &p.ty {
        out.push_str(&format!(": {}", t.name));
    }
    if let Some(d) = &p.default {
        out.push_str(&format!(" = {}", a.compiled.sources.text(d.span).trim()));
    }
    out
}

fn with_doc(mut out: String, doc: &str) -> String {
    if !doc.is_empty() {
        out.push_str("\n\n");
        out.push_str(doc);
    }
    out
}

/// What a symbol is, for hover and completion.
#[must_use]
pub(super) fn name_text(a: &Analysis, ix: &Index, sym: Sym) -> Option<String> {
    let modules = &a.modules.list;
    match sym {
        Sym::Item(m, i) => {
            let item = modules.get(m)?.ast.items.get(i)?;
            Some(item_text(a, ix, m, item))
        }
        Sym::Local(span) => {
            let name = a.compiled.sources.text(span).to_string();
            match ix.kind(sym, modules) {
                Kind::Param => {
                    let (m, shape, p) = param_of(a, span)?;
                    let text = format!(
                        "```show\n{}\n```\nparameter of `shape {}` ({})",
                        param_text(a, p),
                        shape.name.name,
                        module_name(a, m)
                    );
                    Some(with_doc(text, &doc_comment(a, shape.span)))
                }
                Kind::ForVar => Some(format!("```show\n{name}\n```\n`for` variable")),
                Kind::LocalLet => {
                    let value = let_value(a, span)?;
                    Some(format!("```show\nlet {name} = {}\n```\n{}", value.0, value.1))
                }
                _ => None,
            }
        }
    }
}

/// The shape whose parameter is defined at `span`.
fn param_of(a: &Analysis, span: Span) -> Option<(usize, &ast::ShapeDef, &ast::Param)> {
    for (m, md) in a.modules.list.iter().enumerate() {
        for item in &md.ast.items {
            if let ast::Item::Shape(s) = item
                && let Some(p) = s.params.iter().find(|p| p.name.span == span)
            {
                return Some((m, s, p));
            }
        }
    }
    None
}

/// A local let's value text and what it is worth, by the span of its name.
fn let_value(a: &Analysis, span: Span) -> Option<(String, String)> {
    let mut found = None;
    for md in &a.modules.list {
        for item in &md.ast.items {
            match item {
                ast::Item::Show(s) => {
                    for st in &s.stmts {
                        if let ast::Stmt::Let(l) = st
                            && l.name.span == span
                        {
                            found = Some(l.value.clone());
                        }
                    }
                }
                ast::Item::Shape(s) => {
                    for l in &s.body.lets {
                        if l.name.span == span {
                            found = Some(l.value.clone());
                        }
                    }
                }
                _ => {}
            }
        }
    }
    let e = found?;
    Some((a.compiled.sources.text(e.span).trim().to_string(), worth(&e)))
}

/// A value's worth where its text says it (a quantity literal's SI value).
fn worth(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Quantity { value, text, unit } => quantity_text(*value, text, unit.as_ref().map(|u| u.0.as_str())),
        ExprKind::Colour(c) => format!("the colour `{c}`"),
        _ => "let (a value computed when the show lowers)".into(),
    }
}

fn item_text(a: &Analysis, ix: &Index, m: usize, item: &ast::Item) -> String {
    let from = module_name(a, m);
    match item {
        ast::Item::Shape(s) => {
            let text = format!("```show\n{}\n```\nshape, from `{from}`", signature(a, s));
            with_doc(text, &doc_comment(a, s.span))
        }
        ast::Item::Vehicle(v) => {
            let fleet = a.compiled.ir.as_ref().map(|s| &s.fleet).filter(|f| f.vehicle.name == v.name.name);
            let mut text = format!("```show\nvehicle {}\n```\nvehicle, from `{from}`", v.name.name);
            text = with_doc(text, &doc_comment(a, v.span));
            text.push_str("\n\n");
            match fleet {
                Some(f) => {
                    text.push_str(&format!("Limits (as lowered; the fleet: {} of them):\n\n", f.count));
                    text.push_str(&limits(&f.vehicle));
                }
                None => {
                    text.push_str(
                        "As written (the show's fleet is not of this type, so the limits left to defaults are not lowered):\n\n",
                    );
                    let mut seen: Vec<&str> = vec![];
                    let mut cur = Some(v);
                    let mut base: Option<&str> = None;
                    let mut depth = 0;
                    while let Some(vd) = cur {
                        for p in &vd.props.props {
                            if seen.contains(&p.key.name.as_str()) {
                                continue;
                            }
                            seen.push(&p.key.name);
                            let value = a.compiled.sources.text(p.span);
                            let value = value.strip_prefix(p.key.name.as_str()).unwrap_or(value).trim();
                            match base {
                                Some(b) => text.push_str(&format!("- {}: {value} (from `{b}`)\n", p.key.name)),
                                None => text.push_str(&format!("- {}: {value}\n", p.key.name)),
                            }
                        }
                        // The vehicle it is based on, as the index resolved it.
                        cur = None;
                        depth += 1;
                        if depth < 16
                            && let Some(last) = vd.base.as_ref().and_then(|b| b.last())
                            && let Some(o) = ix.at(last.span.start)
                            && let Sym::Item(m, i) = o.sym
                            && let Some(ast::Item::Vehicle(bv)) =
                                a.modules.list.get(m).and_then(|md| md.ast.items.get(i))
                        {
                            base = Some(&bv.name.name);
                            cur = Some(bv);
                        }
                    }
                }
            }
            text
        }
        ast::Item::Let(l) => {
            let value = a.compiled.sources.text(l.value.span).trim();
            format!("```show\nlet {} = {value}\n```\n{}, from `{from}`", l.name.name, worth(&l.value))
        }
        ast::Item::Import(_) | ast::Item::Show(_) => String::new(),
    }
}

/// A lowered vehicle's limits, one a line.
#[must_use]
pub(super) fn limits(v: &ir::Vehicle) -> String {
    let mut rows = vec![
        ("radius", format!("{} m", num(v.radius))),
        ("height", format!("{} m", num(v.height))),
        ("max speed", format!("{} m/s", num(v.max_speed))),
        ("max horizontal speed", format!("{} m/s", num(v.max_horizontal_speed))),
        ("max climb", format!("{} m/s", num(v.max_climb))),
        ("max descent", format!("{} m/s", num(v.max_descent))),
        ("max acceleration", format!("{} m/s²", num(v.max_accel))),
        ("max vertical acceleration", format!("{} m/s²", num(v.max_vertical_accel))),
    ];
    rows.push(("max jerk", v.max_jerk.map_or_else(|| "no limit".into(), |j| format!("{} m/s³", num(j)))));
    rows.push(("min separation", format!("{} m (centre to centre)", num(v.min_separation))));
    rows.push(("margin", format!("{} m", num(v.margin))));
    rows.push(("mass", format!("{} kg", num(v.mass))));
    rows.push(("thrust to weight", num(v.thrust_to_weight)));
    rows.push(("max tilt", format!("{}°", num(v.max_tilt.to_degrees()))));
    if let Some(b) = &v.battery {
        rows.push(("battery", format!("{} Wh", num(b.capacity / 3600.0))));
    }
    rows.iter().map(|(k, v)| format!("- {k}: {v}\n")).collect()
}

/// Calls `f` on every expression of a file, outer before inner.
pub(super) fn each_expr<'a>(file: &'a ast::File, f: &mut dyn FnMut(&'a Expr)) {
    fn props<'a>(b: &'a ast::PropBlock, f: &mut dyn FnMut(&'a Expr)) {
        for p in &b.props {
            match &p.value {
                ast::PropValue::Expr(e) => expr(e, f),
                ast::PropValue::Block(inner) => props(inner, f),
            }
        }
    }
    fn body<'a>(b: &'a ast::Body, f: &mut dyn FnMut(&'a Expr)) {
        for l in &b.lets {
            expr(&l.value, f);
        }
        expr(&b.value, f);
    }
    fn expr<'a>(e: &'a Expr, f: &mut dyn FnMut(&'a Expr)) {
        f(e);
        match &e.kind {
            ExprKind::Call { callee, args } => {
                expr(callee, f);
                for a in args {
                    expr(&a.value, f);
                }
            }
            ExprKind::Tuple(v) | ExprKind::List(v) => v.iter().for_each(|x| expr(x, f)),
            ExprKind::Paren(x) | ExprKind::Unary(_, x) | ExprKind::Field(x, _) => expr(x, f),
            ExprKind::Binary(_, x, y) => {
                expr(x, f);
                expr(y, f);
            }
            ExprKind::Modified(x, m, _) => {
                expr(x, f);
                match m {
                    ast::Modifier::At(y)
                    | ast::Modifier::Colour(y)
                    | ast::Modifier::Rotate(y)
                    | ast::Modifier::Scale(y) => expr(y, f),
                    ast::Modifier::LightsOff => {}
                }
            }
            ExprKind::If { cond, then, otherwise } => {
                expr(cond, f);
                body(then, f);
                body(otherwise, f);
            }
            ExprKind::For { iter, body: b, .. } => {
                expr(iter, f);
                body(b, f);
            }
            _ => {}
        }
    }
    for item in &file.items {
        match item {
            ast::Item::Import(_) => {}
            ast::Item::Vehicle(v) => props(&v.props, f),
            ast::Item::Shape(s) => {
                for p in &s.params {
                    if let Some(d) = &p.default {
                        expr(d, f);
                    }
                }
                body(&s.body, f);
            }
            ast::Item::Let(l) => expr(&l.value, f),
            ast::Item::Show(show) => {
                for s in &show.stmts {
                    match s {
                        ast::Stmt::Fleet { count, .. } => expr(count, f),
                        ast::Stmt::Launch { layout, .. } | ast::Stmt::Park { layout, .. } => expr(layout, f),
                        ast::Stmt::Land { layout, .. } => {
                            if let Some(l) = layout {
                                expr(l, f);
                            }
                        }
                        ast::Stmt::Frames { rate, .. } => expr(rate, f),
                        ast::Stmt::Viewpoint(v) => {
                            for e in [Some(&v.position), v.weight.as_ref(), v.fov.as_ref(), v.eye.as_ref()]
                                .into_iter()
                                .chain([v.spacing.as_ref(), v.density.as_ref(), v.share.as_ref()])
                                .flatten()
                            {
                                expr(e, f);
                            }
                        }
                        ast::Stmt::Let(l) => expr(&l.value, f),
                        ast::Stmt::Keyframe(k) => {
                            expr(&k.time, f);
                            for o in &k.options {
                                if let ast::KeyframeOption::Hold(e, _) | ast::KeyframeOption::Using(e, _) = o {
                                    expr(e, f);
                                }
                            }
                            for p in &k.placements {
                                expr(&p.expr, f);
                            }
                        }
                        ast::Stmt::Music(m) => {
                            if let Some(o) = &m.offset {
                                expr(o, f);
                            }
                        }
                        ast::Stmt::Tempo(t) => match &t.beats {
                            ast::Beats::Tempo { rate, downbeat } => {
                                expr(rate, f);
                                if let Some(d) = downbeat {
                                    expr(d, f);
                                }
                            }
                            ast::Beats::List(e) => expr(e, f),
                        },
                        ast::Stmt::Settings { props: p, .. } => props(p, f),
                    }
                }
            }
        }
    }
}

/// The identifier-like word around byte `at`: its range.
#[must_use]
pub(super) fn word_at(text: &str, at: usize) -> (usize, usize) {
    let at = crate::lsp::text::floor_boundary(text, at);
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    let start = text[..at].char_indices().rev().take_while(|(_, c)| is_word(*c)).last().map_or(at, |(i, _)| i);
    let end = text[at..].char_indices().find(|(_, c)| !is_word(*c)).map_or(text.len(), |(i, _)| at + i);
    (start, end)
}

/// Whether a line's text up to a point ends inside a `//` comment or a
/// string.
#[must_use]
pub(super) fn in_comment_or_string(line: &str) -> bool {
    let mut in_str = false;
    let mut prev = '\0';
    for ch in line.chars() {
        if in_str {
            if ch == '"' && prev != '\\' {
                in_str = false;
            }
        } else if ch == '"' {
            in_str = true;
        } else if ch == '/' && prev == '/' {
            return true;
        }
        prev = if prev == '\\' && ch == '\\' { '\0' } else { ch };
    }
    in_str
}

/// What a keyword (or a word that is one in its place) does, in a line.
#[must_use]
pub fn keyword_doc(word: &str) -> Option<&'static str> {
    KEYWORD_DOCS.iter().find(|(w, _)| *w == word).map(|(_, d)| *d)
}

/// Every keyword and contextual word, with a line of what it does.
pub const KEYWORD_DOCS: &[(&str, &str)] = &[
    ("import", "Brings names from a standard library module (`std::shapes`) or another `.show` file into this one."),
    (
        "vehicle",
        "Defines a vehicle type: its size and dynamic limits (`vehicle fast: show_drone { max_speed 10 m/s }` takes another's and changes some).",
    ),
    (
        "shape",
        "Defines a shape: a named, parametrised formation the show can place (`shape ring(r: length = 2 m) { … }`).",
    ),
    ("let", "Binds a name to a value, seen below it in its block (a show's `let`s in the whole show)."),
    ("show", "The show itself: its fleet, launch and landing, and the keyframes of its timeline."),
    (
        "at",
        "In a show, a keyframe at a show time (`at 12 s { … }`); after a shape, where it is placed (`at (0 m, 0 m, 10 m)`).",
    ),
    ("after", "A keyframe a duration after the previous one (`after 8 s { … }`)."),
    ("for", "Repeats a body for each value of a list or range (`for i in 0..8 { … }`), the results drawn together."),
    ("in", "Names what a `for` runs over."),
    ("if", "Chooses between two bodies by a condition (`if n > 4 { … } else { … }`)."),
    ("else", "The body an `if` gives when its condition is false."),
    ("and", "True when both sides are."),
    ("or", "True when either side is."),
    ("not", "True when its operand is false."),
    ("true", "The boolean true."),
    ("false", "The boolean false."),
    ("inf", "Infinity (a viewpoint's weight of `inf` makes it a hard constraint)."),
    ("as", "Renames an imported name (`import std::colors::{red as signal}`)."),
    ("colour", "Lights a shape in a colour (`colour #ff8800`, or a name from `std::colors`)."),
    ("color", "Lights a shape in a colour (`color #ff8800`, or a name from `std::colors`)."),
    ("rotate", "Turns a shape: an angle about Z, or (yaw, pitch, roll) (`rotate 90°`)."),
    ("scale", "Scales a shape about its origin (`scale 2`)."),
    ("lights", "`lights off`: the shape's vehicles fly dark."),
    ("off", "`lights off`: the shape's vehicles fly dark."),
    ("hold", "How long the keyframe's formation holds still after its time (`hold 3 s`)."),
    ("using", "How many vehicles draw the keyframe (`using 40`); the others are spare."),
    ("ease", "How the move into the keyframe is timed: `linear`, `in`, `out` or `in_out`."),
    ("dark", "The move into the keyframe is flown with the lights off (as a spare mode: spares fly dark)."),
    ("spare", "What the vehicles a keyframe does not use do: `park` (land at the park layout) or `dark` (fly unlit)."),
    ("weight", "How much a viewpoint counts in the optimisation (`inf`: a hard constraint)."),
    ("fleet", "How many vehicles fly and of which type (`fleet 100 × show_drone`)."),
    ("launch", "Where the vehicles start on the ground (a grid or a layout)."),
    ("land", "Where and when the vehicles land (`land at 90 s`, a layout)."),
    ("frames", "How many frames a second the trajectories are sampled at (`frames 25 Hz`)."),
    ("viewpoint", "A place the show is seen from: the formations are optimised to read well from it."),
    ("park", "Where spare vehicles wait on the ground."),
    ("fov", "A viewpoint's field of view (`fov 60°`)."),
    ("music", "The show's soundtrack (`music \"track.mp3\" offset 2 s`): the preview plays it, the outputs carry it."),
    ("offset", "Where in the soundtrack the show's time 0 is."),
    ("tempo", "The music's beat grid (`tempo 120 bpm meter 4/4`): keyframes may then be `at bar 3`."),
    ("beats", "A beat grid as a list of beat times (`beats [0.5 s, 1 s, …]`)."),
    ("meter", "Beats to a bar and the beat's note value (`meter 3/4`)."),
    ("downbeat", "When the first bar starts in the music (`downbeat 0.5 s`)."),
    ("bar", "A keyframe time in bars of the tempo (`at bar 9`)."),
    ("beat", "A keyframe time in beats of the tempo (`at beat 32`)."),
    ("site", "Settings of the show's site (its origin and ground)."),
    ("sampling", "Settings of how formations are sampled into goals."),
    ("spline", "Settings of the trajectories' splines."),
    ("simulation", "Settings of the flight simulation."),
    ("output", "Settings of what the build writes."),
    ("assignment", "Settings of how vehicles are matched to goals (`balance`, `balance_weight`)."),
    ("area", "A viewpoint that is an area of seats rather than one eye."),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_in_si() {
        assert_eq!(quantity_text(12.0, "12", Some("km/h")), "`12 km/h` = **3.333 m/s (speed)**");
        assert_eq!(quantity_text(90.0, "90", Some("°")), "`90°` = **1.571 rad (angle) = 90°**");
        assert_eq!(quantity_text(2.0, "2", Some("min")), "`2 min` = **120 s (time) = 2:00**");
        assert_eq!(quantity_text(3.0, "3", None), "`3` = **3 (plain number)**");
        assert!(quantity_text(3.0, "3", Some("furlong")).contains("not known"));
    }

    #[test]
    fn numbers_keep_four_significant_digits() {
        assert_eq!(num(3.333_333), "3.333");
        assert_eq!(num(31.2), "31.2");
        assert_eq!(num(12.0), "12");
        assert_eq!(num(1234.6), "1235");
        assert_eq!(num(0.001_745_33), "0.001745");
        assert_eq!(num(-0.000_01), "-0.00001");
    }

    #[test]
    fn words_and_comments() {
        let t = "fleet 4 × drone_a";
        assert_eq!(word_at(t, 15), (11, 18));
        assert_eq!(&t[word_at(t, 0).0..word_at(t, 0).1], "fleet");
        assert!(in_comment_or_string("  // a comment at"));
        assert!(in_comment_or_string("  at 3 s \"named at"));
        assert!(!in_comment_or_string("  at 3 s \"named\" at"));
        assert!(keyword_doc("ease").is_some());
        for k in crate::syntax::KEYWORDS {
            assert!(keyword_doc(k).is_some(), "every keyword has a line: {k}");
        }
    }
}
