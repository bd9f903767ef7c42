//! Comments: the grammar skips them, so the AST holds none; the formatter
//! finds them again with this scanner.
//!
//! The scanner reads text the way the grammar's `COMMENT` and `string`
//! rules do: `// ...` runs to the end of the line, `/* ... */` does not
//! nest, and comment markers inside a string literal (`"..."`, with
//! backslash escapes) are not comments.

/// The two kinds of comment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommentKind {
    /// `// ...` to the end of the line.
    Line,
    /// `/* ... */`, possibly over several lines.
    Block,
}

/// One comment of a file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Comment {
    /// Which kind.
    pub kind: CommentKind,
    /// Local byte offset of its first byte (the `/`).
    pub start: usize,
    /// Local byte offset just past it. A line comment ends before its
    /// newline and before any white space at the end of its line.
    pub end: usize,
    /// Its text, markers included (`// note`, `/* note */`), as
    /// `text[start..end]`.
    pub text: String,
    /// Whether code precedes it on the line where it starts (a trailing
    /// comment, as in `frames 2 Hz // goal`). Other comments do not count
    /// as code.
    pub trailing: bool,
}

/// Every comment of `text`, in order. An unterminated block comment runs
/// to the end of the text (the parser reports it).
#[must_use]
pub fn scan(text: &str) -> Vec<Comment> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    // Whether the current line has code before the current position.
    let mut code_on_line = false;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => {
                code_on_line = false;
                i += 1;
            }
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                let start = i;
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                let end = start + text[start..i].trim_end().len();
                out.push(Comment {
                    kind: CommentKind::Line,
                    start,
                    end,
                    text: text[start..end].to_string(),
                    trailing: code_on_line,
                });
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                let start = i;
                i += 2;
                loop {
                    if i >= bytes.len() {
                        break;
                    }
                    if bytes[i] == b'*' && bytes.get(i + 1) == Some(&b'/') {
                        i += 2;
                        break;
                    }
                    i += 1;
                }
                let end = i.min(bytes.len());
                let body = &text[start..end];
                out.push(Comment {
                    kind: CommentKind::Block,
                    start,
                    end,
                    text: body.to_string(),
                    trailing: code_on_line,
                });
                // After a comment that spans lines, the line it ends on
                // has no code yet.
                if body.contains('\n') {
                    code_on_line = false;
                }
            }
            b'"' => {
                code_on_line = true;
                i += 1;
                while i < bytes.len() {
                    match bytes[i] {
                        b'\\' => i += 2,
                        b'"' => {
                            i += 1;
                            break;
                        }
                        b'\n' => break,
                        _ => i += 1,
                    }
                }
            }
            b' ' | b'\t' | b'\r' => i += 1,
            // A byte order mark is white space to the grammar.
            _ if bytes[i..].starts_with("\u{FEFF}".as_bytes()) => i += 3,
            _ => {
                code_on_line = true;
                i += 1;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texts(s: &str) -> Vec<(String, bool)> {
        scan(s).into_iter().map(|c| (c.text, c.trailing)).collect()
    }

    #[test]
    fn finds_line_and_block_comments() {
        let s = "// head\nlet a = 1 // tail  \n/* own */ /* too */ let b = 2 /* t */\n";
        assert_eq!(
            texts(s),
            vec![
                ("// head".into(), false),
                ("// tail".into(), true),
                ("/* own */".into(), false),
                ("/* too */".into(), false),
                ("/* t */".into(), true),
            ]
        );
        for c in scan(s) {
            assert_eq!(&s[c.start..c.end], c.text);
        }
    }

    #[test]
    fn skips_strings_and_units() {
        let s = "show \"a // not /* a comment\\\" // still\" { frames 2 m/s } // yes";
        assert_eq!(texts(s), vec![("// yes".into(), true)]);
    }

    #[test]
    fn multi_line_block_comments() {
        let s = "a /* one\ntwo */ // three\n/* four";
        let c = scan(s);
        assert_eq!(c.len(), 3);
        assert!(c[0].trailing);
        assert!(!c[1].trailing, "only a comment precedes it on its line");
        assert_eq!(c[2].text, "/* four");
        assert_eq!(c[2].end, s.len());
    }
}
