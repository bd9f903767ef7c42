//! What the format readers share: lines and words of text, numbers, the
//! errors for I/O and for too large a mesh, and fan triangulation.

use std::io::BufRead;

use super::{MAX_TRIANGLES, MAX_VERTICES, MeshError, MeshFormat};

pub(super) fn io_error(e: &std::io::Error) -> MeshError {
    MeshError::Read { message: e.to_string() }
}

pub(super) fn too_large(format: MeshFormat, what: &'static str, count: u64) -> MeshError {
    let limit = if what == "triangles" { MAX_TRIANGLES } else { MAX_VERTICES };
    MeshError::TooLarge { format, what, count, limit: limit as u64 }
}

/// The lines of a reader (split on `\n`, a trailing `\r` dropped),
/// numbered from 1, one at a time. As splitting the whole text would, the
/// text after the last `\n` is a line even when empty.
pub(super) struct Lines<'r, R: BufRead> {
    reader: &'r mut R,
    buf: Vec<u8>,
    number: usize,
    /// Whether a line may still follow (the text so far ends with `\n`).
    more: bool,
}

impl<'r, R: BufRead> Lines<'r, R> {
    pub(super) fn new(reader: &'r mut R) -> Self {
        Self { reader, buf: Vec::new(), number: 0, more: true }
    }

    pub(super) fn next_line(&mut self) -> Result<Option<(usize, &[u8])>, MeshError> {
        if !self.more {
            return Ok(None);
        }
        self.buf.clear();
        self.reader.read_until(b'\n', &mut self.buf).map_err(|e| io_error(&e))?;
        self.number += 1;
        let mut line = &self.buf[..];
        match line.strip_suffix(b"\n") {
            Some(l) => line = l,
            None => self.more = false,
        }
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        Ok(Some((self.number, line)))
    }
}

pub(super) fn words(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace()).filter(|w| !w.is_empty())
}

pub(super) fn parse_f64(word: &[u8]) -> Option<f64> {
    std::str::from_utf8(word).ok()?.parse().ok()
}

pub(super) fn parse_i64(word: &[u8]) -> Option<i64> {
    std::str::from_utf8(word).ok()?.parse().ok()
}

/// `word` for an error message: lossy, and shortened if long.
pub(super) fn show(word: &[u8]) -> String {
    let s = String::from_utf8_lossy(word);
    if s.chars().count() > 40 {
        let short: String = s.chars().take(40).collect();
        format!("{short}...")
    } else {
        s.into_owned()
    }
}

/// Fan-triangulates a polygon (at least 3 indices) into `out`.
pub(super) fn push_fan(poly: &[u32], out: &mut Vec<[u32; 3]>, format: MeshFormat) -> Result<(), MeshError> {
    let Some((&first, rest)) = poly.split_first() else {
        return Ok(());
    };
    let new = rest.len().saturating_sub(1);
    if out.len().saturating_add(new) > MAX_TRIANGLES {
        return Err(too_large(format, "triangles", (out.len() as u64).saturating_add(new as u64)));
    }
    for pair in rest.windows(2) {
        out.push([first, pair[0], pair[1]]);
    }
    Ok(())
}
