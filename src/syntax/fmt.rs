//! `showc fmt`: prints a parsed file back as canonical text, keeping every comment.
//!
//! The formatter builds a small layout document from the AST (text, spaces,
//! line breaks that a group may take or not, indentation) and prints it in
//! the manner of Wadler's "prettier printer": a group is printed on one line
//! when it fits in [`MAX_WIDTH`] columns, else its breaks are taken. Only
//! bracketed lists (call arguments, vectors, lists, parameters, import
//! lists) and the bodies of `if` and `for` ever break; everything else has
//! a fixed layout:
//!
//! - 4-space indentation; one item, statement, property, `let` or placement
//!   per line; a blank line between top-level items (except between
//!   consecutive `import`s or consecutive `let`s, which keep the user's
//!   grouping); inside blocks, a run of blank lines becomes one.
//! - A broken list has one element per line and a trailing comma.
//! - The body of a shape is always broken; the body of an `if` or a `for`
//!   stays on one line (`{ value }`) when it has no `let`, no comment that
//!   forces a break, and fits.
//! - Canonical spelling: `×` in `fleet`, `*` for multiplication, `color`,
//!   quantities as written with one space before the unit (none before
//!   `°`), strings re-escaped.
//!
//! Comments are not in the AST, so they are found again in the text
//! ([`comments::scan`]) and placed by position: each comment is
//! printed just before the first token that follows it in the source.
//! A comment that had code before it on its line (a trailing comment) stays
//! at the end of the line it follows; any other comment gets a line of its
//! own. A `//` comment always ends its line, so it never swallows code.

use self::comments::CommentKind;
use super::ast::{
    Arg, Body, Expr, ExprKind, File, Ident, Import, ImportFrom, ImportName, ImportWhat, Item, Keyframe, KeyframeOption,
    Let, Modifier, Param, Placement, Prop, PropBlock, PropValue, ShapeDef, ShowDef, Stmt, TimeAnchor, UnOp, VehicleDef,
};
use super::{ParseError, parse};
use crate::source::{SourceFile, SourceMap, Span};

pub mod comments;

/// The column limit: a bracketed list that would make its line longer than
/// this is broken, one element per line.
pub const MAX_WIDTH: usize = 100;

/// Spaces per level of indentation.
const INDENT: usize = 4;

/// Parses `text` as a one-file show and formats it. Refuses (returns the
/// parse errors) when the text does not parse cleanly: a file with errors
/// is never rewritten.
///
/// # Errors
///
/// The parser's diagnostics, when there is at least one.
pub fn format_source(text: &str) -> Result<String, Vec<ParseError>> {
    let mut map = SourceMap::new();
    let id = map.add("<fmt>", text.to_string());
    format_file(map.file(id))
}

/// Parses `file` and formats it; refuses when the parser reports anything.
///
/// # Errors
///
/// The parser's diagnostics, when there is at least one.
pub fn format_file(file: &SourceFile) -> Result<String, Vec<ParseError>> {
    let (ast, errors) = parse(file);
    if errors.is_empty() { Ok(format(file, &ast)) } else { Err(errors) }
}

/// Prints `ast`, parsed from `file` without errors, as canonical text. The
/// comments come from `file`'s text. The result ends with one newline, or
/// is empty for a file with neither items nor comments.
///
/// The AST must come from a clean parse of `file` (see [`format_file`]):
/// spans locate the comments, and an `ExprKind::Error` node is printed as
/// `<error>`, which does not parse.
#[must_use]
pub fn format(file: &SourceFile, ast: &File) -> String {
    let mut f = Formatter::new(file);
    let doc = f.file(ast);
    let out = render(&doc);
    let out = out.trim_matches(|c: char| c == '\n' || c == ' ');
    if out.is_empty() { String::new() } else { format!("{out}\n") }
}

/// The text of every comment of `text`, in order (markers included; a `//`
/// comment without the white space that ends its line). Formatting keeps
/// this sequence unchanged.
#[must_use]
pub fn comment_texts(text: &str) -> Vec<String> {
    comments::scan(text).into_iter().map(|c| c.text).collect()
}

// ---------------------------------------------------------------- layout

/// A layout document.
#[derive(Debug)]
enum Doc {
    /// Code, printed as is (never contains a newline).
    Text(String),
    /// One space before the next text on the line, if any.
    Space,
    /// A space on one line, a newline when the group breaks.
    Line,
    /// Nothing on one line, a newline when the group breaks.
    SoftLine,
    /// Always a newline; breaks every group around it.
    HardLine,
    /// Text printed only when the group breaks (a trailing comma).
    IfBreak(&'static str),
    /// A comment, placed by the printer (see `Printer::comment`).
    Comment {
        /// The comment, markers included.
        text: String,
        /// Whether it ends its line (a `//` comment or a multi-line one).
        ends_line: bool,
        /// Whether it may stay after the code on the current line.
        trailing: bool,
    },
    /// Its content, with newlines one level deeper.
    Indent(Box<Doc>),
    /// Printed flat if it fits, else broken; the flag says it must break.
    Group(Box<Doc>, bool),
    /// A sequence.
    Concat(Vec<Doc>),
}

fn t(s: impl Into<String>) -> Doc {
    Doc::Text(s.into())
}

fn cat(parts: Vec<Doc>) -> Doc {
    Doc::Concat(parts)
}

fn indent(d: Doc) -> Doc {
    Doc::Indent(Box::new(d))
}

fn group(d: Doc) -> Doc {
    let breaks = must_break(&d);
    Doc::Group(Box::new(d), breaks)
}

/// Whether a document cannot be printed on one line.
fn must_break(d: &Doc) -> bool {
    match d {
        Doc::HardLine => true,
        Doc::Comment { ends_line, .. } => *ends_line,
        Doc::Group(_, b) => *b,
        Doc::Indent(x) => must_break(x),
        Doc::Concat(v) => v.iter().any(must_break),
        Doc::Text(_) | Doc::Space | Doc::Line | Doc::SoftLine | Doc::IfBreak(_) => false,
    }
}

/// Width in columns (characters).
fn cols(s: &str) -> usize {
    s.chars().count()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Flat,
    Break,
}

type Cmd<'d> = (usize, Mode, &'d Doc);

/// Whether `first`, printed flat, and what follows it up to the next
/// newline fit in `width` columns.
fn fits(first: Cmd<'_>, rest: &[Cmd<'_>], width: usize) -> bool {
    let mut width = isize::try_from(width).unwrap_or(isize::MAX);
    let mut rest_i = rest.len();
    let mut cmds = vec![first];
    loop {
        if width < 0 {
            return false;
        }
        let (ind, mode, d) = match cmds.pop() {
            Some(c) => c,
            None if rest_i == 0 => return true,
            None => {
                rest_i -= 1;
                rest[rest_i]
            }
        };
        let sub = |w: &mut isize, s: &str| *w -= isize::try_from(cols(s)).unwrap_or(isize::MAX);
        match d {
            Doc::Text(s) => sub(&mut width, s),
            Doc::Space => width -= 1,
            Doc::Line if mode == Mode::Break => return true,
            Doc::Line => width -= 1,
            Doc::SoftLine if mode == Mode::Break => return true,
            Doc::SoftLine => {}
            Doc::HardLine => return true,
            Doc::IfBreak(s) => {
                if mode == Mode::Break {
                    sub(&mut width, s);
                }
            }
            Doc::Comment { text, ends_line, .. } => {
                width -= 1;
                sub(&mut width, text.lines().next().unwrap_or(""));
                if *ends_line {
                    return width >= 0;
                }
            }
            Doc::Indent(x) => cmds.push((ind + INDENT, mode, x)),
            Doc::Group(x, breaks) => cmds.push((ind, if *breaks { Mode::Break } else { mode }, x)),
            Doc::Concat(v) => cmds.extend(v.iter().rev().map(|x| (ind, mode, x))),
        }
    }
}

