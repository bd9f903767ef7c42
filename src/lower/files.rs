//! Shapes that come from files or text (meshes, SVG drawings, text in the
//! built-in font): the front end resolves and validates them, so that a
//! bad file is a diagnostic with the span that names it, before any pass
//! runs. Results are cached per file, and every file is read once: what is
//! read goes, prepared, into the asset store ([`crate::geom::assets`]) by
//! its SHA-256, where the passes find it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::error::LowerError;
use super::program::read_bytes;
use crate::geom::assets::Assets;
use crate::ir::MeshFormat;
use crate::source::Span;
use crate::text::sha256_hex;

/// The most bytes read from one mesh file: 1 GiB, room for a mesh of the
/// most triangles a mesh may have ([`crate::geom::mesh::MAX_TRIANGLES`]) in
/// binary STL or PLY, or about 25 million in OBJ text.
pub const MAX_MESH_BYTES: u64 = 1 << 30;

/// Validated files, by path.
#[derive(Default)]
pub struct ShapeFiles {
    meshes: BTreeMap<PathBuf, Result<(MeshFormat, String), Problem>>,
    svgs: BTreeMap<PathBuf, Result<String, Problem>>,
    assets: Assets,
    /// Every mesh and drawing file named, read or not (missing, a folder,
    /// an unknown format): what a rebuild watches.
    named: std::collections::BTreeSet<PathBuf>,
    /// What earlier compilations of the same process read, when kept.
    kept: Option<std::sync::Arc<FileCache>>,
}

/// Files read and prepared by earlier compilations, kept across them (the
/// language server compiles at every keystroke): a file whose `stat` (size,
/// modification time, inode) is unchanged is not read again, and one that
/// changed but hashes to the same SHA-256 is not prepared again (its mesh
/// index or drawing is taken from the store under that hash).
#[derive(Default)]
pub struct FileCache {
    inner: std::sync::Mutex<Kept>,
}

#[derive(Default)]
struct Kept {
    meshes: BTreeMap<PathBuf, (Stamp, MeshRead)>,
    svgs: BTreeMap<PathBuf, (Stamp, Result<String, Problem>)>,
    audio: BTreeMap<PathBuf, (Stamp, AudioRead)>,
    assets: Assets,
    /// How many files were read (for the tests: a second compilation of
    /// unchanged files reads none).
    reads: u64,
}

/// A mesh file as read: its format and SHA-256, or why it cannot be used.
type MeshRead = Result<(MeshFormat, String), Problem>;

/// A soundtrack as read: its SHA-256 and what the decoder found, or why it
/// cannot be used.
type AudioRead = Result<(String, crate::music::Decoded), AudioProblem>;

/// Why a soundtrack cannot be used, as kept across compilations (the
/// error is made with each compilation's span).
#[derive(Clone)]
enum AudioProblem {
    Unreadable(String),
    Undecodable(String),
}

impl AudioProblem {
    fn into_error(self, path: &Path, span: Span) -> LowerError {
        let path = path.to_string_lossy().into_owned();
        match self {
            AudioProblem::Unreadable(reason) => LowerError::Unreadable { path, reason, span },
            AudioProblem::Undecodable(reason) => LowerError::MusicUndecodable {
                path,
                reason,
                span,
                help: Some(
                    "the soundtrack is an MP3, WAV, FLAC or Ogg Vorbis file; export the track again in one of them (MP3 for a .skyc)"
                        .into(),
                ),
            },
        }
    }
}

/// What a `stat` says of a file: size, modification time, inode.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Stamp {
    len: u64,
    modified: Option<std::time::SystemTime>,
    inode: u64,
}

impl Stamp {
    fn of(path: &Path) -> Option<Stamp> {
        let m = std::fs::metadata(path).ok()?;
        #[cfg(unix)]
        let inode = std::os::unix::fs::MetadataExt::ino(&m);
        #[cfg(not(unix))]
        let inode = 0;
        // A file modified within the last two seconds may change again
        // within the same tick of the file system's clock: not trusted.
        let modified = m.modified().ok();
        let fresh = modified.is_some_and(|t| t.elapsed().map_or(true, |d| d.as_secs() < 2));
        if fresh {
            return None;
        }
        Some(Stamp { len: m.len(), modified, inode })
    }
}

impl FileCache {
    /// How many files the compilations using it have read.
    #[must_use]
    pub fn reads(&self) -> u64 {
        self.inner.lock().map_or(0, |k| k.reads)
    }

    /// Forgets every file (they are read again at the next compilation).
    pub fn clear(&self) {
        if let Ok(mut k) = self.inner.lock() {
            let reads = k.reads;
            *k = Kept { reads, ..Kept::default() };
        }
    }
}

