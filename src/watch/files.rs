//! Which of the files a build read have changed since: polled, not
//! notified. Each file is looked at every poll (its size, modification
//! time and inode, a `stat`), and read and hashed only when those changed,
//! so that a `touch`, or a save of the same bytes, rebuilds nothing, and a
//! change that keeps the size and the time (a copy with `cp -p`) is still
//! seen when the inode changed (an editor's save by rename). A file whose
//! time is less than two seconds old is hashed at every poll, as two saves
//! within one tick of the file system's clock leave the same time.
//!
//! Polling rather than the operating system's notifications: a build reads
//! a handful of files (the show, its imports, meshes and drawings), a
//! `stat` of each a few times a second costs nothing, and it behaves the
//! same on every system and file system (network folders, containers, an
//! editor that saves by writing a new file and renaming it over the old),
//! with no dependency.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::stamp::Stamp;

/// A file as last seen: `None` when it was missing (or unreadable).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Seen {
    stamp: Option<Stamp>,
    hash: Option<[u8; 32]>,
}

fn hash(path: &Path) -> Option<[u8; 32]> {
    let mut f = std::fs::File::open(path).ok()?;
    let mut h = Sha256::new();
    std::io::copy(&mut f, &mut h).ok()?;
    Some(h.finalize().into())
}

fn look(path: &Path) -> Seen {
    let stamp = Stamp::of(path);
    let hash = stamp.as_ref().and_then(|_| hash(path));
    Seen { stamp, hash }
}

/// The files watched and how each was last seen.
#[derive(Debug, Default)]
pub struct Watched {
    files: BTreeMap<PathBuf, Seen>,
}

impl Watched {
    /// Watches exactly `paths` from now on: a file already watched keeps
    /// how it was last seen; a new one is looked at now.
    pub fn set(&mut self, paths: &[PathBuf]) {
        let mut next = BTreeMap::new();
        for p in paths {
            let seen = self.files.remove(p).unwrap_or_else(|| look(p));
            next.insert(p.clone(), seen);
        }
        self.files = next;
    }

    /// [`Watched::set`], returning the files new to the set that were
    /// modified at `since` or after: what a build that started at `since`
    /// may have read before an edit. A file missing now is not among them
    /// (a mesh the show names that is not there yet: the build said so,
    /// and its appearance is a change the next poll sees), so a show that
    /// names a missing file is not built again and again.
    pub fn set_since(&mut self, paths: &[PathBuf], since: std::time::SystemTime) -> Vec<PathBuf> {
        let new: Vec<PathBuf> = paths.iter().filter(|p| !self.files.contains_key(*p)).cloned().collect();
        self.set(paths);
        // The file system's clock is coarse: a tick's margin.
        let since = since.checked_sub(std::time::Duration::from_millis(20)).unwrap_or(since);
        new.into_iter()
            .filter(|p| {
                self.files
                    .get(p)
                    .and_then(|s| s.stamp.as_ref())
                    .is_some_and(|s| s.modified().is_none_or(|m| m >= since))
            })
            .collect()
    }

