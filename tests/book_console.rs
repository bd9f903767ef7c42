//! The book's console blocks are tests: every ```console block of the book
//! (and of the README) that runs `showc` is run, and what it prints is
//! compared with what the block shows, so that the book cannot describe an
//! older program.
//!
//! Each chapter is one test with a folder of its own, which stands for the
//! reader's clone: `stdlib/` and `shows/` are there, and the chapter's
//! files appear as the reader makes them. The blocks run in the chapter's
//! order, in that folder, so that a later block sees what an earlier one
//! wrote. Hidden HTML comments on the lines before a block say what the
//! reader did between blocks:
//!
//! - `<!-- file: NAME -->` before any fenced block: the block's text is the
//!   file NAME (a leading `// expect:` line, which is for the show tests,
//!   left out); `<!-- file: NAME #TAG -->` also names that version TAG.
//! - `<!-- use: NAME #TAG -->` before a console block: the file NAME is the
//!   version TAG (of any chapter).
//! - `<!-- setup: COMMAND -->` before a console block: a shell command run
//!   first, unseen (what the prose asks the reader to do).
//! - `<!-- zip: NAME | ENTRY = JSON | ... -->` before a console block: the
//!   file NAME is a zip archive of those entries (a `.skyc` file made for
//!   the example).
//! - `<!-- fixture: NAME -->` before a console block: NAME is Skybrush's
//!   own example show, `test-show.skyc`, where it is beside the checkout;
//!   where it is not, the block is skipped with a line saying so.
//! - `<!-- no-run: REASON -->` before a console block: not run, and the
//!   reason is required (a `cargo` command, a run of minutes, a key
//!   pressed).
//!
//! A console block is lines `$ COMMAND` (a trailing `\` continues it), each
//! followed by what it prints, stdout and stderr interleaved as a terminal
//! shows them. A line `...` or `…` stands for any number of lines. Before
//! the comparison, SHA-256 digests (64 hex digits) become `<sha256>` on
//! both sides, and trailing spaces go. `alias` lines are the reader's way
//! of putting `showc` on the path, which the test does itself.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use libtest_mimic::{Arguments, Failed, Trial};

mod common;

fn root() -> PathBuf {
    common::root()
}

/// A zip archive of the entries given, stored.
fn zip_of(entries: &[(String, String)]) -> Result<Vec<u8>, String> {
    use std::io::Write;
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, text) in entries {
        z.start_file(name.as_str(), opts).map_err(|e| e.to_string())?;
        z.write_all(text.as_bytes()).map_err(|e| e.to_string())?;
    }
    Ok(z.finish().map_err(|e| e.to_string())?.into_inner())
}

/// One directive, from a hidden comment before a block.
#[derive(Debug, Clone)]
enum Directive {
    File { name: String, tag: Option<String> },
    Use { name: String, tag: String },
    Setup(String),
    Zip { name: String, entries: Vec<(String, String)> },
    Fixture(String),
    NoRun(String),
}

/// A fenced block of a chapter, with the directives before it.
#[derive(Debug, Clone)]
struct Block {
    /// The line of the opening fence, from 1.
    line: usize,
    /// The fence's info string (`console`, `show`, ...).
    info: String,
    text: String,
    directives: Vec<Directive>,
}

fn parse_directive(comment: &str) -> Result<Option<Directive>, String> {
    let body = comment.trim();
    let Some((key, rest)) = body.split_once(':') else { return Ok(None) };
    let rest = rest.trim();
    let named = |rest: &str| -> (String, Option<String>) {
        match rest.split_once('#') {
            Some((n, t)) => (n.trim().to_string(), Some(t.trim().to_string())),
            None => (rest.to_string(), None),
        }
    };
    Ok(Some(match key.trim() {
        "file" => {
            let (name, tag) = named(rest);
            Directive::File { name, tag }
        }
        "use" => match named(rest) {
            (name, Some(tag)) => Directive::Use { name, tag },
            _ => return Err(format!("`use: {rest}` needs a #TAG")),
        },
        "setup" => Directive::Setup(rest.to_string()),
        "zip" => {
            let mut parts = rest.split(" | ");
            let name = parts.next().unwrap_or_default().trim().to_string();
            let mut entries = vec![];
            for p in parts {
                let (entry, json) = p.split_once(" = ").ok_or_else(|| format!("`{p}` is not ENTRY = JSON"))?;
                entries.push((entry.trim().to_string(), json.trim().to_string()));
            }
            Directive::Zip { name, entries }
        }
        "fixture" => Directive::Fixture(rest.to_string()),
        "no-run" if rest.is_empty() => return Err("`no-run:` needs its reason".into()),
        "no-run" => Directive::NoRun(rest.to_string()),
        _ => return Ok(None),
    }))
}

