//! Hover.

use lsp_types::Hover;

use crate::lsp::Ctx;

/// What the cursor at `offset` is.
#[must_use]
pub fn hover(_c: &Ctx<'_>, _offset: usize) -> Option<Hover> {
    None
}
