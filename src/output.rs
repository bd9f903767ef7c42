//! Writing a build's outputs safely: everything goes to a temporary folder
//! beside the target and is renamed into place only when complete, so an
//! input error, a crash or an interruption leaves the previous outputs as
//! they were. `manifest.json` lists every file with its SHA-256.
//!
//! The folder rule ([`check_target`]): a missing folder is created, an
//! empty one is used, and a folder holding showc's `manifest.json` is
//! replaced only if it holds nothing but the files that manifest lists
//! (each with the SHA-256 it lists), `manifest.json` and `timings.json`.
//! Anything else is refused, naming what is in the way, and so is a folder
//! that holds the show's input or a file it reads. A user's file is never
//! deleted.
//!
//! Temporary folders carry a marker file ([`MARKER`]); those of processes
//! that no longer run are removed when a build starts, and only those.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use miette::Diagnostic;
use serde::Serialize;

use crate::stamp::Stamp;
use sha2::{Digest, Sha256};
use thiserror::Error;

/// The marker file in each temporary folder showc makes: only a folder
/// carrying it is ever removed as a leftover.
pub const MARKER: &str = ".showc-temporary";

/// How many of the names in the way a refusal lists.
const LISTED: usize = 5;

/// Why the output folder cannot be used.
#[derive(Debug, Error, Diagnostic)]
pub enum OutputError {
    /// The folder holds files showc did not write (or changed since).
    #[error("`{path}` holds what showc did not write: {what}; refusing to replace it")]
    #[diagnostic(code(showc::output::exists))]
    Exists {
        /// The folder.
        path: String,
        /// What is in the way, the first few by name.
        what: String,
        /// What to do.
        #[help]
        help: String,
    },
    /// The folder holds the show's input or a file it reads.
    #[error("`{path}` holds `{input}`, which this build reads; refusing to write the outputs there")]
    #[diagnostic(code(showc::output::holds_input))]
    HoldsInput {
        /// The folder.
        path: String,
        /// The input inside it.
        input: String,
        /// What to do.
        #[help]
        help: String,
    },
    /// A file output (`check --report`, …) names a file the run reads.
    #[error("`{path}` is `{input}`, which this run reads; refusing to write over it")]
    #[diagnostic(
        code(showc::output::is_input),
        help("write the report to a file of its own (e.g. report.json), never over the show or a file it imports")
    )]
    IsInput {
        /// The path given.
        path: String,
        /// The input it is.
        input: String,
    },
    /// The output path is a file or a symbolic link.
    #[error("`{path}` exists and is {what}, not a folder")]
    #[diagnostic(
        code(showc::output::not_a_folder),
        help(
            "choose a folder with -o (a missing or an empty one, or an earlier build's); showc does not follow a symbolic link"
        )
    )]
    NotDir {
        /// The path.
        path: String,
        /// What it is.
        what: &'static str,
    },
    /// Writing an output failed.
    #[error("cannot write `{path}`: {reason}")]
    #[diagnostic(code(showc::output::write), help("check that the folder is writable and the disk not full"))]
    Write {
        /// The path.
        path: String,
        /// Why.
        reason: String,
    },
}

/// The files of one build. Each is written, as it is made, into a
/// temporary folder beside the target (streamed, so that a large table
/// never sits whole in memory) and hashed on the way; [`Outputs::commit`]
/// adds the manifest and renames the folder into place. Dropped without a
/// commit (an input error, a failed write), the temporary folder is
/// removed and the target is untouched.
pub struct Outputs {
    dir: PathBuf,
    tmp: PathBuf,
    old: PathBuf,
    /// What the build reads (a folder holding one is refused).
    inputs: Vec<PathBuf>,
    /// The target's entries as found when the build started, for the
    /// commit's check (an unchanged file is not hashed again).
    seen: BTreeMap<String, Stamp>,
    /// SHA-256 of each file written, by name.
    hashes: BTreeMap<String, String>,
    timings: Vec<(String, f64)>,
    committed: bool,
}

/// Hashes what goes through it.
struct Hashing<W: Write> {
    inner: W,
    hash: Sha256,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

fn werr(p: &Path, e: &std::io::Error) -> OutputError {
    OutputError::Write { path: p.to_string_lossy().into_owned(), reason: e.to_string() }
}

fn shown(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

#[derive(Serialize)]
struct Manifest<'a> {
    generator: &'a str,
    version: &'a str,
    files: BTreeMap<&'a str, String>,
}

/// The files showc's `manifest.json` in `dir` lists, with their SHA-256;
/// `None` when there is none (no file, a symbolic link, not showc's).
fn read_manifest(dir: &Path) -> Option<BTreeMap<String, String>> {
    let path = dir.join("manifest.json");
    if !std::fs::symlink_metadata(&path).ok()?.file_type().is_file() {
        return None;
    }
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).ok()?).ok()?;
    if v.get("generator")?.as_str()? != "showc" {
        return None;
    }
    v.get("files")?.as_object()?.iter().map(|(k, h)| Some((k.clone(), h.as_str()?.to_string()))).collect()
}

