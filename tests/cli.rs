//! The `showc` binary against its contract (ARCHITECTURE.md, "The contract"): commands, exit
//! codes, diagnostics (human and JSON), the output folder, `--emit`, the
//! manifest, determinism, the CI reports, help, version, completions, `fmt`
//! and `--quiet`.
//!
//! Every run goes through [`Showc::run`], which fails the test if the
//! process died on a signal or exited 101 (a panic): no command may.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde_json::Value;
use sha2::{Digest, Sha256};
use tempfile::TempDir;

// ---------------------------------------------------------------- the builder

/// One invocation of `showc`, built up then run.
struct Showc {
    args: Vec<OsString>,
    cwd: Option<PathBuf>,
    stdout: Option<Stdio>,
    stderr: Option<Stdio>,
}

/// What a run gave.
struct Out {
    code: i32,
    stdout: String,
    stderr: String,
    what: String,
}

fn showc() -> Showc {
    Showc { args: vec![], cwd: None, stdout: None, stderr: None }
}

impl Showc {
    fn arg(mut self, a: impl Into<OsString>) -> Self {
        self.args.push(a.into());
        self
    }

    fn args<I, S>(mut self, args: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<OsString>,
    {
        self.args.extend(args.into_iter().map(Into::into));
        self
    }

    /// Runs in `dir` (file names in diagnostics are then as given).
    fn cwd(mut self, dir: &Path) -> Self {
        self.cwd = Some(dir.to_path_buf());
        self
    }

    fn stdout_to(mut self, s: Stdio) -> Self {
        self.stdout = Some(s);
        self
    }

    fn stderr_to(mut self, s: Stdio) -> Self {
        self.stderr = Some(s);
        self
    }

    fn run(self) -> Out {
        let what = format!("showc {}", self.args.iter().map(|a| a.to_string_lossy()).collect::<Vec<_>>().join(" "));
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_showc"));
        cmd.env("SHOWC_CACHE", "off");
        cmd.args(&self.args).env("NO_COLOR", "1").stdin(Stdio::null());
        if let Some(d) = &self.cwd {
            cmd.current_dir(d);
        }
        let piped_out = self.stdout.is_none();
        let piped_err = self.stderr.is_none();
        cmd.stdout(self.stdout.unwrap_or_else(Stdio::piped));
        cmd.stderr(self.stderr.unwrap_or_else(Stdio::piped));
        let out = cmd.output().unwrap();
        let stdout = if piped_out { String::from_utf8_lossy(&out.stdout).into_owned() } else { String::new() };
        let stderr = if piped_err { String::from_utf8_lossy(&out.stderr).into_owned() } else { String::new() };
        let Some(code) = out.status.code() else {
            panic!("{what}: killed by a signal ({:?})\nstderr:\n{stderr}", out.status);
        };
        assert_ne!(code, 101, "{what}: panicked\nstderr:\n{stderr}");
        Out { code, stdout, stderr, what }
    }
}

impl Out {
    /// Asserts the exit code.
    fn code(&self, want: i32) -> &Self {
        assert_eq!(
            self.code, want,
            "{}: exit code {} (want {want})\n--- stdout\n{}\n--- stderr\n{}",
            self.what, self.code, self.stdout, self.stderr
        );
        self
    }

    /// The JSON diagnostics on stderr (every line must be one).
    fn json_diags(&self) -> Vec<Value> {
        self.stderr
            .lines()
            .map(|l| {
                serde_json::from_str(l)
                    .unwrap_or_else(|e| panic!("{}: stderr line is not JSON ({e}): {l}\n{}", self.what, self.stderr))
            })
            .collect()
    }
}

/// A temporary folder with files in it.
struct Sandbox {
    dir: TempDir,
}

impl Sandbox {
    fn new() -> Self {
        Self { dir: tempfile::tempdir().unwrap() }
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }

    fn join(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    /// Writes a file (folders created) and returns its path.
    fn file(&self, rel: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let p = self.join(rel);
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).unwrap();
        }
        std::fs::write(&p, contents).unwrap();
        p
    }

    /// `showc` run in this folder.
    fn showc(&self) -> Showc {
        showc().cwd(self.path())
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn paper_shows() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("shows/paper"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "show"))
        .collect();
    v.sort();
    assert!(v.len() >= 4, "the paper's shows are missing");
    v
}

/// A show that compiles.
const GOOD: &str = "\
// A small show.
import std::vehicles::paper_quadrotor
import std::shapes::sphere

show \"Small\" {
    fleet 6 × paper_quadrotor
    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)
    frames 2 Hz

    at 0 s { sphere(radius: 2 m) at (0 m, 0 m, 10 m) color #ff8800 }
    at 5 s { sphere(radius: 3 m) at (0 m, 5 m, 10 m) color #0088ff }
    land
}
";

/// One error of each kind; the unit error's line has a two-byte
/// character before the error, so that character and byte columns differ
/// (names are ASCII; comments and strings are not).
const SYNTAX_ERROR: &str = "import std::vehicles::paper_quadrotor\nlet _a = (1 m, 2 m) + * 3\n";
const NAME_ERROR: &str = "// Größe\nimport std::shapes::sphre\n";
const UNIT_ERROR: &str = "/* Höhe */ let _a = 3 m + 2 s\n";

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Every file under `dir`, relative, with its bytes.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        let Ok(rd) = std::fs::read_dir(dir) else { return };
        for e in rd {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(base).unwrap().to_string_lossy().replace('\\', "/");
            if p.is_dir() {
                out.insert(format!("{rel}/"), vec![]);
                walk(base, &p, out);
            } else {
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn names(dir: &Path) -> Vec<String> {
    tree(dir).into_keys().collect()
}

// ---------------------------------------------------------------- exit codes

#[test]
fn the_papers_shows_check_and_build() {
    let sb = Sandbox::new();
    for p in paper_shows() {
        // A show that expects a diagnostic is not flyable: exit 1, with
        // its stage files and report still written.
        let flyable = std::fs::read_to_string(&p).unwrap().starts_with("// expect: ok");
        let want = if flyable { 0 } else { 1 };
        showc().arg("check").arg(&p).run().code(want);
        let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
        let out = sb.join(&stem);
        // The IR alone needs no flight: nothing to fail.
        showc().arg("build").arg(&p).arg("-o").arg(&out).args(["--emit", "ir"]).run().code(0);
        assert!(out.join("ir.ron").is_file(), "{stem}");
        // The default items.
        let out2 = sb.join(&format!("{stem}-default"));
        showc().arg("build").arg(&p).arg("-o").arg(&out2).run().code(want);
        assert!(out2.join("manifest.json").is_file(), "{stem}");
    }
}

#[test]
fn errors_in_the_show_exit_2() {
    let sb = Sandbox::new();
    for (name, text, code) in [
        ("syntax.show", SYNTAX_ERROR, "showc::parse::"),
        ("names.show", NAME_ERROR, "showc::names::"),
        ("units.show", UNIT_ERROR, "showc::units::mismatch"),
        ("nul.show", "let x = 1\0\n", "showc::parse::"),
        ("empty.show", "", "showc::show::missing"),
    ] {
        sb.file(name, text);
        for cmd in ["check", "build"] {
            let out = sb.showc().args([cmd, name]).run();
            out.code(2);
            assert!(out.stderr.contains(code), "{}: no {code}:\n{}", out.what, out.stderr);
        }
    }
    // A library is fine for `check`, not for `build`.
    sb.file("lib.show", "shape blob(r: length = 1 m) {\n    @sphere(r)\n}\n");
    sb.showc().args(["check", "lib.show"]).run().code(0);
    sb.showc().args(["build", "lib.show"]).run().code(2);
    assert!(!sb.join("build").exists());
}

#[test]
fn unreadable_and_missing_files_exit_2() {
    let sb = Sandbox::new();
    std::fs::create_dir(sb.join("folder.show")).unwrap();
    sb.file("latin1.show", b"// caf\xe9\nlet x = 1\n");
    for file in ["missing.show", "no/such/dir/x.show", "folder.show", "latin1.show"] {
        for cmd in [&["check"][..], &["build"], &["fmt"], &["fmt", "--check"]] {
            let out = sb.showc().args(cmd).arg(file).run();
            out.code(2);
            assert!(out.stderr.contains("showc::"), "{}: no code:\n{}", out.what, out.stderr);
        }
    }
    let out = sb.showc().args(["check", "missing.show"]).run();
    assert!(out.stderr.contains("showc::io::unreadable"), "{}", out.stderr);
    let out = sb.showc().args(["check", "latin1.show"]).run();
    assert!(out.stderr.contains("showc::parse::encoding"), "{}", out.stderr);
    // A file without read permission (meaningless for root, who reads all).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let p = sb.file("secret.show", GOOD);
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o000)).unwrap();
        if std::fs::read(&p).is_err() {
            let out = sb.showc().args(["check", "secret.show"]).run();
            out.code(2);
            assert!(out.stderr.contains("showc::io::unreadable"), "{}", out.stderr);
        }
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).unwrap();
    }
    assert!(!sb.join("build").exists(), "nothing is written on exit 2");
}

