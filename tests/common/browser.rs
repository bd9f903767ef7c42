//! A headless Chromium driven over the DevTools protocol, for the tests of
//! the pages showc writes (report.html, preview.html).
//!
//! Chromium is started with `--remote-debugging-pipe`: it reads commands
//! from its file descriptor 3 (our pipe to its stdin, moved there by a
//! shell) and writes answers and events to 4 (our pipe from it), each a
//! JSON object ended by a NUL byte. A thread reads the answers into a
//! channel, so every wait has a deadline and a hung browser fails the test
//! instead of stopping it. Every request the page makes and every console
//! message or uncaught exception is recorded; no host name resolves, so
//! nothing can leave the machine even if a page tried.
//!
//! [`Browser::launch`] returns `Err` with the reason when no Chromium is on
//! the machine; [`Browser::or_skip`] turns that into a skip message, unless
//! `SHOWC_REQUIRE_BROWSER` is set (CI sets it after installing Chromium with
//! `scripts/install-test-deps.sh`), where a missing browser is a failure.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{RwLock, RwLockReadGuard, RwLockWriteGuard};
use std::time::{Duration, Instant};

use base64::Engine;
use serde_json::{Value, json};

/// How long any one answer may take.
const DEADLINE: Duration = Duration::from_secs(120);

/// The Chromium binaries looked for, in order.
const BINARIES: [&str; 3] = ["chromium", "chromium-browser", "google-chrome"];

