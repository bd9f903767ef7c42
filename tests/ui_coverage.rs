//! Every diagnostic code the compiler defines has a UI case: a file under
//! `tests/ui/` whose `// expect:` line names it. The codes are read from the
//! source itself (`code(showc::stage::name)` in the diagnostic derives, and
//! any `"showc::stage::name"` string), so a new code without a UI case fails
//! here, by name.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Stages whose codes no `.show` file can produce: they come from the
/// command line or from the output folder, not from a show's text, and
/// `tests/cli.rs` covers them. Today: `showc::usage::emit` (an unknown
/// `--emit` item), `showc::usage::args` (arguments clap refuses),
/// `showc::output::exists` (`-o` names a folder holding what showc did not
/// write), `showc::output::holds_input` (`-o` names a folder holding a
/// file the build reads), `showc::output::not_a_folder` (`-o` names a file
/// or a symbolic link) and
/// `showc::output::write` (an output file cannot be written),
/// `showc::interrupt::signal` (SIGINT or SIGTERM), `showc::watch::*`
/// (`showc watch`'s address and port) and `showc::lsp::*` (the language
/// server's hint while a check runs).
const CLI_ONLY_STAGES: &[&str] = &[
    // Command-line usage: flags, arguments, `--emit` items.
    "showc::usage::",
    // The output folder and the files written into it.
    "showc::output::",
    // SIGINT / SIGTERM (tests/output.rs).
    "showc::interrupt::",
    // `showc watch`'s address and port (tests/watch.rs).
    "showc::watch::",
    // .skyc files read by `showc verify` (tests/skyc_import.rs) and written
    // by `showc build` (tests/skyc.rs): not .show input.
    "showc::skyc::",
    // `showc beats FILE` reads an audio file, not a show (tests/music.rs).
    "showc::beats::",
    // The language server's own hints in the editor, while a check runs
    // (tests/lsp.rs).
    "showc::lsp::",
];

/// Single codes no `.show` file can produce, and the test that covers each:
/// `showc::io::changed` needs a mesh or SVG file to change between the
/// front end's check and the goals pass.
const COVERED_ELSEWHERE: &[(&str, &str)] = &[
    ("showc::io::changed", "tests/goals.rs"),
    ("showc::spline::inexact", "tests/spline.rs"),
    ("showc::verify::speed", "tests/verify.rs"),
    ("showc::verify::acceleration", "tests/verify.rs"),
    ("showc::sim::separation", "tests/sim.rs"),
    // A compiler fault, never a show's: the driver's unit tests make it.
    ("showc::stage::not_run", "src/driver.rs"),
    ("showc::stage::not_passed", "src/driver.rs"),
];

fn cli_only(code: &str) -> bool {
    CLI_ONLY_STAGES.iter().any(|p| code.starts_with(p)) || COVERED_ELSEWHERE.iter().any(|(c, _)| *c == code)
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn files(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files(&p, ext, out);
        } else if p.extension().is_some_and(|e| e == ext) {
            out.push(p);
        }
    }
}

/// Whether `s` is a code: `showc::` and two lower-case segments.
fn is_code(s: &str) -> bool {
    let Some(rest) = s.strip_prefix("showc::") else { return false };
    let parts: Vec<&str> = rest.split("::").collect();
    parts.len() == 2
        && parts
            .iter()
            .all(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'))
}

/// The code that starts `text` (after `showc::`), up to the first character
/// that cannot be part of one.
fn take_code(text: &str) -> &str {
    let end = text.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == ':')).unwrap_or(text.len());
    text[..end].trim_end_matches(':')
}

/// Every code defined in `src/`, with the file that defines it.
fn defined_codes() -> Vec<(String, String)> {
    let mut sources = vec![];
    files(&root().join("src"), "rs", &mut sources);
    let mut out = BTreeSet::new();
    for path in sources {
        let whole = std::fs::read_to_string(&path).unwrap();
        // Look-alike codes of a file's unit tests are not the program's.
        let text = whole.split("#[cfg(test)]\nmod tests").next().unwrap_or(&whole);
        let rel = path.strip_prefix(root()).unwrap_or(&path).to_string_lossy().replace('\\', "/");
        for pattern in ["code(showc::", "\"showc::"] {
            for (at, _) in text.match_indices(pattern) {
                let start = at + pattern.len() - "showc::".len();
                let code = take_code(&text[start..]);
                if is_code(code) {
                    out.insert((code.to_string(), rel.clone()));
                }
            }
        }
    }
    out.into_iter().collect()
}

