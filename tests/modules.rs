//! The module graph: which top-level modules of `src/` use which, read from
//! the source (`crate::X` paths, `use crate::{X, …}` groups), has no
//! cycles. A cycle names its modules and, for each edge, a file that makes
//! it. Unit tests (`#[cfg(test)] mod …`) are left out: like `tests/`, they
//! may use any module. Comments and string literals are left out too.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The text with comments removed and string and character literals
/// emptied (their quotes kept), so that neither can hold a path or a brace.
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if c == b'/' && b.get(i + 1) == Some(&b'*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == b'*' && b.get(i + 1) == Some(&b'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if c == b'r' && (b.get(i + 1) == Some(&b'"') || b.get(i + 1) == Some(&b'#')) && !ident_byte(b, i) {
            // A raw string: r"…", r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&b'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push('r');
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == b'"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&b'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            out.push_str("\"\"");
            i = j;
        } else if c == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if c == b'\'' {
            // A character literal ('x', '\n', '\u{…}') or a lifetime ('a).
            let rest = &text[i + 1..];
            let len = if rest.starts_with('\\') {
                rest.find('\'').map(|k| k + 1)
            } else {
                rest.chars().next().filter(|ch| rest[ch.len_utf8()..].starts_with('\'')).map(|ch| ch.len_utf8())
            };
            match len {
                Some(k) => {
                    out.push_str("' '");
                    i += k + 2;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            let ch = text[i..].chars().next().unwrap();
            out.push(ch);
            i += ch.len_utf8();
        }
    }
    out
}

/// Whether the byte before `i` continues an identifier (so `r` there is
/// not a raw string's prefix).
fn ident_byte(b: &[u8], i: usize) -> bool {
    i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')
}

/// The code without its `#[cfg(test)] mod NAME { … }` blocks.
fn without_tests(code: &str) -> String {
    let mut out = String::new();
    let mut rest = code;
    while let Some(at) = rest.find("#[cfg(test)]") {
        let after = rest[at + "#[cfg(test)]".len()..].trim_start();
        let is_mod = after.starts_with("mod ") || after.starts_with("pub mod ") || after.starts_with("pub(crate) mod ");
        let open = after.find(['{', ';']);
        if !is_mod || open.is_none_or(|k| after.as_bytes()[k] == b';') {
            out.push_str(&rest[..at + 1]);
            rest = &rest[at + 1..];
            continue;
        }
        out.push_str(&rest[..at]);
        let body = &after[open.unwrap()..];
        let mut depth = 0usize;
        let mut end = body.len();
        for (k, ch) in body.char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = k + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        rest = &body[end..];
    }
    out.push_str(rest);
    out
}

/// The top-level modules named after `crate::` in `code`: a path's first
/// segment, or each first segment of a `crate::{…}` group.
fn used(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let ident = |s: &str| -> String { s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect() };
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        let before_ok = at == 0 || !ident_byte(rest.as_bytes(), at);
        let after = &rest[at + "crate::".len()..];
        rest = after;
        if !before_ok {
            continue;
        }
        if let Some(group) = after.strip_prefix('{') {
            // Top-level names of the group: after `{` or a `,` at depth 0.
            let mut depth = 0usize;
            let mut start = true;
            for (k, ch) in group.char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => start = true,
                    c if c.is_whitespace() => {}
                    _ if start => {
                        let name = ident(&group[k..]);
                        if !name.is_empty() {
                            out.insert(name);
                        }
                        start = false;
                    }
                    _ => {}
                }
            }
        } else {
            let name = ident(after);
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

/// Edges between top-level modules, each with a file that makes it.
fn graph() -> BTreeMap<String, BTreeMap<String, String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut top = BTreeSet::new();
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        if p.is_dir() || p.extension().is_some_and(|x| x == "rs") {
            top.insert(name);
        }
    }
    top.remove("lib");
    top.remove("main");
    let mut all = vec![];
    files(&src, &mut all);
    let mut edges: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for f in all {
        let rel = f.strip_prefix(&src).unwrap();
        let module = rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_string();
        if !top.contains(&module) {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let code = without_tests(&code_only(&text));
        let row = edges.entry(module.clone()).or_default();
        for t in used(&code) {
            if t != module && top.contains(&t) {
                row.entry(t).or_insert_with(|| rel.display().to_string());
            }
        }
    }
    edges
}

