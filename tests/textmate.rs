//! The editors' TextMate grammar (`editors/textmate/show.tmLanguage.json`)
//! held to the language: every reserved word highlighted as a keyword, every
//! unit of the compiler's table as a unit after a number, every built-in as
//! one, and the shipped shows without a token the grammar calls invalid.
//!
//! The grammar's regexes are Oniguruma's (TextMate, VS Code, GitHub and
//! Sublime Text all run them on it), so they are compiled and run here on
//! Oniguruma itself (the `onig` crate), by a small tokenizer that follows
//! VS Code's (vscode-textmate) rules: line by line, the earliest match wins,
//! at a tie the enclosing rule's `end` and then the first pattern listed; a
//! `begin` pushes its rule until its `end`; captures are scoped, and their
//! `patterns` tokenize the captured text. `editors/textmate/render/render.js`
//! runs the grammar on vscode-textmate itself (not in CI: it needs npm).

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use onig::{Regex, Region, SearchOptions};
use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn grammar() -> Value {
    let path = root().join("editors/textmate/show.tmLanguage.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: not JSON: {e}", path.display()))
}

/// Every regex of the grammar, with where it is.
fn regexes<'g>(v: &'g Value, at: String, out: &mut Vec<(String, &'g str)>) {
    match v {
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                regexes(x, format!("{at}[{i}]"), out);
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                match (k.as_str(), x) {
                    ("match" | "begin" | "end" | "while", Value::String(s)) => out.push((format!("{at}.{k}"), s)),
                    _ => regexes(x, format!("{at}.{k}"), out),
                }
            }
        }
        _ => {}
    }
}

/// A tokenizer of one grammar on Oniguruma.
struct Tokenizer {
    grammar: Value,
    compiled: HashMap<String, Regex>,
}

/// A rule on the stack: the rule and the scopes inside it.
struct Frame<'g> {
    rule: &'g Value,
    scopes: Vec<String>,
}

/// A document's scopes, one list per byte (the lines' `\n` included).
struct Scoped {
    text: String,
    scopes: Vec<Vec<String>>,
}

impl Scoped {
    /// The scopes every byte of the `nth` occurrence of `needle` has.
    fn of(&self, needle: &str, nth: usize) -> Vec<String> {
        // A word is found only whole (`in` is not the start of `inner`).
        let word = |c: Option<char>| c.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_');
        let is_word = needle.chars().all(|c| word(Some(c)));
        let whole = |at: usize| {
            !is_word
                || (!word(self.text[..at].chars().next_back()) && !word(self.text[at + needle.len()..].chars().next()))
        };
        let at = self
            .text
            .match_indices(needle)
            .filter(|(at, _)| whole(*at))
            .nth(nth)
            .unwrap_or_else(|| panic!("{needle:?} (#{nth}) not in {:?}", self.text))
            .0;
        let mut common = self.scopes[at].clone();
        for s in &self.scopes[at..at + needle.len()] {
            common.retain(|c| s.contains(c));
        }
        common
    }

    /// Whether every byte of `text[at..at + len]` has a scope starting with
    /// `prefix`.
    fn has_at(&self, at: usize, len: usize, prefix: &str) -> bool {
        self.scopes[at..at + len].iter().all(|b| b.iter().any(|s| s == prefix || s.starts_with(&format!("{prefix}."))))
    }

    /// Whether every byte of the `nth` `needle` has a scope starting with
    /// `prefix`.
    fn has(&self, needle: &str, nth: usize, prefix: &str) -> bool {
        self.of(needle, nth).iter().any(|s| s == prefix || s.starts_with(&format!("{prefix}.")))
    }
}

impl Tokenizer {
    fn new() -> Tokenizer {
        Tokenizer { grammar: grammar(), compiled: HashMap::new() }
    }

    fn regex(&mut self, source: &str) -> &Regex {
        self.compiled
            .entry(source.to_string())
            .or_insert_with(|| Regex::new(source).unwrap_or_else(|e| panic!("Oniguruma refuses {source:?}: {e}")))
    }

