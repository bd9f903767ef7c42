//! The project's one vector and rotation arithmetic, on nalgebra: the type
//! aliases the passes use and the few operations nalgebra lacks.
//!
//! Positions, velocities and accelerations are [`Vec3`] (`Vector3<f64>`,
//! or [`Point3`] where a position must not be added to another); a
//! vehicle's attitude is a [`Rotation`] (`Rotation3<f64>`), or a
//! [`Quaternion`] where one is stored. The IR and the files keep plain
//! `[f64; 3]` arrays, so that no format changes: they convert at the
//! boundary (`Vec3::from(a)`, `<[f64; 3]>::from(v)`, both free).
//!
//! nalgebra's `dot`, `cross`, `norm` and `norm_squared` of a 3-vector sum
//! in the order `x + y + z`, as every helper this module replaces did, so
//! results are bit for bit those of the hand-written arrays.
//!
//! **A zero vector has no direction.** [`unit_or`] is the one rule: a
//! vector at most [`TINY`] long gives the caller's fallback; any other is
//! scaled by the reciprocal of its length (`v · (1/|v|)`).

/// A 3-vector: a position, velocity, acceleration or direction, SI units.
pub type Vec3 = nalgebra::Vector3<f64>;

/// A point in space, m.
pub type Point3 = nalgebra::Point3<f64>;

/// A 3×3 matrix.
pub type Mat3 = nalgebra::Matrix3<f64>;

/// A rotation (a vehicle's attitude: body to world).
pub type Rotation = nalgebra::Rotation3<f64>;

/// A rotation as a unit quaternion.
pub type Quaternion = nalgebra::UnitQuaternion<f64>;

/// Below this length, m (or whatever unit the vector has), a vector has no
/// direction (see [`unit_or`]).
pub const TINY: f64 = 1e-12;

/// `v / |v|`, or `fallback` when `v` is at most [`TINY`] long (or NaN):
/// the one rule for a vector without a direction.
#[must_use]
#[inline]
pub fn unit_or(v: Vec3, fallback: Vec3) -> Vec3 {
    try_unit(v).unwrap_or(fallback)
}

/// `v / |v|`, or `None` when `v` is at most [`TINY`] long (or NaN): the
/// rule of [`unit_or`], for a caller whose fallback depends on it.
#[must_use]
#[inline]
pub fn try_unit(v: Vec3) -> Option<Vec3> {
    let n = v.norm();
    (n > TINY).then(|| v * (1.0 / n))
}

/// `v` scaled down to at most `max` long (unchanged when shorter, or when
/// zero).
#[must_use]
#[inline]
pub fn clamp_norm(v: Vec3, max: f64) -> Vec3 {
    let n = v.norm();
    if n > max && n > 0.0 { v * (max / n) } else { v }
}

/// The length of `p` (any dimension) without overflow where the squares
/// would (1e200 m), by repeated `hypot`; NaN stays NaN.
#[must_use]
pub fn hypot_len(p: &[f64]) -> f64 {
    p.iter().fold(0.0, |a, x| a.hypot(*x))
}

/// A plain `[f64; 3]` (the IR's, a file's) as a [`Vec3`], for arithmetic
/// on it where it is kept as an array: `a.vec3() - b.vec3()`.
pub trait AsVec3 {
    /// The same three numbers as a [`Vec3`].
    fn vec3(self) -> Vec3;
}

impl AsVec3 for [f64; 3] {
    #[inline]
    fn vec3(self) -> Vec3 {
        Vec3::from(self)
    }
}

/// |a − b|² of two plain points (the IR's arrays).
#[must_use]
#[inline]
pub fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (Vec3::from(a) - Vec3::from(b)).norm_squared()
}

/// A colour, linear RGB in [0, 1] each: not a position, though it is three
/// numbers too. Written to files as a plain array (and as nothing while
/// [`colour_blind`] runs).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize)]
#[serde(transparent)]
pub struct Rgb(pub [f64; 3]);