    /// The files watched.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.files.keys().map(PathBuf::as_path)
    }

    /// The files whose content changed (or that appeared or went) since
    /// they were last seen; each is then seen as it is now.
    pub fn changed(&mut self) -> Vec<PathBuf> {
        let mut out = vec![];
        for (p, seen) in &mut self.files {
            let now = Stamp::of(p);
            // A file's time has the clock's coarse granularity: one written
            // twice within a tick, keeping its size, keeps its stamp. So a
            // file changed in the last two seconds is hashed anyway.
            let recent = now.as_ref().is_some_and(|s| s.recent(2));
            if now == seen.stamp && !recent {
                continue;
            }
            let h = now.as_ref().and_then(|_| hash(p));
            if h != seen.hash {
                out.push(p.clone());
            }
            *seen = Seen { stamp: now, hash: h };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_content_change_is_seen_once_and_a_touch_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.show");
        let b = dir.path().join("b.obj");
        std::fs::write(&a, "one").unwrap();
        let mut w = Watched::default();
        w.set(&[a.clone(), b.clone()]);
        assert!(w.changed().is_empty());
        // The same bytes written again (a new time): no change.
        std::fs::write(&a, "one").unwrap();
        let f = std::fs::File::options().write(true).open(&a).unwrap();
        f.set_modified(std::time::SystemTime::now() + std::time::Duration::from_secs(5)).unwrap();
        assert!(w.changed().is_empty());
        // New bytes of the same size, with the old time put back.
        let before = std::fs::metadata(&a).unwrap().modified().unwrap();
        std::fs::write(&a, "two").unwrap();
        let f = std::fs::File::options().write(true).open(&a).unwrap();
        f.set_modified(before).unwrap();
        // The same size and time: seen by the inode only if the save made a
        // new file; written in place it is the same file, so give it a new
        // time as any editor's save does.
        f.set_modified(before + std::time::Duration::from_secs(1)).unwrap();
        assert_eq!(w.changed(), vec![a.clone()]);
        assert!(w.changed().is_empty());
        // A file that appears, and one that goes.
        std::fs::write(&b, "v 0 0 0").unwrap();
        assert_eq!(w.changed(), vec![b.clone()]);
        std::fs::remove_file(&b).unwrap();
        assert_eq!(w.changed(), vec![b.clone()]);
        // Saved by rename (a new inode), same size and time.
        let tmp = dir.path().join(".a.tmp");
        std::fs::write(&tmp, "six").unwrap();
        let f = std::fs::File::options().write(true).open(&tmp).unwrap();
        f.set_modified(before + std::time::Duration::from_secs(1)).unwrap();
        std::fs::rename(&tmp, &a).unwrap();
        assert_eq!(w.changed(), vec![a.clone()]);
    }

    #[test]
    fn a_new_file_written_since_a_build_started_is_said() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.show"), dir.path().join("b.show"));
        std::fs::write(&a, "a").unwrap();
        std::fs::write(&b, "b").unwrap();
        let old = std::time::SystemTime::now() - std::time::Duration::from_secs(60);
        for p in [&a, &b] {
            std::fs::File::options().write(true).open(p).unwrap().set_modified(old).unwrap();
        }
        let mut w = Watched::default();
        w.set(std::slice::from_ref(&a));
        let start = std::time::SystemTime::now();
        // b was read by the build, then written: said; a was watched
        // already (its changes are the poll's to see).
        std::fs::write(&a, "a2").unwrap();
        std::fs::write(&b, "b2").unwrap();
        assert_eq!(w.set_since(&[a.clone(), b.clone()], start), vec![b.clone()]);
        // An old file new to the set is not.
        let c = dir.path().join("c.show");
        std::fs::write(&c, "c").unwrap();
        std::fs::File::options().write(true).open(&c).unwrap().set_modified(old).unwrap();
        assert!(w.set_since(&[a.clone(), b, c], start).is_empty());
        assert_eq!(w.changed(), vec![a]);
    }

    #[test]
    fn a_missing_file_new_to_the_set_is_watched_and_its_appearance_seen() {
        // A show names a mesh that is not there: watched, not built again
        // at once, and built again when it appears.
        let dir = tempfile::tempdir().unwrap();
        let mesh = dir.path().join("gem.obj");
        let mut w = Watched::default();
        let start = std::time::SystemTime::now();
        assert!(w.set_since(std::slice::from_ref(&mesh), start).is_empty());
        assert!(w.changed().is_empty());
        std::fs::write(&mesh, "v 0 0 0\n").unwrap();
        assert_eq!(w.changed(), vec![mesh]);
    }

    #[test]
    fn a_file_added_to_the_set_is_seen_as_it_is_then() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.show");
        std::fs::write(&a, "one").unwrap();
        let mut w = Watched::default();
        w.set(&[]);
        std::fs::write(&a, "two").unwrap();
        w.set(std::slice::from_ref(&a));
        assert!(w.changed().is_empty());
        assert_eq!(w.paths().count(), 1);
    }
}
