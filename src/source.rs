//! Source files and spans: every file of a compilation lives in one
//! `SourceMap`, each at its own range of a shared offset space, so that a
//! span alone says which file it points into (as rustc's source map does).

use std::sync::Arc;

use miette::{MietteSpanContents, SourceCode, SourceSpan, SpanContents};
use serde::{Deserialize, Serialize};

/// A byte range in the shared offset space of a [`SourceMap`].
///
/// It is written as `{start, end}`, except while the pass cache
/// ([`spans::Table`]) writes or reads an entry: then a span of the show
/// is its place in the show's table of spans, so that an entry made before
/// an edit that only moved text is read back at the new offsets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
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

/// How a span is written outside the cache: its two offsets.
#[derive(Serialize, Deserialize)]
#[serde(rename = "Span")]
struct Offsets {
    start: u32,
    end: u32,
}

impl Serialize for Span {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match spans::written(*self) {
            Some(w) => w.serialize(s),
            None => Offsets { start: self.start, end: self.end }.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Span {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        if spans::reading() {
            let w = spans::Written::deserialize(d)?;
            spans::read(w).map_err(serde::de::Error::custom)
        } else {
            let o = Offsets::deserialize(d)?;
            Ok(Span { start: o.start, end: o.end })
        }
    }
}

pub mod spans {
    //! Spans as the pass cache writes them: a span of the show by its place
    //! in the show's table (every span its IR holds, in the order they are
    //! serialised), any other by its offsets. While a [`Table`] is in use
    //! on a thread (`Table::writing`, `Table::reading`), [`super::Span`]'s
    //! serde goes through it; at any other time it is plain.

    use std::cell::RefCell;
    use std::collections::HashMap;

    use serde::{Deserialize, Serialize};

    use super::Span;

    /// A span as the cache writes it.
    #[derive(Serialize, Deserialize)]
    pub enum Written {
        /// The show's span at this place of its table.
        Show(u32),
        /// A span the show's IR does not hold, by its offsets.
        Other(u32, u32),
    }

    /// The spans of a show, in order, and the place of each.
    #[derive(Clone, Debug, Default, PartialEq, Eq)]
    pub struct Table {
        spans: Vec<Span>,
        place: HashMap<Span, u32>,
    }

    enum Mode {
        /// Recording: every new span joins the table (the key of an IR).
        Grow(Table),
        /// Writing against a fixed table; `other`: a span outside it was
        /// written.
        Write { table: Table, other: bool },
        /// Reading: places are read into this table's spans.
        Read { table: Table, bad: bool },
    }

    thread_local! {
        static MODE: RefCell<Option<Mode>> = const { RefCell::new(None) };
    }

    /// Runs `f` with `mode` in force on this thread, and gives it back.
    fn with_mode<T>(mode: Mode, f: impl FnOnce() -> T) -> (T, Mode) {
        let before = MODE.with(|m| m.borrow_mut().replace(mode));
        let out = f();
        let mode = MODE.with(|m| std::mem::replace(&mut *m.borrow_mut(), before));
        // The mode set above is there unless `f` replaced it, which only
        // this module does, and always gives back.
        (out, mode.unwrap_or(Mode::Grow(Table::default())))
    }

    impl Table {
        /// Runs `f` (which serialises an IR), collecting every span it
        /// writes into a new table, each written as its place.
        pub fn record<T>(f: impl FnOnce() -> T) -> (T, Table) {
            match with_mode(Mode::Grow(Table::default()), f) {
                (out, Mode::Grow(t)) => (out, t),
                (out, _) => (out, Table::default()),
            }
        }

        /// Runs `f` (which serialises a pass's result) writing the spans of
        /// this table by their place; `true` with it when a span outside the
        /// table was written (by its offsets).
        pub fn writing<T>(&self, f: impl FnOnce() -> T) -> (T, bool) {
            match with_mode(Mode::Write { table: self.clone(), other: false }, f) {
                (out, Mode::Write { other, .. }) => (out, other),
                (out, _) => (out, true),
            }
        }

