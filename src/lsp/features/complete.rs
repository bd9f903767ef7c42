//! Completion.

use lsp_types::CompletionItem;

use crate::lsp::Ctx;

/// What may be written at `offset`.
#[must_use]
pub fn completion(_c: &Ctx<'_>, _offset: usize) -> Option<Vec<CompletionItem>> {
    None
}
