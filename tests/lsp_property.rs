//! Random edits of the shipped shows, typed into `showc lsp` one
//! incremental change at a time with requests between them: the server
//! answers every request, and its diagnostics after the last edit are
//! those `showc check --format json` gives on the final text (the front
//! end's; on the paper's shows, after a save, the passes' too).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::lsp::{Client, file_uri};
use proptest::prelude::*;
use serde_json::{Value, json};

/// Pieces typed in: what breaks a show in every way the front end knows
/// (syntax, names, units, types, the timeline), and characters of more
/// than one byte and UTF-16 unit.
const PIECES: &[&str] = &[
    "", "x", "m", "s", "1", "0", " ", "\n", "(", ")", "{", "}", ",", "\"", "//", "×", "°", "²", "😀", "let ", "at ",
    "hold ", "-", "*", "q", "sphere", "km/h", "deg", ":",
];

/// A copy of `shows/` (imports and assets relative to each show work).
fn shows_copy() -> (tempfile::TempDir, Vec<PathBuf>) {
    let dir = tempfile::tempdir().unwrap();
    let status = Command::new("cp").arg("-r").arg(common::root().join("shows")).arg(dir.path()).status().unwrap();
    assert!(status.success());
    let mut shows: Vec<PathBuf> = walk(&dir.path().join("shows"));
    shows.sort();
    (dir, shows)
}

fn walk(d: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else if p.extension().is_some_and(|x| x == "show") {
            out.push(p);
        }
    }
    out
}

/// The protocol position (UTF-16) of a byte offset.
fn position(text: &str, offset: usize) -> [u32; 2] {
    let before = &text[..offset];
    let line = before.matches('\n').count();
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = text[start..offset].encode_utf16().count();
    [u32::try_from(line).unwrap(), u32::try_from(col).unwrap()]
}

fn floor(text: &str, mut i: usize) -> usize {
    i = i.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// What `showc check --format json` says of the file, in the protocol's
/// form as the server gives it: code, severity, range (UTF-16), message
/// (with the help; a place in another file named in front).
fn check_json(path: &Path, text: &str, full: bool) -> Vec<Value> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_showc"));
    cmd.env("SHOWC_CACHE", "off").args(["--format", "json", "check"]).arg(path);
    if !full {
        // The front end's diagnostics, then the work estimate refuses the
        // show before any pass (its own error is left out below).
        cmd.args(["--max-memory", "1kB"]);
    }
    let out = cmd.output().unwrap();
    let name = path.to_string_lossy();
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|d| d.get("code").is_some() && d.get("severity").is_some())
        .filter(|d| !d["code"].as_str().unwrap_or("").starts_with("showc::budget::memory"))
        .map(|d| {
            let here = d["file"].as_str() == Some(&name);
            let range = if here {
                let (s, e) =
                    (d["span"]["start"].as_u64().unwrap() as usize, d["span"]["end"].as_u64().unwrap() as usize);
                let (s, e) = (position(text, s), position(text, e));
                json!({ "start": { "line": s[0], "character": s[1] }, "end": { "line": e[0], "character": e[1] } })
            } else {
                json!({ "start": { "line": 0, "character": 0 }, "end": { "line": 0, "character": 0 } })
            };
            let mut message = d["message"].as_str().unwrap().to_string();
            if !here && let (Some(f), Some(l)) = (d["file"].as_str(), d["line"].as_u64()) {
                message = format!("{f}:{l}: {message}");
            }
            if let Some(h) = d["help"].as_str() {
                message = format!("{message}\nhelp: {h}");
            }
            let severity = match d["severity"].as_str().unwrap() {
                "error" => 1,
                "warning" => 2,
                _ => 3,
            };
            json!({ "code": d["code"], "severity": severity, "range": range, "message": message })
        })
        .collect()
}

/// The server's diagnostics in the same form.
fn server_form(diags: &[Value], source: &str) -> Vec<Value> {
    diags
        .iter()
        .filter(|d| d["source"] == source)
        .map(|d| json!({ "code": d["code"], "severity": d["severity"], "range": d["range"], "message": d["message"] }))
        .collect()
}

