//! Triangle meshes from OBJ, STL and PLY files: loading, validation as a
//! closed solid, and a fast inside test for sampling volumes.
//!
//! The pipeline is [`load_mesh`] (bytes to [`Mesh`]), [`validate_solid`]
//! (is it a closed, consistently oriented solid?) and [`MeshIndex`] (an
//! acceleration structure answering "is this point inside?").
//!
//! Every function here is pure and never panics: truncated files, garbage,
//! huge announced counts, NaN and out-of-range indices all give a
//! [`MeshError`]. Counts written in a file are never trusted for allocation;
//! meshes over [`MAX_TRIANGLES`] triangles or [`MAX_VERTICES`] vertices are
//! refused.

use std::collections::HashMap;
use std::fmt;
use std::io::{BufRead, Read};

use thiserror::Error;

use crate::math::AsVec3;

/// The most triangles a mesh may have (after fan triangulation of polygons).
pub const MAX_TRIANGLES: usize = 20_000_000;

/// The most vertices a mesh may have.
pub const MAX_VERTICES: usize = 20_000_000;

/// A triangle is degenerate when its area is at most this fraction of the
/// squared diagonal of the mesh's bounding box.
pub const DEGENERATE_AREA: f64 = 1e-12;

/// A mesh encloses no volume when its volume is at most this fraction of the
/// cubed diagonal of its bounding box.
pub const ZERO_VOLUME: f64 = 1e-9;

/// An indexed triangle mesh.
///
/// Indices are 0-based into `vertices`. A triangle `[a, b, c]` winds
/// counter-clockwise seen from outside the solid (right-hand rule: its
/// normal points out).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// Reverses the winding of every triangle (turns an inside-out mesh
    /// right side out).
    pub fn flip_orientation(&mut self) {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
    }
}

/// The file formats [`load_mesh`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    /// Wavefront OBJ (text).
    Obj,
    /// STL, binary or ASCII.
    Stl,
    /// Stanford PLY, ASCII or binary (either byte order).
    Ply,
}

impl MeshFormat {
    /// The format for a file extension (`"obj"`, `".STL"`, ...), ignoring
    /// case and one leading dot.
    pub fn from_extension(ext: &str) -> Option<Self> {
        let ext = ext.strip_prefix('.').unwrap_or(ext);
        if ext.eq_ignore_ascii_case("obj") {
            Some(Self::Obj)
        } else if ext.eq_ignore_ascii_case("stl") {
            Some(Self::Stl)
        } else if ext.eq_ignore_ascii_case("ply") {
            Some(Self::Ply)
        } else {
            None
        }
    }
}

impl fmt::Display for MeshFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Obj => "OBJ",
            Self::Stl => "STL",
            Self::Ply => "PLY",
        })
    }
}

/// Why a mesh could not be loaded or is not a valid solid.
///
/// Line numbers are 1-based lines of the file. Vertex and triangle numbers
/// in the validation errors are 0-based indices into [`Mesh`] (for OBJ files,
/// one less than the number written in the file).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MeshError {
    /// A line of a text format that does not follow the format.
    #[error("{format} line {line}: {message}")]
    Syntax {
        /// The file's format.
        format: MeshFormat,
        /// 1-based line number.
        line: usize,
        /// What is wrong, in words.
        message: String,
    },

    /// Binary data or a file structure that does not follow the format.
    #[error("{format}: {message}")]
    Malformed {
        /// The file's format.
        format: MeshFormat,
        /// What is wrong, in words.
        message: String,
    },

    /// The file ends before the data it announces.
    #[error("{format}: the file ends early ({message}); is it truncated?")]
    Truncated {
        /// The file's format.
        format: MeshFormat,
        /// What was being read.
        message: String,
    },

    /// A binary STL whose size does not match its triangle count.
    #[error(
        "binary STL: the header says {count} triangles, which take {expected} bytes, \
         but the file has {actual} bytes; is it truncated, or not an STL file?"
    )]
    StlSize {
        /// Triangle count in the header.
        count: u64,
        /// File size that count implies.
        expected: u64,
        /// Actual file size.
        actual: u64,
    },

    /// A face that refers to a vertex the file does not have.
    #[error("{place}: face refers to vertex {index} but the file has {count}")]
    VertexIndex {
        /// Where: `"OBJ line 17"` or `"PLY face 12"`.
        place: String,
        /// The index as written in the file.
        index: i64,
        /// How many vertices the file has.
        count: usize,
    },

    /// An OBJ face with a negative (relative) index reaching before the
    /// first vertex.
    #[error(
        "OBJ line {line}: face refers to vertex {index} (counting back from the latest), \
         but only {before} vertices come before it"
    )]
    RelativeIndex {
        /// 1-based line number.
        line: usize,
        /// The negative index as written.
        index: i64,
        /// Vertices defined before this line.
        before: usize,
    },

    /// More triangles or vertices than this compiler accepts.
    #[error("{format}: the mesh has {count} {what}; at most {limit} are accepted")]
    TooLarge {
        /// The file's format.
        format: MeshFormat,
        /// `"triangles"` or `"vertices"`.
        what: &'static str,
        /// How many the file has or announces.
        count: u64,
        /// The limit.
        limit: u64,
    },

    /// The file could not be read to its end (an I/O error).
    #[error("the file could not be read: {message}")]
    Read {
        /// The reason.
        message: String,
    },

    /// A mesh without triangles.
    #[error("the mesh has no triangles (is the file empty, or a point cloud?)")]
    Empty,

    /// A vertex with a NaN or infinite coordinate.
    #[error("vertex {vertex} has a coordinate that is not a finite number: {coords:?}")]
    NonFinite {
        /// 0-based vertex index.
        vertex: usize,
        /// Its coordinates.
        coords: [f64; 3],
    },

    /// A triangle referring to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index} but the mesh has {count} vertices")]
    IndexOutOfRange {
        /// 0-based triangle index.
        triangle: usize,
        /// The bad vertex index.
        index: u32,
        /// Number of vertices.
        count: usize,
    },

    /// Triangles with (near) zero area.
    #[error(
        "triangle {triangle} (vertices {}, {} and {}) has zero area; \
         {count} of the mesh's triangles are degenerate: remove or merge them in the modelling tool",
        .vertices[0], .vertices[1], .vertices[2]
    )]
    Degenerate {
        /// 0-based index of the first degenerate triangle.
        triangle: usize,
        /// Its vertex indices.
        vertices: [u32; 3],
        /// How many triangles are degenerate.
        count: usize,
    },

    /// An edge used by only one triangle.
    #[error(
        "edge between vertices {a} and {b} is used by 1 triangle: the mesh has a hole \
         ({open_edges} such open edges in all); close it in the modelling tool"
    )]
    Open {
        /// One end of the first open edge (the smaller index).
        a: u32,
        /// The other end.
        b: u32,
        /// How many open edges the mesh has.
        open_edges: usize,
    },

    /// An edge shared by more than two triangles.
    #[error(
        "edge between vertices {a} and {b} is used by {uses} triangles: the surface is \
         non-manifold (touching or duplicated parts); a solid's edges join exactly two triangles"
    )]
    NonManifold {
        /// One end of the edge (the smaller index).
        a: u32,
        /// The other end.
        b: u32,
        /// How many triangles use it.
        uses: usize,
    },

    /// Two triangles running along a shared edge in the same direction.
    #[error(
        "edge from vertex {a} to vertex {b} runs the same way in triangles {first} and {second}: \
         one of them is flipped (inconsistent orientation); recompute normals in the modelling tool"
    )]
    Inconsistent {
        /// Start of the directed edge.
        a: u32,
        /// End of the directed edge.
        b: u32,
        /// One triangle using it.
        first: usize,
        /// The other.
        second: usize,
    },

    /// A closed surface enclosing no volume.
    #[error("the mesh encloses no volume (signed volume {volume}); is it flat?")]
    ZeroVolume {
        /// The signed volume.
        volume: f64,
    },

    /// A consistently oriented closed mesh whose triangles all face inwards.
    #[error(
        "the mesh is inside-out: its signed volume is {volume}, so its triangles face inwards; \
         flip the normals in the modelling tool"
    )]
    InsideOut {
        /// The (negative) signed volume.
        volume: f64,
    },
}

/// Facts about a valid solid, from [`validate_solid`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshStats {
    /// Number of vertices in the mesh.
    pub vertices: usize,
    /// Number of triangles.
    pub triangles: usize,
    /// Enclosed volume (positive), in the file's units cubed.
    pub volume: f64,
    /// Smallest corner of the bounding box of the vertices used by triangles.
    pub bbox_min: [f64; 3],
    /// Largest corner of that bounding box.
    pub bbox_max: [f64; 3],
}

/// Reads a mesh file.
///
/// * OBJ: `v` and `f` lines; polygons are fan-triangulated; `f 1/2/3`,
///   `f 1//3` forms and negative (relative) indices are accepted; every other
///   line (normals, texture coordinates, groups, materials, lines) is ignored.
///   Line continuations with `\` are not supported.
/// * STL: binary when the size matches the header's triangle count exactly
///   (even if the header begins with `solid`), ASCII otherwise. Identical
///   vertex coordinates are welded (bitwise, with `-0.0` taken as `0.0`) so
///   that closedness can be checked; vertices are numbered in order of first
///   appearance.
/// * PLY: `ascii`, `binary_little_endian` and `binary_big_endian`; the
///   `vertex` element's `x`, `y`, `z` properties of any scalar type; the
///   `face` element's `vertex_indices` (or `vertex_index`) list of any count
///   and integer index type; every other property and element is skipped.
///
/// The result is not checked to be a solid: see [`validate_solid`].
pub fn load_mesh(bytes: &[u8], format: MeshFormat) -> Result<Mesh, MeshError> {
    load_mesh_from(&mut &bytes[..], format, Some(bytes.len() as u64))
}

/// [`load_mesh`] from a buffered reader, read once from the start, so that
/// memory follows the mesh, not the file: lines and binary records are
/// parsed as they are read. `len`, the file's size in bytes where it is
/// known, tells a binary STL from an ASCII one (a binary STL's size follows
/// from its triangle count) and sizes the vertex list of a PLY file; the
/// reader may stop before its end (after an error, an STL's last facet or a
/// PLY's last element). I/O errors are [`MeshError::Read`].
pub fn load_mesh_from<R: BufRead>(reader: &mut R, format: MeshFormat, len: Option<u64>) -> Result<Mesh, MeshError> {
    match format {
        MeshFormat::Obj => load_obj(reader),
        MeshFormat::Stl => load_stl(reader, len),
        MeshFormat::Ply => load_ply(reader, len),
    }
}

fn io_error(e: &std::io::Error) -> MeshError {
    MeshError::Read { message: e.to_string() }
}

fn too_large(format: MeshFormat, what: &'static str, count: u64) -> MeshError {
    let limit = if what == "triangles" { MAX_TRIANGLES } else { MAX_VERTICES };
    MeshError::TooLarge { format, what, count, limit: limit as u64 }
}

/// The lines of a reader (split on `\n`, a trailing `\r` dropped),
/// numbered from 1, one at a time. As splitting the whole text would, the
/// text after the last `\n` is a line even when empty.
struct Lines<'r, R: BufRead> {
    reader: &'r mut R,
    buf: Vec<u8>,
    number: usize,
    /// Whether a line may still follow (the text so far ends with `\n`).
    more: bool,
}

