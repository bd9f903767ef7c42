//! `showc watch`: builds a show, rebuilds it when a file it reads changes,
//! and serves the output folder's preview with live reload.
//!
//! The parts: [`files`] says which watched file changed (polled);
//! [`http`] is the small GET-only server; this module holds what they
//! share ([`State`]: the latest build's status and diagnostics), what the
//! server answers ([`handler`]: the folder's files, the preview with the
//! reload client put in, the status as JSON and as server-sent events),
//! and the loop ([`run`]) that debounces changes, runs one build at a time
//! through the caller's build function (the command line's, so that a
//! watched build is `showc build`'s) and publishes its result, unless a
//! newer change came while it ran: the newer build wins, and the older's
//! result is never shown.
//!
//! The preview file on disk is `showc build`'s, self-contained, and asks
//! for nothing; only the page as served here carries the client
//! (`client.js`), which listens at `/__showc/events`, lists the latest
//! build's diagnostics over the page, and reloads it when a new preview is
//! in the folder, carrying its time, camera and paused state in the URL
//! fragment (`showcPreview.fragment()`).

pub mod files;
pub mod http;

use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use miette::Diagnostic;
use serde::Serialize;
use thiserror::Error;

use crate::diag::JsonDiag;
use crate::progress::Progress;
use http::{Handler, Reply, Request};

/// The port served when `--port` is not given.
pub const DEFAULT_PORT: u16 = 8417;

/// How often the watched files are looked at.
pub const POLL: Duration = Duration::from_millis(100);

/// How long the files must stay unchanged before a rebuild starts: a burst
/// of saves (an editor writing a backup, then the file) is one rebuild.
pub const DEBOUNCE: Duration = Duration::from_millis(150);

/// Where the status is served, as JSON.
pub const STATUS_PATH: &str = "/__showc/status";

/// Where the status is served as server-sent events: one at once, then one
/// at each change.
pub const EVENTS_PATH: &str = "/__showc/events";

/// The exit code of a build whose input was not understood (`showc
/// build`'s 2).
const INPUT_ERRORS: u8 = 2;

/// The page's reload client.
const CLIENT: &str = include_str!("client.js");

/// Why `showc watch` cannot serve.
#[derive(Debug, Error, Diagnostic)]
pub enum WatchError {
    /// `--bind` is not an IP address.
    #[error("--bind `{addr}` is not an IP address")]
    #[diagnostic(
        code(showc::watch::bind),
        help(
            "give an address of this machine, e.g. --bind 127.0.0.1 (the default: this machine only) or --bind 0.0.0.0 (every interface)"
        )
    )]
    BadAddress {
        /// What was given.
        addr: String,
    },
    /// The address cannot be listened on (not this machine's, a port it
    /// may not open).
    #[error("cannot serve on {addr}: {reason}")]
    #[diagnostic(
        code(showc::watch::bind),
        help(
            "give an address of this machine with --bind (127.0.0.1 by default) and a port above 1023 with --port (--port 0 picks a free one)"
        )
    )]
    Listen {
        /// The address and port.
        addr: String,
        /// Why.
        reason: String,
    },
    /// The port is taken.
    #[error("port {port} on {ip} is in use")]
    #[diagnostic(
        code(showc::watch::port_in_use),
        help(
            "another program (or another showc watch) serves there: choose another port with --port N, or --port 0 for a free one"
        )
    )]
    PortInUse {
        /// The address.
        ip: String,
        /// The port.
        port: u16,
    },
    /// Served on an address other machines may reach.
    #[error("serving on {addr}: the show's files (preview, report, show.skyc) can be read from the network")]
    #[diagnostic(
        code(showc::watch::exposed),
        severity(Warning),
        help("serve on 127.0.0.1 (the default, without --bind) to keep them to this machine")
    )]
    Exposed {
        /// The address and port.
        addr: String,
    },
}

/// The address `--bind` names (`None`: 127.0.0.1); `localhost` is
/// 127.0.0.1.
///
/// # Errors
/// Not an IP address ([`WatchError::BadAddress`]).
pub fn bind_address(given: Option<&str>) -> Result<IpAddr, WatchError> {
    match given.map(str::trim) {
        None | Some("localhost") => Ok(IpAddr::V4(Ipv4Addr::LOCALHOST)),
        Some(s) => {
            let bare = s.strip_prefix('[').and_then(|r| r.strip_suffix(']')).unwrap_or(s);
            bare.parse().map_err(|_| WatchError::BadAddress { addr: s.to_string() })
        }
    }
}