/// A cycle of `edges`, if there is one (depth-first search).
fn cycle(edges: &BTreeMap<String, BTreeMap<String, String>>) -> Option<Vec<String>> {
    fn visit(
        v: &str,
        edges: &BTreeMap<String, BTreeMap<String, String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(v.to_string(), 1);
        path.push(v.to_string());
        for w in edges.get(v).into_iter().flat_map(|r| r.keys()) {
            match state.get(w.as_str()) {
                Some(1) => {
                    let from = path.iter().position(|p| p == w).unwrap();
                    let mut c = path[from..].to_vec();
                    c.push(w.clone());
                    return Some(c);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(w, edges, state, path) {
                        return Some(c);
                    }
                }
            }
        }
        path.pop();
        state.insert(v.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for v in edges.keys() {
        if !state.contains_key(v.as_str()) {
            if let Some(c) = visit(v, edges, &mut state, &mut vec![]) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn the_top_level_modules_have_no_cycle() {
    let edges = graph();
    assert!(edges.len() > 20, "the source was not found: {edges:?}");
    if let Some(c) = cycle(&edges) {
        let steps: Vec<String> =
            c.windows(2).map(|w| format!("{} → {} ({})", w[0], w[1], edges[&w[0]][&w[1]])).collect();
        panic!("a cycle between modules: {}\n  {}", c.join(" → "), steps.join("\n  "));
    }
}

#[test]
fn the_reader_sees_paths_groups_and_skips_tests_comments_and_strings() {
    let text = "use crate::a::X;\nuse crate::{b::Y, c, d::{e, f}};\n// crate::g\nlet s = \"crate::h\";\nlet r = r#\"crate::i\"#;\nfn k<'a>(x: &'a str) -> char { 'x' }\nlet q = crate::j::f();\n#[cfg(test)]\nmod tests {\n    use crate::k;\n    fn f() { let _ = \"}\"; }\n}\nuse crate::l;\n";
    let names: Vec<String> = used(&without_tests(&code_only(text))).into_iter().collect();
    assert_eq!(names, ["a", "b", "c", "d", "j", "l"]);
    let mut edges: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    edges.entry("x".into()).or_default().insert("y".into(), "x.rs".into());
    assert_eq!(cycle(&edges), None);
    edges.entry("y".into()).or_default().insert("x".into(), "y.rs".into());
    assert_eq!(cycle(&edges), Some(vec!["x".into(), "y".into(), "x".into()]));
}

/// The layers ARCHITECTURE.md gives: a module uses only modules of its own
/// layer or below (within a layer, the graph above has no cycle).
const LAYERS: &[&[&str]] = &[
    &["source", "units", "rng", "text", "progress", "stdlib", "plot"],
    &["diag", "stage", "interrupt", "syntax", "geom", "limits", "lsap", "music"],
    &["ir", "lower", "rotor"],
    &["goals", "assign", "spline", "verify", "sim", "energy", "budget", "cache"],
    &["compiled"],
    &["driver", "tables", "skyc", "report", "html", "preview", "output", "watch", "lsp"],
    &["cli"],
];

#[test]
fn every_module_uses_only_its_layer_or_those_below() {
    let edges = graph();
    let layer = |m: &str| LAYERS.iter().position(|l| l.contains(&m));
    let mut wrong = vec![];
    for (m, row) in &edges {
        let Some(lm) = layer(m) else {
            wrong.push(format!("`{m}` is in no layer: add it to LAYERS and ARCHITECTURE.md"));
            continue;
        };
        for (t, file) in row {
            match layer(t) {
                Some(lt) if lt <= lm => {}
                _ => wrong.push(format!("{m} (layer {lm}) uses {t} ({file})")),
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_outputs_do_not_use_the_driver() {
    // They read a compilation (`compiled`), never run one; their errors are
    // their own.
    let edges = graph();
    for m in ["output", "html", "report", "tables", "skyc", "preview"] {
        let row = edges.get(m).cloned().unwrap_or_default();
        assert!(!row.contains_key("driver"), "{m} uses the driver ({})", row["driver"]);
        assert!(!row.contains_key("cli"), "{m} uses the command line ({})", row["cli"]);
    }
}