#[test]
fn usage_errors_exit_2() {
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    let cases: &[&[&str]] = &[
        &[],
        &["--bogus"],
        &["check"],
        &["build"],
        &["fmt"],
        &["completions"],
        &["completions", "tcsh"],
        &["frobnicate", "good.show"],
        &["check", "good.show", "--bogus"],
        &["check", "good.show", "extra.show"],
        &["build", "good.show", "-o"],
        &["build", "good.show", "--emit"],
        &["build", "good.show", "--emit", "ir,pictures"],
        &["build", "good.show", "--emit", "IR"],
        &["build", "good.show", "--emit", ""],
        &["--threads", "0", "check", "good.show"],
        &["--threads", "-1", "check", "good.show"],
        &["--threads", "two", "check", "good.show"],
        &["--threads", "99999999999", "check", "good.show"],
        &["--threads", "", "check", "good.show"],
        &["check", "good.show", "--threads"],
        &["--format", "xml", "check", "good.show"],
        &["--quiet", "--verbose", "check", "good.show"],
        &["fmt", "good.show", "--check=yes"],
    ];
    for args in cases {
        let out = sb.showc().args(*args).run();
        out.code(2);
        assert!(!out.stderr.is_empty(), "{}: says nothing", out.what);
        assert!(out.stdout.is_empty(), "{}: stdout is not empty:\n{}", out.what, out.stdout);
    }
    let out = sb.showc().args(["build", "good.show", "--emit", "ir,pictures"]).run();
    assert!(out.stderr.contains("showc::usage::emit"), "{}", out.stderr);
    assert!(!sb.join("build").exists(), "nothing is written on a usage error");
}

#[test]
fn fmt_check_exits_1_on_an_unformatted_file() {
    let sb = Sandbox::new();
    let messy = "import   std::shapes::sphere\nlet _r=sphere( radius:1 m )\n";
    let p = sb.file("messy.show", messy);
    sb.showc().args(["fmt", "--check", "messy.show"]).run().code(1);
    assert_eq!(std::fs::read_to_string(&p).unwrap(), messy, "--check does not write");
    sb.showc().args(["fmt", "messy.show"]).run().code(0);
    sb.showc().args(["fmt", "--check", "messy.show"]).run().code(0);
    // A file with a syntax error is never rewritten.
    let p = sb.file("bad.show", SYNTAX_ERROR);
    sb.showc().args(["fmt", "bad.show"]).run().code(2);
    sb.showc().args(["fmt", "--check", "bad.show"]).run().code(2);
    assert_eq!(std::fs::read_to_string(&p).unwrap(), SYNTAX_ERROR);
}

#[test]
fn fmt_rewrites_in_place_and_keeps_comments() {
    let sb = Sandbox::new();
    let messy = "// The title.\nimport   std::vehicles::paper_quadrotor // the drone\nimport std::shapes::sphere\n\
                 /* a block\n   comment */\nshow \"S\"{fleet 4 x paper_quadrotor\n  launch grid(spacing:2 m) at(0 m,0 m,0 m)\n\
                 // before the keyframe\nat 0 s {sphere(radius:1 m) at (0 m,0 m,10 m)} // after\nland}\n";
    let p = sb.file("show.show", messy);
    sb.showc().args(["fmt", "show.show"]).run().code(0);
    let formatted = std::fs::read_to_string(&p).unwrap();
    assert_ne!(formatted, messy);
    assert_eq!(showc::syntax::fmt::comment_texts(&formatted), showc::syntax::fmt::comment_texts(messy));
    for c in ["// The title.", "// the drone", "/* a block\n   comment */", "// before the keyframe", "// after"] {
        assert!(formatted.contains(c), "lost {c:?}:\n{formatted}");
    }
    assert_eq!(showc::syntax::fmt::format_source(&formatted).unwrap(), formatted, "idempotent");
    // The formatted file still compiles, and a second fmt changes nothing.
    sb.showc().args(["check", "show.show"]).run().code(0);
    sb.showc().args(["fmt", "show.show"]).run().code(0);
    assert_eq!(std::fs::read_to_string(&p).unwrap(), formatted);
}

/// Strange inputs and environments: whatever happens, an exit code (the
/// builder fails on 101 and on signals).
#[test]
fn no_command_panics_or_dies_on_a_signal() {
    let sb = Sandbox::new();
    sb.file("deep.show", format!("let x = {}1{}\n", "(".repeat(100_000), ")".repeat(100_000)));
    sb.file("pow.show", format!("let x = 2{}\n", "^2".repeat(100_000)));
    sb.file("elseif.show", format!("let x = if true {{ 1 }}{} else {{ 2 }}\n", " else if true { 1 }".repeat(20_000)));
    sb.file("binary.show", (0..=255u8).cycle().take(5000).collect::<Vec<u8>>());
    sb.file("big.show", "let x = 1\n".repeat(1_000_000)); // 10 MB, over the limit
    sb.file("good.show", GOOD);
    sb.file("plain.txt", "not a folder");
    let mut inputs = vec!["deep.show", "pow.show", "elseif.show", "binary.show", "big.show"];
    if Path::new("/dev/null").exists() {
        inputs.push("/dev/null");
    }
    for f in inputs {
        for cmd in [&["check"][..], &["build"], &["--format", "json", "check"]] {
            sb.showc().args(cmd).arg(f).run().code(2);
        }
        // An empty file is formatted (to nothing); the others do not parse.
        sb.showc().args(["fmt", "--check", f]).run().code(if f == "/dev/null" { 0 } else { 2 });
    }
    let out = sb.showc().args(["check", "big.show"]).run();
    assert!(out.stderr.contains("showc::parse::too_large"), "{}", out.stderr);
    // Outputs where they cannot go.
    sb.showc().args(["build", "good.show", "-o", "plain.txt/sub"]).run().code(2);
    sb.showc().args(["build", "good.show", "-o", "/dev/null"]).run().code(2);
    sb.showc().args(["check", "good.show", "--report", "plain.txt/r.json"]).run().code(2);
    sb.showc().args(["check", "good.show", "--junit", "no/such/dir/j.xml"]).run().code(2);
    assert_eq!(std::fs::read_to_string(sb.join("plain.txt")).unwrap(), "not a folder");
    // Non-UTF-8 arguments.
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStringExt;
        let bad = OsString::from_vec(b"caf\xe9.show".to_vec());
        sb.showc().arg("check").arg(&bad).run().code(2);
        sb.showc().arg("build").arg("good.show").arg("-o").arg(&bad).args(["--emit", "ir"]).run().code(0);
    }
}

