//! Writing a build's outputs safely: everything goes to a temporary folder
//! beside the target and is renamed into place only when complete, so an
//! input error, a crash or an interruption leaves the previous outputs as
//! they were. `manifest.json` lists every file with its SHA-256.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::driver::DriverError;
use crate::lower::sha256_hex;

/// The files of one build, by name, before they are written.
#[derive(Default)]
pub struct Outputs {
    files: BTreeMap<String, Vec<u8>>,
    timings: Vec<(String, f64)>,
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
    /// Adds a file (listed in the manifest).
    pub fn add(&mut self, name: &str, bytes: Vec<u8>) {
        self.files.insert(name.to_string(), bytes);
    }

    /// Records a pass's time for `timings.json`.
    pub fn timing(&mut self, pass: &str, seconds: f64) {
        self.timings.push((pass.to_string(), seconds));
    }

    /// The names of the files added so far.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.files.keys().map(String::as_str)
    }

    /// Writes everything into `dir`, replacing what was there.
    ///
    /// # Errors
    /// The target is refused (see [`check_target`]) or a write fails; the
    /// previous contents are then untouched.
    pub fn commit(self, dir: &Path) -> Result<(), DriverError> {
        check_target(dir)?;
        let parent =
            dir.parent().filter(|p| !p.as_os_str().is_empty()).map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let werr = |p: &Path, e: &std::io::Error| DriverError::Write {
            path: p.to_string_lossy().into_owned(),
            reason: e.to_string(),
        };
        std::fs::create_dir_all(&parent).map_err(|e| werr(&parent, &e))?;
        let name = dir.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
        let tmp = parent.join(format!(".{name}.showc-tmp-{}", std::process::id()));
        if tmp.exists() {
            let _ = std::fs::remove_dir_all(&tmp);
        }
        std::fs::create_dir(&tmp).map_err(|e| werr(&tmp, &e))?;
        let result = self.write_into(&tmp);
        if let Err(e) = result {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(e);
        }
        // Swap: the old folder is moved aside first so that the new one
        // appears in one rename.
        let old = parent.join(format!(".{name}.showc-old-{}", std::process::id()));
        let had_old = dir.exists();
        if had_old {
            std::fs::rename(dir, &old).map_err(|e| {
                let _ = std::fs::remove_dir_all(&tmp);
                werr(dir, &e)
            })?;
        }
        if let Err(e) = std::fs::rename(&tmp, dir) {
            if had_old {
                let _ = std::fs::rename(&old, dir);
            }
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(werr(dir, &e));
        }
        if had_old {
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    }

    fn write_into(&self, tmp: &Path) -> Result<(), DriverError> {
        let werr = |p: &Path, e: &std::io::Error| DriverError::Write {
            path: p.to_string_lossy().into_owned(),
            reason: e.to_string(),
        };
        for (name, bytes) in &self.files {
            let p = tmp.join(name);
            std::fs::write(&p, bytes).map_err(|e| werr(&p, &e))?;
        }
        let manifest = Manifest {
            generator: "showc",
            version: env!("CARGO_PKG_VERSION"),
            files: self.files.iter().map(|(n, b)| (n.as_str(), sha256_hex(b))).collect(),
        };
        let p = tmp.join("manifest.json");
        let mut m = serde_json::to_vec_pretty(&manifest)
            .map_err(|e| DriverError::Write { path: p.to_string_lossy().into_owned(), reason: e.to_string() })?;
        m.push(b'\n');
        std::fs::write(&p, m).map_err(|e| werr(&p, &e))?;
        let timings: BTreeMap<&str, f64> = self.timings.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let p = tmp.join("timings.json");
        let mut t = serde_json::to_vec_pretty(&timings).unwrap_or_default();
        t.push(b'\n');
        std::fs::write(&p, t).map_err(|e| werr(&p, &e))?;
        Ok(())
    }
}
