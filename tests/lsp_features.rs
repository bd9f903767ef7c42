//! `showc lsp`'s hover, completion, semantic tokens, inlay hints and code
//! lenses, driven over stdio by the test client (tests/common/lsp.rs).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::lsp::{Client, file_uri, setup};
use serde_json::{Value, json};

const SHOW: &str = "import std::vehicles::paper_quadrotor
import std::shapes::sphere
import std::colors::red

// The sphere's radius.
let r = 2 m
let _pace = 12 km/h

show \"Features\" {
    fleet 4 × paper_quadrotor
    at 0 s {
        sphere(radius: r) rotate 90° at (0 m, 0 m, 10 m)
    }
    at 12 s \"big\" hold 2 s {
        sphere(radius: r * 2) colour red at (0 m, 0 m, 10 m)
    }
}
";

/// The line and UTF-16 column of the first `needle` on line `line`, plus
/// `plus` characters.
fn at(text: &str, line: u32, needle: &str, plus: usize) -> (u32, u32) {
    let l = text.lines().nth(line as usize).unwrap();
    let b = l.find(needle).unwrap_or_else(|| panic!("{needle} on line {line}: {l}"));
    (line, u32::try_from(l[..b].encode_utf16().count() + plus).unwrap())
}

fn hover(c: &mut Client, uri: &str, (line, ch): (u32, u32)) -> String {
    let h = c.request("textDocument/hover", Client::at(uri, line, ch));
    h["contents"]["value"].as_str().unwrap_or_else(|| panic!("no hover at {line}:{ch}: {h}")).to_string()
}

fn labels(items: &Value) -> Vec<String> {
    items.as_array().unwrap().iter().map(|i| i["label"].as_str().unwrap().to_string()).collect()
}

fn open(text: &str, encodings: &[&str]) -> (tempfile::TempDir, String, Client) {
    let (dir, uri) = setup(text);
    let (mut c, _) = Client::start(dir.path(), encodings);
    c.open(&uri, text);
    let _ = c.diagnostics(&uri, Some(1));
    (dir, uri, c)
}

#[test]
fn hover_says_quantities_shapes_vehicles_lets_and_keywords() {
    let (_dir, uri, mut c) = open(SHOW, &["utf-16"]);
    let h = hover(&mut c, &uri, at(SHOW, 6, "12", 1));
    assert!(h.contains("3.333 m/s (speed)"), "{h}");
    let h = hover(&mut c, &uri, at(SHOW, 11, "90°", 0));
    assert!(h.contains("1.571 rad (angle)"), "{h}");
    // A shape from the standard library: its signature and doc comment.
    let h = hover(&mut c, &uri, at(SHOW, 11, "sphere", 2));
    assert!(h.contains("shape sphere(radius: length = 1 m)"), "{h}");
    assert!(h.contains("A ball."), "{h}");
    assert!(h.contains("std::shapes"), "{h}");
    // The fleet's vehicle: its lowered limits.
    let h = hover(&mut c, &uri, at(SHOW, 9, "paper_quadrotor", 3));
    assert!(h.contains("max speed: 3.5 m/s"), "{h}");
    assert!(h.contains("max acceleration: 2 m/s²"), "{h}");
    assert!(h.contains("The quadrotor of the paper's simulations"), "{h}");
    // A let: its value, its own doc comment.
    let h = hover(&mut c, &uri, at(SHOW, 11, ": r", 2));
    assert!(h.contains("let r = 2 m"), "{h}");
    assert!(h.contains("2 m (length)"), "{h}");
    // A named argument is the parameter: type and default.
    let h = hover(&mut c, &uri, at(SHOW, 11, "radius", 1));
    assert!(h.contains("radius: length = 1 m"), "{h}");
    assert!(h.contains("parameter of `shape sphere`"), "{h}");
    // A colour from std::colors.
    let h = hover(&mut c, &uri, at(SHOW, 14, "red", 1));
    assert!(h.contains("#ff0000"), "{h}");
    // A keyword.
    let h = hover(&mut c, &uri, at(SHOW, 13, "hold", 1));
    assert!(h.contains("holds still"), "{h}");
    // A keyframe head before any check: its show time and vehicles.
    let h = hover(&mut c, &uri, at(SHOW, 13, "at 12", 0));
    assert!(h.contains("show time: 12 s"), "{h}");
    assert!(h.contains("vehicles: 4 of 4"), "{h}");
    assert!(h.contains("save the show"), "{h}");
    // A module of an import path: the standard library's own words.
    let h = hover(&mut c, &uri, at(SHOW, 1, "shapes", 2));
    assert!(h.contains("the shapes a show draws"), "{h}");
    // Nothing in a comment.
    let h = c.request("textDocument/hover", Client::at(&uri, 4, 5));
    assert_eq!(h, Value::Null);
    assert_eq!(c.shutdown(), Some(0));
}

