//! Errors of the parse stage (`showc::parse::*`).

use miette::Diagnostic;
use thiserror::Error;

use crate::source::Span;

/// Something the parser could not read.
#[derive(Debug, Error, Diagnostic)]
pub enum ParseError {
    /// The text does not follow the grammar.
    #[error("expected {expected}, found {found}")]
    #[diagnostic(code(showc::parse::syntax))]
    Syntax {
        /// What the grammar allows here, in words.
        expected: String,
        /// What is written here, in words.
        found: String,
        /// Where.
        #[label("expected {expected}")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// Bytes that are not UTF-8.
    #[error("the file is not valid UTF-8 text")]
    #[diagnostic(
        code(showc::parse::encoding),
        help("a .show file is UTF-8 text; is this the right file? Re-save it as UTF-8")
    )]
    Encoding {
        /// The first invalid byte.
        #[label("invalid byte here")]
        span: Span,
    },

    /// A file over the size limit.
    // Only the first `limit + 1` bytes are read, so `size` may fall short
    // of the file's real size: the message does not claim it.
    #[error("the file is larger than {limit} bytes, the most the compiler reads")]
    #[diagnostic(
        code(showc::parse::too_large),
        help(
            "a show is a script, not data: generate repeated parts with `for` and parametric shapes, and load large geometry with `mesh(\"file.obj\")`"
        )
    )]
    TooLarge {
        /// The file's size.
        size: usize,
        /// The limit.
        limit: usize,
        /// The start of the file.
        #[label("this file")]
        span: Span,
    },

    /// Brackets nested deeper than the limit.
    #[error("brackets are nested more than {limit} deep")]
    #[diagnostic(code(showc::parse::too_deep), help("split the expression with `let` bindings or shape definitions"))]
    TooDeep {
        /// The limit.
        limit: usize,
        /// The bracket that goes past it.
        #[label("this bracket is {limit} deep")]
        span: Span,
    },

    /// An expression with too many operators in a chain.
    #[error("this expression is too long: more than {limit} operators deep")]
    #[diagnostic(code(showc::parse::too_deep), help("split the expression with `let` bindings"))]
    ExprTooDeep {
        /// The limit.
        limit: usize,
        /// The expression.
        #[label("too deep")]
        span: Span,
    },

    /// A string without its closing quote.
    #[error("this string has no closing quote")]
    #[diagnostic(
        code(showc::parse::unterminated_string),
        help("close the string with `\"` before the end of the line")
    )]
    UnterminatedString {
        /// The opening quote.
        #[label("the string starts here")]
        span: Span,
    },

    /// A block comment without its end.
    #[error("this comment has no closing `*/`")]
    #[diagnostic(code(showc::parse::unterminated_comment), help("close the comment with `*/`"))]
    UnterminatedComment {
        /// The opening `/*`.
        #[label("the comment starts here")]
        span: Span,
    },

    /// A closing bracket with no matching opening one, or the wrong kind.
    #[error("unmatched `{found}`")]
    #[diagnostic(code(showc::parse::unbalanced))]
    Unbalanced {
        /// The bracket.
        found: char,
        /// Where.
        #[label("{label}")]
        span: Span,
        /// What the label says.
        label: String,
        /// What to change.
        #[help]
        help: Option<String>,
    },

    /// A number that is not finite, or does not fit.
    #[error("the number `{text}` is out of range")]
    #[diagnostic(
        code(showc::parse::number),
        help("numbers must be finite and at most about 1.8e308; use a unit prefix (km) for large values")
    )]
    Number {
        /// The literal.
        text: String,
        /// Where.
        #[label("not a finite number")]
        span: Span,
    },

    /// A clause given twice where it may be given once (a viewpoint's
    /// `weight` or `fov`).
    #[error("`{clause}` is given twice in this {what}")]
    #[diagnostic(code(showc::parse::repeated))]
    Repeated {
        /// The clause's keyword.
        clause: &'static str,
        /// What it is a clause of.
        what: &'static str,
        /// The second one.
        #[label("a second `{clause}`")]
        span: Span,
        /// The first one.
        #[label("the first `{clause}`")]
        first: Span,
        /// What to change.
        #[help]
        help: String,
    },

    /// An unknown escape in a string.
    #[error("unknown escape `{text}` in a string")]
    #[diagnostic(code(showc::parse::escape), help("the escapes are \\\" \\\\ \\n \\t and \\u{{hex}}"))]
    Escape {
        /// The escape.
        text: String,
        /// Where.
        #[label("unknown escape")]
        span: Span,
    },
}
