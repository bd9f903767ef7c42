//! A file as a `stat` sees it: its size, modification time and (on Unix)
//! inode. What the output folder (which files are still the ones written),
//! `showc watch` (which files changed) and the front end's file cache
//! (which files need no new read) compare, before they read and hash.

use std::path::Path;

/// A file's size, modification time and inode.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stamp {
    len: u64,
    modified: Option<std::time::SystemTime>,
    inode: u64,
}

impl Stamp {
    /// The stamp of what `m` describes.
    #[must_use]
    pub fn of_metadata(m: &std::fs::Metadata) -> Stamp {
        #[cfg(unix)]
        let inode = std::os::unix::fs::MetadataExt::ino(m);
        #[cfg(not(unix))]
        let inode = 0;
        Stamp { len: m.len(), modified: m.modified().ok(), inode }
    }

    /// The stamp of the file at `path`; none when it cannot be read.
    #[must_use]
    pub fn of(path: &Path) -> Option<Stamp> {
        std::fs::metadata(path).ok().map(|m| Stamp::of_metadata(&m))
    }

    /// When the file was last modified, if the system says.
    #[must_use]
    pub fn modified(&self) -> Option<std::time::SystemTime> {
        self.modified
    }

    /// Whether the file was modified less than `secs` seconds ago: two
    /// writes within one tick of the file system's clock, keeping the size,
    /// leave the same stamp, so a recent one is not trusted to say the
    /// bytes are unchanged.
    #[must_use]
    pub fn recent(&self, secs: u64) -> bool {
        self.modified.and_then(|t| t.elapsed().ok()).is_some_and(|age| age < std::time::Duration::from_secs(secs))
    }
}
