//! The syntax stage: text to AST (`parse`), and AST back to canonical text
//! (`fmt`). Parsing is a pure function of the text; it never fails, it
//! reports.

pub mod ast;
mod error;
pub mod fmt;
mod parser;

pub use error::ParseError;
pub use parser::parse;

/// Files larger than this are refused before parsing (a show is a script;
/// large geometry comes from mesh files).
pub const MAX_FILE_BYTES: usize = 8 * 1024 * 1024;

/// How deep brackets may nest. Deeper input is refused before parsing, so
/// that no stage recurses without bound.
pub const MAX_NESTING: usize = 128;

/// How deep an expression's operator tree may be.
pub const MAX_EXPR_DEPTH: usize = 256;