/// The fenced blocks of a Markdown text, each with the directives of the
/// comment lines just before it.
fn blocks(text: &str) -> Result<Vec<Block>, String> {
    let mut out = vec![];
    let mut pending: Vec<Directive> = vec![];
    let mut open: Option<Block> = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(b) = &mut open {
            if t == "```" {
                out.push(open.take().ok_or("unreachable")?);
            } else {
                b.text.push_str(line);
                b.text.push('\n');
            }
            continue;
        }
        if let Some(info) = t.strip_prefix("```") {
            open = Some(Block {
                line: i + 1,
                info: info.trim().to_string(),
                text: String::new(),
                directives: std::mem::take(&mut pending),
            });
        } else if let Some(c) = t.strip_prefix("<!--").and_then(|c| c.strip_suffix("-->")) {
            if let Some(d) = parse_directive(c).map_err(|e| format!("line {}: {e}", i + 1))? {
                pending.push(d);
            }
        } else if !t.is_empty() {
            // Directives hold for the block right after them only.
            pending.clear();
        }
    }
    Ok(out)
}

/// The text of a file block, without the show tests' `// expect:` line.
fn file_text(text: &str) -> String {
    match text.split_once('\n') {
        Some((first, rest)) if first.trim_start().starts_with("// expect:") => rest.to_string(),
        _ => text.to_string(),
    }
}

/// One command of a console block and what it is shown to print.
struct Step {
    command: String,
    expected: Vec<String>,
}

fn steps(text: &str) -> Vec<Step> {
    let mut out: Vec<Step> = vec![];
    let mut continued = false;
    for line in text.lines() {
        if continued {
            if let Some(s) = out.last_mut() {
                s.command.push('\n');
                s.command.push_str(line);
                continued = line.ends_with('\\');
            }
            continue;
        }
        if let Some(c) = line.strip_prefix("$ ") {
            out.push(Step { command: c.to_string(), expected: vec![] });
            continued = c.ends_with('\\');
        } else if let Some(s) = out.last_mut() {
            s.expected.push(line.to_string());
        }
    }
    out
}

/// A line as both sides are compared: digests and trailing spaces go.
fn normal(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let chars: Vec<char> = line.trim_end().chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let run = chars[i..].iter().take_while(|c| c.is_ascii_hexdigit()).count();
        let bounded = |j: usize| j >= chars.len() || !chars[j].is_ascii_alphanumeric();
        if run == 64 && (i == 0 || !chars[i - 1].is_ascii_alphanumeric()) && bounded(i + 64) {
            out.push_str("<sha256>");
            i += 64;
        } else {
            out.push(chars[i]);
            i += 1;
        }
    }
    out
}

fn is_wildcard(line: &str) -> bool {
    matches!(line.trim(), "..." | "…")
}

/// Whether `got` matches `want`, where a wildcard line of `want` stands for
/// any number of lines.
fn matches(want: &[String], got: &[String]) -> bool {
    // ok[i][j]: want[i..] matches got[j..].
    let (n, m) = (want.len(), got.len());
    let mut ok = vec![vec![false; m + 1]; n + 1];
    ok[n][m] = true;
    for i in (0..n).rev() {
        for j in (0..=m).rev() {
            ok[i][j] = if is_wildcard(&want[i]) {
                ok[i + 1][j] || (j < m && ok[i][j + 1])
            } else {
                j < m && normal(&want[i]) == normal(&got[j]) && ok[i + 1][j + 1]
            };
        }
    }
    ok[0][0]
}

