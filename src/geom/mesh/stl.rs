//! The STL reader, binary or ASCII, welding identical vertices so that the
//! solid check can see closed edges.

use std::collections::HashMap;
use std::io::{BufRead, Read};

use super::read::{Lines, io_error, parse_f64, show, too_large, words};
use super::{MAX_TRIANGLES, MAX_VERTICES, Mesh, MeshError, MeshFormat};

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

pub(super) fn load_stl<R: BufRead>(reader: &mut R, len: Option<u64>) -> Result<Mesh, MeshError> {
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use crate::geom::mesh::fixtures::{cube, tetra, write_stl_ascii, write_stl_binary};
    use crate::geom::mesh::{MeshError, MeshFormat, load_mesh, validate_solid};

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
}