/// Why a file cannot be used.
#[derive(Clone)]
enum Problem {
    /// It cannot be read at all.
    Unreadable(String),
    /// It is larger than the compiler reads.
    TooLarge(String),
    /// It is read but is not a usable drawing or solid.
    Invalid(String),
}

impl Problem {
    fn into_error(self, path: &Path, written: &str, span: Span, help: &str) -> LowerError {
        match self {
            Problem::Unreadable(reason) => {
                LowerError::Unreadable { path: path.to_string_lossy().into_owned(), reason, span }
            }
            Problem::TooLarge(reason) => LowerError::InvalidShapeFile {
                what: format!("`{written}`"),
                reason,
                span,
                help: Some(format!(
                    "a mesh file may have at most {MAX_MESH_BYTES} bytes (1 GiB) and {} triangles; \
                     simplify it (decimate it in the modelling tool), or export it as binary STL or PLY, \
                     which take about half the bytes of OBJ text",
                    crate::geom::mesh::MAX_TRIANGLES
                )),
            },
            Problem::Invalid(reason) => {
                LowerError::InvalidShapeFile { what: format!("`{written}`"), reason, span, help: Some(help.into()) }
            }
        }
    }
}

/// Reads a mesh file once, parsing it as it is read (so that the file is
/// never held whole in memory) and hashing the bytes parsed, to the end of
/// the file: the mesh and the SHA-256 of exactly the bytes it came from.
fn read_mesh(path: &Path, format: crate::geom::mesh::MeshFormat) -> Result<(crate::geom::mesh::Mesh, String), Problem> {
    let meta = std::fs::metadata(path).map_err(|e| Problem::Unreadable(super::program::io_reason(&e)))?;
    if meta.is_dir() {
        return Err(Problem::Unreadable("it is a folder, not a file".into()));
    }
    if !meta.is_file() {
        return Err(Problem::Unreadable(
            "it is not a regular file (a device, a pipe or a socket); only files are read".into(),
        ));
    }
    if meta.len() > MAX_MESH_BYTES {
        return Err(Problem::TooLarge(format!("it is {} bytes; the limit is {MAX_MESH_BYTES}", meta.len())));
    }
    let file = std::fs::File::open(path).map_err(|e| Problem::Unreadable(super::program::io_reason(&e)))?;
    let hashing = Hashing { inner: file, hash: Sha256::new(), read: 0, limit: MAX_MESH_BYTES };
    let mut reader = std::io::BufReader::with_capacity(1 << 16, hashing);
    let grew = || Problem::TooLarge(format!("it grew past the limit of {MAX_MESH_BYTES} bytes while it was read"));
    let parsed = crate::geom::mesh::load_mesh_from(&mut reader, format, Some(meta.len()));
    let over = |r: &std::io::BufReader<Hashing>| r.get_ref().read > r.get_ref().limit;
    let mesh = match parsed {
        Ok(mesh) => mesh,
        Err(_) if over(&reader) => return Err(grew()),
        Err(e @ crate::geom::mesh::MeshError::TooLarge { .. }) => return Err(Problem::TooLarge(e.to_string())),
        Err(crate::geom::mesh::MeshError::Read { message }) => return Err(Problem::Unreadable(message)),
        Err(e) => return Err(Problem::Invalid(e.to_string())),
    };
    // The rest of the file (a parser may stop at its last element), so
    // that the hash is of the whole file.
    let drained = std::io::copy(&mut reader, &mut std::io::sink());
    if over(&reader) {
        return Err(grew());
    }
    drained.map_err(|e| Problem::Unreadable(super::program::io_reason(&e)))?;
    let d = reader.into_inner().hash.finalize();
    Ok((mesh, d.iter().map(|b| format!("{b:02x}")).collect()))
}

/// A reader that hashes what it reads and fails past `limit` bytes.
struct Hashing {
    inner: std::fs::File,
    hash: Sha256,
    read: u64,
    limit: u64,
}

impl std::io::Read for Hashing {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.read > self.limit {
            return Err(std::io::Error::other("the file grew past the limit while it was read"));
        }
        let n = self.inner.read(buf)?;
        self.read += n as u64;
        if self.read > self.limit {
            return Err(std::io::Error::other("the file grew past the limit while it was read"));
        }
        self.hash.update(&buf[..n]);
        Ok(n)
    }
}

impl ShapeFiles {
    /// Validation that reads what `kept` does not already hold, and keeps
    /// what it reads there.
    #[must_use]
    pub fn keeping(kept: std::sync::Arc<FileCache>) -> Self {
        ShapeFiles { kept: Some(kept), ..ShapeFiles::default() }
    }

    fn counted_read(&self) {
        if let Some(Ok(mut k)) = self.kept.as_ref().map(|k| k.inner.lock()) {
            k.reads += 1;
        }
    }

    /// The assets read so far, by SHA-256.
    #[must_use]
    pub fn assets(&self) -> &Assets {
        &self.assets
    }