/// Runs one console block's commands in `dir`, in one shell, so that
/// `echo $?` sees the exit code of the command before it; what each
/// printed.
fn run_block(dir: &Path, setup: &[String], steps: &[Step]) -> Result<Vec<Vec<String>>, String> {
    const MARK: &str = "\u{1e}showc-book-step";
    let mut script = String::from("rc=0\n");
    for s in setup {
        script.push_str(&format!(
            "{{ {s}\n}} >/dev/null 2>&1 || {{ echo 'setup failed: {}' >&2; exit 99; }}\n",
            s.replace('\'', "")
        ));
    }
    for s in steps {
        script.push_str(&format!("echo '{MARK}'\n"));
        if s.command.trim_start().starts_with("alias ") {
            continue;
        }
        // `(exit $rc)` gives the command the exit code of the one before.
        script.push_str(&format!("(exit $rc); {} 2>&1\nrc=$?\n", s.command));
    }
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_showc"));
    let bin_dir = bin.parent().ok_or("the binary has no folder")?;
    let path = std::env::var_os("PATH").unwrap_or_default();
    let mut paths = vec![bin_dir.to_path_buf()];
    paths.extend(std::env::split_paths(&path));
    let out = Command::new("sh")
        .arg("-c")
        .arg(&script)
        .current_dir(dir)
        .env("PATH", std::env::join_paths(paths).map_err(|e| e.to_string())?)
        .env("NO_COLOR", "1")
        // Each block runs every pass: none reads another's results.
        .env("SHOWC_CACHE", "off")
        .env_remove("SHOWC_HEARTBEAT_SECONDS")
        .output()
        .map_err(|e| format!("sh: {e}"))?;
    if out.status.code() == Some(99) {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let mut parts: Vec<Vec<String>> = vec![];
    for line in text.lines() {
        if line == MARK {
            parts.push(vec![]);
        } else if let Some(p) = parts.last_mut() {
            p.push(line.to_string());
        }
    }
    if parts.len() != steps.len() {
        return Err(format!("the shell ran {} of {} commands: {text}", parts.len(), steps.len()));
    }
    Ok(parts)
}

/// The book's chapters in reading order (SUMMARY.md's), then the README.
fn chapters() -> Vec<PathBuf> {
    let src = root().join("book/src");
    let summary = std::fs::read_to_string(src.join("SUMMARY.md")).unwrap_or_default();
    let mut out = vec![];
    for part in summary.split("](").skip(1) {
        if let Some(end) = part.find(')') {
            let p = src.join(&part[..end]);
            if !out.contains(&p) {
                out.push(p);
            }
        }
    }
    out.push(root().join("README.md"));
    out
}

fn rel(p: &Path) -> String {
    p.strip_prefix(root()).unwrap_or(p).display().to_string()
}

/// Every tagged file version of the book.
fn tagged(all: &[(PathBuf, Vec<Block>)]) -> Result<BTreeMap<String, String>, String> {
    let mut out = BTreeMap::new();
    for (path, bs) in all {
        for b in bs {
            for d in &b.directives {
                if let Directive::File { tag: Some(tag), .. } = d {
                    if out.insert(tag.clone(), file_text(&b.text)).is_some() {
                        return Err(format!("{}:{}: the tag #{tag} is given twice", rel(path), b.line));
                    }
                }
            }
        }
    }
    Ok(out)
}

fn link_clone(dir: &Path) -> Result<(), String> {
    for name in ["stdlib", "shows", "tests"] {
        std::os::unix::fs::symlink(root().join(name), dir.join(name)).map_err(|e| format!("{name}: {e}"))?;
    }
    Ok(())
}

/// Runs one chapter's console blocks, in order.
fn run_chapter(path: &Path, bs: &[Block], tags: &BTreeMap<String, String>) -> Result<(), Failed> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    link_clone(dir.path())?;
    let mut failures = vec![];
    // With SHOWC_BLESS=1, the blocks whose output differs are rewritten
    // with what was printed (a step with a wildcard line is kept, and
    // still fails).
    let bless = std::env::var_os("SHOWC_BLESS").is_some();
    let mut blessed: Vec<(usize, String)> = vec![];
    for b in bs {
        let mut skip = false;
        for d in &b.directives {
            match d {
                Directive::File { name, .. } => {
                    std::fs::write(dir.path().join(name), file_text(&b.text)).map_err(|e| e.to_string())?;
                }
                Directive::Use { name, tag } => {
                    let text =
                        tags.get(tag).ok_or_else(|| format!("{}:{}: no file is tagged #{tag}", rel(path), b.line))?;
                    std::fs::write(dir.path().join(name), text).map_err(|e| e.to_string())?;
                }
                Directive::Zip { name, entries } => {
                    std::fs::write(dir.path().join(name), zip_of(entries)?).map_err(|e| e.to_string())?;
                }
                Directive::Fixture(name) => match common::skybrush::skybrush_example() {
                    Some(p) => {
                        std::fs::copy(p, dir.path().join(name)).map_err(|e| e.to_string())?;
                    }
                    None => skip = true,
                },
                _ => {}
            }
        }
        if b.info != "console" {
            continue;
        }
        if b.directives.iter().any(|d| matches!(d, Directive::NoRun(_))) {
            continue;
        }
        if skip {
            eprintln!("{}:{}: skipped: Skybrush's example show is not beside the checkout", rel(path), b.line);
            continue;
        }
        let steps = steps(&b.text);
        let runs_showc = steps.iter().any(|s| s.command.contains("showc"));
        if let Some(s) = steps.iter().find(|s| s.command.trim_start().starts_with("cargo")) {
            failures.push(format!(
                "{}:{}: `{}` cannot run in a test: mark the block <!-- no-run: REASON -->",
                rel(path),
                b.line,
                s.command
            ));
            continue;
        }
        if !runs_showc {
            continue;
        }
        let setup: Vec<String> = b
            .directives
            .iter()
            .filter_map(|d| if let Directive::Setup(s) = d { Some(s.clone()) } else { None })
            .collect();
        let got = match run_block(dir.path(), &setup, &steps) {
            Ok(g) => g,
            Err(e) => {
                failures.push(format!("{}:{}: {e}", rel(path), b.line));
                continue;
            }
        };
        let mut text = String::new();
        let mut changed = false;
        for (s, g) in steps.iter().zip(&got) {
            text.push_str(&format!("$ {}\n", s.command));
            let ok = matches(&s.expected, g);
            let blessable = bless && !s.expected.iter().any(|l| is_wildcard(l));
            let lines = if !ok && blessable {
                changed = true;
                g
            } else {
                &s.expected
            };
            for l in lines {
                text.push_str(l.trim_end());
                text.push('\n');
            }
            if !ok && !blessable {
                failures.push(format!(
                    "{}:{}: `$ {}` printed\n{}\n--- where the book shows\n{}\n",
                    rel(path),
                    b.line,
                    s.command,
                    g.join("\n"),
                    s.expected.join("\n")
                ));
            }
        }
        if changed {
            blessed.push((b.line, text));
        }
    }
    if !blessed.is_empty() {
        rewrite(path, &blessed)?;
    }
    if failures.is_empty() { Ok(()) } else { Err(failures.join("\n").into()) }
}

