//! The body of the fuzz targets, as a library so that the main crate's
//! tests (`tests/robust.rs`) compile and run the very same code on stable.
//!
//! [`parse_lower_fmt`] runs the front end on arbitrary bytes and checks
//! what must hold for any input: it returns (no panic), every error has a
//! code and a primary span inside one of the compilation's files, every
//! diagnostic renders in both formats (the JSON form as one object with
//! the contract's fields), and a text that parses cleanly formats
//! idempotently; one that compiles formats to a text that compiles to the
//! same IR.

use miette::Severity;
use showc::diag::{self, Format};
use showc::driver::{self, Compiled};
use showc::syntax::fmt;

/// The fields of a JSON diagnostic (ARCHITECTURE.md, "The contract").
pub const JSON_FIELDS: &[&str] = &["code", "severity", "message", "file", "line", "column", "span", "help", "labels"];

/// Runs parse, lower and fmt on `data` as the main file `fuzz.show` with no
/// folder (so file imports are refused, not read).
///
/// # Errors
/// A description of the first property that does not hold.
pub fn parse_lower_fmt(data: &[u8]) -> Result<(), String> {
    let c = driver::compile_bytes("fuzz.show", data, None);
    check_compiled(&c)?;
    let compiles = !c.diags.has_errors();
    if let Ok(text) = std::str::from_utf8(data) {
        check_fmt(text, compiles.then_some(&c), None)?;
    }
    Ok(())
}

/// The properties of a compilation's result (see the module's docs).
///
/// # Errors
/// A description of the first property that does not hold.
pub fn check_compiled(c: &Compiled) -> Result<(), String> {
    for d in c.diags.iter() {
        let d = d.as_ref();
        let code = d.code().map(|x| x.to_string()).unwrap_or_default();
        if !code.starts_with("showc::") {
            return Err(format!("diagnostic without a showc code: {d} (code {code:?})"));
        }
        let error = matches!(d.severity(), None | Some(Severity::Error));
        if let Some(span) = diag::primary_span(d) {
            let inside = c.sources.file_of(span.start).is_some_and(|id| {
                let f = c.sources.file(id);
                span.start <= span.end && span.end as usize <= f.base as usize + f.text.len()
            });
            if !inside {
                return Err(format!("[{code}] {d}: primary span {span:?} is not inside a file"));
            }
        } else if error {
            return Err(format!("[{code}] {d}: an error without a primary span"));
        }
        let json = diag::render_json(d, &c.sources);
        let v: serde_json::Value =
            serde_json::from_str(&json).map_err(|e| format!("bad JSON diagnostic {json}: {e}"))?;
        let keys: Vec<&str> = v.as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
        if JSON_FIELDS.iter().any(|k| !keys.contains(k)) {
            return Err(format!("JSON diagnostic without a contract field: {json}"));
        }
        let _ = diag::render_human(d, &c.sources, false);
    }
    if !c.diags.has_errors() && !c.library && c.ir.is_none() {
        return Err("no error, a show, and no IR".into());
    }
    Ok(())
}

/// `showc fmt`'s properties on `text`: if it parses cleanly, the result
/// parses, formats to itself and keeps every comment; if it compiled (`c`),
/// the result compiles to the same IR (`dir`: where its imports start).
///
/// # Errors
/// A description of the first property that does not hold.
pub fn check_fmt(text: &str, c: Option<&Compiled>, dir: Option<std::path::PathBuf>) -> Result<(), String> {
    let once = match fmt::format_source(text) {
        Ok(s) => s,
        Err(e) if c.is_some() => return Err(format!("the text compiles but does not format: {e:?}")),
        Err(_) => return Ok(()),
    };
    let twice = fmt::format_source(&once).map_err(|e| format!("the formatted text does not parse: {e:?}\n{once}"))?;
    if once != twice {
        return Err(format!("fmt is not idempotent:\n--- once\n{once}\n--- twice\n{twice}"));
    }
    if fmt::comment_texts(text) != fmt::comment_texts(&once) {
        return Err(format!("fmt changed the comments:\n--- before\n{text}\n--- after\n{once}"));
    }
    if let Some(c) = c {
        let name = c.sources.files().next().map_or_else(|| "fuzz.show".to_string(), |(_, f)| f.name.clone());
        let f = driver::compile_bytes(&name, once.as_bytes(), dir);
        if f.diags.has_errors() {
            let shown = diag::render(&f.diags, &f.sources, Format::Human { colour: false });
            return Err(format!("the text compiles, its formatted form does not:\n{shown}\n--- formatted\n{once}"));
        }
        let strip = |c: &Compiled| c.ir.as_ref().map(showc::report::ir_without_spans);
        if strip(c) != strip(&f) {
            return Err(format!("the formatted text lowers to another IR:\n--- formatted\n{once}"));
        }
    }
    Ok(())
}
