//! The outline: the file's items, and inside the show its statements with
//! the keyframes in order (a show's timeline at a glance).

use lsp_types::{DocumentSymbol, SymbolKind};

use crate::lsp::Ctx;
use crate::source::Span;
use crate::syntax::ast;

/// The main file's symbols.
#[must_use]
pub fn symbols(c: &Ctx<'_>) -> Vec<DocumentSymbol> {
    let a = c.analysis;
    let Some(module) = a.modules.list.get(a.modules.main) else { return vec![] };
    let sources = &a.compiled.sources;
    let sym = |name: String,
               detail: Option<String>,
               kind: SymbolKind,
               span: Span,
               sel: Span,
               children: Vec<DocumentSymbol>| {
        let (s, e) = a.local(span)?;
        let (ss, se) = a.local(sel).unwrap_or((s, s));
        #[allow(deprecated)]
        Some(DocumentSymbol {
            name: if name.is_empty() { "(unnamed)".into() } else { name },
            detail,
            kind,
            tags: None,
            deprecated: None,
            range: c.doc.range(s, e, c.enc),
            selection_range: c.doc.range(ss, se.max(ss), c.enc),
            children: (!children.is_empty()).then_some(children),
        })
    };
    let line =
        |span: Span| sources.text(span).lines().next().unwrap_or("").trim().trim_end_matches('{').trim().to_string();
    let mut out = vec![];
    for item in &module.ast.items {
        let s = match item {
            ast::Item::Import(i) => sym(line(i.span), None, SymbolKind::NAMESPACE, i.span, i.span, vec![]),
            ast::Item::Vehicle(v) => {
                sym(v.name.name.clone(), Some("vehicle".into()), SymbolKind::STRUCT, v.span, v.name.span, vec![])
            }
            ast::Item::Shape(s) => {
                let params: Vec<String> = s.params.iter().map(|p| p.name.name.clone()).collect();
                sym(
                    s.name.name.clone(),
                    Some(format!("shape({})", params.join(", "))),
                    SymbolKind::FUNCTION,
                    s.span,
                    s.name.span,
                    vec![],
                )
            }
            ast::Item::Let(l) => {
                sym(l.name.name.clone(), Some("let".into()), SymbolKind::CONSTANT, l.span, l.name.span, vec![])
            }
            ast::Item::Show(show) => {
                let children = show
                    .stmts
                    .iter()
                    .filter_map(|st| match st {
                        ast::Stmt::Keyframe(k) => {
                            let count = k.placements.len();
                            let detail = format!("{count} shape{}", if count == 1 { "" } else { "s" });
                            let name = line(k.head).to_string();
                            let name = k.name.as_ref().map_or(name.clone(), |n| {
                                let head = sources.text(k.head).trim();
                                format!("{head} \"{}\"", n.value)
                            });
                            sym(name, Some(detail), SymbolKind::EVENT, k.span, k.head, vec![])
                        }
                        ast::Stmt::Let(l) => sym(
                            l.name.name.clone(),
                            Some("let".into()),
                            SymbolKind::CONSTANT,
                            l.span,
                            l.name.span,
                            vec![],
                        ),
                        ast::Stmt::Viewpoint(v) => {
                            let name = v
                                .name
                                .as_ref()
                                .map_or_else(|| "viewpoint".to_string(), |n| format!("viewpoint {}", n.name));
                            sym(name, v.area.then(|| "area".to_string()), SymbolKind::OBJECT, v.span, v.span, vec![])
                        }
                        ast::Stmt::Fleet { span, .. } => {
                            sym(line(*span), None, SymbolKind::PROPERTY, *span, *span, vec![])
                        }
                        ast::Stmt::Music(m) => sym(line(m.span), None, SymbolKind::FILE, m.span, m.path.span, vec![]),
                        _ => None,
                    })
                    .collect();
                sym(
                    show.title.value.clone(),
                    Some("show".into()),
                    SymbolKind::MODULE,
                    show.span,
                    show.title.span,
                    children,
                )
            }
        };
        out.extend(s);
    }
    out
}