#[test]
fn hover_gives_a_users_own_shape_and_its_doc() {
    let text = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\n// Two balls, `gap` apart.\nshape pair(gap: length = 4 m, size: length = 1 m) {\n    sphere(radius: size) at (gap / 2, 0 m, 0 m) + sphere(radius: size) at (-gap / 2, 0 m, 0 m)\n}\n\nshow \"Own\" {\n    fleet 8 × paper_quadrotor\n    at 0 s {\n        pair(gap: 6 m) at (0 m, 0 m, 10 m)\n    }\n}\n\n// A slower one.\nvehicle slow: paper_quadrotor {\n    max_speed 2 m/s\n}\n";
    let (_dir, uri, mut c) = open(text, &["utf-16"]);
    let h = hover(&mut c, &uri, at(text, 11, "pair", 1));
    assert!(h.contains("shape pair(gap: length = 4 m, size: length = 1 m)"), "{h}");
    assert!(h.contains("Two balls, `gap` apart."), "{h}");
    // A vehicle the fleet does not fly: what it writes and inherits.
    let h = hover(&mut c, &uri, at(text, 16, "slow", 1));
    assert!(h.contains("A slower one."), "{h}");
    assert!(h.contains("- max_speed: 2 m/s\n"), "{h}");
    assert!(h.contains("- radius: 0.35 m (from `paper_quadrotor`)"), "{h}");
    assert!(!h.contains("3.5 m/s"), "overridden: {h}");
    // Completion inside its call: its parameters, the given one left out.
    let (l, ch) = at(text, 11, "6 m)", 3);
    c.change(&uri, 2, [[l, ch], [l, ch]], ", ");
    let _ = c.diagnostics(&uri, Some(2));
    let items = c.request("textDocument/completion", Client::at(&uri, l, ch + 2));
    let names = labels(&items);
    assert!(!names.contains(&"gap".to_string()), "given already: {names:?}");
    let size = items.as_array().unwrap().iter().find(|i| i["label"] == "size").expect("size offered");
    assert_eq!(size["insertText"], "size: ");
    assert!(size["documentation"]["value"].as_str().unwrap().contains("Two balls"), "{size}");
    assert_eq!(c.shutdown(), Some(0));
}

