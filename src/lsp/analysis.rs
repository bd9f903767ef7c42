//! One document compiled by the front end (parse, imports, lowering: the
//! compiler's own, through [`crate::driver::compile_keeping`]), and its
//! diagnostics as the protocol gives them.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

use lsp_types::{Diagnostic, DiagnosticRelatedInformation, DiagnosticSeverity, Location, NumberOrString, Range, Uri};

use super::text::{Doc, Encoding};
use crate::diag::{JsonDiag, Level};
use crate::driver::{Compiled, Modules};
use crate::lower::FileCache;
use crate::source::{FileId, Span};

/// A document as the front end saw it.
pub struct Analysis {
    /// The compilation: sources, IR (when it lowered), diagnostics.
    pub compiled: Compiled,
    /// The parsed modules (the main file's and its imports').
    pub modules: Modules,
    /// The name the main file was compiled under (its path, as
    /// `showc check` is given it).
    pub name: String,
    /// The document's version it was made from.
    pub version: i32,
    /// Each diagnostic in its JSON form (what `showc check --format json`
    /// prints), in order.
    pub diags: Vec<JsonDiag>,
}

impl Analysis {
    /// The main file's id in the source map.
    #[must_use]
    pub fn main_file(&self) -> Option<FileId> {
        self.modules.list.get(self.modules.main).map(|m| m.file)
    }

    /// The global span of the main file's local bytes `start..end`.
    #[must_use]
    pub fn global(&self, start: usize, end: usize) -> Option<Span> {
        let f = self.compiled.sources.file(self.main_file()?);
        Some(f.span(start.min(f.text.len()), end.min(f.text.len())))
    }

    /// The main file's local byte range of a global span, when it is in the
    /// main file.
    #[must_use]
    pub fn local(&self, span: Span) -> Option<(usize, usize)> {
        let id = self.main_file()?;
        (self.compiled.sources.file_of(span.start) == Some(id)).then(|| {
            let f = self.compiled.sources.file(id);
            ((span.start - f.base) as usize, (span.end.max(span.start) - f.base) as usize)
        })
    }

    /// Where a global span is, as a protocol location (the main file at
    /// `uri`, another file by its path, a standard library module by the
    /// file its source is written to).
    #[must_use]
    pub fn location(&self, uri: &Uri, span: Span, enc: Encoding) -> Option<Location> {
        let id = self.compiled.sources.file_of(span.start)?;
        let f = self.compiled.sources.file(id);
        let doc = Doc::new(f.text.clone(), 0);
        let (s, e) = ((span.start - f.base) as usize, (span.end.max(span.start) - f.base) as usize);
        let target = if Some(id) == self.main_file() { uri.clone() } else { file_uri(&f.name)? };
        Some(Location { uri: target, range: doc.range(s, e, enc) })
    }
}

/// Compiles `doc` (at `uri`) with the front end.
#[must_use]
pub fn analyse(uri: &Uri, doc: &Doc, kept: &Arc<FileCache>) -> Analysis {
    let path = uri_path(uri);
    let name = path.as_ref().map_or_else(|| uri.as_str().to_string(), |p| p.to_string_lossy().into_owned());
    let dir = path.as_ref().and_then(|p| p.parent()).map(Path::to_path_buf);
    let (compiled, modules) = crate::driver::compile_keeping(&name, doc.text().as_bytes(), dir, Some(Arc::clone(kept)));
    let diags = compiled
        .diags
        .iter_with_suggestions()
        .map(|(d, fixes)| crate::diag::json_diag(d.as_ref(), fixes, &compiled.sources))
        .collect();
    Analysis { compiled, modules, name, version: doc.version, diags }
}

/// The protocol diagnostics of `diags` that concern the file named `name`
/// (whose text is `doc`), marked as coming from `source`. A diagnostic
/// whose place is in another file is said at the top of this one too
/// (an imported file's error is this show's problem).
#[must_use]
pub fn to_protocol(diags: &[JsonDiag], name: &str, doc: &Doc, enc: Encoding, source: &str) -> Vec<Diagnostic> {
    diags
        .iter()
        .map(|d| {
            let here = d.file.as_deref() == Some(name);
            let range = match (&d.span, here) {
                (Some(s), true) => doc.range(s.start, s.end, enc),
                _ => Range::default(),
            };
            let mut message = d.message.clone();
            if !here && let (Some(f), Some(l)) = (&d.file, d.line) {
                message = format!("{f}:{l}: {message}");
            }
            if let Some(h) = &d.help {
                message.push_str("\nhelp: ");
                message.push_str(h);
            }
            let related: Vec<DiagnosticRelatedInformation> = d
                .labels
                .iter()
                .skip(usize::from(here))
                .filter_map(|l| {
                    let file = l.file.as_deref()?;
                    let range = if file == name {
                        doc.range(l.span.start, l.span.end, enc)
                    } else {
                        let text = std::fs::read_to_string(file).ok()?;
                        Doc::new(text, 0).range(l.span.start, l.span.end, enc)
                    };
                    let uri = if file == name { None } else { file_uri(file) };
                    Some(DiagnosticRelatedInformation {
                        location: Location { uri: uri.or_else(|| file_uri(name))?, range },
                        message: l.text.clone().unwrap_or_default(),
                    })
                })
                .collect();
            Diagnostic {
                range,
                severity: Some(match d.severity {
                    Level::Error => DiagnosticSeverity::ERROR,
                    Level::Warning => DiagnosticSeverity::WARNING,
                    Level::Advice => DiagnosticSeverity::INFORMATION,
                }),
                code: d.code.clone().map(NumberOrString::String),
                code_description: None,
                source: Some(source.to_string()),
                message,
                related_information: (!related.is_empty()).then_some(related),
                tags: None,
                data: None,
            }
        })
        .collect()
}

/// The local path a `file:` address names (percent-decoded); none for any
/// other scheme.
#[must_use]
pub fn uri_path(uri: &Uri) -> Option<PathBuf> {
    let s = uri.as_str();
    let rest = s.strip_prefix("file://")?;
    // `file://host/path`: only the local host.
    let path = if rest.starts_with('/') { rest } else { rest.strip_prefix("localhost")? };
    let bytes = path.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && let Some(v) = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok())
            && let Ok(b) = u8::from_str_radix(v, 16)
        {
            out.push(b);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8(out).ok().map(PathBuf::from)
}

/// The `file:` address of a path (made absolute), percent-encoded; a
/// standard library module's is its source written out
/// ([`super::stdlib_file`]).
#[must_use]
pub fn file_uri(name: &str) -> Option<Uri> {
    let abs = if name.starts_with("std::") { super::stdlib_file(name)? } else { std::path::absolute(name).ok()? };
    let mut s = String::from("file://");
    for b in abs.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            s.push(char::from(b));
        } else {
            s.push_str(&format!("%{b:02X}"));
        }
    }
    Uri::from_str(&s).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_addresses_round_trip_with_spaces_and_non_ascii() {
        let uri = file_uri("/tmp/my shows/fête.show").unwrap();
        assert_eq!(uri.as_str(), "file:///tmp/my%20shows/f%C3%AAte.show");
        assert_eq!(uri_path(&uri), Some(PathBuf::from("/tmp/my shows/fête.show")));
        assert_eq!(uri_path(&Uri::from_str("untitled:Untitled-1").unwrap()), None);
        let std = uri_path(&file_uri("std::shapes").unwrap()).unwrap();
        assert_eq!(std::fs::read_to_string(&std).unwrap(), crate::stdlib::source("std::shapes").unwrap());
    }
}
