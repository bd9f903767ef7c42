//! Diagnostics: every stage's errors and warnings gathered in one list, and
//! printed for people (miette, with source snippets) or for tools (one JSON
//! object a line, the fields of the contract in DESIGN.md).

use std::fmt::Write as _;
use std::sync::Arc;

use miette::{Diagnostic, GraphicalReportHandler, GraphicalTheme, Severity};
use serde::Serialize;

use crate::source::{SourceMap, Sources, Span};

/// One diagnostic, of any stage.
pub type Diag = Box<dyn Diagnostic + Send + Sync + 'static>;

/// All diagnostics of a run, in the order they were found.
#[derive(Default)]
pub struct Diagnostics {
    items: Vec<Diag>,
}

impl std::fmt::Debug for Diagnostics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.items.iter().map(|d| d.to_string())).finish()
    }
}

impl Diagnostics {
    /// Adds one.
    pub fn push(&mut self, d: impl Diagnostic + Send + Sync + 'static) {
        self.items.push(Box::new(d));
    }

    /// Adds one already boxed.
    pub fn push_boxed(&mut self, d: Diag) {
        self.items.push(d);
    }

    /// Moves all of `other` in.
    pub fn extend(&mut self, other: Diagnostics) {
        self.items.extend(other.items);
    }

    /// Whether any is an error (not a warning or advice).
    #[must_use]
    pub fn has_errors(&self) -> bool {
        self.items.iter().any(|d| is_error(d.as_ref()))
    }

    /// Whether any error says the input is not understood (exit code 2):
    /// every error but those of the flight checks.
    #[must_use]
    pub fn has_input_errors(&self) -> bool {
        self.items.iter().any(|d| is_error(d.as_ref()) && !is_flight(d.as_ref()))
    }

    /// Whether any error says the show, understood, cannot be flown (exit
    /// code 1): shapes too small for their vehicles, infeasible dynamics,
    /// failed verification or simulation.
    #[must_use]
    pub fn has_flight_errors(&self) -> bool {
        self.items.iter().any(|d| is_error(d.as_ref()) && is_flight(d.as_ref()))
    }

    /// How many errors.
    #[must_use]
    pub fn error_count(&self) -> usize {
        self.items.iter().filter(|d| is_error(d.as_ref())).count()
    }

    /// How many.
    #[must_use]
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The diagnostics.
    pub fn iter(&self) -> impl Iterator<Item = &Diag> {
        self.items.iter()
    }

    /// The codes, in order (for tests).
    #[must_use]
    pub fn codes(&self) -> Vec<String> {
        self.items.iter().map(|d| d.code().map(|c| c.to_string()).unwrap_or_default()).collect()
    }

    /// Sorts by position (file order, then offset), keeping the order of
    /// diagnostics at the same place, and drops exact repeats.
    pub fn sort(&mut self) {
        self.items.sort_by_key(|d| primary_span(d.as_ref()).map_or(u32::MAX, |s| s.start));
        let mut seen = std::collections::BTreeSet::new();
        self.items.retain(|d| {
            let key =
                (d.code().map(|c| c.to_string()), d.to_string(), primary_span(d.as_ref()).map(|s| (s.start, s.end)));
            seen.insert(key)
        });
    }
}

/// Code prefixes of the flight checks: a show with such an error is
/// understood, but not flyable.
pub const FLIGHT_CODES: &[&str] =
    &["showc::goals::", "showc::assign::", "showc::spline::", "showc::verify::", "showc::sim::", "showc::stage::"];

fn is_flight(d: &(dyn Diagnostic + Send + Sync)) -> bool {
    d.code().is_some_and(|c| {
        let c = c.to_string();
        FLIGHT_CODES.iter().any(|p| c.starts_with(p))
    })
}

fn is_error(d: &(dyn Diagnostic + Send + Sync)) -> bool {
    matches!(d.severity(), None | Some(Severity::Error))
}

/// The span of a diagnostic's first label.
#[must_use]
pub fn primary_span(d: &(dyn Diagnostic + Send + Sync)) -> Option<Span> {
    let l = d.labels()?.next()?;
    #[allow(clippy::cast_possible_truncation)]
    let start = l.offset() as u32;
    #[allow(clippy::cast_possible_truncation)]
    Some(Span::new(start, start + l.len() as u32))
}

/// How diagnostics are printed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// For people: source snippets, labels, help.
    Human {
        /// Whether to use colour.
        colour: bool,
    },
    /// One JSON object a line.
    Json,
}

/// Renders every diagnostic in the chosen format.
#[must_use]
pub fn render(diags: &Diagnostics, sources: &Arc<SourceMap>, format: Format) -> String {
    let mut out = String::new();
    for d in diags.iter() {
        match format {
            Format::Human { colour } => out.push_str(&render_human(d.as_ref(), sources, colour)),
            Format::Json => {
                out.push_str(&render_json(d.as_ref(), sources));
                out.push('\n');
            }
        }
    }
    out
}

