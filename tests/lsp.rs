//! `showc lsp` driven over stdio by a real client (tests/common/lsp.rs):
//! the handshake, diagnostics as you type and after a save, positions in
//! UTF-8 and UTF-16, navigation, rename, formatting, code actions, the
//! outline, and a server that lives through a panic.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use common::lsp::{Client, setup};
use serde_json::{Value, json};

const SHOW: &str = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nlet r = 2 m\n\nshow \"Test\" {\n    fleet 4 × paper_quadrotor\n    at 0 s {\n        sphere(radius: r) at (0 m, 0 m, 10 m)\n    }\n    at 12 s {\n        sphere(radius: r * 2) at (0 m, 0 m, 10 m)\n    }\n}\n";

fn codes(diags: &[Value]) -> Vec<String> {
    diags.iter().map(|d| d["code"].as_str().unwrap_or("").to_string()).collect()
}

#[test]
fn diagnostics_as_you_type_in_both_encodings() {
    // `°` and `×` before the error on its line: 2 bytes and 1 UTF-16 unit
    // each, so the column differs by encoding.
    let text = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"T\" {\n    fleet 4 × paper_quadrotor\n    at 0 s {\n        sphere(radius: 2 m) rotate 90° at (0 m, 0 m, 10 furlong)\n    }\n}\n";
    let (dir, uri) = setup(text);
    let line = text.lines().nth(5).unwrap();
    let bytes = line.find("furlong").unwrap();
    let units = line[..bytes].encode_utf16().count();
    assert_ne!(bytes, units);
    for (offer, want_enc, want_col) in [(vec!["utf-8", "utf-16"], "utf-8", bytes), (vec!["utf-16"], "utf-16", units)] {
        let (mut c, init) = Client::start(dir.path(), &offer);
        assert_eq!(init["capabilities"]["positionEncoding"], want_enc);
        c.open(&uri, text);
        let d = c.diagnostics(&uri, Some(1));
        assert_eq!(codes(&d), ["showc::units::unknown"], "{d:?}");
        assert_eq!(d[0]["range"]["start"], json!({ "line": 5, "character": want_col }), "{want_enc}");
        assert_eq!(d[0]["source"], "showc");
        assert!(d[0]["message"].as_str().unwrap().contains("help:"), "the help comes with the message");
        // An incremental edit that fixes it: the diagnostics go.
        let end = u32::try_from(want_col + "furlong".len()).unwrap();
        let start = u32::try_from(want_col).unwrap();
        c.change(&uri, 2, [[5, start], [5, end]], "m");
        assert_eq!(c.diagnostics(&uri, Some(2)), Vec::<Value>::new());
        assert_eq!(c.shutdown(), Some(0));
    }
}