/// Types `edits` (place as a fraction of the text, bytes deleted, piece
/// inserted) into the show at `path`, with a hover and a completion after
/// each; the final text.
fn type_edits(c: &mut Client, uri: &str, text: &str, edits: &[(f64, usize, usize)]) -> String {
    let mut text = text.to_string();
    c.open(uri, &text);
    let _ = c.diagnostics(uri, Some(1));
    for (i, &(at, del, piece)) in edits.iter().enumerate() {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
        let s = floor(&text, (at * text.len() as f64) as usize);
        let e = floor(&text, s + del);
        let (ps, pe) = (position(&text, s), position(&text, e));
        let piece = PIECES[piece % PIECES.len()];
        let version = i64::try_from(i).unwrap() + 2;
        c.change(uri, version, [ps, pe], piece);
        text.replace_range(s..e, piece);
        // Every request is answered (an error is an answer; the server
        // must not fall silent or die).
        for method in ["textDocument/hover", "textDocument/completion", "textDocument/definition"] {
            let r = c.request_raw(method, Client::at(uri, ps[0], ps[1]));
            assert!(r.get("result").is_some() || r.get("error").is_some());
        }
        let _ = c.request_raw("textDocument/documentSymbol", json!({ "textDocument": { "uri": uri } }));
        let _ = c.request_raw("textDocument/semanticTokens/full", json!({ "textDocument": { "uri": uri } }));
        let _ = c.request_raw(
            "textDocument/formatting",
            json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 4, "insertSpaces": true } }),
        );
    }
    text
}

fn edits() -> impl Strategy<Value = Vec<(f64, usize, usize)>> {
    prop::collection::vec((0.0f64..1.0, 0usize..12, 0usize..PIECES.len()), 1..8)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn front_end_diagnostics_equal_checks(which in 0usize..64, edits in edits()) {
        let (dir, shows) = shows_copy();
        let path = &shows[which % shows.len()];
        let text = std::fs::read_to_string(path).unwrap();
        let uri = file_uri(path);
        let (mut c, _) = Client::start(dir.path(), &["utf-16"]);
        let last = type_edits(&mut c, &uri, &text, &edits);
        let version = i64::try_from(edits.len()).unwrap() + 1;
        let server = server_form(&c.diagnostics(&uri, Some(version)), "showc");
        std::fs::write(path, &last).unwrap();
        let check = check_json(path, &last, false);
        prop_assert_eq!(server, check, "{} after {:?}", path.display(), edits);
        prop_assert!(c.alive());
        prop_assert_eq!(c.shutdown(), Some(0));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn after_a_save_the_passes_diagnostics_equal_checks_on_the_papers_shows(which in 0usize..6, edits in edits()) {
        let (dir, shows) = shows_copy();
        let paper: Vec<&PathBuf> = shows.iter().filter(|p| p.parent().is_some_and(|d| d.ends_with("paper"))).collect();
        let path = paper[which % paper.len()];
        let text = std::fs::read_to_string(path).unwrap();
        let uri = file_uri(path);
        let (mut c, _) = Client::start(dir.path(), &["utf-16"]);
        let last = type_edits(&mut c, &uri, &text, &edits);
        let version = i64::try_from(edits.len()).unwrap() + 1;
        let _ = c.diagnostics(&uri, Some(version));
        std::fs::write(path, &last).unwrap();
        c.notify("textDocument/didSave", json!({ "textDocument": { "uri": uri } }));
        // The check's hint, then its end.
        let done = loop {
            let d = c.diagnostics(&uri, Some(version));
            if !d.iter().any(|x| x["code"] == "showc::lsp::checking") {
                break d;
            }
        };
        let mut server = server_form(&done, "showc");
        server.extend(server_form(&done, "showc check"));
        let check = check_json(path, &last, true);
        prop_assert_eq!(server, check, "{} after {:?}", path.display(), edits);
        prop_assert_eq!(c.shutdown(), Some(0));
    }
}