/// SHA-256 of a file, streamed.
fn hash_file(path: &Path) -> std::io::Result<String> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    std::io::copy(&mut f, &mut h)?;
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// Whether `dir` may be used for a build's outputs that reads `inputs`:
/// missing (it is created), empty, or holding nothing but showc's last
/// build — the files its `manifest.json` lists, unchanged (their SHA-256
/// as listed), `manifest.json` and `timings.json`. A folder holding one of
/// `inputs` (the show, its imports, the meshes and drawings it reads) is
/// refused even so. Symbolic links are never followed: `dir` being one is
/// refused, and one inside it is something showc did not write.
///
/// # Errors
/// The path is a file or a symbolic link ([`OutputError::NotDir`]), the
/// folder holds an input ([`OutputError::HoldsInput`]) or something else
/// ([`OutputError::Exists`]).
pub fn check_target(dir: &Path, inputs: &[PathBuf]) -> Result<(), OutputError> {
    examine(dir, inputs, &BTreeMap::new()).map(|_| ())
}

/// [`check_target`], trusting the hash of a file whose [`Stamp`] is as in
/// `seen`; returns the stamps of the files it accepted.
fn examine(
    dir: &Path,
    inputs: &[PathBuf],
    seen: &BTreeMap<String, Stamp>,
) -> Result<BTreeMap<String, Stamp>, OutputError> {
    let path = shown(dir);
    let meta = match std::fs::symlink_metadata(dir) {
        Ok(m) => m,
        // Missing (or unreachable: creating it then says why).
        Err(_) => return Ok(BTreeMap::new()),
    };
    if meta.file_type().is_symlink() {
        return Err(OutputError::NotDir { path, what: "a symbolic link" });
    }
    if !meta.is_dir() {
        return Err(OutputError::NotDir { path, what: "a file" });
    }
    if let Ok(canon) = std::fs::canonicalize(dir) {
        for input in inputs {
            if std::fs::canonicalize(input).is_ok_and(|i| i.starts_with(&canon)) {
                return Err(OutputError::HoldsInput {
                    path,
                    input: shown(input),
                    help: format!(
                        "write the outputs to a folder of their own, e.g. -o {}; showc never replaces a folder holding what it reads",
                        shown(&Path::new("build").join(input.file_stem().unwrap_or_default()))
                    ),
                });
            }
        }
    }
    let mut entries: Vec<std::fs::DirEntry> =
        std::fs::read_dir(dir).map_err(|e| werr(dir, &e))?.collect::<Result<_, _>>().map_err(|e| werr(dir, &e))?;
    entries.sort_by_key(std::fs::DirEntry::file_name);
    let manifest = read_manifest(dir);
    let mut stamps = BTreeMap::new();
    let mut in_the_way = vec![];
    for e in &entries {
        let os = e.file_name();
        let name = os.to_string_lossy().into_owned();
        let meta = std::fs::symlink_metadata(e.path()).map_err(|err| werr(&e.path(), &err))?;
        let ft = meta.file_type();
        let note = if ft.is_symlink() {
            Some(format!("{name} (a symbolic link)"))
        } else if ft.is_dir() {
            Some(format!("{name}/ (a folder)"))
        } else if !ft.is_file() {
            Some(format!("{name} (not a regular file)"))
        } else if let Some(listed) = &manifest {
            let stamp = Stamp::of_metadata(&meta);
            if (name == "manifest.json" || name == "timings.json") && os.to_str().is_some() {
                None
            } else if let Some(want) = listed.get(&name).filter(|_| os.to_str().is_some()) {
                if seen.get(&name) == Some(&stamp) {
                    stamps.insert(name.clone(), stamp);
                    None
                } else {
                    match hash_file(&e.path()) {
                        Ok(h) if &h == want => {
                            stamps.insert(name.clone(), stamp);
                            None
                        }
                        Ok(_) => Some(format!("{name} (changed since showc wrote it)")),
                        Err(_) => Some(format!("{name} (unreadable)")),
                    }
                }
            } else {
                Some(name)
            }
        } else if name == "manifest.json" {
            Some(format!("{name} (not showc's)"))
        } else {
            Some(name)
        };
        in_the_way.extend(note);
    }
    if in_the_way.is_empty() {
        return Ok(stamps);
    }
    let n = in_the_way.len();
    let mut what = in_the_way[..n.min(LISTED)].join(", ");
    if n > LISTED {
        what.push_str(&format!(" and {} more", n - LISTED));
    }
    let them = if n == 1 { "it" } else { "them" };
    Err(OutputError::Exists {
        path: path.clone(),
        what,
        help: format!(
            "move {them} out of `{path}`, or choose another folder with -o (a missing or an empty one); showc replaces a folder only when it holds nothing but its own last build, unchanged"
        ),
    })
}

