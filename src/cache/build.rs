//! Whole builds kept: the files a build wrote and what its passes said, so
//! that a build of the same text, with the same compiler and options, is
//! one copy of its files instead of a read of every pass's result and a
//! write of every output.
//!
//! **The key** is the SHA-256 of the cache's format, the compiler, the
//! show's IR (its [`ShowKey`]), the name and text of every source file the
//! compilation read (reports quote them, with their lines), and the
//! options that shape the outputs (the files asked for, `--allow-unsafe`,
//! the tables' samples, the memory budget). Every output is a function of
//! these (the outputs are deterministic), so a hit writes what the build
//! would have written, byte for byte; `timings.json` and the manifest are
//! made anew by the output folder.
//!
//! **An entry** is one file: the format and key, the length of a CBOR
//! record (the passes' diagnostics, from the first the passes made, the
//! stages as recorded, the timings' names, the files withheld and each
//! file's name and length), the record, then each file's bytes in turn. It
//! is written by copying the files of the committed folder, and read by
//! copying them into the next one: never whole in memory. Entries live on
//! disk only, beside the passes' (`builds/`), under the same bound.

use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::{Cache, Hash, ShowKey, Stored, hex};
use crate::diag::Diagnostics;
use crate::source::SourceMap;
use crate::stage::{Record, Stage};

/// The format of build entries.
const FORMAT: &[u8] = b"showc-build-cache 1\n";

/// The key of a whole build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BuildKey(Hash);

impl BuildKey {
    /// The key of a build of `show` from `sources`, with `options` (the
    /// bytes of every option that shapes an output).
    #[must_use]
    pub fn of(show: &ShowKey, sources: &SourceMap, options: &[u8]) -> BuildKey {
        let mut h = Sha256::new();
        h.update(FORMAT);
        h.update(super::compiler().unwrap_or([0; 32]));
        h.update(show.blind);
        h.update(show.offsets);
        for (_, f) in sources.files() {
            for part in [f.name.as_bytes(), f.text.as_bytes()] {
                h.update((part.len() as u64).to_le_bytes());
                h.update(part);
            }
        }
        h.update((options.len() as u64).to_le_bytes());
        h.update(options);
        BuildKey(h.finalize().into())
    }
}

/// The record at the head of an entry, as written.
#[derive(Serialize)]
struct RecordRef<'a> {
    diags: &'a [Stored],
    stages: &'a Record,
    timings: Vec<&'a str>,
    withheld: &'a [String],
    files: &'a [(String, u64)],
}

/// The record at the head of an entry, as read.
#[derive(Deserialize)]
struct RecordOwned {
    diags: Vec<Stored>,
    stages: Record,
    timings: Vec<String>,
    withheld: Vec<String>,
    files: Vec<(String, u64)>,
}

/// What a build's passes left, to keep beside its files.
pub struct Said<'a> {
    /// The compilation's diagnostics; those from `from` on are the
    /// passes' (and what the driver said of them).
    pub diags: &'a Diagnostics,
    /// The first of the passes' diagnostics.
    pub from: usize,
    /// The stages as recorded.
    pub stages: &'a Record,
    /// The timings' names, in order.
    pub timings: Vec<&'a str>,
    /// The files not written (the show fails a check).
    pub withheld: &'a [String],
}

/// A build read back: what its passes said, and its files to copy.
pub struct Replay {
    /// The passes' diagnostics, in order.
    pub diags: Diagnostics,
    /// The stages as recorded.
    pub stages: Record,
    /// The timings' names, in order (their times are the read's).
    pub timings: Vec<&'static str>,
    /// The files not written.
    pub withheld: Vec<String>,
    files: Vec<(String, u64)>,
    body: BufReader<std::fs::File>,
}

impl Replay {
    /// The files' names, in the order they were written.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.files.iter().map(|f| f.0.as_str())
    }

    /// Gives each file to `put` in turn: its name, its length and a reader
    /// of its bytes (which `put` must read to the end); the first error
    /// stops it.
    ///
    /// # Errors
    /// `put`'s error.
    pub fn copy_each<E>(mut self, mut put: impl FnMut(&str, u64, &mut dyn Read) -> Result<(), E>) -> Result<(), E> {
        for (name, len) in &self.files {
            put(name, *len, &mut (&mut self.body).take(*len))?;
        }
        Ok(())
    }
}

impl Cache {
    fn build_path(&self, key: &BuildKey) -> Option<std::path::PathBuf> {
        let d = self.disk.as_ref()?;
        let h = hex(&key.0);
        Some(d.dir.join("builds").join(&h[..2]).join(format!("{h}.build")))
    }

