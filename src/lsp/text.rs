//! An open document's text, and positions in it: the protocol counts a
//! line's characters in UTF-16 code units unless the client negotiated
//! UTF-8 (LSP 3.17's `positionEncoding`); the compiler counts bytes.

use lsp_types::{Position, Range};

/// How the client counts characters within a line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Encoding {
    /// Bytes of UTF-8, when the client offers `utf-8`.
    Utf8,
    /// UTF-16 code units: the protocol's default.
    #[default]
    Utf16,
}

/// An open document: its text, version and where each line starts.
#[derive(Clone, Debug)]
pub struct Doc {
    text: String,
    /// The client's version of the text.
    pub version: i32,
    /// Byte offset of each line's first character.
    lines: Vec<usize>,
}

impl Doc {
    /// A document holding `text`.
    #[must_use]
    pub fn new(text: String, version: i32) -> Doc {
        let lines = line_starts(&text);
        Doc { text, version, lines }
    }

    /// The text.
    #[must_use]
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Replaces the bytes `start..end` (clamped to the text and to
    /// character boundaries) with `new`.
    pub fn edit(&mut self, start: usize, end: usize, new: &str) {
        let start = floor_boundary(&self.text, start.min(self.text.len()));
        let end = floor_boundary(&self.text, end.clamp(start, self.text.len()));
        self.text.replace_range(start..end, new);
        self.lines = line_starts(&self.text);
    }

    /// Replaces the whole text.
    pub fn set(&mut self, text: String) {
        self.lines = line_starts(&text);
        self.text = text;
    }

    /// The byte offset of a protocol position. A line past the end is the
    /// end of the text; a character past the line's end is the line's end
    /// (as the protocol says a client may send).
    #[must_use]
    pub fn offset(&self, pos: Position, enc: Encoding) -> usize {
        let Some(&start) = self.lines.get(pos.line as usize) else { return self.text.len() };
        let end = self.line_end(pos.line as usize);
        let line = &self.text[start..end];
        let want = pos.character as usize;
        match enc {
            Encoding::Utf8 => start + floor_boundary(line, want.min(line.len())),
            Encoding::Utf16 => {
                let mut units = 0;
                for (i, c) in line.char_indices() {
                    // Inside a surrogate pair: the character's start.
                    if units + c.len_utf16() > want {
                        return start + i;
                    }
                    units += c.len_utf16();
                }
                end
            }
        }
    }

    /// The protocol position of a byte offset (clamped to the text).
    #[must_use]
    pub fn position(&self, offset: usize, enc: Encoding) -> Position {
        let offset = floor_boundary(&self.text, offset.min(self.text.len()));
        let line = self.lines.partition_point(|&s| s <= offset).saturating_sub(1);
        let start = self.lines[line];
        let before = &self.text[start..offset];
        let character = match enc {
            Encoding::Utf8 => before.len(),
            Encoding::Utf16 => before.encode_utf16().count(),
        };
        Position { line: to_u32(line), character: to_u32(character) }
    }

    /// The protocol range of a byte range.
    #[must_use]
    pub fn range(&self, start: usize, end: usize, enc: Encoding) -> Range {
        Range { start: self.position(start, enc), end: self.position(end.max(start), enc) }
    }

    /// The byte range of a protocol range.
    #[must_use]
    pub fn span(&self, r: Range, enc: Encoding) -> (usize, usize) {
        let a = self.offset(r.start, enc);
        let b = self.offset(r.end, enc);
        (a.min(b), a.max(b))
    }

    /// How many lines.
    #[must_use]
    pub fn line_count(&self) -> usize {
        self.lines.len()
    }

    /// The end of a line's text (before its line break).
    fn line_end(&self, line: usize) -> usize {
        let next = self.lines.get(line + 1).copied().unwrap_or(self.text.len());
        let start = self.lines.get(line).copied().unwrap_or(next);
        let s = &self.text[start..next];
        if s.ends_with("\r\n") {
            next - 2
        } else if s.ends_with('\n') {
            next - 1
        } else {
            next
        }
    }
}

fn to_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

fn line_starts(text: &str) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(text.match_indices('\n').map(|(i, _)| i + 1));
    v
}

/// The largest character boundary at or below `i`.
#[must_use]
pub fn floor_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pos(line: u32, character: u32) -> Position {
        Position { line, character }
    }

    #[test]
    fn positions_count_utf16_units_or_bytes_as_negotiated() {
        // `×` and `°` are 2 bytes and one UTF-16 unit; `²` too; an emoji is
        // 4 bytes and two units.
        let d = Doc::new("fleet 3 × q\nrotate 90° at (1 m², 😀x)\n".into(), 1);
        let x = d.text().find('x').unwrap_or(0);
        assert_eq!(d.position(x, Encoding::Utf16), pos(1, 23));
        assert_eq!(d.position(x, Encoding::Utf8), pos(1, 27));
        assert_eq!(d.offset(pos(1, 23), Encoding::Utf16), x);
        assert_eq!(d.offset(pos(1, 27), Encoding::Utf8), x);
        let q = d.text().find('q').unwrap_or(0);
        assert_eq!(d.position(q, Encoding::Utf16), pos(0, 10));
        assert_eq!(d.position(q, Encoding::Utf8), pos(0, 11));
        // Inside a character: the character's start; past a line's end: its
        // end; past the last line: the end of the text.
        assert_eq!(d.offset(pos(0, 8), Encoding::Utf8), 6 + 2);
        assert_eq!(d.offset(pos(0, 99), Encoding::Utf16), 11 + 1);
        assert_eq!(d.offset(pos(9, 0), Encoding::Utf16), d.text().len());
        // Half of a surrogate pair: the emoji's start.
        let e = d.text().find('😀').unwrap_or(0);
        assert_eq!(d.offset(pos(1, 22), Encoding::Utf16), e);
        assert_eq!(d.position(e + 2, Encoding::Utf16), d.position(e, Encoding::Utf16));
    }

    #[test]
    fn edits_keep_the_lines() {
        let mut d = Doc::new("a\r\nbc\n".into(), 1);
        assert_eq!(d.offset(pos(0, 5), Encoding::Utf16), 1, "a CRLF line ends before its \\r");
        d.edit(4, 4, "×\n");
        assert_eq!(d.text(), "a\r\nb×\nc\n");
        assert_eq!(d.line_count(), 4);
        assert_eq!(d.position(d.text().len(), Encoding::Utf16), pos(3, 0));
        // The empty line after the last line break.
        assert_eq!(d.offset(pos(3, 0), Encoding::Utf16), d.text().len());
        assert_eq!(d.offset(pos(3, 7), Encoding::Utf8), d.text().len());
        // Out of range and inside a character: clamped, never a panic.
        d.edit(5, 999, "");
        assert_eq!(d.text(), "a\r\nb");
    }
}
