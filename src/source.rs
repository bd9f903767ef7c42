//! Source files and spans: every file of a compilation lives in one
//! `SourceMap`, each at its own range of a shared offset space, so that a
//! span alone says which file it points into (as rustc's source map does).

use std::sync::Arc;

use miette::{MietteSpanContents, SourceCode, SourceSpan, SpanContents};
use serde::{Deserialize, Serialize};

/// A byte range in the shared offset space of a [`SourceMap`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Span {
    /// First byte, inclusive.
    pub start: u32,
    /// Last byte, exclusive.
    pub end: u32,
}

impl Span {
    /// A span from `start` to `end` (global offsets).
    #[must_use]
    pub fn new(start: u32, end: u32) -> Self {
        Self { start, end }
    }

    /// The smallest span covering both.
    #[must_use]
    pub fn to(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }

    /// Length in bytes.
    #[must_use]
    pub fn len(self) -> u32 {
        self.end - self.start
    }

    /// Whether the span covers no byte.
    #[must_use]
    pub fn is_empty(self) -> bool {
        self.end <= self.start
    }
}

impl From<Span> for SourceSpan {
    fn from(s: Span) -> Self {
        SourceSpan::new((s.start as usize).into(), s.len() as usize)
    }
}

/// Identifies one file of a [`SourceMap`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct FileId(pub u32);

/// One source file.
#[derive(Debug)]
pub struct SourceFile {
    /// How the file is named in diagnostics (a path, or `std::shapes`).
    pub name: String,
    /// Its text.
    pub text: String,
    /// Offset of its first byte in the shared space.
    pub base: u32,
    /// Byte offsets (local) of the start of every line.
    line_starts: Vec<u32>,
    /// The text as diagnostics show it, if it differs: control characters
    /// (a NUL of binary data, the ESC of a terminal sequence) replaced by
    /// `?`, byte for byte, so that spans stay valid and a snippet cannot
    /// write raw control codes to the terminal.
    shown: Option<String>,
}

impl SourceFile {
    /// The global span of a local byte range.
    #[must_use]
    pub fn span(&self, start: usize, end: usize) -> Span {
        // Files are limited in size (see `syntax::MAX_FILE_BYTES`), so the
        // casts cannot truncate.
        #[allow(clippy::cast_possible_truncation)]
        Span::new(self.base + start as u32, self.base + end as u32)
    }

    /// 1-based line and column (in characters) of a local byte offset.
    #[must_use]
    pub fn line_col(&self, local: usize) -> (usize, usize) {
        let local = local.min(self.text.len());
        #[allow(clippy::cast_possible_truncation)]
        let line = match self.line_starts.binary_search(&(local as u32)) {
            Ok(i) => i,
            Err(i) => i - 1,
        };
        let start = self.line_starts[line] as usize;
        let mut end = local;
        while !self.text.is_char_boundary(end) {
            end -= 1;
        }
        let col = self.text[start..end].chars().count() + 1;
        (line + 1, col)
    }
}

/// All files of one compilation.
#[derive(Debug, Default)]
pub struct SourceMap {
    files: Vec<SourceFile>,
}

impl SourceMap {
    /// An empty map.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a file and returns its id. A gap of one byte separates files so
    /// that an empty span at the end of a file still belongs to it.
    pub fn add(&mut self, name: impl Into<String>, text: String) -> FileId {
        let base = self.files.last().map_or(0, |f| f.base + f.text.len() as u32 + 1);
        let mut line_starts = vec![0];
        for (i, b) in text.bytes().enumerate() {
            if b == b'\n' {
                #[allow(clippy::cast_possible_truncation)]
                line_starts.push(i as u32 + 1);
            }
        }
        #[allow(clippy::cast_possible_truncation)]
        let id = FileId(self.files.len() as u32);
        let control = |c: char| c.is_ascii_control() && !matches!(c, '\t' | '\n' | '\r');
        let shown = text.contains(control).then(|| text.replace(control, "?"));
        self.files.push(SourceFile { name: name.into(), text, base, line_starts, shown });
        id
    }