/// Removes a temporary folder of ours, its marker last (so that a removal
/// cut short leaves a folder still recognised as ours), or a temporary
/// file of ours ([`write_file`]).
pub fn remove_ours(path: &Path) {
    if std::fs::symlink_metadata(path).is_ok_and(|m| !m.is_dir()) {
        let _ = std::fs::remove_file(path);
        return;
    }
    if let Ok(rd) = std::fs::read_dir(path) {
        for e in rd.flatten() {
            if e.file_name() == MARKER {
                continue;
            }
            let p = e.path();
            let _ = if e.file_type().is_ok_and(|t| t.is_dir()) {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
        }
    }
    // A file made meanwhile (by a write racing an interruption): again.
    for _ in 0..5 {
        match std::fs::remove_dir_all(path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                std::thread::sleep(std::time::Duration::from_millis(10))
            }
            _ => return,
        }
    }
}

/// Whether process `pid` may still run (Linux: `/proc/PID` exists;
/// elsewhere, or without `/proc`, every process may).
fn may_run(pid: u32) -> bool {
    if cfg!(target_os = "linux") && Path::new("/proc/self").exists() {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// Whether `path` is a real folder (not a symbolic link) carrying our marker.
fn is_ours(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| m.is_dir())
        && std::fs::symlink_metadata(path.join(MARKER)).is_ok_and(|m| m.is_file())
}

/// Removes the leftovers of builds into `dir` that were killed:
/// `.NAME.showc-tmp-PID` and `.NAME.showc-old-PID` beside it whose process
/// no longer runs and that carry the marker. An old folder (the previous
/// build, moved aside by a commit that did not finish) is renamed back if
/// `dir` is missing. Returns the folders removed or restored.
pub fn remove_stale(dir: &Path) -> Vec<PathBuf> {
    let parent = parent_of(dir);
    let Some(name) = dir.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return vec![];
    };
    let (tmp_prefix, old_prefix) = (format!(".{name}.showc-tmp-"), format!(".{name}.showc-old-"));
    let Ok(rd) = std::fs::read_dir(&parent) else {
        return vec![];
    };
    let mut done = vec![];
    for e in rd.flatten() {
        let file_name = e.file_name();
        let Some(entry) = file_name.to_str() else { continue };
        let (old, pid) = if let Some(p) = entry.strip_prefix(&tmp_prefix) {
            (false, p)
        } else if let Some(p) = entry.strip_prefix(&old_prefix) {
            (true, p)
        } else {
            continue;
        };
        if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
            continue;
        }
        let Ok(pid) = pid.parse::<u32>() else { continue };
        if pid == std::process::id() || may_run(pid) {
            continue;
        }
        let path = e.path();
        if !is_ours(&path) {
            continue;
        }
        if old && std::fs::symlink_metadata(dir).is_err() {
            let _ = std::fs::remove_file(path.join(MARKER));
            if std::fs::rename(&path, dir).is_ok() {
                done.push(path);
                continue;
            }
            let _ = std::fs::write(path.join(MARKER), marker_text());
        }
        remove_ours(&path);
        done.push(path);
    }
    done
}