impl<'r, R: BufRead> Lines<'r, R> {
    fn new(reader: &'r mut R) -> Self {
        Self { reader, buf: Vec::new(), number: 0, more: true }
    }

    fn next_line(&mut self) -> Result<Option<(usize, &[u8])>, MeshError> {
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

fn words(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace()).filter(|w| !w.is_empty())
}

fn parse_f64(word: &[u8]) -> Option<f64> {
    std::str::from_utf8(word).ok()?.parse().ok()
}

fn parse_i64(word: &[u8]) -> Option<i64> {
    std::str::from_utf8(word).ok()?.parse().ok()
}

/// `word` for an error message: lossy, and shortened if long.
fn show(word: &[u8]) -> String {
    let s = String::from_utf8_lossy(word);
    if s.chars().count() > 40 {
        let short: String = s.chars().take(40).collect();
        format!("{short}...")
    } else {
        s.into_owned()
    }
}

// ---------------------------------------------------------------- OBJ ----

fn load_obj<R: BufRead>(reader: &mut R) -> Result<Mesh, MeshError> {
    const F: MeshFormat = MeshFormat::Obj;
    let syntax = |line: usize, message: String| MeshError::Syntax { format: F, line, message };
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    // Positive indices may refer to vertices defined later in the file; they
    // are checked at the end. `forward` keeps (line, index) of references
    // past the vertices seen so far whose index exceeds every earlier one,
    // so the first line with an index past the final count is among them.
    let mut forward: Vec<(usize, u64)> = Vec::new();
    let mut poly: Vec<u32> = Vec::new();

    let mut lines = Lines::new(reader);
    while let Some((line_no, line)) = lines.next_line()? {
        let line = match line.iter().position(|&b| b == b'#') {
            Some(i) => &line[..i],
            None => line,
        };
        let mut ws = words(line);
        match ws.next() {
            Some(b"v") => {
                let mut p = [0.0; 3];
                for (k, c) in p.iter_mut().enumerate() {
                    let w = ws
                        .next()
                        .ok_or_else(|| syntax(line_no, format!("a vertex needs 3 coordinates, this one has {k}")))?;
                    *c = parse_f64(w).ok_or_else(|| syntax(line_no, format!("'{}' is not a number", show(w))))?;
                }
                if vertices.len() >= MAX_VERTICES {
                    return Err(too_large(F, "vertices", vertices.len() as u64 + 1));
                }
                vertices.push(p);
            }
            Some(b"f") => {
                poly.clear();
                for w in ws {
                    let idx_word = w.split(|&b| b == b'/').next().unwrap_or(w);
                    let idx = parse_i64(idx_word)
                        .ok_or_else(|| syntax(line_no, format!("'{}' is not a vertex index", show(w))))?;
                    let seen = vertices.len();
                    let zero_based = if idx > 0 {
                        let idx_u = idx.unsigned_abs();
                        if idx_u > MAX_VERTICES as u64 {
                            return Err(MeshError::VertexIndex {
                                place: format!("OBJ line {line_no}"),
                                index: idx,
                                count: seen,
                            });
                        }
                        if idx_u > seen as u64 && forward.last().is_none_or(|&(_, m)| idx_u > m) {
                            forward.push((line_no, idx_u));
                        }
                        // In range of u32: at most MAX_VERTICES.
                        (idx_u - 1) as u32
                    } else if idx < 0 {
                        let back = idx.unsigned_abs();
                        if back > seen as u64 {
                            return Err(MeshError::RelativeIndex { line: line_no, index: idx, before: seen });
                        }
                        // seen <= MAX_VERTICES, so this fits in u32.
                        (seen as u64 - back) as u32
                    } else {
                        return Err(syntax(line_no, "vertex index 0 is invalid: OBJ counts vertices from 1".into()));
                    };
                    poly.push(zero_based);
                }
                if poly.len() < 3 {
                    return Err(syntax(
                        line_no,
                        format!("a face needs at least 3 vertices, this one has {}", poly.len()),
                    ));
                }
                push_fan(&poly, &mut triangles, F)?;
            }
            _ => {}
        }
    }
    let count = vertices.len();
    if let Some(&(line, index)) = forward.iter().find(|&&(_, i)| i > count as u64) {
        return Err(MeshError::VertexIndex { place: format!("OBJ line {line}"), index: index as i64, count });
    }
    Ok(Mesh { vertices, triangles })
}

/// Fan-triangulates a polygon (at least 3 indices) into `out`.
fn push_fan(poly: &[u32], out: &mut Vec<[u32; 3]>, format: MeshFormat) -> Result<(), MeshError> {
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

// ---------------------------------------------------------------- STL ----

/// Welds vertices with bitwise-identical coordinates.
#[derive(Default)]
struct Welder {
    map: HashMap<[u64; 3], u32>,
    vertices: Vec<[f64; 3]>,
}

impl Welder {
    fn id(&mut self, p: [f64; 3]) -> Result<u32, MeshError> {
        // `+ 0.0` turns -0.0 into 0.0 so that the two weld.
        let p = p.map(|c| c + 0.0);
        let key = p.map(f64::to_bits);
        if let Some(&i) = self.map.get(&key) {
            return Ok(i);
        }
        if self.vertices.len() >= MAX_VERTICES {
            return Err(too_large(MeshFormat::Stl, "vertices", self.vertices.len() as u64 + 1));
        }
        // Fits: at most MAX_VERTICES.
        let i = self.vertices.len() as u32;
        self.vertices.push(p);
        self.map.insert(key, i);
        Ok(i)
    }
}

fn load_stl<R: BufRead>(reader: &mut R, len: Option<u64>) -> Result<Mesh, MeshError> {
    // The header: up to 84 bytes (80 of text, the triangle count).
    let mut head = Vec::with_capacity(84);
    reader.by_ref().take(84).read_to_end(&mut head).map_err(|e| io_error(&e))?;
    let header_count =
        head.get(80..84).and_then(|b| <[u8; 4]>::try_from(b).ok()).map(|b| u64::from(u32::from_le_bytes(b)));
    let binary_size = header_count.map(|n| 84 + 50 * n);
    if let (Some(count), Some(size)) = (header_count, binary_size)
        && len == Some(size)
    {
        return load_stl_binary(reader, count);
    }
    // The file's size: given, or counted (the rest is read to find it).
    let size = |reader: &mut R| -> Result<u64, MeshError> {
        match len {
            Some(n) => Ok(n),
            None => std::io::copy(reader, &mut std::io::sink())
                .map(|rest| head.len() as u64 + rest)
                .map_err(|e| io_error(&e)),
        }
    };
    let text = head.trim_ascii_start();
    if text.starts_with(b"solid") || (text.is_empty() && head.len() == 84) {
        let mut nul = head.contains(&0);
        let mut chained = (&head[..]).chain(&mut *reader);
        match load_stl_ascii(&mut chained, &mut nul) {
            Ok(m) => return Ok(m),
            Err(e) => {
                // A binary file whose header begins with "solid" but whose
                // size is wrong: report the size, not the text error.
                if nul && head.len() == 84 {
                    if let (Some(count), Some(expected)) = (header_count, binary_size) {
                        let actual = size(reader)?;
                        return Err(MeshError::StlSize { count, expected, actual });
                    }
                }
                return Err(e);
            }
        }
    }
    let actual = size(reader)?;
    match (header_count, binary_size) {
        (Some(count), Some(expected)) => Err(MeshError::StlSize { count, expected, actual }),
        _ => Err(MeshError::Truncated {
            format: MeshFormat::Stl,
            message: format!("{actual} bytes: not ASCII STL (no 'solid'), and a binary STL has at least 84 bytes"),
        }),
    }
}

/// The triangles of a binary STL, after its 84-byte header.
fn load_stl_binary<R: BufRead>(reader: &mut R, count: u64) -> Result<Mesh, MeshError> {
    if count > MAX_TRIANGLES as u64 {
        return Err(too_large(MeshFormat::Stl, "triangles", count));
    }
    let mut welder = Welder::default();
    // Fits: at most MAX_TRIANGLES.
    let mut triangles = Vec::with_capacity(count as usize);
    let mut rec = [0u8; 50];
    for n in 0..count {
        reader.read_exact(&mut rec).map_err(|e| match e.kind() {
            std::io::ErrorKind::UnexpectedEof => MeshError::Truncated {
                format: MeshFormat::Stl,
                message: format!("binary STL stops at triangle {n} of {count}"),
            },
            _ => io_error(&e),
        })?;
        let mut tri = [0u32; 3];
        for (k, t) in tri.iter_mut().enumerate() {
            let mut p = [0.0; 3];
            for (j, c) in p.iter_mut().enumerate() {
                let o = 12 + 12 * k + 4 * j;
                let b = [rec[o], rec[o + 1], rec[o + 2], rec[o + 3]];
                *c = f64::from(f32::from_le_bytes(b));
            }
            *t = welder.id(p)?;
        }
        triangles.push(tri);
    }
    Ok(Mesh { vertices: welder.vertices, triangles })
}

/// An ASCII STL; `nul` is set when a line read holds a NUL byte (a sign of
/// a binary file).
fn load_stl_ascii<R: BufRead>(reader: &mut R, nul: &mut bool) -> Result<Mesh, MeshError> {
    const F: MeshFormat = MeshFormat::Stl;
    #[derive(PartialEq)]
    enum State {
        Outside,
        Solid,
        Facet,
        Loop(usize),
        LoopDone,
    }
    let syntax = |line: usize, message: String| MeshError::Syntax { format: F, line, message };
    let mut state = State::Outside;
    let mut welder = Welder::default();
    let mut triangles = Vec::new();
    let mut tri = [0u32; 3];
    let mut last_line = 0;
    let mut lines = Lines::new(reader);
    while let Some((line_no, line)) = lines.next_line()? {
        last_line = line_no;
        *nul |= line.contains(&0);
        let mut ws = words(line);
        let Some(kw) = ws.next() else { continue };
        match (kw, &state) {
            (b"solid", State::Outside) => state = State::Solid,
            (b"endsolid", State::Solid) => state = State::Outside,
            (b"facet", State::Solid) => {
                if ws.next() != Some(b"normal") {
                    return Err(syntax(line_no, "expected 'facet normal'".into()));
                }
                state = State::Facet;
            }
            (b"outer", State::Facet) => {
                if ws.next() != Some(b"loop") {
                    return Err(syntax(line_no, "expected 'outer loop'".into()));
                }
                state = State::Loop(0);
            }
            (b"vertex", State::Loop(n)) => {
                let n = *n;
                if n >= 3 {
                    return Err(syntax(line_no, "a facet has more than 3 vertices; STL facets are triangles".into()));
                }
                let mut p = [0.0; 3];
                for (k, c) in p.iter_mut().enumerate() {
                    let w = ws
                        .next()
                        .ok_or_else(|| syntax(line_no, format!("a vertex needs 3 coordinates, this one has {k}")))?;
                    *c = parse_f64(w).ok_or_else(|| syntax(line_no, format!("'{}' is not a number", show(w))))?;
                }
                tri[n] = welder.id(p)?;
                state = State::Loop(n + 1);
            }
            (b"endloop", State::Loop(n)) => {
                if *n != 3 {
                    return Err(syntax(line_no, format!("a facet needs 3 vertices, this one has {n}")));
                }
                state = State::LoopDone;
            }
            (b"endfacet", State::LoopDone) => {
                if triangles.len() >= MAX_TRIANGLES {
                    return Err(too_large(F, "triangles", triangles.len() as u64 + 1));
                }
                triangles.push(tri);
                state = State::Solid;
            }
            _ => {
                let expected = match state {
                    State::Outside => "'solid'",
                    State::Solid => "'facet normal' or 'endsolid'",
                    State::Facet => "'outer loop'",
                    State::Loop(n) if n < 3 => "'vertex'",
                    State::Loop(_) => "'endloop'",
                    State::LoopDone => "'endfacet'",
                };
                return Err(syntax(line_no, format!("expected {expected}, found '{}'", show(kw))));
            }
        }
    }
    if state != State::Outside {
        return Err(MeshError::Truncated {
            format: F,
            message: format!("ASCII STL stops at line {last_line} without 'endsolid'"),
        });
    }
    Ok(Mesh { vertices: welder.vertices, triangles })
}

// ---------------------------------------------------------------- PLY ----

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(word: &[u8]) -> Option<Self> {
        Some(match word {
            b"char" | b"int8" => Self::I8,
            b"uchar" | b"uint8" => Self::U8,
            b"short" | b"int16" => Self::I16,
            b"ushort" | b"uint16" => Self::U16,
            b"int" | b"int32" => Self::I32,
            b"uint" | b"uint32" => Self::U32,
            b"float" | b"float32" => Self::F32,
            b"double" | b"float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Self::F32 | Self::F64)
    }

    /// Integer range of the type, for ASCII values.
    fn range(self) -> (i64, i64) {
        match self {
            Self::I8 => (i8::MIN.into(), i8::MAX.into()),
            Self::U8 => (0, u8::MAX.into()),
            Self::I16 => (i16::MIN.into(), i16::MAX.into()),
            Self::U16 => (0, u16::MAX.into()),
            Self::I32 => (i32::MIN.into(), i32::MAX.into()),
            Self::U32 => (0, u32::MAX.into()),
            Self::F32 | Self::F64 => (i64::MIN, i64::MAX),
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum PropKind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: Vec<u8>,
    kind: PropKind,
}

#[derive(Debug)]
struct Element {
    name: Vec<u8>,
    count: u64,
    props: Vec<Property>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// Why a value could not be read.
enum ReadError {
    End,
    Bad(String),
    Io(String),
}

impl From<std::io::Error> for ReadError {
    fn from(e: std::io::Error) -> Self {
        match e.kind() {
            std::io::ErrorKind::UnexpectedEof => ReadError::End,
            _ => ReadError::Io(e.to_string()),
        }
    }
}

/// The body of a PLY file, read one scalar at a time from the reader.
/// Every scalar type fits in an `f64` exactly.
struct Body<'r, R: BufRead> {
    reader: &'r mut R,
    /// Bytes of the body read so far.
    pos: u64,
    /// The body's size, where the file's is known.
    len: Option<u64>,
    encoding: Encoding,
    /// The current ASCII word.
    word: Vec<u8>,
}

impl<R: BufRead> Body<'_, R> {
    fn read(&mut self, ty: Scalar) -> Result<f64, ReadError> {
        match self.encoding {
            Encoding::Ascii => self.read_ascii(ty),
            Encoding::Little | Encoding::Big => self.read_binary(ty),
        }
    }

    /// The next whitespace-separated word into `self.word`.
    fn next_word(&mut self) -> Result<(), ReadError> {
        self.word.clear();
        loop {
            let buf = self.reader.fill_buf()?;
            if buf.is_empty() {
                return if self.word.is_empty() { Err(ReadError::End) } else { Ok(()) };
            }
            let skip =
                if self.word.is_empty() { buf.iter().take_while(|b| b.is_ascii_whitespace()).count() } else { 0 };
            let rest = &buf[skip..];
            let n = rest.iter().take_while(|b| !b.is_ascii_whitespace()).count();
            self.word.extend_from_slice(&rest[..n]);
            let used = skip + n;
            let ended = n < rest.len();
            self.reader.consume(used);
            self.pos += used as u64;
            if ended && !self.word.is_empty() {
                return Ok(());
            }
        }
    }

    fn read_ascii(&mut self, ty: Scalar) -> Result<f64, ReadError> {
        self.next_word()?;
        let word = &self.word[..];
        if ty.is_integer() {
            let v = parse_i64(word).ok_or_else(|| ReadError::Bad(format!("'{}' is not an integer", show(word))))?;
            let (lo, hi) = ty.range();
            if v < lo || v > hi {
                return Err(ReadError::Bad(format!("{v} is out of range for {ty:?}")));
            }
            Ok(v as f64)
        } else {
            parse_f64(word).ok_or_else(|| ReadError::Bad(format!("'{}' is not a number", show(word))))
        }
    }

    fn read_binary(&mut self, ty: Scalar) -> Result<f64, ReadError> {
        let n = ty.size();
        let mut a = [0u8; 8];
        self.reader.read_exact(&mut a[..n])?;
        self.pos += n as u64;
        if self.encoding == Encoding::Big {
            a[..n].reverse();
        }
        // `a` now holds the little-endian bytes.
        let [b0, b1, b2, b3, ..] = a;
        Ok(match ty {
            Scalar::I8 => f64::from(i8::from_le_bytes([b0])),
            Scalar::U8 => f64::from(b0),
            Scalar::I16 => f64::from(i16::from_le_bytes([b0, b1])),
            Scalar::U16 => f64::from(u16::from_le_bytes([b0, b1])),
            Scalar::I32 => f64::from(i32::from_le_bytes([b0, b1, b2, b3])),
            Scalar::U32 => f64::from(u32::from_le_bytes([b0, b1, b2, b3])),
            Scalar::F32 => f64::from(f32::from_le_bytes([b0, b1, b2, b3])),
            Scalar::F64 => f64::from_le_bytes(a),
        })
    }

    /// Skips `n` fixed-size records of `size` bytes (binary only).
    fn skip_bytes(&mut self, n: u64, size: usize) -> Result<(), ReadError> {
        let total = n.checked_mul(size as u64).ok_or(ReadError::End)?;
        if self.remaining().is_some_and(|left| total > left) {
            return Err(ReadError::End);
        }
        let skipped = std::io::copy(&mut self.reader.by_ref().take(total), &mut std::io::sink())?;
        self.pos += skipped;
        if skipped < total {
            return Err(ReadError::End);
        }
        Ok(())
    }

    /// Bytes of the body not yet read, where the file's size is known.
    fn remaining(&self) -> Option<u64> {
        self.len.map(|n| n.saturating_sub(self.pos))
    }
}

fn load_ply<R: BufRead>(reader: &mut R, len: Option<u64>) -> Result<Mesh, MeshError> {
    const F: MeshFormat = MeshFormat::Ply;
    let syntax = |line: usize, message: String| MeshError::Syntax { format: F, line, message };
    let malformed = |message: String| MeshError::Malformed { format: F, message };

    // ---- header
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut body_start = None;
    let mut pos = 0u64;
    let mut line_no = 0usize;
    let mut raw = Vec::new();
    loop {
        raw.clear();
        let n = reader.read_until(b'\n', &mut raw).map_err(|e| io_error(&e))?;
        if n == 0 {
            break;
        }
        pos += n as u64;
        let line = raw.strip_suffix(b"\n").unwrap_or(&raw);
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        line_no += 1;
        let mut ws = words(line);
        if line_no == 1 {
            if ws.next() != Some(b"ply") {
                return Err(malformed("the file does not begin with 'ply': not a PLY file".into()));
            }
            continue;
        }
        let Some(kw) = ws.next() else { continue };
        match kw {
            b"format" => {
                encoding = Some(match ws.next() {
                    Some(b"ascii") => Encoding::Ascii,
                    Some(b"binary_little_endian") => Encoding::Little,
                    Some(b"binary_big_endian") => Encoding::Big,
                    other => {
                        return Err(syntax(
                            line_no,
                            format!(
                                "unknown format '{}': expected ascii, binary_little_endian \
                                 or binary_big_endian",
                                show(other.unwrap_or_default())
                            ),
                        ));
                    }
                });
            }
            b"comment" | b"obj_info" => {}
            b"element" => {
                let name = ws.next().ok_or_else(|| syntax(line_no, "an element needs a name and a count".into()))?;
                let count_word = ws.next().unwrap_or_default();
                let count = std::str::from_utf8(count_word)
                    .ok()
                    .and_then(|s| s.parse::<u64>().ok())
                    .ok_or_else(|| syntax(line_no, format!("'{}' is not an element count", show(count_word))))?;
                elements.push(Element { name: name.to_vec(), count, props: Vec::new() });
            }
            b"property" => {
                let Some(el) = elements.last_mut() else {
                    return Err(syntax(line_no, "a property comes before any element".into()));
                };
                let ty_word = ws.next().unwrap_or_default();
                let kind = if ty_word == b"list" {
                    let c = ws.next().unwrap_or_default();
                    let i = ws.next().unwrap_or_default();
                    let count = Scalar::parse(c)
                        .ok_or_else(|| syntax(line_no, format!("unknown list count type '{}'", show(c))))?;
                    let item = Scalar::parse(i)
                        .ok_or_else(|| syntax(line_no, format!("unknown list item type '{}'", show(i))))?;
                    if !count.is_integer() {
                        return Err(syntax(line_no, format!("a list count must be an integer type, not {}", show(c))));
                    }
                    PropKind::List { count, item }
                } else {
                    PropKind::Scalar(
                        Scalar::parse(ty_word)
                            .ok_or_else(|| syntax(line_no, format!("unknown property type '{}'", show(ty_word))))?,
                    )
                };
                let name = ws.next().ok_or_else(|| syntax(line_no, "a property needs a name".into()))?;
                el.props.push(Property { name: name.to_vec(), kind });
            }
            b"end_header" => {
                body_start = Some(pos);
                break;
            }
            other => {
                return Err(syntax(line_no, format!("unknown header keyword '{}'", show(other))));
            }
        }
    }
    let Some(body_start) = body_start else {
        return Err(MeshError::Truncated { format: F, message: "no 'end_header' line".into() });
    };
    let Some(encoding) = encoding else {
        return Err(malformed("the header has no 'format' line".into()));
    };

    // ---- layout checks
    let find = |name: &[u8]| elements.iter().position(|e| e.name == name);
    let Some(vi) = find(b"vertex") else {
        return Err(malformed("the file has no 'vertex' element".into()));
    };
    let n_vertices = elements[vi].count;
    if n_vertices > MAX_VERTICES as u64 {
        return Err(too_large(F, "vertices", n_vertices));
    }
    let mut xyz = [0usize; 3];
    for (axis, slot) in [&b"x"[..], b"y", b"z"].iter().zip(xyz.iter_mut()) {
        let p = elements[vi]
            .props
            .iter()
            .position(|p| p.name == *axis)
            .ok_or_else(|| malformed(format!("the vertex element has no '{}' property", show(axis))))?;
        if matches!(elements[vi].props[p].kind, PropKind::List { .. }) {
            return Err(malformed(format!("the vertex property '{}' is a list, not a number", show(axis))));
        }
        *slot = p;
    }
    let face = find(b"face");
    let mut face_prop = None;
    if let Some(fi) = face {
        if elements[fi].count > MAX_TRIANGLES as u64 {
            return Err(too_large(F, "triangles", elements[fi].count));
        }
        let p = elements[fi]
            .props
            .iter()
            .position(|p| p.name == b"vertex_indices" || p.name == b"vertex_index")
            .ok_or_else(|| malformed("the face element has no 'vertex_indices' property".into()))?;
        match elements[fi].props[p].kind {
            PropKind::List { item, .. } if item.is_integer() => {}
            _ => {
                return Err(malformed("the face property 'vertex_indices' must be a list of integers".into()));
            }
        }
        face_prop = Some(p);
    }

    // ---- body
    let mut body = Body { reader, pos: 0, len: len.map(|n| n.saturating_sub(body_start)), encoding, word: Vec::new() };
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut poly: Vec<u32> = Vec::new();
    for (ei, el) in elements.iter().enumerate() {
        let el_name = show(&el.name);
        let at = |item: u64, e: ReadError| match e {
            ReadError::End => MeshError::Truncated {
                format: F,
                message: format!("element '{el_name}' stops at item {item} of {}", el.count),
            },
            ReadError::Bad(m) => malformed(format!("element '{el_name}' item {item}: {m}")),
            ReadError::Io(message) => MeshError::Read { message },
        };
        let fixed_size: Option<usize> = el
            .props
            .iter()
            .map(|p| match p.kind {
                PropKind::Scalar(s) => Some(s.size()),
                PropKind::List { .. } => None,
            })
            .sum();
        if ei == vi {
            let per = fixed_size.unwrap_or(1).max(1);
            let cap = (el.count).min(body.remaining().unwrap_or(0) / per as u64);
            vertices.reserve(cap as usize);
            for item in 0..el.count {
                let mut p = [0.0; 3];
                for (k, prop) in el.props.iter().enumerate() {
                    let v = read_prop(&mut body, prop.kind).map_err(|e| at(item, e))?;
                    if let Some(axis) = xyz.iter().position(|&a| a == k) {
                        p[axis] = v;
                    }
                }
                vertices.push(p);
            }
        } else if Some(ei) == face {
            for item in 0..el.count {
                for (k, prop) in el.props.iter().enumerate() {
                    if Some(k) != face_prop {
                        read_prop(&mut body, prop.kind).map_err(|e| at(item, e))?;
                        continue;
                    }
                    let PropKind::List { count, item: ity } = prop.kind else {
                        continue;
                    };
                    let n = body.read(count).map_err(|e| at(item, e))?;
                    if n < 3.0 {
                        return Err(malformed(format!("face {item} has {n} vertices; a face needs at least 3")));
                    }
                    poly.clear();
                    // n is an integer in u32 range; each index read consumes input.
                    for _ in 0..(n as u64) {
                        let v = body.read(ity).map_err(|e| at(item, e))?;
                        if v < 0.0 || v >= n_vertices as f64 {
                            return Err(MeshError::VertexIndex {
                                place: format!("PLY face {item}"),
                                index: v as i64,
                                count: n_vertices as usize,
                            });
                        }
                        poly.push(v as u32);
                    }
                    push_fan(&poly, &mut triangles, F)?;
                }
            }
        } else {
            match (fixed_size, encoding) {
                (Some(0), _) => {}
                (Some(size), Encoding::Little | Encoding::Big) => {
                    body.skip_bytes(el.count, size).map_err(|e| at(0, e))?
                }
                _ => {
                    for item in 0..el.count {
                        for prop in &el.props {
                            read_prop(&mut body, prop.kind).map_err(|e| at(item, e))?;
                        }
                    }
                }
            }
        }
    }
    Ok(Mesh { vertices, triangles })
}

/// Reads (and for lists, discards) one property; returns a scalar's value.
fn read_prop<R: BufRead>(body: &mut Body<'_, R>, kind: PropKind) -> Result<f64, ReadError> {
    match kind {
        PropKind::Scalar(s) => body.read(s),
        PropKind::List { count, item } => {
            let n = body.read(count)?;
            if n < 0.0 {
                return Err(ReadError::Bad(format!("negative list length {n}")));
            }
            // Every item consumes input, so a huge n stops at the end.
            for _ in 0..(n as u64) {
                body.read(item)?;
            }
            Ok(0.0)
        }
    }
}

// --------------------------------------------------------- validation ----

/// Checks that a mesh is a closed, consistently oriented solid, and measures
/// it.
///
/// In order, it checks: there are triangles; every vertex coordinate is
/// finite; every index is in range; no triangle has an area at most
/// [`DEGENERATE_AREA`] times the squared bounding-box diagonal; every
/// undirected edge is used by exactly two triangles (closed and manifold);
/// no directed edge is used twice (consistent orientation); the signed volume
/// (divergence theorem) is not near zero ([`ZERO_VOLUME`]) and is positive.
/// The first failing check gives the error, naming the first offending
/// element (for edges: the one with the smallest vertex indices).
///
/// An inside-out mesh (every triangle facing inwards) is reported as
/// [`MeshError::InsideOut`] rather than silently flipped, since it usually
/// means a broken export; a caller that wants to accept it can call
/// [`Mesh::flip_orientation`] and validate again.
pub fn validate_solid(mesh: &Mesh) -> Result<MeshStats, MeshError> {
    if mesh.triangles.is_empty() {
        return Err(MeshError::Empty);
    }
    if let Some((vertex, &coords)) = mesh.vertices.iter().enumerate().find(|(_, p)| !p.iter().all(|c| c.is_finite())) {
        return Err(MeshError::NonFinite { vertex, coords });
    }
    let count = mesh.vertices.len();
    for (triangle, t) in mesh.triangles.iter().enumerate() {
        if let Some(&index) = t.iter().find(|&&i| i as usize >= count) {
            return Err(MeshError::IndexOutOfRange { triangle, index, count });
        }
    }
    let v = |i: u32| mesh.vertices[i as usize];

    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for t in &mesh.triangles {
        for &i in t {
            let p = v(i);
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let diag = (hi.vec3() - lo.vec3()).norm();

    let area_tol = DEGENERATE_AREA * diag * diag;
    let mut first_degenerate = None;
    let mut degenerate = 0usize;
    for (i, t) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = t.map(v);
        let area = 0.5 * (b.vec3() - a.vec3()).cross(&(c.vec3() - a.vec3())).norm();
        // An overflow to NaN counts as degenerate.
        if area.is_nan() || area <= area_tol {
            degenerate += 1;
            first_degenerate.get_or_insert((i, *t));
        }
    }
    if let Some((triangle, vertices)) = first_degenerate {
        return Err(MeshError::Degenerate { triangle, vertices, count: degenerate });
    }

    check_edges(&mesh.triangles)?;

    let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
    let mut six_volume = 0.0;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| v(i).vec3() - centre.vec3());
        six_volume += a.dot(&b.cross(&c));
    }
    let volume = six_volume / 6.0;
    if volume.is_nan() || volume.abs() <= ZERO_VOLUME * diag * diag * diag {
        return Err(MeshError::ZeroVolume { volume });
    }
    if volume < 0.0 {
        return Err(MeshError::InsideOut { volume });
    }
    Ok(MeshStats { vertices: count, triangles: mesh.triangles.len(), volume, bbox_min: lo, bbox_max: hi })
}

/// Every undirected edge used exactly twice, in opposite directions.
fn check_edges(triangles: &[[u32; 3]]) -> Result<(), MeshError> {
    // (undirected key, triangle, forward?) sorted by key then triangle.
    let mut edges: Vec<(u64, u32, bool)> = Vec::with_capacity(triangles.len() * 3);
    for (i, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let (lo, hi, forward) = if a < b { (a, b, true) } else { (b, a, false) };
            // i < MAX_TRIANGLES-ish; triangles come from a Vec so fit in u32
            // whenever indices do; saturate for safety.
            let ti = u32::try_from(i).unwrap_or(u32::MAX);
            edges.push(((u64::from(lo) << 32) | u64::from(hi), ti, forward));
        }
    }
    edges.sort_unstable();
    let split = |key: u64| ((key >> 32) as u32, key as u32);

    let mut open_edges = 0usize;
    let mut first_bad: Option<(u64, usize)> = None;
    let mut first_flip: Option<(u64, u32, u32, bool)> = None;
    for group in edges.chunk_by(|x, y| x.0 == y.0) {
        let key = group[0].0;
        match group {
            [_] => {
                open_edges += 1;
                first_bad.get_or_insert((key, 1));
            }
            [x, y] => {
                if x.2 == y.2 {
                    first_flip.get_or_insert((key, x.1, y.1, x.2));
                }
            }
            _ => {
                first_bad.get_or_insert((key, group.len()));
            }
        }
    }
    if let Some((key, uses)) = first_bad {
        let (a, b) = split(key);
        return Err(if uses == 1 {
            MeshError::Open { a, b, open_edges }
        } else {
            MeshError::NonManifold { a, b, uses }
        });
    }
    if let Some((key, first, second, forward)) = first_flip {
        let (lo, hi) = split(key);
        let (a, b) = if forward { (lo, hi) } else { (hi, lo) };
        return Err(MeshError::Inconsistent { a, b, first: first as usize, second: second as usize });
    }
    Ok(())
}

// -------------------------------------------------------- inside test ----

/// Most triangles in a leaf of a [`MeshIndex`]'s bounding volume hierarchy.
const LEAF: usize = 4;

/// A closed mesh prepared for fast inside tests.
///
/// The test casts a ray from the query point along one axis and sums the
/// signs of the triangles it crosses: +1 where the ray leaves through a
/// triangle (its outward normal points along the ray), -1 where it enters.
/// The sum is the winding number of the surface around the point, and the
/// point is inside when it is not zero (the nonzero rule). So a mesh made of
/// closed parts that overlap, as modelling tools export a figure built of
/// parts, is the union of its parts: the overlap is inside, not a hole as a
/// parity count would make it. A cavity modelled as an inward-facing inner
/// surface still winds to zero and stays empty.
///
/// The triangles are held in a bounding volume hierarchy (boxes split at
/// the median centroid along their longest side, at most four triangles a
/// leaf), so a ray only looks at the triangles whose boxes it meets. The ray
/// goes the shortest way out of the mesh's bounding box (of +x, -x, +y, -y,
/// +z, -z, the first of the shortest), so it stays short whichever way a
/// long mesh lies: a ray along the length of a long, dense mesh would meet
/// box after box. For a closed, consistently oriented mesh the winding
/// number does not depend on the ray, so the choice only changes the work.
///
/// Ties are broken consistently: a point whose projection (onto the plane
/// across the ray) lies exactly on a projected edge or vertex counts for the
/// triangles on one fixed side, as if it were nudged by an infinitesimal,
/// fixed offset. Edge functions are evaluated from a canonical endpoint, so
/// two triangles sharing an edge see exactly opposite values. Thus points on
/// grid lines that align with the mesh's edges and vertices (the usual case
/// for sampling lattices) are classified correctly; only points within
/// rounding error of the surface itself may go either way.
#[derive(Debug, Clone)]
pub struct MeshIndex {
    stats: MeshStats,
    /// The triangles, in the order of the hierarchy's leaves.
    tris: Vec<[[f64; 3]; 3]>,
    /// The hierarchy, root first; a node's first child follows it.
    nodes: Vec<Node>,
}

/// A node of the bounding volume hierarchy.
#[derive(Debug, Clone, Copy)]
struct Node {
    /// Smallest corner of the box of its triangles.
    lo: [f64; 3],
    /// Largest corner.
    hi: [f64; 3],
    /// A leaf: its first triangle in `tris`. Otherwise: its second child.
    first: u32,
    /// A leaf: how many triangles (at least 1). Otherwise 0.
    count: u32,
}

/// Twice the signed area of (u, v, q), positive when q is left of u→v.
/// Evaluated from the lexicographically smaller endpoint so that
/// `edge(v, u, q) == -edge(u, v, q)` exactly.
fn edge(u: [f64; 2], v: [f64; 2], q: [f64; 2]) -> f64 {
    let raw = |u: [f64; 2], v: [f64; 2]| (v[0] - u[0]) * (q[1] - u[1]) - (v[1] - u[1]) * (q[0] - u[0]);
    if u[0] < v[0] || (u[0] == v[0] && u[1] <= v[1]) { raw(u, v) } else { -raw(v, u) }
}

/// Tie-break for a point exactly on the line of edge u→v of a
/// counter-clockwise triangle: inside when nudging the point by
/// (ε, ε²) moves it to the left of the edge.
fn owns_edge(u: [f64; 2], v: [f64; 2]) -> bool {
    let (dy, dz) = (v[0] - u[0], v[1] - u[1]);
    dz < 0.0 || (dz == 0.0 && dy > 0.0)
}

fn yz(p: [f64; 3]) -> [f64; 2] {
    [p[1], p[2]]
}

/// A ray along an axis: `axis` (0, 1, 2 for x, y, z) and its direction.
#[derive(Debug, Clone, Copy)]
struct Ray {
    axis: usize,
    forward: bool,
}

impl Ray {
    /// `p` in the ray's frame: (along the ray, then the two other axes in
    /// cyclic order), so that the ray runs along +x of the frame. For +x
    /// this is `p` itself.
    fn local(self, p: [f64; 3]) -> [f64; 3] {
        let k = self.axis;
        let w = if self.forward { p[k] } else { -p[k] };
        [w, p[(k + 1) % 3], p[(k + 2) % 3]]
    }

    /// Whether the ray from `p` can meet anything in the box `lo`..`hi`.
    fn meets(self, p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
        let k = self.axis;
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let ahead = if self.forward { hi[k] > p[k] } else { lo[k] < p[k] };
        ahead && p[a] >= lo[a] && p[a] <= hi[a] && p[b] >= lo[b] && p[b] <= hi[b]
    }

    /// The sign of triangle `t`'s crossing by the ray from `p`: +1 leaving
    /// the solid, -1 entering, 0 not crossed (or seen edge-on).
    fn crossing(self, t: &[[f64; 3]; 3], p: [f64; 3]) -> i64 {
        let [a, b, c] = t.map(|v| self.local(v));
        let q = self.local(p);
        if a[0].max(b[0]).max(c[0]) <= q[0] {
            return 0;
        }
        let o = edge(yz(a), yz(b), yz(c));
        // In the ray's frame the ray leaves through a triangle whose
        // projection winds counter-clockwise; the frame is a mirror image
        // of the mesh's for the negative directions.
        let (t, sign) = if o > 0.0 {
            ([a, b, c], 1)
        } else if o < 0.0 {
            ([a, c, b], -1)
        } else {
            // Edge-on triangles are never crossed.
            return 0;
        };
        if !crosses(&t, q) {
            return 0;
        }
        if self.forward { sign } else { -sign }
    }
}

impl MeshIndex {
    /// Validates `mesh` as a solid (see [`validate_solid`]) and builds the
    /// index.
    pub fn new(mesh: &Mesh) -> Result<Self, MeshError> {
        let stats = validate_solid(mesh)?;
        let corners = |t: &[u32; 3]| t.map(|i| mesh.vertices[i as usize]);
        // Centroids (times 3) with the triangle's number: the build orders
        // these, contiguous, and breaks ties by number, so the hierarchy is
        // a function of the mesh alone.
        let mut items: Vec<([f64; 3], u32)> = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let [a, b, c] = corners(t);
                // Fits: validation refuses more than MAX_TRIANGLES.
                ([a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]], i as u32)
            })
            .collect();
        let mut nodes: Vec<Node> = Vec::with_capacity(2 * items.len() / LEAF + 1);
        let empty = Node { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], first: 0, count: 0 };
        // (range of `items`, the node whose second child this is).
        let mut stack: Vec<(usize, usize, Option<usize>)> = vec![(0, items.len(), None)];
        while let Some((start, end, parent)) = stack.pop() {
            let at = nodes.len();
            if let Some(parent) = parent {
                if let Some(n) = nodes.get_mut(parent) {
                    n.first = at as u32;
                }
            }
            let len = end - start;
            if len <= LEAF {
                // `start` and `len` fit in u32 (at most MAX_TRIANGLES).
                nodes.push(Node { first: start as u32, count: len.max(1) as u32, ..empty });
                continue;
            }
            let slice = &mut items[start..end];
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for (c, _) in slice.iter() {
                for k in 0..3 {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            let mut axis = 0;
            for k in 1..3 {
                if hi[k] - lo[k] > hi[axis] - lo[axis] {
                    axis = k;
                }
            }
            let mid = len / 2;
            slice.select_nth_unstable_by(mid, |x, y| x.0[axis].total_cmp(&y.0[axis]).then(x.1.cmp(&y.1)));
            nodes.push(empty);
            // The first child is built next, so it lands at `at + 1`.
            stack.push((start + mid, end, Some(at)));
            stack.push((start, start + mid, None));
        }
        // The order alone, so that the centroids are freed before the
        // triangles are copied (memory peaks here).
        let order: Vec<u32> = items.iter().map(|&(_, i)| i).collect();
        drop(items);
        let tris: Vec<[[f64; 3]; 3]> = order.iter().map(|&i| corners(&mesh.triangles[i as usize])).collect();
        drop(order);
        // Boxes, children before parents (every child comes after its
        // parent).
        for i in (0..nodes.len()).rev() {
            let n = nodes[i];
            let (mut lo, mut hi) = (n.lo, n.hi);
            let mut grow = |l: [f64; 3], h: [f64; 3]| {
                for k in 0..3 {
                    lo[k] = lo[k].min(l[k]);
                    hi[k] = hi[k].max(h[k]);
                }
            };
            if n.count > 0 {
                let from = n.first as usize;
                for t in tris.get(from..from + n.count as usize).unwrap_or_default() {
                    for v in t {
                        grow(*v, *v);
                    }
                }
            } else {
                for c in [i + 1, n.first as usize] {
                    if let Some(child) = nodes.get(c) {
                        grow(child.lo, child.hi);
                    }
                }
            }
            nodes[i].lo = lo;
            nodes[i].hi = hi;
        }
        Ok(Self { stats, tris, nodes })
    }

    /// The solid's statistics, from validation.
    pub fn stats(&self) -> &MeshStats {
        &self.stats
    }

    /// Whether `p` is inside the solid: its [winding number](Self::winding)
    /// is not zero. Points outside the bounding box and non-finite points
    /// are outside; points on the surface may go either way.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        self.winding(p) != 0
    }

    /// The winding number of the surface around `p`: how many times the
    /// surface wraps it, counted with orientation (1 inside one part, 2
    /// where two parts overlap, 0 outside or in a cavity). 0 for points
    /// outside the bounding box and non-finite points.
    pub fn winding(&self, p: [f64; 3]) -> i64 {
        let (lo, hi) = (self.stats.bbox_min, self.stats.bbox_max);
        if !(0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]) {
            return 0;
        }
        self.winding_along(p, Self::shortest_way_out(p, lo, hi))
    }

    /// Of the six axis directions, the first of those leaving the box
    /// `lo`..`hi` soonest from `p`.
    fn shortest_way_out(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> Ray {
        let mut best = (f64::INFINITY, Ray { axis: 0, forward: true });
        for axis in 0..3 {
            for (forward, d) in [(true, hi[axis] - p[axis]), (false, p[axis] - lo[axis])] {
                if d < best.0 {
                    best = (d, Ray { axis, forward });
                }
            }
        }
        best.1
    }

    /// The winding number around `p` counted along `ray`.
    fn winding_along(&self, p: [f64; 3], ray: Ray) -> i64 {
        self.winding_counted(p, ray).0
    }

    /// [`Self::winding_along`], and how many nodes it looked at.
    fn winding_counted(&self, p: [f64; 3], ray: Ray) -> (i64, usize) {
        let mut visited = 0usize;
        let mut winding = 0i64;
        // Median splits halve every range, so the depth is at most
        // log2(MAX_TRIANGLES) + 1 < 64.
        let mut stack = [0u32; 64];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let i = stack[top];
            let Some(n) = self.nodes.get(i as usize) else { continue };
            visited += 1;
            if !ray.meets(p, n.lo, n.hi) {
                continue;
            }
            if n.count > 0 {
                let from = n.first as usize;
                for t in self.tris.get(from..from + n.count as usize).unwrap_or_default() {
                    winding += ray.crossing(t, p);
                }
            } else if top + 2 <= stack.len() {
                stack[top] = n.first;
                stack[top + 1] = i + 1;
                top += 2;
            }
        }
        (winding, visited)
    }
}

