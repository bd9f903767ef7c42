//! The syntax stage: text to AST (`parse`), and AST back to canonical text
//! (`fmt`). Parsing is a pure function of the text; it never fails, it
//! reports.

pub mod ast;
mod error;
pub mod fmt;
mod parser;

pub use error::ParseError;
pub use parser::parse;

/// The reserved words: none of them can name anything. The grammar's
/// `keyword` rule lists the same words (a test keeps the two equal).
pub const KEYWORDS: &[&str] = &[
    "import",
    "vehicle",
    "shape",
    "show",
    "let",
    "at",
    "after",
    "for",
    "in",
    "if",
    "else",
    "and",
    "or",
    "not",
    "true",
    "false",
    "inf",
    "as",
    "colour",
    "color",
    "rotate",
    "scale",
    "lights",
    "hold",
    "using",
    "ease",
    "dark",
    "spare",
    "weight",
    "fleet",
    "launch",
    "land",
    "frames",
    "viewpoint",
    "park",
    "fov",
];

/// Files larger than this are refused before parsing (a show is a script;
/// large geometry comes from mesh files).
pub const MAX_FILE_BYTES: usize = 8 * 1024 * 1024;

/// How deep brackets may nest. Deeper input is refused before parsing, so
/// that no stage recurses without bound.
pub const MAX_NESTING: usize = 128;

/// How deep an expression's operator tree may be.
pub const MAX_EXPR_DEPTH: usize = 256;
