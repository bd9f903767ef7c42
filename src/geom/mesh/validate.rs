//! [`validate_solid`]: is a mesh a closed, consistently oriented solid, and
//! its measures.

use crate::math::AsVec3;

use super::{DEGENERATE_AREA, Mesh, MeshError, MeshStats, ZERO_VOLUME};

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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::geom::mesh::MeshIndex;
    use crate::geom::mesh::fixtures::cube;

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
}
