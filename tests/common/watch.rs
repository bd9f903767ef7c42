//! Running `showc watch` in a test: started with `--port 0` in a folder,
//! its URL read from stdout, asked over plain TCP (so that a path is sent
//! as written, `..` and all), its status polled until a condition holds or
//! a generous deadline passes, and ended with a signal. Each has a pass
//! cache folder of its own (a temporary one, unless the test gives
//! `SHOWC_CACHE_DIR`), never the user's.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How long a condition may take: builds of a small show take a fraction
/// of a second, but the machine may be loaded.
pub const DEADLINE: Duration = Duration::from_secs(90);

/// A running `showc watch`.
pub struct Watch {
    child: Child,
    /// The URL it serves (`http://127.0.0.1:PORT/`).
    pub url: String,
    /// Its address.
    pub addr: SocketAddr,
    stderr: Arc<Mutex<String>>,
    stdout: Arc<Mutex<String>>,
    /// Its pass cache folder, unless the test gave one.
    cache: Option<tempfile::TempDir>,
}

/// An answer: status, content type, body.
pub struct Answer {
    /// The status code.
    pub status: u16,
    /// The `Content-Type` header.
    pub content_type: String,
    /// The body.
    pub body: Vec<u8>,
}

impl Answer {
    /// The body as text.
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

impl Watch {
    /// `showc watch ARGS --port 0` in `cwd`, with `env` (and a cache folder
    /// of its own unless `env` names one); waits for its URL.
    pub fn start(cwd: &Path, args: &[&str], env: &[(&str, &str)]) -> Watch {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_showc"));
        cmd.arg("watch").args(args).args(["--port", "0"]).current_dir(cwd);
        let cache = (!env.iter().any(|(k, _)| *k == "SHOWC_CACHE_DIR")).then(|| tempfile::tempdir().unwrap());
        if let Some(c) = &cache {
            cmd.env("SHOWC_CACHE_DIR", c.path());
        }
        cmd.envs(env.iter().copied()).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
        let mut child = cmd.spawn().unwrap();
        let stderr = Arc::new(Mutex::new(String::new()));
        let stdout = Arc::new(Mutex::new(String::new()));
        let (err, out) = (stderr.clone(), stdout.clone());
        let mut e = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = e.read(&mut buf) {
                if n == 0 {
                    break;
                }
                err.lock().unwrap().push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        });
        let o = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(o).lines() {
                let Ok(line) = line else { break };
                let mut s = out.lock().unwrap();
                s.push_str(&line);
                s.push('\n');
            }
        });
        let until = Instant::now() + DEADLINE;
        let url = loop {
            if let Some(u) = stdout.lock().unwrap().split_whitespace().find(|w| w.starts_with("http://")) {
                break u.to_string();
            }
            if let Ok(Some(status)) = child.try_wait() {
                panic!("showc watch ended ({status}) before serving: {}", stderr.lock().unwrap());
            }
            assert!(Instant::now() < until, "no URL on stdout: {}", stderr.lock().unwrap());
            std::thread::sleep(Duration::from_millis(20));
        };
        let addr = url.trim_start_matches("http://").trim_end_matches('/').parse().unwrap();
        Watch { child, url, addr, stderr, stdout, cache }
    }

    /// Its own pass cache folder (none when the test gave one).
    pub fn cache_dir(&self) -> Option<&Path> {
        self.cache.as_ref().map(tempfile::TempDir::path)
    }

    /// What it printed on stderr so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// What it printed on stdout so far.
    pub fn stdout(&self) -> String {
        self.stdout.lock().unwrap().clone()
    }

    /// Sends `request` (a whole request head) and reads the answer.
    pub fn raw(&self, request: &str) -> Answer {
        let mut s = TcpStream::connect(self.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        s.write_all(request.as_bytes()).unwrap();
        let mut bytes = vec![];
        s.read_to_end(&mut bytes).unwrap();
        let split = bytes.windows(4).position(|w| w == b"\r\n\r\n").expect("no head") + 4;
        let head = String::from_utf8_lossy(&bytes[..split]).into_owned();
        let status = head.split(' ').nth(1).unwrap().parse().unwrap();
        let content_type =
            head.lines().find_map(|l| l.strip_prefix("Content-Type: ")).unwrap_or_default().trim().to_string();
        Answer { status, content_type, body: bytes[split..].to_vec() }
    }

    /// GET `path`, sent as written.
    pub fn get(&self, path: &str) -> Answer {
        self.raw(&format!("GET {path} HTTP/1.1\r\nHost: {}\r\n\r\n", self.addr))
    }

    /// The status JSON.
    pub fn status(&self) -> serde_json::Value {
        let a = self.get("/__showc/status");
        assert_eq!(a.status, 200);
        serde_json::from_slice(&a.body).unwrap()
    }

    /// Polls the status until `f` holds; panics after [`DEADLINE`] saying
    /// `what`.
    pub fn wait(&mut self, what: &str, f: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
        let until = Instant::now() + DEADLINE;
        loop {
            let s = self.status();
            if f(&s) {
                return s;
            }
            if let Ok(Some(status)) = self.child.try_wait() {
                panic!("showc watch ended ({status}) waiting for {what}: {}", self.stderr());
            }
            assert!(Instant::now() < until, "{what}: not within {DEADLINE:?}; status {s}; stderr {}", self.stderr());
            std::thread::sleep(Duration::from_millis(30));
        }
    }

    /// Waits until build `n` is published.
    pub fn build(&mut self, n: u64) -> serde_json::Value {
        self.wait(&format!("build {n}"), |s| s["build"].as_u64() >= Some(n) && s["building"] == false)
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends `signal` (`-INT`, `-TERM`) and waits for the exit: its code.
    pub fn signal(&mut self, signal: &str) -> Option<i32> {
        let _ = Command::new("kill").args([signal, &self.child.id().to_string()]).status().unwrap();
        let until = Instant::now() + DEADLINE;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                // Let the reader threads take the last lines.
                std::thread::sleep(Duration::from_millis(100));
                return status.code();
            }
            assert!(Instant::now() < until, "showc watch did not end on {signal}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}