    /// The rules a list of patterns stands for, includes resolved.
    fn flatten<'g>(grammar: &'g Value, patterns: &'g Value, seen: &mut HashSet<String>, out: &mut Vec<&'g Value>) {
        let Some(list) = patterns.as_array() else { return };
        for p in list {
            if let Some(inc) = p.get("include").and_then(Value::as_str) {
                let target = match inc {
                    "$self" | "$base" => &grammar["patterns"],
                    name => {
                        let key =
                            name.strip_prefix('#').unwrap_or_else(|| panic!("include {name:?} of another grammar"));
                        let rule = &grammar["repository"][key];
                        assert!(!rule.is_null(), "include {name:?}: no such rule in the repository");
                        if rule.get("match").is_some() || rule.get("begin").is_some() {
                            out.push(rule);
                            continue;
                        }
                        &rule["patterns"]
                    }
                };
                if seen.insert(inc.to_string()) {
                    Self::flatten(grammar, target, seen, out);
                    seen.remove(inc);
                }
            } else if p.get("match").is_some() || p.get("begin").is_some() {
                out.push(p);
            } else {
                Self::flatten(grammar, &p["patterns"], seen, out);
            }
        }
    }

    /// The earliest match among `rules` (and `end`, which wins a tie) in
    /// `text[from..]`.
    fn earliest<'g>(
        &mut self,
        text: &str,
        from: usize,
        end: Option<&str>,
        rules: &[&'g Value],
    ) -> Option<(Option<&'g Value>, Region)> {
        let mut best: Option<(usize, Option<&'g Value>, Region)> = None;
        let mut consider = |t: &mut Tokenizer, source: &str, rule: Option<&'g Value>| {
            let mut region = Region::new();
            let found = t.regex(source).search_with_options(
                text,
                from,
                text.len(),
                SearchOptions::SEARCH_OPTION_NONE,
                Some(&mut region),
            );
            if let Some(at) = found {
                if best.as_ref().is_none_or(|(b, _, _)| at < *b) {
                    best = Some((at, rule, region));
                }
            }
        };
        if let Some(e) = end {
            consider(self, e, None);
        }
        for r in rules {
            let source = r.get("match").or_else(|| r.get("begin")).and_then(Value::as_str).unwrap_or_default();
            consider(self, source, Some(r));
        }
        best.map(|(_, r, region)| (r, region))
    }

    /// Scopes the groups of a match, and tokenizes the groups that have
    /// `patterns`.
    fn captures(&mut self, grammar: &Value, line: &str, region: &Region, caps: &Value, scopes: &mut [Vec<String>]) {
        let Some(caps) = caps.as_object() else { return };
        let mut groups: Vec<(usize, &Value)> = caps.iter().filter_map(|(k, v)| Some((k.parse().ok()?, v))).collect();
        groups.sort_by_key(|(i, _)| *i);
        for (i, cap) in groups {
            let Some((s, e)) = region.pos(i) else { continue };
            if let Some(name) = cap.get("name").and_then(Value::as_str) {
                for b in &mut scopes[s..e] {
                    b.push(name.to_string());
                }
            }
            if cap.get("patterns").is_some() {
                let mut rules = Vec::new();
                Self::flatten(grammar, &cap["patterns"], &mut HashSet::new(), &mut rules);
                let part = &line[..e];
                let mut pos = s;
                while pos < e {
                    let Some((Some(rule), r)) = self.earliest(part, pos, None, &rules) else { break };
                    let Some((ms, me)) = r.pos(0) else { break };
                    if me == ms {
                        pos = ms + part[ms..].chars().next().map_or(1, char::len_utf8);
                        continue;
                    }
                    if let Some(name) = rule.get("name").and_then(Value::as_str) {
                        for b in &mut scopes[ms..me] {
                            b.push(name.to_string());
                        }
                    }
                    let inner = rule.get("captures").cloned().unwrap_or(Value::Null);
                    self.captures(grammar, line, &r, &inner, scopes);
                    pos = me;
                }
            }
        }
    }

    /// Tokenizes a document.
    fn tokenize(&mut self, text: &str) -> Scoped {
        let grammar = self.grammar.clone();
        let base = vec![grammar["scopeName"].as_str().unwrap_or_default().to_string()];
        let mut stack: Vec<Frame<'_>> = vec![Frame { rule: &grammar, scopes: base }];
        let mut out = Scoped { text: String::new(), scopes: Vec::new() };
        for raw in text.split('\n') {
            let line = format!("{raw}\n");
            let mut scopes: Vec<Vec<String>> = vec![Vec::new(); line.len()];
            let mut pos = 0;
            let mut pushed_at: Option<usize> = None;
            loop {
                let frame = stack.last().unwrap_or_else(|| panic!("the root rule was popped"));
                let mut rules = Vec::new();
                Self::flatten(&grammar, &frame.rule["patterns"], &mut HashSet::new(), &mut rules);
                let end = if stack.len() > 1 { frame.rule.get("end").and_then(Value::as_str) } else { None };
                let here = frame.scopes.clone();
                let found = self.earliest(&line, pos, end, &rules);
                let Some((rule, region)) = found else {
                    for b in &mut scopes[pos..] {
                        b.clone_from(&here);
                    }
                    break;
                };
                let Some((s, e)) = region.pos(0) else { break };
                for b in &mut scopes[pos..s] {
                    b.clone_from(&here);
                }
                for b in &mut scopes[s..e] {
                    b.clone_from(&here);
                }
                match rule {
                    None => {
                        let top = stack.pop().unwrap_or_else(|| panic!("nothing to pop"));
                        let caps = top.rule.get("endCaptures").or_else(|| top.rule.get("captures"));
                        self.captures(&grammar, &line, &region, caps.unwrap_or(&Value::Null), &mut scopes);
                    }
                    Some(r) if r.get("begin").is_some() => {
                        assert!(
                            !(e == s && pushed_at == Some(s)),
                            "two empty begins at byte {s} of {raw:?}: the grammar loops"
                        );
                        pushed_at = Some(s);
                        let mut inner = here.clone();
                        if let Some(name) = r.get("name").and_then(Value::as_str) {
                            inner.push(name.to_string());
                            for b in &mut scopes[s..e] {
                                b.push(name.to_string());
                            }
                        }
                        let caps = r.get("beginCaptures").or_else(|| r.get("captures"));
                        self.captures(&grammar, &line, &region, caps.unwrap_or(&Value::Null), &mut scopes);
                        if let Some(c) = r.get("contentName").and_then(Value::as_str) {
                            inner.push(c.to_string());
                        }
                        stack.push(Frame { rule: r, scopes: inner });
                    }
                    Some(r) => {
                        if let Some(name) = r.get("name").and_then(Value::as_str) {
                            for b in &mut scopes[s..e] {
                                b.push(name.to_string());
                            }
                        }
                        let caps = r.get("captures").cloned().unwrap_or(Value::Null);
                        self.captures(&grammar, &line, &region, &caps, &mut scopes);
                    }
                }
                // An end pops and a begin pushes, so an empty one moves on.
                pos = if e > pos || rule.is_none_or(|r| r.get("begin").is_some()) {
                    e
                } else {
                    // An empty match that pushes nothing: step over a character.
                    let step = line[pos..].chars().next().map_or(1, char::len_utf8);
                    for b in &mut scopes[pos..pos + step] {
                        b.clone_from(&here);
                    }
                    pos + step
                };
                if pos >= line.len() {
                    break;
                }
            }
            out.text.push_str(&line);
            out.scopes.extend(scopes);
        }
        out
    }
}