fn parent_of(dir: &Path) -> PathBuf {
    dir.parent().filter(|p| !p.as_os_str().is_empty()).map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

fn marker_text() -> String {
    format!(
        "a temporary folder of showc (process {}); removed by the next build once that process has ended\n",
        std::process::id()
    )
}

/// Refuses a file output that is (or links to) one of `inputs`.
///
/// # Errors
/// [`OutputError::IsInput`].
pub fn refuse_input(path: &Path, inputs: &[PathBuf]) -> Result<(), OutputError> {
    let Ok(real) = std::fs::canonicalize(path) else { return Ok(()) };
    match inputs.iter().find(|i| std::fs::canonicalize(i).is_ok_and(|c| c == real)) {
        Some(input) => Err(OutputError::IsInput { path: shown(path), input: shown(input) }),
        None => Ok(()),
    }
}

/// Where a single file goes: a regular file is replaced whole (written
/// beside it and renamed over it), anything else that is not a folder (a
/// terminal, a pipe, `/dev/null`) is written as a stream.
enum FileTarget {
    /// Replace this file (the target of a symbolic link, which stays).
    Replace(PathBuf),
    /// Write through: not a file to keep or to replace.
    Stream,
}

/// For the tests: pause this long after a temporary file or folder is
/// made, so that a signal can be sent while it is there
/// (`SHOWC_WRITE_PAUSE_MS`, at most a minute; unset, no pause).
fn test_pause() {
    if let Some(ms) = std::env::var("SHOWC_WRITE_PAUSE_MS").ok().and_then(|s| s.trim().parse::<u64>().ok()) {
        std::thread::sleep(std::time::Duration::from_millis(ms.min(60_000)));
    }
}

/// Writes one file of a command (`check --report`, `--junit`, `--sarif`,
/// `verify --report`, `fmt`'s rewrite) as `write` streams it, whole or not
/// at all: into a temporary file beside it (`.NAME.showc-tmp-PID`), renamed
/// over it once complete, keeping the permissions of the file it replaces.
/// A failed write or an interruption ([`crate::interrupt`] removes the
/// temporary file) leaves what was at `path` as it was. A symbolic link is
/// kept and its target replaced; a path that is not a regular file (a
/// terminal, a pipe, `/dev/null`), or that is under `/dev` or `/proc`
/// (`/dev/stdout` even when it is redirected to a file), is written as a
/// stream; a folder is
/// refused. With `unchanged`, the file must still hold those bytes when it
/// is replaced (what `fmt` read), or nothing is written.
///
/// # Errors
/// [`OutputError::NotDir`]'s counterpart for a folder, or the write fails;
/// `path` is then as it was.
pub fn write_file(
    path: &Path,
    unchanged: Option<&[u8]>,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let fail = |reason: String| OutputError::Write { path: shown(path), reason };
    match stream_of(path) {
        Some(Stream::Stdout) => {
            let mut out = std::io::stdout().lock();
            return write(&mut out).and_then(|()| out.flush()).map_err(|e| werr(path, &e));
        }
        Some(Stream::Stderr) => {
            let mut out = std::io::stderr().lock();
            return write(&mut out).and_then(|()| out.flush()).map_err(|e| werr(path, &e));
        }
        Some(Stream::Other) => {
            // Appended: reopening an inherited descriptor's file through
            // its link starts at offset 0, which would write over what the
            // caller's `>>` (or our own earlier lines) put there.
            let mut f = std::fs::OpenOptions::new().append(true).open(path).map_err(|e| werr(path, &e))?;
            return write(&mut f).and_then(|()| f.flush()).map_err(|e| werr(path, &e));
        }
        None => {}
    }
    let target = match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => return Err(fail("it is a folder".into())),
        Ok(m) if m.is_file() => FileTarget::Replace(std::fs::canonicalize(path).map_err(|e| fail(e.to_string()))?),
        Ok(_) => FileTarget::Stream,
        // Missing: made. (A dangling link: its target is made.)
        Err(_) => FileTarget::Replace(match std::fs::read_link(path) {
            Ok(to) if to.is_absolute() => to,
            Ok(to) => parent_of(path).join(to),
            Err(_) => path.to_path_buf(),
        }),
    };
    let FileTarget::Replace(real) = target else {
        let mut f = std::fs::OpenOptions::new().write(true).open(path).map_err(|e| werr(path, &e))?;
        return write(&mut f).and_then(|()| f.flush()).map_err(|e| werr(path, &e));
    };
    let name = real.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = parent_of(&real).join(format!(".{name}.showc-tmp-{}", std::process::id()));
    let previous = std::fs::metadata(&real).ok();
    let file = {
        let mut held = crate::interrupt::lock();
        // A file of this name is left by a killed run whose PID was ours,
        // or is someone else's: a file carries no marker to tell which, so
        // it is not removed, and the write is refused, naming it.
        if std::fs::symlink_metadata(&tmp).is_ok() {
            return Err(fail(format!(
                "`{}` is in the way of showc's temporary file, and showc did not make it",
                shown(&tmp)
            )));
        }
        let file = std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp).map_err(|e| werr(path, &e))?;
        held.track(&tmp, remove_ours);
        file
    };
    let discard = |e: OutputError| {
        let mut held = crate::interrupt::lock();
        let _ = std::fs::remove_file(&tmp);
        held.untrack(&tmp);
        e
    };
    test_pause();
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    if let Err(e) = write(&mut w).and_then(|()| w.flush()) {
        return Err(discard(werr(path, &e)));
    }
    match w.into_inner() {
        Ok(f) => {
            if let Err(e) = f.sync_all() {
                return Err(discard(werr(path, &e)));
            }
        }
        Err(e) => return Err(discard(werr(path, e.error()))),
    }
    if let Some(m) = &previous {
        let _ = std::fs::set_permissions(&tmp, m.permissions());
    }
    let mut held = crate::interrupt::lock();
    if let Some(want) = unchanged {
        if std::fs::read(&real).ok().as_deref() != Some(want) {
            drop(held);
            return Err(discard(fail("it changed while showc was working on it; nothing was written".into())));
        }
    }
    if let Err(e) = std::fs::rename(&tmp, &real) {
        drop(held);
        return Err(discard(werr(path, &e)));
    }
    held.untrack(&tmp);
    held.wrote(path);
    Ok(())
}

/// A path that names a stream of this process rather than a file: written
/// as a stream, never replaced.
enum Stream {
    /// `/dev/stdout`, `/dev/fd/1`, `/proc/self/fd/1`.
    Stdout,
    /// `/dev/stderr`, `/dev/fd/2`, `/proc/self/fd/2`.
    Stderr,
    /// Another path under `/dev` or `/proc`, or a link into them.
    Other,
}