/// Prints a document.
fn render(doc: &Doc) -> String {
    let mut p = Printer::default();
    let mut stack: Vec<Cmd<'_>> = vec![(0, Mode::Break, doc)];
    while let Some((ind, mode, d)) = stack.pop() {
        match d {
            Doc::Text(s) => p.text(s, ind),
            Doc::Space => p.pending_space = true,
            Doc::Line | Doc::SoftLine | Doc::HardLine if mode == Mode::Break => p.newline(ind),
            Doc::HardLine => p.newline(ind),
            Doc::Line => p.pending_space = true,
            Doc::SoftLine => {}
            Doc::IfBreak(s) => {
                if mode == Mode::Break {
                    p.text(s, ind);
                }
            }
            Doc::Comment { text, ends_line, trailing } => p.comment(text, *ends_line, *trailing, ind),
            Doc::Indent(x) => stack.push((ind + INDENT, mode, x)),
            Doc::Group(x, breaks) => {
                let m = if *breaks {
                    Mode::Break
                } else if mode == Mode::Flat {
                    Mode::Flat
                } else {
                    let room = MAX_WIDTH.saturating_sub(p.next_col(ind));
                    if fits((ind, Mode::Flat, x), &stack, room) { Mode::Flat } else { Mode::Break }
                };
                stack.push((ind, m, x));
            }
            Doc::Concat(v) => stack.extend(v.iter().rev().map(|x| (ind, mode, x))),
        }
    }
    p.out
}

/// The output and where printing stands in it.
#[derive(Default)]
struct Printer {
    out: String,
    /// Column of the end of `out` (characters).
    col: usize,
    /// Indentation owed to the current line (written before its first text).
    pending_indent: Option<usize>,
    /// Whether code (not a comment) is on the current line.
    code_on_line: bool,
    /// Whether anything is on the current line.
    content_on_line: bool,
    /// A `//` comment ended the line: the next text starts a new one.
    need_newline: bool,
    /// A space is owed before the next text.
    pending_space: bool,
}

impl Printer {
    fn newline(&mut self, ind: usize) {
        let kept = self.out.trim_end_matches(' ').len();
        self.out.truncate(kept);
        if !self.out.is_empty() {
            self.out.push('\n');
        }
        self.col = 0;
        self.pending_indent = Some(ind);
        self.code_on_line = false;
        self.content_on_line = false;
        self.need_newline = false;
        self.pending_space = false;
    }

    /// The column the next text would start at.
    fn next_col(&self, ind: usize) -> usize {
        if self.need_newline {
            ind + INDENT
        } else if let Some(n) = self.pending_indent {
            n
        } else {
            self.col + usize::from(self.pending_space)
        }
    }

    fn write_indent(&mut self) {
        if let Some(n) = self.pending_indent.take() {
            self.out.extend(std::iter::repeat_n(' ', n));
            self.col = n;
        }
    }

    fn push(&mut self, s: &str) {
        self.out.push_str(s);
        match s.rfind('\n') {
            Some(k) => self.col = cols(&s[k + 1..]),
            None => self.col += cols(s),
        }
        self.content_on_line = true;
    }

    fn text(&mut self, s: &str, ind: usize) {
        if s.is_empty() {
            return;
        }
        if self.need_newline {
            // The rest of a construct a `//` comment interrupted: continue
            // it one level deeper.
            self.newline(ind + INDENT);
        }
        self.write_indent();
        if self.pending_space && self.content_on_line && !s.starts_with([')', ']', ',']) {
            self.out.push(' ');
            self.col += 1;
        }
        self.pending_space = false;
        self.push(s);
        self.code_on_line = true;
    }

    /// A trailing comment stays after the code on the current line; any
    /// other comment gets a line of its own. Whatever follows a comment that
    /// ends its line starts a new line.
    fn comment(&mut self, text: &str, ends_line: bool, trailing: bool, ind: usize) {
        let multi_line = text.contains('\n');
        if trailing && self.code_on_line && !self.need_newline {
            let after_open = self.out.ends_with('(') || self.out.ends_with('[');
            if ends_line || self.pending_space || !after_open {
                self.out.push(' ');
                self.col += 1;
            }
            self.pending_space = false;
            self.push(text);
            if multi_line {
                self.code_on_line = false;
            }
            if ends_line && !multi_line {
                self.need_newline = true;
            } else {
                self.pending_space = true;
            }
        } else {
            if self.content_on_line {
                self.newline(ind + INDENT);
            }
            self.write_indent();
            self.pending_space = false;
            self.push(text);
            self.code_on_line = false;
            self.need_newline = true;
        }
    }
}

// ---------------------------------------------------------------- comments

/// A comment at global offsets.
#[derive(Clone, Debug)]
struct Cmt {
    start: u32,
    end: u32,
    text: String,
    /// A `//` comment, or a block comment over several lines: nothing can
    /// follow it on its line (the second only by this formatter's choice).
    ends_line: bool,
    trailing: bool,
}

fn comment_doc(c: Cmt, trailing: bool) -> Doc {
    Doc::Comment { text: c.text, ends_line: c.ends_line, trailing }
}

/// How a block of lines is laid out.
#[derive(Clone, Copy, PartialEq, Eq)]
enum BlockKind {
    /// Always one element per line (shows, property blocks, keyframes,
    /// shape bodies, bodies with `let`s).
    Lines,
    /// `{ value }` on one line if it fits (`if` and `for` bodies).
    Inline,
}

/// The brackets of a list.
struct Brackets {
    /// Where the opening bracket is, when comments may precede it.
    open_pos: Option<u32>,
    open: &'static str,
    /// Where the closing bracket is.
    close_pos: u32,
    close: &'static str,
    /// Whether a comma follows the last element even on one line (`(a,)`).
    always_comma: bool,
}

/// An element of a body.
enum BodyElem<'a> {
    Let(&'a Let),
    Value(&'a Expr),
}

impl BodyElem<'_> {
    fn span(&self) -> Span {
        match self {
            BodyElem::Let(l) => l.span,
            BodyElem::Value(e) => e.span,
        }
    }
}

/// Builds the document of one file; hands out its comments in order.
struct Formatter<'a> {
    text: &'a str,
    base: u32,
    comments: Vec<Cmt>,
    /// The first comment not yet placed.
    next: usize,
}

fn path_text(p: &[Ident]) -> String {
    p.iter().map(|i| i.name.as_str()).collect::<Vec<_>>().join("::")
}

/// A string literal with its value re-escaped.
fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push_str(&format!("\\u{{{:x}}}", u32::from(c))),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\n')
}

const BOM: &[u8] = "\u{FEFF}".as_bytes();

impl<'a> Formatter<'a> {
    fn new(file: &'a SourceFile) -> Self {
        let base = file.base;
        let global = |l: usize| base.saturating_add(u32::try_from(l).unwrap_or(u32::MAX));
        let comments = comments::scan(&file.text)
            .into_iter()
            .map(|c| Cmt {
                start: global(c.start),
                end: global(c.end),
                ends_line: c.kind == CommentKind::Line || c.text.contains('\n'),
                text: c.text,
                trailing: c.trailing,
            })
            .collect();
        Self { text: &file.text, base, comments, next: 0 }
    }

    fn local(&self, pos: u32) -> usize {
        (pos.saturating_sub(self.base) as usize).min(self.text.len())
    }

