//! Affine maps of 3-D space (a 3×3 matrix and a translation): how a shape's
//! transforms (`at`, `rotate`, `scale`) place its primitives in the world.

use crate::math::AsVec3;

/// `p ↦ m·p + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    /// The linear part, row-major.
    pub m: [[f64; 3]; 3],
    /// The translation.
    pub t: [f64; 3],
}

impl Default for Affine {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Affine {
    /// The identity.
    pub const IDENTITY: Affine = Affine { m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], t: [0.0; 3] };

    /// A translation.
    #[must_use]
    pub fn translation(t: [f64; 3]) -> Self {
        Affine { t, ..Self::IDENTITY }
    }

    /// A scaling about the origin.
    #[must_use]
    pub fn scaling(k: [f64; 3]) -> Self {
        Affine { m: [[k[0], 0.0, 0.0], [0.0, k[1], 0.0], [0.0, 0.0, k[2]]], t: [0.0; 3] }
    }

    /// A rotation about the origin: first about X by `a[0]`, then about Y
    /// by `a[1]`, then about Z by `a[2]` (radians, right-handed).
    #[must_use]
    pub fn rotation(a: [f64; 3]) -> Self {
        let (sx, cx) = a[0].sin_cos();
        let (sy, cy) = a[1].sin_cos();
        let (sz, cz) = a[2].sin_cos();
        let rx = [[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]];
        let ry = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
        let rz = [[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]];
        Affine { m: mat_mul(&rz, &mat_mul(&ry, &rx)), t: [0.0; 3] }
    }

    /// `self ∘ other`: apply `other` first, then `self`.
    #[must_use]
    pub fn then_after(&self, other: &Affine) -> Affine {
        Affine { m: mat_mul(&self.m, &other.m), t: (self.apply_linear(other.t).vec3() + self.t.vec3()).into() }
    }

    /// The image of a point.
    #[must_use]
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        (self.apply_linear(p).vec3() + self.t.vec3()).into()
    }

    /// The image of a vector (no translation).
    #[must_use]
    pub fn apply_linear(&self, p: [f64; 3]) -> [f64; 3] {
        let m = &self.m;
        [
            m[0][0] * p[0] + m[0][1] * p[1] + m[0][2] * p[2],
            m[1][0] * p[0] + m[1][1] * p[1] + m[1][2] * p[2],
            m[2][0] * p[0] + m[2][1] * p[1] + m[2][2] * p[2],
        ]
    }

    /// The determinant of the linear part (the factor volumes scale by).
    #[must_use]
    pub fn det(&self) -> f64 {
        let m = &self.m;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }

    /// The inverse map, if the linear part is invertible.
    #[must_use]
    pub fn inverse(&self) -> Option<Affine> {
        let d = self.det();
        if !d.is_finite() || d.abs() < 1e-300 {
            return None;
        }
        let m = &self.m;
        let c = |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
        let inv = [
            [c(1, 1, 2, 2) / d, -c(0, 1, 2, 2) / d, c(0, 1, 1, 2) / d],
            [-c(1, 0, 2, 2) / d, c(0, 0, 2, 2) / d, -c(0, 0, 1, 2) / d],
            [c(1, 0, 2, 1) / d, -c(0, 0, 2, 1) / d, c(0, 0, 1, 1) / d],
        ];
        let a = Affine { m: inv, t: [0.0; 3] };
        let t = a.apply_linear(self.t);
        Some(Affine { m: inv, t: [-t[0], -t[1], -t[2]] })
    }

    /// How much the map stretches areas in the local X-Z plane (where flat
    /// shapes lie): |m·x̂ × m·ẑ|.
    #[must_use]
    pub fn xz_area_factor(&self) -> f64 {
        let ex = self.apply_linear([1.0, 0.0, 0.0]);
        let ez = self.apply_linear([0.0, 0.0, 1.0]);
        ex.vec3().cross(&ez.vec3()).norm()
    }

    /// How much the map stretches the vector `v`.
    #[must_use]
    pub fn stretch(&self, v: [f64; 3]) -> f64 {
        self.apply_linear(v).vec3().norm()
    }
}

fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::dist2;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        dist2(a, b) < 1e-20
    }

    #[test]
    fn rotation_order_is_x_then_y_then_z() {
        let h = std::f64::consts::FRAC_PI_2;
        // X by 90°: y → z; then Z by 90°: z stays.
        let r = Affine::rotation([h, 0.0, h]);
        assert!(close(r.apply([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]));
        // x: X leaves it, Z by 90° takes it to y.
        assert!(close(r.apply([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
    }

    #[test]
    fn composition_and_inverse() {
        let a = Affine::translation([1.0, 2.0, 3.0])
            .then_after(&Affine::rotation([0.3, -0.7, 1.1]))
            .then_after(&Affine::scaling([2.0, 0.5, 3.0]));
        let p = [0.4, -1.5, 2.25];
        let back = a.inverse().unwrap().apply(a.apply(p));
        assert!(close(back, p), "{back:?}");
        assert!((a.det() - 3.0).abs() < 1e-12);
        assert!(Affine::scaling([1.0, 0.0, 1.0]).inverse().is_none());
    }

    #[test]
    fn flat_area_factor() {
        let a = Affine::scaling([2.0, 7.0, 3.0]);
        assert!((a.xz_area_factor() - 6.0).abs() < 1e-12);
        let r = Affine::rotation([0.4, 0.2, -1.0]);
        assert!((r.xz_area_factor() - 1.0).abs() < 1e-12);
    }
}