/// Whether `path`, or a link it leads through, is under `/dev` or `/proc`.
/// Such a path is a stream even when it resolves to a regular file:
/// `/dev/stdout` of a run whose output is redirected to `ci.log` resolves
/// to `ci.log`, and replacing it would wipe the log.
fn stream_of(path: &Path) -> Option<Stream> {
    let mut at = path.to_path_buf();
    for _ in 0..8 {
        let text = at.to_string_lossy();
        match text.as_ref() {
            "/dev/stdout" | "/dev/fd/1" | "/proc/self/fd/1" => return Some(Stream::Stdout),
            "/dev/stderr" | "/dev/fd/2" | "/proc/self/fd/2" => return Some(Stream::Stderr),
            _ => {}
        }
        if at.starts_with("/dev") || at.starts_with("/proc") {
            return Some(Stream::Other);
        }
        match std::fs::read_link(&at) {
            Ok(to) if to.is_absolute() => at = to,
            Ok(to) => at = parent_of(&at).join(to),
            Err(_) => return None,
        }
    }
    None
}

/// Checks the target (see [`check_target`]) and, if it may be used, removes
/// the leftovers of killed builds beside it (see [`remove_stale`]): what a
/// build does as it starts.
///
/// # Errors
/// As [`check_target`].
pub fn prepare(dir: &Path, inputs: &[PathBuf]) -> Result<(), OutputError> {
    check_target(dir, inputs)?;
    remove_stale(dir);
    Ok(())
}

impl Outputs {
    /// Starts the outputs of a build into `dir` that reads `inputs` (see
    /// [`crate::compiled::Compiled::inputs`]): checks the target, removes leftovers of killed builds
    /// and makes the temporary folder beside it.
    ///
    /// # Errors
    /// The target is refused (see [`check_target`]) or the temporary
    /// folder cannot be made.
    pub fn new(dir: &Path, inputs: &[PathBuf]) -> Result<Outputs, OutputError> {
        let seen = examine(dir, inputs, &BTreeMap::new())?;
        let parent = parent_of(dir);
        std::fs::create_dir_all(&parent).map_err(|e| werr(&parent, &e))?;
        remove_stale(dir);
        let name = dir.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
        let pid = std::process::id();
        let tmp = parent.join(format!(".{name}.showc-tmp-{pid}"));
        // Where the previous build is moved aside while the new one is
        // renamed into place.
        let old = parent.join(format!(".{name}.showc-old-{pid}"));
        let mut held = crate::interrupt::lock();
        for p in [&tmp, &old] {
            // Ours, of an earlier process with this PID; anything else
            // there is not removed.
            if std::fs::symlink_metadata(p).is_ok() {
                if !is_ours(p) {
                    let reason = "it is in the way of showc's temporary folder, and showc did not make it".to_string();
                    return Err(OutputError::Write { path: shown(p), reason });
                }
                remove_ours(p);
            }
        }
        std::fs::create_dir(&tmp).map_err(|e| werr(&tmp, &e))?;
        held.track(&tmp, remove_ours);
        if let Err(e) = std::fs::write(tmp.join(MARKER), marker_text()) {
            let _ = std::fs::remove_dir_all(&tmp);
            held.untrack(&tmp);
            return Err(werr(&tmp, &e));
        }
        drop(held);
        test_pause();
        Ok(Outputs {
            dir: dir.to_path_buf(),
            tmp,
            old,
            inputs: inputs.to_vec(),
            seen,
            hashes: BTreeMap::new(),
            timings: vec![],
            committed: false,
        })
    }

    /// Writes a file (listed in the manifest).
    ///
    /// # Errors
    /// The write fails.
    pub fn add(&mut self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        self.add_with(name, |w| w.write_all(bytes))
    }

    /// Writes a file as `write` streams it (listed in the manifest).
    ///
    /// # Errors
    /// The write fails.
    pub fn add_with(
        &mut self,
        name: &str,
        write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), OutputError> {
        let p = self.tmp.join(name);
        let file = std::fs::File::create(&p).map_err(|e| werr(&p, &e))?;
        let mut w = Hashing { inner: std::io::BufWriter::with_capacity(1 << 20, file), hash: Sha256::new() };
        write(&mut w).and_then(|()| w.flush()).map_err(|e| werr(&p, &e))?;
        let digest = w.hash.finalize();
        self.hashes.insert(name.to_string(), digest.iter().map(|b| format!("{b:02x}")).collect());
        Ok(())
    }

    /// Records a pass's time for `timings.json`.
    pub fn timing(&mut self, pass: &str, seconds: f64) {
        self.timings.push((pass.to_string(), seconds));
    }