    fn global(&self, local: usize) -> u32 {
        self.base.saturating_add(u32::try_from(local).unwrap_or(u32::MAX))
    }

    /// The offset of the first code at or after `pos`, past white space and
    /// comments: where the next token is.
    fn next_code(&self, pos: u32) -> u32 {
        let b = self.text.as_bytes();
        let mut i = self.local(pos);
        while i < b.len() {
            if is_space(b[i]) {
                i += 1;
            } else if b[i..].starts_with(BOM) {
                i += BOM.len();
            } else if b[i..].starts_with(b"//") {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            } else if b[i..].starts_with(b"/*") {
                i = self.text[i + 2..].find("*/").map_or(b.len(), |k| i + 2 + k + 2);
            } else {
                break;
            }
        }
        self.global(i)
    }

    /// The end of the last token of `span` (a parser span may include the
    /// white space and comments after its last token).
    fn code_end(&self, span: Span) -> u32 {
        let b = self.text.as_bytes();
        let lo = self.local(span.start);
        let mut e = self.local(span.end);
        loop {
            while e > lo && is_space(b[e - 1]) {
                e -= 1;
            }
            let at = self.global(e);
            match self.comments.binary_search_by_key(&at, |c| c.end) {
                Ok(k) if self.comments[k].start >= span.start && e > lo => {
                    e = self.local(self.comments[k].start);
                }
                _ => break,
            }
        }
        self.global(e)
    }

    /// Whether a blank line separates `a` from `b` in the source.
    fn blank(&self, a: u32, b: u32) -> bool {
        let (a, b) = (self.local(a), self.local(b));
        a < b && self.text.as_bytes()[a..b].iter().filter(|&&c| c == b'\n').count() >= 2
    }

    /// The next comment, if it starts before `anchor`.
    fn take_before(&mut self, anchor: u32) -> Option<Cmt> {
        let c = self.comments.get(self.next).filter(|c| c.start < anchor)?.clone();
        self.next += 1;
        Some(c)
    }

    /// The trailing comments before `anchor` that stay on the current line.
    fn take_trailing(&mut self, anchor: u32) -> Vec<Doc> {
        let mut out = vec![];
        while let Some(c) = self.comments.get(self.next) {
            if c.start >= anchor || !c.trailing {
                break;
            }
            let ends_line = c.ends_line;
            let c = c.clone();
            self.next += 1;
            out.push(comment_doc(c, true));
            if ends_line {
                break;
            }
        }
        out
    }

    /// `end`, or the end of the last comment placed if that is later.
    fn after_taken(&self, end: u32) -> u32 {
        self.next.checked_sub(1).and_then(|i| self.comments.get(i)).map_or(end, |c| c.end.max(end))
    }

    /// Every comment before `anchor`, where the printer finds them (inside
    /// a line of code).
    fn inline(&mut self, anchor: u32) -> Doc {
        let mut out = vec![];
        let mut line_ended = false;
        while let Some(c) = self.take_before(anchor) {
            let ends_line = c.ends_line;
            let trailing = c.trailing && !line_ended;
            out.push(comment_doc(c, trailing));
            line_ended |= ends_line;
        }
        cat(out)
    }

    /// `prefix`, the comments before `anchor`, then the code.
    fn at(&mut self, anchor: u32, code: Doc) -> Doc {
        cat(vec![self.inline(anchor), code])
    }

    /// A keyword or operator that follows `prev_end` in the source.
    fn token_after(&mut self, prev_end: u32, s: &str) -> Doc {
        let pos = self.next_code(prev_end);
        self.at(pos, t(s))
    }

    // ------------------------------------------------------------ blocks

    /// `{ ... }`: one element per line, with the comments between them. An
    /// `Inline` block's breaks belong to the caller's group.
    fn block<T>(
        &mut self,
        open: u32,
        items: &[T],
        span: impl Fn(&T) -> Span,
        print: impl Fn(&mut Self, &T) -> Doc,
        close: u32,
        kind: BlockKind,
    ) -> Doc {
        let head = self.at(open, t("{"));
        let first = items.first().map_or(close, |i| span(i).start);
        let mut inner = self.take_trailing(first);
        let mut prev_end = open.saturating_add(1);
        let mut placed = 0usize;
        let sep = |placed: usize, blank: bool| -> Vec<Doc> {
            if placed == 0 {
                vec![if kind == BlockKind::Inline { Doc::Line } else { Doc::HardLine }]
            } else if blank {
                vec![Doc::HardLine, Doc::HardLine]
            } else {
                vec![Doc::HardLine]
            }
        };
        for (i, item) in items.iter().enumerate() {
            let s = span(item).start;
            while let Some(c) = self.take_before(s) {
                inner.extend(sep(placed, self.blank(prev_end, c.start)));
                prev_end = c.end;
                inner.push(comment_doc(c, false));
                placed += 1;
            }
            inner.extend(sep(placed, self.blank(prev_end, s)));
            inner.push(print(self, item));
            placed += 1;
            prev_end = self.code_end(span(item));
            let next = items.get(i + 1).map_or(close, |n| span(n).start);
            inner.extend(self.take_trailing(next));
            prev_end = self.after_taken(prev_end);
        }
        while let Some(c) = self.take_before(close) {
            inner.extend(sep(placed, self.blank(prev_end, c.start)));
            prev_end = c.end;
            inner.push(comment_doc(c, false));
            placed += 1;
        }
        if inner.is_empty() {
            return cat(vec![head, t("}")]);
        }
        let tail = if kind == BlockKind::Inline && placed > 0 { Doc::Line } else { Doc::HardLine };
        cat(vec![head, indent(cat(inner)), tail, t("}")])
    }

    /// A bracketed, comma-separated list that breaks one element per line.
    fn list<T>(
        &mut self,
        br: &Brackets,
        items: &[T],
        start: impl Fn(&T) -> u32,
        print: impl Fn(&mut Self, &T) -> Doc,
    ) -> Doc {
        let mut parts = vec![];
        if let Some(p) = br.open_pos {
            parts.push(self.inline(p));
        }
        parts.push(t(br.open));
        let mut inner = vec![];
        for (i, item) in items.iter().enumerate() {
            let s = start(item);
            inner.extend(self.take_trailing(s));
            inner.push(if i == 0 { Doc::SoftLine } else { Doc::Line });
            while let Some(c) = self.take_before(s) {
                inner.push(comment_doc(c, false));
                inner.push(Doc::HardLine);
            }
            inner.push(print(self, item));
            if i + 1 < items.len() || br.always_comma {
                inner.push(t(","));
            } else {
                inner.push(Doc::IfBreak(","));
            }
        }
        inner.extend(self.take_trailing(br.close_pos));
        while let Some(c) = self.take_before(br.close_pos) {
            inner.push(Doc::HardLine);
            inner.push(comment_doc(c, false));
        }
        parts.push(indent(cat(inner)));
        parts.push(Doc::SoftLine);
        parts.push(t(br.close));
        group(cat(parts))
    }

    // ------------------------------------------------------------ items

