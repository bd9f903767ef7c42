//! Semantic tokens: what each word of the document is, for the editor's
//! colours. Names come from the index ([`crate::lsp::nav::Index`]: a
//! shape is a function, a vehicle a type, a let a variable, a parameter a
//! parameter), literals and keys from the tree, and a scan of the text
//! adds comments, strings, keywords and operators (so that a file that
//! does not parse is still coloured). Positions are delta-encoded in the
//! negotiated encoding; a token that spans lines is split per line.

use lsp_types::{SemanticToken, SemanticTokenModifier, SemanticTokenType, SemanticTokens, SemanticTokensLegend};

use super::hover::{each_expr, main_module};
use crate::lsp::Ctx;
use crate::lsp::nav::{Index, Kind, Sym};
use crate::lsp::text::{Doc, Encoding};
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind};

/// The token types, in the legend's order.
pub const TYPES: &[&str] = &[
    "keyword",
    "type",
    "function",
    "parameter",
    "variable",
    "property",
    "number",
    "string",
    "comment",
    "operator",
    "macro",
    "namespace",
    "enumMember",
];

/// The token modifiers, in the legend's order (bit `i` is modifier `i`):
/// `unit` marks a number's unit (`km/h` of `12 km/h`).
pub const MODIFIERS: &[&str] = &["declaration", "defaultLibrary", "unit"];

/// A token type's index in the legend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u32)]
pub enum Ty {
    /// `keyword`.
    Keyword = 0,
    /// `type`: a vehicle, a parameter's type.
    Type = 1,
    /// `function`: a shape.
    Function = 2,
    /// `parameter`.
    Parameter = 3,
    /// `variable`: a let, a `for` variable.
    Variable = 4,
    /// `property`: a property key, a named argument, a field.
    Property = 5,
    /// `number`: a number, a unit (with the `unit` modifier), a colour.
    Number = 6,
    /// `string`.
    Str = 7,
    /// `comment`.
    Comment = 8,
    /// `operator`.
    Operator = 9,
    /// `macro`: an intrinsic (`@sphere`).
    Macro = 10,
    /// `namespace`: an import path's modules.
    Namespace = 11,
    /// `enumMember`: an easing or spare mode word.
    EnumMember = 12,
}

/// Modifier bit: a definition.
pub const DECLARATION: u32 = 1;
/// Modifier bit: defined in the standard library.
pub const DEFAULT_LIBRARY: u32 = 2;
/// Modifier bit: a unit.
pub const UNIT: u32 = 4;

/// The token types and modifiers the server uses.
#[must_use]
pub fn legend() -> SemanticTokensLegend {
    SemanticTokensLegend {
        token_types: TYPES.iter().map(|t| SemanticTokenType::new(t)).collect(),
        token_modifiers: MODIFIERS.iter().map(|m| SemanticTokenModifier::new(m)).collect(),
    }
}

/// One token before encoding: local bytes, type, modifiers, and whether it
/// came from the tree (which wins over the scan).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Tok {
    start: usize,
    end: usize,
    ty: Ty,
    mods: u32,
    tree: bool,
}

/// Words that are keywords where they stand, without being reserved.
const CONTEXTUAL: &[&str] = &["music", "tempo", "beats", "meter", "downbeat", "offset", "bar", "beat", "off"];

/// The document's tokens.
#[must_use]
pub fn semantic_tokens(c: &Ctx<'_>) -> SemanticTokens {
    let mut toks = scan(c.doc.text());
    toks.extend(tree_tokens(c));
    SemanticTokens { result_id: None, data: encode(c.doc, c.enc, toks) }
}