/// The scopes a reserved word may have.
const KEYWORD_SCOPES: [&str; 3] = ["keyword", "storage.type", "constant.language"];

#[test]
fn the_grammar_is_json_for_show_files_and_every_include_resolves() {
    let g = grammar();
    assert_eq!(g["scopeName"], "source.show");
    assert_eq!(g["fileTypes"], serde_json::json!(["show"]));
    let text = serde_json::to_string(&g).unwrap_or_default();
    let repo = g["repository"].as_object().unwrap_or_else(|| panic!("no repository"));
    for piece in text.split("\"include\":\"").skip(1) {
        let name = &piece[..piece.find('"').unwrap_or(0)];
        if name != "$self" && name != "$base" {
            let key = name.strip_prefix('#').unwrap_or_else(|| panic!("include {name:?} of another grammar"));
            assert!(repo.contains_key(key), "include {name:?}: no such rule");
        }
    }
}

#[test]
fn every_regex_compiles_on_oniguruma() {
    let g = grammar();
    let mut all = Vec::new();
    regexes(&g, "$".into(), &mut all);
    assert!(all.len() > 50, "only {} regexes", all.len());
    let refused: Vec<String> =
        all.iter().filter_map(|(at, re)| Regex::new(re).err().map(|e| format!("{at}: {re:?}: {e}"))).collect();
    assert!(refused.is_empty(), "Oniguruma refuses:\n{}", refused.join("\n"));
}