    /// The build kept under `key`, if there is one (and the cache is on).
    #[must_use]
    pub fn load_build(&self, key: &BuildKey) -> Option<Replay> {
        if !self.on {
            return None;
        }
        let path = self.build_path(key)?;
        let mut body = BufReader::new(std::fs::File::open(&path).ok()?);
        let mut head = vec![0; FORMAT.len() + 32 + 8];
        body.read_exact(&mut head).ok()?;
        let rest = head.strip_prefix(FORMAT)?;
        let (k, len) = rest.split_at_checked(32)?;
        if k != key.0 {
            return None;
        }
        let len = u64::from_le_bytes(len.try_into().ok()?);
        let mut record = vec![0; usize::try_from(len).ok()?];
        body.read_exact(&mut record).ok()?;
        let r: RecordOwned = ciborium::from_reader(record.as_slice()).ok()?;
        // Each file a plain name of the folder (never a path out of it, nor
        // a file the folder makes itself), and all of them there: any other
        // entry is a miss.
        if !r.files.iter().all(|(name, _)| plain_name(name)) {
            return None;
        }
        let size = std::fs::metadata(&path).ok()?.len();
        let files_len: u64 = r.files.iter().map(|f| f.1).sum();
        if size != head.len() as u64 + len + files_len {
            return None;
        }
        // Used now: the last to be removed when the folder is over its bound.
        if let Ok(f) = std::fs::File::options().write(true).open(&path) {
            let _ = f.set_modified(std::time::SystemTime::now());
        }
        let mut diags = Diagnostics::default();
        for d in r.diags {
            let (fixes, flight) = (d.suggestions(), d.flight());
            diags.push_as(Box::new(d), fixes, flight);
        }
        if let Ok(mut s) = self.stats.lock() {
            s.build = true;
            // Every pass the build ran, reused (the viewpoint is the goals
            // pass's, as when each pass is read).
            s.hits = r.stages.run().into_iter().filter(|&st| st > Stage::Lower && st != Stage::Viewpoint).collect();
        }
        Some(Replay {
            diags,
            stages: r.stages,
            timings: r.timings.iter().map(|t| crate::text::intern(t)).collect(),
            withheld: r.withheld,
            files: r.files,
            body,
        })
    }

    /// Keeps the build: what `said` holds, and the files `names` of the
    /// folder `dir` (just committed), copied. Nothing when the cache is off
    /// or on no disk, or when a diagnostic cannot be kept exactly.
    pub fn store_build(&self, key: &BuildKey, said: &Said<'_>, dir: &Path, names: &[String]) {
        if !self.on {
            return;
        }
        let (Some(d), Some(path)) = (self.disk.as_ref(), self.build_path(key)) else { return };
        let Some(diags) = said
            .diags
            .iter_full()
            .skip(said.from)
            .map(|(d, f, flight)| Stored::of(d.as_ref(), f, flight))
            .collect::<Option<Vec<_>>>()
        else {
            return;
        };
        let Some(files) = names
            .iter()
            .map(|n| Some((n.clone(), std::fs::metadata(dir.join(n)).ok()?.len())))
            .collect::<Option<Vec<_>>>()
        else {
            return;
        };
        let record = RecordRef {
            diags: &diags,
            stages: said.stages,
            timings: said.timings.clone(),
            withheld: said.withheld,
            files: &files,
        };
        let mut head = Vec::new();
        if ciborium::into_writer(&record, &mut head).is_err() {
            return;
        }
        let Some(folder) = path.parent() else { return };
        if std::fs::create_dir_all(folder).is_err() {
            return;
        }
        let tmp = folder.join(format!(".{}.{}.tmp", hex(&key.0), std::process::id()));
        let written = (|| -> std::io::Result<()> {
            let mut w = BufWriter::new(std::fs::File::create(&tmp)?);
            w.write_all(FORMAT)?;
            w.write_all(&key.0)?;
            w.write_all(&(head.len() as u64).to_le_bytes())?;
            w.write_all(&head)?;
            for (name, len) in &files {
                let n = std::io::copy(&mut std::fs::File::open(dir.join(name))?, &mut w)?;
                if n != *len {
                    return Err(std::io::Error::other("a file changed while it was kept"));
                }
            }
            w.flush()
        })();
        if written.is_err() || std::fs::rename(&tmp, &path).is_err() {
            let _ = std::fs::remove_file(&tmp);
            return;
        }
        d.bound();
    }
}

/// Whether `name` is a file of an output folder a build writes: a plain
/// name (no folder, not hidden), not the manifest or the timings.
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && !name.contains(['/', '\\', '\0'])
        && std::path::Path::new(name).file_name().is_some_and(|f| f == name)
        && name != "manifest.json"
        && name != "timings.json"
}

#[cfg(test)]
mod tests {
    use super::plain_name;

    #[test]
    fn only_plain_names_of_the_folder_are_copied() {
        for ok in ["show.skyc", "report.html", "trajectories.csv", "show-part2.skyc"] {
            assert!(plain_name(ok), "{ok}");
        }
        for bad in ["", "..", ".hidden", "../x", "a/b", "/etc/passwd", "a\\b", "manifest.json", "timings.json"] {
            assert!(!plain_name(bad), "{bad}");
        }
    }
}
