//! Writing a build's outputs safely: everything goes to a temporary folder
//! beside the target and is renamed into place only when complete, so an
//! input error, a crash or an interruption leaves the previous outputs as
//! they were. `manifest.json` lists every file with its SHA-256.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::driver::DriverError;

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

fn werr(p: &Path, e: &std::io::Error) -> DriverError {
    DriverError::Write { path: p.to_string_lossy().into_owned(), reason: e.to_string() }
}

#[derive(Serialize)]
struct Manifest<'a> {
    generator: &'a str,
    version: &'a str,
    files: BTreeMap<&'a str, String>,
}

/// Whether `dir` may be replaced: missing, or a folder with showc's manifest
/// (DESIGN.md: any other existing folder is refused, an empty one too).
///
/// # Errors
/// The path is a file, or a folder that showc did not write.
pub fn check_target(dir: &Path) -> Result<(), DriverError> {
    match std::fs::metadata(dir) {
        Err(_) => Ok(()),
        Ok(m) if !m.is_dir() => Err(DriverError::OutputNotDir { path: dir.to_string_lossy().into_owned() }),
        Ok(_) => {
            if is_showc_manifest(&dir.join("manifest.json")) {
                Ok(())
            } else {
                Err(DriverError::OutputExists { path: dir.to_string_lossy().into_owned() })
            }
        }
    }
}

fn is_showc_manifest(path: &Path) -> bool {
    let Ok(bytes) = std::fs::read(path) else {
        return false;
    };
    serde_json::from_slice::<serde_json::Value>(&bytes)
        .ok()
        .and_then(|v| v.get("generator").and_then(|g| g.as_str()).map(|g| g == "showc"))
        .unwrap_or(false)
}

impl Outputs {
    /// Starts the outputs of a build into `dir`: checks the target and
    /// makes the temporary folder beside it.
    ///
    /// # Errors
    /// The target is refused (see [`check_target`]) or the temporary
    /// folder cannot be made.
    pub fn new(dir: &Path) -> Result<Outputs, DriverError> {
        check_target(dir)?;
        let parent =
            dir.parent().filter(|p| !p.as_os_str().is_empty()).map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        std::fs::create_dir_all(&parent).map_err(|e| werr(&parent, &e))?;
        let name = dir.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
        let tmp = parent.join(format!(".{name}.showc-tmp-{}", std::process::id()));
        if tmp.exists() {
            let _ = std::fs::remove_dir_all(&tmp);
        }
        std::fs::create_dir(&tmp).map_err(|e| werr(&tmp, &e))?;
        // Where the previous build is moved aside while the new one is
        // renamed into place.
        let old = parent.join(format!(".{name}.showc-old-{}", std::process::id()));
        Ok(Outputs { dir: dir.to_path_buf(), tmp, old, hashes: BTreeMap::new(), timings: vec![], committed: false })
    }

    /// Writes a file (listed in the manifest).
    ///
    /// # Errors
    /// The write fails.
    pub fn add(&mut self, name: &str, bytes: &[u8]) -> Result<(), DriverError> {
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
    ) -> Result<(), DriverError> {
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
    /// place, replacing what was there.
    ///
    /// # Errors
    /// The target is refused (see [`check_target`]: it changed since) or a
    /// write fails; the previous contents are then untouched.
    pub fn commit(mut self) -> Result<(), DriverError> {
        let (dir, tmp, old) = (self.dir.clone(), self.tmp.clone(), self.old.clone());
        check_target(&dir)?;
        self.write_manifest()?;
        // Swap: the old folder is moved aside first so that the new one
        // appears in one rename.
        let had_old = dir.exists();
        if had_old {
            std::fs::rename(&dir, &old).map_err(|e| werr(&dir, &e))?;
        }
        if let Err(e) = std::fs::rename(&tmp, &dir) {
            if had_old {
                let _ = std::fs::rename(&old, &dir);
            }
            return Err(werr(&dir, &e));
        }
        self.committed = true;
        if had_old {
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    }

    fn write_manifest(&self) -> Result<(), DriverError> {
        let manifest = Manifest {
            generator: "showc",
            version: env!("CARGO_PKG_VERSION"),
            files: self.hashes.iter().map(|(n, h)| (n.as_str(), h.clone())).collect(),
        };
        let p = self.tmp.join("manifest.json");
        let mut m = serde_json::to_vec_pretty(&manifest)
            .map_err(|e| DriverError::Write { path: p.to_string_lossy().into_owned(), reason: e.to_string() })?;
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
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Outputs;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("showc-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn streamed_files_are_hashed_as_written_and_appear_on_commit() {
        let root = scratch("commit");
        let dir = root.join("out");
        let mut o = Outputs::new(&dir).unwrap();
        o.add("a.txt", b"hello").unwrap();
        o.add_with("b.csv", |w| (0..1000).try_for_each(|i| writeln!(w, "{i}"))).unwrap();
        assert!(!dir.exists(), "nothing in place before the commit");
        o.commit().unwrap();
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
        for name in ["a.txt", "b.csv"] {
            let bytes = std::fs::read(dir.join(name)).unwrap();
            assert_eq!(manifest["files"][name], crate::lower::sha256_hex(&bytes).as_str());
        }
        let left: Vec<_> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, vec![std::ffi::OsString::from("out")], "no temporary folder left");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn outputs_dropped_without_a_commit_leave_the_previous_build() {
        let root = scratch("drop");
        let dir = root.join("out");
        let mut first = Outputs::new(&dir).unwrap();
        first.add("a.txt", b"first").unwrap();
        first.commit().unwrap();
        let mut second = Outputs::new(&dir).unwrap();
        second.add("a.txt", b"second").unwrap();
        drop(second);
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"first");
        let left = std::fs::read_dir(&root).unwrap().count();
        assert_eq!(left, 1, "the temporary folder is removed");
        let _ = std::fs::remove_dir_all(&root);
    }
}
