//! The built-in primitives (`@sphere`, `@box`, ...): their parameters and
//! how their checked arguments become IR shapes. The stdlib's
//! `std::shapes` wraps each one with named parameters and defaults.

use super::types::Ty;
use crate::ir::Shape;
use crate::units::Dim;

/// A built-in primitive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Intrinsic {
    /// `@sphere(radius)`
    Sphere,
    /// `@shell(outer, inner)`
    Shell,
    /// `@box(size)`
    Box,
    /// `@cylinder(radius, height)`
    Cylinder,
    /// `@capsule(from, to, radius)`
    Capsule,
    /// `@torus(major, minor)`
    Torus,
    /// `@cone(radius, height)`
    Cone,
    /// `@point()`
    Point,
    /// `@line(from, to)`
    Line,
    /// `@rect(width, height)`
    Rect,
    /// `@disc(radius)`
    Disc,
    /// `@polygon(points)`
    Polygon,
    /// `@text(text, size)`
    Text,
    /// `@svg(file, height)`
    Svg,
    /// `@mesh(file, size, centre)`
    Mesh,
}

const L: Ty = Ty::Num(Dim::LENGTH);
const P: Ty = Ty::Vec3(Dim::LENGTH);

impl Intrinsic {
    /// Every intrinsic, by name.
    pub const ALL: &'static [(&'static str, Intrinsic)] = &[
        ("sphere", Intrinsic::Sphere),
        ("shell", Intrinsic::Shell),
        ("box", Intrinsic::Box),
        ("cylinder", Intrinsic::Cylinder),
        ("capsule", Intrinsic::Capsule),
        ("torus", Intrinsic::Torus),
        ("cone", Intrinsic::Cone),
        ("point", Intrinsic::Point),
        ("line", Intrinsic::Line),
        ("rect", Intrinsic::Rect),
        ("disc", Intrinsic::Disc),
        ("polygon", Intrinsic::Polygon),
        ("text", Intrinsic::Text),
        ("svg", Intrinsic::Svg),
        ("mesh", Intrinsic::Mesh),
    ];

    /// The intrinsic with this name (without `@`).
    #[must_use]
    pub fn lookup(name: &str) -> Option<Intrinsic> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|(_, i)| *i)
    }

    /// Its name, with `@`.
    #[must_use]
    pub fn name(self) -> String {
        let n = Self::ALL.iter().find(|(_, i)| *i == self).map_or("?", |(n, _)| n);
        format!("@{n}")
    }

    /// Its parameters: name, type, whether it must be positive.
    #[must_use]
    pub fn params(self) -> Vec<(&'static str, Ty, bool)> {
        match self {
            Intrinsic::Sphere | Intrinsic::Disc => vec![("radius", L, true)],
            // The inner radius may be 0 (a ball); the call checks it lies
            // below the outer one.
            Intrinsic::Shell => vec![("outer", L, true), ("inner", L, false)],
            Intrinsic::Box => vec![("size", P, true)],
            Intrinsic::Cylinder | Intrinsic::Cone => vec![("radius", L, true), ("height", L, true)],
            Intrinsic::Capsule => vec![("from", P, false), ("to", P, false), ("radius", L, true)],
            Intrinsic::Torus => vec![("major", L, true), ("minor", L, true)],
            Intrinsic::Point => vec![],
            Intrinsic::Line => vec![("from", P, false), ("to", P, false)],
            Intrinsic::Rect => vec![("width", L, true), ("height", L, true)],
            Intrinsic::Polygon => {
                vec![("points", Ty::List(Box::new(Ty::Vec2(Dim::LENGTH))), false)]
            }
            Intrinsic::Text => vec![("text", Ty::Str, false), ("size", L, true)],
            Intrinsic::Svg => vec![("file", Ty::Str, false), ("height", L, true)],
            Intrinsic::Mesh => vec![("file", Ty::Str, false), ("size", L, true), ("centre", Ty::Bool, false)],
        }
    }

    /// Builds the shape from checked numbers (for the file-less intrinsics).
    /// `nums` holds the scalar and vector arguments flattened in order.
    #[must_use]
    pub fn build(self, nums: &[f64]) -> Option<Shape> {
        let v3 = |i: usize| -> Option<[f64; 3]> { Some([*nums.get(i)?, *nums.get(i + 1)?, *nums.get(i + 2)?]) };
        Some(match self {
            Intrinsic::Sphere => Shape::Sphere { radius: *nums.first()? },
            Intrinsic::Shell => Shape::Shell { outer: *nums.first()?, inner: *nums.get(1)? },
            Intrinsic::Box => Shape::Box { size: v3(0)? },
            Intrinsic::Cylinder => Shape::Cylinder { radius: *nums.first()?, height: *nums.get(1)? },
            Intrinsic::Capsule => Shape::Capsule { from: v3(0)?, to: v3(3)?, radius: *nums.get(6)? },
            Intrinsic::Torus => Shape::Torus { major: *nums.first()?, minor: *nums.get(1)? },
            Intrinsic::Cone => Shape::Cone { radius: *nums.first()?, height: *nums.get(1)? },
            Intrinsic::Point => Shape::Point,
            Intrinsic::Line => Shape::Line { from: v3(0)?, to: v3(3)? },
            Intrinsic::Rect => Shape::Rect { size: [*nums.first()?, *nums.get(1)?] },
            Intrinsic::Disc => Shape::Disc { radius: *nums.first()? },
            Intrinsic::Polygon | Intrinsic::Text | Intrinsic::Svg | Intrinsic::Mesh => return None,
        })
    }
}
