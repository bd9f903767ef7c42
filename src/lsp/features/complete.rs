//! Completion. The text may not parse while it is typed, so the context
//! comes from the text around the cursor (the line so far, and which
//! blocks the braces before it opened); the names come from the last
//! analysis' trees (the module's scope, the show's and the shape's locals)
//! and the standard library's sources.

use lsp_types::{
    CompletionItem, CompletionItemKind, Documentation, InsertTextFormat, MarkupContent, MarkupKind, TextEdit,
};

use super::hover::{self, doc_above, doc_comment, in_comment_or_string, keyword_doc, main_module};
use crate::lower::{SETTINGS_BLOCKS, VEHICLE_PROPS};
use crate::lsp::Ctx;
use crate::lsp::analysis::Analysis;
use crate::syntax::ast;
use crate::units::{Dim, parse_unit};

/// The keywords that start an item.
pub const TOP: &[&str] = &["import", "vehicle", "shape", "let", "show"];
/// The statements of a show block.
pub const SHOW: &[&str] =
    &["fleet", "launch", "land", "park", "frames", "viewpoint", "at", "after", "let", "music", "tempo", "beats"];
/// A keyframe head's options.
pub const OPTIONS: &[&str] = &["hold", "using", "ease", "spare", "dark"];
/// What may follow a placed shape.
pub const MODIFIERS: &[&str] = &["at", "rotate", "scale", "colour", "color", "lights off"];
/// The units offered first after a number, in this order (then the rest of
/// the unit table).
const UNITS_FIRST: &[&str] = &["m", "s", "m/s", "deg", "°", "km/h", "m/s²", "Hz", "bpm", "min", "ms", "cm", "kg"];
/// Compound units worth offering whole.
const COMPOUNDS: &[&str] = &["m/s", "m/s²", "m/s³", "km/h", "deg/s", "rad/s", "m²"];

/// Which block the cursor is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Block {
    Top,
    Show,
    Keyframe,
    Shape,
    Vehicle,
    Settings,
    /// A body inside an expression (`for`, `if`): placements in a keyframe,
    /// a value in a shape.
    Inner,
}

/// What may be written at `offset`.
#[must_use]
pub fn completion(c: &Ctx<'_>, offset: usize) -> Option<Vec<CompletionItem>> {
    let text = c.doc.text();
    let offset = crate::lsp::text::floor_boundary(text, offset.min(text.len()));
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let is_word = |ch: char| ch.is_ascii_alphanumeric() || ch == '_';
    let prefix_start =
        text[..offset].char_indices().rev().take_while(|(_, ch)| is_word(*ch)).last().map_or(offset, |(i, _)| i);
    let before = &text[line_start..prefix_start];
    if in_comment_or_string(before) {
        return Some(vec![]);
    }
    // A line being typed may unbalance the file's brackets, and then the
    // front end has no trees to take names from: the names are those of
    // the text with this line blanked (same length, so every offset holds).
    let repaired;
    let c = &match repair(c, line_start) {
        Some(a) => {
            repaired = a;
            Ctx { uri: c.uri, doc: c.doc, analysis: &repaired, enc: c.enc, checked: c.checked }
        }
        None => Ctx { uri: c.uri, doc: c.doc, analysis: c.analysis, enc: c.enc, checked: c.checked },
    };
    let a = c.analysis;
    let trimmed = before.trim_start();
    if let Some(path) = trimmed.strip_prefix("import ") {
        return Some(import_items(a, path.trim_start()));
    }
    if let Some(u) = units_after_number(before) {
        return Some(u);
    }
    if let Some(params) = call_params(c, &text[..prefix_start]) {
        return Some(params);
    }
    let stack = blocks(&text[..line_start]);
    let block = stack.last().copied().unwrap_or(Block::Top);
    let in_keyframe = stack.contains(&Block::Keyframe);
    let words: Vec<&str> = trimmed.split_whitespace().collect();
    let ends_in_space = before.ends_with(char::is_whitespace);
    let mut out = vec![];
    match block {
        Block::Top => match words.first().copied() {
            None => out.extend(keywords(TOP)),
            Some("vehicle") if trimmed.contains(':') => out.extend(names(c, prefix_start, Filter::Vehicles)),
            Some("let") if trimmed.contains('=') => out.extend(names(c, prefix_start, Filter::Values)),
            _ => {}
        },
        Block::Show => match words.first().copied() {
            None => {
                out.extend(keywords(SHOW));
                out.extend(SETTINGS_BLOCKS.iter().map(|s| keyword_item(s, CompletionItemKind::MODULE)));
            }
            Some("fleet") if before.contains('×') || before.contains(" x ") || words.len() >= 3 => {
                out.extend(names(c, prefix_start, Filter::Vehicles));
            }
            Some("at" | "after") if !before.contains('{') => {
                out.extend(keyframe_head(c, prefix_start, &words, ends_in_space));
            }
            Some("let" | "launch" | "land" | "park" | "viewpoint") => {
                out.extend(names(c, prefix_start, Filter::Values));
            }
            _ => {}
        },
        Block::Vehicle => {
            if words.is_empty() {
                out.extend(VEHICLE_PROPS.iter().map(|p| keyword_item(p, CompletionItemKind::PROPERTY)));
            } else {
                out.extend(names(c, prefix_start, Filter::Values));
            }
        }
        Block::Settings => {
            if !words.is_empty() {
                out.extend(names(c, prefix_start, Filter::Values));
            }
        }
        Block::Keyframe | Block::Shape | Block::Inner => {
            let last = words.last().copied();
            if words.is_empty() {
                if block == Block::Shape || (block == Block::Inner && !in_keyframe) {
                    out.extend(keywords(&["let"]));
                }
                out.extend(keywords(&["for", "if"]));
                out.extend(names(c, prefix_start, Filter::Values));
            } else if matches!(last, Some("colour" | "color")) && ends_in_space {
                out.extend(names(c, prefix_start, Filter::Colours));
            } else if matches!(last, Some("lights")) && ends_in_space {
                out.push(keyword_item("off", CompletionItemKind::KEYWORD));
            } else if ends_in_space && placed(before) {
                out.extend(MODIFIERS.iter().map(|m| keyword_item(m, CompletionItemKind::KEYWORD)));
            } else {
                out.extend(names(c, prefix_start, Filter::Values));
            }
        }
    }
    Some(out)
}