    fn file(&mut self, ast: &File) -> Doc {
        let mut parts = vec![];
        let mut prev_end: Option<u32> = None;
        let mut prev_item: Option<&Item> = None;
        let sep = |parts: &mut Vec<Doc>, prev_end: Option<u32>, blank: bool| {
            if prev_end.is_some() {
                parts.push(Doc::HardLine);
                if blank {
                    parts.push(Doc::HardLine);
                }
            }
        };
        for (i, item) in ast.items.iter().enumerate() {
            let start = item.span().start;
            // A blank line between items, unless both are imports or both
            // are `let`s (then the user's grouping stays).
            let mut forced = prev_item.is_some_and(|p| {
                !matches!((p, item), (Item::Import(_), Item::Import(_)) | (Item::Let(_), Item::Let(_)))
            });
            while let Some(c) = self.take_before(start) {
                sep(&mut parts, prev_end, forced || prev_end.is_some_and(|p| self.blank(p, c.start)));
                forced = false;
                prev_end = Some(c.end);
                parts.push(comment_doc(c, false));
            }
            sep(&mut parts, prev_end, forced || prev_end.is_some_and(|p| self.blank(p, start)));
            parts.push(self.item(item));
            prev_end = Some(self.code_end(item.span()));
            let next = ast.items.get(i + 1).map_or(u32::MAX, |n| n.span().start);
            parts.extend(self.take_trailing(next));
            prev_end = prev_end.map(|p| self.after_taken(p));
            prev_item = Some(item);
        }
        while let Some(c) = self.take_before(u32::MAX) {
            sep(&mut parts, prev_end, prev_end.is_some_and(|p| self.blank(p, c.start)));
            prev_end = Some(c.end);
            parts.push(comment_doc(c, false));
        }
        cat(parts)
    }

    fn item(&mut self, item: &Item) -> Doc {
        match item {
            Item::Import(i) => self.import(i),
            Item::Vehicle(v) => self.vehicle(v),
            Item::Shape(s) => self.shape(s),
            Item::Let(l) => self.let_(l),
            Item::Show(s) => self.show(s),
        }
    }

    fn ident(&mut self, id: &Ident) -> Doc {
        self.at(id.span.start, t(&id.name))
    }

    fn path(&mut self, p: &[Ident]) -> Doc {
        let start = p.first().map_or(0, |i| i.span.start);
        self.at(start, t(path_text(p)))
    }

    fn import(&mut self, i: &Import) -> Doc {
        let mut parts = vec![t("import"), Doc::Space];
        let from_end = match &i.from {
            ImportFrom::Path(p) => {
                parts.push(self.path(p));
                p.last().map_or(i.span.start, |x| x.span.end)
            }
            ImportFrom::File(s) => {
                parts.push(self.at(s.span.start, t(quote(&s.value))));
                s.span.end
            }
        };
        match &i.what {
            ImportWhat::Single => {}
            ImportWhat::Glob(span) => {
                parts.push(self.token_after(from_end, "::"));
                parts.push(self.at(span.start, t("*")));
            }
            ImportWhat::List(names) => {
                let colons = self.next_code(from_end);
                parts.push(self.at(colons, t("::")));
                let br = Brackets {
                    open_pos: Some(self.next_code(colons.saturating_add(2))),
                    open: "{",
                    close_pos: self.code_end(i.span).saturating_sub(1),
                    close: "}",
                    always_comma: false,
                };
                parts.push(self.list(&br, names, |n| n.name.span.start, Self::import_name));
            }
        }
        cat(parts)
    }

    fn import_name(&mut self, n: &ImportName) -> Doc {
        let mut parts = vec![self.ident(&n.name)];
        if let Some(a) = &n.alias {
            parts.push(Doc::Space);
            parts.push(self.token_after(n.name.span.end, "as"));
            parts.push(Doc::Space);
            parts.push(self.ident(a));
        }
        cat(parts)
    }

    fn vehicle(&mut self, v: &VehicleDef) -> Doc {
        let mut parts = vec![t("vehicle"), Doc::Space, self.ident(&v.name)];
        if let Some(base) = &v.base {
            parts.push(self.token_after(v.name.span.end, ":"));
            parts.push(Doc::Space);
            parts.push(self.path(base));
        }
        parts.push(Doc::Space);
        parts.push(self.prop_block(&v.props));
        cat(parts)
    }

    fn prop_block(&mut self, b: &PropBlock) -> Doc {
        let close = self.code_end(b.span).saturating_sub(1);
        self.block(b.span.start, &b.props, |p| p.span, Self::prop, close, BlockKind::Lines)
    }

    fn prop(&mut self, p: &Prop) -> Doc {
        let key = self.ident(&p.key);
        let value = match &p.value {
            PropValue::Expr(e) => self.expr(e),
            PropValue::Block(b) => self.prop_block(b),
        };
        cat(vec![key, Doc::Space, value])
    }

    fn shape(&mut self, s: &ShapeDef) -> Doc {
        let name = self.ident(&s.name);
        let close = self.code_end(Span::new(s.span.start, s.body.span.start)).saturating_sub(1);
        let br = Brackets {
            open_pos: Some(self.next_code(s.name.span.end)),
            open: "(",
            close_pos: close,
            close: ")",
            always_comma: false,
        };
        let params = self.list(&br, &s.params, |p| p.span.start, Self::param);
        let body = self.body(&s.body, BlockKind::Lines);
        cat(vec![t("shape"), Doc::Space, name, params, Doc::Space, body])
    }

    fn param(&mut self, p: &Param) -> Doc {
        let mut parts = vec![self.ident(&p.name)];
        let mut end = p.name.span.end;
        if let Some(ty) = &p.ty {
            parts.push(self.token_after(end, ":"));
            parts.push(Doc::Space);
            parts.push(self.ident(ty));
            end = ty.span.end;
        }
        if let Some(d) = &p.default {
            parts.push(Doc::Space);
            parts.push(self.token_after(end, "="));
            parts.push(Doc::Space);
            parts.push(self.expr(d));
        }
        cat(parts)
    }