    /// Every mesh and drawing file named so far, whether it could be read
    /// or not, in order.
    #[must_use]
    pub fn named(&self) -> Vec<PathBuf> {
        self.named.iter().cloned().collect()
    }

    /// Checks that every character of `text` is in the built-in font.
    ///
    /// # Errors
    /// The first character the font lacks.
    pub fn check_text(&mut self, text: &str, span: Span) -> Result<(), LowerError> {
        if text.trim().is_empty() {
            return Err(LowerError::InvalidShapeFile {
                what: "text".into(),
                reason: "the text is empty".into(),
                span,
                help: Some("write the letters to draw: `text(\"HELLO\")`".into()),
            });
        }
        if let Some(c) = text.chars().find(|c| crate::geom::font::glyph(*c).is_none() && *c != '\n') {
            return Err(LowerError::InvalidShapeFile {
                what: "text".into(),
                reason: format!("the built-in font has no glyph for {c:?}"),
                span,
                help: Some("the font covers printable ASCII (letters, digits, punctuation); draw other glyphs with svg(\"file.svg\")".into()),
            });
        }
        Ok(())
    }

    /// Reads and decodes a soundtrack; returns its SHA-256 and what the
    /// decoder found (no samples kept). The bytes go into the asset store.
    ///
    /// # Errors
    /// The file cannot be read, or is no audio the compiler decodes.
    pub fn check_audio(&mut self, path: &Path, span: Span) -> Result<(String, crate::music::Decoded), LowerError> {
        self.named.insert(path.to_path_buf());
        let stamp = self.kept.as_ref().and_then(|_| Stamp::of(path));
        if let (Some(kept), Some(stamp)) = (&self.kept, &stamp)
            && let Ok(k) = kept.inner.lock()
            && let Some((was, res)) = k.audio.get(path)
            && was == stamp
        {
            let res = res.clone();
            if let Ok((sha, _)) = &res
                && let Some(bytes) = k.assets.audio(sha)
            {
                self.assets.insert_audio(sha, bytes);
            }
            // The span is this compilation's.
            return res.map_err(|e| e.into_error(path, span));
        }
        let res = self.read_audio(path);
        if let (Some(kept), Some(stamp)) = (&self.kept, stamp)
            && let Ok(mut k) = kept.inner.lock()
        {
            if let Ok((sha, _)) = &res
                && let Some(bytes) = self.assets.audio(sha)
            {
                k.assets.insert_audio(sha, bytes);
            }
            k.audio.insert(path.to_path_buf(), (stamp, res.clone()));
        }
        res.map_err(|e| e.into_error(path, span))
    }

    fn read_audio(&mut self, path: &Path) -> Result<(String, crate::music::Decoded), AudioProblem> {
        self.counted_read();
        let bytes = super::program::read_bytes_limited(path, crate::music::MAX_AUDIO_BYTES).map_err(|e| {
            let (super::program::ReadError::TooLarge(reason) | super::program::ReadError::Other(reason)) = e;
            AudioProblem::Unreadable(reason)
        })?;
        let sha256 = sha256_hex(&bytes);
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let decoded = crate::music::decode(&bytes, ext.as_deref(), false)
            .map_err(|e| AudioProblem::Undecodable(e.to_string()))?;
        self.assets.insert_audio(&sha256, std::sync::Arc::new(bytes));
        Ok((sha256, decoded))
    }

    /// Reads and validates an SVG drawing; returns its SHA-256.
    ///
    /// # Errors
    /// The file cannot be read or holds no closed path.
    pub fn check_svg(&mut self, path: &Path, written: &str, span: Span) -> Result<String, LowerError> {
        self.named.insert(path.to_path_buf());
        let stamp = self.kept.as_ref().and_then(|_| Stamp::of(path));
        if !self.svgs.contains_key(path)
            && let (Some(kept), Some(stamp)) = (&self.kept, &stamp)
            && let Ok(k) = kept.inner.lock()
            && let Some((was, res)) = k.svgs.get(path)
            && was == stamp
        {
            if let Ok(sha) = res
                && let Some(fills) = k.assets.svg(sha)
            {
                self.assets.insert_svg(sha, fills);
            }
            self.svgs.insert(path.to_path_buf(), res.clone());
        }
        let fresh = !self.svgs.contains_key(path);
        let assets = &mut self.assets;
        let kept = self.kept.clone();
        let res = self.svgs.entry(path.to_path_buf()).or_insert_with(|| {
            if let Some(Ok(mut k)) = kept.as_ref().map(|k| k.inner.lock()) {
                k.reads += 1;
            }
            let bytes = read_bytes(path).map_err(Problem::Unreadable)?;
            let sha256 = sha256_hex(&bytes);
            if let Some(fills) = kept.as_ref().and_then(|k| k.inner.lock().ok()).and_then(|k| k.assets.svg(&sha256)) {
                assets.insert_svg(&sha256, fills);
                return Ok(sha256);
            }
            let text = String::from_utf8(bytes).map_err(|_| Problem::Invalid("the file is not UTF-8 text".into()))?;
            let fills = crate::geom::svg::load_svg_fills(&text).map_err(|e| Problem::Invalid(e.to_string()))?;
            if fills.is_empty() {
                return Err(Problem::Invalid("the drawing has no filled path, polygon or basic shape".into()));
            }
            assets.insert_svg(&sha256, std::sync::Arc::new(fills));
            Ok(sha256)
        });
        let res = res.clone();
        if fresh
            && let (Some(kept), Some(stamp)) = (&self.kept, stamp)
            && let Ok(mut k) = kept.inner.lock()
        {
            if let Ok(sha) = &res
                && let Some(fills) = self.assets.svg(sha)
            {
                k.assets.insert_svg(sha, fills);
            }
            k.svgs.insert(path.to_path_buf(), (stamp, res.clone()));
        }
        res.map_err(|p| {
            p.into_error(
                path,
                written,
                span,
                "svg() draws the filled paths of an SVG file: <path d=...>, <polygon>, <rect>, <circle>, <ellipse>",
            )
        })
    }