/// Output that cannot be written (a full disk, a closed pipe) is not a
/// panic either.
#[test]
fn unwritable_stdout_and_stderr_are_not_a_panic() {
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    sb.file("bad.show", UNIT_ERROR);
    let runs: &[(&[&str], i32)] = &[
        (&["completions", "bash"], -1),
        (&["completions", "zsh"], -1),
        (&["--help"], -1),
        (&["--version"], -1),
        (&["check", "good.show"], 0),
        (&["check", "bad.show"], 2),
        (&["check", "good.show", "--report", "-"], -1),
        (&["--verbose", "build", "good.show", "--emit", "ir"], 0),
        (&["--bogus"], 2),
    ];
    let full = Path::new("/dev/full");
    for (args, code) in runs {
        // A closed pipe: the reading end is gone before showc writes.
        for which in ["stdout", "stderr"] {
            let mut cmd = Command::new(env!("CARGO_BIN_EXE_showc"));
            cmd.env("SHOWC_CACHE", "off");
            cmd.args(*args).current_dir(sb.path()).stdin(Stdio::null());
            if which == "stdout" {
                cmd.stdout(Stdio::piped()).stderr(Stdio::null());
            } else {
                cmd.stdout(Stdio::null()).stderr(Stdio::piped());
            }
            let mut child = cmd.spawn().unwrap();
            drop(child.stdout.take());
            drop(child.stderr.take());
            let status = child.wait().unwrap();
            let got = status.code().unwrap_or_else(|| panic!("{args:?} ({which} closed): signal {status:?}"));
            assert_ne!(got, 101, "{args:?} ({which} closed): panicked");
        }
        if full.exists() {
            let f = || Stdio::from(std::fs::OpenOptions::new().write(true).open(full).unwrap());
            let out = sb.showc().args(*args).stdout_to(f()).run();
            if *code >= 0 && !args.contains(&"-") && !args[0].starts_with("completions") {
                out.code(*code);
            }
            let out = sb.showc().args(*args).stderr_to(f()).run();
            if *code >= 0 {
                out.code(*code);
            }
        }
    }
}

// ---------------------------------------------------------------- diagnostics

/// The contract's fields of a JSON diagnostic, exactly.
const JSON_FIELDS: &[&str] =
    &["code", "severity", "message", "file", "line", "column", "span", "help", "labels", "suggestions"];

/// Checks one JSON diagnostic against the contract and against the file it
/// points into (`files`: name → text): the span is byte offsets in that
/// file, the line and column (1-based, characters) are where it starts.
fn check_json_diag(v: &Value, files: &BTreeMap<&str, &str>) {
    let obj = v.as_object().unwrap_or_else(|| panic!("not an object: {v}"));
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort_unstable();
    let mut want = JSON_FIELDS.to_vec();
    want.sort_unstable();
    assert_eq!(keys, want, "{v}");
    assert!(v["code"].as_str().is_some_and(|c| c.starts_with("showc::")), "{v}");
    assert!(matches!(v["severity"].as_str(), Some("error" | "warning" | "advice")), "{v}");
    assert!(v["message"].as_str().is_some_and(|m| !m.is_empty() && !m.contains('\n')), "{v}");
    assert!(v["help"].is_null() || v["help"].is_string(), "{v}");
    let labels = v["labels"].as_array().unwrap_or_else(|| panic!("labels is not a list: {v}"));
    for l in labels {
        let s = &l["span"];
        assert!(s["start"].is_u64() && s["end"].is_u64() && s["start"].as_u64() <= s["end"].as_u64(), "{v}");
        assert!(l.get("text").is_some_and(|t| t.is_null() || t.is_string()), "label without text: {v}");
    }
    if v["span"].is_null() {
        assert!(v["file"].is_null() && v["line"].is_null() && v["column"].is_null(), "{v}");
        assert!(labels.is_empty(), "{v}");
        return;
    }
    assert!(!labels.is_empty(), "a located diagnostic has its label: {v}");
    assert_eq!(v["span"], labels[0]["span"], "the span is the first label's: {v}");
    let file = v["file"].as_str().unwrap_or_else(|| panic!("file: {v}"));
    let Some(text) = files.get(file) else { return };
    let start = usize::try_from(v["span"]["start"].as_u64().unwrap()).unwrap();
    let end = usize::try_from(v["span"]["end"].as_u64().unwrap()).unwrap();
    assert!(end <= text.len() && text.is_char_boundary(start) && text.is_char_boundary(end), "{v}");
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line = text[..start].matches('\n').count() + 1;
    let column = text[line_start..start].chars().count() + 1;
    assert_eq!(v["line"].as_u64(), Some(line as u64), "line: {v}");
    assert_eq!(v["column"].as_u64(), Some(column as u64), "column (in characters): {v}");
}

#[test]
fn json_diagnostics_follow_the_contract() {
    let sb = Sandbox::new();
    let several = "import std::vehicles::paper_quadrotor\nlet _a = 3 m + 2 s\nlet _b = \"é\" * 2 m\nlet _c = 1 m + 2\n";
    let cases = [
        ("syntax.show", SYNTAX_ERROR, "showc::parse::"),
        ("names.show", NAME_ERROR, "showc::names::"),
        ("units.show", UNIT_ERROR, "showc::units::mismatch"),
        ("several.show", several, "showc::"),
    ];
    for (name, text, code) in cases {
        sb.file(name, text);
        let files = BTreeMap::from([(name, text)]);
        for cmd in [&["check"][..], &["build"], &["fmt", "--check"]] {
            let out = sb.showc().arg("--format").arg("json").args(cmd).arg(name).run();
            if cmd[0] == "fmt" && !code.starts_with("showc::parse") {
                // fmt only parses: a file without a syntax error is not its concern.
                assert!(out.code < 2, "{}: {}", out.what, out.stderr);
                continue;
            }
            out.code(2);
            let diags = out.json_diags();
            assert!(!diags.is_empty(), "{}: no diagnostic", out.what);
            for d in &diags {
                check_json_diag(d, &files);
            }
            assert!(diags.iter().any(|d| d["code"].as_str().unwrap().starts_with(code)), "{}", out.stderr);
        }
    }
    // The column is in characters: `2 s` after `/* Höhe */ let _a = 3 m + `.
    sb.file("units.show", UNIT_ERROR);
    let out = sb.showc().args(["--format", "json", "check", "units.show"]).run();
    let d = &out.json_diags()[0];
    let start = UNIT_ERROR.find("2 s").unwrap();
    assert_eq!(d["span"]["start"].as_u64(), Some(start as u64), "{d}");
    assert_eq!(d["column"].as_u64(), Some(start as u64), "one two-byte character before: {d}");
    assert_eq!(d["line"], 1);
    assert_eq!(d["file"], "units.show");
    // Several errors: one line each.
    let out = sb.showc().args(["--format=json", "check", "several.show"]).run();
    assert!(out.json_diags().len() >= 3, "{}", out.stderr);
    // A syntax error on line 2 after a non-ASCII name.
    let out = sb.showc().args(["--format", "json", "check", "syntax.show"]).run();
    let d = &out.json_diags()[0];
    assert_eq!(d["line"], 2, "{d}");
}