/// Whether the +x ray from `p` crosses triangle `t` (projection CCW).
fn crosses(t: &[[f64; 3]; 3], p: [f64; 3]) -> bool {
    let q = yz(p);
    let [a, b, c] = t.map(yz);
    let mut w = [0.0; 3];
    for (k, (u, v)) in [(b, c), (c, a), (a, b)].into_iter().enumerate() {
        let e = edge(u, v, q);
        if e < 0.0 || (e == 0.0 && !owns_edge(u, v)) {
            return false;
        }
        w[k] = e;
    }
    let sum = w[0] + w[1] + w[2];
    if sum.is_nan() || sum <= 0.0 {
        return false;
    }
    let x = (w[0] * t[0][0] + w[1] * t[1][0] + w[2] * t[2][0]) / sum;
    x > p[0]
}

/// A long thin cylinder along x (a mesh the inside test's benchmark and
/// tests query: long along one axis, dense across), `segments` around and about square
/// triangles, `ratio` times as long as it is wide (radius 1). Each ring is
/// turned half a segment from the last, so that no side triangle is seen
/// edge-on along x (as a scanned or modelled rod is not exactly straight).
#[must_use]
pub fn long_cylinder(segments: u32, ratio: f64) -> Mesh {
    let step = 2.0 * std::f64::consts::PI / f64::from(segments);
    let length = 2.0 * ratio;
    let rings = (length / step).ceil().max(1.0) as u32;
    let mut vertices = Vec::new();
    for i in 0..=rings {
        let x = length * f64::from(i) / f64::from(rings);
        let turn = if i % 2 == 0 { 0.0 } else { 0.5 * step };
        for j in 0..segments {
            let a = f64::from(j) * step + turn;
            vertices.push([x, a.cos(), a.sin()]);
        }
    }
    let at = |i: u32, j: u32| i * segments + j % segments;
    let mut triangles = Vec::new();
    for i in 0..rings {
        for j in 0..segments {
            // Outward: counter-clockwise seen from outside.
            if i % 2 == 0 {
                triangles.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
                triangles.push([at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)]);
            } else {
                triangles.push([at(i, j), at(i + 1, j + 1), at(i + 1, j)]);
                triangles.push([at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
            }
        }
    }
    let c0 = vertices.len() as u32;
    vertices.push([0.0, 0.0, 0.0]);
    let c1 = vertices.len() as u32;
    vertices.push([length, 0.0, 0.0]);
    for j in 0..segments {
        triangles.push([c0, at(0, j + 1), at(0, j)]);
        triangles.push([c1, at(rings, j), at(rings, j + 1)]);
    }
    Mesh { vertices, triangles }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cube() -> Mesh {
        let mut vertices = Vec::new();
        for i in 0..8u32 {
            vertices.push([f64::from(i & 1), f64::from((i >> 1) & 1), f64::from((i >> 2) & 1)]);
        }
        // Quads, counter-clockwise seen from outside.
        let quads = [
            [0, 2, 3, 1], // z = 0
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        let mut triangles = Vec::new();
        for q in quads {
            triangles.push([q[0], q[1], q[2]]);
            triangles.push([q[0], q[2], q[3]]);
        }
        Mesh { vertices, triangles }
    }

    fn tetra() -> Mesh {
        Mesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }

    /// The triangles as coordinate triples, each rotated to start at its
    /// smallest vertex (keeping orientation), sorted: equal for equal meshes
    /// regardless of vertex numbering.
    fn canonical(m: &Mesh) -> Vec<[[u64; 3]; 3]> {
        let mut out: Vec<[[u64; 3]; 3]> = m
            .triangles
            .iter()
            .map(|t| {
                let p = t.map(|i| m.vertices[i as usize].map(|c| (c + 0.0).to_bits()));
                let k = (0..3).min_by_key(|&k| p[k]).unwrap();
                [p[k], p[(k + 1) % 3], p[(k + 2) % 3]]
            })
            .collect();
        out.sort_unstable();
        out
    }

    fn write_obj(m: &Mesh) -> Vec<u8> {
        let mut s = String::from("# test\no thing\n");
        for v in &m.vertices {
            s += &format!("v {} {} {}\n", v[0], v[1], v[2]);
        }
        s += "vn 0 0 1\nvt 0 0\ns off\n";
        for t in &m.triangles {
            s += &format!("f {}/1/1 {}//1 {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s.into_bytes()
    }

    fn write_stl_ascii(m: &Mesh) -> Vec<u8> {
        let mut s = String::from("solid test\n");
        for t in &m.triangles {
            s += "  facet normal 0 0 0\n    outer loop\n";
            for &i in t {
                let v = m.vertices[i as usize];
                s += &format!("      vertex {:e} {:e} {:e}\n", v[0], v[1], v[2]);
            }
            s += "    endloop\n  endfacet\n";
        }
        s += "endsolid test\n";
        s.into_bytes()
    }

    fn write_stl_binary(m: &Mesh, header: &[u8]) -> Vec<u8> {
        let mut b = vec![b' '; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend_from_slice(&(m.triangles.len() as u32).to_le_bytes());
        for t in &m.triangles {
            b.extend_from_slice(&[0u8; 12]);
            for &i in t {
                for c in m.vertices[i as usize] {
                    b.extend_from_slice(&(c as f32).to_le_bytes());
                }
            }
            b.extend_from_slice(&[0, 0]);
        }
        b
    }

    fn write_ply_ascii(m: &Mesh) -> Vec<u8> {
        let mut s = format!(
            "ply\nformat ascii 1.0\ncomment made by a test\nelement vertex {}\n\
             property float x\nproperty uchar red\nproperty float y\nproperty list uchar int junk\n\
             property double z\nelement face {}\nproperty list uchar int vertex_indices\n\
             property uchar flags\nelement edge 2\nproperty int vertex1\nproperty int vertex2\n\
             end_header\n",
            m.vertices.len(),
            m.triangles.len()
        );
        for v in &m.vertices {
            s += &format!("{} 255 {} 2 7 8 {}\n", v[0], v[1], v[2]);
        }
        for t in &m.triangles {
            s += &format!("3 {} {} {} 9\n", t[0], t[1], t[2]);
        }
        s += "0 1\n1 2\n";
        s.into_bytes()
    }

    fn write_ply_binary(m: &Mesh, big: bool) -> Vec<u8> {
        let fmt = if big { "binary_big_endian" } else { "binary_little_endian" };
        let mut b = format!(
            "ply\r\nformat {fmt} 1.0\r\nelement junk 3\r\nproperty short a\r\n\
             property list ushort uchar b\r\nelement vertex {}\r\nproperty double x\r\n\
             property short s\r\nproperty float y\r\nproperty double z\r\nelement face {}\r\n\
             property uchar flags\r\nproperty list uchar uint vertex_indices\r\n\
             element tail 5\r\nproperty double w\r\nend_header\r\n",
            m.vertices.len(),
            m.triangles.len()
        )
        .into_bytes();
        let e = |bytes: &mut Vec<u8>, le: &[u8]| {
            let mut v = le.to_vec();
            if big {
                v.reverse();
            }
            bytes.extend_from_slice(&v);
        };
        for k in 0..3u16 {
            e(&mut b, &7i16.to_le_bytes());
            e(&mut b, &k.to_le_bytes());
            b.extend(std::iter::repeat_n(1, usize::from(k)));
        }
        for v in &m.vertices {
            e(&mut b, &v[0].to_le_bytes());
            e(&mut b, &(-3i16).to_le_bytes());
            e(&mut b, &(v[1] as f32).to_le_bytes());
            e(&mut b, &v[2].to_le_bytes());
        }
        for t in &m.triangles {
            b.push(4);
            b.push(3);
            for &i in t {
                e(&mut b, &i.to_le_bytes());
            }
        }
        for _ in 0..5 {
            e(&mut b, &1.5f64.to_le_bytes());
        }
        b
    }

    #[test]
    fn streamed_reading_gives_what_the_bytes_give() {
        // Whole files, and every one cut, garbled or extended, read through
        // a one-byte and a 7-byte buffer: the same mesh or the same error
        // (its line number included) as from the bytes in memory.
        for m in [cube(), tetra()] {
            for (name, bytes, format) in all_files(&m) {
                let mut variants = vec![bytes.clone()];
                for cut in [1, 7, 40, 83, 84, 85, bytes.len() / 2, bytes.len() - 3] {
                    variants.push(bytes[..cut.min(bytes.len())].to_vec());
                }
                for at in [0, 5, 90, bytes.len() / 3, bytes.len() - 2] {
                    let mut b = bytes.clone();
                    if let Some(x) = b.get_mut(at) {
                        *x = b'#';
                    }
                    variants.push(b);
                }
                let mut longer = bytes.clone();
                longer.extend_from_slice(b"\nv 1 2\n");
                variants.push(longer);
                for v in &variants {
                    let whole = load_mesh(v, format);
                    for cap in [1, 7] {
                        let streamed = load_mesh_from(
                            &mut std::io::BufReader::with_capacity(cap, &v[..]),
                            format,
                            Some(v.len() as u64),
                        );
                        assert_eq!(streamed, whole, "{name}, {} bytes, buffer {cap}", v.len());
                    }
                    // Without the size, OBJ, ASCII STL and PLY read the same.
                    if !name.starts_with("stl binary") {
                        let unsized_ = load_mesh_from(&mut &v[..], format, None);
                        assert_eq!(unsized_.is_ok(), whole.is_ok(), "{name}, {} bytes", v.len());
                    }
                }
            }
        }
        // A syntax error keeps its line number through the stream.
        let text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 x\n";
        let e = load_mesh_from(&mut std::io::BufReader::with_capacity(3, &text[..]), MeshFormat::Obj, None);
        assert!(matches!(e, Err(MeshError::Syntax { line: 5, .. })), "{e:?}");
        // An I/O error is a read error, not a panic or a parse error.
        struct Failing;
        impl std::io::Read for Failing {
            fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
                Err(std::io::Error::other("the disk is gone"))
            }
        }
        for format in [MeshFormat::Obj, MeshFormat::Stl, MeshFormat::Ply] {
            let e = load_mesh_from(&mut std::io::BufReader::new(Failing), format, Some(1000));
            assert!(matches!(&e, Err(MeshError::Read { message }) if message.contains("the disk is gone")), "{e:?}");
        }
    }

    fn all_files(m: &Mesh) -> Vec<(&'static str, Vec<u8>, MeshFormat)> {
        vec![
            ("obj", write_obj(m), MeshFormat::Obj),
            ("stl ascii", write_stl_ascii(m), MeshFormat::Stl),
            ("stl binary", write_stl_binary(m, b"binary"), MeshFormat::Stl),
            ("stl binary solid", write_stl_binary(m, b"solid trick"), MeshFormat::Stl),
            ("ply ascii", write_ply_ascii(m), MeshFormat::Ply),
            ("ply le", write_ply_binary(m, false), MeshFormat::Ply),
            ("ply be", write_ply_binary(m, true), MeshFormat::Ply),
        ]
    }

    #[test]
    fn every_format_loads_the_same_solid() {
        for (m, volume) in [(cube(), 1.0), (tetra(), 1.0 / 6.0)] {
            let want = canonical(&m);
            for (name, bytes, format) in all_files(&m) {
                let got = load_mesh(&bytes, format).unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(canonical(&got), want, "{name}");
                assert_eq!(got.vertices.len(), m.vertices.len(), "{name}");
                let stats = validate_solid(&got).unwrap_or_else(|e| panic!("{name}: {e}"));
                assert!((stats.volume - volume).abs() < 1e-12, "{name}: {}", stats.volume);
                assert_eq!(stats.triangles, m.triangles.len());
                assert_eq!(stats.bbox_min, [0.0; 3]);
                assert_eq!(stats.bbox_max, [1.0; 3]);
            }
        }
    }

    #[test]
    fn obj_quads_slashes_and_relative_indices() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n\
                    f 1/1 3/1 4/1 2/1\nf -4//2 -3//2 -1//2 -2//2\n\
                    f 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
        let m = load_mesh(text.as_bytes(), MeshFormat::Obj).unwrap();
        assert_eq!(canonical(&m), canonical(&cube()));
        assert!((validate_solid(&m).unwrap().volume - 1.0).abs() < 1e-12);
    }

    #[test]
    fn obj_forward_reference_and_errors() {
        // A face before its vertices is fine.
        let m = load_mesh(b"f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", MeshFormat::Obj).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        let e = load_mesh(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\nf 1 2 99\nf 1 2 4\n", MeshFormat::Obj)
            .unwrap_err();
        assert_eq!(e.to_string(), "OBJ line 5: face refers to vertex 9 but the file has 3");
        let e = load_mesh(b"v 0 0 0\nf -1 -2 -3\n", MeshFormat::Obj).unwrap_err();
        assert!(matches!(e, MeshError::RelativeIndex { line: 2, index: -2, before: 1 }), "{e}");
        let e = load_mesh(b"v 0 0 0\nf 0 1 1\n", MeshFormat::Obj).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        let e = load_mesh(b"v 0 0\n", MeshFormat::Obj).unwrap_err();
        assert!(e.to_string().contains("3 coordinates"), "{e}");
        let e = load_mesh(b"v 0 0 zero\n", MeshFormat::Obj).unwrap_err();
        assert!(e.to_string().contains("'zero' is not a number"), "{e}");
        let e = load_mesh(b"v 0 0 0\nf 1 1\n", MeshFormat::Obj).unwrap_err();
        assert!(e.to_string().contains("at least 3"), "{e}");
        let e = load_mesh(b"f 1 2 99999999999\n", MeshFormat::Obj).unwrap_err();
        assert!(matches!(e, MeshError::VertexIndex { .. }), "{e}");
    }

    #[test]
    fn stl_errors() {
        let good = write_stl_binary(&cube(), b"x");
        let e = load_mesh(&good[..good.len() - 1], MeshFormat::Stl).unwrap_err();
        assert!(matches!(e, MeshError::StlSize { count: 12, .. }), "{e}");
        let e = load_mesh(b"hello", MeshFormat::Stl).unwrap_err();
        assert!(matches!(e, MeshError::Truncated { .. }), "{e}");
        // Binary with a "solid" header and the wrong size reports the size.
        let tricky = write_stl_binary(&cube(), b"solid x");
        let e = load_mesh(&tricky[..tricky.len() - 10], MeshFormat::Stl).unwrap_err();
        assert!(matches!(e, MeshError::StlSize { .. }), "{e}");
        let ascii = write_stl_ascii(&tetra());
        let cut = &ascii[..ascii.len() - 20];
        let e = load_mesh(cut, MeshFormat::Stl).unwrap_err();
        assert!(e.to_string().contains("truncated") || e.to_string().contains("line"), "{e}");
        let e = load_mesh(b"solid a\nfacet normal 0 0 1\nouter loop\nvertex 1 2\n", MeshFormat::Stl).unwrap_err();
        assert_eq!(e.to_string(), "STL line 4: a vertex needs 3 coordinates, this one has 2");
        // A huge count in the header is refused without allocating.
        let mut huge = vec![0u8; 84];
        huge[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(load_mesh(&huge, MeshFormat::Stl), Err(MeshError::StlSize { .. })));
    }

    #[test]
    fn stl_welds_negative_zero() {
        let mut m = tetra();
        m.vertices[0] = [-0.0, -0.0, -0.0];
        m.triangles[0] = [0, 2, 1];
        let mut s = write_stl_ascii(&m);
        // Also write one occurrence as +0.
        let text = String::from_utf8(s.clone()).unwrap();
        let text = text.replacen("-0e0 -0e0 -0e0", "0e0 0e0 0e0", 1);
        s = text.into_bytes();
        let got = load_mesh(&s, MeshFormat::Stl).unwrap();
        assert_eq!(got.vertices.len(), 4);
        validate_solid(&got).unwrap();
    }

    #[test]
    fn ply_errors() {
        let m = cube();
        let mut bad_index = write_ply_ascii(&m);
        let text = String::from_utf8(bad_index.clone()).unwrap();
        let text = text.replacen("3 0 2 3 9", "3 0 2 99 9", 1);
        bad_index = text.into_bytes();
        let e = load_mesh(&bad_index, MeshFormat::Ply).unwrap_err();
        assert_eq!(e.to_string(), "PLY face 0: face refers to vertex 99 but the file has 8");
        let e =
            load_mesh(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n", MeshFormat::Ply)
                .unwrap_err();
        assert!(e.to_string().contains("no 'y' property"), "{e}");
        let e = load_mesh(
            b"ply\nformat binary_little_endian 1.0\nelement vertex 99999999999\nproperty float x\n\
              property float y\nproperty float z\nend_header\n",
            MeshFormat::Ply,
        )
        .unwrap_err();
        assert!(matches!(e, MeshError::TooLarge { .. }), "{e}");
        let e = load_mesh(
            b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
              property float y\nproperty float z\nelement face 1000000\n\
              property list int int vertex_indices\nend_header\n",
            MeshFormat::Ply,
        )
        .unwrap_err();
        assert!(matches!(e, MeshError::Truncated { .. }), "{e}");
        let e = load_mesh(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\n", MeshFormat::Ply).unwrap_err();
        assert_eq!(e.to_string(), "PLY line 4: unknown property type 'quad'");
        // An element with no properties and a huge count is skipped instantly.
        let mut f = b"ply\nformat binary_little_endian 1.0\nelement nothing 18446744073709551615\n".to_vec();
        f.extend_from_slice(&write_ply_binary(&m, false)[b"ply\r\nformat binary_little_endian 1.0\r\n".len()..]);
        assert_eq!(canonical(&load_mesh(&f, MeshFormat::Ply).unwrap()), canonical(&m));
    }

    #[test]
    fn from_extension() {
        assert_eq!(MeshFormat::from_extension("OBJ"), Some(MeshFormat::Obj));
        assert_eq!(MeshFormat::from_extension(".stl"), Some(MeshFormat::Stl));
        assert_eq!(MeshFormat::from_extension("Ply"), Some(MeshFormat::Ply));
        assert_eq!(MeshFormat::from_extension("3ds"), None);
        assert_eq!(MeshFormat::from_extension(""), None);
    }

    #[test]
    fn open_mesh_fails() {
        let mut m = cube();
        m.triangles.truncate(10); // drop the x = 1 face
        let e = validate_solid(&m).unwrap_err();
        match &e {
            MeshError::Open { open_edges, .. } => assert_eq!(*open_edges, 4),
            other => panic!("{other}"),
        }
        assert!(e.to_string().contains("used by 1 triangle: the mesh has a hole"));
        assert!(MeshIndex::new(&m).is_err());
    }

    #[test]
    fn flipped_face_fails_orientation() {
        let mut m = cube();
        m.triangles[3].swap(0, 1);
        let e = validate_solid(&m).unwrap_err();
        assert!(matches!(e, MeshError::Inconsistent { .. }), "{e}");
        assert!(e.to_string().contains("flipped"), "{e}");
    }

    #[test]
    fn inside_out_and_other_failures() {
        let mut m = cube();
        m.flip_orientation();
        let e = validate_solid(&m).unwrap_err();
        assert!(matches!(e, MeshError::InsideOut { volume } if (volume + 1.0).abs() < 1e-12), "{e}");
        m.flip_orientation();
        assert!(validate_solid(&m).is_ok());

        assert_eq!(validate_solid(&Mesh::default()), Err(MeshError::Empty));
        let mut nan = cube();
        nan.vertices[5][1] = f64::NAN;
        assert!(matches!(validate_solid(&nan), Err(MeshError::NonFinite { vertex: 5, .. })));
        let mut oob = cube();
        oob.triangles[7][2] = 8;
        assert!(matches!(validate_solid(&oob), Err(MeshError::IndexOutOfRange { triangle: 7, index: 8, count: 8 })));
        let mut degenerate = cube();
        degenerate.triangles[2] = [1, 1, 2];
        assert!(matches!(validate_solid(&degenerate), Err(MeshError::Degenerate { triangle: 2, count: 1, .. })));
        let mut doubled = cube();
        doubled.triangles.extend(cube().triangles);
        assert!(matches!(validate_solid(&doubled), Err(MeshError::NonManifold { uses: 4, .. })));
        // Two coincident, opposite tetrahedra: closed but no volume... is
        // non-manifold; a flat closed sheet has zero volume instead.
        let flat = Mesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2], [0, 2, 1]],
        };
        assert!(matches!(validate_solid(&flat), Err(MeshError::ZeroVolume { .. })));
    }

    #[test]
    fn inside_points() {
        let idx = MeshIndex::new(&cube()).unwrap();
        // A lattice that hits the cube's edges, vertices and face diagonals
        // in projection exactly.
        for i in -2..=6 {
            for j in -2..=6 {
                for k in -2..=6 {
                    let p = [f64::from(i) * 0.25, f64::from(j) * 0.25, f64::from(k) * 0.25];
                    let strictly_in = p.iter().all(|&c| c > 0.0 && c < 1.0);
                    let strictly_out = p.iter().any(|&c| !(0.0..=1.0).contains(&c));
                    if strictly_in {
                        assert!(idx.contains(p), "{p:?}");
                    }
                    if strictly_out {
                        assert!(!idx.contains(p), "{p:?}");
                    }
                }
            }
        }
        assert!(!idx.contains([f64::NAN, 0.5, 0.5]));
        let t = MeshIndex::new(&tetra()).unwrap();
        assert!(t.contains([0.1, 0.1, 0.1]));
        assert!(t.contains([0.3, 0.3, 0.3]));
        assert!(!t.contains([0.34, 0.34, 0.34]));
        assert!(!t.contains([0.5, 0.5, 0.1]));
        assert!(!t.contains([-0.1, 0.1, 0.1]));
    }

    /// A UV sphere of radius 1 with `n` rings: closed, outward.
    fn sphere(n: u32) -> Mesh {
        let mut vertices = vec![[0.0, 0.0, 1.0]];
        let seg = 2 * n;
        for i in 1..n {
            let th = std::f64::consts::PI * f64::from(i) / f64::from(n);
            for j in 0..seg {
                let ph = 2.0 * std::f64::consts::PI * f64::from(j) / f64::from(seg);
                vertices.push([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]);
            }
        }
        vertices.push([0.0, 0.0, -1.0]);
        let bottom = vertices.len() as u32 - 1;
        let at = |i: u32, j: u32| 1 + (i - 1) * seg + (j % seg);
        let mut triangles = Vec::new();
        for j in 0..seg {
            triangles.push([0, at(1, j), at(1, j + 1)]);
            triangles.push([bottom, at(n - 1, j + 1), at(n - 1, j)]);
        }
        for i in 1..n - 1 {
            for j in 0..seg {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        Mesh { vertices, triangles }
    }

    #[test]
    fn many_queries_on_a_sphere() {
        let m = sphere(64);
        let idx = MeshIndex::new(&m).unwrap();
        let v = idx.stats().volume;
        assert!((v - 4.0 / 3.0 * std::f64::consts::PI).abs() < 0.01, "{v}");
        // 200k points on a lattice (deterministic), away from the surface.
        let mut inside = 0usize;
        let n = 58;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let p = [i, j, k].map(|c| -1.1 + 2.2 * f64::from(c) / f64::from(n - 1));
                    let r = p.vec3().norm();
                    let got = idx.contains(p);
                    if r < 0.99 {
                        assert!(got, "{p:?}");
                    } else if r > 1.0 {
                        assert!(!got, "{p:?}");
                    }
                    inside += usize::from(got);
                }
            }
        }
        assert!(inside > 0);
    }

    /// The boundary of a union of unit voxels, each square face split into
    /// two triangles (alternating diagonals), welded by coordinates.
    fn voxels(cells: &[[i32; 3]]) -> Mesh {
        let mut ids: HashMap<[i32; 3], u32> = HashMap::new();
        let mut mesh = Mesh::default();
        let mut id = |p: [i32; 3], mesh: &mut Mesh| {
            *ids.entry(p).or_insert_with(|| {
                mesh.vertices.push(p.map(f64::from));
                mesh.vertices.len() as u32 - 1
            })
        };
        for (n, &c) in cells.iter().enumerate() {
            for a in 0..3 {
                let (u, v) = ((a + 1) % 3, (a + 2) % 3);
                for side in [0, 1] {
                    let mut nb = c;
                    nb[a] += if side == 1 { 1 } else { -1 };
                    if cells.contains(&nb) {
                        continue;
                    }
                    let mut base = c;
                    base[a] += side;
                    let corner = |du: i32, dv: i32| {
                        let mut p = base;
                        p[u] += du;
                        p[v] += dv;
                        p
                    };
                    let mut q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)];
                    if side == 0 {
                        q.reverse();
                    }
                    let q = q.map(|p| id(p, &mut mesh));
                    if (n + a) % 2 == 0 {
                        mesh.triangles.push([q[0], q[1], q[2]]);
                        mesh.triangles.push([q[0], q[2], q[3]]);
                    } else {
                        mesh.triangles.push([q[1], q[2], q[3]]);
                        mesh.triangles.push([q[1], q[3], q[0]]);
                    }
                }
            }
        }
        mesh
    }

    #[test]
    fn voxel_ring_with_exact_ties() {
        // A 3x3 ring with a hole through it (genus 1), a tower on one
        // corner and a bump underneath: concave, with many projected edges
        // and vertices on the query lattice.
        let mut cells = Vec::new();
        for x in 0..3 {
            for y in 0..3 {
                if (x, y) != (1, 1) {
                    cells.push([x, y, 0]);
                }
            }
        }
        cells.push([0, 0, 1]);
        cells.push([0, 0, 2]);
        cells.push([2, 1, -1]);
        let m = voxels(&cells);
        let idx = MeshIndex::new(&m).unwrap();
        assert!((idx.stats().volume - cells.len() as f64).abs() < 1e-12);
        let filled = |p: [f64; 3]| cells.contains(&p.map(|c| c.floor() as i32));
        let mut checked = 0;
        for i in -4..=16 {
            for j in -4..=16 {
                for k in -8..=16 {
                    let p = [i, j, k].map(|c| f64::from(c) * 0.25);
                    let mut probes = [false; 8];
                    for (n, probe) in probes.iter_mut().enumerate() {
                        let d = [n & 1, (n >> 1) & 1, (n >> 2) & 1].map(|b| if b == 1 { 0.01 } else { -0.01 });
                        *probe = filled([p[0] + d[0], p[1] + d[1], p[2] + d[2]]);
                    }
                    if probes.iter().all(|&b| b) {
                        assert!(idx.contains(p), "{p:?} should be inside");
                        checked += 1;
                    } else if probes.iter().all(|&b| !b) {
                        assert!(!idx.contains(p), "{p:?} should be outside");
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 5000, "{checked}");
    }

    #[test]
    fn rotated_cube_matches_analytic() {
        let (a, b) = (0.7f64, 0.3f64);
        let rot = |p: [f64; 3]| {
            // Rotate about z by a, then about x by b.
            let (sa, ca) = a.sin_cos();
            let (sb, cb) = b.sin_cos();
            let q = [ca * p[0] - sa * p[1], sa * p[0] + ca * p[1], p[2]];
            [q[0], cb * q[1] - sb * q[2], sb * q[1] + cb * q[2]]
        };
        let unrot = |p: [f64; 3]| {
            let (sa, ca) = a.sin_cos();
            let (sb, cb) = b.sin_cos();
            let q = [p[0], cb * p[1] + sb * p[2], -sb * p[1] + cb * p[2]];
            [ca * q[0] + sa * q[1], -sa * q[0] + ca * q[1], q[2]]
        };
        let mut m = cube();
        for v in &mut m.vertices {
            *v = rot(*v);
        }
        let idx = MeshIndex::new(&m).unwrap();
        // A deterministic pseudo-random point cloud.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..100_000 {
            let p = [next() * 3.0 - 1.5, next() * 3.0 - 1.5, next() * 3.0 - 0.5];
            let q = unrot(p);
            let margin = q.iter().map(|&c| c.min(1.0 - c)).fold(f64::INFINITY, f64::min);
            if margin.abs() > 1e-9 {
                assert_eq!(idx.contains(p), margin > 0.0, "{p:?}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            for f in [MeshFormat::Obj, MeshFormat::Stl, MeshFormat::Ply] {
                if let Ok(m) = load_mesh(&bytes, f) {
                    let _ = validate_solid(&m);
                    if let Ok(i) = MeshIndex::new(&m) {
                        let _ = i.contains([0.0; 3]);
                    }
                }
            }
        }

        #[test]
        fn prefixed_garbage_never_panics(
            which in 0usize..3,
            tail in proptest::collection::vec(any::<u8>(), 0..300),
        ) {
            let head: &[u8] = [
                &b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"[..],
                b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list int uint vertex_indices\nend_header\n",
                b"solid x\nfacet normal 0 0 0\nouter loop\n",
            ][which];
            let mut bytes = head.to_vec();
            bytes.extend_from_slice(&tail);
            let f = if which == 2 { MeshFormat::Stl } else { MeshFormat::Ply };
            if let Ok(m) = load_mesh(&bytes, f) {
                let _ = validate_solid(&m);
            }
        }

        #[test]
        fn mutated_files_never_panic(
            which in 0usize..7,
            tetra_not_cube: bool,
            edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        ) {
            let m = if tetra_not_cube { tetra() } else { cube() };
            let files = all_files(&m);
            let (_, bytes, format) = &files[which];
            let mut bytes = bytes.clone();
            for (at, byte) in edits {
                let i = at.index(bytes.len());
                bytes[i] = byte;
            }
            if let Ok(m) = load_mesh(&bytes, *format) {
                if let Ok(idx) = MeshIndex::new(&m) {
                    let _ = idx.contains([0.25, 0.25, 0.25]);
                }
            }
        }

        #[test]
        fn truncations_are_errors(cut in 0.0f64..1.0, which in 0usize..7, tetra_not_cube: bool) {
            let m = if tetra_not_cube { tetra() } else { cube() };
            let files = all_files(&m);
            let (name, bytes, format) = &files[which];
            // Cutting trailing whitespace or the free-text name after
            // `endsolid` leaves a complete file; cut before that.
            let essential = if *name == "stl ascii" {
                bytes.windows(8).position(|w| w == b"endsolid").unwrap() + 8
            } else {
                bytes.trim_ascii_end().len()
            };
            let n = ((essential as f64) * cut) as usize;
            let cut_bytes = &bytes[..n.min(essential - 1)];
            // A truncated file either fails to load or fails validation
            // (an OBJ cut at a line end is a valid but open mesh).
            let ok = load_mesh(cut_bytes, *format).ok().and_then(|m| validate_solid(&m).ok());
            prop_assert!(ok.is_none(), "{} cut at {} still loads as a solid", name, n);
        }
    }

    /// Two closed parts in one mesh: `b` moved by `offset` and appended.
    fn two_parts(a: &Mesh, b: &Mesh, offset: [f64; 3], flip_b: bool) -> Mesh {
        let mut m = a.clone();
        let base = m.vertices.len() as u32;
        m.vertices.extend(b.vertices.iter().map(|p| [p[0] + offset[0], p[1] + offset[1], p[2] + offset[2]]));
        m.triangles.extend(b.triangles.iter().map(|t| {
            let t = t.map(|i| i + base);
            if flip_b { [t[0], t[2], t[1]] } else { t }
        }));
        m
    }

    #[test]
    fn overlapping_parts_are_their_union() {
        let s = sphere(24);
        let m = two_parts(&s, &s, [1.0, 0.3, 0.2], false);
        let idx = MeshIndex::new(&m).unwrap();
        // In the overlap (inside both): winding 2, inside. Parity would
        // call it outside.
        for p in [[0.5, 0.15, 0.1], [0.6, 0.2, 0.0], [0.4, 0.1, 0.2]] {
            assert_eq!(idx.winding(p), 2, "{p:?}");
            assert!(idx.contains(p), "{p:?}");
        }
        // In one part only.
        assert_eq!(idx.winding([-0.5, 0.0, 0.0]), 1);
        assert_eq!(idx.winding([1.6, 0.3, 0.2]), 1);
        // Outside both.
        assert_eq!(idx.winding([0.5, 1.2, -0.9]), 0);
        assert!(!idx.contains([0.5, 1.2, -0.9]));
    }

    /// The winding number along +x by brute force: every triangle, the
    /// sign of each the ray crosses.
    fn brute_winding(m: &Mesh, p: [f64; 3]) -> i64 {
        let ray = Ray { axis: 0, forward: true };
        m.triangles.iter().map(|t| ray.crossing(&t.map(|i| m.vertices[i as usize]), p)).sum()
    }

    #[test]
    fn every_ray_gives_the_same_winding() {
        // Overlapping parts (winding 2) around a cavity (winding 0), the
        // cavity's sphere coarser than the outer ones.
        let s = sphere(16);
        let mut inner = sphere(8);
        for p in &mut inner.vertices {
            *p = p.map(|c| c * 0.4);
        }
        let m = two_parts(&two_parts(&s, &s, [0.9, 0.2, -0.1], false), &inner, [0.0; 3], true);
        let idx = MeshIndex::new(&m).unwrap();
        let (lo, hi) = (idx.stats().bbox_min, idx.stats().bbox_max);
        let mut state = 0x1234_5678_9abc_def1_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut seen = [0usize; 3];
        for _ in 0..3000 {
            let p = [0, 1, 2].map(|k| lo[k] + (hi[k] - lo[k]) * next());
            let w = brute_winding(&m, p);
            for axis in 0..3 {
                for forward in [true, false] {
                    assert_eq!(idx.winding_along(p, Ray { axis, forward }), w, "{p:?} {axis} {forward}");
                }
            }
            assert_eq!(idx.winding(p), w, "{p:?}");
            seen[w.clamp(0, 2) as usize] += 1;
        }
        assert!(seen.iter().all(|&n| n > 50), "{seen:?}");
    }

    #[test]
    fn a_long_mesh_is_queried_across_not_along() {
        let m = long_cylinder(16, 300.0);
        let idx = MeshIndex::new(&m).unwrap();
        assert!(m.triangles.len() > 40_000, "{}", m.triangles.len());
        let (mut across, mut along) = (0usize, 0usize);
        let n = 400;
        for k in 0..n {
            // Points inside, spread along the length.
            let p = [600.0 * (k as f64 + 0.5) / n as f64, 0.3, -0.2];
            let ray = MeshIndex::shortest_way_out(p, idx.stats().bbox_min, idx.stats().bbox_max);
            assert_ne!(ray.axis, 0);
            let (w, visited) = idx.winding_counted(p, ray);
            assert_eq!(w, 1);
            across += visited;
            let (w, visited) = idx.winding_counted(p, Ray { axis: 0, forward: true });
            assert_eq!(w, 1);
            along += visited;
        }
        // Across, a query looks at a few dozen nodes wherever it is; along
        // the length, at every box between it and the end.
        assert!(across / n < 100, "{}", across / n);
        assert!(along > 20 * across, "{along} vs {across}");
    }

    #[test]
    fn inward_inner_surface_is_a_cavity() {
        let outer = sphere(24);
        let mut inner = sphere(12);
        for p in &mut inner.vertices {
            *p = p.map(|c| c * 0.5);
        }
        let m = two_parts(&outer, &inner, [0.0; 3], true);
        let idx = MeshIndex::new(&m).unwrap();
        assert_eq!(idx.winding([0.1, 0.05, 0.0]), 0);
        assert!(!idx.contains([0.1, 0.05, 0.0]));
        assert_eq!(idx.winding([0.75, 0.0, 0.05]), 1);
    }
}