fn tree_tokens(c: &Ctx<'_>) -> Vec<Tok> {
    let a = c.analysis;
    let mut out = vec![];
    let push = |span: Span, ty: Ty, mods: u32, out: &mut Vec<Tok>| {
        if let Some((s, e)) = a.local(span)
            && e > s
        {
            out.push(Tok { start: s, end: e, ty, mods, tree: true });
        }
    };
    let Some(m) = main_module(a) else { return out };
    let sources = &a.compiled.sources;
    // Names, by what the index says they are.
    let ix = Index::of(a);
    let mut named_args = vec![];
    each_expr(&m.ast, &mut |e| {
        if let ExprKind::Call { args, .. } = &e.kind {
            named_args.extend(args.iter().filter_map(|x| x.name.as_ref().map(|n| n.span)));
        }
    });
    for o in &ix.occurrences {
        if a.local(o.span).is_none() {
            continue;
        }
        let kind = ix.kind(o.sym, &a.modules.list);
        let ty = if named_args.contains(&o.span) {
            Ty::Property
        } else {
            match kind {
                Kind::Vehicle => Ty::Type,
                Kind::Shape => Ty::Function,
                Kind::Let | Kind::LocalLet | Kind::ForVar => Ty::Variable,
                Kind::Param => Ty::Parameter,
                Kind::Other => Ty::Namespace,
            }
        };
        let def_span = match o.sym {
            Sym::Item(..) => ix.definition(o.sym),
            Sym::Local(s) => Some(s),
        };
        let std =
            def_span.and_then(|s| sources.file_of(s.start)).is_some_and(|f| sources.file(f).name.starts_with("std::"));
        let mods = if o.def { DECLARATION } else { 0 } | if std { DEFAULT_LIBRARY } else { 0 };
        push(o.span, ty, mods, &mut out);
    }
    for span in &named_args {
        push(*span, Ty::Property, 0, &mut out);
    }
    // Literals, intrinsics, fields and module paths.
    each_expr(&m.ast, &mut |e| match &e.kind {
        ExprKind::Quantity { text, unit, .. } => {
            let end = e.span.start.saturating_add(u32::try_from(text.len()).unwrap_or(0)).min(e.span.end);
            push(Span::new(e.span.start, end), Ty::Number, 0, &mut out);
            if let Some((_, u)) = unit {
                push(*u, Ty::Number, UNIT, &mut out);
            }
        }
        ExprKind::Colour(_) => push(e.span, Ty::Number, 0, &mut out),
        ExprKind::Intrinsic(id) => {
            push(Span::new(id.span.start.saturating_sub(1), id.span.end), Ty::Macro, 0, &mut out)
        }
        ExprKind::Field(_, id) => push(id.span, Ty::Property, 0, &mut out),
        ExprKind::Path(p) if p.len() > 1 => {
            for id in &p[..p.len() - 1] {
                push(id.span, Ty::Namespace, 0, &mut out);
            }
        }
        _ => {}
    });
    fn props(b: &ast::PropBlock, f: &mut dyn FnMut(Span)) {
        for p in &b.props {
            f(p.key.span);
            if let ast::PropValue::Block(inner) = &p.value {
                props(inner, f);
            }
        }
    }
    let mut keys = vec![];
    for item in &m.ast.items {
        match item {
            ast::Item::Import(imp) => {
                if let ast::ImportFrom::Path(p) = &imp.from {
                    let modules =
                        if matches!(imp.what, ast::ImportWhat::Single) { p.len().saturating_sub(1) } else { p.len() };
                    for id in &p[..modules] {
                        push(id.span, Ty::Namespace, 0, &mut out);
                    }
                }
            }
            ast::Item::Vehicle(v) => {
                if let Some(base) = &v.base {
                    for id in &base[..base.len().saturating_sub(1)] {
                        push(id.span, Ty::Namespace, 0, &mut out);
                    }
                }
                props(&v.props, &mut |s| keys.push(s));
            }
            ast::Item::Shape(s) => {
                for p in &s.params {
                    if let Some(t) = &p.ty {
                        push(t.span, Ty::Type, 0, &mut out);
                    }
                }
            }
            ast::Item::Let(_) => {}
            ast::Item::Show(show) => {
                for st in &show.stmts {
                    match st {
                        ast::Stmt::Settings { name, props: p, .. } => {
                            push(name.span, Ty::Keyword, 0, &mut out);
                            props(p, &mut |s| keys.push(s));
                        }
                        ast::Stmt::Fleet { vehicle, .. } => {
                            for id in &vehicle[..vehicle.len().saturating_sub(1)] {
                                push(id.span, Ty::Namespace, 0, &mut out);
                            }
                        }
                        ast::Stmt::Viewpoint(v) => {
                            if let Some(n) = &v.name {
                                push(n.span, Ty::Variable, DECLARATION, &mut out);
                            }
                        }
                        ast::Stmt::Keyframe(k) => {
                            for o in &k.options {
                                if let ast::KeyframeOption::Ease(w, _) | ast::KeyframeOption::Spare(w, _) = o {
                                    push(w.span, Ty::EnumMember, 0, &mut out);
                                }
                            }
                        }
                        _ => {}
                    }
                }
            }
        }
    }
    for k in keys {
        push(k, Ty::Property, 0, &mut out);
    }
    out
}

