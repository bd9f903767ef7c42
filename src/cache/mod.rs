//! The pass cache: each pass's result, with its diagnostics, kept under the
//! hash of everything it reads, so that a build whose inputs a pass has seen
//! before reuses its result instead of running it again.
//!
//! **The key** of a pass is the SHA-256 of: the cache's format, the
//! compiler itself (the hash of its executable, so a rebuilt compiler never
//! reads another's entries), the stage, and the show's IR — every field,
//! the meshes and drawings by the SHA-256 of their bytes — with each source
//! span written as its place in the IR's table of spans and the order of
//! those spans' ends, and every colour left out: no position depends on a
//! colour's value, and the lights of a result read back are made again
//! from the IR ([`crate::goals::recolour`], [`crate::assign::recolour`]),
//! so an edit of colours alone reads every pass back. Every pass is a
//! function of the IR (the earlier
//! passes' results are themselves functions of it), so an equal key means
//! an equal result; the passes are deterministic on any number of threads.
//! An edit that only moves text (a comment, a blank line, a renamed `let`)
//! keeps every key: the entry's spans are read back at their new offsets.
//! A span a pass made itself (not one of the IR's) is kept by its offsets,
//! and such an entry is used only where no offset moved.
//!
//! **Prefixes.** A pass that works through a sequence in order, its
//! state before an item a function of what it read so far (the goals
//! pass's frame loop: [`crate::goals::prefix_reads`]), keeps that state
//! under a [`PrefixKey`]: the hash of those reads alone, keyed as the IR
//! is (colours left out, spans by their place in the table of the spans
//! read so far). An edit of a later item keeps the key, and the pass goes
//! on from the longest state kept ([`Cache::load_prefix`]). Such an entry
//! is sealed with the SHA-256 of its body: one damaged yet decodable would
//! resume a run wrongly.
//!
//! **Where:** in memory (bounded, for `showc watch`, which rebuilds in one
//! process) and in the user's cache folder (`$SHOWC_CACHE_DIR`, else
//! `$XDG_CACHE_HOME/showc`, else `~/.cache/showc`), bounded in size: past
//! the bound, the entries used least recently are removed. An entry is
//! written to a file of its own beside it and renamed into place, so a
//! reader never sees half of one; a file that does not decode is a miss.
//! `--no-cache` turns both off. The cache is never in an output folder.

pub mod build;
pub mod stored;

use std::collections::{HashMap, VecDeque};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::diag::Diagnostics;
use crate::source::spans::{self, Table};
use crate::stage::{Stage, StageOutput};
pub use stored::Stored;

/// The format of the entries; a new one never reads an old one's.
const FORMAT: &[u8] = b"showc-pass-cache 1\n";

/// The bound on the memory layer, bytes.
pub const MEMORY_BYTES: u64 = 1 << 30;

/// The bound on the folder, bytes (`SHOWC_CACHE_MAX_BYTES` sets another).
pub const DISK_BYTES: u64 = 4 << 30;

/// A hash.
pub type Hash = [u8; 32];

/// What the cache makes of a show's IR: the hash every key of a build
/// starts from, and the IR's spans.
#[derive(Clone, Debug)]
pub struct ShowKey {
    /// The IR's hash with every colour left out: the passes' key (no
    /// position depends on a colour; the lights of a result read back are
    /// made again from the IR, [`crate::goals::recolour`]).
    blind: Hash,
    table: Table,
    /// The spans' offsets, hashed: an entry holding a span of its own
    /// is read only where they are the same.
    offsets: Hash,
}

/// How the cache did in a build, stage by stage.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// The stages whose result was read from the cache.
    pub hits: Vec<Stage>,
    /// The stages that ran and whose result was then kept.
    pub misses: Vec<Stage>,
    /// Whether the whole build was read from the cache (its files copied,
    /// no pass read or run: [`build`]).
    pub build: bool,
    /// The item a pass's run resumed from, with the state kept before it
    /// ([`Cache::load_prefix`]; the goals pass: a frame of the timeline).
    pub resumed_at: Option<usize>,
    /// How many such states a run kept ([`Cache::store_prefix`]).
    pub prefixes_kept: usize,
}

