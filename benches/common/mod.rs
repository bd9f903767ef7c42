//! What the benchmarks share: their `--dump DIR` argument and the raw
//! little-endian f64 files the side-by-side scripts read.

use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The folder given with `--dump DIR`, if any.
pub fn dump_dir() -> Option<PathBuf> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == "--dump").and_then(|i| args.get(i + 1)).map(PathBuf::from)
}

/// Writes points row-major as little-endian f64.
pub fn write_f64s(path: &Path, rows: &[[f64; 3]]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    for r in rows {
        for x in r {
            f.write_all(&x.to_le_bytes())?;
        }
    }
    f.flush()
}
