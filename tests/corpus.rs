//! One test per `.show` file of the repository (tests/ui, shows, stdlib)
//! and per `show` code block of the book, each against the outcome its
//! first line states:
//!
//! ```text
//! // expect: ok
//! // expect: showc::units::mismatch, showc::lint::unused
//! ```
//!
//! The codes are those of every diagnostic, errors and warnings, in any
//! order. A UI test (`tests/ui/**.show`) also has its rendered diagnostics
//! pinned in a `.stderr` file beside it; `SHOWC_BLESS=1 cargo test --test
//! corpus` rewrites those. Every file that compiles is also formatted:
//! `showc fmt` must be idempotent, keep every comment and give the same IR.

use std::path::{Path, PathBuf};

use libtest_mimic::{Arguments, Failed, Trial};
use showc::diag::{self, Format};
use showc::driver;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn show_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            show_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "show") {
            out.push(p);
        }
    }
}

/// The codes a file's first line expects; `None` if it has no expect line.
fn expected(text: &str) -> Option<Vec<String>> {
    let line = text.lines().next()?.trim();
    let rest = line.strip_prefix("// expect:")?.trim();
    if rest == "ok" {
        return Some(vec![]);
    }
    let mut codes: Vec<String> = rest.split(',').map(|c| c.trim().to_string()).filter(|c| !c.is_empty()).collect();
    codes.sort();
    codes.dedup();
    Some(codes)
}

fn rel(p: &Path) -> String {
    p.strip_prefix(root()).unwrap_or(p).to_string_lossy().replace('\\', "/")
}

fn check_codes(c: &driver::Compiled, want: &[String]) -> Result<(), Failed> {
    // Each code once: a warning per hand-over, say, is listed once.
    let mut got = c.diags.codes();
    got.sort();
    got.dedup();
    if got == want {
        return Ok(());
    }
    let rendered = diag::render(&c.diags, &c.sources, Format::Human { colour: false });
    Err(format!("expected diagnostics {want:?}, got {got:?}\n{rendered}").into())
}

/// The last stage the compiler has: every file is checked as `showc check`
/// would.
const LAST_STAGE: showc::stage::Stage = showc::stage::Stage::LAST;

/// The memory the corpus allows a show (`--max-memory 16GB`).
const CORPUS_MEMORY: u64 = 16_000_000_000;

/// A file compiled through every stage, except the record-scale shows
/// (`shows/scale/`), which are only parsed, lowered and estimated: their
/// passes are the scale issue's benchmarks, too slow for the test budget;
/// and the work budget's UI cases (`tests/ui/budget/`), whose passes are
/// the long run they warn of.
fn compiled(path: &Path) -> driver::Compiled {
    let relative = rel(path);
    let mut c = driver::compile_file(Path::new(&relative));
    // The driver's work estimate, as `showc check --max-memory 16GB` makes
    // it (a fixed limit, so that the messages do not depend on the
    // machine); the record-scale shows are estimated too, as for a check.
    c.max_memory = Some(CORPUS_MEMORY);
    if relative.starts_with("shows/scale/") || relative.starts_with("tests/ui/budget/") {
        let _ = driver::estimate_work(&mut c, LAST_STAGE);
    } else {
        let _ = driver::run_passes(&mut c, LAST_STAGE);
    }
    c
}

fn ui_trial(path: PathBuf) -> Trial {
    let name = format!("ui::{}", rel(&path));
    Trial::test(name, move || {
        // Bytes: a UI case may hold invalid UTF-8 after its expect line.
        let bytes = std::fs::read(&path).map_err(|e| e.to_string())?;
        let text = String::from_utf8_lossy(&bytes);
        let want = expected(&text).ok_or("a UI test starts with `// expect: CODE, ...`")?;
        if want.is_empty() {
            return Err("a UI test expects at least one diagnostic".into());
        }
        // Run from the repository root so that file names in the snapshot
        // are relative and stable.
        let c = compiled(&path);
        check_codes(&c, &want)?;
        let rendered = diag::render(&c.diags, &c.sources, Format::Human { colour: false });
        let snap = path.with_extension("stderr");
        if std::env::var_os("SHOWC_BLESS").is_some() {
            std::fs::write(&snap, &rendered).map_err(|e| e.to_string())?;
            return Ok(());
        }
        let pinned = std::fs::read_to_string(&snap)
            .map_err(|_| format!("no {}: run with SHOWC_BLESS=1 to write it", rel(&snap)))?;
        if pinned != rendered {
            return Err(format!(
                "rendered diagnostics differ from {}:\n--- pinned\n{pinned}\n--- now\n{rendered}",
                rel(&snap)
            )
            .into());
        }
        // The JSON form carries the same codes, one object a line.
        let json = diag::render(&c.diags, &c.sources, Format::Json);
        for line in json.lines() {
            let v: serde_json::Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
            for key in
                ["code", "severity", "message", "file", "line", "column", "span", "help", "labels", "suggestions"]
            {
                if v.get(key).is_none() {
                    return Err(format!("JSON diagnostic without `{key}`: {line}").into());
                }
            }
        }
        Ok(())
    })
}

