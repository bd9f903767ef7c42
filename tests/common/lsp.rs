//! A Language Server Protocol client for the tests: starts `showc lsp`,
//! speaks JSON-RPC over its stdio (Content-Length framing), keeps the
//! notifications it receives, and answers the server's own requests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

/// A running server and what it sent.
pub struct Client {
    child: Child,
    stdin: ChildStdin,
    rx: Receiver<Value>,
    next: i64,
    /// Notifications received and not yet taken, in order.
    pub notes: Vec<Value>,
    /// Every notification received, taken or not.
    pub seen: Vec<Value>,
    /// The server's requests received (method, params), answered with null.
    pub server_requests: Vec<(String, Value)>,
}

/// How long any answer may take before the test fails.
pub const WAIT: Duration = Duration::from_secs(60);

impl Client {
    /// Starts `showc lsp` in `cwd` and initializes it, offering `encodings`
    /// (for example `["utf-8", "utf-16"]`); returns the client and the
    /// server's `initialize` result.
    pub fn start(cwd: &Path, encodings: &[&str]) -> (Client, Value) {
        Self::start_with(cwd, encodings, &[])
    }

    /// [`Client::start`] with environment variables set for the server.
    pub fn start_with(cwd: &Path, encodings: &[&str], env: &[(&str, &str)]) -> (Client, Value) {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_showc"));
        cmd.arg("lsp").current_dir(cwd).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::inherit());
        cmd.env("SHOWC_CACHE", "off");
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().unwrap();
        let stdin = child.stdin.take().unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            while let Some(v) = read_message(&mut r) {
                if tx.send(v).is_err() {
                    break;
                }
            }
        });
        let mut c = Client { child, stdin, rx, next: 0, notes: vec![], seen: vec![], server_requests: vec![] };
        let init = c.request(
            "initialize",
            json!({
                "processId": null,
                "rootUri": null,
                "capabilities": {
                    "general": { "positionEncodings": encodings },
                    "window": { "workDoneProgress": true },
                    "textDocument": { "publishDiagnostics": { "relatedInformation": true } }
                }
            }),
        );
        c.notify("initialized", json!({}));
        (c, init)
    }

    /// Sends a notification.
    pub fn notify(&mut self, method: &str, params: Value) {
        self.send(&json!({ "jsonrpc": "2.0", "method": method, "params": params }));
    }

    /// Sends a request and waits for its response; returns the whole
    /// response (`result` or `error`).
    pub fn request_raw(&mut self, method: &str, params: Value) -> Value {
        self.next += 1;
        let id = self.next;
        self.send(&json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        let deadline = Instant::now() + WAIT;
        loop {
            let v = self.recv_until(deadline).unwrap_or_else(|| panic!("no answer to {method} within {WAIT:?}"));
            if v.get("id") == Some(&json!(id)) && v.get("method").is_none() {
                return v;
            }
        }
    }

    /// Sends a request and gives its `result` (failing on an error).
    pub fn request(&mut self, method: &str, params: Value) -> Value {
        let r = self.request_raw(method, params);
        assert!(r.get("error").is_none(), "{method} failed: {r}");
        r["result"].clone()
    }

    /// Waits for a message; keeps notifications, answers server requests.
    /// `None` at the deadline.
    fn recv_until(&mut self, deadline: Instant) -> Option<Value> {
        let left = deadline.saturating_duration_since(Instant::now());
        match self.rx.recv_timeout(left) {
            Ok(v) => {
                if let Some(method) = v.get("method").and_then(Value::as_str) {
                    if let Some(id) = v.get("id") {
                        self.server_requests.push((method.to_string(), v["params"].clone()));
                        let id = id.clone();
                        self.send(&json!({ "jsonrpc": "2.0", "id": id, "result": null }));
                    } else {
                        self.notes.push(v.clone());
                        self.seen.push(v.clone());
                    }
                }
                Some(v)
            }
            Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => None,
        }
    }

    /// Waits until a notification satisfies `want` (looking at those kept
    /// first), takes it and everything before it, and returns it.
    pub fn wait_note(&mut self, within: Duration, want: impl Fn(&Value) -> bool) -> Option<Value> {
        let deadline = Instant::now() + within;
        loop {
            if let Some(i) = self.notes.iter().position(&want) {
                let v = self.notes[i].clone();
                self.notes.drain(..=i);
                return Some(v);
            }
            self.recv_until(deadline)?;
        }
    }

    /// The next `publishDiagnostics` of `uri` (of document version `version`
    /// when given).
    pub fn diagnostics(&mut self, uri: &str, version: Option<i64>) -> Vec<Value> {
        let v = self
            .wait_note(WAIT, |n| {
                n["method"] == "textDocument/publishDiagnostics"
                    && n["params"]["uri"] == uri
                    && version.is_none_or(|want| n["params"]["version"] == want)
            })
            .unwrap_or_else(|| panic!("no diagnostics for {uri} (version {version:?})"));
        v["params"]["diagnostics"].as_array().cloned().unwrap_or_default()
    }

    /// Opens a document.
    pub fn open(&mut self, uri: &str, text: &str) {
        self.notify(
            "textDocument/didOpen",
            json!({ "textDocument": { "uri": uri, "languageId": "show", "version": 1, "text": text } }),
        );
    }

    /// Replaces `range` (`[[line, char], [line, char]]`) with `text` at
    /// `version`.
    pub fn change(&mut self, uri: &str, version: i64, range: [[u32; 2]; 2], text: &str) {
        self.notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": uri, "version": version },
                "contentChanges": [{
                    "range": { "start": { "line": range[0][0], "character": range[0][1] },
                               "end": { "line": range[1][0], "character": range[1][1] } },
                    "text": text
                }]
            }),
        );
    }

    /// A text document position's parameters.
    pub fn at(uri: &str, line: u32, character: u32) -> Value {
        json!({ "textDocument": { "uri": uri }, "position": { "line": line, "character": character } })
    }

    /// Says `shutdown` and `exit`; returns the server's exit code.
    pub fn shutdown(mut self) -> Option<i32> {
        let _ = self.request("shutdown", Value::Null);
        self.notify("exit", Value::Null);
        let deadline = Instant::now() + WAIT;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status.code();
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The server's resident memory, kB (Linux).
    pub fn rss_kb(&self) -> Option<u64> {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).ok()?;
        let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
        line.split_whitespace().nth(1)?.parse().ok()
    }

    /// Whether the server process is still running.
    pub fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    fn send(&mut self, v: &Value) {
        let body = serde_json::to_vec(v).unwrap();
        write!(self.stdin, "Content-Length: {}\r\n\r\n", body.len()).unwrap();
        self.stdin.write_all(&body).unwrap();
        self.stdin.flush().unwrap();
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn read_message(r: &mut impl BufRead) -> Option<Value> {
    let mut len = None;
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).ok()? == 0 {
            return None;
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some(v) = line.strip_prefix("Content-Length:") {
            len = v.trim().parse::<usize>().ok();
        }
    }
    let mut body = vec![0; len?];
    r.read_exact(&mut body).ok()?;
    serde_json::from_slice(&body).ok()
}

/// The `file:` address of a path (ASCII paths only: the tests' temporary
/// folders).
pub fn file_uri(path: &Path) -> String {
    format!("file://{}", path.display()).replace(' ', "%20")
}

/// A temporary folder holding `text` as `test.show`, and the file's
/// address.
pub fn setup(text: &str) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("test.show");
    std::fs::write(&path, text).unwrap();
    let uri = file_uri(&path);
    (dir, uri)
}