/// Listens on `ip`:`port` (0: a free port).
///
/// # Errors
/// The port is in use ([`WatchError::PortInUse`]) or the address cannot be
/// listened on ([`WatchError::Listen`]).
pub fn listen(ip: IpAddr, port: u16) -> Result<TcpListener, WatchError> {
    TcpListener::bind(SocketAddr::new(ip, port)).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AddrInUse {
            WatchError::PortInUse { ip: ip.to_string(), port }
        } else {
            WatchError::Listen { addr: SocketAddr::new(ip, port).to_string(), reason: e.to_string() }
        }
    })
}

/// The URL a listener serves on (`http://127.0.0.1:8417/`).
#[must_use]
pub fn url(addr: SocketAddr) -> String {
    format!("http://{addr}/")
}

/// What one build gave, as the loop needs it.
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    /// Its exit code, as `showc build`'s.
    pub exit_code: u8,
    /// Every diagnostic it said, as `--format json` gives them.
    pub diagnostics: Vec<JsonDiag>,
    /// The diagnostics as the terminal shows them (printed when they
    /// change).
    pub rendered: String,
    /// Whether it put a new `preview.html` into the folder.
    pub preview: bool,
    /// The files it read (watched until the next build).
    pub inputs: Vec<PathBuf>,
    /// The passes it read from the pass cache, and those it ran.
    pub reused: Vec<String>,
    /// See `reused`.
    pub ran: Vec<String>,
    /// Whether its files were copied from a build of the same text kept in
    /// the cache (no pass read or run).
    pub copied: bool,
}

/// The latest build, as served at [`STATUS_PATH`].
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct Status {
    /// How many builds have been published (0: none yet).
    pub build: u64,
    /// Whether a build is running.
    pub building: bool,
    /// The build whose `preview.html` is in the folder (0: none).
    pub preview: u64,
    /// The latest build's exit code (none before the first).
    pub exit_code: Option<u8>,
    /// The latest build's diagnostics.
    pub diagnostics: Vec<JsonDiag>,
    /// The passes the latest build read from the pass cache.
    pub reused: Vec<String>,
    /// The passes it ran.
    pub ran: Vec<String>,
    /// Whether its files were copied from a build of the same text kept in
    /// the cache.
    pub copied: bool,
}

/// What the server and the loop share.
pub struct State {
    /// The output folder served.
    dir: PathBuf,
    status: Mutex<Status>,
    /// Rung at each change of `status`.
    bell: Condvar,
    /// The preview of the build running, served before its folder is
    /// written (see [`State::show_early`]): its number and the page.
    early: Mutex<Early>,
}

/// The preview of a build shown before its folder is in place.
#[derive(Default)]
struct Early {
    /// The number the running build is published as.
    next: u64,
    /// Whether the running build showed its preview.
    shown: bool,
    /// The page served, with the build it is of, until a newer preview
    /// is in the folder.
    page: Option<(u64, String)>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl State {
    /// Serving `dir`, before any build.
    #[must_use]
    pub fn new(dir: &Path) -> Arc<State> {
        Arc::new(State {
            dir: dir.to_path_buf(),
            status: Mutex::new(Status::default()),
            bell: Condvar::new(),
            early: Mutex::default(),
        })
    }

    /// Serves `page` (the `preview.html` the running build has made) at
    /// once, as the preview of that build, before the build has written
    /// its other files and moved its folder into place: the page reloads
    /// into it while the rest is written. The folder's own file is served
    /// again once a newer build puts its preview there.
    pub fn show_early(&self, page: String) {
        let n = {
            let mut e = lock(&self.early);
            e.shown = true;
            e.page = Some((e.next, page));
            e.next
        };
        self.update(|s| s.preview = n);
    }

    /// The status now.
    #[must_use]
    pub fn status(&self) -> Status {
        lock(&self.status).clone()
    }

    fn update(&self, f: impl FnOnce(&mut Status)) {
        f(&mut lock(&self.status));
        self.bell.notify_all();
    }
}

/// The status as one JSON object.
fn status_json(s: &Status) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "{}".into())
}

/// The client put into a page: the build whose preview it is, then the
/// script, before `</body>`.
fn with_client(page: &str, preview: u64) -> String {
    let script = format!("<script>\nwindow.showcWatchPreview = {preview};\n{CLIENT}</script>\n");
    match page.rfind("</body>") {
        Some(i) => format!("{}{script}{}", &page[..i], &page[i..]),
        None => format!("{page}{script}"),
    }
}

