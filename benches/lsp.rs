//! The language server's diagnostics as you type: a 300-line show (a
//! shape library written in the language, a mesh, a soundtrack, sixty
//! keyframes), opened in `showc lsp` in this process (lsp-server's memory
//! connection: the server's own loop, without the pipes), then a keystroke
//! at a time: each `didChange` timed until its `publishDiagnostics`
//! arrives. The mesh and the soundtrack are unchanged, so they are read
//! once (the file cache).
//!
//! `cargo bench --bench lsp` prints the median, 95th percentile and
//! largest of 300 keystrokes, of an edit inside a keyframe's number and of
//! a typing error and its fix; `-- --lines N` makes a show of about N
//! lines instead. The target: 50 ms for the 300-line show.

use std::path::Path;
use std::time::{Duration, Instant};

use lsp_server::{Connection, Message, Notification, Request, RequestId};
use serde_json::{Value, json};

/// A show of about `lines` lines in `dir` (with its mesh and soundtrack
/// copied in); its text.
fn long_show(dir: &Path, lines: usize) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(root.join("shows/assets/gem.obj"), dir.join("gem.obj")).ok();
    std::fs::write(dir.join("track.wav"), wav_tone(((lines / 5) * 10 + 30) as u32)).ok();
    let mut s = String::from(
        "// A long evening: sixty keyframes over a shape library of its own.\n\
         import std::vehicles::show_drone\n\
         import std::shapes::{sphere, capsule, cone, torus, mesh}\n\
         import std::colors::{red, white, blue}\n\n\
         // A creature in the language: a body, four legs, a head.\n\
         shape walker(length: length = 12 m, lift: length = 0 m) {\n\
         \x20   let l = length\n\
         \x20   let belly = 0.42 * l + lift\n\
         \x20   union(\n\
         \x20       capsule(from: (-0.3 * l, 0 m, belly), to: (0.25 * l, 0 m, belly), radius: 0.17 * l),\n\
         \x20       capsule(from: (0.22 * l, 0.09 * l, lift), to: (0.22 * l, 0.09 * l, belly), radius: 0.06 * l),\n\
         \x20       capsule(from: (0.22 * l, -0.09 * l, lift), to: (0.22 * l, -0.09 * l, belly), radius: 0.06 * l),\n\
         \x20       capsule(from: (-0.26 * l, 0.09 * l, lift), to: (-0.26 * l, 0.09 * l, belly), radius: 0.06 * l),\n\
         \x20       capsule(from: (-0.26 * l, -0.09 * l, lift), to: (-0.26 * l, -0.09 * l, belly), radius: 0.06 * l),\n\
         \x20       sphere(radius: 0.13 * l) at (0.45 * l, 0 m, 0.4 * l + lift),\n\
         \x20   )\n\
         }\n\n\
         let centre = (0 m, 0 m, 40 m)\n\
         let size = 18 m\n\n\
         show \"A long evening\" {\n\
         \x20   fleet 200 × show_drone\n\
         \x20   frames 2 Hz\n\
         \x20   music \"track.wav\"\n\
         \x20   viewpoint front at (0 m, -150 m, 2 m) weight 0.5\n\n",
    );
    let mut k = 0;
    while s.lines().count() + 6 < lines {
        let t = k * 10;
        let body = match k % 4 {
            0 => "sphere(radius: size) color red at centre".to_string(),
            1 => format!("walker(length: 30 m, lift: {} m) color white at centre", k % 5),
            2 => format!("mesh(\"gem.obj\", size: 30 m) color blue rotate (0°, 0°, {}°) at centre", (k * 15) % 360),
            _ => format!("torus(major: size, minor: 4 m) rotate (90°, 0°, {}°) at centre", (k * 10) % 360),
        };
        s.push_str(&format!("    // Keyframe {k}.\n    at {t} s \"k{k}\" hold 2 s {{\n        {body}\n    }}\n\n"));
        k += 1;
    }
    s.push_str("    land\n}\n");
    std::fs::write(dir.join("long.show"), &s).ok();
    s
}

/// A 16-bit mono WAV of a 440 Hz tone, `seconds` long at 8 kHz: a
/// soundtrack as long as the show (decoded once, then kept).
fn wav_tone(seconds: u32) -> Vec<u8> {
    let rate = 8000u32;
    let n = rate * seconds;
    let mut out = Vec::with_capacity(44 + 2 * n as usize);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + 2 * n).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&rate.to_le_bytes());
    out.extend_from_slice(&(rate * 2).to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&16u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&(2 * n).to_le_bytes());
    for i in 0..n {
        let v = (f64::from(i) * 440.0 * std::f64::consts::TAU / f64::from(rate)).sin() * 8000.0;
        out.extend_from_slice(&(v as i16).to_le_bytes());
    }
    out
}

struct Client {
    conn: Connection,
    next: i32,
}