#[test]
fn every_reserved_word_is_a_keyword_wherever_it_stands() {
    let mut t = Tokenizer::new();
    let contexts = [
        ("at the top", "{}\n"),
        ("in a show", "show \"t\" {{\n    {}\n}}\n"),
        ("in a keyframe", "show \"t\" {{\n    at 0 s {{\n        {}\n    }}\n}}\n"),
        ("in a shape's body", "shape s() {{\n    {}\n}}\n"),
        ("after a value", "let a = b {} c\n"),
    ];
    let mut missing = Vec::new();
    for kw in showc::syntax::KEYWORDS {
        for (where_, template) in contexts {
            let (before, after) = template.split_once("{}").unwrap_or((template, ""));
            let unescape = |x: &str| x.replace("{{", "{").replace("}}", "}");
            let doc = format!("{}{kw}{}", unescape(before), unescape(after));
            let at = unescape(before).len();
            let scoped = t.tokenize(&doc);
            let scopes = &scoped.scopes[at];
            if !scopes.iter().any(|s| KEYWORD_SCOPES.iter().any(|k| s.starts_with(&format!("{k}.")))) {
                missing.push(format!("`{kw}` {where_}: {scopes:?}"));
            }
        }
    }
    assert!(missing.is_empty(), "reserved words not highlighted as keywords:\n{}", missing.join("\n"));
}

#[test]
fn every_unit_of_the_compiler_is_a_unit_after_a_number() {
    let mut t = Tokenizer::new();
    let mut wrong = Vec::new();
    let names: Vec<&str> = showc::units::unit_names().collect();
    assert!(names.len() >= 20 && names.contains(&"km") && names.contains(&"°"), "{names:?}");
    for u in names {
        for (line, unit) in [
            (format!("let a = 3 {u}"), u.to_string()),
            (format!("let a = 2.5e3{u}"), u.to_string()),
            (format!("let a = 1_000 {u}/s"), format!("{u}/s")),
            (format!("let a = 4 m/{u}²"), format!("m/{u}²")),
            (format!("let a = 4 {u}^-2 * 2"), format!("{u}^-2")),
            (format!("show \"t\" {{\n site {{ max_altitude 9 {u}, min_altitude .5 {u}·{u} }}\n}}"), format!("{u}·{u}")),
        ] {
            let s = t.tokenize(&line);
            let at = line.find(&unit).unwrap_or_else(|| panic!("{unit:?} not in {line:?}"));
            if !s.has_at(at, unit.len(), "keyword.other.unit") {
                wrong.push(format!("{unit:?} in {line:?}: {:?}", s.scopes[at]));
            }
            let number = line.split(' ').find(|w| w.starts_with(|c: char| c.is_ascii_digit() || c == '.'));
            let number = number.map(|n| n.trim_end_matches(|c: char| !c.is_ascii_digit())).unwrap_or_default();
            let n = line.find(number).unwrap_or_else(|| panic!("{number:?} not in {line:?}"));
            if number.is_empty() || !s.has_at(n, number.len(), "constant.numeric") {
                wrong.push(format!("the number {number:?} in {line:?}: {:?}", s.scopes[n]));
            }
        }
    }
    assert!(wrong.is_empty(), "units not highlighted:\n{}", wrong.join("\n"));
}