/// The pass cache.
pub struct Cache {
    on: bool,
    memory: Mutex<Memory>,
    disk: Option<Disk>,
    stats: Mutex<Stats>,
}

#[derive(Default)]
struct Memory {
    entries: HashMap<Hash, Arc<Vec<u8>>>,
    /// Least recently used first.
    order: VecDeque<Hash>,
    bytes: u64,
    max: u64,
}

struct Disk {
    dir: PathBuf,
    max: u64,
}

/// Writes into a hash.
struct HashWriter(Sha256);

impl std::io::Write for HashWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.update(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Writes into a writer, hashing what it writes (a sealed entry's body).
struct Sealed<'a> {
    w: &'a mut dyn std::io::Write,
    hash: Sha256,
}

impl std::io::Write for Sealed<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.w.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// The compiler's own hash (of its executable), once; `None` when it cannot
/// be read (then nothing is kept on disk: another build of the compiler
/// could not be told apart).
fn compiler() -> Option<Hash> {
    static ID: OnceLock<Option<Hash>> = OnceLock::new();
    *ID.get_or_init(|| {
        let bytes = std::fs::read(std::env::current_exe().ok()?).ok()?;
        Some(Sha256::digest(&bytes).into())
    })
}

fn hex(h: &Hash) -> String {
    h.iter().map(|b| format!("{b:02x}")).collect()
}

impl ShowKey {
    /// The key of `ir`; `None` if it cannot be serialised (then nothing is
    /// cached).
    #[must_use]
    pub fn of(ir: &crate::ir::Show) -> Option<ShowKey> {
        let mut w = HashWriter(Sha256::new());
        w.0.update(FORMAT);
        // Once, colour-blind: builds are keyed by their sources' text too,
        // which holds the colours.
        let (ok, table) = Table::record(|| crate::math::colour_blind(|| ciborium::into_writer(ir, &mut w).is_ok()));
        if !ok {
            return None;
        }
        for (s, e) in table.shape() {
            w.0.update(s.to_le_bytes());
            w.0.update(e.to_le_bytes());
        }
        let mut o = Sha256::new();
        for s in table.spans() {
            o.update(s.start.to_le_bytes());
            o.update(s.end.to_le_bytes());
        }
        Some(ShowKey { blind: w.0.finalize().into(), table, offsets: o.finalize().into() })
    }

    /// The key of `stage` in this show, with `extra` (what the driver gives
    /// the pass besides the IR).
    fn stage(&self, stage: Stage, extra: &[u8]) -> Hash {
        let mut h = Sha256::new();
        h.update(FORMAT);
        h.update(compiler().unwrap_or([0; 32]));
        h.update(stage.name().as_bytes());
        h.update([0]);
        h.update(self.blind);
        h.update(extra);
        h.finalize().into()
    }
}

/// An entry as written.
#[derive(Serialize)]
struct EntryRef<'a, T> {
    value: Option<&'a T>,
    diags: &'a [Stored],
    timings: Vec<&'a str>,
}

/// An entry as read.
#[derive(Deserialize)]
struct Entry<T> {
    value: Option<T>,
    diags: Vec<Stored>,
    timings: Vec<String>,
}

impl Cache {
    /// A cache that keeps nothing (`--no-cache`).
    #[must_use]
    pub fn off() -> Cache {
        Cache { on: false, memory: Mutex::default(), disk: None, stats: Mutex::default() }
    }

    /// A cache in memory only.
    #[must_use]
    pub fn memory() -> Cache {
        Cache {
            on: true,
            memory: Mutex::new(Memory { max: MEMORY_BYTES, ..Memory::default() }),
            disk: None,
            stats: Mutex::default(),
        }
    }