/// Comments, strings, keywords, operators and numbers, from the text alone.
fn scan(text: &str) -> Vec<Tok> {
    let mut out = vec![];
    let tok = |start: usize, end: usize, ty: Ty| Tok { start, end, ty, mods: 0, tree: false };
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < text.len() {
        let Some(ch) = text[i..].chars().next() else { break };
        let n = ch.len_utf8();
        if text[i..].starts_with("//") {
            let end = text[i..].find('\n').map_or(text.len(), |j| i + j);
            let end = if text[..end].ends_with('\r') { end - 1 } else { end };
            out.push(tok(i, end, Ty::Comment));
            i = end.max(i + 2);
        } else if ch == '"' {
            let mut j = i + 1;
            while j < text.len() {
                match bytes[j] {
                    b'\\' => j += 2,
                    b'"' => {
                        j += 1;
                        break;
                    }
                    _ => j += 1,
                }
            }
            let j = crate::lsp::text::floor_boundary(text, j.min(text.len()));
            out.push(tok(i, j, Ty::Str));
            i = j.max(i + 1);
        } else if ch.is_ascii_alphabetic() || ch == '_' {
            let end = text[i..].find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).map_or(text.len(), |j| i + j);
            let word = &text[i..end];
            if crate::syntax::KEYWORDS.contains(&word) || CONTEXTUAL.contains(&word) {
                out.push(tok(i, end, Ty::Keyword));
            }
            i = end;
        } else if ch.is_ascii_digit() {
            let end = text[i..]
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '.'))
                .map_or(text.len(), |j| i + j);
            // `1..8`: a range, not a number `1.`.
            let end = text[i..end].find("..").map_or(end, |j| i + j);
            let digits = text[i..end].find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E');
            out.push(tok(i, digits.map_or(end, |j| i + j), Ty::Number));
            i = end.max(i + 1);
        } else if "+-*/^<>=!×·".contains(ch) || text[i..].starts_with("..") {
            let len = if text[i..].starts_with("..")
                || text[i..].starts_with("==")
                || text[i..].starts_with("!=")
                || text[i..].starts_with("<=")
                || text[i..].starts_with(">=")
            {
                2
            } else {
                n
            };
            out.push(tok(i, i + len, Ty::Operator));
            i += len;
        } else {
            i += n;
        }
    }
    out
}