#[test]
fn json_format_puts_nothing_else_on_stderr() {
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    sb.file("other/manifest.json", "{}");
    // Success: nothing at all.
    for args in [
        &["check", "good.show"][..],
        &["build", "good.show", "--emit", "ir"],
        &["--verbose", "check", "good.show"],
        &["--verbose", "build", "good.show", "--emit", "ir,splines"],
        &["fmt", "good.show"],
        &["fmt", "--check", "good.show"],
    ] {
        let out = sb.showc().args(["--format", "json"]).args(args).run();
        out.code(0);
        assert_eq!(out.stderr, "", "{}: stderr is not only JSON diagnostics", out.what);
    }
    // Output and usage errors: one JSON diagnostic each, without a location.
    for args in [
        &["build", "good.show", "-o", "other"][..],
        &["build", "good.show", "--emit", "pictures"],
        &["check", "good.show", "--bogus"],
        &["--threads", "0", "check", "good.show"],
        &["check"],
    ] {
        let out = sb.showc().args(["--format", "json"]).args(args).run();
        out.code(2);
        let diags = out.json_diags();
        assert_eq!(diags.len(), 1, "{}: {}", out.what, out.stderr);
        check_json_diag(&diags[0], &BTreeMap::new());
        assert!(diags[0]["span"].is_null(), "{}", out.stderr);
    }
    // `fmt --check` of an unformatted file: exit 1, and no prose.
    sb.file("messy.show", "let  _x = 1\n");
    let out = sb.showc().args(["--format", "json", "fmt", "--check", "messy.show"]).run();
    out.code(1);
    assert_eq!(out.stderr, "");
}

#[test]
fn human_diagnostics_have_the_code_and_a_snippet() {
    let sb = Sandbox::new();
    sb.file("units.show", UNIT_ERROR);
    let out = sb.showc().args(["check", "units.show"]).run();
    out.code(2);
    let e = &out.stderr;
    assert!(e.contains("showc::units::mismatch"), "{e}");
    assert!(e.contains("/* Höhe */ let _a = 3 m + 2 s"), "the source line: {e}");
    // file:line:column, the column in characters.
    let col = UNIT_ERROR.find("2 s").unwrap();
    assert!(e.contains(&format!("units.show:1:{col}")), "{e}");
    assert!(e.contains("error: 1 error"), "{e}");
    assert!(!e.contains('\u{1b}'), "no colour when stderr is not a terminal: {e:?}");
    sb.file("syntax.show", SYNTAX_ERROR);
    let out = sb.showc().args(["check", "syntax.show"]).run();
    assert!(
        out.stderr.contains("showc::parse::") && out.stderr.contains("let _a = (1 m, 2 m) + * 3"),
        "{}",
        out.stderr
    );
    // --quiet keeps the diagnostics, drops the summary.
    let out = sb.showc().args(["--quiet", "check", "units.show"]).run();
    out.code(2);
    assert!(out.stderr.contains("showc::units::mismatch") && !out.stderr.contains("error: 1 error"), "{}", out.stderr);
}

// ---------------------------------------------------------------- the output folder

#[test]
fn the_default_output_folder_is_build_stem_in_the_current_folder() {
    let sb = Sandbox::new();
    sb.file("shows/my_show.show", GOOD);
    sb.showc().args(["build", "shows/my_show.show", "--emit", "ir"]).run().code(0);
    let out = sb.join("build/my_show");
    assert_eq!(names(&out), ["ir.ron", "manifest.json", "timings.json"]);
    assert!(!sb.join("shows/build").exists(), "relative to the current folder, not the file's");
    // Again: replaced (it holds showc's manifest).
    sb.showc().args(["build", "shows/my_show.show", "--emit", "ir"]).run().code(0);
    assert_eq!(
        names(&sb.join("build")),
        ["my_show/", "my_show/ir.ron", "my_show/manifest.json", "my_show/timings.json"]
    );
}

#[test]
fn the_output_folder_is_created_with_its_parents() {
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    sb.showc().args(["build", "good.show", "-o", "a/b/c", "--emit", "ir"]).run().code(0);
    assert_eq!(names(&sb.join("a/b/c")), ["ir.ron", "manifest.json", "timings.json"]);
    // An absolute path too.
    let abs = sb.join("abs/out");
    sb.showc().args(["build", "good.show", "--emit", "ir", "-o"]).arg(&abs).run().code(0);
    assert!(abs.join("manifest.json").is_file());
}

#[test]
fn a_showc_folder_is_replaced_whole() {
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    sb.showc().args(["build", "good.show", "-o", "out/show", "--emit", "ir,goals"]).run().code(0);
    sb.showc().args(["build", "good.show", "-o", "out/show", "--emit", "ir"]).run().code(0);
    assert_eq!(names(&sb.join("out/show")), ["ir.ron", "manifest.json", "timings.json"]);
    // No temporary folder left beside it.
    assert_eq!(names(&sb.join("out")), ["show/", "show/ir.ron", "show/manifest.json", "show/timings.json"]);
}

#[test]
fn any_other_folder_or_a_file_is_refused_and_left_untouched() {
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    sb.file("photos/cat.jpg", "meow");
    sb.file("theirs/manifest.json", "{\"generator\": \"other-tool\", \"files\": {}}");
    sb.file("broken/manifest.json", "{ not json");
    sb.file("notes.txt", "my notes");
    sb.file("showc_and_more/manifest.json", "{\"generator\": \"showc\", \"files\": {}}");
    sb.file("showc_and_more/stale.txt", "a file showc did not write");
    let before = tree(sb.path());
    for (out, code) in [
        ("photos", "showc::output::exists"),
        ("theirs", "showc::output::exists"),
        ("broken", "showc::output::exists"),
        ("showc_and_more", "showc::output::exists"),
        ("notes.txt", "showc::output::not_a_folder"),
    ] {
        for emit in ["ir", "tables,skyc,report"] {
            let r = sb.showc().args(["build", "good.show", "-o", out, "--emit", emit]).run();
            r.code(2);
            assert!(r.stderr.contains(code), "{}: {}", r.what, r.stderr);
        }
    }
    assert_eq!(tree(sb.path()), before, "something was changed");
}

