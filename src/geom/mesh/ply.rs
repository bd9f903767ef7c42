//! The Stanford PLY reader: ASCII and binary of either byte order, the
//! vertex positions and face lists, every other property skipped.

use std::io::{BufRead, Read};

use super::read::{io_error, parse_f64, parse_i64, push_fan, show, too_large, words};
use super::{MAX_TRIANGLES, MAX_VERTICES, Mesh, MeshError, MeshFormat};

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

pub(super) fn load_ply<R: BufRead>(reader: &mut R, len: Option<u64>) -> Result<Mesh, MeshError> {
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use crate::geom::mesh::fixtures::{canonical, cube, write_ply_ascii, write_ply_binary};
    use crate::geom::mesh::{MeshError, MeshFormat, load_mesh};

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
}