    /// A cache in `dir` (created when first written), its folder bounded
    /// to `max` bytes, and in memory too when `memory` (for a process that
    /// builds again and again, as `showc watch`; a single build would only
    /// hold every entry until it ends).
    #[must_use]
    pub fn with_dir(dir: PathBuf, max: u64, memory: bool) -> Cache {
        let disk = compiler().map(|_| Disk { dir, max });
        let max_memory = if memory { MEMORY_BYTES } else { 0 };
        Cache { disk, memory: Mutex::new(Memory { max: max_memory, ..Memory::default() }), ..Cache::memory() }
    }

    /// The user's cache folder for showc: `$SHOWC_CACHE_DIR`, else
    /// `$XDG_CACHE_HOME/showc`, else `$HOME/.cache/showc`; `None` when none
    /// is set.
    #[must_use]
    pub fn default_dir() -> Option<PathBuf> {
        let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
        var("SHOWC_CACHE_DIR")
            .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("showc")))
            .or_else(|| var("HOME").map(|d| d.join(".cache").join("showc")))
    }

    /// The folder's bound: `SHOWC_CACHE_MAX_BYTES`, else [`DISK_BYTES`].
    #[must_use]
    pub fn default_max() -> u64 {
        std::env::var("SHOWC_CACHE_MAX_BYTES").ok().and_then(|v| v.trim().parse().ok()).unwrap_or(DISK_BYTES)
    }

    /// Whether it keeps anything.
    #[must_use]
    pub fn is_on(&self) -> bool {
        self.on
    }

    /// The folder, if it keeps entries on disk.
    #[must_use]
    pub fn dir(&self) -> Option<&Path> {
        self.disk.as_ref().map(|d| d.dir.as_path())
    }

    /// How it did since [`Cache::take_stats`] was last called.
    #[must_use]
    pub fn stats(&self) -> Stats {
        self.stats.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// How it did since the last call, and starts counting again.
    pub fn take_stats(&self) -> Stats {
        self.stats.lock().map(|mut s| std::mem::take(&mut *s)).unwrap_or_default()
    }

    fn note(&self, stage: Stage, hit: bool) {
        if let Ok(mut s) = self.stats.lock() {
            if hit { s.hits.push(stage) } else { s.misses.push(stage) }
        }
    }

    /// The result of `stage` for `show` (with `extra`), if kept.
    pub fn load<T: DeserializeOwned>(&self, show: &ShowKey, stage: Stage, extra: &[u8]) -> Option<StageOutput<T>> {
        if !self.on {
            return None;
        }
        let start = Instant::now();
        let key = show.stage(stage, extra);
        let bytes = self.memory_get(&key).or_else(|| self.disk_get(&key))?;
        let mut out = decode::<T>(&bytes, &key, show)?;
        self.memory_put(key, Arc::clone(&bytes));
        self.note(stage, true);
        // A read takes this long; the pass's own parts took no time.
        if let Some(first) = out.timings.first_mut() {
            first.1 = start.elapsed().as_secs_f64();
        }
        Some(out)
    }

    /// Keeps `out` as the result of `stage` for `show` (with `extra`);
    /// nothing when a diagnostic cannot be kept exactly.
    pub fn store<T: Serialize>(&self, show: &ShowKey, stage: Stage, extra: &[u8], out: &StageOutput<T>) {
        if !self.on {
            return;
        }
        let Some(diags) = out
            .diagnostics
            .iter_full()
            .map(|(d, f, flight)| Stored::of(d.as_ref(), f, flight))
            .collect::<Option<Vec<_>>>()
        else {
            return;
        };
        let key = show.stage(stage, extra);
        let entry =
            EntryRef { value: out.value.as_ref(), diags: &diags, timings: out.timings.iter().map(|t| t.0).collect() };
        self.put(&key, &show.table, show.offsets, &entry, false, true);
        self.note(stage, false);
    }

    /// The state a pass kept under `key` ([`Cache::store_prefix`]), if
    /// kept, read whole, with its spans at their places in this show and
    /// found `valid`; else a miss.
    pub fn load_prefix<T: DeserializeOwned>(&self, key: &PrefixKey, valid: impl FnOnce(&T) -> bool) -> Option<T> {
        if !self.on {
            return None;
        }
        let bytes = self.memory_get(&key.key).or_else(|| self.disk_get(&key.key))?;
        let body = body_of(&bytes, &key.key, &key.offsets)?;
        // Sealed: a state that decodes yet was damaged would resume a run
        // wrongly, where a damaged result of a whole pass rarely decodes.
        let (body, seal) = body.split_at_checked(body.len().checked_sub(32)?)?;
        if Sha256::digest(body).as_slice() != seal {
            return None;
        }
        let (value, ok) = key.table.reading(|| ciborium::from_reader::<T, _>(body).ok());
        let value = value.filter(|v| ok && valid(v))?;
        if self.disk.is_none() {
            self.memory_put(key.key, Arc::clone(&bytes));
        }
        if let Ok(mut s) = self.stats.lock() {
            s.resumed_at = Some(key.at);
        }
        Some(value)
    }

    /// Keeps `value`, a pass's state before item [`PrefixKey::at`], under
    /// `key`.
    pub fn store_prefix<T: Serialize>(&self, key: &PrefixKey, value: &T) {
        if !self.on {
            return;
        }
        // On disk only where there is a disk: a show's states are large
        // (every earlier keyframe's points), and in watch's memory they
        // would push out the passes' results a colour-only edit reads.
        self.put(&key.key, &key.table, key.offsets, value, true, self.disk.is_none());
        if let Ok(mut s) = self.stats.lock() {
            s.prefixes_kept += 1;
        }
    }

    /// Writes `value` under `key`, its spans by their places in `table`
    /// (the header saying `offsets` when a span outside it was written),
    /// followed by the SHA-256 of the body when `seal`; in memory too when
    /// `memory` (and the memory layer is on).
    fn put<T: Serialize>(&self, key: &Hash, table: &Table, offsets: Hash, value: &T, seal: bool, memory: bool) {
        let head = |w: &mut dyn std::io::Write| -> std::io::Result<()> {
            w.write_all(FORMAT)?;
            w.write_all(key)?;
            // Where the offsets' hash goes, once the body has said whether
            // it holds a span of its own.
            w.write_all(&[0; 32])
        };
        let exact = |other: bool| if other { offsets } else { [0; 32] };
        if memory && self.memory_max() > 0 {
            let mut bytes = Vec::new();
            if head(&mut bytes).is_err() {
                return;
            }
            let (ok, other) = table.writing(|| ciborium::into_writer(value, &mut bytes).is_ok());
            if !ok {
                return;
            }
            bytes[FORMAT.len() + 32..FORMAT.len() + 64].copy_from_slice(&exact(other));
            if seal {
                let digest = Sha256::digest(&bytes[FORMAT.len() + 64..]);
                bytes.extend_from_slice(&digest);
            }
            let bytes = Arc::new(bytes);
            self.disk_put(key, |w| w.write_all(&bytes).ok().map(|()| None));
            self.memory_put(*key, bytes);
        } else {
            // Straight into the file: an entry is never held whole in memory.
            self.disk_put(key, |w| {
                head(w).ok()?;
                let mut sealed = Sealed { w, hash: Sha256::new() };
                let (ok, other) = table.writing(|| ciborium::into_writer(value, &mut sealed).is_ok());
                if seal {
                    sealed.w.write_all(&sealed.hash.finalize()).ok()?;
                }
                ok.then(|| Some(exact(other)))
            });
        }
    }

    fn memory_max(&self) -> u64 {
        self.memory.lock().map_or(0, |m| m.max)
    }

    fn memory_get(&self, key: &Hash) -> Option<Arc<Vec<u8>>> {
        let m = self.memory.lock().ok()?;
        m.entries.get(key).cloned()
    }

    fn memory_put(&self, key: Hash, bytes: Arc<Vec<u8>>) {
        let Ok(mut m) = self.memory.lock() else { return };
        let size = bytes.len() as u64;
        if size > m.max {
            return;
        }
        if let Some(old) = m.entries.insert(key, bytes) {
            m.bytes -= old.len() as u64;
        }
        m.bytes += size;
        m.order.retain(|k| k != &key);
        m.order.push_back(key);
        while m.bytes > m.max {
            let Some(k) = m.order.pop_front() else { break };
            if let Some(old) = m.entries.remove(&k) {
                m.bytes -= old.len() as u64;
            }
        }
    }

    fn disk_get(&self, key: &Hash) -> Option<Arc<Vec<u8>>> {
        let d = self.disk.as_ref()?;
        let path = d.path(key);
        let bytes = std::fs::read(&path).ok()?;
        // Used now: the last to be removed when the folder is over its bound.
        if let Ok(f) = std::fs::File::options().write(true).open(&path) {
            let _ = f.set_modified(std::time::SystemTime::now());
        }
        Some(Arc::new(bytes))
    }

    /// Writes an entry with `write` into a file beside its place (`write`
    /// gives `None` when it failed, else the offsets' hash to put in the
    /// header, if it has one), and renames it into place.
    fn disk_put(&self, key: &Hash, write: impl FnOnce(&mut dyn std::io::Write) -> Option<Option<Hash>>) {
        use std::io::{Seek, SeekFrom};
        let Some(d) = self.disk.as_ref() else { return };
        let path = d.path(key);
        let Some(folder) = path.parent() else { return };
        if std::fs::create_dir_all(folder).is_err() {
            return;
        }
        let tmp = folder.join(format!(".{}.{}.tmp", hex(key), std::process::id()));
        let written = std::fs::File::create(&tmp).ok().and_then(|f| {
            let mut w = std::io::BufWriter::new(f);
            let exact = write(&mut w)?;
            let mut f = w.into_inner().ok()?;
            if let Some(h) = exact {
                f.seek(SeekFrom::Start(FORMAT.len() as u64 + 32)).ok()?;
                f.write_all(&h).ok()?;
            }
            Some(())
        });
        if written.is_none() || std::fs::rename(&tmp, &path).is_err() {
            let _ = std::fs::remove_file(&tmp);
            return;
        }
        d.bound();
    }
}