/// The analysis of the text with the cursor's line blanked, when the
/// text as it is did not parse and that one does.
fn repair(c: &Ctx<'_>, line_start: usize) -> Option<Analysis> {
    let parsed = |a: &Analysis| {
        main_module(a).is_some_and(|m| !m.ast.items.is_empty())
            && !a.diags.iter().any(|d| d.code.as_deref().is_some_and(|k| k.starts_with("showc::parse::")))
    };
    if parsed(c.analysis) {
        return None;
    }
    let text = c.doc.text();
    let line_end = text[line_start..].find('\n').map_or(text.len(), |i| line_start + i);
    let mut blanked = String::with_capacity(text.len());
    blanked.push_str(&text[..line_start]);
    blanked.extend(std::iter::repeat_n(' ', line_end - line_start));
    blanked.push_str(&text[line_end..]);
    let doc = crate::lsp::text::Doc::new(blanked, c.doc.version);
    let a = crate::lsp::analysis::analyse(c.uri, &doc, &std::sync::Arc::new(crate::lower::FileCache::default()));
    main_module(&a).is_some_and(|m| !m.ast.items.is_empty()).then_some(a)
}

/// Whether the line so far ends with a value a modifier may follow (a
/// call, a name, a quantity), not with an operator or a keyword wanting one.
fn placed(before: &str) -> bool {
    let t = before.trim_end();
    let last_word = t.rsplit(char::is_whitespace).next().unwrap_or("");
    let wants_value = ["at", "rotate", "scale", "colour", "color", "for", "in", "if", "let", "=", "and", "or", "not"];
    if wants_value.contains(&last_word) {
        return false;
    }
    t.ends_with(|ch: char| ch == ')' || ch == ']' || ch.is_ascii_alphanumeric() || ch == '_' || ch == '°')
        && !t.ends_with(|ch: char| "+-*/^<>=,(".contains(ch))
}