#[test]
fn a_word_the_compiler_would_refuse_as_a_unit_is_marked_invalid() {
    let mut t = Tokenizer::new();
    for (line, word) in [("let a = 3 meters", "meters"), ("let v = 2 m/sec", "sec"), ("let f = 5 kmh", "kmh")] {
        let s = t.tokenize(line);
        assert!(s.has(word, 0, "invalid.illegal.unit"), "{word:?} in {line:?}: {:?}", s.of(word, 0));
        assert!(!s.has(word, 0, "keyword.other.unit"), "{word:?} in {line:?}: {:?}", s.of(word, 0));
    }
    // What the grammar never reads as a unit: a name that only starts like
    // one, a keyword, a viewpoint's clause word, the fleet's `x`.
    let s = t.tokenize("show \"t\" {\n    fleet 15 x drone\n    viewpoint v at (0 m, 0 m, 0 m) weight 0.5 eye 1.7 m\n    at 2 s hold 3 s { a }\n}\nlet b = 2 show_drone");
    for (word, scope) in [
        ("x", "keyword.operator.times"),
        ("drone", "entity.name.type"),
        ("eye", "keyword.other.clause"),
        ("hold", "keyword.other.option"),
        ("show_drone", "variable.other"),
    ] {
        assert!(s.has(word, 0, scope), "{word:?}: {:?}", s.of(word, 0));
        assert!(!s.has(word, 0, "keyword.other.unit") && !s.has(word, 0, "invalid"), "{word:?}: {:?}", s.of(word, 0));
    }
}

#[test]
fn every_built_in_function_is_highlighted_as_one() {
    let mut t = Tokenizer::new();
    for (name, _) in showc::lower::value::Builtin::ALL {
        let line = format!("let a = {name}(1, b: 2)");
        let s = t.tokenize(&line);
        assert!(s.has(name, 0, "support.function.builtin"), "{name}: {:?}", s.of(name, 0));
    }
    // A user's function or shape, and one from a module.
    let s = t.tokenize("let a = ring(major: 3 m) + std::shapes::torus(minor: 1 m) + @sphere(2 m)");
    assert!(s.has("ring", 0, "entity.name.function"), "{:?}", s.of("ring", 0));
    assert!(s.has("torus", 0, "entity.name.function"), "{:?}", s.of("torus", 0));
    assert!(s.has("shapes", 0, "entity.name.namespace"), "{:?}", s.of("shapes", 0));
    assert!(s.has("major", 0, "variable.parameter"), "{:?}", s.of("major", 0));
    assert!(s.has("minor", 0, "variable.parameter"), "{:?}", s.of("minor", 0));
    assert!(s.has("@sphere", 0, "support.function.intrinsic"), "{:?}", s.of("@sphere", 0));
}

/// A show with every construct of the language, and what each piece is.
const EVERYTHING: &str = r##"// a line comment
/* a block comment
   over two lines */
import std::vehicles::show_drone
import std::shapes::{sphere, torus as ring}
import "parts.show"::*

vehicle big: show_drone {
    max_speed 12 km/h
}

shape halo(radius: length = 2 m, tint: colour = #ff8800) {
    let inner = radius * 0.5
    for i in 0..4 { @torus(radius, inner) at (0 m, 0 m, i * 1 m) }
}

let title = "Caf\u{e9} \"Lumi\u{e8}re\"\tat night\q"
let spacing = 2 m

