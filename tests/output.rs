//! The output folder through the `showc` binary: which folders a build
//! uses, replaces or refuses (a user's file is never deleted), the
//! leftovers of killed builds, and SIGINT / SIGTERM during a build or a
//! check (exit 130 / 143, one line, the previous build intact, no
//! temporary folder left).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use tempfile::TempDir;

mod common;

/// A small show (6 vehicles, a few seconds to build).
const GOOD: &str = "\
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

/// The marker file of showc's temporary folders.
const MARKER: &str = ".showc-temporary";

/// A PID above any kernel's `pid_max`: never a live process.
const DEAD: u32 = 99_999_999;

struct Sandbox {
    dir: TempDir,
}

impl Sandbox {
    fn new() -> Self {
        let sb = Sandbox { dir: tempfile::tempdir().unwrap() };
        sb.file("good.show", GOOD);
        sb
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }

    fn join(&self, p: &str) -> PathBuf {
        self.path().join(p)
    }

    fn file(&self, p: &str, text: &str) {
        let path = self.join(p);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }

    fn command(&self, args: &[&str]) -> Command {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_showc"));
        cmd.env("SHOWC_CACHE", "off");
        cmd.args(args).current_dir(self.path()).env("NO_COLOR", "1").stdin(Stdio::null());
        cmd
    }