#[test]
fn on_exit_2_nothing_is_written() {
    let sb = Sandbox::new();
    sb.file("bad.show", UNIT_ERROR);
    sb.file("good.show", GOOD);
    let before = tree(sb.path());
    sb.showc().args(["build", "bad.show"]).run().code(2);
    sb.showc().args(["build", "bad.show", "-o", "x/y", "--emit", "ir"]).run().code(2);
    sb.showc().args(["build", "good.show", "-o", "x/y", "--emit", "ir,nope"]).run().code(2);
    sb.showc().args(["--threads", "0", "build", "good.show", "-o", "x/y"]).run().code(2);
    assert_eq!(tree(sb.path()), before);
    // Previous outputs survive a failed build.
    sb.showc().args(["build", "good.show", "-o", "out", "--emit", "ir"]).run().code(0);
    let built = tree(&sb.join("out"));
    sb.file("good.show", SYNTAX_ERROR);
    sb.showc().args(["build", "good.show", "-o", "out", "--emit", "ir"]).run().code(2);
    assert_eq!(tree(&sb.join("out")), built);
}

#[test]
fn emit_ir_writes_the_ir_the_manifest_and_the_timings() {
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    sb.showc().args(["build", "good.show", "-o", "out", "--emit", "ir"]).run().code(0);
    let files = tree(&sb.join("out"));
    assert_eq!(files.keys().collect::<Vec<_>>(), ["ir.ron", "manifest.json", "timings.json"]);
    let ir = String::from_utf8(files["ir.ron"].clone()).unwrap();
    assert!(ir.contains("Small"), "the show's title is in the IR");
    let m: Value = serde_json::from_slice(&files["manifest.json"]).unwrap();
    assert_eq!(m["generator"], "showc");
    assert_eq!(m["version"], env!("CARGO_PKG_VERSION"));
    let listed = m["files"].as_object().unwrap();
    assert_eq!(listed.keys().collect::<Vec<_>>(), ["ir.ron"], "timings.json and the manifest are not listed");
    for (name, hash) in listed {
        assert_eq!(hash.as_str(), Some(sha256_hex(&files[name.as_str()]).as_str()), "{name}");
    }
    let t: Value = serde_json::from_slice(&files["timings.json"]).unwrap();
    let t = t.as_object().unwrap();
    assert!(!t.is_empty() && t.values().all(|x| x.as_f64().is_some_and(|s| s >= 0.0)), "{t:?}");
    for stage in ["parse", "lower"] {
        assert!(t.contains_key(stage), "{stage} in {t:?}");
    }
    // Every item's files are listed with their hashes.
    let out = sb.showc().args(["build", "good.show", "-o", "out", "--emit", "ir,goals,splines,tables,skyc"]).run();
    out.code(0);
    assert!(!out.stderr.contains("not written"), "{}", out.stderr);
    let m: Value = serde_json::from_slice(&std::fs::read(sb.join("out/manifest.json")).unwrap()).unwrap();
    let listed: Vec<&String> = m["files"].as_object().unwrap().keys().collect();
    for name in listed {
        let bytes = std::fs::read(sb.join("out").join(name)).unwrap();
        assert_eq!(m["files"][name].as_str(), Some(sha256_hex(&bytes).as_str()));
    }
    // Each pass that ran has its time, the sampling apart from k-means.
    let t: Value = serde_json::from_slice(&std::fs::read(sb.join("out/timings.json")).unwrap()).unwrap();
    for pass in ["parse", "lower", "sample", "goals", "viewpoint", "assign", "spline", "emit"] {
        assert!(t[pass].as_f64().is_some_and(|s| s >= 0.0), "{pass} in {t}");
    }
    assert!(t["sample"].as_f64().unwrap() > 0.0, "the shapes were sampled: {t}");
}

#[test]
fn builds_are_byte_identical_across_runs_and_thread_counts() {
    let sb = Sandbox::new();
    let mut shows = vec![("good.show".to_string(), GOOD.to_string())];
    for p in paper_shows() {
        shows.push((p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(&p).unwrap()));
    }
    for (name, text) in &shows {
        sb.file(name, text);
        let mut results = vec![];
        for (i, threads) in ["1", "2", "1", "8"].iter().enumerate() {
            let out = format!("out-{name}-{i}");
            sb.showc()
                .args(["--threads", threads, "build", name, "--emit", "ir,tables,report", "-o", &out])
                .run()
                .code(0);
            let mut t = tree(&sb.join(&out));
            t.remove("timings.json");
            results.push(t);
        }
        for r in &results[1..] {
            assert!(r == &results[0], "{name}: outputs differ between runs");
        }
    }
}

// ---------------------------------------------------------------- reports

/// A minimal XML well-formedness check: one root element, every element
/// closed in order, attributes quoted, only the predefined entities.
/// Returns the elements as (name, attributes, text) in document order.
fn parse_xml(s: &str) -> Vec<(String, BTreeMap<String, String>, String)> {
    let mut out: Vec<(String, BTreeMap<String, String>, String)> = vec![];
    let mut stack: Vec<(String, usize)> = vec![];
    let mut roots = 0;
    let mut rest = s.strip_prefix("<?xml").map_or(s, |r| &r[r.find("?>").expect("unclosed <?xml") + 2..]);
    let unescape = |t: &str| -> String {
        let mut o = String::new();
        let mut it = t.split('&');
        o.push_str(it.next().unwrap());
        for part in it {
            let (ent, tail) = part.split_once(';').unwrap_or_else(|| panic!("bad entity in {t:?}"));
            o.push(match ent {
                "amp" => '&',
                "lt" => '<',
                "gt" => '>',
                "quot" => '"',
                "apos" => '\'',
                _ => panic!("unknown entity &{ent};"),
            });
            o.push_str(tail);
        }
        o
    };
    while !rest.is_empty() {
        let lt = rest.find('<').unwrap_or(rest.len());
        let text = &rest[..lt];
        assert!(!text.contains('>'), "stray > in {text:?}");
        if let Some((_, i)) = stack.last() {
            out[*i].2.push_str(&unescape(text));
        } else {
            assert!(text.trim().is_empty(), "text outside the root: {text:?}");
        }
        rest = &rest[lt..];
        if rest.is_empty() {
            break;
        }
        let gt = rest.find('>').expect("unclosed tag");
        let tag = &rest[1..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let (open, _) = stack.pop().unwrap_or_else(|| panic!("</{name}> closes nothing"));
            assert_eq!(open, name.trim(), "</{name}> closes <{open}>");
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let mut parts = tag.splitn(2, char::is_whitespace);
        let name = parts.next().unwrap().to_string();
        assert!(!name.is_empty() && name.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '-'), "name {name:?}");
        let mut attrs = BTreeMap::new();
        let mut a = parts.next().unwrap_or("").trim();
        while !a.is_empty() {
            let (key, v) = a.split_once('=').unwrap_or_else(|| panic!("attribute without a value in <{tag}>"));
            let v = v.trim_start();
            let q = v.chars().next().unwrap();
            assert!(q == '"' || q == '\'', "unquoted attribute in <{tag}>");
            let end = v[1..].find(q).unwrap_or_else(|| panic!("unclosed attribute in <{tag}>")) + 1;
            let value = &v[1..end];
            assert!(!value.contains('<'), "< in an attribute");
            assert!(attrs.insert(key.trim().to_string(), unescape(value)).is_none(), "duplicate attribute");
            a = v[end + 1..].trim_start();
        }
        if stack.is_empty() {
            roots += 1;
        }
        out.push((name.clone(), attrs, String::new()));
        if !self_closing {
            stack.push((name, out.len() - 1));
        }
    }
    assert!(stack.is_empty(), "unclosed elements: {stack:?}");
    assert_eq!(roots, 1, "one root element");
    out
}