    fn body(&mut self, b: &Body, kind: BlockKind) -> Doc {
        let mut elems: Vec<BodyElem<'_>> = b.lets.iter().map(BodyElem::Let).collect();
        elems.push(BodyElem::Value(&b.value));
        let kind = if b.lets.is_empty() { kind } else { BlockKind::Lines };
        let close = self.code_end(b.span).saturating_sub(1);
        let print = |f: &mut Self, e: &BodyElem<'_>| match e {
            BodyElem::Let(l) => f.let_(l),
            BodyElem::Value(v) => f.expr(v),
        };
        self.block(b.span.start, &elems, BodyElem::span, print, close, kind)
    }

    fn let_(&mut self, l: &Let) -> Doc {
        let name = self.ident(&l.name);
        let eq = self.token_after(l.name.span.end, "=");
        let value = self.expr(&l.value);
        cat(vec![t("let"), Doc::Space, name, Doc::Space, eq, Doc::Space, value])
    }

    fn show(&mut self, s: &ShowDef) -> Doc {
        let title = self.at(s.title.span.start, t(quote(&s.title.value)));
        let open = self.next_code(s.title.span.end);
        let close = self.code_end(s.span).saturating_sub(1);
        let body = self.block(open, &s.stmts, Stmt::span, Self::stmt, close, BlockKind::Lines);
        cat(vec![t("show"), Doc::Space, title, Doc::Space, body])
    }

    // ------------------------------------------------------------ statements

    /// `keyword value` for statements such as `launch`.
    fn keyword_expr(&mut self, kw: &str, e: &Expr) -> Doc {
        cat(vec![t(kw), Doc::Space, self.expr(e)])
    }

    fn stmt(&mut self, s: &Stmt) -> Doc {
        match s {
            Stmt::Fleet { count, vehicle, .. } => {
                let n = self.expr(count);
                let times = self.token_after(count.span.end, "×");
                let v = self.path(vehicle);
                cat(vec![t("fleet"), Doc::Space, n, Doc::Space, times, Doc::Space, v])
            }
            Stmt::Launch { layout, .. } => self.keyword_expr("launch", layout),
            Stmt::Park { layout, .. } => self.keyword_expr("park", layout),
            Stmt::Frames { rate, .. } => self.keyword_expr("frames", rate),
            Stmt::Land { layout, span } => match layout {
                None => t("land"),
                Some(e) => {
                    let at = self.token_after(span.start.saturating_add(4), "at");
                    let e = self.expr(e);
                    cat(vec![t("land"), Doc::Space, at, Doc::Space, e])
                }
            },
            Stmt::Viewpoint(v) => {
                let mut parts = vec![t("viewpoint")];
                let mut end = v.span.start.saturating_add(9);
                if let Some(n) = &v.name {
                    parts.push(Doc::Space);
                    parts.push(self.ident(n));
                    end = n.span.end;
                }
                parts.push(Doc::Space);
                parts.push(self.token_after(end, if v.area { "area" } else { "at" }));
                parts.push(Doc::Space);
                parts.push(self.expr(&v.position));
                // The clauses as written, in any order.
                let mut clauses: Vec<(&str, &Expr)> = [
                    ("weight", v.weight.as_ref()),
                    ("fov", v.fov.as_ref()),
                    ("share", v.share.as_ref()),
                    ("eye", v.eye.as_ref()),
                    ("spacing", v.spacing.as_ref()),
                    ("density", v.density.as_ref()),
                ]
                .into_iter()
                .filter_map(|(k, e)| e.map(|e| (k, e)))
                .collect();
                clauses.sort_by_key(|(_, e)| e.span.start);
                let mut end = v.position.span.end;
                for (k, e) in clauses {
                    parts.push(Doc::Space);
                    parts.push(self.token_after(end, k));
                    parts.push(Doc::Space);
                    parts.push(self.expr(e));
                    end = e.span.end;
                }
                cat(parts)
            }
            Stmt::Music(m) => {
                let mut parts = vec![t("music"), Doc::Space, self.at(m.path.span.start, t(quote(&m.path.value)))];
                if let Some(e) = &m.offset {
                    parts.push(Doc::Space);
                    parts.push(self.token_after(m.path.span.end, "offset"));
                    parts.push(Doc::Space);
                    parts.push(self.expr(e));
                }
                cat(parts)
            }
            Stmt::Tempo(tempo) => self.tempo(tempo),
            Stmt::Let(l) => self.let_(l),
            Stmt::Keyframe(k) => self.keyframe(k),
            Stmt::Settings { name, props, .. } => cat(vec![self.ident(name), Doc::Space, self.prop_block(props)]),
        }
    }

    /// `tempo R meter N/D downbeat T` (the clauses as written, in either
    /// order) or `beats [T, …] meter N/D`.
    fn tempo(&mut self, tempo: &crate::syntax::ast::Tempo) -> Doc {
        use crate::syntax::ast::Beats;
        let (kw, value, downbeat) = match &tempo.beats {
            Beats::Tempo { rate, downbeat } => ("tempo", rate, downbeat.as_ref()),
            Beats::List(list) => ("beats", list, None),
        };
        let mut parts = vec![t(kw), Doc::Space, self.expr(value)];
        let meter_at = tempo.meter.as_ref().map_or(u32::MAX, |m| m.clause.start);
        let mut end = value.span.end;
        let mut meter_done = false;
        let meter = |f: &mut Self, parts: &mut Vec<Doc>, end: &mut u32| {
            if let Some(m) = &tempo.meter {
                parts.push(Doc::Space);
                parts.push(f.token_after(*end, "meter"));
                parts.push(Doc::Space);
                parts.push(f.at(m.span.start, t(format!("{}/{}", m.beats, m.unit))));
                *end = m.clause.end;
            }
        };
        if let Some(d) = downbeat {
            if meter_at < d.span.start {
                meter(self, &mut parts, &mut end);
                meter_done = true;
            }
            parts.push(Doc::Space);
            parts.push(self.token_after(end, "downbeat"));
            parts.push(Doc::Space);
            parts.push(self.expr(d));
            end = d.span.end;
        }
        if !meter_done {
            meter(self, &mut parts, &mut end);
        }
        cat(parts)
    }

    fn keyframe(&mut self, k: &Keyframe) -> Doc {
        let kw = match k.anchor {
            TimeAnchor::At => "at",
            TimeAnchor::After => "after",
        };
        let mut parts = vec![t(kw), Doc::Space];
        if let Some((unit, span)) = k.musical {
            let word = match unit {
                crate::syntax::ast::MusicalUnit::Bar => "bar",
                crate::syntax::ast::MusicalUnit::Beat => "beat",
            };
            parts.push(self.at(span.start, t(word)));
            parts.push(Doc::Space);
        }
        parts.push(self.expr(&k.time));
        let mut end = k.time.span.end;
        if let Some(name) = &k.name {
            parts.push(Doc::Space);
            parts.push(self.at(name.span.start, t(quote(&name.value))));
            end = name.span.end;
        }
        for o in &k.options {
            let span = match o {
                KeyframeOption::Ease(_, s)
                | KeyframeOption::Hold(_, s)
                | KeyframeOption::Using(_, s)
                | KeyframeOption::Spare(_, s)
                | KeyframeOption::Dark(s) => *s,
            };
            parts.push(Doc::Space);
            parts.push(self.inline(span.start));
            parts.push(match o {
                KeyframeOption::Ease(id, _) => cat(vec![t("ease"), Doc::Space, self.ident(id)]),
                KeyframeOption::Hold(e, _) => self.keyword_expr("hold", e),
                KeyframeOption::Using(e, _) => self.keyword_expr("using", e),
                KeyframeOption::Spare(id, _) => cat(vec![t("spare"), Doc::Space, self.ident(id)]),
                KeyframeOption::Dark(_) => t("dark"),
            });
            end = end.max(span.end);
        }
        let open = self.next_code(end);
        let close = self.code_end(k.span).saturating_sub(1);
        parts.push(Doc::Space);
        parts.push(self.block(open, &k.placements, |p| p.span, Self::placement, close, BlockKind::Lines));
        cat(parts)
    }

    fn placement(&mut self, p: &Placement) -> Doc {
        let mut parts = vec![];
        if let Some(l) = &p.label {
            parts.push(self.ident(l));
            parts.push(self.token_after(l.span.end, ":"));
            parts.push(Doc::Space);
        }
        parts.push(self.expr(&p.expr));
        cat(parts)
    }

    // ------------------------------------------------------------ expressions

    fn expr(&mut self, e: &Expr) -> Doc {
        let lead = self.inline(e.span.start);
        let code = match &e.kind {
            ExprKind::Quantity { text, unit, .. } => match unit {
                Some((u, _)) if u.starts_with('°') => t(format!("{text}{u}")),
                Some((u, _)) => t(format!("{text} {u}")),
                None => t(text),
            },
            ExprKind::Inf => t("inf"),
            ExprKind::Bool(b) => t(if *b { "true" } else { "false" }),
            ExprKind::Str(s) => t(quote(s)),
            ExprKind::Colour(c) => t(c),
            ExprKind::Path(p) => t(path_text(p)),
            ExprKind::Intrinsic(id) => t(format!("@{}", id.name)),
            ExprKind::Call { callee, args } => {
                let c = self.expr(callee);
                let br = Brackets {
                    open_pos: None,
                    open: "(",
                    close_pos: self.code_end(e.span).saturating_sub(1),
                    close: ")",
                    always_comma: false,
                };
                let args = self.list(&br, args, |a| a.span.start, Self::arg);
                cat(vec![c, args])
            }
            ExprKind::Tuple(items) => {
                let br = Brackets {
                    open_pos: None,
                    open: "(",
                    close_pos: self.code_end(e.span).saturating_sub(1),
                    close: ")",
                    always_comma: items.len() == 1,
                };
                self.list(&br, items, |x| x.span.start, Self::expr)
            }
            ExprKind::List(items) => {
                let br = Brackets {
                    open_pos: None,
                    open: "[",
                    close_pos: self.code_end(e.span).saturating_sub(1),
                    close: "]",
                    always_comma: false,
                };
                self.list(&br, items, |x| x.span.start, Self::expr)
            }
            ExprKind::Paren(inner) => {
                let close = self.code_end(e.span).saturating_sub(1);
                let d = self.expr(inner);
                let end = self.at(close, t(")"));
                cat(vec![t("("), d, end])
            }
            ExprKind::Binary(op, l, r) => {
                let l_doc = self.expr(l);
                let op_doc = self.token_after(l.span.end, op.symbol());
                let r_doc = self.expr(r);
                if *op == super::ast::BinOp::Range {
                    cat(vec![l_doc, op_doc, r_doc])
                } else {
                    cat(vec![l_doc, Doc::Space, op_doc, Doc::Space, r_doc])
                }
            }
            ExprKind::Unary(UnOp::Neg, x) => {
                let gap = matches!(x.kind, ExprKind::Unary(UnOp::Neg, _));
                let x = self.expr(x);
                if gap { cat(vec![t("-"), Doc::Space, x]) } else { cat(vec![t("-"), x]) }
            }
            ExprKind::Unary(UnOp::Not, x) => self.keyword_expr("not", x),
            ExprKind::Field(x, id) => {
                let x_doc = self.expr(x);
                let dot = self.token_after(x.span.end, &format!(".{}", id.name));
                cat(vec![x_doc, dot])
            }
            ExprKind::Modified(x, m, span) => {
                let x_doc = self.expr(x);
                let kw = self.at(span.start, t(m.keyword()));
                let mut parts = vec![x_doc, Doc::Space, kw];
                match m {
                    Modifier::At(a) | Modifier::Colour(a) | Modifier::Rotate(a) | Modifier::Scale(a) => {
                        parts.push(Doc::Space);
                        parts.push(self.expr(a));
                    }
                    Modifier::LightsOff => {}
                }
                cat(parts)
            }
            ExprKind::If { cond, then, otherwise } => {
                let c = self.expr(cond);
                // One group: both branches break, or neither.
                let th = self.body(then, BlockKind::Inline);
                let el = self.token_after(then.span.end, "else");
                let is_else_if = otherwise.lets.is_empty()
                    && matches!(otherwise.value.kind, ExprKind::If { .. })
                    && otherwise.span == otherwise.value.span;
                let other =
                    if is_else_if { self.expr(&otherwise.value) } else { self.body(otherwise, BlockKind::Inline) };
                group(cat(vec![t("if"), Doc::Space, c, Doc::Space, th, Doc::Space, el, Doc::Space, other]))
            }
            ExprKind::For { var, iter, body } => {
                let v = self.ident(var);
                let kw = self.token_after(var.span.end, "in");
                let it = self.expr(iter);
                let b = self.body(body, BlockKind::Inline);
                group(cat(vec![t("for"), Doc::Space, v, Doc::Space, kw, Doc::Space, it, Doc::Space, b]))
            }
            ExprKind::Error => t("<error>"),
        };
        cat(vec![lead, code])
    }

    fn arg(&mut self, a: &Arg) -> Doc {
        let mut parts = vec![];
        if let Some(n) = &a.name {
            parts.push(self.ident(n));
            parts.push(self.token_after(n.span.end, ":"));
            parts.push(Doc::Space);
        }
        parts.push(self.expr(&a.value));
        cat(parts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The example of the language.
    const EXAMPLE: &str = r#"import std::vehicles::paper_quadrotor
import std::shapes::{sphere, human}

// A shape written in the language itself.
shape ring(radius: length = 3 m, count: number = 8) {
    let step = 360 deg / count
    union(for i in 0..count { sphere(radius: 0.4 m) at (radius * cos(i * step), radius * sin(i * step), 0 m) })
}

show "Sphere on a square" {
    fleet 15 × paper_quadrotor
    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)
    frames 2 Hz                       // goal frames
    viewpoint audience at (0 m, -40 m, 1.7 m) weight 0.5
    site { max_altitude 120 m, geofence [(-50 m, -50 m), (50 m, -50 m), (50 m, 50 m)] }

    let ball = sphere(radius: 3 m) color #ff8800

    at 0 s  { ball at (0 m, 0 m, 10 m) }
    at 5 s "corner" ease in_out hold 1 s { ball at (10 m, 0 m, 10 m) }
    after 5 s dark using 10 spare park { hero: ring(radius: 4 m) rotate 30 deg at (10 m, 10 m, 10 m) }
    land
}
"#;

    const EXAMPLE_FORMATTED: &str = r#"import std::vehicles::paper_quadrotor
import std::shapes::{sphere, human}

// A shape written in the language itself.
shape ring(radius: length = 3 m, count: number = 8) {
    let step = 360 deg / count
    union(
        for i in 0..count {
            sphere(radius: 0.4 m) at (radius * cos(i * step), radius * sin(i * step), 0 m)
        },
    )
}

show "Sphere on a square" {
    fleet 15 × paper_quadrotor
    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)
    frames 2 Hz // goal frames
    viewpoint audience at (0 m, -40 m, 1.7 m) weight 0.5
    site {
        max_altitude 120 m
        geofence [(-50 m, -50 m), (50 m, -50 m), (50 m, 50 m)]
    }

    let ball = sphere(radius: 3 m) color #ff8800

    at 0 s {
        ball at (0 m, 0 m, 10 m)
    }
    at 5 s "corner" ease in_out hold 1 s {
        ball at (10 m, 0 m, 10 m)
    }
    after 5 s dark using 10 spare park {
        hero: ring(radius: 4 m) rotate 30 deg at (10 m, 10 m, 10 m)
    }
    land
}
"#;

    /// Every construct of the grammar, in non-canonical spelling.
    const CONSTRUCTS: &str = r#"import std::shapes::*