fn show_trial(path: PathBuf) -> Trial {
    let name = format!("show::{}", rel(&path));
    Trial::test(name, move || {
        let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
        let want = expected(&text).ok_or("a show file starts with `// expect: ok` (or the codes it expects)")?;
        let c = compiled(&path);
        check_codes(&c, &want)
    })
}

/// `showc fmt` on a file that compiles: idempotent, comments kept, same IR.
fn fmt_trial(path: PathBuf) -> Trial {
    let name = format!("fmt::{}", rel(&path));
    Trial::test(name, move || {
        let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
        if expected(&text).is_none_or(|w| !w.is_empty()) {
            return Ok(());
        }
        let once = showc::syntax::fmt::format_source(&text).map_err(|e| format!("{e:?}"))?;
        let twice = showc::syntax::fmt::format_source(&once).map_err(|e| format!("{e:?}"))?;
        if once != twice {
            return Err(format!("not idempotent:\n--- once\n{once}\n--- twice\n{twice}").into());
        }
        // What the project ships (shows/, stdlib/) is written canonically.
        let shipped = ["shows/", "stdlib/"].iter().any(|d| rel(&path).starts_with(d));
        if shipped && once != text {
            return Err(format!("not formatted: run `showc fmt {}`", rel(&path)).into());
        }
        let comments = |t: &str| showc::syntax::fmt::comment_texts(t);
        if comments(&text) != comments(&once) {
            return Err(format!("comments changed:\n{:?}\n{:?}", comments(&text), comments(&once)).into());
        }
        let dir = path.parent().map(Path::to_path_buf);
        let a = driver::compile_bytes(&rel(&path), text.as_bytes(), dir.clone());
        let b = driver::compile_bytes(&rel(&path), once.as_bytes(), dir);
        let strip = |ir: &Option<showc::ir::Show>| ir.as_ref().map(showc::report::ir_without_spans);
        if strip(&a.ir) != strip(&b.ir) {
            return Err("the formatted file lowers to a different IR".into());
        }
        Ok(())
    })
}

/// ```show blocks of the book: complete files, compiled like shows.
fn book_trials(out: &mut Vec<Trial>) {
    // The README's examples are held to the same standard.
    let mut files = vec![root().join("README.md")];
    let mut stack = vec![root().join("book/src")];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                files.push(p);
            }
        }
    }
    files[1..].sort();
    for f in files {
        let Ok(text) = std::fs::read_to_string(&f) else { continue };
        let mut block: Option<(usize, String)> = None;
        for (i, line) in text.lines().enumerate() {
            match &mut block {
                None if line.trim_start() == "```show" => block = Some((i + 1, String::new())),
                Some((start, src)) if line.trim_start() == "```" => {
                    let (start, src) = (*start, std::mem::take(src));
                    let name = format!("book::{}:{start}", rel(&f));
                    let dir = f.parent().map(Path::to_path_buf);
                    out.push(Trial::test(name.clone(), move || {
                        let want = expected(&src).unwrap_or_default();
                        let mut c = driver::compile_bytes(&name, src.as_bytes(), dir);
                        c.max_memory = Some(CORPUS_MEMORY);
                        let _ = driver::run_passes(&mut c, LAST_STAGE);
                        check_codes(&c, &want)
                    }));
                    block = None;
                }
                Some((_, src)) => {
                    src.push_str(line);
                    src.push('\n');
                }
                None => {}
            }
        }
    }
}

fn main() {
    // File names in diagnostics are relative to the repository root.
    let _ = std::env::set_current_dir(root());
    let args = Arguments::from_args();
    let mut trials = vec![];
    let mut ui = vec![];
    show_files(&root().join("tests/ui"), &mut ui);
    for p in ui {
        // Files that only exist to be imported by a UI test say so.
        let head = std::fs::read(&p).unwrap_or_default();
        if head.starts_with(b"// helper") {
            continue;
        }
        trials.push(ui_trial(p));
    }
    let mut shows = vec![];
    show_files(&root().join("shows"), &mut shows);
    show_files(&root().join("stdlib"), &mut shows);
    for p in shows {
        trials.push(show_trial(p.clone()));
        trials.push(fmt_trial(p));
    }
    book_trials(&mut trials);
    libtest_mimic::run(&args, trials).exit();
}