#[test]
fn the_xml_checker_rejects_what_it_should() {
    assert_eq!(parse_xml("<?xml version=\"1.0\"?>\n<a x=\"1\"><b/>t&amp;</a>\n").len(), 2);
    for bad in ["<a>", "<a></b>", "<a/><b/>", "<a x=1/>", "<a>&nope;</a>", "<a>x > y</a>"] {
        assert!(std::panic::catch_unwind(|| parse_xml(bad)).is_err(), "{bad}");
    }
}

#[test]
fn check_writes_the_report_junit_and_sarif() {
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    sb.file("bad.show", UNIT_ERROR);
    for (name, ok) in [("good.show", true), ("bad.show", false)] {
        let out =
            sb.showc().args(["check", name, "--report", "r.json", "--junit", "j.xml", "--sarif", "s.sarif"]).run();
        out.code(if ok { 0 } else { 2 });
        let json = sb.showc().args(["--format", "json", "check", name]).run().json_diags();

        // report.json
        let r: Value = serde_json::from_str(&std::fs::read_to_string(sb.join("r.json")).unwrap()).unwrap();
        assert!(r["schema_version"].is_u64(), "{r}");
        assert_eq!(r["understood"], ok, "{r}");
        assert_eq!(r["compiler"]["name"], "showc");
        let source = std::fs::read(sb.join(name)).unwrap();
        assert_eq!(r["input_sha256"].as_str(), Some(sha256_hex(&source).as_str()));
        let rd = r["diagnostics"].as_array().unwrap();
        assert_eq!(rd.len(), json.len(), "the report has the diagnostics: {r}");
        for (a, b) in rd.iter().zip(&json) {
            assert_eq!(a, b, "the report's diagnostics are the JSON ones");
        }
        if ok {
            assert_eq!(r["show"]["title"], "Small");
            assert_eq!(r["show"]["vehicles"], 6);
            assert_eq!(r["show"]["keyframes"], 2);
        } else {
            assert!(r["show"].is_null());
            assert!(rd.iter().any(|d| d["code"] == "showc::units::mismatch"));
        }

        // JUnit
        let x = std::fs::read_to_string(sb.join("j.xml")).unwrap();
        let els = parse_xml(&x);
        assert_eq!(els[0].0, "testsuites");
        let cases: Vec<_> = els.iter().filter(|e| e.0 == "testcase").collect();
        let failures: Vec<_> = els.iter().filter(|e| e.0 == "failure").collect();
        // One case per check, whether or not its stage ran.
        assert_eq!(cases.len(), 16, "{x}");
        assert_eq!(els[0].1["tests"], cases.len().to_string());
        let skipped = els.iter().filter(|e| e.0 == "skipped").count();
        assert_eq!(els[0].1["skipped"], skipped.to_string());
        // A show not understood skips every later check; a good one runs them all.
        assert_eq!(skipped, if ok { 0 } else { 15 }, "{x}");
        assert_eq!(els[0].1["failures"], failures.len().to_string());
        assert_eq!(failures.is_empty(), ok, "{x}");
        if !ok {
            assert!(failures[0].2.contains("showc::units::mismatch") && failures[0].2.contains("bad.show:1:"), "{x}");
        }

        // SARIF
        let s: Value = serde_json::from_str(&std::fs::read_to_string(sb.join("s.sarif")).unwrap()).unwrap();
        assert_eq!(s["version"], "2.1.0");
        assert!(s["$schema"].as_str().is_some_and(|u| u.contains("sarif")));
        let run = &s["runs"][0];
        assert_eq!(run["tool"]["driver"]["name"], "showc");
        let results = run["results"].as_array().unwrap();
        assert_eq!(results.len(), json.len());
        let rules: Vec<&str> =
            run["tool"]["driver"]["rules"].as_array().unwrap().iter().map(|r| r["id"].as_str().unwrap()).collect();
        for (res, d) in results.iter().zip(&json) {
            assert_eq!(res["ruleId"], d["code"]);
            assert!(rules.contains(&res["ruleId"].as_str().unwrap()));
            assert_eq!(res["level"], if d["severity"] == "warning" { "warning" } else { "error" });
            let region = &res["locations"][0]["physicalLocation"]["region"];
            assert_eq!(res["locations"][0]["physicalLocation"]["artifactLocation"]["uri"], d["file"]);
            assert_eq!(region["startLine"], d["line"]);
            assert_eq!(region["startColumn"], d["column"]);
            assert_eq!(region["byteOffset"], d["span"]["start"]);
        }
    }
    // `--report -` prints the report on stdout.
    let out = sb.showc().args(["--quiet", "check", "good.show", "--report", "-"]).run();
    out.code(0);
    let r: Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(r["understood"], true);
    // `--report /dev/stdout` with stdout appended to a log: the log keeps
    // what it held (a path under /dev that resolves to a regular file is a
    // stream, not a file to replace).
    let log = sb.join("ci.log");
    std::fs::write(&log, "earlier line\n").unwrap();
    let appended = std::fs::OpenOptions::new().append(true).open(&log).unwrap();
    sb.showc()
        .args(["--quiet", "check", "good.show", "--report", "/dev/stdout"])
        .stdout_to(Stdio::from(appended))
        .run()
        .code(0);
    let text = std::fs::read_to_string(&log).unwrap();
    let rest = text.strip_prefix("earlier line\n").unwrap_or_else(|| panic!("the log lost its first line:\n{text}"));
    let r: Value = serde_json::from_str(rest).unwrap();
    assert_eq!(r["understood"], true);
}

// ---------------------------------------------------------------- help and friends

#[test]
fn version() {
    let v = env!("CARGO_PKG_VERSION");
    for args in [&["--version"][..], &["-V"]] {
        let out = showc().args(args).run();
        out.code(0);
        assert_eq!(out.stdout, format!("showc {v}\n"), "{}", out.what);
    }
    // A subcommand's (clap names it `showc-check`).
    for sub in ["build", "check", "fmt"] {
        let out = showc().args([sub, "--version"]).run();
        out.code(0);
        assert_eq!(out.stdout, format!("showc-{sub} {v}\n"), "{}", out.what);
    }
}