    /// The file with this id.
    #[must_use]
    pub fn file(&self, id: FileId) -> &SourceFile {
        &self.files[id.0 as usize]
    }

    /// All files, in the order they were added.
    pub fn files(&self) -> impl Iterator<Item = (FileId, &SourceFile)> {
        #[allow(clippy::cast_possible_truncation)]
        self.files.iter().enumerate().map(|(i, f)| (FileId(i as u32), f))
    }

    /// The file a global offset falls in.
    #[must_use]
    pub fn file_of(&self, offset: u32) -> Option<FileId> {
        let i = self.files.partition_point(|f| f.base <= offset);
        #[allow(clippy::cast_possible_truncation)]
        (i > 0).then(|| FileId(i as u32 - 1))
    }

    /// The text a span covers (empty if the span is not in one file).
    #[must_use]
    pub fn text(&self, span: Span) -> &str {
        let Some(id) = self.file_of(span.start) else {
            return "";
        };
        let f = self.file(id);
        let s = (span.start - f.base) as usize;
        let e = (span.end - f.base) as usize;
        f.text.get(s..e.min(f.text.len())).unwrap_or("")
    }

    /// Where a span starts: file, local byte range, 1-based line and column.
    #[must_use]
    pub fn locate(&self, span: Span) -> Option<Location<'_>> {
        let id = self.file_of(span.start)?;
        let f = self.file(id);
        let start = (span.start - f.base) as usize;
        let end = ((span.end.max(span.start) - f.base) as usize).min(f.text.len());
        let (line, column) = f.line_col(start);
        Some(Location { file: &f.name, start, end, line, column })
    }
}

/// A span resolved to a file and a position in it.
#[derive(Debug, Clone, Copy)]
pub struct Location<'a> {
    /// The file's name.
    pub file: &'a str,
    /// Local start byte.
    pub start: usize,
    /// Local end byte.
    pub end: usize,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub column: usize,
}

/// A shared source map that miette can read spans from, whichever file
/// they point into.
#[derive(Debug, Clone)]
pub struct Sources(pub Arc<SourceMap>);

impl SourceCode for Sources {
    fn read_span<'a>(
        &'a self,
        span: &SourceSpan,
        context_lines_before: usize,
        context_lines_after: usize,
    ) -> Result<Box<dyn SpanContents<'a> + 'a>, miette::MietteError> {
        #[allow(clippy::cast_possible_truncation)]
        let offset = span.offset() as u32;
        let id = self.0.file_of(offset).ok_or(miette::MietteError::OutOfBounds)?;
        let f = self.0.file(id);
        let local = SourceSpan::new(((offset - f.base) as usize).into(), span.len());
        let text = f.shown.as_deref().unwrap_or(&f.text);
        let inner = text.read_span(&local, context_lines_before, context_lines_after)?;
        let global = SourceSpan::new((inner.span().offset() + f.base as usize).into(), inner.span().len());
        // miette counts this column (the one of `file:line:column`) in
        // bytes; count it in characters, as the JSON form does.
        let column = if context_lines_before == 0 { f.line_col(local.offset()).1 - 1 } else { inner.column() };
        Ok(Box::new(MietteSpanContents::new_named(
            f.name.clone(),
            inner.data(),
            global,
            inner.line(),
            column,
            inner.line_count(),
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_find_their_file_and_position() {
        let mut map = SourceMap::new();
        let a = map.add("a.show", "ab\ncd".into());
        let b = map.add("b.show", "é x\n\ny".into());
        let fb = map.file(b);
        assert_eq!(map.file_of(map.file(a).base + 4), Some(a));
        assert_eq!(map.file_of(fb.base), Some(b));
        // "x" is after a two-byte character: column 3 in characters.
        let loc = map.locate(fb.span(3, 4)).unwrap();
        assert_eq!((loc.line, loc.column, loc.start), (1, 3, 3));
        let loc = map.locate(fb.span(6, 7)).unwrap();
        assert_eq!((loc.line, loc.column), (3, 1));
        assert_eq!(map.text(fb.span(3, 4)), "x");
    }
}