#[test]
fn completion_in_context() {
    // Typing a call, a unit and a keyframe option in a show that then does
    // not parse: each is offered from the text around the cursor.
    let (_dir, uri, mut c) = open(SHOW, &["utf-16"]);
    // `sphere(` on a new line of the second keyframe.
    c.change(&uri, 2, [[14, 0], [14, 0]], "        sphere(\n");
    let _ = c.diagnostics(&uri, Some(2));
    let items = c.request("textDocument/completion", Client::at(&uri, 14, 15));
    let radius = items.as_array().unwrap().iter().find(|i| i["label"] == "radius").expect("radius offered");
    assert_eq!(radius["detail"], "length = 1 m");
    assert!(radius["documentation"]["value"].as_str().unwrap().contains("A ball."), "{radius}");
    // `10 ` after `hold`: units, metres among them, with their dimension.
    c.change(&uri, 3, [[14, 0], [14, 15]], "        sphere(radius: 10 ");
    let _ = c.diagnostics(&uri, Some(3));
    let items = c.request("textDocument/completion", Client::at(&uri, 14, 26));
    let names = labels(&items);
    for u in ["m", "s", "m/s", "deg", "km/h"] {
        assert!(names.contains(&u.to_string()), "{u} in {names:?}");
    }
    let kmh = items.as_array().unwrap().iter().find(|i| i["label"] == "km/h").unwrap();
    assert_eq!(kmh["detail"], "speed");
    // After a placement: the modifiers.
    c.change(&uri, 4, [[14, 0], [14, 26]], "        sphere(radius: 1 m) ");
    let _ = c.diagnostics(&uri, Some(4));
    let names = labels(&c.request("textDocument/completion", Client::at(&uri, 14, 28)));
    for m in ["at", "rotate", "scale", "colour", "lights off"] {
        assert!(names.contains(&m.to_string()), "{m} in {names:?}");
    }
    // After `colour `: the colours, those not imported with their import.
    c.change(&uri, 5, [[14, 0], [14, 28]], "        sphere(radius: 1 m) colour ");
    let _ = c.diagnostics(&uri, Some(5));
    let items = c.request("textDocument/completion", Client::at(&uri, 14, 35));
    let names = labels(&items);
    assert!(names.contains(&"red".to_string()) && names.contains(&"gold".to_string()), "{names:?}");
    assert!(!names.contains(&"sphere".to_string()), "a shape is no colour: {names:?}");
    let gold = items.as_array().unwrap().iter().find(|i| i["label"] == "gold").unwrap();
    assert_eq!(gold["additionalTextEdits"][0]["newText"], "import std::colors::gold\n");
    assert_eq!(gold["additionalTextEdits"][0]["range"]["start"], json!({ "line": 3, "character": 0 }));
    // A keyframe head's options, on a new keyframe after the last.
    c.change(&uri, 6, [[14, 0], [14, 35]], "");
    c.change(&uri, 7, [[17, 0], [17, 0]], "    at 20 s \n");
    let _ = c.diagnostics(&uri, Some(7));
    let names = labels(&c.request("textDocument/completion", Client::at(&uri, 17, 12)));
    assert_eq!(names, ["hold", "using", "ease", "spare", "dark"]);
    // A show's statements at the start of a line.
    c.change(&uri, 8, [[17, 0], [17, 12]], "    ");
    let _ = c.diagnostics(&uri, Some(8));
    let names = labels(&c.request("textDocument/completion", Client::at(&uri, 17, 4)));
    for k in ["fleet", "launch", "land", "viewpoint", "at", "after", "music", "tempo", "assignment"] {
        assert!(names.contains(&k.to_string()), "{k} in {names:?}");
    }
    // Inside a keyframe block: names in scope (the let, the shape, an
    // import) and no vehicle.
    let names = labels(&c.request("textDocument/completion", Client::at(&uri, 14, 0)));
    for n in ["r", "sphere", "red", "for"] {
        assert!(names.contains(&n.to_string()), "{n} in {names:?}");
    }
    assert!(!names.contains(&"paper_quadrotor".to_string()), "{names:?}");
    // Top level: the items' keywords.
    let names = labels(&c.request("textDocument/completion", Client::at(&uri, 3, 0)));
    assert_eq!(names, ["import", "vehicle", "shape", "let", "show"]);
    // `import std::` gives the modules; `import std::shapes::` their items.
    c.change(&uri, 9, [[3, 0], [3, 0]], "import std::\n");
    let _ = c.diagnostics(&uri, Some(9));
    let names = labels(&c.request("textDocument/completion", Client::at(&uri, 3, 12)));
    assert_eq!(names, ["vehicles", "shapes", "colors"]);
    c.change(&uri, 10, [[3, 12], [3, 12]], "shapes::");
    let _ = c.diagnostics(&uri, Some(10));
    let items = c.request("textDocument/completion", Client::at(&uri, 3, 20));
    let torus = items.as_array().unwrap().iter().find(|i| i["label"] == "torus").expect("torus offered");
    assert!(torus["documentation"]["value"].as_str().unwrap().contains("A ring around Z"), "{torus}");
    assert_eq!(c.shutdown(), Some(0));
}

