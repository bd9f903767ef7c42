//! Test fixtures of the mesh readers' and the inside test's unit tests: a
//! cube and a tetrahedron, and each written in every format.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::{Mesh, MeshFormat};

pub(super) fn cube() -> Mesh {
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

pub(super) fn tetra() -> Mesh {
    Mesh {
        vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    }
}

/// The triangles as coordinate triples, each rotated to start at its
/// smallest vertex (keeping orientation), sorted: equal for equal meshes
/// regardless of vertex numbering.
pub(super) fn canonical(m: &Mesh) -> Vec<[[u64; 3]; 3]> {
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

pub(super) fn write_obj(m: &Mesh) -> Vec<u8> {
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

pub(super) fn write_stl_ascii(m: &Mesh) -> Vec<u8> {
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

pub(super) fn write_stl_binary(m: &Mesh, header: &[u8]) -> Vec<u8> {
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

pub(super) fn write_ply_ascii(m: &Mesh) -> Vec<u8> {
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

pub(super) fn write_ply_binary(m: &Mesh, big: bool) -> Vec<u8> {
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

pub(super) fn all_files(m: &Mesh) -> Vec<(&'static str, Vec<u8>, MeshFormat)> {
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