impl Disk {
    fn path(&self, key: &Hash) -> PathBuf {
        let h = hex(key);
        self.dir.join("passes").join(&h[..2]).join(format!("{h}.cbor"))
    }

    /// Removes the entries used least recently until the folder is within
    /// its bound (only entries: files the cache wrote, the passes'
    /// `passes/*/*.cbor` and the builds' `builds/*/*.build`).
    fn bound(&self) {
        let mut files: Vec<(std::time::SystemTime, u64, PathBuf)> = vec![];
        for (folder, ext) in [("passes", "cbor"), ("builds", "build")] {
            let Ok(dirs) = std::fs::read_dir(self.dir.join(folder)) else { continue };
            for sub in dirs.flatten() {
                let Ok(entries) = std::fs::read_dir(sub.path()) else { continue };
                for e in entries.flatten() {
                    let p = e.path();
                    if p.extension().is_none_or(|x| x != ext) {
                        continue;
                    }
                    if let Ok(m) = e.metadata() {
                        files.push((m.modified().unwrap_or(std::time::UNIX_EPOCH), m.len(), p));
                    }
                }
            }
        }
        let mut total: u64 = files.iter().map(|f| f.1).sum();
        files.sort();
        for (_, size, p) in files {
            if total <= self.max {
                break;
            }
            if std::fs::remove_file(&p).is_ok() {
                total -= size;
            }
        }
    }
}