    /// Reads and validates a mesh as a closed solid; returns its format and
    /// SHA-256.
    ///
    /// # Errors
    /// Unknown format, unreadable file, or a mesh that is not a closed,
    /// consistently oriented solid.
    pub fn check_mesh(&mut self, path: &Path, written: &str, span: Span) -> Result<(MeshFormat, String), LowerError> {
        self.named.insert(path.to_path_buf());
        if path.is_dir() {
            let path = path.to_string_lossy().into_owned();
            return Err(LowerError::Unreadable { path, reason: "it is a folder, not a file".into(), span });
        }
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let Some(gformat) = crate::geom::mesh::MeshFormat::from_extension(ext) else {
            return Err(LowerError::InvalidShapeFile {
                what: format!("`{written}`"),
                reason: if ext.is_empty() {
                    "the file name has no extension, so its format is not known".into()
                } else {
                    format!("`.{ext}` is not a mesh format the compiler reads")
                },
                span,
                help: Some("meshes are .obj, .stl or .ply files".into()),
            });
        };
        let format = match gformat {
            crate::geom::mesh::MeshFormat::Obj => MeshFormat::Obj,
            crate::geom::mesh::MeshFormat::Stl => MeshFormat::Stl,
            crate::geom::mesh::MeshFormat::Ply => MeshFormat::Ply,
        };
        let stamp = self.kept.as_ref().and_then(|_| Stamp::of(path));
        if !self.meshes.contains_key(path)
            && let (Some(kept), Some(stamp)) = (&self.kept, &stamp)
            && let Ok(k) = kept.inner.lock()
            && let Some((was, res)) = k.meshes.get(path)
            && was == stamp
        {
            if let Ok((_, sha)) = res
                && let Some(index) = k.assets.mesh(sha)
            {
                self.assets.insert_mesh(sha, index);
            }
            self.meshes.insert(path.to_path_buf(), res.clone());
        }
        let fresh = !self.meshes.contains_key(path);
        let assets = &mut self.assets;
        let kept = self.kept.clone();
        let res = self.meshes.entry(path.to_path_buf()).or_insert_with(|| {
            if let Some(Ok(mut k)) = kept.as_ref().map(|k| k.inner.lock()) {
                k.reads += 1;
            }
            let (mesh, sha256) = read_mesh(path, gformat)?;
            if let Some(index) = kept.as_ref().and_then(|k| k.inner.lock().ok()).and_then(|k| k.assets.mesh(&sha256)) {
                assets.insert_mesh(&sha256, index);
                return Ok((format, sha256));
            }
            let index = crate::geom::mesh::MeshIndex::new(&mesh).map_err(|e| Problem::Invalid(e.to_string()))?;
            assets.insert_mesh(&sha256, std::sync::Arc::new(index));
            Ok((format, sha256))
        });
        let res = res.clone();
        if fresh
            && let (Some(kept), Some(stamp)) = (&self.kept, stamp)
            && let Ok(mut k) = kept.inner.lock()
        {
            if let Ok((_, sha)) = &res
                && let Some(index) = self.assets.mesh(sha)
            {
                k.assets.insert_mesh(sha, index);
            }
            k.meshes.insert(path.to_path_buf(), (stamp, res.clone()));
        }
        res.map_err(|p| {
            p.into_error(
                path,
                written,
                span,
                "a mesh is sampled as a solid: the file must describe a closed (watertight), consistently oriented surface; fix it or export it again from the modelling tool",
            )
        })
    }
}