/// Replaces the text of the blocks that open at the lines given.
fn rewrite(path: &Path, blocks: &[(usize, String)]) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let lines: Vec<&str> = text.lines().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < lines.len() {
        out.push_str(lines[i]);
        out.push('\n');
        if let Some((_, new)) = blocks.iter().find(|(l, _)| *l == i + 1) {
            out.push_str(new);
            i += 1;
            while i < lines.len() && lines[i].trim() != "```" {
                i += 1;
            }
            continue;
        }
        i += 1;
    }
    std::fs::write(path, out).map_err(|e| e.to_string())
}

fn main() {
    let args = Arguments::from_args();
    let mut all = vec![];
    let mut trials = vec![];
    for path in chapters() {
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        match blocks(&text) {
            Ok(bs) => all.push((path, bs)),
            Err(e) => {
                let name = format!("book::{}", rel(&path));
                trials.push(Trial::test(name, move || Err(e.into())));
            }
        }
    }
    let tags = match tagged(&all) {
        Ok(t) => t,
        Err(e) => {
            trials.push(Trial::test("book::tags", move || Err(e.into())));
            BTreeMap::new()
        }
    };
    let tags = std::sync::Arc::new(tags);
    for (path, bs) in all {
        if !bs.iter().any(|b| b.info == "console") {
            continue;
        }
        let tags = std::sync::Arc::clone(&tags);
        trials.push(Trial::test(format!("book::{}", rel(&path)), move || run_chapter(&path, &bs, &tags)));
    }
    // The harness's own rules, checked on texts made for them.
    trials.push(Trial::test("harness::wildcards", || {
        let s = |v: &[&str]| v.iter().map(|x| (*x).to_string()).collect::<Vec<_>>();
        let ok = matches(&s(&["a", "...", "d"]), &s(&["a", "b", "c", "d"]))
            && matches(&s(&["a", "…"]), &s(&["a"]))
            && !matches(&s(&["a", "d"]), &s(&["a", "b", "d"]))
            && !matches(&s(&["a"]), &s(&["a", "b"]))
            && matches(&s(&[&format!("x {} y", "0".repeat(64))]), &s(&[&format!("x {} y  ", "f".repeat(64))]));
        if ok { Ok(()) } else { Err("the wildcard or digest rule is broken".into()) }
    }));
    trials.push(Trial::test("harness::directives", || {
        let text = "<!-- file: a.show #one -->\n```show\n// expect: ok\nlet a = 1\n```\n\nprose\n<!-- no-run: slow -->\n```console\n$ cargo x\n```\n";
        let bs = blocks(text)?;
        let ok = bs.len() == 2
            && matches!(&bs[0].directives[..], [Directive::File { name, tag: Some(t) }] if name == "a.show" && t == "one")
            && file_text(&bs[0].text) == "let a = 1\n"
            && matches!(&bs[1].directives[..], [Directive::NoRun(r)] if r == "slow");
        if !ok {
            return Err(format!("{bs:?}").into());
        }
        if parse_directive(" no-run: ").is_ok() {
            return Err("a no-run without a reason was taken".into());
        }
        Ok(())
    }));
    libtest_mimic::run(&args, trials).exit();
}