fn keyframe_head(c: &Ctx<'_>, at: usize, words: &[&str], ends_in_space: bool) -> Vec<CompletionItem> {
    let last = words.last().copied();
    match last {
        Some("ease") if ends_in_space => ["linear", "in", "out", "in_out"]
            .iter()
            .map(|w| word_item(w, "easing", "how the move into the keyframe is timed"))
            .collect(),
        Some("spare") if ends_in_space => vec![
            word_item("park", "spare mode", "the vehicles not used land at the park layout"),
            word_item("dark", "spare mode", "the vehicles not used fly on unlit"),
        ],
        Some("hold" | "using") if ends_in_space => names(c, at, Filter::Values),
        _ if words.len() == 1 && words[0] == "at" => {
            let mut v = keywords(&["bar", "beat"]);
            v.extend(names(c, at, Filter::Values));
            v
        }
        _ if words.len() >= 2 => keywords(OPTIONS),
        _ => names(c, at, Filter::Values),
    }
}

fn keywords(words: &[&str]) -> Vec<CompletionItem> {
    words.iter().map(|w| keyword_item(w, CompletionItemKind::KEYWORD)).collect()
}

fn markdown(text: String) -> Option<Documentation> {
    (!text.is_empty())
        .then_some(Documentation::MarkupContent(MarkupContent { kind: MarkupKind::Markdown, value: text }))
}

fn keyword_item(word: &str, kind: CompletionItemKind) -> CompletionItem {
    let doc = keyword_doc(word.split(' ').next().unwrap_or(word)).unwrap_or("");
    let detail = match kind {
        CompletionItemKind::PROPERTY => "vehicle property",
        CompletionItemKind::MODULE => "settings block",
        _ => "keyword",
    };
    CompletionItem {
        label: word.to_string(),
        kind: Some(kind),
        detail: Some(detail.into()),
        documentation: markdown(doc.to_string()),
        ..CompletionItem::default()
    }
}

fn word_item(word: &str, detail: &str, doc: &str) -> CompletionItem {
    CompletionItem {
        label: word.to_string(),
        kind: Some(CompletionItemKind::ENUM_MEMBER),
        detail: Some(detail.into()),
        documentation: markdown(doc.to_string()),
        ..CompletionItem::default()
    }
}

/// The blocks open at the end of `text` (braces outside strings and
/// comments), innermost last.
fn blocks(text: &str) -> Vec<Block> {
    let mut stack = vec![];
    let mut stmt_start = 0;
    let mut in_str = false;
    let mut chars = text.char_indices().peekable();
    while let Some((i, ch)) = chars.next() {
        if in_str {
            if ch == '\\' {
                chars.next();
            } else if ch == '"' {
                in_str = false;
            }
            continue;
        }
        match ch {
            '"' => in_str = true,
            '/' if chars.peek().is_some_and(|(_, n)| *n == '/') => {
                while chars.peek().is_some_and(|(_, n)| *n != '\n') {
                    chars.next();
                }
            }
            '\n' => stmt_start = i + 1,
            '{' => {
                let head = text[stmt_start..i].trim();
                let first = head.split(|ch: char| !(ch.is_ascii_alphanumeric() || ch == '_')).next().unwrap_or("");
                let parent = stack.last().copied().unwrap_or(Block::Top);
                let b = match (parent, first) {
                    (Block::Top, "show") => Block::Show,
                    (Block::Top, "shape") => Block::Shape,
                    (Block::Top, "vehicle") => Block::Vehicle,
                    (Block::Show, "at" | "after") => Block::Keyframe,
                    (Block::Show, _) => Block::Settings,
                    (Block::Vehicle | Block::Settings, _) => Block::Settings,
                    _ => Block::Inner,
                };
                stack.push(b);
                stmt_start = i + 1;
            }
            '}' => {
                stack.pop();
                stmt_start = i + 1;
            }
            _ => {}
        }
    }
    stack
}

