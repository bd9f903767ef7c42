//! Placeholder until the formatter lands.
use super::ast;
use crate::source::SourceFile;
/// Formats a file (placeholder: returns it unchanged).
#[must_use]
pub fn format(file: &SourceFile, _ast: &ast::File) -> String {
    file.text.clone()
}