show "Everything" {
    fleet 15 × show_drone
    launch grid(spacing: 3 m) at (0 m, 10 m, 0 m)
    land at 60 s
    frames 2 Hz
    let rings = for j in 0..count { ring() }
    music "track.mp3" offset 2 s
    tempo 120 bpm meter 4/4 downbeat 0.5 s
    viewpoint lawn at (0 m, -70 m, 1.7 m) weight inf fov 60°
    viewpoint stand area rect(centre: (0 m, -50 m), size: (60 m, 20 m)) eye 1.7 m spacing 2 m share 0.3
    viewpoint area polygon([(0 m, 0 m), (1 m, 0 m), (0 m, 1 m)]) density 0.5
    assignment { balance energy, balance_weight 2 }
    site {
        audience_distance 50 m
        keep_out { corners [(30 m, -20 m), (60 m, -20 m), (60 m, 20 m)], ceiling 25 m }
    }
    at bar 1 "intro" ease in_out hold 2 s using 12 spare park {
        ball: sphere(radius: 4 m) color #F80 rotate (90°, 0°, 0°) scale 2 at (0 m, 0 m, 12 m)
    }
    at beat 21 dark { halo() lights off }
    after 5 s { ring(major: 3 m).centre if true { sphere() } else { sphere() } and not false }
    at 1 min "bad" { sphere() color #12345g }
}
"##;

#[test]
fn every_construct_gets_its_scope() {
    let mut t = Tokenizer::new();
    let s = t.tokenize(EVERYTHING);
    let expect: &[(&str, usize, &str)] = &[
        ("// a line comment", 0, "comment.line.double-slash"),
        ("over two lines */", 0, "comment.block"),
        ("/* a block", 0, "comment.block"),
        ("import", 0, "keyword.control.import"),
        ("std", 0, "entity.name.namespace"),
        ("vehicles", 0, "entity.name.namespace"),
        ("::", 0, "punctuation.separator.namespace"),
        ("show_drone", 0, "variable.other.import"),
        ("torus", 0, "variable.other.import"),
        ("as", 0, "keyword.control.import"),
        ("\"parts.show\"", 0, "string.quoted.double"),
        ("*", 2, "keyword.operator.wildcard"),
        ("vehicle", 0, "storage.type"),
        ("big", 0, "entity.name.type.vehicle"),
        ("show_drone", 1, "entity.other.inherited-class"),
        ("max_speed", 0, "support.type.property-name"),
        ("km/h", 0, "keyword.other.unit"),
        ("shape", 0, "storage.type"),
        ("halo", 0, "entity.name.function"),
        ("radius", 0, "variable.parameter"),
        ("length", 0, "entity.name.type"),
        ("tint", 0, "variable.parameter"),
        ("#ff8800", 0, "constant.other.color"),
        ("let", 0, "storage.type"),
        ("inner", 0, "variable.other.constant"),
        ("for", 0, "keyword.control"),
        ("i", 0, "variable.other"),
        ("in", 0, "keyword.control"),
        ("..", 0, "keyword.operator.range"),
        ("@torus", 0, "support.function.intrinsic"),
        ("\\u{e9}", 0, "constant.character.escape"),
        ("\\\"", 0, "constant.character.escape"),
        ("\\t", 0, "constant.character.escape"),
        ("\\q", 0, "invalid.illegal.escape"),
        ("Caf", 0, "string.quoted.double"),
        ("spacing", 0, "variable.other.constant"),
        ("show", 1, "storage.type"),
        ("\"Everything\"", 0, "string.quoted.double"),
        ("fleet", 0, "keyword.other.statement"),
        ("×", 0, "keyword.operator.times"),
        ("show_drone", 2, "entity.name.type.vehicle"),
        ("launch", 0, "keyword.other.statement"),
        ("grid", 0, "support.function.builtin"),
        ("spacing", 1, "variable.parameter"),
        ("land", 0, "keyword.other.statement"),
        ("at", 2, "keyword.control.timeline"),
        ("frames", 0, "keyword.other.statement"),
        ("Hz", 0, "keyword.other.unit"),
        ("rings", 0, "variable.other.constant"),
        ("j", 0, "variable.other.loop"),
        ("count", 0, "variable.other"),
        ("music", 0, "keyword.other.statement"),
        ("offset", 0, "keyword.other.clause"),
        ("tempo", 0, "keyword.other.statement"),
        ("bpm", 0, "keyword.other.unit"),
        ("meter", 0, "keyword.other.clause"),
        ("4/4", 0, "constant.numeric"),
        ("downbeat", 0, "keyword.other.clause"),
        ("viewpoint", 0, "keyword.other.statement"),
        ("at", 3, "keyword.other.clause"),
        ("at", 4, "keyword.control.timeline"),
        ("at", 7, "keyword.control.timeline"),
        ("lawn", 0, "entity.name.label"),
        ("weight", 0, "keyword.other.clause"),
        ("inf", 0, "constant.language"),
        ("fov", 0, "keyword.other.clause"),
        ("°", 0, "keyword.other.unit"),
        ("stand", 0, "entity.name.label"),
        ("area", 0, "keyword.other.clause"),
        ("rect", 0, "entity.name.function"),
        ("centre", 0, "variable.parameter"),
        ("eye", 0, "keyword.other.clause"),
        ("spacing", 2, "keyword.other.clause"),
        ("share", 0, "keyword.other.clause"),
        ("area", 1, "keyword.other.clause"),
        ("density", 0, "keyword.other.clause"),
        ("assignment", 0, "entity.name.tag.settings"),
        ("balance", 0, "support.type.property-name"),
        ("balance_weight", 0, "support.type.property-name"),
        ("site", 0, "entity.name.tag.settings"),
        ("audience_distance", 0, "support.type.property-name"),
        ("keep_out", 0, "support.type.property-name"),
        ("corners", 0, "support.type.property-name"),
        ("ceiling", 0, "support.type.property-name"),
        ("bar", 0, "keyword.other.musical"),
        ("\"intro\"", 0, "string.quoted.double"),
        ("ease", 0, "keyword.other.option"),
        ("in_out", 0, "support.constant"),
        ("hold", 0, "keyword.other.option"),
        ("using", 0, "keyword.other.option"),
        ("spare", 0, "keyword.other.option"),
        ("park", 0, "support.constant"),
        ("ball", 0, "entity.name.label"),
        ("color", 0, "keyword.other.modifier"),
        ("#F80", 0, "constant.other.color"),
        ("rotate", 0, "keyword.other.modifier"),
        ("scale", 0, "keyword.other.modifier"),
        ("at", 5, "keyword.other.modifier"),
        ("beat", 0, "keyword.other.musical"),
        ("dark", 0, "keyword.other.option"),
        ("lights", 0, "keyword.other.modifier"),
        ("off", 0, "keyword.other.modifier"),
        ("after", 0, "keyword.control.timeline"),
        ("centre", 1, "variable.other.property"),
        ("if", 0, "keyword.control"),
        ("true", 0, "constant.language"),
        ("else", 0, "keyword.control"),
        ("and", 0, "keyword.operator"),
        ("not", 0, "keyword.operator"),
        ("min", 0, "keyword.other.unit"),
        ("#12345g", 0, "invalid.illegal.color"),
    ];
    let wrong: Vec<String> = expect
        .iter()
        .filter(|(needle, nth, scope)| !s.has(needle, *nth, scope))
        .map(|(needle, nth, scope)| format!("{needle:?} (#{nth}) is not {scope}: {:?}", s.of(needle, *nth)))
        .collect();
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // The show ended where it did: the last line is outside every rule.
    let last = EVERYTHING.rfind('}').unwrap_or(0);
    assert_eq!(s.scopes[last + 1], vec!["source.show".to_string()]);
}

/// Every `.show` file under a folder.
fn shows(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            shows(&p, out);
        } else if p.extension().is_some_and(|x| x == "show") {
            out.push(p);
        }
    }
}