        /// Runs `f` (which deserialises what [`Table::writing`] wrote
        /// against another table of the same length) reading each place as
        /// this table's span there; `false` with it when a place is outside
        /// the table.
        pub fn reading<T>(&self, f: impl FnOnce() -> T) -> (T, bool) {
            match with_mode(Mode::Read { table: self.clone(), bad: false }, f) {
                (out, Mode::Read { bad, .. }) => (out, !bad),
                (out, _) => (out, false),
            }
        }

        /// The table of its first `n` spans: the table
        /// [`Table::record`] had made when it had recorded `n` (see
        /// [`recorded`]).
        #[must_use]
        pub fn prefix(&self, n: usize) -> Table {
            let spans: Vec<Span> = self.spans.iter().take(n).copied().collect();
            let place = self.place.iter().filter(|&(_, &p)| (p as usize) < n).map(|(&s, &p)| (s, p)).collect();
            Table { spans, place }
        }

        /// The spans, in order.
        #[must_use]
        pub fn spans(&self) -> &[Span] {
            &self.spans
        }

        /// How many spans.
        #[must_use]
        pub fn len(&self) -> usize {
            self.spans.len()
        }

        /// Whether it has none.
        #[must_use]
        pub fn is_empty(&self) -> bool {
            self.spans.is_empty()
        }

        /// The order of the spans' ends among each other (each start and
        /// end by its rank among all of them, ties equal): what a pass can
        /// tell of spans besides which is which, since passes never see the
        /// text. Two tables with the same shape put the same spans in the
        /// same order.
        #[must_use]
        pub fn shape(&self) -> Vec<(u32, u32)> {
            let mut ends: Vec<u32> = self.spans.iter().flat_map(|s| [s.start, s.end]).collect();
            ends.sort_unstable();
            ends.dedup();
            let rank = |x: u32| u32::try_from(ends.partition_point(|&e| e < x)).unwrap_or(u32::MAX);
            self.spans.iter().map(|s| (rank(s.start), rank(s.end))).collect()
        }

        fn place(&mut self, s: Span, grow: bool) -> Option<u32> {
            if let Some(&p) = self.place.get(&s) {
                return Some(p);
            }
            if !grow {
                return None;
            }
            let p = u32::try_from(self.spans.len()).ok()?;
            self.spans.push(s);
            self.place.insert(s, p);
            Some(p)
        }
    }

    /// How `s` is written now: `None` outside the cache.
    pub(super) fn written(s: Span) -> Option<Written> {
        MODE.with(|m| match m.borrow_mut().as_mut() {
            None | Some(Mode::Read { .. }) => None,
            Some(Mode::Grow(t)) => Some(t.place(s, true).map_or(Written::Other(s.start, s.end), Written::Show)),
            Some(Mode::Write { table, other }) => Some(match table.place(s, false) {
                Some(p) => Written::Show(p),
                None => {
                    *other = true;
                    Written::Other(s.start, s.end)
                }
            }),
        })
    }

    /// How many spans the table being recorded on this thread holds so far
    /// (0 when none is).
    #[must_use]
    pub fn recorded() -> usize {
        MODE.with(|m| match m.borrow().as_ref() {
            Some(Mode::Grow(t)) => t.len(),
            _ => 0,
        })
    }

    /// Whether spans are read as the cache wrote them.
    pub(super) fn reading() -> bool {
        MODE.with(|m| matches!(m.borrow().as_ref(), Some(Mode::Read { .. })))
    }

    /// The span `w` stands for.
    pub(super) fn read(w: Written) -> Result<Span, &'static str> {
        MODE.with(|m| match (m.borrow_mut().as_mut(), w) {
            (_, Written::Other(start, end)) => Ok(Span { start, end }),
            (Some(Mode::Read { table, bad }), Written::Show(p)) => {
                table.spans.get(p as usize).copied().ok_or_else(|| {
                    *bad = true;
                    "a span's place is outside the table"
                })
            }
            (_, Written::Show(_)) => Err("a span's place read outside the cache"),
        })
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
