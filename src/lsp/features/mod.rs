//! What the server answers besides diagnostics and names ([`super::nav`]):
//! hover, completion, formatting, code actions, the outline, semantic
//! tokens, inlay hints and code lenses. Each reads a [`Ctx`]: the document,
//! its analysis and the last check.

mod actions;
mod complete;
mod hints;
mod hover;
mod symbols;
mod tokens;

pub use actions::{code_actions, formatting};
pub use complete::completion;
pub use hints::{code_lens, inlay_hints};
pub use hover::hover;
pub use symbols::symbols;
pub use tokens::{legend, semantic_tokens};

#[allow(unused_imports)]
use super::Ctx;