#[test]
fn navigation_rename_formatting_symbols() {
    let (dir, uri) = setup(SHOW);
    let (mut c, _) = Client::start(dir.path(), &["utf-16"]);
    c.open(&uri, SHOW);
    assert_eq!(c.diagnostics(&uri, Some(1)), Vec::<Value>::new());
    // `r` in `sphere(radius: r)` (line 8) goes to `let r` (line 3).
    let col = SHOW.lines().nth(8).unwrap().find(": r").unwrap() + 2;
    let def = c.request("textDocument/definition", Client::at(&uri, 8, u32::try_from(col).unwrap()));
    assert_eq!(def["uri"], uri);
    assert_eq!(def["range"]["start"], json!({ "line": 3, "character": 4 }));
    // Into the standard library: `sphere` opens its source.
    let def = c.request("textDocument/definition", Client::at(&uri, 8, 9));
    let std_uri = def["uri"].as_str().unwrap();
    assert!(std_uri.ends_with("/std/shapes.show"), "{def}");
    let std_path = std_uri.strip_prefix("file://").unwrap();
    let std_text = std::fs::read_to_string(std_path).unwrap();
    let l = usize::try_from(def["range"]["start"]["line"].as_u64().unwrap()).unwrap();
    assert!(std_text.lines().nth(l).unwrap().starts_with("shape sphere("));
    // References of `r`: the definition and two uses.
    let refs = c.request(
        "textDocument/references",
        json!({ "textDocument": { "uri": uri }, "position": { "line": 3, "character": 4 }, "context": { "includeDeclaration": true } }),
    );
    assert_eq!(refs.as_array().unwrap().len(), 3, "{refs}");
    // Rename `r` to `size`: three edits, and the result compiles clean.
    let edit = c.request(
        "textDocument/rename",
        json!({ "textDocument": { "uri": uri }, "position": { "line": 3, "character": 4 }, "newName": "size" }),
    );
    let edits = edit["changes"][&uri].as_array().unwrap();
    assert_eq!(edits.len(), 3, "{edit}");
    assert!(edits.iter().all(|e| e["newText"] == "size"));
    // A keyword is no name; the standard library is not renamed.
    let bad = c.request_raw(
        "textDocument/rename",
        json!({ "textDocument": { "uri": uri }, "position": { "line": 3, "character": 4 }, "newName": "show" }),
    );
    assert!(bad["error"]["message"].as_str().unwrap().contains("not a name"), "{bad}");
    let std = c.request_raw(
        "textDocument/rename",
        json!({ "textDocument": { "uri": uri }, "position": { "line": 8, "character": 9 }, "newName": "ball" }),
    );
    assert!(std["error"]["message"].as_str().unwrap().contains("standard library"), "{std}");
    // Formatting: a badly indented line comes back as `showc fmt` prints it.
    c.change(&uri, 2, [[6, 0], [6, 4]], "  ");
    let _ = c.diagnostics(&uri, Some(2));
    let f = c.request(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 4, "insertSpaces": true } }),
    );
    assert_eq!(f.as_array().unwrap().len(), 1);
    assert_eq!(f[0]["newText"], SHOW);
    // The outline: the show with its fleet and two keyframes.
    let s = c.request("textDocument/documentSymbol", json!({ "textDocument": { "uri": uri } }));
    let show = s.as_array().unwrap().iter().find(|x| x["name"] == "Test").unwrap();
    let names: Vec<&str> = show["children"].as_array().unwrap().iter().map(|x| x["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["fleet 4 × paper_quadrotor", "at 0 s", "at 12 s"]);
    assert_eq!(c.shutdown(), Some(0));
}

#[test]
fn after_save_the_passes_say_too_small_with_a_fix() {
    let text = std::fs::read_to_string(common::root().join("tests/ui/goals/too_small.show")).unwrap();
    let (dir, uri) = setup(&text);
    let (mut c, _) = Client::start(dir.path(), &["utf-16"]);
    c.open(&uri, &text);
    assert_eq!(c.diagnostics(&uri, Some(1)), Vec::<Value>::new(), "the front end finds nothing");
    c.notify("textDocument/didSave", json!({ "textDocument": { "uri": uri } }));
    // While it runs: the hint, and progress.
    let running = c.diagnostics(&uri, Some(1));
    assert_eq!(codes(&running), ["showc::lsp::checking"]);
    let d = loop {
        let d = c.diagnostics(&uri, Some(1));
        if !codes(&d).contains(&"showc::lsp::checking".to_string()) {
            break d;
        }
    };
    assert_eq!(codes(&d), ["showc::goals::too_small"]);
    assert_eq!(d[0]["source"], "showc check");
    assert!(c.server_requests.iter().any(|(m, _)| m == "window/workDoneProgress/create"));
    // The code action applies the machine-applicable edit: `scale 1.88`.
    let range = d[0]["range"].clone();
    let actions = c.request(
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": uri }, "range": range, "context": { "diagnostics": d } }),
    );
    let preferred: Vec<&Value> = actions.as_array().unwrap().iter().filter(|a| a["isPreferred"] == true).collect();
    assert_eq!(preferred.len(), 1, "{actions}");
    let edits = preferred[0]["edit"]["changes"][&uri].as_array().unwrap();
    assert_eq!(edits[0]["newText"], "scale 1.88 ");
    // An edit makes the check's diagnostics go (their places moved).
    c.change(&uri, 2, [[0, 0], [0, 0]], "\n");
    assert_eq!(c.diagnostics(&uri, Some(2)), Vec::<Value>::new());
    assert_eq!(c.shutdown(), Some(0));
}

#[test]
fn a_newer_edit_cancels_the_running_check() {
    // A show whose passes take a while: the check is cancelled by the edit
    // and never publishes its (older) diagnostics.
    let text = std::fs::read_to_string(common::root().join("shows/paper/fig7_walking_human.show")).unwrap();
    let (dir, uri) = setup(&text);
    let src = common::root().join("shows/paper");
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            let _ = std::process::Command::new("cp").arg("-r").arg(&p).arg(dir.path()).status();
        }
    }
    let (mut c, _) = Client::start(dir.path(), &["utf-16"]);
    c.open(&uri, &text);
    let _ = c.diagnostics(&uri, Some(1));
    c.notify("textDocument/didSave", json!({ "textDocument": { "uri": uri } }));
    assert_eq!(codes(&c.diagnostics(&uri, Some(1))), ["showc::lsp::checking"]);
    c.change(&uri, 2, [[0, 0], [0, 0]], "// edited\n");
    let d = c.diagnostics(&uri, Some(2));
    assert!(!codes(&d).contains(&"showc::lsp::checking".to_string()), "{d:?}");
    // The progress ends, said cancelled; no diagnostics of version 1 come.
    let end =
        c.wait_note(Duration::from_secs(60), |n| n["method"] == "$/progress" && n["params"]["value"]["kind"] == "end");
    assert_eq!(end.unwrap()["params"]["value"]["message"], "cancelled by an edit");
    assert!(c.wait_note(Duration::from_millis(500), |n| n["method"] == "textDocument/publishDiagnostics").is_none());
    assert_eq!(c.shutdown(), Some(0));
}

