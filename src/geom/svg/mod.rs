//! SVG outlines: path data, basic shapes and transforms, flattened to closed
//! polygons for the area passes.
//!
//! [`load_svg`] scans an SVG document (a small tag and attribute scanner, not
//! a full XML parser), takes the fill region of every `<path>`, `<polygon>`,
//! `<polyline>`, `<rect>`, `<circle>` and `<ellipse>`, applies `transform`
//! attributes (all six SVG transform functions, nested through `<g>` and
//! `<a>`), flattens curves to polylines within a chord tolerance, flips Y
//! (SVG's y axis points down; the result's points up) and returns closed
//! [`Polygon`]s in the root's viewport units (see `viewBox` below).
//! [`load_svg_fills`] keeps each shape's polygons together with its
//! `fill-rule`, as SVG fills them: each shape under its own rule, the
//! drawing the union of its shapes. [`contains`] tests points with the
//! even-odd rule, [`contains_with`] with either rule, [`contains_fills`] a
//! drawing's shapes, and [`PolygonIndex`] answers the same faster for many
//! queries.
//!
//! What is deliberately not done, and how it is reported:
//!
//! * Elements that would draw something this module cannot reproduce
//!   (`<text>`, `<use>`, `<image>`, `<switch>`, `<foreignObject>`, nested
//!   `<svg>`) and the attributes `clip-path` and `mask`, and CSS transforms
//!   in `style`, make [`load_svg`] fail with [`SvgError::Unsupported`] listing
//!   them all, rather than silently give a different shape.
//! * Paint is ignored: every shape contributes its fill region whatever its
//!   `fill`, `stroke`, `opacity` or `visibility`. `display="none"` (as an
//!   attribute or in `style`) hides an element and its children.
//! * Elements that are never rendered directly (`<defs>`, `<symbol>`,
//!   `<clipPath>`, `<mask>`, `<marker>`, `<pattern>`, gradients, `<title>`,
//!   `<metadata>`, ...) and unknown or foreign-namespace elements are
//!   skipped with their children; `<line>` has no fill region.
//! * `<style>` sheets (CSS selectors) are not applied.
//! * The root `<svg>`'s `viewBox` maps user units to the viewport as SVG
//!   specifies: scaled to `width` and `height` (absolute lengths, in px;
//!   one missing or a percentage takes the viewBox's aspect ratio, both
//!   missing keep the viewBox's size) and aligned by
//!   `preserveAspectRatio` (`none`, or `xMinYMin` ... `xMaxYMax` with
//!   `meet` or `slice`). Content outside the viewport (the rectangle of
//!   `width` by `height`, or of the viewBox's size) is clipped away, as the
//!   root `<svg>` clips it. Without a `viewBox`, points are in user units,
//!   clipped to `width` by `height` when both are absolute lengths.
//! * `fill-rule` (`nonzero`, SVG's default, or `evenodd`; an attribute or
//!   in `style`, inherited through groups) applies to each shape's own
//!   subpaths; separate shapes never cancel each other.

//!
//! This file holds the output types and the error; the work is in `lex`
//! (the number and separator cursor), `path` (path data parsed and
//! flattened), `transform` (the affine maps of `transform`), `xml` (the tag
//! scanner), `document` (the elements, the viewport and the clip) and
//! `inside` (the point tests and [`PolygonIndex`]).

use thiserror::Error;

mod document;
mod inside;
mod lex;
mod path;
mod transform;
mod xml;

#[cfg(test)]
mod fixtures;

pub use document::{load_svg, load_svg_fills, load_svg_fills_with_tolerance, load_svg_with_tolerance};
pub use inside::{PolygonIndex, contains, contains_fills, contains_with};
pub use path::flatten_path;

/// Default chord tolerance for [`load_svg`]: the largest distance between a
/// curve and its polyline, in user units of the output.
pub const DEFAULT_TOLERANCE: f64 = 0.01;

/// The most points [`load_svg`] produces before giving up.
pub const MAX_POINTS: usize = 10_000_000;

/// The most line segments one curve is flattened into.
const MAX_CURVE_SEGMENTS: f64 = 1_000_000.0;

type P = [f64; 2];

/// A closed polygon: the last point joins the first (it is not repeated).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Polygon {
    /// Corner points, in order.
    pub points: Vec<[f64; 2]>,
}