/// Units, when the cursor follows a number and a space (`10 `), or a unit
/// and `/` (`10 m/`).
fn units_after_number(before: &str) -> Option<Vec<CompletionItem>> {
    let is_number = |w: &str| {
        w.starts_with(|ch: char| ch.is_ascii_digit())
            && w.chars().all(|ch| ch.is_ascii_digit() || ch == '.' || ch == '_' || ch == 'e' || ch == 'E')
    };
    let compound = before.ends_with(['/', '*', '·']);
    let t = if compound {
        before.trim_end_matches(|ch: char| !ch.is_whitespace())
    } else if before.ends_with(' ') {
        before
    } else {
        return None;
    };
    let word = t.trim_end().rsplit(|ch: char| ch.is_whitespace() || "(,[=-+*/".contains(ch)).next().unwrap_or("");
    if !is_number(word) {
        return None;
    }
    let mut names: Vec<&str> = UNITS_FIRST.to_vec();
    for u in crate::units::unit_names().chain(COMPOUNDS.iter().copied()) {
        if !names.contains(&u) {
            names.push(u);
        }
    }
    if compound {
        names.retain(|u| !u.contains('/'));
    }
    Some(
        names
            .iter()
            .enumerate()
            .filter_map(|(i, u)| {
                let (scale, dim) = parse_unit(u).ok()?;
                let (si, word) = hover::si(dim);
                let doc = if dim == Dim::NONE || (scale - 1.0).abs() < 1e-12 {
                    format!("{word}, SI")
                } else {
                    format!("{word}: 1 {u} = {} {si}", hover::num(scale))
                };
                Some(CompletionItem {
                    label: (*u).to_string(),
                    kind: Some(CompletionItemKind::UNIT),
                    detail: Some(word),
                    documentation: markdown(doc),
                    sort_text: Some(format!("{i:03}")),
                    ..CompletionItem::default()
                })
            })
            .collect(),
    )
}

/// Inside a call's parentheses where an argument starts: the parameters of
/// the shape called that are not given yet (`radius: `), then the names a
/// value may use. `None` outside a call, or after `name:` (a value).
fn call_params(c: &Ctx<'_>, before: &str) -> Option<Vec<CompletionItem>> {
    let mut depth = 0usize;
    let mut open = None;
    for (i, ch) in before.char_indices().rev() {
        match ch {
            ')' | ']' => depth += 1,
            '(' | '[' if depth > 0 => depth -= 1,
            '(' => {
                open = Some(i);
                break;
            }
            '[' | '{' | '}' => return None,
            _ => {}
        }
    }
    let open = open?;
    let callee_text = before[..open].trim_end();
    let callee_start = callee_text
        .char_indices()
        .rev()
        .take_while(|(_, ch)| ch.is_ascii_alphanumeric() || *ch == '_' || *ch == ':')
        .last()
        .map_or(callee_text.len(), |(i, _)| i);
    let callee = &callee_text[callee_start..];
    if callee.is_empty() || callee_text[..callee_start].ends_with('@') {
        return None;
    }
    // The arguments so far, split at top-level commas.
    let args = &before[open + 1..];
    let mut segments = vec![String::new()];
    let mut d = 0i32;
    for ch in args.chars() {
        match ch {
            '(' | '[' => d += 1,
            ')' | ']' => d -= 1,
            ',' if d == 0 => {
                segments.push(String::new());
                continue;
            }
            _ => {}
        }
        if let Some(s) = segments.last_mut() {
            s.push(ch);
        }
    }
    let current = segments.last().map(String::as_str).unwrap_or("");
    if current.contains(':') {
        return None;
    }
    let given: Vec<String> =
        segments.iter().filter_map(|s| s.split_once(':').map(|(n, _)| n.trim().to_string())).collect();
    let a = c.analysis;
    let name = callee.rsplit("::").next().unwrap_or(callee);
    let (shape, doc) = find_shape(a, callee, name)?;
    let mut out: Vec<CompletionItem> = shape
        .params
        .iter()
        .filter(|p| !given.contains(&p.name.name))
        .enumerate()
        .map(|(i, p)| {
            let sig = hover::param_text(a, p);
            let mut docs = format!("```show\n{sig}\n```\nparameter of `shape {}`", shape.name.name);
            if !doc.is_empty() {
                docs.push_str("\n\n");
                docs.push_str(&doc);
            }
            CompletionItem {
                label: p.name.name.clone(),
                kind: Some(CompletionItemKind::FIELD),
                detail: Some(sig.strip_prefix(&p.name.name).unwrap_or(&sig).trim_start_matches(':').trim().to_string()),
                documentation: markdown(docs),
                insert_text: Some(format!("{}: ", p.name.name)),
                sort_text: Some(format!("0{i:03}")),
                ..CompletionItem::default()
            }
        })
        .collect();
    out.extend(names(c, before.len(), Filter::Values).into_iter().map(|mut it| {
        it.sort_text = Some(format!("1{}", it.label));
        it
    }));
    Some(out)
}