#[test]
fn unknown_requests_and_bad_params_are_errors_and_the_server_lives_on() {
    let (dir, uri) = setup(SHOW);
    let (mut c, _) = Client::start(dir.path(), &["utf-16"]);
    c.open(&uri, SHOW);
    let _ = c.diagnostics(&uri, Some(1));
    let r = c.request_raw("showc/nothing", json!({}));
    assert_eq!(r["error"]["code"], -32601);
    let r = c.request_raw("textDocument/hover", json!({ "bad": 1 }));
    assert_eq!(r["error"]["code"], -32602);
    // A position far past the end, a document never opened: answers.
    let _ = c.request("textDocument/hover", Client::at(&uri, 9999, 9999));
    assert_eq!(c.request("textDocument/definition", Client::at("file:///nowhere.show", 0, 0)), Value::Null);
    // Typing on the empty line after the last line break (the property
    // test found this slicing past the line's end, caught by the guard).
    let last = u32::try_from(SHOW.lines().count()).unwrap();
    c.change(&uri, 2, [[last, 0], [last, 0]], "// end\n");
    assert_eq!(c.diagnostics(&uri, Some(2)), Vec::<Value>::new());
    assert!(!c.seen.iter().any(|n| n["method"] == "window/logMessage"), "{:?}", c.seen);
    let f = c.request(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 4, "insertSpaces": true } }),
    );
    assert_eq!(f, json!([]), "appended at the end, as showc fmt keeps it");
    assert!(c.alive());
    assert_eq!(c.shutdown(), Some(0));
}

#[test]
fn a_panic_in_a_request_is_caught_logged_and_answered() {
    let (dir, uri) = setup(SHOW);
    let (mut c, _) = Client::start_with(dir.path(), &["utf-16"], &[("SHOWC_LSP_PANIC_ON", "textDocument/hover")]);
    c.open(&uri, SHOW);
    let _ = c.diagnostics(&uri, Some(1));
    let r = c.request_raw("textDocument/hover", Client::at(&uri, 8, 9));
    assert_eq!(r["error"]["code"], -32603, "{r}");
    let log = c.wait_note(Duration::from_secs(5), |n| n["method"] == "window/logMessage").unwrap();
    assert!(log["params"]["message"].as_str().unwrap().contains("the server goes on"), "{log}");
    // It lives on: the next requests are answered.
    let def = c.request("textDocument/definition", Client::at(&uri, 8, 9));
    assert!(def["uri"].as_str().unwrap().ends_with("shapes.show"));
    assert!(c.alive());
    assert_eq!(c.shutdown(), Some(0));
}