    /// Runs showc; returns the exit code and stderr.
    fn run(&self, args: &[&str]) -> (i32, String) {
        let out = self.command(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        let code = out.status.code().unwrap_or_else(|| panic!("showc {args:?} died on a signal\n{stderr}"));
        assert_ne!(code, 101, "showc {args:?} panicked\n{stderr}");
        (code, stderr)
    }

    /// Runs a build that must be refused with `code`; returns its stderr.
    fn refused(&self, args: &[&str], code: &str) -> String {
        let before = tree(self.path());
        let (exit, stderr) = self.run(args);
        assert_eq!(exit, 2, "showc {args:?}: {stderr}");
        assert!(stderr.contains(code), "showc {args:?}: want {code}\n{stderr}");
        assert_eq!(tree(self.path()), before, "showc {args:?} changed files");
        // As one line (miette wraps the message).
        stderr.replace('│', " ").split_whitespace().collect::<Vec<_>>().join(" ")
    }
}

/// Every file and folder under `dir` (symbolic links not followed), with
/// the bytes of each file.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        let Ok(rd) = std::fs::read_dir(dir) else { return };
        for e in rd {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(base).unwrap().to_string_lossy().replace('\\', "/");
            let ft = std::fs::symlink_metadata(&p).unwrap().file_type();
            if ft.is_symlink() {
                out.insert(format!("{rel}@"), std::fs::read_link(&p).unwrap().to_string_lossy().as_bytes().to_vec());
            } else if ft.is_dir() {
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

/// A build's files without `timings.json` (not deterministic).
fn built(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut t = tree(dir);
    t.remove("timings.json");
    t
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

const IR: &[&str] = &["--emit", "ir"];

fn args<'a>(head: &[&'a str], tail: &[&'a str]) -> Vec<&'a str> {
    head.iter().chain(tail).copied().collect()
}

// ------------------------------------------------------------ the folder rule

#[test]
fn a_users_file_beside_a_previous_build_is_kept_and_named() {
    let sb = Sandbox::new();
    assert_eq!(sb.run(&args(&["build", "good.show", "-o", "out"], IR)).0, 0);
    sb.file("out/notes.txt", "my notes");
    let err = sb.refused(&args(&["build", "good.show", "-o", "out"], IR), "showc::output::exists");
    assert!(err.contains("notes.txt"), "{err}");
    assert!(err.contains("help:"), "{err}");
}

#[test]
fn a_folder_holding_the_input_is_refused_even_with_a_build_in_it() {
    let sb = Sandbox::new();
    // What was seen: `dir/good.show -o dir` over an earlier build wiped
    // the show.
    assert_eq!(sb.run(&args(&["build", "good.show", "-o", "dir"], IR)).0, 0);
    sb.file("dir/good.show", GOOD);
    let err = sb.refused(&args(&["build", "dir/good.show", "-o", "dir"], IR), "showc::output::holds_input");
    assert!(err.contains("good.show"), "{err}");
    // Alone in its folder, and with a manifest that lists it, hash and all.
    sb.file("solo/good.show", GOOD);
    sb.refused(&args(&["build", "solo/good.show", "-o", "solo"], IR), "showc::output::holds_input");
    let hash = sha256_hex(GOOD.as_bytes());
    sb.file(
        "solo/manifest.json",
        &format!(r#"{{"generator":"showc","version":"0.1.0","files":{{"good.show":"{hash}"}}}}"#),
    );
    sb.refused(&args(&["build", "solo/good.show", "-o", "solo"], IR), "showc::output::holds_input");
    // The current folder, and an ancestor of the show.
    sb.refused(&args(&["build", "good.show", "-o", "."], IR), "showc::output::holds_input");
    sb.file("deep/a/b/good.show", GOOD);
    sb.refused(&args(&["build", "deep/a/b/good.show", "-o", "deep"], IR), "showc::output::holds_input");
    // An imported file.
    sb.file("lib/shapes.show", "let radius = 2 m\n");
    sb.file(
        "main.show",
        &GOOD
            .replace(
                "import std::shapes::sphere\n",
                "import std::shapes::sphere\nimport \"lib/shapes.show\"::{radius}\n",
            )
            .replace("sphere(radius: 2 m)", "sphere(radius: radius)"),
    );
    assert_eq!(sb.run(&["check", "main.show"]).0, 0, "the show with an import is good");
    sb.refused(&args(&["build", "main.show", "-o", "lib"], IR), "showc::output::holds_input");
}

#[test]
fn a_folder_holding_a_mesh_the_show_reads_is_refused() {
    let sb = Sandbox::new();
    let gem = Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/assets/gem.obj");
    sb.file("assets/cube.obj", &std::fs::read_to_string(gem).unwrap());
    let show = GOOD
        .replace("import std::shapes::sphere\n", "import std::shapes::sphere\nimport std::shapes::mesh\n")
        .replace("sphere(radius: 3 m)", "mesh(\"assets/cube.obj\", size: 6 m)");
    sb.file("mesh.show", &show);
    let (code, err) = sb.run(&["check", "mesh.show"]);
    assert!(code == 0 || code == 1, "the show is understood: {err}");
    sb.refused(&args(&["build", "mesh.show", "-o", "assets"], IR), "showc::output::holds_input");
}

#[test]
fn a_forged_manifest_listing_nothing_protects_nothing() {
    let sb = Sandbox::new();
    sb.file("photos/cat.jpg", "meow");
    sb.file("photos/dog.jpg", "woof");
    sb.file("photos/manifest.json", r#"{"generator":"showc","version":"0.1.0","files":{}}"#);
    let err = sb.refused(&args(&["build", "good.show", "-o", "photos"], IR), "showc::output::exists");
    assert!(err.contains("cat.jpg") && err.contains("dog.jpg"), "{err}");
    // Many files: the first few, and how many more.
    for i in 0..20 {
        sb.file(&format!("many/f{i:02}.txt"), "x");
    }
    let err = sb.refused(&args(&["build", "good.show", "-o", "many"], IR), "showc::output::exists");
    assert!(err.contains("f00.txt") && err.contains("and 15 more"), "{err}");
}

#[test]
fn an_output_the_user_edited_is_theirs() {
    let sb = Sandbox::new();
    assert_eq!(sb.run(&args(&["build", "good.show", "-o", "out"], IR)).0, 0);
    let mut ir = std::fs::read_to_string(sb.join("out/ir.ron")).unwrap();
    ir.push_str("// my note\n");
    sb.file("out/ir.ron", &ir);
    let err = sb.refused(&args(&["build", "good.show", "-o", "out"], IR), "showc::output::exists");
    assert!(err.contains("ir.ron (changed since showc wrote it)"), "{err}");
}

#[test]
fn an_empty_folder_is_used_and_an_unchanged_build_replaced() {
    let sb = Sandbox::new();
    std::fs::create_dir(sb.join("ci")).unwrap();
    let (code, err) = sb.run(&args(&["build", "good.show", "-o", "ci"], IR));
    assert_eq!(code, 0, "{err}");
    assert_eq!(names(&sb.join("ci")), ["ir.ron", "manifest.json", "timings.json"]);
    // The same build again, then a bigger one, replace it.
    assert_eq!(sb.run(&args(&["build", "good.show", "-o", "ci"], IR)).0, 0);
    assert_eq!(sb.run(&["build", "good.show", "-o", "ci", "--emit", "ir,goals"]).0, 0);
    assert_eq!(names(&sb.join("ci")), ["goals.json", "ir.ron", "manifest.json", "timings.json"]);
    assert_eq!(names(sb.path()), ["ci", "good.show"], "no temporary folder left");
}

#[test]
fn a_sub_folder_or_a_symbolic_link_is_in_the_way() {
    let sb = Sandbox::new();
    assert_eq!(sb.run(&args(&["build", "good.show", "-o", "out"], IR)).0, 0);
    std::fs::create_dir(sb.join("out/plots")).unwrap();
    let err = sb.refused(&args(&["build", "good.show", "-o", "out"], IR), "showc::output::exists");
    assert!(err.contains("plots/"), "{err}");
    std::fs::remove_dir(sb.join("out/plots")).unwrap();
    #[cfg(unix)]
    {
        sb.file("elsewhere/keep.txt", "precious");
        std::os::unix::fs::symlink(sb.join("elsewhere"), sb.join("out/link")).unwrap();
        let err = sb.refused(&args(&["build", "good.show", "-o", "out"], IR), "showc::output::exists");
        assert!(err.contains("link (a symbolic link)"), "{err}");
        std::fs::remove_file(sb.join("out/link")).unwrap();
        // The target itself a link: not followed.
        std::fs::create_dir(sb.join("real")).unwrap();
        std::os::unix::fs::symlink(sb.join("real"), sb.join("alias")).unwrap();
        sb.refused(&args(&["build", "good.show", "-o", "alias"], IR), "showc::output::not_a_folder");
    }
}

// ---------------------------------------------------------------- leftovers

#[test]
fn stale_temporary_folders_are_removed_only_when_marked_and_dead() {
    let sb = Sandbox::new();
    assert_eq!(sb.run(&args(&["build", "good.show", "-o", "out"], IR)).0, 0);
    let marked = format!(".out.showc-tmp-{DEAD}");
    sb.file(&format!("{marked}/{MARKER}"), "");
    sb.file(&format!("{marked}/trajectories.csv"), "t,x\n0,0\n");
    let old = format!(".out.showc-old-{DEAD}");
    sb.file(&format!("{old}/{MARKER}"), "");
    sb.file(&format!("{old}/ir.ron"), "()");
    let unmarked = format!(".out.showc-tmp-{}", DEAD - 1);
    sb.file(&format!("{unmarked}/mine.txt"), "not showc's");
    let (code, err) = sb.run(&args(&["build", "good.show", "-o", "out"], IR));
    assert_eq!(code, 0, "{err}");
    assert_eq!(names(sb.path()), [unmarked.as_str(), "good.show", "out"]);
    assert_eq!(names(&sb.join(&unmarked)), ["mine.txt"]);
}

// ------------------------------------------------------------------ signals

/// A build long enough to interrupt: 6 vehicles on one thread take
/// seconds in the verify pass.
#[cfg(unix)]
fn long_show(sb: &Sandbox) -> &'static str {
    let human = Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/paper/fig2_human.show");
    sb.file("long.show", &std::fs::read_to_string(human).unwrap());
    "long.show"
}

/// A build that writes long: the paper's sphere with its tables at 1 kHz
/// (half a second of passes, then seconds of writing, on one thread).
#[cfg(unix)]
fn long_writes(sb: &Sandbox) -> &'static str {
    let sphere = Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/paper/fig1_sphere.show");
    let text = std::fs::read_to_string(sphere).unwrap();
    let text = text.replace("    land\n}", "    land\n    output { table_rate 1000 Hz }\n}");
    assert!(text.contains("1000 Hz"));
    sb.file("long.show", &text);
    "long.show"
}

/// Starts `args`, sends `signal` after `after`, returns how it ended.
#[cfg(unix)]
fn interrupt(sb: &Sandbox, args: &[&str], signal: &str, after: Duration) -> Output {
    let child = sb.command(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(after);
    let pid = child.id().to_string();
    let _ = Command::new("kill").args([signal, &pid]).status().unwrap();
    child.wait_with_output().unwrap()
}

#[cfg(unix)]
fn assert_interrupted(out: &Output, code: i32, signal: &str, sb: &Sandbox, before: &BTreeMap<String, Vec<u8>>) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{:?}\n{stderr}", out.status);
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line: {stderr}");
    assert!(lines[0].starts_with(&format!("interrupted ({signal})")), "{stderr}");
    assert!(lines[0].contains("nothing was written; out is as it was"), "{stderr}");
    assert_eq!(&built(&sb.join("out")), before, "the previous build is intact");
    assert_eq!(names(sb.path()), ["good.show", "long.show", "out"], "no temporary folder left");
}

#[cfg(unix)]
#[test]
fn sigint_and_sigterm_during_the_passes_keep_the_previous_build() {
    let sb = Sandbox::new();
    let show = long_show(&sb);
    assert_eq!(sb.run(&args(&["build", show, "-o", "out"], IR)).0, 0);
    let before = built(&sb.join("out"));
    for (signal, name, code) in [("-INT", "SIGINT", 130), ("-TERM", "SIGTERM", 143)] {
        let t = Instant::now();
        let out = interrupt(&sb, &["--threads", "1", "build", show, "-o", "out"], signal, Duration::from_millis(1500));
        assert_interrupted(&out, code, name, &sb, &before);
        assert!(t.elapsed() < Duration::from_secs(4), "it stopped at once: {:?}", t.elapsed());
    }
    // A check too: one line, the same codes.
    let out = interrupt(&sb, &["--threads", "1", "check", show], "-INT", Duration::from_millis(1500));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert_eq!(stderr.trim(), "interrupted (SIGINT): nothing was written");
    // With --format json, the line is a JSON diagnostic like every other.
    let out = interrupt(
        &sb,
        &["--format", "json", "--threads", "1", "build", show, "-o", "out"],
        "-TERM",
        Duration::from_millis(1500),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{stderr}");
    let lines: Vec<serde_json::Value> = stderr.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert_eq!(lines[0]["code"], "showc::interrupt::signal");
    assert_eq!(lines[0]["message"], "interrupted (SIGTERM): nothing was written; out is as it was");
    assert_eq!(&built(&sb.join("out")), &before);
}

/// A signal while the files are written (the temporary folder seen
/// holding a table): the folder is removed, the previous build kept.
#[cfg(unix)]
#[test]
fn sigint_during_the_writes_removes_the_temporary_folder() {
    let sb = Sandbox::new();
    long_writes(&sb);
    assert_eq!(sb.run(&args(&["build", "long.show", "-o", "out"], IR)).0, 0);
    let before = built(&sb.join("out"));
    let mut child = sb
        .command(&["--threads", "1", "build", "long.show", "-o", "out", "--emit", "tables,report"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let tmp = sb.join(&format!(".out.showc-tmp-{}", child.id()));
    let t = Instant::now();
    while !tmp.join("trajectories.csv").exists() {
        assert!(child.try_wait().unwrap().is_none(), "the build ended before its writes were seen");
        assert!(t.elapsed() < Duration::from_secs(120), "no writes after 120 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(tmp.join(MARKER).is_file(), "the temporary folder carries the marker");
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    let out = child.wait_with_output().unwrap();
    assert_interrupted(&out, 130, "SIGINT", &sb, &before);
}

/// Signals at every moment of a build (the passes, the writes, the
/// commit, after it): each run either is interrupted with the previous
/// build intact, or completes with the new one; never a half-swapped
/// folder, never a temporary folder left.
#[cfg(unix)]
#[test]
fn a_signal_at_any_moment_leaves_either_build_whole() {
    let sb = Sandbox::new();
    let show = long_writes(&sb);
    let full = ["--threads", "1", "build", show, "-o", "out", "--emit", "tables,report"];
    let t = Instant::now();
    assert_eq!(sb.run(&full).0, 0);
    let whole = t.elapsed();
    let new = built(&sb.join("out"));
    assert_eq!(sb.run(&args(&["build", show, "-o", "out"], IR)).0, 0);
    let previous = built(&sb.join("out"));
    let (mut interrupted, mut completed) = (0, 0);
    // From the passes to past the end, in small steps.
    let steps = 10;
    for i in 0..steps {
        let after = whole.mul_f64(0.1 + f64::from(i) / f64::from(steps));
        let out = interrupt(&sb, &full, "-INT", after);
        let stderr = String::from_utf8_lossy(&out.stderr);
        match out.status.code() {
            Some(130) => {
                interrupted += 1;
                let last = stderr.lines().last().unwrap_or("");
                assert!(last.starts_with("interrupted (SIGINT)"), "{stderr}");
                let now = built(&sb.join("out"));
                if last.contains("after the build was written") {
                    assert_eq!(now, new, "{stderr}");
                } else {
                    assert_eq!(now, previous, "{stderr}");
                }
            }
            Some(0) => completed += 1,
            other => panic!("{other:?}: {stderr}"),
        }
        assert_eq!(names(sb.path()), ["good.show", "long.show", "out"], "no temporary folder left ({stderr})");
        // Back to the previous build for the next try.
        if built(&sb.join("out")) != previous {
            assert_eq!(built(&sb.join("out")), new);
            assert_eq!(sb.run(&args(&["build", show, "-o", "out"], IR)).0, 0);
        }
    }
    eprintln!("{interrupted} interrupted, {completed} completed");
}

// ------------------------------------------------- single files and verify

/// Starts `args` with every temporary file and folder held for `pause_ms`,
/// waits until `tmp` (relative to the sandbox, with `{pid}` for the
/// child's id) exists, sends `signal` and returns how it ended.
#[cfg(unix)]
fn interrupt_at(sb: &Sandbox, args: &[&str], tmp: &str, signal: &str) -> Output {
    let child = sb
        .command(args)
        .env("SHOWC_WRITE_PAUSE_MS", "20000")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let tmp = sb.join(&tmp.replace("{pid}", &child.id().to_string()));
    let t = Instant::now();
    while std::fs::symlink_metadata(&tmp).is_err() {
        assert!(t.elapsed() < Duration::from_secs(120), "{} never appeared", tmp.display());
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    child.wait_with_output().unwrap()
}

#[cfg(unix)]
#[test]
fn check_files_are_replaced_whole_and_a_signal_while_writing_keeps_the_previous() {
    let sb = Sandbox::new();
    let (code, _) = sb.run(&["check", "good.show", "--report", "r.json", "--junit", "j.xml", "--sarif", "s.sarif"]);
    assert_eq!(code, 0);
    let report = std::fs::read(sb.join("r.json")).unwrap();
    assert!(serde_json::from_slice::<serde_json::Value>(&report).is_ok());
    // Each file is written beside itself, then renamed: a signal while it
    // is written leaves the previous one, and no temporary file.
    std::fs::write(sb.join("r.json"), "previous").unwrap();
    for (signal, name, code) in [("-INT", "SIGINT", 130), ("-TERM", "SIGTERM", 143)] {
        let out = interrupt_at(&sb, &["check", "good.show", "--report", "r.json"], ".r.json.showc-tmp-{pid}", signal);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{stderr}");
        assert_eq!(stderr.trim(), format!("interrupted ({name}): nothing was written"));
        assert_eq!(std::fs::read_to_string(sb.join("r.json")).unwrap(), "previous");
        assert_eq!(names(sb.path()), ["good.show", "j.xml", "r.json", "s.sarif"], "no temporary file left");
    }
    // A signal after the report, while the JUnit file is written: the line
    // says what was written.
    let out = interrupt_at(
        &sb,
        &["check", "good.show", "--report", "r.json", "--junit", "j.xml"],
        ".j.xml.showc-tmp-{pid}",
        "-INT",
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert_eq!(stderr.trim(), "interrupted (SIGINT) after r.json was written; nothing else was");
    assert_eq!(std::fs::read(sb.join("r.json")).unwrap(), report);
    assert_eq!(names(sb.path()), ["good.show", "j.xml", "r.json", "s.sarif"]);
}

#[test]
fn check_never_writes_over_what_it_reads_nor_into_a_folder() {
    let sb = Sandbox::new();
    let before = tree(sb.path());
    for flag in ["--report", "--junit", "--sarif"] {
        let (code, stderr) = sb.run(&["check", "good.show", flag, "good.show"]);
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains("showc::output::is_input"), "{stderr}");
        assert_eq!(tree(sb.path()), before, "the show is untouched");
    }
    std::fs::create_dir(sb.join("folder")).unwrap();
    let (code, stderr) = sb.run(&["check", "good.show", "--report", "folder"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("showc::output::write") && stderr.contains("it is a folder"), "{stderr}");
    // A device is written to, not replaced.
    #[cfg(unix)]
    assert_eq!(sb.run(&["check", "good.show", "--report", "/dev/null"]).0, 0);
}

#[cfg(unix)]
#[test]
fn fmt_rewrites_only_the_show_given_whole_through_a_link_and_a_signal_keeps_it() {
    let sb = Sandbox::new();
    let messy = GOOD.replace("    fleet 6", "fleet    6");
    sb.file("messy.show", &messy);
    sb.file("other.show", &messy);
    std::fs::set_permissions(sb.join("messy.show"), std::os::unix::fs::PermissionsExt::from_mode(0o600)).unwrap();
    // Interrupted while the formatted text is written: the show as it was.
    for (signal, name, code) in [("-INT", "SIGINT", 130), ("-TERM", "SIGTERM", 143)] {
        let out = interrupt_at(&sb, &["fmt", "messy.show"], ".messy.show.showc-tmp-{pid}", signal);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{stderr}");
        assert_eq!(stderr.trim(), format!("interrupted ({name}): nothing was written; messy.show is as it was"));
        assert_eq!(std::fs::read_to_string(sb.join("messy.show")).unwrap(), messy);
        assert_eq!(names(sb.path()), ["good.show", "messy.show", "other.show"], "no temporary file left");
    }
    // Through a symbolic link: the link stays, its target is formatted,
    // with the permissions it had; nothing else changes.
    std::os::unix::fs::symlink("messy.show", sb.join("link.show")).unwrap();
    assert_eq!(sb.run(&["fmt", "link.show"]).0, 0);
    assert!(std::fs::symlink_metadata(sb.join("link.show")).unwrap().file_type().is_symlink());
    assert_ne!(std::fs::read_to_string(sb.join("messy.show")).unwrap(), messy);
    assert_eq!(sb.run(&["fmt", "--check", "messy.show"]).0, 0, "formatted");
    let mode =
        std::os::unix::fs::PermissionsExt::mode(&std::fs::metadata(sb.join("messy.show")).unwrap().permissions());
    assert_eq!(mode & 0o777, 0o600);
    assert_eq!(std::fs::read_to_string(sb.join("other.show")).unwrap(), messy);
    assert_eq!(names(sb.path()), ["good.show", "link.show", "messy.show", "other.show"]);
    // Edited by someone else while fmt works: refused, the edit kept.
    let mut child = sb
        .command(&["fmt", "other.show"])
        .env("SHOWC_WRITE_PAUSE_MS", "1500")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let tmp = sb.join(&format!(".other.show.showc-tmp-{}", child.id()));
    let t = Instant::now();
    while !tmp.exists() {
        assert!(child.try_wait().unwrap().is_none() && t.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(5));
    }
    sb.file("other.show", "// the user's edit\n");
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("changed while showc was working on it"), "{stderr}");
    assert_eq!(std::fs::read_to_string(sb.join("other.show")).unwrap(), "// the user's edit\n");
    assert_eq!(names(sb.path()), ["good.show", "link.show", "messy.show", "other.show"]);
}

/// A sandbox holding the Skybrush fixture as `show.skyc`.
fn skyc_sandbox() -> Sandbox {
    let sb = Sandbox::new();
    std::fs::write(sb.join("show.skyc"), common::skybrush::skyc()).unwrap();
    sb
}

#[test]
fn verify_writes_its_reports_into_a_folder_by_the_build_rule() {
    let sb = skyc_sandbox();
    // By default build/<file stem>/: report.json, report.html,
    // preview.html, the manifest and the timings.
    let (code, stderr) = sb.run(&["verify", "show.skyc"]);
    assert!(code == 0 || code == 1, "{stderr}");
    let out = sb.join("build/show");
    assert_eq!(names(&out), ["manifest.json", "preview.html", "report.html", "report.json", "timings.json"]);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    let listed: Vec<&String> = manifest["files"].as_object().unwrap().keys().collect();
    assert_eq!(listed, ["preview.html", "report.html", "report.json"]);
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["source"]["format"], "skyc");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.contains("Limits") && html.contains("Simulation"));
    assert!(
        stderr.contains("wrote report.json, report.html, preview.html, manifest.json, timings.json to build/show"),
        "{stderr}"
    );
    // Again: its own folder is replaced.
    assert_eq!(sb.run(&["verify", "show.skyc"]).0, code);
    // A build's show.skyc (in a folder with a manifest) is verified into
    // build/<folder>-verify/, not into build/show/, which it would replace.
    let show_build = tree(&out);
    sb.file("build/fig5/manifest.json", r#"{"generator":"showc","version":"0","files":{}}"#);
    std::fs::copy(sb.join("show.skyc"), sb.join("build/fig5/show.skyc")).unwrap();
    let (c, stderr) = sb.run(&["verify", "build/fig5/show.skyc"]);
    assert_eq!(c, code, "{stderr}");
    assert!(stderr.contains("to build/fig5-verify"), "{stderr}");
    assert_eq!(
        names(&sb.join("build/fig5-verify")),
        ["manifest.json", "preview.html", "report.html", "report.json", "timings.json"]
    );
    assert_eq!(tree(&out), show_build, "build/show was touched");
    // -o: a folder holding anything else is refused, named, untouched.
    sb.file("mine/notes.txt", "mine");
    let before = tree(sb.path());
    let (c, stderr) = sb.run(&["verify", "show.skyc", "-o", "mine"]);
    assert_eq!(c, 2, "{stderr}");
    assert!(stderr.contains("showc::output::exists") && stderr.contains("notes.txt"), "{stderr}");
    // And so is a folder holding the .skyc file it reads.
    let (c, stderr) = sb.run(&["verify", "show.skyc", "-o", "."]);
    assert_eq!(c, 2, "{stderr}");
    assert!(stderr.contains("showc::output::holds_input"), "{stderr}");
    assert_eq!(tree(sb.path()), before, "nothing written, nothing removed");
    // An unreadable file: exit 2, nothing written.
    let (c, _) = sb.run(&["verify", "missing.skyc", "-o", "fresh"]);
    assert_eq!(c, 2);
    assert!(!sb.join("fresh").exists());
}

#[cfg(unix)]
#[test]
fn verify_interrupted_keeps_the_previous_folder() {
    let sb = skyc_sandbox();
    let code = sb.run(&["verify", "show.skyc", "-o", "out"]).0;
    assert!(code == 0 || code == 1);
    let before = built(&sb.join("out"));
    let out = interrupt_at(&sb, &["verify", "show.skyc", "-o", "out"], ".out.showc-tmp-{pid}", "-TERM");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{stderr}");
    assert_eq!(stderr.lines().last().unwrap_or(""), "interrupted (SIGTERM): nothing was written; out is as it was");
    assert_eq!(built(&sb.join("out")), before);
    assert_eq!(names(sb.path()), ["good.show", "out", "show.skyc"], "no temporary folder left");
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}