#[test]
fn no_shipped_show_has_a_token_the_grammar_calls_invalid() {
    let mut files = Vec::new();
    for d in ["shows", "stdlib", "book/src/reference"] {
        shows(&root().join(d), &mut files);
    }
    files.sort();
    assert!(files.len() >= 20, "{files:?}");
    let mut t = Tokenizer::new();
    let mut bad = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let s = t.tokenize(&text);
        for (i, scopes) in s.scopes.iter().enumerate() {
            if let Some(inv) = scopes.iter().find(|x| x.starts_with("invalid.")) {
                let line = s.text[..i].matches('\n').count() + 1;
                bad.push(format!("{}:{line}: {inv}", f.display()));
            }
        }
        // Every rule that a file opens, it closes: the file's last byte
        // is at the top level.
        assert_eq!(s.scopes.last().map(Vec::len), Some(1), "{}: a rule left open at the end", f.display());
    }
    bad.dedup();
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn the_vscode_extension_carries_this_grammar_and_starts_showc_lsp() {
    let dir = root().join("editors/vscode");
    let read =
        |name: &str| std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("editors/vscode/{name}: {e}"));
    let json = |name: &str| -> Value {
        serde_json::from_str(&read(name)).unwrap_or_else(|e| panic!("editors/vscode/{name}: not JSON: {e}"))
    };
    let package = json("package.json");
    let c = &package["contributes"];
    assert_eq!(c["languages"][0]["id"], "show");
    assert_eq!(c["languages"][0]["extensions"], serde_json::json!([".show"]));
    assert_eq!(c["grammars"][0]["language"], "show");
    assert_eq!(c["grammars"][0]["scopeName"], "source.show");
    // The extension's copy is the grammar itself (`npm run sync-grammar`).
    let copy = c["grammars"][0]["path"].as_str().unwrap_or_default();
    let source = std::fs::read_to_string(root().join("editors/textmate/show.tmLanguage.json")).unwrap_or_default();
    assert!(
        read(copy) == source,
        "editors/vscode/{copy} differs from editors/textmate/show.tmLanguage.json: run `npm run sync-grammar` in editors/vscode"
    );
    let config = json(c["languages"][0]["configuration"].as_str().unwrap_or_default());
    assert_eq!(config["comments"]["lineComment"], "//");
    assert_eq!(config["comments"]["blockComment"], serde_json::json!(["/*", "*/"]));
    for pair in ["{", "[", "("] {
        assert!(config["brackets"].as_array().is_some_and(|b| b.iter().any(|p| p[0] == pair)), "bracket {pair}");
        assert!(config["autoClosingPairs"].as_array().is_some_and(|b| b.iter().any(|p| p["open"] == pair)), "{pair}");
    }
    for key in ["increaseIndentPattern", "decreaseIndentPattern"] {
        let re = config["indentationRules"][key].as_str().unwrap_or_else(|| panic!("no {key}"));
        assert!(Regex::new(re).is_ok(), "{key}: {re:?}");
    }
    assert_eq!(c["configuration"]["properties"]["showc.path"]["default"], "showc");
    let commands: Vec<&str> =
        c["commands"].as_array().map(|a| a.iter().filter_map(|x| x["command"].as_str()).collect()).unwrap_or_default();
    assert!(commands.contains(&"showc.restartServer") && commands.contains(&"showc.previewAt"), "{commands:?}");
    assert!(package["dependencies"]["vscode-languageclient"].is_string());
    let main = read(package["main"].as_str().unwrap_or_default().trim_start_matches("./"));
    for needle in ["args: ['lsp']", "'showc.previewAt'", "openExternal", "'showc.restartServer'", "get('path')"] {
        assert!(main.contains(needle), "extension.js lacks {needle}");
    }
}

