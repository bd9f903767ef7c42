//! [`MeshError`], why a mesh could not be loaded or is not a valid solid:
//! the readers' errors and the solid check's.

use thiserror::Error;

use super::MeshFormat;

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
