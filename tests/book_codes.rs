//! Keeps the book in step with the compiler:
//!
//! - every diagnostic code the source defines (`code(showc::...)` in
//!   `src/`) has an entry in the diagnostics index, `book/src/diagnostics.md`
//!   (a heading that names it), and the index documents no code that no
//!   longer exists;
//! - every relative link of `SUMMARY.md` and of the chapters points at a
//!   file that exists, and a link's `#anchor` into a chapter names one of
//!   its headings (as mdBook derives heading ids);
//! - every chapter is listed in `SUMMARY.md`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn book_src() -> PathBuf {
    root().join("book/src")
}

/// The diagnostics index chapter.
const INDEX: &str = "diagnostics.md";

fn files_with_ext(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files_with_ext(&p, ext, out);
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
}

/// `showc::a::b` codes at the start of `text` (after the prefix).
fn code_at(text: &str) -> Option<String> {
    let rest = text.strip_prefix("showc::")?;
    let len = rest
        .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == ':'))
        .unwrap_or(rest.len());
    let code = rest[..len].trim_end_matches(':');
    // A code has exactly two segments after `showc`: `showc::stage::name`.
    let parts: Vec<&str> = code.split("::").collect();
    (parts.len() == 2 && parts.iter().all(|p| !p.is_empty())).then(|| format!("showc::{code}"))
}

/// Every diagnostic code defined in `src/`: the `code(showc::...)` of each
/// `#[diagnostic(...)]` and the `"showc::..."` literals of hand-written
/// `Diagnostic::code`s, with the files that define them.
fn source_codes() -> BTreeMap<String, Vec<String>> {
    let mut files = vec![];
    files_with_ext(&root().join("src"), "rs", &mut files);
    let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for f in files {
        let whole = std::fs::read_to_string(&f).unwrap();
        // A file's unit tests may define look-alike codes of their own: they
        // are not the program's.
        let text = whole.split("#[cfg(test)]\nmod tests").next().unwrap_or(&whole);
        // Codes of derived diagnostics, and of hand-written ones (their
        // `code()` returns a string literal).
        for pattern in ["code(showc::", "\"showc::"] {
            for (i, _) in text.match_indices(pattern) {
                if let Some(code) = code_at(&text[i + pattern.len() - "showc::".len()..]) {
                    let rel = f.strip_prefix(root()).unwrap_or(&f).to_string_lossy().replace('\\', "/");
                    let files = out.entry(code).or_default();
                    if !files.contains(&rel) {
                        files.push(rel);
                    }
                }
            }
        }
    }
    out
}

/// Lines of a markdown file outside fenced code blocks, with their numbers.
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut out = vec![];
    let mut fence: Option<&str> = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        match fence {
            Some(f) if t.starts_with(f) => fence = None,
            Some(_) => {}
            None if t.starts_with("```") || t.starts_with("~~~") => fence = Some(&t[..3]),
            None => out.push((i + 1, line)),
        }
    }
    out
}

/// The codes the index documents: those named in its headings.
fn documented_codes(index: &str) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    for (n, line) in prose_lines(index) {
        if !line.starts_with('#') {
            continue;
        }
        for (i, _) in line.match_indices("showc::") {
            if let Some(code) = code_at(&line[i..]) {
                if out.insert(code.clone(), n).is_some() {
                    panic!("{INDEX}:{n}: `{code}` has two headings");
                }
            }
        }
    }
    out
}