/// An entry's result, if the bytes are one for `key` and its spans can be
/// read in `show`.
fn decode<T: DeserializeOwned>(bytes: &[u8], key: &Hash, show: &ShowKey) -> Option<StageOutput<T>> {
    let body = body_of(bytes, key, &show.offsets)?;
    let (entry, ok) = show.table.reading(|| ciborium::from_reader::<Entry<T>, _>(body).ok());
    let entry = entry.filter(|_| ok)?;
    let mut diagnostics = Diagnostics::default();
    for d in entry.diags {
        let (fixes, flight) = (d.suggestions(), d.flight());
        diagnostics.push_as(Box::new(d), fixes, flight);
    }
    let timings = entry.timings.iter().map(|t| (crate::text::intern(t), 0.0)).collect();
    Some(StageOutput { value: entry.value, diagnostics, timings })
}

/// The body of an entry, if the bytes are one for `key` whose spans can be
/// read where the spans' offsets hash to `offsets`.
fn body_of<'a>(bytes: &'a [u8], key: &Hash, offsets: &Hash) -> Option<&'a [u8]> {
    let rest = bytes.strip_prefix(FORMAT)?;
    let (k, rest) = rest.split_at_checked(32)?;
    let (exact, body) = rest.split_at_checked(32)?;
    (k == key && (exact == [0; 32] || exact == offsets)).then_some(body)
}

