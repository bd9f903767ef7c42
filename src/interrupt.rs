//! SIGINT and SIGTERM: a command that is interrupted (`build`, `check`,
//! `verify`, `fmt`, `watch`) removes the temporary folders and files it
//! made, leaves the previous build and every file it would have replaced as
//! they were, prints one line on stderr and exits 130 (SIGINT) or 143
//! (SIGTERM). For `watch`, which runs until it is interrupted, the line
//! says that the watch stopped and what the output folder holds.
//!
//! The signals are read by a thread of their own (signal-hook's iterator),
//! not in a signal handler, so the clean-up may take locks, remove folders
//! and print. It takes the same lock as the output folder's swap
//! ([`lock`]), so a signal that arrives during the commit's renames waits
//! for them to end: the folder is never left half-swapped. A second signal
//! exits at once, except while that lock is held.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};

use miette::Diagnostic;
use thiserror::Error;

/// Exit code: interrupted by SIGINT (Ctrl-C); the previous build is intact.
pub const EXIT_SIGINT: u8 = 130;
/// Exit code: interrupted by SIGTERM; the previous build is intact.
pub const EXIT_SIGTERM: u8 = 143;

/// The line an interruption prints; with `--format json`, as a diagnostic.
#[derive(Debug, Error, Diagnostic)]
#[error("{line}")]
#[diagnostic(code(showc::interrupt::signal), help("run the command again; the previous build is intact"))]
pub struct Interrupted {
    /// What happened (`interrupted (SIGINT): nothing was written; …`).
    pub line: String,
}

/// How a tracked path is removed.
type Remove = fn(&Path);

/// What an interruption has to undo and say.
struct State {
    /// Our temporary folders and files, each with how it is removed on
    /// interruption (the output module's `remove_ours`: this module knows
    /// no folder layout).
    remove: Vec<(PathBuf, Remove)>,
    /// The output folder of a build (for the message), if any.
    dir: Option<PathBuf>,
    /// Whether the new build is in place already.
    written: bool,
    /// The single files written so far (`check --report`, `fmt`).
    wrote: Vec<PathBuf>,
    /// Whether diagnostics are JSON lines (`--format json`).
    json: bool,
    /// Whether the command is `watch`, which a signal is the way to end.
    watching: bool,
}

static STATE: Mutex<State> = Mutex::new(State {
    remove: Vec::new(),
    dir: None,
    written: false,
    wrote: Vec::new(),
    json: false,
    watching: false,
});

/// Whether a [`Held`] lock is taken (a second signal then waits).
static BUSY: AtomicBool = AtomicBool::new(false);

/// Whether the listening thread runs.
static INSTALLED: AtomicBool = AtomicBool::new(false);

fn state() -> MutexGuard<'static, State> {
    STATE.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Starts listening for SIGINT and SIGTERM (once per process; later calls
/// only set the folder). `dir` is the output folder of a build, named in
/// the line printed; `None` for a command that writes no folder. With
/// `json` the line is a JSON diagnostic ([`Interrupted`]), as every line
/// of stderr is then.
pub fn install(dir: Option<&Path>, json: bool) {
    {
        let mut st = state();
        st.dir = dir.map(Path::to_path_buf);
        st.json = json;
    }
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return;
    }
    listen();
}

#[cfg(unix)]
fn listen() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        // Without the handler the signals keep their default action.
        INSTALLED.store(false, Ordering::SeqCst);
        return;
    };
    let spawned = std::thread::Builder::new().name("showc-signals".into()).spawn(move || {
        let mut first = true;
        for sig in signals.forever() {
            let (code, name) = if sig == SIGTERM { (EXIT_SIGTERM, "SIGTERM") } else { (EXIT_SIGINT, "SIGINT") };
            if first {
                first = false;
                // Apart, so that this thread still sees a second signal.
                let cleanup =
                    std::thread::Builder::new().name("showc-cleanup".into()).spawn(move || interrupted(code, name));
                if cleanup.is_err() {
                    interrupted(code, name);
                }
            } else if !BUSY.load(Ordering::SeqCst) {
                std::process::exit(i32::from(code));
            }
        }
    });
    if spawned.is_err() {
        INSTALLED.store(false, Ordering::SeqCst);
    }
}

#[cfg(not(unix))]
fn listen() {
    INSTALLED.store(false, Ordering::SeqCst);
}

/// The command is `showc watch`: an interruption is how it ends, and its
/// line says so (and what the output folder holds).
pub fn watching() {
    state().watching = true;
}

/// The clean-up: waits for a commit in progress, removes our temporary
/// folders, says so in one line and exits.
fn interrupted(code: u8, name: &str) -> ! {
    let st = state();
    // Holding stderr, so that nothing the interrupted work prints (a write
    // that fails as its folder goes) comes between.
    let mut err = std::io::stderr().lock();
    for (p, remove) in &st.remove {
        remove(p);
    }
    let line = match (&st.dir, st.written) {
        (Some(d), _) if st.watching && std::fs::symlink_metadata(d).is_ok() => {
            format!("showc watch stopped ({name}); {} holds the last build written, whole", d.display())
        }
        _ if st.watching => format!("showc watch stopped ({name}); nothing was written"),
        (Some(d), true) => format!("interrupted ({name}) after the build was written to {}", d.display()),
        _ if !st.wrote.is_empty() => {
            let files: Vec<String> = st.wrote.iter().map(|p| p.display().to_string()).collect();
            format!("interrupted ({name}) after {} was written; nothing else was", files.join(", "))
        }
        (Some(d), false) if std::fs::symlink_metadata(d).is_ok() => {
            format!("interrupted ({name}): nothing was written; {} is as it was", d.display())
        }
        _ => format!("interrupted ({name}): nothing was written"),
    };
    if st.json {
        let sources = crate::source::SourceMap::new();
        let _ = writeln!(err, "{}", crate::diag::render_json(&Interrupted { line }, &sources).trim_end());
    } else {
        // On a terminal, over the progress line.
        let clear = if std::io::IsTerminal::is_terminal(&err) { "\r\x1b[2K" } else { "" };
        let _ = writeln!(err, "{clear}{line}");
    }
    let _ = err.flush();
    std::process::exit(i32::from(code));
}

/// The interruption's lock, held while the output folder changes in a way
/// an interruption must not cut in half (a temporary folder made and
/// registered; the commit's renames).
pub struct Held {
    state: MutexGuard<'static, State>,
}

/// Takes the interruption's lock: a signal's clean-up waits until it is
/// dropped.
#[must_use]
pub fn lock() -> Held {
    let state = state();
    BUSY.store(true, Ordering::SeqCst);
    Held { state }
}

impl Held {
    /// `path` is ours: removed on interruption, by `remove`.
    pub fn track(&mut self, path: &Path, remove: Remove) {
        self.state.remove.push((path.to_path_buf(), remove));
    }

    /// `path` is no longer ours to remove (renamed into place, or removed).
    pub fn untrack(&mut self, path: &Path) {
        self.state.remove.retain(|(p, _)| p != path);
    }

    /// The new build is in place.
    pub fn written(&mut self) {
        self.state.written = true;
    }

    /// A single file (`check --report`, `fmt`'s rewrite) is in place.
    pub fn wrote(&mut self, path: &Path) {
        self.state.wrote.push(path.to_path_buf());
    }
}

impl Drop for Held {
    fn drop(&mut self) {
        BUSY.store(false, Ordering::SeqCst);
    }
}