/// A diagnostic for people.
#[must_use]
pub fn render_human(d: &(dyn Diagnostic + Send + Sync), sources: &Arc<SourceMap>, colour: bool) -> String {
    let theme = if colour { GraphicalTheme::unicode() } else { GraphicalTheme::unicode_nocolor() };
    let handler = GraphicalReportHandler::new_themed(theme).with_width(100).with_links(false);
    let wrapped = WithSource { inner: d, sources: Sources(Arc::clone(sources)) };
    let mut s = String::new();
    if handler.render_report(&mut s, &wrapped).is_err() {
        let _ = writeln!(s, "error: {d}");
    }
    s
}

/// Lends a source map to a diagnostic that carries only spans.
struct WithSource<'a> {
    inner: &'a (dyn Diagnostic + Send + Sync),
    sources: Sources,
}

impl std::fmt::Debug for WithSource<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(self.inner, f)
    }
}

impl std::fmt::Display for WithSource<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(self.inner, f)
    }
}

impl std::error::Error for WithSource<'_> {}

impl Diagnostic for WithSource<'_> {
    fn code<'b>(&'b self) -> Option<Box<dyn std::fmt::Display + 'b>> {
        self.inner.code()
    }
    fn severity(&self) -> Option<Severity> {
        self.inner.severity()
    }
    fn help<'b>(&'b self) -> Option<Box<dyn std::fmt::Display + 'b>> {
        self.inner.help()
    }
    fn url<'b>(&'b self) -> Option<Box<dyn std::fmt::Display + 'b>> {
        self.inner.url()
    }
    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        Some(&self.sources)
    }
    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        // Labels in another file than the first are shown as notes by
        // miette's handler only if they share its source; keep those in the
        // first label's file and drop the rest from the snippet.
        let map = &self.sources.0;
        let labels: Vec<miette::LabeledSpan> = self.inner.labels()?.collect();
        #[allow(clippy::cast_possible_truncation)]
        let file = labels.first().and_then(|l| map.file_of(l.offset() as u32));
        #[allow(clippy::cast_possible_truncation)]
        let kept: Vec<_> = labels.into_iter().filter(|l| map.file_of(l.offset() as u32) == file).collect();
        Some(Box::new(kept.into_iter()))
    }
    fn related<'b>(&'b self) -> Option<Box<dyn Iterator<Item = &'b dyn Diagnostic> + 'b>> {
        self.inner.related()
    }
    fn diagnostic_source(&self) -> Option<&dyn Diagnostic> {
        self.inner.diagnostic_source()
    }
}

#[derive(Serialize)]
struct JsonSpan {
    start: usize,
    end: usize,
}

#[derive(Serialize)]
struct JsonLabel {
    span: JsonSpan,
    text: Option<String>,
    file: Option<String>,
    line: Option<usize>,
    column: Option<usize>,
}

#[derive(Serialize)]
struct JsonDiag {
    code: Option<String>,
    severity: &'static str,
    message: String,
    file: Option<String>,
    line: Option<usize>,
    column: Option<usize>,
    span: Option<JsonSpan>,
    help: Option<String>,
    labels: Vec<JsonLabel>,
}

/// A diagnostic as one line of JSON: `code`, `severity`, `message`, `file`,
/// `line`, `column` (1-based, characters), `span` (`start`, `end`: byte
/// offsets in the file), `help`, `labels`.
#[must_use]
pub fn render_json(d: &(dyn Diagnostic + Send + Sync), sources: &SourceMap) -> String {
    let severity = match d.severity() {
        Some(Severity::Warning) => "warning",
        Some(Severity::Advice) => "advice",
        _ => "error",
    };
    let labels: Vec<miette::LabeledSpan> = d.labels().map(Iterator::collect).unwrap_or_default();
    let locate = |l: &miette::LabeledSpan| {
        #[allow(clippy::cast_possible_truncation)]
        let span = Span::new(l.offset() as u32, (l.offset() + l.len()) as u32);
        sources.locate(span)
    };
    let primary = labels.first().and_then(locate);
    let json = JsonDiag {
        code: d.code().map(|c| c.to_string()),
        severity,
        message: d.to_string(),
        file: primary.map(|p| p.file.to_string()),
        line: primary.map(|p| p.line),
        column: primary.map(|p| p.column),
        span: primary.map(|p| JsonSpan { start: p.start, end: p.end }),
        help: d.help().map(|h| h.to_string()),
        labels: labels
            .iter()
            .map(|l| {
                let loc = locate(l);
                JsonLabel {
                    span: loc.map_or(JsonSpan { start: l.offset(), end: l.offset() + l.len() }, |p| JsonSpan {
                        start: p.start,
                        end: p.end,
                    }),
                    text: l.label().map(str::to_string),
                    file: loc.map(|p| p.file.to_string()),
                    line: loc.map(|p| p.line),
                    column: loc.map(|p| p.column),
                }
            })
            .collect(),
    };
    serde_json::to_string(&json).unwrap_or_else(|_| "{}".into())
}