/// The key of the state a pass has reached before item [`PrefixKey::at`]
/// of a sequence it works through in order (the goals pass: before a frame
/// of the timeline), when that state is a function of what the pass read
/// so far: a head (its settings) and the items before it. The key is the
/// SHA-256 of the cache's format, the compiler, the stage, and those reads
/// as the show's key has them (every colour left out, each span by its
/// place in the table of the spans read so far, with the order of their
/// ends): an edit of a later item, or one that only moves text, keeps it.
#[derive(Clone, Debug)]
pub struct PrefixKey {
    at: usize,
    key: Hash,
    /// The spans read before the item, in order.
    table: Table,
    /// Their offsets, hashed (for a state holding a span of its own).
    offsets: Hash,
}

impl PrefixKey {
    /// The item the state is the one before.
    #[must_use]
    pub fn at(&self) -> usize {
        self.at
    }

    /// The keys of `stage`'s state before each item of `at` (increasing,
    /// at most `items.len()`), for a pass that reads `head` and then
    /// `items` in order; none when they cannot be serialised.
    #[must_use]
    pub fn all<H: Serialize, I: Serialize>(stage: Stage, head: &H, items: &[I], at: &[usize]) -> Vec<PrefixKey> {
        let mut w = HashWriter(Sha256::new());
        w.0.update(FORMAT);
        w.0.update(compiler().unwrap_or([0; 32]));
        w.0.update(b"prefix ");
        w.0.update(stage.name().as_bytes());
        w.0.update([0]);
        // Each boundary's hash of the reads before it, and how many spans
        // they held.
        let mut marks: Vec<(usize, Sha256, usize)> = vec![];
        let (ok, table) = Table::record(|| {
            crate::math::colour_blind(|| {
                if ciborium::into_writer(head, &mut w).is_err() {
                    return false;
                }
                let mut next = at.iter().copied().peekable();
                for (i, item) in items.iter().enumerate() {
                    while let Some(j) = next.next_if(|&j| j <= i) {
                        if j == i {
                            marks.push((i, w.0.clone(), spans::recorded()));
                        }
                    }
                    if ciborium::into_writer(item, &mut w).is_err() {
                        return false;
                    }
                }
                if next.any(|j| j == items.len()) {
                    marks.push((items.len(), w.0.clone(), spans::recorded()));
                }
                true
            })
        });
        if !ok {
            return vec![];
        }
        marks
            .into_iter()
            .map(|(at, mut h, n)| {
                let table = table.prefix(n);
                for (s, e) in table.shape() {
                    h.update(s.to_le_bytes());
                    h.update(e.to_le_bytes());
                }
                let mut o = Sha256::new();
                for s in table.spans() {
                    o.update(s.start.to_le_bytes());
                    o.update(s.end.to_le_bytes());
                }
                PrefixKey { at, key: h.finalize().into(), table, offsets: o.finalize().into() }
            })
            .collect()
    }
}
