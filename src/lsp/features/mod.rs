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

/// A standard library module's own comment: the `//` lines that open its
/// source, after its `// expect:` line, without the slashes.
#[must_use]
fn module_doc(src: &str) -> Vec<&str> {
    src.lines()
        .skip_while(|l| l.starts_with("// expect:"))
        .take_while(|l| l.starts_with("//"))
        .map(|l| l.trim_start_matches('/').trim())
        .collect()
}