impl Polygon {
    /// Signed area (shoelace formula): positive when the points run
    /// counter-clockwise in a y-up frame.
    pub fn area(&self) -> f64 {
        let n = self.points.len();
        let mut twice = 0.0;
        for i in 0..n {
            let a = self.points[i];
            let b = self.points[(i + 1) % n];
            twice += a[0] * b[1] - b[0] * a[1];
        }
        0.5 * twice
    }
}

/// How overlapping outlines combine into a filled region.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FillRule {
    /// Inside when a ray from the point crosses the outlines an odd number
    /// of times (SVG `fill-rule="evenodd"`).
    #[default]
    EvenOdd,
    /// Inside when the outlines wind around the point a nonzero number of
    /// times (SVG `fill-rule="nonzero"`).
    NonZero,
}

/// One shape of a drawing: its closed subpaths and the rule that fills them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Fill {
    /// The shape's `fill-rule`.
    pub rule: FillRule,
    /// Its subpaths, flattened.
    pub polygons: Vec<Polygon>,
}

/// Why an SVG document or path could not be turned into polygons.
///
/// Line numbers are 1-based lines of the SVG file; character positions in
/// path data are 1-based within the attribute value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SvgError {
    /// The document's markup is broken, or it is not SVG.
    #[error("line {line}: {message}")]
    Xml {
        /// 1-based line number.
        line: usize,
        /// What is wrong, in words.
        message: String,
    },

    /// An attribute whose value cannot be used.
    #[error("line {line}: <{element}> attribute '{attribute}': {message}")]
    Attribute {
        /// 1-based line number of the element.
        line: usize,
        /// The element's name.
        element: String,
        /// The attribute's name.
        attribute: String,
        /// What is wrong, in words.
        message: String,
    },

    /// Path data (a `d` attribute) that does not follow the grammar.
    #[error("path data at character {position}: {message}")]
    PathData {
        /// 1-based character position in the path data.
        position: usize,
        /// What is wrong, in words.
        message: String,
    },

    /// Features that would be drawn wrongly if ignored.
    #[error(
        "the SVG uses features the compiler does not support, so its shape would come out wrong: {}; \
         convert them to paths (e.g. Inkscape's \"Object to Path\" and \"Stroke to Path\")",
        .0.join("; ")
    )]
    Unsupported(Vec<String>),

    /// A document with no filled shape.
    #[error(
        "the SVG has no filled shapes (<path>, <polygon>, <polyline>, <rect>, <circle> or <ellipse> \
         with an area)"
    )]
    NoShapes,

    /// Every filled shape lies outside the root's viewport.
    #[error(
        "all {shapes} filled shape(s) lie outside the drawing's viewport ({width} by {height} \
         from its top left corner), which clips them away; move them inside it, or widen the \
         `viewBox` (or `width` and `height`)"
    )]
    OutsideViewport {
        /// How many shapes were drawn before clipping.
        shapes: usize,
        /// The viewport's width, in its units.
        width: f64,
        /// Its height.
        height: f64,
    },

    /// Flattening would produce more than [`MAX_POINTS`] points.
    #[error(
        "flattening the curves needs more than {limit} points at a tolerance of {tolerance}; \
         use a larger tolerance or a simpler drawing"
    )]
    TooManyPoints {
        /// The limit.
        limit: usize,
        /// The tolerance in use.
        tolerance: f64,
    },

    /// A tolerance that is not a positive finite number.
    #[error("the curve tolerance must be a positive finite number, not {0}")]
    BadTolerance(f64),
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::geom::svg::fixtures::DOC;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn random_path_data_never_panics(d in "[MmLlHhVvCcSsQqTtAaZz0-9 .,eE+-]{0,60}") {
            if let Ok(polys) = flatten_path(&d, 0.01) {
                let _ = contains(&polys, [0.5, 0.5]);
            }
        }

        #[test]
        fn random_documents_never_panic(body in "[<>/=\"' a-z0-9!?\\[\\]&;#-]{0,120}") {
            let _ = load_svg(&body);
            let _ = load_svg(&format!("<svg>{body}</svg>"));
            let _ = load_svg(&format!("<svg><path d=\"{body}\"/></svg>"));
        }

        #[test]
        fn truncated_documents_never_panic(cut in 0usize..2000) {
            let end = DOC.char_indices().map(|(i, _)| i).rfind(|&i| i <= cut).unwrap_or(0);
            let r = load_svg(&DOC[..end]);
            // Cut anywhere before the closing tag, the document is incomplete.
            if end < DOC.trim_end().len() - "</svg>".len() {
                prop_assert!(r.is_err());
            }
        }
    }
}
