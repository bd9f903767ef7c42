//! Test fixtures of the SVG unit tests: a path flattened finely, the area
//! of polygons, and a document exercising most of what is read.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::Polygon;
use super::path::flatten_path;

pub(super) fn flat(d: &str) -> Vec<Polygon> {
    flatten_path(d, 1e-4).unwrap_or_else(|e| panic!("{d}: {e}"))
}

pub(super) fn area(polys: &[Polygon]) -> f64 {
    polys.iter().map(|p| p.area().abs()).sum()
}

// No viewBox and no size, so nothing is clipped: shapes lie at
// negative x and past x = 100.
pub(super) const DOC: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd" [
  <!ENTITY x "y">
]>
<!-- a comment with <path d="M0 0 h9 v9 z"/> in it -->
<svg xmlns="http://www.w3.org/2000/svg">
  <title>test &amp; such</title>
  <defs><path id="hidden" d="M0 0 h50 v50 h-50 z"/></defs>
  <path d='M0 0 H10 V10 H0 Z' fill="none" stroke="black"/>
  <g transform="translate(100, 0)">
<rect x="0" y="0" width="10" height="20"/>
<g transform="scale(2)"><polygon points="0,0 1,0 1,1"/></g>
  </g>
  <rect x="0" y="50" width="10" height="10" rx="2"/>
  <circle cx="50" cy="50" r="5"></circle>
  <ellipse cx="0" cy="0" rx="2" ry="1" transform="rotate(90)"/>
  <polyline points="0 0, 3 0, 3 3"/>
  <line x1="0" y1="0" x2="9" y2="9"/>
  <path d="M0 0 h1 v1 z" display="none"/>
  <g style="display: none"><rect width="5" height="5"/></g>
  <sodipodi:namedview xmlns:sodipodi="x"><inkscape:grid/></sodipodi:namedview>
  <![CDATA[ <rect width="1000" height="1000"/> ]]>
</svg>
"#;