/// The browser on the PATH, if any.
pub fn binary() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for b in BINARIES {
            let p = dir.join(b);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// A running headless Chromium.
pub struct Browser {
    child: Child,
    to: ChildStdin,
    from: Receiver<Value>,
    next: u64,
    /// Events that arrived while waiting for an answer, oldest first.
    events: Vec<Value>,
    profile: tempfile::TempDir,
    /// This browser's turn on the machine, held until it is closed.
    _turn: Turn,
}

/// The turns of a test binary's browsers. The tests of a binary run side by
/// side; most share the machine, but one that times a page against the
/// wall clock (the soundtrack's tests) runs alone, with no other Chromium
/// drawing beside it on a small machine.
static TURNS: RwLock<()> = RwLock::new(());

/// A browser's turn: shared with the others, or alone.
enum Turn {
    Shared(RwLockReadGuard<'static, ()>),
    Alone(RwLockWriteGuard<'static, ()>),
}

impl Turn {
    /// Waits for a turn (a test that failed holding one leaves it free).
    fn take(alone: bool) -> Turn {
        if alone {
            Turn::Alone(TURNS.write().unwrap_or_else(|e| e.into_inner()))
        } else {
            Turn::Shared(TURNS.read().unwrap_or_else(|e| e.into_inner()))
        }
    }
}

/// One tab, attached to its own session.
pub struct Page {
    session: String,
    /// The URL it opened.
    pub url: String,
}

impl Browser {
    /// Starts Chromium, or says why it cannot.
    pub fn launch() -> Result<Browser, String> {
        Browser::launch_in(Turn::take(false))
    }

    fn launch_in(turn: Turn) -> Result<Browser, String> {
        let bin = binary().ok_or_else(|| {
            format!(
                "no Chromium on the PATH (looked for {}); `scripts/install-test-deps.sh` installs Debian's",
                BINARIES.join(", ")
            )
        })?;
        let profile = tempfile::tempdir().map_err(|e| e.to_string())?;
        // The shell gives Chromium our stdin as its descriptor 3 and our
        // stdout as 4, then points 0 and 1 at /dev/null.
        let mut cmd = Command::new("sh");
        cmd.arg("-c")
            .arg(r#"exec "$0" "$@" 3<&0 4>&1 0</dev/null 1>/dev/null"#)
            .arg(&bin)
            .args([
                "--headless",
                "--no-sandbox",
                "--remote-debugging-pipe",
                "--no-first-run",
                "--no-default-browser-check",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-quic",
                "--disable-extensions",
                "--hide-scrollbars",
                "--mute-audio",
                // The preview's soundtrack starts without a click: without
                // this, headless Chromium refuses `play()` (NotAllowedError)
                // until the page is touched. Muted, its clock still runs.
                "--autoplay-policy=no-user-gesture-required",
                // WebGL on the CPU: SwiftShader is the only renderer here.
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                // No name resolves; 127.0.0.1 (what `showc watch` serves
                // on in the tests) is reached.
                "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
                "--allow-file-access-from-files",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            // Its own process group, so that the renderers and the GPU
            // process go with it when the test ends.
            .process_group(0);
        let mut child = cmd.spawn().map_err(|e| format!("{}: {e}", bin.display()))?;
        let to = child.stdin.take().ok_or("no pipe to Chromium")?;
        let from = child.stdout.take().ok_or("no pipe from Chromium")?;
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(from);
            let mut buf = vec![];
            loop {
                buf.clear();
                match r.read_until(0, &mut buf) {
                    Ok(0) | Err(_) => return,
                    Ok(_) => {}
                }
                if buf.last() == Some(&0) {
                    buf.pop();
                }
                let Ok(v) = serde_json::from_slice::<Value>(&buf) else { continue };
                if tx.send(v).is_err() {
                    return;
                }
            }
        });
        Ok(Browser { child, to, from: rx, next: 1, events: vec![], profile, _turn: turn })
    }

    /// A browser, or `None` after printing why the test is skipped. With
    /// `SHOWC_REQUIRE_BROWSER` set, a missing browser panics instead.
    pub fn or_skip(test: &str) -> Option<Browser> {
        Browser::skip_or(test, Browser::launch())
    }

    /// As [`Browser::or_skip`], for a test that times the page against the
    /// wall clock: it waits until no other browser of its binary is open,
    /// and none opens until it is done.
    pub fn alone_or_skip(test: &str) -> Option<Browser> {
        Browser::skip_or(test, Browser::launch_in(Turn::take(true)))
    }

    fn skip_or(test: &str, launched: Result<Browser, String>) -> Option<Browser> {
        match launched {
            Ok(b) => Some(b),
            Err(why) => {
                assert!(std::env::var_os("SHOWC_REQUIRE_BROWSER").is_none(), "{test}: {why}");
                eprintln!("skipped {test}: {why}");
                None
            }
        }
    }

    /// Sends `method` (to `session`, or the browser) and waits for its answer.
    pub fn call(&mut self, session: Option<&str>, method: &str, params: Value) -> Result<Value, String> {
        let id = self.next;
        self.next += 1;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = session {
            msg["sessionId"] = json!(s);
        }
        let mut bytes = serde_json::to_vec(&msg).map_err(|e| e.to_string())?;
        bytes.push(0);
        self.to.write_all(&bytes).map_err(|e| format!("{method}: {e}"))?;
        let until = Instant::now() + DEADLINE;
        loop {
            let v = self.recv(until, method)?;
            if v.get("id").and_then(Value::as_u64) == Some(id) {
                if let Some(e) = v.get("error") {
                    return Err(format!("{method}: {e}"));
                }
                return Ok(v.get("result").cloned().unwrap_or(Value::Null));
            }
            self.events.push(v);
        }
    }

    fn recv(&mut self, until: Instant, what: &str) -> Result<Value, String> {
        let left = until.saturating_duration_since(Instant::now());
        match self.from.recv_timeout(left) {
            Ok(v) => Ok(v),
            Err(RecvTimeoutError::Timeout) => Err(format!("{what}: no answer in {} s", DEADLINE.as_secs())),
            Err(RecvTimeoutError::Disconnected) => Err(format!("{what}: Chromium exited")),
        }
    }

    /// Takes the events that have arrived, waiting `settle` for more.
    pub fn drain(&mut self, settle: Duration) -> Vec<Value> {
        let until = Instant::now() + settle;
        while let Ok(v) = self.from.recv_timeout(until.saturating_duration_since(Instant::now())) {
            self.events.push(v);
        }
        std::mem::take(&mut self.events)
    }

    /// Opens `url` in a new tab of `width`×`height` CSS pixels and waits for
    /// its load event. Console, log and network events are enabled first,
    /// so none is missed.
    pub fn open(&mut self, url: &str, width: u32, height: u32) -> Result<Page, String> {
        let t = self.call(None, "Target.createTarget", json!({ "url": "about:blank" }))?;
        let target = t["targetId"].as_str().ok_or("no targetId")?.to_string();
        let a = self.call(None, "Target.attachToTarget", json!({ "targetId": target, "flatten": true }))?;
        let session = a["sessionId"].as_str().ok_or("no sessionId")?.to_string();
        let s = Some(session.as_str());
        for domain in ["Runtime.enable", "Log.enable", "Network.enable", "Page.enable"] {
            self.call(s, domain, json!({}))?;
        }
        self.call(
            s,
            "Emulation.setDeviceMetricsOverride",
            json!({ "width": width, "height": height, "deviceScaleFactor": 1, "mobile": false }),
        )?;
        self.call(s, "Page.navigate", json!({ "url": url }))?;
        let until = Instant::now() + DEADLINE;
        let mut seen = vec![];
        loop {
            let v = self.recv(until, "Page.loadEventFired")?;
            let done = v["method"] == "Page.loadEventFired" && v["sessionId"] == session;
            seen.push(v);
            if done {
                break;
            }
        }
        self.events.extend(seen);
        Ok(Page { session, url: url.to_string() })
    }

    /// Closes the tab.
    pub fn close(&mut self, page: &Page) -> Result<(), String> {
        self.call(Some(&page.session), "Page.close", json!({})).map(|_| ())
    }

    /// Evaluates `expr` in the page, awaiting a promise, and returns its
    /// value; an exception is an `Err` with its text.
    pub fn eval(&mut self, page: &Page, expr: &str) -> Result<Value, String> {
        let r = self.call(
            Some(&page.session),
            "Runtime.evaluate",
            json!({ "expression": expr, "awaitPromise": true, "returnByValue": true }),
        )?;
        if let Some(e) = r.get("exceptionDetails") {
            let text = e["exception"]["description"].as_str().or(e["text"].as_str()).unwrap_or("exception");
            return Err(format!("{expr}: {text}"));
        }
        Ok(r["result"]["value"].clone())
    }

    /// The page as it is drawn now, decoded: (width, height, RGBA bytes).
    pub fn screenshot(&mut self, page: &Page) -> Result<Image, String> {
        let r = self.call(Some(&page.session), "Page.captureScreenshot", json!({ "format": "png" }))?;
        let b64 = r["data"].as_str().ok_or("no screenshot data")?;
        let png = base64::engine::general_purpose::STANDARD.decode(b64).map_err(|e| e.to_string())?;
        Image::decode(&png)
    }

    /// What the page said and asked for so far: console messages and
    /// exceptions, and every request to anything but the page itself or a
    /// `data:` URL. Empty for a well-behaved page.
    pub fn faults(&mut self, page: &Page) -> Vec<String> {
        let events = self.drain(Duration::from_millis(200));
        let mut out = vec![];
        for e in &events {
            if e["sessionId"] != page.session.as_str() {
                self.events.push(e.clone());
                continue;
            }
            let p = &e["params"];
            match e["method"].as_str().unwrap_or("") {
                "Runtime.consoleAPICalled" => {
                    let args: Vec<String> =
                        p["args"].as_array().into_iter().flatten().map(|a| a["value"].to_string()).collect();
                    out.push(format!("console.{}: {}", p["type"].as_str().unwrap_or("?"), args.join(" ")));
                }
                "Runtime.exceptionThrown" => out.push(format!("exception: {}", p["exceptionDetails"])),
                "Log.entryAdded" => out.push(format!("log: {}", p["entry"]["text"])),
                "Network.requestWillBeSent" => {
                    let url = p["request"]["url"].as_str().unwrap_or("");
                    let own = page.url.split('#').next().unwrap_or(&page.url);
                    if url != own && !url.starts_with("data:") && !url.starts_with("about:") {
                        out.push(format!("request: {url}"));
                    }
                }
                _ => {}
            }
        }
        out
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        // Asked to close (not waited for: a hung browser must not hold the
        // test), given five seconds, then its whole process group killed.
        let id = self.next;
        if let Ok(mut bytes) = serde_json::to_vec(&json!({ "id": id, "method": "Browser.close", "params": {} })) {
            bytes.push(0);
            let _ = self.to.write_all(&bytes);
        }
        let until = Instant::now() + Duration::from_secs(5);
        while Instant::now() < until {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let group = format!("-{}", self.child.id());
        let _ = Command::new("kill").args(["-KILL", "--", &group]).stderr(Stdio::null()).status();
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A decoded screenshot.
pub struct Image {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// RGBA, row after row.
    pub rgba: Vec<u8>,
}

impl Image {
    fn decode(png: &[u8]) -> Result<Image, String> {
        let mut d = png::Decoder::new(std::io::Cursor::new(png));
        d.set_transformations(png::Transformations::normalize_to_color8() | png::Transformations::ALPHA);
        let mut r = d.read_info().map_err(|e| e.to_string())?;
        let mut buf = vec![0; r.output_buffer_size().ok_or("png too large")?];
        let info = r.next_frame(&mut buf).map_err(|e| e.to_string())?;
        buf.truncate(info.buffer_size());
        if info.color_type != png::ColorType::Rgba {
            return Err(format!("screenshot is {:?}, not RGBA", info.color_type));
        }
        Ok(Image { width: info.width, height: info.height, rgba: buf })
    }

    /// The pixel at (x, y), RGBA; `None` outside.
    pub fn at(&self, x: i64, y: i64) -> Option<[u8; 4]> {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return None;
        }
        let i = usize::try_from((y * i64::from(self.width) + x) * 4).ok()?;
        Some([self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]])
    }

    /// The brightest channel in the square of radius `r` around (x, y).
    pub fn brightest_near(&self, x: f64, y: f64, r: i64) -> u8 {
        #[allow(clippy::cast_possible_truncation)]
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        let mut best = 0;
        for dy in -r..=r {
            for dx in -r..=r {
                if let Some(p) = self.at(cx + dx, cy + dy) {
                    best = best.max(p[0]).max(p[1]).max(p[2]);
                }
            }
        }
        best
    }

    /// Saves the image as a PNG (for a failing test's evidence).
    pub fn save(&self, path: &Path) -> Result<(), String> {
        let f = std::fs::File::create(path).map_err(|e| e.to_string())?;
        let mut e = png::Encoder::new(std::io::BufWriter::new(f), self.width, self.height);
        e.set_color(png::ColorType::Rgba);
        e.set_depth(png::BitDepth::Eight);
        let mut w = e.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(&self.rgba).map_err(|e| e.to_string())
    }
}

/// The `file://` URL of a path.
pub fn file_url(path: &Path) -> String {
    let abs = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    format!("file://{}", abs.display())
}