/// The page served before any preview exists (the first build failed).
fn waiting_page() -> String {
    with_client(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>showc watch</title>\n</head>\n<body style=\"margin:0;background:#0b0e14;color:#cfd6e4;font:14px system-ui,sans-serif\">\n<p id=\"showc-waiting\" style=\"padding:2em\">No preview yet: the show has not built. This page reloads when it does.</p>\n</body>\n</html>\n",
        0,
    )
}

/// What the server answers: `/` (and `/preview.html`) the preview with the
/// client, [`STATUS_PATH`] and [`EVENTS_PATH`] the status, `/favicon.ico`
/// nothing (204), any other plain name a file of the folder
/// ([`http::file_name`]), everything else 404.
#[must_use]
pub fn handler(state: &Arc<State>) -> Handler {
    let state = state.clone();
    Arc::new(move |req: &Request| answer(&state, req))
}

fn answer(state: &Arc<State>, req: &Request) -> Reply {
    let not_found = || Reply::text(404, "not found");
    let Some(path) = req.path.as_deref() else { return not_found() };
    match path {
        "/" | "/preview.html" => {
            let preview = state.status().preview;
            let early = lock(&state.early).page.as_ref().filter(|(n, _)| *n == preview).map(|(_, p)| p.clone());
            let page = early
                .or_else(|| std::fs::read_to_string(state.dir.join("preview.html")).ok())
                .filter(|_| preview > 0)
                .map_or_else(waiting_page, |p| with_client(&p, preview));
            Reply::Body { status: 200, content_type: "text/html; charset=utf-8", body: page.into_bytes() }
        }
        STATUS_PATH => Reply::Body {
            status: 200,
            content_type: "application/json",
            body: status_json(&state.status()).into_bytes(),
        },
        // What a browser asks for by itself: nothing, and no error.
        "/favicon.ico" => Reply::Body { status: 204, content_type: "image/x-icon", body: vec![] },
        EVENTS_PATH => {
            let state = state.clone();
            Reply::Events(Box::new(move |w: &mut dyn Write| events(&state, w)))
        }
        _ => {
            let Some(name) = http::file_name(path) else { return not_found() };
            let p = state.dir.join(name);
            // A regular file, never through a symbolic link.
            if !std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_file()) {
                return not_found();
            }
            match std::fs::read(&p) {
                Ok(body) => Reply::Body { status: 200, content_type: http::content_type(name), body },
                Err(_) => not_found(),
            }
        }
    }
}

/// The event stream: the status at once, then at each change; a comment
/// every 15 s so that a client gone is noticed.
fn events(state: &State, w: &mut dyn Write) {
    let mut last: Option<Status> = None;
    let mut guard = lock(&state.status);
    loop {
        if last.as_ref() != Some(&*guard) {
            let s = guard.clone();
            drop(guard);
            let line = format!("data: {}\n\n", status_json(&s));
            if w.write_all(line.as_bytes()).and_then(|()| w.flush()).is_err() {
                return;
            }
            last = Some(s);
            guard = lock(&state.status);
            continue;
        }
        let (g, timeout) =
            state.bell.wait_timeout(guard, Duration::from_secs(15)).unwrap_or_else(PoisonError::into_inner);
        guard = g;
        if timeout.timed_out() && last.as_ref() == Some(&*guard) {
            drop(guard);
            if w.write_all(b": waiting\n\n").and_then(|()| w.flush()).is_err() {
                return;
            }
            guard = lock(&state.status);
        }
    }
}

/// The loop's knobs (the defaults: [`POLL`], [`DEBOUNCE`]).
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    /// How often files are looked at.
    pub poll: Duration,
    /// How long they must stay unchanged before a rebuild.
    pub debounce: Duration,
}

impl Default for Timing {
    fn default() -> Self {
        Timing { poll: POLL, debounce: DEBOUNCE }
    }
}

/// A published build, for the terminal.
#[derive(Debug)]
pub struct Published<'a> {
    /// Its number, from 1.
    pub build: u64,
    /// What it gave.
    pub outcome: &'a Outcome,
    /// Whether its diagnostics differ from the build before's.
    pub diagnostics_changed: bool,
    /// The build whose preview is served now (0: none).
    pub preview: u64,
    /// How long it took.
    pub seconds: f64,
    /// The files that changed since the build before (none for the first).
    pub changed: &'a [PathBuf],
}