impl Client {
    fn send_note(&self, method: &str, params: Value) {
        let _ = self.conn.sender.send(Message::Notification(Notification::new(method.into(), params)));
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        self.next += 1;
        let id = RequestId::from(self.next);
        let _ = self.conn.sender.send(Message::Request(Request::new(id.clone(), method.into(), params)));
        loop {
            match self.conn.receiver.recv_timeout(Duration::from_secs(60)) {
                Ok(Message::Response(r)) if r.id == id => return r.response_result.unwrap_or(Value::Null),
                Ok(_) => {}
                Err(_) => return Value::Null,
            }
        }
    }

    /// Waits for the diagnostics of `version`; how many there were.
    fn diagnostics(&self, version: i32) -> usize {
        self.diagnostics_list(version).len()
    }

    /// Waits for the diagnostics of `version`.
    fn diagnostics_list(&self, version: i32) -> Vec<Value> {
        loop {
            match self.conn.receiver.recv_timeout(Duration::from_secs(60)) {
                Ok(Message::Notification(n))
                    if n.method == "textDocument/publishDiagnostics" && n.params["version"] == version =>
                {
                    return n.params["diagnostics"].as_array().cloned().unwrap_or_default();
                }
                Ok(_) => {}
                Err(_) => panic!("no diagnostics of version {version} within a minute"),
            }
        }
    }

    fn change(&self, uri: &str, version: i32, line: u32, from: u32, to: u32, text: &str) {
        self.send_note(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": uri, "version": version },
                "contentChanges": [{ "range": {
                    "start": { "line": line, "character": from }, "end": { "line": line, "character": to } },
                    "text": text }]
            }),
        );
    }
}

fn summary(name: &str, mut ms: Vec<f64>) {
    ms.sort_by(f64::total_cmp);
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    println!(
        "{name:<44} median {:>6.2} ms   p95 {:>6.2} ms   max {:>6.2} ms   ({} edits)",
        at(0.5),
        at(0.95),
        at(1.0),
        ms.len()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lines = args
        .iter()
        .position(|a| a == "--lines")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let dir = std::env::temp_dir().join(format!("showc-bench-lsp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).ok();
    let text = long_show(&dir, lines);
    // A file modified in the last two seconds is read again at every
    // compilation (two saves within one tick of the file system's clock
    // look the same): the assets are old, as a designer's are.
    std::thread::sleep(Duration::from_millis(2100));
    let uri = format!("file://{}", dir.join("long.show").display());
    let (server, client) = Connection::memory();
    let thread = std::thread::spawn(move || showc::lsp::serve(&server));
    let mut c = Client { conn: client, next: 0 };
    let _ = c.request("initialize", json!({ "capabilities": {} }));
    c.send_note("initialized", json!({}));
    let t = Instant::now();
    c.send_note(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": uri, "languageId": "show", "version": 1, "text": text } }),
    );
    let first = c.diagnostics_list(1);
    let n = first.len();
    println!(
        "showc lsp, a {}-line show ({} bytes): opened in {:.1} ms (the mesh and the soundtrack read), {} diagnostics",
        text.lines().count(),
        text.len(),
        t.elapsed().as_secs_f64() * 1e3,
        n
    );
    // Clean but for one warning: a WAV soundtrack is left out of a .skyc.
    let errors = first.iter().filter(|d| d["severity"] == 1).count();
    assert_eq!(
        errors,
        0,
        "the benchmark's show compiles: {:?}",
        first.iter().take(3).map(|d| &d["message"]).collect::<Vec<_>>()
    );
    // The comment line of the first keyframe: a keystroke at a time.
    let comment = text.lines().position(|l| l.trim_start().starts_with("// Keyframe 0")).unwrap_or(0) as u32;
    let mut version = 1;
    let mut typing = vec![];
    for i in 0..300u32 {
        version += 1;
        let t = Instant::now();
        c.change(&uri, version, comment, 17 + i, 17 + i, "x");
        let n = c.diagnostics(version);
        typing.push(t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(n, first.len());
    }
    summary("a keystroke in a comment", typing);
    // A keyframe's hold typed over: `hold 2 s` → `hold 3 s` and back.
    let head = text.lines().position(|l| l.contains("\"k30\" hold 2 s")).unwrap_or(0) as u32;
    let col = text.lines().nth(head as usize).and_then(|l| l.find("hold 2")).unwrap_or(0) as u32 + 5;
    let mut numbers = vec![];
    for i in 0..100 {
        version += 1;
        let t = Instant::now();
        c.change(&uri, version, head, col, col + 1, if i % 2 == 0 { "3" } else { "2" });
        let _ = c.diagnostics(version);
        numbers.push(t.elapsed().as_secs_f64() * 1e3);
    }
    summary("a keyframe's hold typed over", numbers);
    // A unit mistyped and fixed (an error, then none).
    let mut errors = vec![];
    for i in 0..100 {
        version += 1;
        let t = Instant::now();
        c.change(&uri, version, head, col + 2, col + 3, if i % 2 == 0 { "q" } else { "s" });
        let n = c.diagnostics(version);
        errors.push(t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(n > first.len(), i % 2 == 0);
    }
    summary("a unit mistyped and fixed", errors);
    let _ = c.request("shutdown", Value::Null);
    c.send_note("exit", Value::Null);
    let _ = thread.join();
    std::fs::remove_dir_all(&dir).ok();
}