/// The shape a callee names: in the show's scope, or by its module path
/// (`std::shapes::sphere`), with its doc comment.
fn find_shape<'a>(a: &'a Analysis, callee: &str, name: &str) -> Option<(&'a ast::ShapeDef, String)> {
    let main = main_module(a)?;
    let found = if let Some((module, _)) = callee.rsplit_once("::") {
        let md = a.modules.list.iter().find(|m| m.name == module)?;
        md.ast.items.get(*md.own.get(name)?)
    } else {
        let g = main.scope.get(name)?;
        a.modules.list.get(g.module)?.ast.items.get(g.item)
    };
    let ast::Item::Shape(s) = found? else { return None };
    Some((s, doc_comment(a, s.span)))
}

/// Which names a place takes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Filter {
    /// Shapes, lets, locals: anything but a vehicle.
    Values,
    /// Vehicle types.
    Vehicles,
    /// Lets that hold a colour.
    Colours,
}

/// The names seen at `at` (a byte offset of the main file): the module's
/// scope (its items and imports), the show's lets, the enclosing shape's
/// parameters and lets; then what the standard library has that is not
/// imported, each with the edit that imports it.
fn names(c: &Ctx<'_>, at: usize, filter: Filter) -> Vec<CompletionItem> {
    let a = c.analysis;
    let Some(main) = main_module(a) else { return vec![] };
    let mut out = vec![];
    let mut seen: Vec<String> = vec![];
    for (name, g) in &main.scope {
        let Some(item) = a.modules.list.get(g.module).and_then(|m| m.ast.items.get(g.item)) else { continue };
        let from = a.modules.list.get(g.module).map(|m| m.name.as_str()).unwrap_or("");
        if let Some(it) = item_completion(a, name, item, from, filter) {
            seen.push(name.clone());
            out.push(it);
        }
    }
    // Locals: the show's lets, and the enclosing shape's parameters and
    // body lets.
    let g = a.global(at, at).map_or(0, |s| s.start);
    if filter != Filter::Vehicles {
        for item in &main.ast.items {
            match item {
                ast::Item::Show(s) => {
                    for st in &s.stmts {
                        if let ast::Stmt::Let(l) = st {
                            let value = a.compiled.sources.text(l.value.span).trim().to_string();
                            if filter == Filter::Colours && !matches!(l.value.kind, ast::ExprKind::Colour(_)) {
                                continue;
                            }
                            seen.push(l.name.name.clone());
                            out.push(local(&l.name.name, CompletionItemKind::VARIABLE, format!("let = {value}")));
                        }
                    }
                }
                ast::Item::Shape(s) if s.span.start <= g && g <= s.span.end && filter == Filter::Values => {
                    for p in &s.params {
                        let sig = hover::param_text(a, p);
                        out.push(local(&p.name.name, CompletionItemKind::VARIABLE, format!("parameter {sig}")));
                    }
                    for l in &s.body.lets {
                        let value = a.compiled.sources.text(l.value.span).trim().to_string();
                        out.push(local(&l.name.name, CompletionItemKind::VARIABLE, format!("let = {value}")));
                    }
                }
                _ => {}
            }
        }
    }
    // The standard library's names not imported: offered with their import.
    let import_at = import_position(c);
    for (module, name) in crate::stdlib::all_exports() {
        if seen.iter().any(|s| s == name) {
            continue;
        }
        let Some(src) = crate::stdlib::source(module) else { continue };
        let Some((kind, head, doc)) = stdlib_item(src, name) else { continue };
        let ok = match filter {
            Filter::Values => kind != CompletionItemKind::STRUCT,
            Filter::Vehicles => kind == CompletionItemKind::STRUCT,
            Filter::Colours => kind == CompletionItemKind::COLOR,
        };
        if !ok {
            continue;
        }
        let edit = TextEdit { range: import_at, new_text: format!("import {module}::{name}\n") };
        out.push(CompletionItem {
            label: name.to_string(),
            kind: Some(kind),
            detail: Some(format!("{head} (adds `import {module}::{name}`)")),
            documentation: markdown(doc),
            sort_text: Some(format!("~{name}")),
            additional_text_edits: Some(vec![edit]),
            ..CompletionItem::default()
        });
    }
    out
}

