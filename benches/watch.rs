//! From an edit to the page: `showc watch` on a copy of a show (record_1000
//! by default), its cache in a folder of its own. The first build fills
//! the cache; then a colour-only edit (the first `color NAME` becomes
//! another colour), timed from the save to the status saying a new preview
//! is served, to the page read whole, and to the build published; then the
//! edit undone (the build kept whole, copied); then `showc build` of the
//! unchanged show in another process. Targets: a colour-only edit of
//! record_1000 in the page within 3 s, an unchanged rebuild within 2 s.
//!
//! ```text
//! cargo bench --bench watch                                   # record_1000, 2 threads
//! cargo bench --bench watch -- --show shows/paper/fig7_walking_human.show --threads 1
//! ```

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A step that failed, said.
trait Or<T> {
    fn or_say(self, what: &str) -> Result<T, String>;
}

impl<T, E: std::fmt::Display> Or<T> for Result<T, E> {
    fn or_say(self, what: &str) -> Result<T, String> {
        self.map_err(|e| format!("{what}: {e}"))
    }
}

impl<T> Or<T> for Option<T> {
    fn or_say(self, what: &str) -> Result<T, String> {
        self.ok_or_else(|| what.to_string())
    }
}

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

/// A GET of `path` at `addr` (host:port): the body.
fn get(addr: &str, path: &str) -> Option<Vec<u8>> {
    let mut s = TcpStream::connect(addr).ok()?;
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").ok()?;
    let mut all = vec![];
    s.read_to_end(&mut all).ok()?;
    let at = all.windows(4).position(|w| w == b"\r\n\r\n")?;
    Some(all[at + 4..].to_vec())
}

/// The status's JSON.
fn status(addr: &str) -> Option<serde_json::Value> {
    serde_json::from_slice(&get(addr, "/__showc/status")?).ok()
}

/// Polls the status every 5 ms until `done` holds (at most `limit`).
fn until(addr: &str, limit: Duration, done: impl Fn(&serde_json::Value) -> bool) -> Option<serde_json::Value> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Some(s) = status(addr).filter(|s| done(s)) {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}

fn n(s: &serde_json::Value, key: &str) -> u64 {
    s[key].as_u64().unwrap_or(0)
}

/// The show's folder copied (its `.show` files and assets, one level).
fn copy_folder(from: &Path, to: &Path) -> Result<(), String> {
    std::fs::create_dir_all(to).or_say("a temporary folder")?;
    for e in std::fs::read_dir(from).or_say("the show's folder")?.flatten() {
        let p = e.path();
        if p.is_file() {
            std::fs::copy(&p, to.join(e.file_name())).or_say("a copy")?;
        } else if p.is_dir() {
            copy_folder(&p, &to.join(e.file_name()))?;
        }
    }
    Ok(())
}

/// The first `color NAME` made the next other colour the show names.
fn recoloured(text: &str) -> Option<String> {
    let names: Vec<(usize, &str)> = text
        .match_indices(" color ")
        .filter_map(|(i, m)| {
            let at = i + m.len();
            let end = at + text[at..].find(|c: char| !c.is_alphanumeric() && c != '_')?;
            Some((at, &text[at..end]))
        })
        .collect();
    let &(at, first) = names.first()?;
    let other = names.iter().map(|n| n.1).find(|n| *n != first)?;
    Some(format!("{}{other}{}", &text[..at], &text[at + first.len()..]))
}

fn main() {
    if let Err(e) = bench() {
        println!("watch bench: {e}");
    }
}

fn bench() -> Result<(), String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let show = root.join(arg("--show").unwrap_or_else(|| "shows/scale/record_1000.show".into()));
    let threads = arg("--threads").unwrap_or_else(|| "2".into());
    let tmp = std::env::temp_dir().join(format!("showc-bench-watch-{}", std::process::id()));
    let folder = tmp.join("show");
    copy_folder(show.parent().or_say("a folder")?, &folder)?;
    let file = folder.join(show.file_name().or_say("a file")?);
    let text = std::fs::read_to_string(&file).or_say("the show")?;
    let Some(edited) = recoloured(&text) else {
        return Err(format!("{}: no two `color NAME`s to swap", show.display()));
    };
    let (out, cache) = (tmp.join("out"), tmp.join("cache"));
    let exe = env!("CARGO_BIN_EXE_showc");
    let mut child = Command::new(exe)
        .args(["watch", "--port", "0", "--threads", &threads, "-o"])
        .arg(&out)
        .arg(&file)
        .env("SHOWC_CACHE_DIR", &cache)
        .env_remove("SHOWC_CACHE")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .or_say("showc watch")?;
    let mut line = String::new();
    let stdout = child.stdout.take().or_say("its stdout")?;
    BufReader::new(stdout).read_line(&mut line).or_say("the URL line")?;
    let addr = line.split("http://").nth(1).and_then(|u| u.split('/').next()).or_say("an address")?.to_string();
    let start = Instant::now();
    let first = until(&addr, Duration::from_secs(1800), |s| n(s, "build") >= 1).or_say("the first build")?;
    println!(
        "{}: first build {:.2} s (exit {}, ran {})",
        show.display(),
        start.elapsed().as_secs_f64(),
        first["exit_code"],
        first["ran"]
    );
    let edit = |text: &str, what: &str| {
        let before = status(&addr).or_say("a status")?;
        let (build, preview) = (n(&before, "build"), n(&before, "preview"));
        let saved = Instant::now();
        std::fs::write(&file, text).or_say("the edit")?;
        let shown = until(&addr, Duration::from_secs(600), |s| n(s, "preview") > preview);
        let page_at = saved.elapsed().as_secs_f64();
        let page = get(&addr, "/").map_or(0, |p| p.len());
        let read_at = saved.elapsed().as_secs_f64();
        let done = until(&addr, Duration::from_secs(600), |s| {
            n(s, "build") > build && !s["building"].as_bool().unwrap_or(true)
        })
        .or_say("the build")?;
        println!(
            "{what}: preview served {:.2} s after the save, read ({:.1} MB) at {read_at:.2} s; build published at {:.2} s \
             (reused {}, ran {}, copied {}){}",
            page_at,
            page as f64 / 1e6,
            saved.elapsed().as_secs_f64(),
            done["reused"],
            done["ran"],
            done["copied"],
            if shown.is_none() { " — no new preview" } else { "" }
        );
        Ok::<(), String>(())
    };
    edit(&edited, "colour-only edit")?;
    edit(&text, "edit undone")?;
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    let _ = child.wait();
    let rebuilt = Instant::now();
    let r = Command::new(exe)
        .args(["build", "--threads", &threads, "-o"])
        .arg(tmp.join("again"))
        .arg(&file)
        .env("SHOWC_CACHE_DIR", &cache)
        .env_remove("SHOWC_CACHE")
        .output()
        .or_say("showc build")?;
    println!("unchanged rebuild (showc build): {:.2} s (exit {:?})", rebuilt.elapsed().as_secs_f64(), r.status.code());
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(())
}