/// Decodes semantic tokens back to (word, type name) with the document's
/// text, counting columns in `enc`.
fn decode(text: &str, data: &[u64], types: &[String], utf8: bool) -> Vec<(String, String)> {
    let lines: Vec<&str> = text.split('\n').collect();
    let (mut line, mut col) = (0usize, 0usize);
    data.chunks(5)
        .map(|t| {
            let (dl, ds, len, ty) = (t[0] as usize, t[1] as usize, t[2] as usize, t[3] as usize);
            line += dl;
            col = if dl == 0 { col + ds } else { ds };
            let l = lines[line];
            let word = if utf8 {
                l[col..col + len].to_string()
            } else {
                let units: Vec<u16> = l.encode_utf16().collect();
                String::from_utf16(&units[col..col + len]).unwrap()
            };
            (word, types[ty].clone())
        })
        .collect()
}

#[test]
fn semantic_tokens_decode_to_the_words_in_both_encodings() {
    for (offer, utf8) in [(vec!["utf-8", "utf-16"], true), (vec!["utf-16"], false)] {
        let (dir, uri) = setup(SHOW);
        let (mut c, init) = Client::start(dir.path(), &offer);
        c.open(&uri, SHOW);
        let _ = c.diagnostics(&uri, Some(1));
        let legend = &init["capabilities"]["semanticTokensProvider"]["legend"];
        let types: Vec<String> =
            legend["tokenTypes"].as_array().unwrap().iter().map(|t| t.as_str().unwrap().to_string()).collect();
        let mods = legend["tokenModifiers"].as_array().unwrap();
        let unit_bit = 1 << mods.iter().position(|m| m == "unit").unwrap();
        let r = c.request("textDocument/semanticTokens/full", json!({ "textDocument": { "uri": uri } }));
        let data: Vec<u64> = r["data"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        let words = decode(SHOW, &data, &types, utf8);
        let has = |w: &str, t: &str| words.iter().any(|(a, b)| a == w && b == t);
        for (w, t) in [
            ("import", "keyword"),
            ("std", "namespace"),
            ("vehicles", "namespace"),
            ("paper_quadrotor", "type"),
            ("sphere", "function"),
            ("red", "variable"),
            ("// The sphere's radius.", "comment"),
            ("r", "variable"),
            ("12", "number"),
            ("\"Features\"", "string"),
            ("fleet", "keyword"),
            ("×", "operator"),
            ("radius", "property"),
            ("rotate", "keyword"),
            ("90", "number"),
            ("°", "number"),
            ("hold", "keyword"),
            ("*", "operator"),
        ] {
            assert!(has(w, t), "`{w}` as {t} ({}): {words:?}", if utf8 { "utf-8" } else { "utf-16" });
        }
        // The line with `×` and `°`: every token is its word, in order.
        let line11: Vec<&(String, String)> = {
            let mut line = 0;
            let mut out = vec![];
            for (t, w) in data.chunks(5).zip(&words) {
                line += t[0];
                if line == 11 {
                    out.push(w);
                }
            }
            out
        };
        let want = ["sphere", "radius", "r", "rotate", "90", "°", "at", "0", "m", "0", "m", "10", "m"];
        assert_eq!(line11.iter().map(|(w, _)| w.as_str()).collect::<Vec<_>>(), want);
        // The units carry the unit modifier.
        let mut line = 0;
        let mut col = 0;
        let mut unit_words = vec![];
        for t in data.chunks(5) {
            line += t[0];
            col = if t[0] == 0 { col + t[1] } else { t[1] };
            if t[4] & unit_bit != 0 {
                let l = SHOW.lines().nth(usize::try_from(line).unwrap()).unwrap();
                let c0 = usize::try_from(col).unwrap();
                let len = usize::try_from(t[2]).unwrap();
                let w = if utf8 {
                    l[c0..c0 + len].to_string()
                } else {
                    String::from_utf16(&l.encode_utf16().collect::<Vec<_>>()[c0..c0 + len]).unwrap()
                };
                unit_words.push(w);
            }
        }
        assert!(unit_words.contains(&"km/h".to_string()) && unit_words.contains(&"°".to_string()), "{unit_words:?}");
        assert!(!unit_words.contains(&"12".to_string()));
        assert_eq!(c.shutdown(), Some(0));
    }
}

fn hints(c: &mut Client, uri: &str, lines: (u32, u32)) -> Vec<(u64, String)> {
    let r = c.request(
        "textDocument/inlayHint",
        json!({ "textDocument": { "uri": uri }, "range": {
            "start": { "line": lines.0, "character": 0 }, "end": { "line": lines.1, "character": 0 } } }),
    );
    r.as_array()
        .unwrap()
        .iter()
        .map(|h| (h["position"]["line"].as_u64().unwrap(), h["label"].as_str().unwrap().to_string()))
        .collect()
}

#[test]
fn inlay_hints_and_lenses_carry_counts_flight_times_and_the_preview() {
    // Five vehicles, the second keyframe drawn by three of them.
    let text = SHOW.replace("fleet 4", "fleet 5").replace("hold 2 s {", "hold 2 s using 3 {");
    let (dir, uri, mut c) = open(&text, &["utf-16"]);
    // Before any check: the vehicle count of the keyframe without `using`.
    assert_eq!(hints(&mut c, &uri, (0, 20)), [(10, "5 vehicles".to_string())]);
    // Only those in the range.
    assert_eq!(hints(&mut c, &uri, (12, 20)), Vec::<(u64, String)>::new());
    // After a save and its check: the flight times.
    c.notify("textDocument/didSave", json!({ "textDocument": { "uri": uri } }));
    loop {
        let d = c.diagnostics(&uri, Some(1));
        if !d.iter().any(|x| x["code"] == "showc::lsp::checking") {
            break;
        }
    }
    let h = hints(&mut c, &uri, (0, 20));
    let flights: Vec<&(u64, String)> = h.iter().filter(|(_, l)| l.starts_with("⟶ flight ")).collect();
    assert_eq!(flights.len(), 2, "{h:?}");
    let secs = |l: &str| l.trim_start_matches("⟶ flight ").trim_end_matches(" s").parse::<f64>().unwrap();
    let (f0, f1) = (secs(&flights[0].1), secs(&flights[1].1));
    assert!(f0 > 0.0 && (f1 - f0 - 12.0).abs() < 0.01, "flight = show time plus the takeoff: {f0} {f1}");
    assert_eq!((flights[0].0, flights[1].0), (10, 13));
    // Hover says it too; after an edit both say the figure is stale.
    let h = hover(&mut c, &uri, at(&text, 13, "at 12", 1));
    assert!(h.contains(&format!("flight time: {}", flights[1].1.trim_start_matches("⟶ flight "))), "{h}");
    assert!(h.contains("vehicles: 3 of 5"), "{h}");
    c.change(&uri, 2, [[17, 0], [17, 0]], "\n");
    let _ = c.diagnostics(&uri, Some(2));
    let h = hover(&mut c, &uri, at(&text, 13, "at 12", 1));
    assert!(h.contains("(from the last check, before your latest edit)"), "{h}");
    let h = hints(&mut c, &uri, (0, 20));
    assert!(h.iter().any(|(l, s)| *l == 13 && s.ends_with("(before your latest edit)")), "{h:?}");
    // The lenses: the preview at each keyframe's show time, not built yet.
    let lenses = c.request("textDocument/codeLens", json!({ "textDocument": { "uri": uri } }));
    let lenses = lenses.as_array().unwrap();
    assert_eq!(lenses.len(), 2);
    assert_eq!(lenses[1]["range"]["start"]["line"], 13);
    assert_eq!(lenses[1]["command"]["title"], "▶ Preview at 12 s (run showc build first)");
    assert_eq!(lenses[1]["command"]["command"], "showc.previewAt");
    let page = dir.path().join("build/test/preview.html");
    let want = format!("file://{}#st=12&paused=1", page.display());
    assert_eq!(lenses[1]["command"]["arguments"][0], want);
    assert_eq!(lenses[0]["command"]["arguments"][0], want.replace("st=12", "st=0"));
    // Once built, the title says nothing more.
    std::fs::create_dir_all(page.parent().unwrap()).unwrap();
    std::fs::write(&page, "<html></html>").unwrap();
    let lenses = c.request("textDocument/codeLens", json!({ "textDocument": { "uri": uri } }));
    assert_eq!(lenses[1]["command"]["title"], "▶ Preview at 12 s");
    assert_eq!(c.shutdown(), Some(0));
}

#[test]
fn every_position_of_the_shipped_examples_is_answered() {
    // Hover and completion at every character, tokens and hints of the
    // whole file: answers, never an error (a panic would be one).
    for name in ["shows/examples/music_pulse.show", "shows/examples/gem_site.show", "shows/paper/fig2_human.show"] {
        let path = common::root().join(name);
        let text = std::fs::read_to_string(&path).unwrap();
        let uri = file_uri(&path);
        for offer in [vec!["utf-8"], vec!["utf-16"]] {
            let (mut c, _) = Client::start(path.parent().unwrap(), &offer);
            c.open(&uri, &text);
            let _ = c.diagnostics(&uri, Some(1));
            let mut hovers = 0;
            for (l, line) in text.lines().enumerate() {
                let l = u32::try_from(l).unwrap();
                let units = if offer[0] == "utf-8" { line.len() } else { line.encode_utf16().count() };
                for ch in 0..=u32::try_from(units).unwrap() {
                    let h = c.request("textDocument/hover", Client::at(&uri, l, ch));
                    hovers += usize::from(!h.is_null());
                    let _ = c.request("textDocument/completion", Client::at(&uri, l, ch));
                }
            }
            assert!(hovers > text.lines().count(), "{name}: {hovers} hovers");
            let t = c.request("textDocument/semanticTokens/full", json!({ "textDocument": { "uri": uri } }));
            assert!(t["data"].as_array().unwrap().len() > 50, "{name}");
            let _ = hints(&mut c, &uri, (0, 9999));
            let _ = c.request("textDocument/codeLens", json!({ "textDocument": { "uri": uri } }));
            assert!(c.alive());
            assert_eq!(c.shutdown(), Some(0));
        }
    }
}

#[test]
fn a_show_typed_line_by_line_is_answered_at_every_step() {
    // The text as it is while typed: every line cut in half, the rest not
    // written yet. Completion, hover, tokens and hints answer each.
    let path = common::root().join("shows/examples/music_pulse.show");
    let text = std::fs::read_to_string(&path).unwrap();
    let (dir, uri) = setup(&text);
    let (mut c, _) = Client::start(dir.path(), &["utf-16"]);
    c.open(&uri, &text);
    let _ = c.diagnostics(&uri, Some(1));
    let lines: Vec<&str> = text.lines().collect();
    for (k, line) in lines.iter().enumerate() {
        let half: String = line.chars().take(line.chars().count() / 2).collect();
        let typed = format!("{}{half}", lines[..k].iter().map(|l| format!("{l}\n")).collect::<String>());
        let version = i64::try_from(k).unwrap() + 2;
        c.notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": uri, "version": version }, "contentChanges": [{ "text": typed }] }),
        );
        let _ = c.diagnostics(&uri, Some(version));
        let (l, ch) = (u32::try_from(k).unwrap(), u32::try_from(half.encode_utf16().count()).unwrap());
        let _ = c.request("textDocument/completion", Client::at(&uri, l, ch));
        let _ = c.request("textDocument/hover", Client::at(&uri, l, ch.saturating_sub(1)));
        let _ = c.request("textDocument/semanticTokens/full", json!({ "textDocument": { "uri": uri } }));
        let _ = hints(&mut c, &uri, (0, l + 1));
        let _ = c.request("textDocument/codeLens", json!({ "textDocument": { "uri": uri } }));
    }
    assert!(c.alive());
    assert_eq!(c.shutdown(), Some(0));
}
