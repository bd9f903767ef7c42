//! Placeholder until the formatter lands.
use super::ast;
use crate::source::SourceFile;
/// Formats a file (placeholder: returns it unchanged).
#[must_use]
pub fn format(file: &SourceFile, _ast: &ast::File) -> String {
    file.text.clone()
}
/// Placeholder.
pub fn format_source(text: &str) -> Result<String, Vec<super::ParseError>> {
    Ok(text.to_string())
}
/// Placeholder.
#[must_use]
pub fn comment_texts(_text: &str) -> Vec<String> {
    vec![]
}