/// Builds at once, then again each time a file the last build read (or
/// `main`) changes, until `stop`: one build at a time, each given a fresh
/// [`Progress`], which is cancelled when a newer change comes while it
/// runs. A cancelled build's result is not published (its build function
/// should not commit once it sees the cancellation); the newer one runs
/// next. Each published build goes to `report`, then to `state`.
pub fn run(
    state: &Arc<State>,
    main: &Path,
    timing: Timing,
    stop: &AtomicBool,
    mut build: impl FnMut(&Arc<Progress>) -> Outcome,
    mut report: impl FnMut(&Published<'_>),
) {
    // When the files last changed, and which (the watcher's to set).
    let pending: Mutex<(Option<Instant>, Vec<PathBuf>)> = Mutex::new((Some(Instant::now()), vec![]));
    let wake = Condvar::new();
    // The files watched: the show, seen before the first build reads it;
    // after each build, what it read (the builder sets them before it
    // publishes, so that an edit made after a build is shown is seen).
    let watched = Mutex::new(files::Watched::default());
    lock(&watched).set(&[main.to_path_buf()]);
    let current: Mutex<Arc<Progress>> = Mutex::new(Arc::new(Progress::default()));
    let mut first = true;
    // A change: when, which files, and the running build cancelled.
    let changed = |files: Vec<PathBuf>| {
        let mut p = lock(&pending);
        p.0 = Some(Instant::now());
        for c in files {
            if !p.1.contains(&c) {
                p.1.push(c);
            }
        }
        drop(p);
        lock(&current).cancel();
        wake.notify_all();
    };
    std::thread::scope(|scope| {
        scope.spawn(|| {
            while !stop.load(Ordering::SeqCst) {
                let files = lock(&watched).changed();
                if !files.is_empty() {
                    changed(files);
                }
                std::thread::sleep(timing.poll);
            }
            wake.notify_all();
        });
        let mut last_diags: Option<Vec<JsonDiag>> = None;
        let mut published = 0u64;
        let mut preview = 0u64;
        // The files changed since the last published build.
        let mut since: Vec<PathBuf> = vec![];
        loop {
            // Wait for a change, then for the files to settle.
            {
                let mut p = lock(&pending);
                loop {
                    if stop.load(Ordering::SeqCst) {
                        return;
                    }
                    let wait = match p.0 {
                        Some(t) if first || t.elapsed() >= timing.debounce => break,
                        Some(t) => timing.debounce.saturating_sub(t.elapsed()),
                        None => Duration::from_millis(250),
                    };
                    p = wake.wait_timeout(p, wait).unwrap_or_else(PoisonError::into_inner).0;
                }
                p.0 = None;
                for c in std::mem::take(&mut p.1) {
                    if !since.contains(&c) {
                        since.push(c);
                    }
                }
            }
            let progress = Arc::new(Progress::default());
            *lock(&current) = progress.clone();
            {
                let mut e = lock(&state.early);
                e.next = published + 1;
                e.shown = false;
            }
            state.update(|s| s.building = true);
            let started = Instant::now();
            let started_at = std::time::SystemTime::now();
            let outcome = build(&progress);
            {
                let mut w = lock(&watched);
                let mut next = outcome.inputs.clone();
                if !next.iter().any(|i| i == main) {
                    next.push(main.to_path_buf());
                }
                // A show not understood names only the files it got as far
                // as: the files of the build before stay watched (a broken
                // mesh is fixed in the mesh).
                if outcome.exit_code == INPUT_ERRORS {
                    for f in w.paths() {
                        if !next.iter().any(|n| n == f) {
                            next.push(f.to_path_buf());
                        }
                    }
                }
                // A file first read by this build and written since it
                // started may have been read before its edit: built again.
                let fresh = w.set_since(&next, started_at);
                drop(w);
                if !fresh.is_empty() {
                    changed(fresh);
                }
            }
            first = false;
            let shown = std::mem::take(&mut lock(&state.early).shown);
            if progress.is_cancelled() {
                // A newer change: it builds next, and this result is not
                // published. A preview it showed stays served (under its
                // number, which the next build does not take).
                if shown {
                    published += 1;
                    preview = published;
                }
                continue;
            }
            published += 1;
            if outcome.preview {
                preview = published;
                // The folder holds it now.
                lock(&state.early).page = None;
            }
            let changed = last_diags.as_ref() != Some(&outcome.diagnostics);
            report(&Published {
                build: published,
                outcome: &outcome,
                diagnostics_changed: changed,
                preview,
                seconds: started.elapsed().as_secs_f64(),
                changed: &since,
            });
            since.clear();
            last_diags = Some(outcome.diagnostics.clone());
            state.update(|s| {
                s.build = published;
                s.building = false;
                s.preview = preview;
                s.exit_code = Some(outcome.exit_code);
                s.diagnostics = outcome.diagnostics;
                s.reused = outcome.reused;
                s.copied = outcome.copied;
                s.ran = outcome.ran;
            });
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    fn get(state: &Arc<State>, path: &str) -> (u16, String) {
        let req = Request { method: "GET".into(), path: http::percent_decode(path) };
        match answer(state, &req) {
            Reply::Body { status, body, .. } => (status, String::from_utf8_lossy(&body).into_owned()),
            Reply::Events(_) => (200, "(events)".into()),
        }
    }

    #[test]
    fn the_folder_is_served_and_nothing_outside_it() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(dir.join("report.json"), "{}").unwrap();
        std::fs::write(dir.join("preview.html"), "<html><body>P</body></html>").unwrap();
        std::fs::write(root.path().join("secret.show"), "secret").unwrap();
        std::fs::create_dir(dir.join("sub")).unwrap();
        std::fs::write(dir.join("sub").join("x.json"), "x").unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink(root.path().join("secret.show"), dir.join("link.json")).unwrap();
        let state = State::new(&dir);
        assert_eq!(get(&state, "/report.json"), (200, "{}".into()));
        for bad in [
            "/../secret.show",
            "/%2e%2e/secret.show",
            "/..%2Fsecret.show",
            "/sub/x.json",
            "/sub",
            "/link.json",
            "/nope",
        ] {
            assert_eq!(get(&state, bad).0, 404, "{bad}");
        }
        // No preview published yet: the waiting page, with the client.
        let (status, page) = get(&state, "/");
        assert_eq!(status, 200);
        assert!(page.contains("showc-waiting") && page.contains("window.showcWatchPreview = 0;"), "{page}");
        state.update(|s| s.preview = 3);
        let (_, page) = get(&state, "/");
        assert!(page.starts_with("<html><body>P<script>\nwindow.showcWatchPreview = 3;"), "{page}");
        assert!(page.ends_with("</script>\n</body></html>"), "{page}");
        // The file on disk is as built.
        assert_eq!(std::fs::read_to_string(dir.join("preview.html")).unwrap(), "<html><body>P</body></html>");
        let (_, status) = get(&state, STATUS_PATH);
        assert_eq!(
            status,
            r#"{"build":0,"building":false,"preview":3,"exit_code":null,"diagnostics":[],"reused":[],"ran":[],"copied":false}"#
        );
    }

    #[test]
    fn a_preview_shown_early_is_served_before_its_build_ends_and_keeps_its_number() {
        let dir = tempfile::tempdir().unwrap();
        let main = dir.path().join("a.show");
        std::fs::write(&main, "0").unwrap();
        let state = State::new(dir.path());
        let stop = AtomicBool::new(false);
        let builds = AtomicU64::new(0);
        // Each step the test lets a build take.
        let (go, steps) = std::sync::mpsc::channel::<()>();
        let steps = Mutex::new(steps);
        let timing = Timing { poll: Duration::from_millis(10), debounce: Duration::from_millis(20) };
        let wait_for = |what: &dyn Fn(&Status) -> bool| {
            let until = Instant::now() + Duration::from_secs(10);
            while !what(&state.status()) && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(5));
            }
            state.status()
        };
        std::thread::scope(|s| {
            s.spawn(|| {
                run(
                    &state,
                    &main,
                    timing,
                    &stop,
                    |progress| {
                        let n = builds.fetch_add(1, Ordering::SeqCst);
                        let text = std::fs::read_to_string(&main).unwrap();
                        if text == "broken" {
                            return Outcome { exit_code: INPUT_ERRORS, ..Outcome::default() };
                        }
                        state.show_early(format!("<html><body>early {n}</body></html>"));
                        steps.lock().unwrap().recv().unwrap();
                        if n == 1 {
                            // Overtaken by an edit after its preview showed.
                            std::fs::write(&main, "broken").unwrap();
                            let until = Instant::now() + Duration::from_secs(10);
                            while !progress.is_cancelled() && Instant::now() < until {
                                std::thread::sleep(Duration::from_millis(5));
                            }
                            return Outcome::default();
                        }
                        std::fs::write(
                            dir.path().join("preview.html"),
                            format!("<html><body>folder {n}</body></html>"),
                        )
                        .unwrap();
                        Outcome { preview: true, ..Outcome::default() }
                    },
                    |_| {},
                );
            });
            // Build 1's preview, served while it runs.
            let st = wait_for(&|s| s.preview == 1);
            assert_eq!((st.build, st.preview, st.building), (0, 1, true));
            let (_, page) = get(&state, "/");
            assert!(page.starts_with("<html><body>early 0<script>\nwindow.showcWatchPreview = 1;"), "{page}");
            go.send(()).unwrap();
            let st = wait_for(&|s| s.build == 1);
            assert_eq!((st.build, st.preview, st.building), (1, 1, false));
            assert!(get(&state, "/").1.starts_with("<html><body>folder 0<script>"), "the folder's, once in place");
            // An edit: the next build shows its preview, then is overtaken
            // by a broken edit that builds nothing; the page it showed
            // stays, under its number, and the broken build is number 3.
            std::fs::write(&main, "1").unwrap();
            let st = wait_for(&|s| s.preview == 2);
            assert_eq!((st.build, st.preview, st.building), (1, 2, true));
            go.send(()).unwrap();
            let st = wait_for(&|s| s.build == 3);
            assert_eq!((st.build, st.preview, st.exit_code), (3, 2, Some(INPUT_ERRORS)));
            assert!(get(&state, "/").1.starts_with("<html><body>early 1<script>\nwindow.showcWatchPreview = 2;"));
            stop.store(true, Ordering::SeqCst);
        });
    }

    #[test]
    fn bad_addresses_and_a_taken_port_are_diagnostics() {
        assert!(matches!(bind_address(Some("not an address")), Err(WatchError::BadAddress { .. })));
        assert_eq!(bind_address(None).unwrap(), IpAddr::V4(Ipv4Addr::LOCALHOST));
        assert_eq!(bind_address(Some("[::1]")).unwrap().to_string(), "::1");
        let first = listen(IpAddr::V4(Ipv4Addr::LOCALHOST), 0).unwrap();
        let port = first.local_addr().unwrap().port();
        assert!(matches!(listen(IpAddr::V4(Ipv4Addr::LOCALHOST), port), Err(WatchError::PortInUse { .. })));
        // 192.0.2.1 (TEST-NET-1) is no machine's own.
        assert!(matches!(listen("192.0.2.1".parse().unwrap(), 0), Err(WatchError::Listen { .. })));
    }

    #[test]
    fn a_change_during_a_build_cancels_it_and_only_the_newer_is_published() {
        let dir = tempfile::tempdir().unwrap();
        let main = dir.path().join("a.show");
        std::fs::write(&main, "0").unwrap();
        let state = State::new(dir.path());
        let stop = AtomicBool::new(false);
        let builds = AtomicU64::new(0);
        let mut published: Vec<(u64, u8)> = vec![];
        let timing = Timing { poll: Duration::from_millis(10), debounce: Duration::from_millis(20) };
        std::thread::scope(|s| {
            s.spawn(|| {
                run(
                    &state,
                    &main,
                    timing,
                    &stop,
                    |progress| {
                        let n = builds.fetch_add(1, Ordering::SeqCst);
                        if n == 1 {
                            // The second build is overtaken by an edit.
                            std::fs::write(&main, "22").unwrap();
                            let until = Instant::now() + Duration::from_secs(10);
                            while !progress.is_cancelled() && Instant::now() < until {
                                std::thread::sleep(Duration::from_millis(5));
                            }
                        }
                        let text = std::fs::read_to_string(&main).unwrap();
                        Outcome { exit_code: u8::try_from(text.len()).unwrap(), preview: true, ..Outcome::default() }
                    },
                    |p| published.push((p.build, p.outcome.exit_code)),
                );
            });
            let wait = |n: u64| {
                let until = Instant::now() + Duration::from_secs(10);
                while state.status().build < n && Instant::now() < until {
                    std::thread::sleep(Duration::from_millis(5));
                }
            };
            wait(1);
            std::fs::write(&main, "1").unwrap();
            wait(2);
            stop.store(true, Ordering::SeqCst);
        });
        // Build 1 published; the build that read "1" overtaken; the next
        // read "22" and is published as build 2.
        assert_eq!(builds.load(Ordering::SeqCst), 3);
        assert_eq!(published, vec![(1, 1), (2, 2)]);
        let s = state.status();
        assert_eq!((s.build, s.preview, s.exit_code, s.building), (2, 2, Some(2), false));
    }
}