    /// The names of the files written so far.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.hashes.keys().map(String::as_str)
    }

    /// Adds the manifest and `timings.json`, and renames the folder into
    /// place, replacing what was there. The target is checked again first
    /// (it may have changed during the build); the renames hold the
    /// interruption's lock, so a signal cannot cut them in half.
    ///
    /// # Errors
    /// The target is refused (see [`check_target`]: it changed since) or a
    /// write fails; the previous contents are then untouched.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let (dir, tmp, old) = (self.dir.clone(), self.tmp.clone(), self.old.clone());
        self.write_manifest()?;
        examine(&dir, &self.inputs, &self.seen)?;
        let previous = std::fs::symlink_metadata(&dir).ok();
        let mut held = crate::interrupt::lock();
        std::fs::remove_file(tmp.join(MARKER)).map_err(|e| werr(&tmp, &e))?;
        // Swap: the old folder is moved aside first so that the new one
        // appears in one rename.
        if previous.is_some() {
            if let Err(e) = std::fs::rename(&dir, &old) {
                let _ = std::fs::write(tmp.join(MARKER), marker_text());
                return Err(werr(&dir, &e));
            }
            held.track(&old, remove_ours);
            // So that a next build recognises it if this one is killed now.
            let _ = std::fs::write(old.join(MARKER), marker_text());
        }
        if let Err(e) = std::fs::rename(&tmp, &dir) {
            if previous.is_some() {
                let _ = std::fs::remove_file(old.join(MARKER));
                if std::fs::rename(&old, &dir).is_ok() {
                    held.untrack(&old);
                }
            }
            let _ = std::fs::write(tmp.join(MARKER), marker_text());
            return Err(werr(&dir, &e));
        }
        held.untrack(&tmp);
        held.written();
        self.committed = true;
        if let Some(m) = &previous {
            // The folder keeps the permissions it had.
            let _ = std::fs::set_permissions(&dir, m.permissions());
        }
        drop(held);
        if previous.is_some() {
            remove_ours(&old);
            crate::interrupt::lock().untrack(&old);
        }
        Ok(())
    }

    fn write_manifest(&self) -> Result<(), OutputError> {
        let manifest = Manifest {
            generator: "showc",
            version: env!("CARGO_PKG_VERSION"),
            files: self.hashes.iter().map(|(n, h)| (n.as_str(), h.clone())).collect(),
        };
        let p = self.tmp.join("manifest.json");
        let mut m = serde_json::to_vec_pretty(&manifest)
            .map_err(|e| OutputError::Write { path: p.to_string_lossy().into_owned(), reason: e.to_string() })?;
        m.push(b'\n');
        std::fs::write(&p, m).map_err(|e| werr(&p, &e))?;
        let timings: BTreeMap<&str, f64> = self.timings.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let p = self.tmp.join("timings.json");
        let mut t = serde_json::to_vec_pretty(&timings).unwrap_or_default();
        t.push(b'\n');
        std::fs::write(&p, t).map_err(|e| werr(&p, &e))?;
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        if !self.committed {
            let mut held = crate::interrupt::lock();
            remove_ours(&self.tmp);
            held.untrack(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use super::{MARKER, OutputError, Outputs, check_target, remove_stale, write_file};

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("showc-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_single_file_is_replaced_whole_or_not_at_all() {
        let dir = scratch("single");
        let p = dir.join("report.json");
        std::fs::write(&p, "previous").unwrap();
        // A write that fails half-way: the previous file, no temporary one.
        let failed = write_file(&p, None, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "previous");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no temporary file left");
        // One that succeeds replaces it, keeping its permissions.
        #[cfg(unix)]
        std::fs::set_permissions(&p, std::os::unix::fs::PermissionsExt::from_mode(0o640)).unwrap();
        write_file(&p, None, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
        #[cfg(unix)]
        assert_eq!(
            std::os::unix::fs::PermissionsExt::mode(&std::fs::metadata(&p).unwrap().permissions()) & 0o777,
            0o640
        );
        // With `unchanged`, a file that changed meanwhile is not written over.
        let refused = write_file(&p, Some(b"what was read"), |w| w.write_all(b"formatted"));
        assert!(refused.is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
        // A folder is refused; a missing file is made.
        assert!(write_file(&dir, None, |w| w.write_all(b"x")).is_err());
        write_file(&dir.join("made.json"), None, |w| w.write_all(b"made")).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join("made.json")).unwrap(), "made");
        assert_eq!(files(&dir), ["made.json", "report.json"]);
        // A file in a folder that is not there: the message names the file
        // asked for, not the temporary file beside it.
        let lost = dir.join("no/such/folder/report.json");
        let e = write_file(&lost, None, |w| w.write_all(b"x")).unwrap_err().to_string();
        assert!(e.contains("no/such/folder/report.json`") && !e.contains("showc-tmp"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[cfg(unix)]
    #[test]
    fn a_symbolic_link_is_kept_and_its_target_replaced_and_a_device_is_streamed() {
        let dir = scratch("link");
        std::fs::write(dir.join("real.show"), "old").unwrap();
        std::os::unix::fs::symlink("real.show", dir.join("link.show")).unwrap();
        write_file(&dir.join("link.show"), Some(b"old"), |w| w.write_all(b"new")).unwrap();
        assert!(std::fs::symlink_metadata(dir.join("link.show")).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(dir.join("real.show")).unwrap(), "new");
        // /dev/null is written to, never replaced.
        write_file(Path::new("/dev/null"), None, |w| w.write_all(b"gone")).unwrap();
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn streamed_files_are_hashed_as_written_and_appear_on_commit() {
        let root = scratch("commit");
        let dir = root.join("out");
        let mut o = Outputs::new(&dir, &[]).unwrap();
        o.add("a.txt", b"hello").unwrap();
        o.add_with("b.csv", |w| (0..1000).try_for_each(|i| writeln!(w, "{i}"))).unwrap();
        assert!(!dir.exists(), "nothing in place before the commit");
        o.commit().unwrap();
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
        for name in ["a.txt", "b.csv"] {
            let bytes = std::fs::read(dir.join(name)).unwrap();
            assert_eq!(manifest["files"][name], crate::text::sha256_hex(&bytes).as_str());
        }
        let left: Vec<_> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, vec![std::ffi::OsString::from("out")], "no temporary folder left");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn outputs_dropped_without_a_commit_leave_the_previous_build() {
        let root = scratch("drop");
        let dir = root.join("out");
        let mut first = Outputs::new(&dir, &[]).unwrap();
        first.add("a.txt", b"first").unwrap();
        first.commit().unwrap();
        let mut second = Outputs::new(&dir, &[]).unwrap();
        second.add("a.txt", b"second").unwrap();
        drop(second);
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"first");
        let left = std::fs::read_dir(&root).unwrap().count();
        assert_eq!(left, 1, "the temporary folder is removed");
        let _ = std::fs::remove_dir_all(&root);
    }

    /// A build of `a.txt` and `b.txt` into `dir`.
    fn build(dir: &Path) {
        let mut o = Outputs::new(dir, &[]).unwrap();
        o.add("a.txt", b"alpha").unwrap();
        o.add("b.txt", b"beta").unwrap();
        o.commit().unwrap();
    }

    fn files(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    fn refusal(dir: &Path, inputs: &[PathBuf]) -> (String, String) {
        let e = check_target(dir, inputs).expect_err("refused");
        let code = miette::Diagnostic::code(&e).map(|c| c.to_string()).unwrap_or_default();
        (code, e.to_string())
    }

    #[test]
    fn a_missing_or_empty_folder_is_used_and_the_new_build_carries_no_marker() {
        let root = scratch("empty");
        assert!(check_target(&root.join("missing"), &[]).is_ok());
        let dir = root.join("out");
        std::fs::create_dir(&dir).unwrap();
        assert!(check_target(&dir, &[]).is_ok(), "an empty folder is used");
        build(&dir);
        assert_eq!(files(&dir), ["a.txt", "b.txt", "manifest.json", "timings.json"], "no {MARKER} in the build");
        assert_eq!(files(&root), ["out"]);
        // A build with only its manifest's files is replaced.
        build(&dir);
        assert_eq!(files(&root), ["out"]);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn anything_beside_the_manifests_files_is_in_the_way_and_named() {
        let root = scratch("way");
        let dir = root.join("out");
        build(&dir);
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        let (code, msg) = refusal(&dir, &[]);
        assert_eq!(code, "showc::output::exists");
        assert!(msg.contains("notes.txt"), "{msg}");
        std::fs::remove_file(dir.join("notes.txt")).unwrap();
        // A sub-folder counts, even an empty one.
        std::fs::create_dir(dir.join("sub")).unwrap();
        assert!(refusal(&dir, &[]).1.contains("sub/ (a folder)"));
        std::fs::remove_dir(dir.join("sub")).unwrap();
        // A symbolic link, even to a file the manifest lists.
        #[cfg(unix)]
        {
            std::fs::rename(dir.join("a.txt"), root.join("a.txt")).unwrap();
            std::os::unix::fs::symlink(root.join("a.txt"), dir.join("a.txt")).unwrap();
            assert!(refusal(&dir, &[]).1.contains("a.txt (a symbolic link)"));
            std::fs::remove_file(dir.join("a.txt")).unwrap();
            std::fs::rename(root.join("a.txt"), dir.join("a.txt")).unwrap();
        }
        assert!(check_target(&dir, &[]).is_ok(), "as built again");
        // An output the user edited is the user's now.
        std::fs::write(dir.join("b.txt"), "edited").unwrap();
        assert!(refusal(&dir, &[]).1.contains("b.txt (changed since showc wrote it)"));
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_forged_or_foreign_manifest_protects_nothing() {
        let root = scratch("forged");
        let dir = root.join("out");
        std::fs::create_dir(&dir).unwrap();
        for (i, name) in ["a", "b", "c", "d", "e", "f", "g"].iter().enumerate() {
            std::fs::write(dir.join(name), format!("user file {i}")).unwrap();
        }
        std::fs::write(dir.join("manifest.json"), r#"{"generator":"showc","version":"0.1.0","files":{}}"#).unwrap();
        let (code, msg) = refusal(&dir, &[]);
        assert_eq!(code, "showc::output::exists");
        assert!(msg.contains("a, b, c, d, e and 2 more"), "the first few and how many more: {msg}");
        assert_eq!(files(&dir).len(), 8, "nothing removed");
        let theirs = root.join("theirs");
        std::fs::create_dir(&theirs).unwrap();
        std::fs::write(theirs.join("manifest.json"), r#"{"generator":"other","files":{"a":"x"}}"#).unwrap();
        assert!(refusal(&theirs, &[]).1.contains("manifest.json (not showc's)"));
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_folder_holding_an_input_is_refused_even_if_nothing_else_is_there() {
        let root = scratch("input");
        let dir = root.join("out");
        std::fs::create_dir_all(dir.join("assets")).unwrap();
        std::fs::write(dir.join("assets/logo.svg"), "<svg/>").unwrap();
        let (code, msg) = refusal(&dir, &[dir.join("assets/logo.svg")]);
        assert_eq!(code, "showc::output::holds_input");
        assert!(msg.contains("logo.svg"), "{msg}");
        // Named another way (through `..`), it is the same file.
        let show = root.join("good.show");
        std::fs::write(&show, "x").unwrap();
        let (code, _) = refusal(&root, &[dir.join("../good.show")]);
        assert_eq!(code, "showc::output::holds_input");
        // An input beside the folder is not in it.
        std::fs::remove_dir_all(dir.join("assets")).unwrap();
        assert!(check_target(&dir, &[show]).is_ok());
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_file_or_a_symbolic_link_is_not_a_folder() {
        let root = scratch("notdir");
        std::fs::write(root.join("file"), "x").unwrap();
        assert!(matches!(check_target(&root.join("file"), &[]), Err(OutputError::NotDir { what: "a file", .. })));
        #[cfg(unix)]
        {
            std::fs::create_dir(root.join("real")).unwrap();
            std::os::unix::fs::symlink(root.join("real"), root.join("link")).unwrap();
            assert!(matches!(
                check_target(&root.join("link"), &[]),
                Err(OutputError::NotDir { what: "a symbolic link", .. })
            ));
        }
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn the_commit_checks_again_and_keeps_the_previous_build() {
        let root = scratch("recheck");
        let dir = root.join("out");
        build(&dir);
        let mut o = Outputs::new(&dir, &[]).unwrap();
        o.add("a.txt", b"new").unwrap();
        // The user adds a file while the build runs.
        std::fs::write(dir.join("mine.txt"), "mine").unwrap();
        let e = o.commit().expect_err("refused at commit");
        assert!(e.to_string().contains("mine.txt"), "{e}");
        assert_eq!(files(&dir), ["a.txt", "b.txt", "manifest.json", "mine.txt", "timings.json"]);
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"alpha");
        assert_eq!(files(&root), ["out"], "the temporary folder is removed");
        // An edit made during the build is seen too, though the file was
        // checked (and its stamp kept) when the build started.
        std::fs::remove_file(dir.join("mine.txt")).unwrap();
        let o = Outputs::new(&dir, &[]).unwrap();
        std::fs::write(dir.join("b.txt"), "BETA").unwrap();
        assert!(o.commit().is_err());
        assert_eq!(std::fs::read(dir.join("b.txt")).unwrap(), b"BETA");
        let _ = std::fs::remove_dir_all(&root);
    }

    /// A PID above any kernel's `pid_max`: never a live process.
    const DEAD: u32 = 99_999_999;

    #[test]
    fn stale_temporary_folders_of_dead_processes_are_removed_if_marked() {
        let root = scratch("stale");
        let dir = root.join("out");
        build(&dir);
        let marked = root.join(format!(".out.showc-tmp-{DEAD}"));
        std::fs::create_dir_all(marked.join("deep")).unwrap();
        std::fs::write(marked.join(MARKER), "").unwrap();
        std::fs::write(marked.join("deep/trajectories.csv"), "t,x").unwrap();
        let unmarked = root.join(format!(".out.showc-tmp-{}", DEAD - 1));
        std::fs::create_dir(&unmarked).unwrap();
        std::fs::write(unmarked.join("mine.txt"), "mine").unwrap();
        let live = root.join(format!(".out.showc-tmp-{}", std::process::id()));
        let other = root.join(format!(".other.showc-tmp-{DEAD}"));
        for d in [&live, &other] {
            std::fs::create_dir(d).unwrap();
            std::fs::write(d.join(MARKER), "").unwrap();
        }
        let removed = remove_stale(&dir);
        assert_eq!(removed, std::slice::from_ref(&marked));
        assert!(!marked.exists() && unmarked.exists() && other.exists());
        // Not our own process's either, nor a live one's (PID 1).
        assert!(live.exists());
        let init = root.join(".out.showc-tmp-1");
        std::fs::create_dir(&init).unwrap();
        std::fs::write(init.join(MARKER), "").unwrap();
        if cfg!(target_os = "linux") && Path::new("/proc/1").exists() {
            assert!(remove_stale(&dir).is_empty() && init.exists());
        }
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_previous_build_moved_aside_by_a_killed_commit_is_restored() {
        let root = scratch("restore");
        let dir = root.join("out");
        build(&dir);
        let old = root.join(format!(".out.showc-old-{DEAD}"));
        std::fs::rename(&dir, &old).unwrap();
        std::fs::write(old.join(MARKER), "").unwrap();
        let o = Outputs::new(&dir, &[]).unwrap();
        assert_eq!(files(&dir), ["a.txt", "b.txt", "manifest.json", "timings.json"]);
        drop(o);
        assert_eq!(files(&root), ["out"]);
        let _ = std::fs::remove_dir_all(&root);
    }
}