#[test]
fn every_book_example_that_compiles_is_highlighted_without_an_invalid_token_or_an_open_rule() {
    let mut chapters = Vec::new();
    let mut stack = vec![root().join("book/src")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                chapters.push(p);
            }
        }
    }
    chapters.sort();
    let mut t = Tokenizer::new();
    let (mut blocks, mut bad) = (0, Vec::new());
    for f in &chapters {
        let text = std::fs::read_to_string(f).unwrap_or_default();
        let mut rest = text.as_str();
        while let Some(open) = rest.find("```show\n") {
            let body = &rest[open + 8..];
            let Some(end) = body.find("\n```") else { break };
            let src = &body[..end];
            rest = &body[end..];
            // Only the examples the corpus test compiles without an error.
            if !src.starts_with("// expect: ok") {
                continue;
            }
            blocks += 1;
            let s = t.tokenize(src);
            let at = text.len() - rest.len();
            let line = text[..at].matches('\n').count();
            if let Some(inv) = s.scopes.iter().flatten().find(|x| x.starts_with("invalid.")) {
                bad.push(format!("{}: the block ending on line {line}: {inv}", f.display()));
            }
            if s.scopes.last().map(Vec::len) != Some(1) {
                bad.push(format!("{}: the block ending on line {line} leaves a rule open", f.display()));
            }
        }
    }
    assert!(blocks >= 40, "only {blocks} blocks");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
