//! Shapes for the front end: meshes, SVG outlines and the built-in text font.
//!
//! Shapes in a show come from files ([`mesh`] for OBJ/STL/PLY solids, [`svg`]
//! for 2-D outlines) and from text ([`font`] for `text("...")`). Everything
//! here is pure and deterministic and never panics on any input: a bad file
//! gives an error that says what is wrong and where in the file, and the
//! caller attaches the span of the reference in the `.show` script.

pub mod affine;
pub mod assets;
pub mod font;
pub mod kdtree;
pub mod mesh;
pub mod svg;