#[test]
fn help_on_every_subcommand() {
    let out = showc().arg("--help").run();
    out.code(0);
    for sub in ["build", "check", "fmt", "completions"] {
        assert!(out.stdout.contains(sub), "{sub} is listed:\n{}", out.stdout);
    }
    for sub in ["build", "check", "fmt", "completions", "help"] {
        let forms = if sub == "help" {
            vec![vec!["help", "help"]]
        } else {
            vec![vec![sub, "--help"], vec![sub, "-h"], vec!["help", sub]]
        };
        for args in forms {
            let out = showc().args(&args).run();
            out.code(0);
            assert!(out.stdout.contains(&format!("Usage: showc {sub}")), "{}:\n{}", out.what, out.stdout);
        }
    }
    let out = showc().args(["build", "--help"]).run();
    for flag in ["--out", "--emit", "--allow-unsafe", "--format", "--threads", "--quiet", "--verbose"] {
        assert!(out.stdout.contains(flag), "build --help lists {flag}");
    }
    let out = showc().args(["check", "--help"]).run();
    for flag in ["--report", "--junit", "--sarif"] {
        assert!(out.stdout.contains(flag), "check --help lists {flag}");
    }
    assert!(showc().args(["fmt", "--help"]).run().stdout.contains("--check"));
}

#[test]
fn completions_print_a_script() {
    for (shell, marker) in [("bash", "complete -F"), ("zsh", "#compdef showc"), ("fish", "complete -c showc")] {
        let out = showc().args(["completions", shell]).run();
        out.code(0);
        assert!(out.stdout.contains(marker), "{shell}:\n{}", out.stdout);
        for sub in ["build", "check", "fmt"] {
            assert!(out.stdout.contains(sub), "{shell} completes {sub}");
        }
        assert_eq!(out.stderr, "");
    }
}

#[test]
fn quiet_prints_nothing_on_success() {
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    sb.file("messy.show", "let  _x = 1\n");
    sb.file("lib.show", "let _x = 1 m\n");
    for args in [
        &["check", "good.show"][..],
        &["check", "lib.show"],
        &["build", "good.show", "--emit", "ir"],
        &["build", "good.show", "--emit", "ir,splines"],
        &["fmt", "messy.show"],
        &["fmt", "--check", "messy.show"],
        &["check", "good.show", "--report", "r.json", "--junit", "j.xml", "--sarif", "s.sarif"],
    ] {
        for q in ["--quiet", "-q"] {
            let out = sb.showc().arg(q).args(args).run();
            out.code(0);
            assert_eq!((out.stdout.as_str(), out.stderr.as_str()), ("", ""), "{}", out.what);
        }
    }
    // Without --quiet, a success says what it did.
    let out = sb.showc().args(["check", "good.show"]).run();
    assert!(out.stderr.contains("understood"), "{}", out.stderr);
    let out = sb.showc().args(["build", "good.show", "--emit", "ir", "-o", "o2"]).run();
    assert!(out.stderr.contains("wrote"), "{}", out.stderr);
}

#[test]
fn a_build_killed_part_way_leaves_the_previous_outputs_whole() {
    // A complete build of one show, then builds of another into the same
    // folder killed after various delays: whenever the kill lands, the
    // folder is either the first build, untouched, or the second, complete
    // — every file its manifest lists, with its hash, and nothing else.
    let sb = Sandbox::new();
    sb.file("good.show", GOOD);
    let other = root().join("shows/examples/logo_text.show");
    sb.showc().args(["build", "good.show", "-o", "out"]).run().code(0);
    let consistent = |t: &BTreeMap<String, Vec<u8>>| -> Option<String> {
        let m: Value = serde_json::from_slice(t.get("manifest.json")?).ok()?;
        let listed = m["files"].as_object()?;
        let mut names: Vec<&str> =
            t.keys().map(String::as_str).filter(|n| *n != "manifest.json" && *n != "timings.json").collect();
        names.sort_unstable();
        let mut want: Vec<&str> = listed.keys().map(String::as_str).collect();
        want.sort_unstable();
        (names == want && listed.iter().all(|(n, h)| h.as_str() == Some(sha256_hex(&t[n.as_str()]).as_str())))
            .then(|| m["files"].to_string())
    };
    let first = consistent(&tree(&sb.join("out"))).expect("the first build is whole");
    for delay_ms in [5, 40, 150, 400, 900, 1600] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_showc"))
            .env("SHOWC_CACHE", "off")
            .args(["build", other.to_str().unwrap(), "-o", "out", "-q"])
            .current_dir(sb.path())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        assert!(consistent(&tree(&sb.join("out"))).is_some(), "half-written after {delay_ms} ms");
    }
    // Left to finish, the second build replaces the first whole.
    sb.showc().args(["build", other.to_str().unwrap(), "-o", "out", "-q"]).run().code(0);
    let last = consistent(&tree(&sb.join("out"))).expect("the second build is whole");
    assert_ne!(last, first);
}

