//! Semantic tokens.

use lsp_types::{SemanticTokens, SemanticTokensLegend};

use crate::lsp::Ctx;

/// The token types and modifiers the server uses.
#[must_use]
pub fn legend() -> SemanticTokensLegend {
    SemanticTokensLegend { token_types: vec![], token_modifiers: vec![] }
}

/// The document's tokens.
#[must_use]
pub fn semantic_tokens(_c: &Ctx<'_>) -> SemanticTokens {
    SemanticTokens::default()
}
