//! Formatting (the `showc fmt` printer) and code actions (the diagnostics'
//! suggestions, as quick fixes).

use std::collections::HashMap;

use lsp_types::{self as lt, CodeAction, CodeActionOrCommand, TextEdit, WorkspaceEdit};

use crate::diag::{Applicability, JsonDiag};
use crate::lsp::Ctx;
use crate::lsp::analysis::{self, file_uri};
use crate::lsp::text::Doc;

/// The whole document as `showc fmt` prints it: one edit, none when it is
/// formatted already, nothing (null) when it does not parse (its syntax
/// errors say why).
#[must_use]
pub fn formatting(c: &Ctx<'_>) -> Option<Vec<TextEdit>> {
    let formatted = crate::syntax::fmt::format_source(c.doc.text()).ok()?;
    if formatted == c.doc.text() {
        return Some(vec![]);
    }
    Some(vec![TextEdit { range: c.doc.range(0, c.doc.text().len(), c.enc), new_text: formatted }])
}

/// The quick fixes of the diagnostics that touch `range`: the front end's,
/// and the last check's when it checked this very text. A diagnostic's
/// machine-applicable edits are one action, marked preferred (applied as
/// is, they clear it); each maybe-incorrect edit is an alternative of its
/// own.
#[must_use]
pub fn code_actions(c: &Ctx<'_>, range: lt::Range, _context: &[lt::Diagnostic]) -> Vec<CodeActionOrCommand> {
    let (from, to) = c.doc.span(range, c.enc);
    let mut out = vec![];
    let a = c.analysis;
    let mut lists: Vec<(&[JsonDiag], &str, &str)> = vec![(&a.diags, &a.name, "showc")];
    if let Some(k) = c.checked.filter(|k| !k.stale && k.version == c.doc.version) {
        lists.push((&k.diags, &k.name, "showc check"));
    }
    for (diags, name, source) in lists {
        for d in diags {
            if d.suggestions.is_empty() || d.file.as_deref() != Some(name) {
                continue;
            }
            let Some(span) = d.span else { continue };
            // Touching: overlapping, or the cursor at either end.
            if span.end < from || span.start > to {
                continue;
            }
            let shown = analysis::to_protocol(std::slice::from_ref(d), name, c.doc, c.enc, source);
            let sure: Vec<_> =
                d.suggestions.iter().filter(|s| s.applicability == Applicability::MachineApplicable).collect();
            if !sure.is_empty() {
                let title = format!("Fix: {}", describe(&sure, c.doc, name));
                out.push(action(c, title, &sure, name, &shown, true));
            }
            for s in d.suggestions.iter().filter(|s| s.applicability == Applicability::MaybeIncorrect) {
                let title = format!("Instead: {} (check that it means what you want)", describe(&[s], c.doc, name));
                out.push(action(c, title, &[s], name, &shown, false));
            }
        }
    }
    out
}

fn action(
    c: &Ctx<'_>,
    title: String,
    edits: &[&crate::diag::JsonSuggestion],
    name: &str,
    diagnostics: &[lt::Diagnostic],
    preferred: bool,
) -> CodeActionOrCommand {
    #[allow(clippy::mutable_key_type)]
    let mut changes: HashMap<lt::Uri, Vec<TextEdit>> = HashMap::new();
    for s in edits {
        let (uri, range) = if s.file == name {
            (c.uri.clone(), c.doc.range(s.span.start, s.span.end, c.enc))
        } else {
            let Some(uri) = file_uri(&s.file) else { continue };
            let Ok(text) = std::fs::read_to_string(&s.file) else { continue };
            (uri, Doc::new(text, 0).range(s.span.start, s.span.end, c.enc))
        };
        changes.entry(uri).or_default().push(TextEdit { range, new_text: s.replacement.clone() });
    }
    CodeActionOrCommand::CodeAction(CodeAction {
        title,
        kind: Some(lt::CodeActionKind::QUICKFIX),
        diagnostics: Some(diagnostics.to_vec()),
        edit: Some(WorkspaceEdit { changes: Some(changes), ..WorkspaceEdit::default() }),
        is_preferred: Some(preferred),
        ..CodeAction::default()
    })
}

/// What the edits do, in a few words: `replace `4 s` with `7 s``,
/// `insert `scale 1.2``.
fn describe(edits: &[&crate::diag::JsonSuggestion], doc: &Doc, name: &str) -> String {
    let words: Vec<String> = edits
        .iter()
        .map(|s| {
            let new = s.replacement.trim();
            let old = if s.file == name { doc.text().get(s.span.start..s.span.end).unwrap_or("").trim() } else { "" };
            match (old.is_empty(), new.is_empty()) {
                (true, _) => format!("insert `{new}`"),
                (false, true) => format!("remove `{old}`"),
                (false, false) => format!("replace `{old}` with `{new}`"),
            }
        })
        .collect();
    words.join(", ")
}
