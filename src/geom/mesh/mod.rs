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
//!
//! This file holds the mesh type, the formats and the entry points; one file
//! a format reads it (`obj`, `stl`, `ply`, sharing `read`), `error` holds
//! the error type, `validate` the solid check and `index` the inside test.

use std::fmt;
use std::io::BufRead;

mod error;
mod index;
mod obj;
mod ply;
mod read;
mod stl;
mod validate;

#[cfg(test)]
mod fixtures;

use obj::load_obj;
use ply::load_ply;
use stl::load_stl;

pub use error::MeshError;
pub use index::{MeshIndex, long_cylinder};
pub use validate::validate_solid;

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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::fixtures::*;
    use super::*;
    use proptest::prelude::*;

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
    fn from_extension() {
        assert_eq!(MeshFormat::from_extension("OBJ"), Some(MeshFormat::Obj));
        assert_eq!(MeshFormat::from_extension(".stl"), Some(MeshFormat::Stl));
        assert_eq!(MeshFormat::from_extension("Ply"), Some(MeshFormat::Ply));
        assert_eq!(MeshFormat::from_extension("3ds"), None);
        assert_eq!(MeshFormat::from_extension(""), None);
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
}