#[test]
fn every_diagnostic_code_is_documented() {
    let defined = source_codes();
    assert!(defined.len() > 10, "found only {} codes in src/: is the pattern still `code(showc::...)`?", defined.len());
    let index = std::fs::read_to_string(book_src().join(INDEX)).expect("book/src/diagnostics.md");
    let documented = documented_codes(&index);
    let mut problems = vec![];
    for (code, files) in &defined {
        if !documented.contains_key(code) {
            problems.push(format!(
                "`{code}` (defined in {}) is not documented in book/src/{INDEX}: add a heading for it",
                files.join(", ")
            ));
        }
    }
    for (code, line) in &documented {
        if !defined.contains_key(code) {
            problems.push(format!(
                "book/src/{INDEX}:{line} documents `{code}`, which no longer exists in src/: remove or rename it"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// mdBook's heading id: alphanumerics lowercased, `-` and `_` kept, white
/// space to `-`, everything else dropped.
fn heading_id(text: &str) -> String {
    text.chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '_' || c == '-' {
                Some(c.to_ascii_lowercase())
            } else if c.is_whitespace() {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

/// The visible text of a heading line: `#`s, backticks and link targets
/// dropped.
fn heading_text(line: &str) -> String {
    let t = line.trim_start_matches('#').trim();
    let mut out = String::new();
    let mut rest = t;
    while let Some(i) = rest.find("](") {
        let Some(end) = rest[i..].find(')') else { break };
        out.push_str(&rest[..i]);
        rest = &rest[i + end + 1..];
    }
    out.push_str(rest);
    out.replace(['`', '[', ']', '*'], "")
}

/// The ids of a chapter's headings, numbered like mdBook's for repeats.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = BTreeSet::new();
    for (_, line) in prose_lines(text) {
        if !line.starts_with('#') {
            continue;
        }
        let id = heading_id(&heading_text(line));
        let n = seen.entry(id.clone()).or_insert(0);
        out.insert(if *n == 0 { id.clone() } else { format!("{id}-{n}") });
        *n += 1;
    }
    out
}

/// Removes inline code spans, so that `](` inside them is not a link.
fn without_code_spans(line: &str) -> String {
    let mut out = String::new();
    let mut inside = false;
    for c in line.chars() {
        if c == '`' {
            inside = !inside;
        } else if !inside {
            out.push(c);
        }
    }
    out
}

/// Every `[text](target)` link target of a markdown file, with its line.
fn links(text: &str) -> Vec<(usize, String)> {
    let mut out = vec![];
    for (n, line) in prose_lines(text) {
        let line = without_code_spans(line);
        let mut rest = line.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            out.push((n, after[..end].trim().to_string()));
            rest = &after[end..];
        }
    }
    out
}

fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

#[test]
fn relative_links_resolve() {
    let src = book_src();
    let mut chapters = vec![];
    files_with_ext(&src, "md", &mut chapters);
    let mut problems = vec![];
    let mut anchor_cache: BTreeMap<PathBuf, BTreeSet<String>> = BTreeMap::new();
    for md in &chapters {
        let text = std::fs::read_to_string(md).unwrap();
        let rel = md.strip_prefix(&src).unwrap().to_string_lossy().replace('\\', "/");
        for (line, target) in links(&text) {
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let (path, anchor) = match target.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (target.as_str(), None),
            };
            if path.starts_with('/') {
                problems.push(format!("{rel}:{line}: `{target}` is an absolute path; links are relative"));
                continue;
            }
            let file = if path.is_empty() { md.clone() } else { normalise(&md.parent().unwrap().join(path)) };
            if !file.starts_with(&src) {
                problems.push(format!("{rel}:{line}: `{target}` points outside book/src"));
                continue;
            }
            if !file.is_file() {
                problems.push(format!("{rel}:{line}: `{target}` does not exist"));
                continue;
            }
            if let Some(a) = anchor {
                if file.extension().is_some_and(|x| x == "md") {
                    let ids = anchor_cache
                        .entry(file.clone())
                        .or_insert_with(|| anchors(&std::fs::read_to_string(&file).unwrap()));
                    if !ids.contains(a) {
                        problems.push(format!("{rel}:{line}: `{target}`: no heading with the id `{a}`"));
                    }
                }
            }
        }
    }
    assert!(problems.is_empty(), "broken links in the book:\n{}", problems.join("\n"));
}

#[test]
fn summary_lists_every_chapter() {
    let src = book_src();
    let summary = std::fs::read_to_string(src.join("SUMMARY.md")).expect("book/src/SUMMARY.md");
    let listed: BTreeSet<PathBuf> =
        links(&summary).into_iter().map(|(_, t)| normalise(&src.join(t.split('#').next().unwrap_or("")))).collect();
    assert!(listed.contains(&src.join(INDEX)), "SUMMARY.md does not list {INDEX}");
    let mut chapters = vec![];
    files_with_ext(&src, "md", &mut chapters);
    let missing: Vec<String> = chapters
        .iter()
        .filter(|c| c.file_name().is_some_and(|n| n != "SUMMARY.md") && !listed.contains(*c))
        .map(|c| c.strip_prefix(&src).unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(missing.is_empty(), "chapters not in SUMMARY.md: {}", missing.join(", "));
}

#[test]
fn book_toml_names_the_book() {
    let toml = std::fs::read_to_string(root().join("book/book.toml")).expect("book/book.toml");
    assert!(toml.contains("title = \"showc\""), "book.toml: the title is \"showc\"");
    assert!(toml.contains("src = \"src\""), "book.toml: src = \"src\"");
}

#[test]
fn helpers_work() {
    assert_eq!(code_at("showc::units::missing)"), Some("showc::units::missing".into()));
    assert_eq!(code_at("showc::cli::run"), Some("showc::cli::run".into()));
    assert_eq!(code_at("showc::driver"), None);
    assert_eq!(heading_id(&heading_text("### `showc::parse::too_large`")), "showcparsetoo_large");
    assert_eq!(heading_id(&heading_text("## Quantities and units")), "quantities-and-units");
    assert_eq!(links("see [a](b.md#c) and `[x](y)`"), vec![(1, "b.md#c".to_string())]);
}