fn local(name: &str, kind: CompletionItemKind, detail: String) -> CompletionItem {
    CompletionItem { label: name.to_string(), kind: Some(kind), detail: Some(detail), ..CompletionItem::default() }
}

/// Where an import is added: after the main file's last import, else at
/// its top.
fn import_position(c: &Ctx<'_>) -> lsp_types::Range {
    let a = c.analysis;
    let end = main_module(a)
        .and_then(|m| {
            m.ast
                .items
                .iter()
                .filter_map(|i| if let ast::Item::Import(imp) = i { Some(imp.span) } else { None })
                .next_back()
        })
        .and_then(|s| a.local(s))
        .map_or(0, |(_, e)| {
            let text = c.doc.text();
            text[e..].find('\n').map_or(text.len(), |i| e + i + 1)
        });
    c.doc.range(end, end, c.enc)
}

/// A standard library item's kind, first line and doc comment, from its
/// module's source.
fn stdlib_item(src: &str, name: &str) -> Option<(CompletionItemKind, String, String)> {
    let mut at = 0;
    for line in src.split_inclusive('\n') {
        for (kw, kind) in [
            ("shape ", CompletionItemKind::FUNCTION),
            ("vehicle ", CompletionItemKind::STRUCT),
            ("let ", CompletionItemKind::CONSTANT),
        ] {
            if let Some(rest) = line.strip_prefix(kw)
                && rest
                    .strip_prefix(name)
                    .is_some_and(|r| r.starts_with(|ch: char| !(ch.is_alphanumeric() || ch == '_')))
            {
                let head = line.trim().trim_end_matches('{').trim().to_string();
                let kind = if kind == CompletionItemKind::CONSTANT && head.contains('#') {
                    CompletionItemKind::COLOR
                } else {
                    kind
                };
                return Some((kind, head, doc_above(src, at)));
            }
        }
        at += line.len();
    }
    None
}

fn item_completion(a: &Analysis, name: &str, item: &ast::Item, from: &str, filter: Filter) -> Option<CompletionItem> {
    let (kind, detail) = match item {
        ast::Item::Shape(s) => (CompletionItemKind::FUNCTION, hover::signature(a, s)),
        ast::Item::Vehicle(_) => (CompletionItemKind::STRUCT, format!("vehicle, from {from}")),
        ast::Item::Let(l) => {
            let value = a.compiled.sources.text(l.value.span).trim().to_string();
            let colour = matches!(l.value.kind, ast::ExprKind::Colour(_));
            (if colour { CompletionItemKind::COLOR } else { CompletionItemKind::CONSTANT }, format!("let = {value}"))
        }
        ast::Item::Import(_) | ast::Item::Show(_) => return None,
    };
    let ok = match filter {
        Filter::Values => kind != CompletionItemKind::STRUCT,
        Filter::Vehicles => kind == CompletionItemKind::STRUCT,
        Filter::Colours => kind == CompletionItemKind::COLOR,
    };
    if !ok {
        return None;
    }
    let mut doc = doc_comment(a, item.span());
    if let ast::Item::Vehicle(v) = item
        && let Some(f) = a.compiled.ir.as_ref().map(|s| &s.fleet).filter(|f| f.vehicle.name == v.name.name)
    {
        doc.push_str("\n\n");
        doc.push_str(&hover::limits(&f.vehicle));
    }
    let is_shape = kind == CompletionItemKind::FUNCTION;
    Some(CompletionItem {
        label: name.to_string(),
        kind: Some(kind),
        detail: Some(detail),
        documentation: markdown(doc.trim().to_string()),
        insert_text: is_shape.then(|| format!("{name}($0)")),
        insert_text_format: is_shape.then_some(InsertTextFormat::SNIPPET),
        ..CompletionItem::default()
    })
}