#[test]
fn an_imported_file_is_watched() {
    let lib = "// A shape of the show's own.\nshape blob(r: length = 2 m) {\n    sphere(radius: r)\n}\nimport std::shapes::sphere\n";
    let show = "import std::vehicles::paper_quadrotor\nimport \"lib.show\"::{blob}\n\nshow \"W\" {\n    fleet 4 × paper_quadrotor\n    at 0 s {\n        blob() at (0 m, 0 m, 10 m)\n    }\n}\n";
    let (dir, uri) = setup(show);
    std::fs::write(dir.path().join("lib.show"), lib).unwrap();
    let (mut c, _) = Client::start(dir.path(), &["utf-16"]);
    c.open(&uri, show);
    assert_eq!(c.diagnostics(&uri, Some(1)), Vec::<Value>::new());
    // Definition goes into the imported file.
    let def = c.request("textDocument/definition", Client::at(&uri, 6, 9));
    assert!(def["uri"].as_str().unwrap().ends_with("/lib.show"), "{def}");
    assert_eq!(def["range"]["start"]["line"], 1);
    // Rename `blob` from its use: the show and the library both change.
    let edit = c.request(
        "textDocument/rename",
        json!({ "textDocument": { "uri": uri }, "position": { "line": 6, "character": 9 }, "newName": "ball" }),
    );
    let changes = edit["changes"].as_object().unwrap();
    let lib_uri = changes.keys().find(|k| k.ends_with("/lib.show")).unwrap().clone();
    assert_eq!(changes[&uri].as_array().unwrap().len(), 2, "the import and the use: {edit}");
    assert_eq!(changes[&lib_uri].as_array().unwrap().len(), 1, "the definition: {edit}");
    assert_eq!(changes[&lib_uri][0]["range"]["start"], json!({ "line": 1, "character": 6 }));
    // The library breaks on disk: the show's diagnostics say so, unasked.
    std::fs::write(dir.path().join("lib.show"), lib.replace("2 m", "2 furlong")).unwrap();
    let d = c.diagnostics(&uri, Some(1));
    assert_eq!(codes(&d), ["showc::units::unknown"], "{d:?}");
    assert!(d[0]["message"].as_str().unwrap().contains("lib.show:2:"), "{d:?}");
    // Mended: clean again.
    std::fs::write(dir.path().join("lib.show"), lib).unwrap();
    assert_eq!(c.diagnostics(&uri, Some(1)), Vec::<Value>::new());
    assert_eq!(c.shutdown(), Some(0));
}

#[test]
fn memory_after_ten_thousand_edits_stays_within_a_tenth_of_that_after_one_thousand() {
    let (dir, uri) = setup(SHOW);
    let (mut c, _) = Client::start(dir.path(), &["utf-16"]);
    c.open(&uri, SHOW);
    let _ = c.diagnostics(&uri, Some(1));
    // Each edit waits for its diagnostics, so that every one is analysed:
    // a character typed into `let r = 2 m` and taken out again, every
    // third one an error (`2 mq`), with hovers and completions between.
    let mut rss = vec![];
    for v in 2..=10_001i64 {
        let (range, text) = if v % 2 == 0 {
            ([[3, 11], [3, 11]], if v % 3 == 0 { "q" } else { "0" })
        } else {
            ([[3, 11], [3, 12]], "")
        };
        c.change(&uri, v, range, text);
        let _ = c.diagnostics(&uri, Some(v));
        if v % 10 == 0 {
            let _ = c.request("textDocument/hover", Client::at(&uri, 8, 9));
            let _ = c.request("textDocument/documentSymbol", json!({ "textDocument": { "uri": uri } }));
        }
        if v == 1_001 || v == 10_001 {
            rss.push(c.rss_kb().unwrap());
        }
    }
    let (at_1k, at_10k) = (rss[0], rss[1]);
    eprintln!("RSS after 1,000 edits {at_1k} kB, after 10,000 {at_10k} kB");
    #[allow(clippy::cast_precision_loss)]
    let ratio = at_10k as f64 / at_1k as f64;
    assert!(ratio <= 1.1, "RSS grew {ratio:.3}× from 1,000 to 10,000 edits ({at_1k} → {at_10k} kB)");
    assert_eq!(c.shutdown(), Some(0));
}