/// Every code some UI case's expect line names.
fn covered_codes() -> BTreeSet<String> {
    let mut cases = vec![];
    files(&root().join("tests/ui"), "show", &mut cases);
    let mut out = BTreeSet::new();
    for path in cases {
        // Bytes: a case may hold invalid UTF-8 after its first line.
        let bytes = std::fs::read(&path).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let first = text.lines().next().unwrap_or("");
        if let Some(rest) = first.trim().strip_prefix("// expect:") {
            out.extend(rest.split(',').map(|c| c.trim().to_string()).filter(|c| is_code(c)));
        }
    }
    out
}

#[test]
fn every_code_has_a_ui_case() {
    let defined = defined_codes();
    let covered = covered_codes();
    let missing: Vec<String> = defined
        .iter()
        .filter(|(code, _)| !covered.contains(code) && !cli_only(code))
        .map(|(code, file)| format!("{code} (defined in {file})"))
        .collect();
    assert!(
        missing.is_empty(),
        "diagnostic codes without a UI case; add a tests/ui/**/*.show file whose `// expect:` line names each:\n  {}",
        missing.join("\n  ")
    );
}

#[test]
fn the_allow_list_is_current() {
    let defined: BTreeSet<String> = defined_codes().into_iter().map(|(c, _)| c).collect();
    for stage in CLI_ONLY_STAGES {
        assert!(
            defined.iter().any(|c| c.starts_with(stage)),
            "{stage}* is allowed as CLI-only but src/ defines no such code: drop it from CLI_ONLY_STAGES"
        );
    }
    for code in covered_codes() {
        assert!(!cli_only(&code), "{code} is treated as CLI-only, yet a UI case produces it: narrow CLI_ONLY_STAGES");
    }
    for (code, test) in COVERED_ELSEWHERE {
        assert!(defined.contains(*code), "{code} is in COVERED_ELSEWHERE but src/ does not define it");
        let text = std::fs::read_to_string(root().join(test)).unwrap();
        assert!(text.contains(code), "{code} is said to be covered by {test}, which does not mention it");
    }
}

#[test]
fn every_expected_code_exists() {
    // A typo in an expect line would fail its own case; this names it once.
    let defined: BTreeSet<String> = defined_codes().into_iter().map(|(c, _)| c).collect();
    let unknown: Vec<String> = covered_codes().into_iter().filter(|c| !defined.contains(c)).collect();
    assert!(unknown.is_empty(), "expect lines name codes that src/ does not define: {unknown:?}");
}

#[test]
fn the_extraction_finds_codes() {
    // Guards the scan itself: if it found nothing, every other test would pass.
    let defined = defined_codes();
    assert!(defined.iter().any(|(c, _)| c == "showc::parse::syntax"), "{defined:?}");
    assert!(defined.iter().any(|(c, _)| c == "showc::units::mismatch"), "{defined:?}");
    assert!(defined.len() > 30, "only {} codes found", defined.len());
}

/// The suite passes on a bare clone: a test reads a file outside the
/// repository (beside its checkout, as CI has them) only through
/// `common::skybrush::external`, which skips that extra case with a message
/// when the file is absent, never with a failed read.
#[test]
fn files_outside_the_repository_are_read_only_where_present() {
    let dir = root().join("tests");
    let mut offenders = Vec::new();
    let mut files = Vec::new();
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    for p in files {
        let text = std::fs::read_to_string(&p).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or_default();
            // A path joined onto the root that climbs out of it (the
            // needles are built so that this line does not match itself).
            let climbs = [concat!("join(", "\"../"), concat!("join(", "\"..\")")];
            if climbs.iter().any(|c| code.contains(c)) && !p.ends_with("common/skybrush.rs") {
                offenders.push(format!("{}:{}: {}", p.display(), n + 1, line.trim()));
            }
        }
    }
    assert!(offenders.is_empty(), "read a file outside the repository directly:\n{}", offenders.join("\n"));
}