/// The module and item names after `import `: `std`, then its modules,
/// then a module's items (after `std::shapes::` or inside `{…}`).
fn import_items(a: &Analysis, path: &str) -> Vec<CompletionItem> {
    if let Some((module, _)) = path.split_once("::{") {
        return module_items(a, module.trim());
    }
    let Some(prefix) = path.rfind("::").map(|i| &path[..i]) else {
        return vec![CompletionItem {
            label: "std".into(),
            kind: Some(CompletionItemKind::MODULE),
            detail: Some("the standard library".into()),
            ..CompletionItem::default()
        }];
    };
    let modules = crate::stdlib::module_names();
    if modules.contains(&prefix) {
        let mut v = module_items(a, prefix);
        v.push(CompletionItem {
            label: "*".into(),
            kind: Some(CompletionItemKind::MODULE),
            detail: Some(format!("every name of {prefix}")),
            ..CompletionItem::default()
        });
        return v;
    }
    modules
        .iter()
        .filter_map(|m| {
            let rest = m.strip_prefix(prefix)?.strip_prefix("::")?;
            let src = crate::stdlib::source(m).unwrap_or("");
            // The module's own comment: its second line on (after `// expect:`).
            let doc = super::module_doc(src);
            Some(CompletionItem {
                label: rest.to_string(),
                kind: Some(CompletionItemKind::MODULE),
                detail: Some((*m).to_string()),
                documentation: markdown(doc.join("\n")),
                ..CompletionItem::default()
            })
        })
        .collect()
}

fn module_items(_a: &Analysis, module: &str) -> Vec<CompletionItem> {
    let Some(src) = crate::stdlib::source(module) else { return vec![] };
    crate::stdlib::all_exports()
        .into_iter()
        .filter(|(m, _)| *m == module)
        .filter_map(|(_, name)| {
            let (kind, head, doc) = stdlib_item(src, name)?;
            Some(CompletionItem {
                label: name.to_string(),
                kind: Some(kind),
                detail: Some(head),
                documentation: markdown(doc),
                ..CompletionItem::default()
            })
        })
        .collect()
}

/// Every word completion may offer as a keyword has a line of help.
#[cfg(test)]
fn documented() -> bool {
    TOP.iter().chain(SHOW).chain(OPTIONS).all(|w| super::hover::KEYWORD_DOCS.iter().any(|(k, _)| k == w))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_follow_the_braces() {
        let t =
            "shape s() { @point() }\nshow \"T\" {\n  site { origin { latitude 1 } }\n  at 3 s {\n    for i in 0..2 {\n";
        assert_eq!(blocks(t), vec![Block::Show, Block::Keyframe, Block::Inner]);
        assert_eq!(blocks("vehicle v {\n"), vec![Block::Vehicle]);
        assert_eq!(blocks("show \"a { b\" {\n // {\n"), vec![Block::Show]);
        assert_eq!(blocks("show \"T\" {\n at 1 s {\n }\n"), vec![Block::Show]);
    }

    #[test]
    fn units_follow_numbers_only() {
        let labels = |b: &str| units_after_number(b).map(|v| v.into_iter().map(|i| i.label).collect::<Vec<_>>());
        let after = labels("    hold 10 ").unwrap_or_default();
        assert_eq!(after.first().map(String::as_str), Some("m"));
        for u in ["s", "m/s", "deg", "km/h", "°"] {
            assert!(after.iter().any(|x| x == u), "{u} in {after:?}");
        }
        let per = labels("  max_speed 10 m/").unwrap_or_default();
        assert!(per.iter().any(|x| x == "s") && !per.iter().any(|x| x.contains('/')), "{per:?}");
        assert_eq!(labels("  fleet 10"), None);
        assert_eq!(labels("  let ten "), None);
        assert!(labels("(0 m, 10 ").is_some());
    }

    #[test]
    fn modifiers_after_a_placement() {
        assert!(placed("    sphere(radius: 2 m) "));
        assert!(placed("    ring "));
        assert!(!placed("    sphere(radius: 2 m) at "));
        assert!(!placed("    a + "));
        assert!(documented());
    }

    #[test]
    fn stdlib_items_with_their_docs() {
        let src = crate::stdlib::source("std::shapes").unwrap_or("");
        let (kind, head, doc) =
            stdlib_item(src, "sphere").unwrap_or((CompletionItemKind::TEXT, String::new(), String::new()));
        assert_eq!(kind, CompletionItemKind::FUNCTION);
        assert!(head.starts_with("shape sphere(radius"), "{head}");
        assert_eq!(doc, "A ball.");
        let colors = crate::stdlib::source("std::colors").unwrap_or("");
        assert_eq!(stdlib_item(colors, "red").map(|x| x.0), Some(CompletionItemKind::COLOR));
    }
}