#[test]
fn a_progress_bar_names_the_stage_and_counts_on_a_terminal_only() {
    let show = root().join("shows/paper/fig5_sphere_square.show");
    // Not a terminal (a CI log): no spinner, no escape codes.
    let out = Command::new(env!("CARGO_BIN_EXE_showc"))
        .env("SHOWC_CACHE", "off")
        .args(["check", show.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains('\u{1b}') && !err.contains("simulate 0s"), "{err}");
    // On a pseudo-terminal (util-linux `script`, where there is one), the
    // stages are named as they run, and --quiet silences them.
    if Path::new("/usr/bin/script").exists() {
        let run = |extra: &str| {
            let cmd = format!("{} check {} {extra}", env!("CARGO_BIN_EXE_showc"), show.to_str().unwrap());
            let o = Command::new("/usr/bin/script")
                .env("SHOWC_CACHE", "off")
                .args(["-qec", &cmd, "/dev/null"])
                .output()
                .unwrap();
            String::from_utf8_lossy(&o.stdout).into_owned()
        };
        // The bar is drawn when the terminal's refresh (every 100 ms) falls
        // within a stage, which a machine loaded by the other tests may not
        // give for the short ones: up to three runs on one thread (slower
        // stages), one of which must name the spline stage and the
        // simulation's control steps. A bar that never names them fails
        // all three.
        let named = |s: &str| s.contains("spline") && s.contains("simulate") && s.contains("(control steps)");
        let tries: Vec<String> = (0..3).map(|_| run("--threads 1")).take_while(|s| !named(s)).collect();
        assert!(tries.len() < 3, "{tries:?}");
        assert!(!run("--quiet").contains("simulate"));
    }
}

// ------------------------------------------------------------ the work estimate

#[test]
fn verbose_prints_the_run_time_estimate_of_the_passes_it_runs() {
    let sb = Sandbox::new();
    sb.file("good.show", std::fs::read(root().join("shows/paper/fig5_sphere_square.show")).unwrap());
    let out = sb.showc().args(["--verbose", "check", "good.show"]).run();
    out.code(0);
    let line = out.stderr.lines().find(|l| l.contains("of passes on two cores")).unwrap_or_default();
    for pass in ["goals", "assign", "spline", "verify", "simulate"] {
        assert!(line.contains(pass), "{pass} in: {}", out.stderr);
    }
    // Through `splines`, only the passes that run.
    let out = sb.showc().args(["--verbose", "build", "good.show", "--emit", "splines", "-o", "out"]).run();
    out.code(0);
    let line = out.stderr.lines().find(|l| l.contains("of passes on two cores")).unwrap_or_default();
    assert!(line.contains("spline") && !line.contains("simulate"), "{}", out.stderr);
}

/// Each pass's line of `--verbose` ends with the peak memory as the pass
/// ended (Linux): one for every pass that ran (the goals' on their last
/// line, the viewpoint's), none for parse and lower,
/// never falling, and the last within the process's peak.
#[test]
fn verbose_gives_the_peak_memory_as_each_pass_ended() {
    if !std::path::Path::new("/proc/self/status").exists() {
        return;
    }
    let sb = Sandbox::new();
    sb.file("good.show", std::fs::read(root().join("shows/paper/fig5_sphere_square.show")).unwrap());
    let out = sb.showc().args(["--verbose", "check", "good.show"]).run();
    out.code(0);
    let mb = |l: &str, key: &str| -> Option<f64> {
        let (_, rest) = l.split_once(key)?;
        rest.trim().strip_suffix("MB")?.trim().parse().ok()
    };
    let mut peaks = vec![];
    for pass in ["parse", "lower", "viewpoint", "assign", "spline", "verify", "simulate", "energy"] {
        let line = out.stderr.lines().find(|l| l.trim_start().starts_with(&format!("{pass} "))).unwrap_or_default();
        let peak = mb(line, " peak ");
        if matches!(pass, "parse" | "lower") {
            assert!(peak.is_none(), "{pass}: {line}");
        } else {
            peaks.push(peak.unwrap_or_else(|| panic!("no peak on {pass}'s line: {}", out.stderr)));
        }
    }
    assert!(peaks.windows(2).all(|w| w[0] <= w[1]) && peaks[0] > 1.0, "{peaks:?}");
    let whole = out.stderr.lines().find_map(|l| mb(l, "peak mem")).unwrap();
    assert!(peaks.last().copied().unwrap() <= whole, "{peaks:?} {whole}");
}

/// The long-run warning comes before the passes start: seconds into a run
/// estimated at minutes, it is on stderr already.
/// Runs `showc ARGS` in `sb`, reads its stderr line by line until `done`
/// says a line is the last wanted (or a minute passes), then stops it:
/// the lines, and whether it was still running then.
fn early_lines(sb: &Sandbox, args: &[&str], done: impl Fn(&str) -> bool) -> (Vec<String>, bool) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_showc"))
        .env("SHOWC_CACHE", "off")
        .args(args)
        .current_dir(sb.path())
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let started = std::time::Instant::now();
    let mut seen = vec![];
    while started.elapsed() < std::time::Duration::from_secs(60) {
        match rx.recv_timeout(std::time::Duration::from_millis(200)) {
            Ok(line) => {
                let last = done(&line);
                seen.push(line);
                if last {
                    break;
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    let still_running = child.try_wait().unwrap().is_none();
    let _ = child.kill();
    let _ = child.wait();
    (seen, still_running)
}

/// The early warning (the work estimate's, printed before the passes
/// start) goes through the one rendering every diagnostic does: on the
/// terminal and in `--format json` it is exactly what the library renders
/// for it, and its JSON object has the same keys as a pass's warning.
#[test]
fn an_early_warning_is_printed_as_a_pass_warning_is() {
    use showc::diag::{self, Format};
    let sb = Sandbox::new();
    let long = std::fs::read(root().join("tests/ui/budget/long.show")).unwrap();
    sb.file("long.show", long.clone());
    let mut c = showc::driver::compile_bytes("long.show", &long, None);
    let _ = showc::driver::estimate_work(&mut c, showc::stage::Stage::LAST);
    let human = diag::render(&c.diags, &c.sources, Format::Human { colour: false });
    let want: Vec<&str> = human.lines().collect();
    let count = std::cell::Cell::new(0);
    let (seen, running) = early_lines(&sb, &["check", "long.show"], |_| {
        count.set(count.get() + 1);
        count.get() >= want.len()
    });
    assert!(running, "{seen:?}");
    assert!(want.len() > 3, "{human}");
    assert_eq!(seen.get(..want.len()), Some(&want.iter().map(|l| l.to_string()).collect::<Vec<_>>()[..]), "{human}");
    let json = diag::render(&c.diags, &c.sources, Format::Json);
    let (seen, running) = early_lines(&sb, &["check", "--format", "json", "long.show"], |_| true);
    assert!(running, "{seen:?}");
    assert_eq!(seen.first().map(String::as_str), json.lines().next(), "{seen:?}");
    let early: Value = serde_json::from_str(&seen[0]).unwrap();
    assert_eq!(early["code"], "showc::budget::long", "{early}");
    // A pass's warning (the assignment's), from the end of a run.
    sb.file("tight.show", std::fs::read(root().join("tests/ui/assign/close_handover.show")).unwrap());
    let out = sb.showc().args(["check", "--format", "json", "tight.show"]).run();
    let late: Value = out
        .json_diags()
        .into_iter()
        .find(|v| v["code"] == "showc::assign::close_handover")
        .unwrap_or_else(|| panic!("{}", out.stderr));
    let keys = |v: &Value| v.as_object().map(|o| o.keys().cloned().collect::<Vec<_>>()).unwrap_or_default();
    assert_eq!(keys(&early), keys(&late), "{early}\n{late}");
    assert_eq!(early["severity"], late["severity"], "{early}\n{late}");
}

#[test]
fn a_long_run_is_warned_of_before_the_passes_start() {
    let sb = Sandbox::new();
    sb.file("long.show", std::fs::read(root().join("tests/ui/budget/long.show")).unwrap());
    let (seen, still_running) = early_lines(&sb, &["check", "long.show"], |l| l.contains("help:"));
    let text = seen.join("\n");
    assert!(text.contains("showc::budget::long") && text.contains("simulate pass"), "{text}");
    assert!(text.contains("8 vehicles × 131117 flight frames"), "{text}");
    assert!(still_running, "the warning came while the passes ran, not after them: {text}");
}

/// A goal above the ceiling or outside the geofence is known once the
/// goals are made: the run ends there, before the trajectories are
/// planned, with exit 1, the verification's code at the keyframe, and a
/// report whose stages say that nothing after the viewpoint ran.
#[test]
fn goals_outside_the_site_end_the_run_before_the_spline() {
    let sb = Sandbox::new();
    for (name, code) in [("too_high", "showc::verify::altitude"), ("fence_second_keyframe", "showc::verify::geofence")]
    {
        let file = format!("{name}.show");
        sb.file(&file, std::fs::read(root().join(format!("tests/ui/verify/{name}.show"))).unwrap());
        let out = sb.showc().args(["check", "--format", "json", &file, "--report", "r.json"]).run();
        out.code(1);
        let diags = out.json_diags();
        assert!(diags.iter().any(|d| d["code"] == code), "{}", out.stderr);
        let report: Value = serde_json::from_str(&std::fs::read_to_string(sb.join("r.json")).unwrap()).unwrap();
        let stages = &report["stages"];
        assert_eq!(stages["complete"], false, "{stages}");
        assert_eq!(stages["run"], serde_json::json!(["parse", "lower", "goals", "viewpoint"]), "{stages}");
        let skipped: Vec<&str> =
            stages["skipped"].as_array().unwrap().iter().filter_map(|s| s["stage"].as_str()).collect();
        assert_eq!(skipped, ["assign", "spline", "verify", "simulate", "energy"], "{stages}");
        assert!(report["trajectories"].is_null() || report.get("trajectories").is_none(), "{report}");
    }
}
