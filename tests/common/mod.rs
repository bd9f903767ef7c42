//! What the end-to-end tests share: the repository root and running the
//! built binary in a folder.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `showc ARGS` in `cwd`.
pub fn showc(args: &[&str], cwd: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_showc")).env("SHOWC_CACHE", "off").args(args).current_dir(cwd).output().unwrap()
}

pub mod browser;
pub mod skybrush;
pub mod watch;
