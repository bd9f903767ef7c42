//! Inlay hints and code lenses.

use lsp_types::{CodeLens, InlayHint, Range};

use crate::lsp::Ctx;

/// The hints in `range`.
#[must_use]
pub fn inlay_hints(_c: &Ctx<'_>, _range: Range) -> Vec<InlayHint> {
    vec![]
}

/// The document's lenses.
#[must_use]
pub fn code_lens(_c: &Ctx<'_>) -> Vec<CodeLens> {
    vec![]
}