thread_local! {
    static BLIND: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` with every [`Rgb`] it serialises written as nothing (a unit):
/// what the pass cache keys a show's positions by, since no position
/// depends on a colour's value.
pub fn colour_blind<T>(f: impl FnOnce() -> T) -> T {
    let before = BLIND.with(|b| b.replace(true));
    let out = f();
    BLIND.with(|b| b.set(before));
    out
}

impl serde::Serialize for Rgb {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if BLIND.with(std::cell::Cell::get) { s.serialize_unit() } else { self.0.serialize(s) }
    }
}

impl Rgb {
    /// White, every channel full.
    pub const WHITE: Rgb = Rgb([1.0; 3]);

    /// Red, 0-1.
    #[must_use]
    pub fn r(self) -> f64 {
        self.0[0]
    }

    /// Green, 0-1.
    #[must_use]
    pub fn g(self) -> f64 {
        self.0[1]
    }

    /// Blue, 0-1.
    #[must_use]
    pub fn b(self) -> f64 {
        self.0[2]
    }

    /// `f` of each channel.
    #[must_use]
    pub fn map(self, f: impl FnMut(f64) -> f64) -> Rgb {
        Rgb(self.0.map(f))
    }

    /// The channels as bytes, 0-255 (clamped to 0-1 first, rounded).
    #[must_use]
    pub fn to_bytes(self) -> [u8; 3] {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        self.0.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)
    }
}

impl From<[f64; 3]> for Rgb {
    fn from(c: [f64; 3]) -> Rgb {
        Rgb(c)
    }
}

impl From<Rgb> for [f64; 3] {
    fn from(c: Rgb) -> [f64; 3] {
        c.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_colour_is_written_as_a_plain_array_and_read_back() {
        let c = Rgb([1.0, 0.5, 0.0]);
        assert_eq!(serde_json::to_string(&c).unwrap(), "[1.0,0.5,0.0]");
        assert_eq!(serde_json::to_string(&c).unwrap(), serde_json::to_string(&c.0).unwrap());
        assert_eq!(ron::to_string(&c).unwrap(), ron::to_string(&c.0).unwrap());
        assert_eq!(serde_json::from_str::<Rgb>("[1.0,0.5,0.0]").unwrap(), c);
        assert_eq!((c.r(), c.g(), c.b()), (1.0, 0.5, 0.0));
    }

    #[test]
    fn a_colour_becomes_bytes_clamped_and_rounded() {
        assert_eq!(Rgb([1.0, 0.5, 0.0]).to_bytes(), [255, 128, 0]);
        assert_eq!(Rgb([2.0, -1.0, 0.1]).to_bytes(), [255, 0, 26]);
        assert_eq!(Rgb::WHITE.map(|x| x * 0.5), Rgb([0.5; 3]));
    }

    #[test]
    fn a_zero_vector_gives_the_fallback_and_others_their_direction() {
        let f = Vec3::new(0.0, 0.0, 1.0);
        assert_eq!(unit_or(Vec3::zeros(), f), f);
        assert_eq!(unit_or(Vec3::new(1e-13, 0.0, 0.0), f), f);
        assert_eq!(unit_or(Vec3::new(f64::NAN, 0.0, 0.0), f), f);
        assert_eq!(unit_or(Vec3::new(0.0, 0.0, -4.0), f), Vec3::new(0.0, 0.0, -1.0));
        let u = unit_or(Vec3::new(3.0, 0.0, 4.0), f);
        assert!((u - Vec3::new(0.6, 0.0, 0.8)).norm() < 1e-15);
        assert_eq!(try_unit(Vec3::zeros()), None);
    }

    #[test]
    fn nalgebras_sums_are_the_hand_written_ones() {
        // The bits the replaced helpers gave: x + y + z in that order.
        let (a, b) = ([0.1, 0.7, -1e-9], [3.3, -0.2, 1e9]);
        let (va, vb) = (Vec3::from(a), Vec3::from(b));
        assert_eq!(va.dot(&vb).to_bits(), (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).to_bits());
        assert_eq!(va.norm().to_bits(), (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt().to_bits());
        let c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
        assert_eq!(<[f64; 3]>::from(va.cross(&vb)), c);
    }

    #[test]
    fn clamp_and_hypot() {
        assert!((clamp_norm(Vec3::new(3.0, 4.0, 0.0), 1.0) - Vec3::new(0.6, 0.8, 0.0)).norm() < 1e-15);
        assert_eq!(clamp_norm(Vec3::new(0.3, 0.4, 0.0), 1.0), Vec3::new(0.3, 0.4, 0.0));
        assert_eq!(clamp_norm(Vec3::zeros(), 0.0), Vec3::zeros());
        assert!((hypot_len(&[1e200, 1e200]) / (1e200 * 2f64.sqrt()) - 1.0).abs() < 1e-15);
        assert!(hypot_len(&[f64::NAN, 1.0]).is_nan());
    }
}