import "lib/extra.show"::{star as s, moon,}
import std::vehicles::paper_quadrotor
vehicle big: std::vehicles::paper_quadrotor {
    mass 1.2 kg,
    limits { speed 5 m/s, accel 2 m/s² }
    name "big \"one\"\tA\\B\u{1F680}"
    empty {}
}
let k = -(1 + 2) * 3 ^ -2
let flag = not true and false or 1 <= 2 == (3 != 4) - - 1
shape thing(a, b: number, c = [1, 2, 3,],) {
    let x = if a > 0 { a } else if a < 0 { -a } else { 0 }
    let y = (a,)
    let z = [ ]
    @sphere(radius: x.norm * 2 m, ) scale (1, 2, 3) lights off
}
shape nested(n = 3) { if n > 1 { let m = n - 1
 nested(n: m) } else { for i in 0 .. n { @point() at (i * 1 m, 0 m, 0 m) } } }
show "All \\ the things" {
    fleet 3 x big
    launch line(spacing: 1.5 m)
    park grid(spacing: 3 m)
    frames 0.5 s
    viewpoint at (0 m, 0 m, 0 m)
    site {}



    at 1 min { thing(1, 2) colour #00ff00 rotate (0°, 90 °, 45 deg) }
    after 2 s { a: s() b: moon() at (1 m, 1 m, 1 m) }
    at 3 s {}
    land at grid(spacing: 2 m)
}
show "empty" {}
"#;

    /// Comments in every position.
    const COMMENTS: &str = r#"// File header.

/* block header */
import std::shapes::{ // after brace
    sphere, // trailing sphere
    // before human
    human as person /* after person */
    // before close
}
import std::x::y // trailing import

// Leading the shape.
shape s(/* p0 */ r: length /* after ty */ = 1 m, // trail param
    n = 2 /* before paren */) { // after shape brace
    // before let
    let a = r * /* mid */ 2 // trail let


    // before value, after blank lines
    sphere(radius: a, // in args
        n: n) // trail value
    // before close
}
/* between items */
show "c" { // after show brace
    // before fleet
    fleet 3 /* mid */ × q // trail fleet
    let v = a + // inside an expression
        b
    let w = a /* one */ /* two */ + /* three */ b
    let u = f(
        // own line in args
        x,
    )
    site { // after site brace
        // before prop
        max_altitude 120 m, // trail prop
        geofence [(0 m, 0 m), // in list
            (1 m, 1 m)]
        // before site close
    }
    at 0 s /* head */ "x" /* opt */ hold 1 s { // after kf brace
        // before placement
        hero: /* label */ sphere(radius: 1 m) // trail placement
        // before kf close
    }
    land // trail land
    // before show close
}
// trailing file comment

/* last
   spans lines */
"#;

    fn parse_text(text: &str) -> (File, Vec<ParseError>) {
        let mut map = SourceMap::new();
        let id = map.add("t.show", text.to_string());
        parse(map.file(id))
    }

    /// The AST as JSON without its spans.
    fn shape_of(ast: &File) -> serde_json::Value {
        fn strip(v: &mut serde_json::Value) {
            match v {
                serde_json::Value::Object(m) => {
                    m.retain(|k, _| !matches!(k.as_str(), "span" | "start" | "end" | "head"));
                    m.values_mut().for_each(strip);
                }
                serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
                _ => {}
            }
        }
        let mut v = match serde_json::to_value(ast) {
            Ok(v) => v,
            Err(e) => panic!("serialising the AST: {e}"),
        };
        strip(&mut v);
        v
    }

    /// A span-free AST, panicking on parse errors.
    fn clean_shape(text: &str) -> serde_json::Value {
        let (ast, errors) = parse_text(text);
        assert!(errors.is_empty(), "parse errors {errors:?} in:\n{text}");
        shape_of(&ast)
    }

    fn fmt(text: &str) -> String {
        match format_source(text) {
            Ok(s) => s,
            Err(e) => panic!("refused: {e:?}\n{text}"),
        }
    }

    /// The properties every formatting must have.
    fn check(text: &str) -> String {
        let out = fmt(text);
        assert_eq!(fmt(&out), out, "not idempotent; first output:\n{out}");
        assert_eq!(clean_shape(&out), clean_shape(text), "AST changed; output:\n{out}");
        assert_eq!(comment_texts(&out), comment_texts(text), "comments changed; output:\n{out}");
        assert!(!out.lines().any(|l| l.ends_with(' ')), "trailing white space:\n{out}");
        out
    }

    #[test]
    fn example_formats_canonically() {
        assert_eq!(check(EXAMPLE), EXAMPLE_FORMATTED);
        assert_eq!(check(EXAMPLE_FORMATTED), EXAMPLE_FORMATTED);
    }

    #[test]
    fn an_area_viewpoint_prints_canonically() {
        let out = check(
            "show \"x\" {\n viewpoint field   area rect( centre: (0 m, -50 m), size: (60 m,20 m))  eye 1.7 m spacing 2 m weight 0.5\nviewpoint area polygon([(0 m, -40 m), (10 m, -40 m), (5 m, -50 m)]) density 0.5 /* d */ fov 70°\n at 0 s {}\n}\n",
        );
        assert_eq!(
            out,
            "show \"x\" {\n    viewpoint field area rect(\n        centre: (0 m, -50 m),\n        size: (60 m, 20 m),\n    ) eye 1.7 m spacing 2 m weight 0.5\n    viewpoint area polygon([(0 m, -40 m), (10 m, -40 m), (5 m, -50 m)]) density 0.5 /* d */ fov 70°\n    at 0 s {}\n}\n"
        );
        assert_eq!(check(&out), out);
    }

    #[test]
    fn a_viewpoints_weight_and_fov_keep_their_order_and_comments() {
        let out = check(
            "show \"x\" {\n viewpoint a at (0 m, -40 m, 1.7 m)  fov 50°   weight 0.5  share  2\nviewpoint at p weight inf /* w */ fov (2 * 30 deg)\n at 0 s {}\n}\n",
        );
        assert_eq!(
            out,
            "show \"x\" {\n    viewpoint a at (0 m, -40 m, 1.7 m) fov 50° weight 0.5 share 2\n    viewpoint at p weight inf /* w */ fov (2 * 30 deg)\n    at 0 s {}\n}\n"
        );
        assert_eq!(check(&out), out);
    }

    #[test]
    fn a_value_before_a_keyframe_keeps_its_modifiers() {
        // `at T {` starts the next keyframe; `at P` alone is a modifier.
        let out = check("show \"x\" {\n let b = a at (1, 2) color #f00\n at 0 s { b }\n}\n");
        assert_eq!(out, "show \"x\" {\n    let b = a at (1, 2) color #f00\n    at 0 s {\n        b\n    }\n}\n");
    }

    #[test]
    fn every_construct() {
        let out = check(CONSTRUCTS);
        for want in [
            "import std::shapes::*\nimport \"lib/extra.show\"::{star as s, moon}\n",
            "vehicle big: std::vehicles::paper_quadrotor {\n    mass 1.2 kg\n    limits {\n",
            "    name \"big \\\"one\\\"\\tA\\\\B\u{1F680}\"\n    empty {}\n}\n",
            "\n\nlet k = -(1 + 2) * 3 ^ -2\nlet flag = not true and false or 1 <= 2 == (3 != 4) - -1\n\n",
            "shape thing(a, b: number, c = [1, 2, 3]) {\n",
            "    let x = if a > 0 { a } else if a < 0 { -a } else { 0 }\n",
            "    let y = (a,)\n    let z = []\n",
            "    @sphere(radius: x.norm * 2 m) scale (1, 2, 3) lights off\n}\n",
            "shape nested(n = 3) {\n    if n > 1 {\n        let m = n - 1\n        nested(n: m)\n    } else {",
            "for i in 0..n { @point() at (i * 1 m, 0 m, 0 m) }",
            "    fleet 3 × big\n",
            "    site {}\n\n    at 1 min {\n        thing(1, 2) color #00ff00 rotate (0°, 90°, 45 deg)\n",
            "    after 2 s {\n        a: s()\n        b: moon() at (1 m, 1 m, 1 m)\n    }\n    at 3 s {}\n",
            "show \"empty\" {}\n",
        ] {
            assert!(out.contains(want), "missing {want:?} in:\n{out}");
        }
    }

    #[test]
    fn comments_in_every_position() {
        let out = check(COMMENTS);
        let want = r#"// File header.

/* block header */
import std::shapes::{ // after brace
    sphere, // trailing sphere
    // before human
    human as person, /* after person */
    // before close
}
import std::x::y // trailing import

// Leading the shape.
shape s(/* p0 */
    r: length /* after ty */ = 1 m, // trail param
    n = 2, /* before paren */
) { // after shape brace
    // before let
    let a = r * /* mid */ 2 // trail let

    // before value, after blank lines
    sphere(
        radius: a, // in args
        n: n,
    ) // trail value
    // before close
}

/* between items */
show "c" { // after show brace
    // before fleet
    fleet 3 /* mid */ × q // trail fleet
    let v = a + // inside an expression
        b
    let w = a /* one */ /* two */ + /* three */ b
    let u = f(
        // own line in args
        x,
    )
    site { // after site brace
        // before prop
        max_altitude 120 m // trail prop
        geofence [
            (0 m, 0 m), // in list
            (1 m, 1 m),
        ]
        // before site close
    }
    at 0 s /* head */ "x" /* opt */ hold 1 s { // after kf brace
        // before placement
        hero: /* label */ sphere(radius: 1 m) // trail placement
        // before kf close
    }
    land // trail land
    // before show close
}
// trailing file comment

/* last
   spans lines */
"#;
        assert_eq!(out, want);
    }

    #[test]
    fn empty_and_comment_only_files() {
        assert_eq!(check(""), "");
        assert_eq!(check("  \n\n\t\n"), "");
        assert_eq!(check("\u{FEFF}"), "");
        assert_eq!(
            check("// one\n\n\n// two   \n/* three */ /* four */"),
            "// one\n\n// two\n/* three */\n/* four */\n"
        );
        assert_eq!(check("/* only */"), "/* only */\n");
    }

    #[test]
    fn refuses_files_that_do_not_parse() {
        for bad in [
            "show {",
            "show \"x\" { fleet }",
            "shape s( { 1 }",
            "let a = \"open",
            "/* open",
            "let s = \"\\q\"",
            "let n = 1e999",
            "import std::shapes::{sphere human}",
        ] {
            assert!(format_source(bad).is_err(), "formatted {bad:?}");
        }
    }

    /// Lines over the limit.
    const LONG: &str = "let pts = [(0 m, 0 m, 10 m), (10 m, 0 m, 10 m), (10 m, 10 m, 10 m), (0 m, 10 m, 10 m), (5 m, 5 m, 15 m)]
let s = sphere(radius: 3 m, resolution: 32, jitter: 0.1 m, seed: 12345, name: \"a rather long name\", mode: fast)
let short = f(a, b)
shape w(a_long_parameter_name: length = 1 m, another_long_parameter_name: number = 2, third: angle = 3°) {
    if a_long_parameter_name > 0 m { union(sphere(radius: a_long_parameter_name), cube(side: another_long_parameter_name * 1 m)) } else { empty() }
}
";

    #[test]
    fn long_lists_break_one_element_per_line() {
        let out = check(LONG);
        assert!(out.lines().all(|l| cols(l) <= MAX_WIDTH), "{out}");
        assert!(out.contains("let pts = [\n    (0 m, 0 m, 10 m),\n"), "{out}");
        assert!(out.contains("    (5 m, 5 m, 15 m),\n]\n"), "{out}");
        assert!(out.contains("let s = sphere(\n    radius: 3 m,\n"), "{out}");
        assert!(out.contains("let short = f(a, b)\n"), "{out}");
        // Exactly at the limit stays on one line; one more column breaks.
        for (n, broken) in [(100, false), (101, true)] {
            let pad = "x".repeat(n - "let a = f(, b)".len());
            let line = format!("let a = f({pad}, b)");
            assert_eq!(cols(&line), n);
            let out = check(&line);
            assert_eq!(out.contains("f(\n"), broken, "{out}");
        }
        // A broken call inside a broken list: each level breaks only as needed.
        let deep = format!("let a = [g({0}), h(f({0}, {0}, {0}))]", "y".repeat(30));
        let out = check(&deep);
        assert!(out.lines().all(|l| cols(l) <= MAX_WIDTH), "{out}");
    }

    #[test]
    fn strings_are_re_escaped() {
        let out = check("let s = \"a\\\"b\\\\c\\nd\\te\\u{41}\\u{7}\"\n");
        assert_eq!(out, "let s = \"a\\\"b\\\\c\\nd\\te\\u{7}\"\n".replace("\\u{7}", "A\\u{7}"));
    }

    #[test]
    fn blank_lines_between_top_level_items() {
        let out = check("let a = 1\nlet b = 2\n\n\n\nlet c = 3\nshape s() { 1 }\nshow \"x\" {}");
        assert_eq!(out, "let a = 1\nlet b = 2\n\nlet c = 3\n\nshape s() {\n    1\n}\n\nshow \"x\" {}\n");
    }

    /// A tiny deterministic generator for the randomised tests.
    struct Lcg(u64);

    impl Lcg {
        fn below(&mut self, n: usize) -> usize {
            self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            ((self.0 >> 33) as usize) % n.max(1)
        }
    }

    /// Byte offsets outside strings and comments, where a comment may go.
    fn gaps(text: &str) -> Vec<usize> {
        let cs = comments::scan(text);
        let mut in_string = vec![false; text.len() + 1];
        let b = text.as_bytes();
        let mut i = 0;
        while i < b.len() {
            if let Some(c) = cs.iter().find(|c| c.start == i) {
                for x in &mut in_string[c.start + 1..c.end] {
                    *x = true;
                }
                i = c.end;
            } else if b[i] == b'"' {
                let s = i;
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                for x in &mut in_string[s + 1..=i.min(b.len())] {
                    *x = true;
                }
                i += 1;
            } else {
                i += 1;
            }
        }
        (0..=text.len()).filter(|&i| text.is_char_boundary(i) && !in_string[i]).collect()
    }

    #[test]
    fn random_comments_keep_every_property() {
        let inserts = [
            "/* c */",
            " /* c */ ",
            "// c\n",
            "\n// c\n",
            "\n\n/* c */\n",
            "/* x\n y */",
            "\n\n",
            "\r\n// r\r\n",
            "/**/",
            "//\n",
            "\t/* t */\t",
            "// a long comment, long enough to push a line past the limit of a hundred columns\n",
        ];
        let mut rng = Lcg(7);
        let mut tried = 0;
        for base in [EXAMPLE, CONSTRUCTS, COMMENTS, LONG] {
            let want = clean_shape(base);
            for _ in 0..300 {
                let mut text = base.to_string();
                for _ in 0..1 + rng.below(4) {
                    let g = gaps(&text);
                    let at = g[rng.below(g.len())];
                    text.insert_str(at, inserts[rng.below(inserts.len())]);
                }
                let (ast, errors) = parse_text(&text);
                if !errors.is_empty() || shape_of(&ast) != want {
                    continue; // the comment split a token
                }
                tried += 1;
                check(&text);
            }
        }
        assert!(tried > 300, "only {tried} mutations parsed");
    }

    #[test]
    fn layout_does_not_depend_on_spacing() {
        let plain: String = {
            // The constructs without comments, re-spaced at random: every
            // run of spaces becomes one or two spaces or a newline.
            CONSTRUCTS.to_string()
        };
        let want = fmt(&plain);
        let mut rng = Lcg(11);
        let mut tried = 0;
        for _ in 0..200 {
            let mut out = String::new();
            let mut in_string = false;
            let mut prev = '\n';
            for c in plain.chars() {
                if c == '"' && prev != '\\' {
                    in_string = !in_string;
                }
                let unit_next = |p: char| p.is_ascii_digit();
                if c == ' ' && !in_string && !unit_next(prev) {
                    out.push_str(["  ", " ", "\n", " \t "][rng.below(4)]);
                } else {
                    out.push(c);
                }
                prev = c;
            }
            let (ast, errors) = parse_text(&out);
            if !errors.is_empty() || shape_of(&ast) != clean_shape(&plain) {
                continue; // a unit moved off its number's line
            }
            // Only blank lines (kept, at most one) can differ.
            if out.contains("\n\n") != plain.contains("\n\n") {
                continue;
            }
            tried += 1;
            let got = check(&out);
            let squash = |s: &str| s.replace("\n\n", "\n");
            assert_eq!(squash(&got), squash(&want), "re-spaced input:\n{out}");
        }
        assert!(tried > 20, "only {tried} re-spacings parsed");
    }
}