/// The protocol's encoding: sorted, the tree's tokens over the scan's,
/// split at line ends, each as (delta line, delta start, length, type,
/// modifiers) in the negotiated units.
fn encode(doc: &Doc, enc: Encoding, mut toks: Vec<Tok>) -> Vec<SemanticToken> {
    toks.sort_by_key(|t| (t.start, std::cmp::Reverse(t.tree), std::cmp::Reverse(t.end)));
    let mut kept: Vec<Tok> = vec![];
    for t in toks {
        if t.end <= t.start {
            continue;
        }
        if let Some(last) = kept.last_mut()
            && t.start < last.end
        {
            // A tree token inside a scanned one of the same place (a
            // contextual word used as a name) replaces it.
            if t.tree && !last.tree && t.start == last.start {
                *last = t;
            }
            continue;
        }
        kept.push(t);
    }
    let text = doc.text();
    let mut out = vec![];
    let (mut line, mut col) = (0u32, 0u32);
    for t in kept {
        let mut s = t.start;
        while s < t.end {
            let nl = text[s..t.end].find('\n').map(|j| s + j);
            let e = nl.unwrap_or(t.end);
            let seg_end = if text[s..e].ends_with('\r') { e - 1 } else { e };
            if seg_end > s {
                let p = doc.position(s, enc);
                let len = match enc {
                    Encoding::Utf8 => seg_end - s,
                    Encoding::Utf16 => text[s..seg_end].encode_utf16().count(),
                };
                let delta_line = p.line - line;
                let delta_start = if delta_line == 0 { p.character - col } else { p.character };
                out.push(SemanticToken {
                    delta_line,
                    delta_start,
                    length: u32::try_from(len).unwrap_or(u32::MAX),
                    token_type: t.ty as u32,
                    token_modifiers_bitset: t.mods,
                });
                line = p.line;
                col = p.character;
            }
            s = nl.map_or(t.end, |j| j + 1);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(doc: &Doc, enc: Encoding, data: &[SemanticToken]) -> Vec<(String, u32)> {
        let (mut line, mut col) = (0u32, 0u32);
        data.iter()
            .map(|t| {
                line += t.delta_line;
                col = if t.delta_line == 0 { col + t.delta_start } else { t.delta_start };
                let s = doc.offset(lsp_types::Position { line, character: col }, enc);
                let e = doc.offset(lsp_types::Position { line, character: col + t.length }, enc);
                (doc.text()[s..e].to_string(), t.token_type)
            })
            .collect()
    }

    #[test]
    fn the_scan_finds_comments_strings_keywords_and_operators() {
        let text = "fleet 4 × q // four\nat 2 s \"a\\\"b\" {\n  for i in 0..8 { x }\n}";
        let doc = Doc::new(text.into(), 1);
        for enc in [Encoding::Utf8, Encoding::Utf16] {
            let words = decode(&doc, enc, &encode(&doc, enc, scan(text)));
            let want: Vec<(String, u32)> = [
                ("fleet", Ty::Keyword),
                ("4", Ty::Number),
                ("×", Ty::Operator),
                ("// four", Ty::Comment),
                ("at", Ty::Keyword),
                ("2", Ty::Number),
                ("\"a\\\"b\"", Ty::Str),
                ("for", Ty::Keyword),
                ("in", Ty::Keyword),
                ("0", Ty::Number),
                ("..", Ty::Operator),
                ("8", Ty::Number),
            ]
            .iter()
            .map(|(w, t)| ((*w).to_string(), *t as u32))
            .collect();
            assert_eq!(words, want, "{enc:?}");
        }
    }

    #[test]
    fn multi_line_tokens_are_split_and_trees_win() {
        let text = "a\"x\r\ny\"b";
        let doc = Doc::new(text.into(), 1);
        let toks = vec![
            Tok { start: 1, end: 7, ty: Ty::Str, mods: 0, tree: false },
            Tok { start: 0, end: 1, ty: Ty::Keyword, mods: 0, tree: false },
            Tok { start: 0, end: 1, ty: Ty::Variable, mods: 0, tree: true },
        ];
        let words = decode(&doc, Encoding::Utf16, &encode(&doc, Encoding::Utf16, toks));
        assert_eq!(
            words,
            vec![("a".into(), Ty::Variable as u32), ("\"x".into(), Ty::Str as u32), ("y\"".into(), Ty::Str as u32)]
        );
        assert_eq!(legend().token_types.len(), TYPES.len());
        assert_eq!(TYPES[Ty::EnumMember as usize], "enumMember");
    }
}
