//! A diagnostic as the cache keeps it ([`Stored`]): everything the
//! printers read of it (message, code, severity, help, labels, related
//! diagnostics), its suggestions and its kind (a flight finding or not),
//! so that a pass's diagnostics read back from the cache print, in every
//! format, as they did when the pass ran.

use miette::{Diagnostic, LabeledSpan, Severity};
use serde::{Deserialize, Serialize};

use crate::diag::{Anchor, Applicability, Suggestion};
use crate::source::Span;

/// A label: where, its text, whether it is the primary one.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
struct Label {
    span: Span,
    text: Option<String>,
    primary: bool,
}

/// How bad it is, as miette says it (`None`: an error by default).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
enum Level {
    Advice,
    Warning,
    Error,
}

/// A suggestion as kept.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
struct Fix {
    span: Span,
    replacement: String,
    anchor: u8,
    machine: bool,
}

/// A diagnostic read out of its type, to keep.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stored {
    message: String,
    code: Option<String>,
    severity: Option<Level>,
    help: Option<String>,
    url: Option<String>,
    labels: Vec<Label>,
    related: Vec<Stored>,
    fixes: Vec<Fix>,
    flight: bool,
}

/// A label's global span.
fn span_of(l: &LabeledSpan) -> Option<Span> {
    let start = u32::try_from(l.offset()).ok()?;
    let end = u32::try_from(l.offset() + l.len()).ok()?;
    Some(Span::new(start, end))
}

impl Stored {
    /// `d` as kept, with its suggestions and kind; `None` when it cannot be
    /// kept exactly (a label beyond the offsets a source map can hold, or
    /// an error source chain, which the printers would follow).
    #[must_use]
    pub fn of(d: &(dyn Diagnostic + Send + Sync), fixes: &[Suggestion], flight: bool) -> Option<Stored> {
        let mut s = Self::plain(d)?;
        s.fixes = fixes
            .iter()
            .map(|f| Fix {
                span: f.span,
                replacement: f.replacement.clone(),
                anchor: match f.anchor {
                    Anchor::Replace => 0,
                    Anchor::BeforeLastAt => 1,
                    Anchor::AfterKeyframeName => 2,
                },
                machine: f.applicability == Applicability::MachineApplicable,
            })
            .collect();
        s.flight = flight;
        Some(s)
    }

    fn plain(d: &dyn Diagnostic) -> Option<Stored> {
        if std::error::Error::source(d).is_some() || d.diagnostic_source().is_some() || d.source_code().is_some() {
            return None;
        }
        let labels = match d.labels() {
            None => vec![],
            Some(ls) => ls
                .map(|l| Some(Label { span: span_of(&l)?, text: l.label().map(str::to_string), primary: l.primary() }))
                .collect::<Option<Vec<_>>>()?,
        };
        let related = match d.related() {
            None => vec![],
            Some(rs) => rs.map(Self::plain).collect::<Option<Vec<_>>>()?,
        };
        Some(Stored {
            message: d.to_string(),
            code: d.code().map(|c| c.to_string()),
            severity: d.severity().map(|s| match s {
                Severity::Advice => Level::Advice,
                Severity::Warning => Level::Warning,
                Severity::Error => Level::Error,
            }),
            help: d.help().map(|h| h.to_string()),
            url: d.url().map(|u| u.to_string()),
            labels,
            related,
            fixes: vec![],
            flight: false,
        })
    }

    /// Its suggestions.
    #[must_use]
    pub fn suggestions(&self) -> Vec<Suggestion> {
        self.fixes
            .iter()
            .map(|f| Suggestion {
                span: f.span,
                replacement: f.replacement.clone(),
                anchor: match f.anchor {
                    1 => Anchor::BeforeLastAt,
                    2 => Anchor::AfterKeyframeName,
                    _ => Anchor::Replace,
                },
                applicability: if f.machine { Applicability::MachineApplicable } else { Applicability::MaybeIncorrect },
            })
            .collect()
    }

    /// Whether it is a flight finding.
    #[must_use]
    pub fn flight(&self) -> bool {
        self.flight
    }
}

impl std::fmt::Display for Stored {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Stored {}

impl Diagnostic for Stored {
    fn code<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        self.code.as_ref().map(|c| Box::new(c) as Box<dyn std::fmt::Display + 'a>)
    }

    fn severity(&self) -> Option<Severity> {
        self.severity.map(|s| match s {
            Level::Advice => Severity::Advice,
            Level::Warning => Severity::Warning,
            Level::Error => Severity::Error,
        })
    }

    fn help<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        self.help.as_ref().map(|h| Box::new(h) as Box<dyn std::fmt::Display + 'a>)
    }

    fn url<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        self.url.as_ref().map(|u| Box::new(u) as Box<dyn std::fmt::Display + 'a>)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        if self.labels.is_empty() {
            return None;
        }
        Some(Box::new(self.labels.iter().map(|l| {
            let at = miette::SourceSpan::from(l.span);
            if l.primary {
                LabeledSpan::new_primary_with_span(l.text.clone(), at)
            } else {
                LabeledSpan::new_with_span(l.text.clone(), at)
            }
        })))
    }

    fn related<'a>(&'a self) -> Option<Box<dyn Iterator<Item = &'a dyn Diagnostic> + 'a>> {
        if self.related.is_empty() {
            return None;
        }
        Some(Box::new(self.related.iter().map(|r| r as &dyn Diagnostic)))
    }
}
