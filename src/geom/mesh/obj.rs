//! The Wavefront OBJ reader: `v` and `f` lines, polygons fan-triangulated.

use std::io::BufRead;

use super::read::{Lines, parse_f64, parse_i64, push_fan, show, too_large, words};
use super::{MAX_VERTICES, Mesh, MeshError, MeshFormat};

pub(super) fn load_obj<R: BufRead>(reader: &mut R) -> Result<Mesh, MeshError> {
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use crate::geom::mesh::fixtures::{canonical, cube};
    use crate::geom::mesh::{MeshError, MeshFormat, load_mesh, validate_solid};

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
}
