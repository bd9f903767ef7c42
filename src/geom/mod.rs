//! Placeholder until the geometry module lands (mesh, SVG, font).
#![allow(missing_docs, clippy::missing_errors_doc)]
pub mod font {
    pub fn glyph(c: char) -> Option<&'static [u8; 7]> {
        (' '..='~').contains(&c).then_some(&[0; 7])
    }
}
pub mod svg {
    pub struct Polygon;
    pub fn load_svg(_t: &str) -> Result<Vec<Polygon>, String> {
        Ok(vec![Polygon])
    }
}
pub mod mesh {
    #[derive(Clone, Copy)]
    pub enum MeshFormat {
        Obj,
        Stl,
        Ply,
    }
    impl MeshFormat {
        pub fn from_extension(e: &str) -> Option<Self> {
            match e.to_ascii_lowercase().as_str() {
                "obj" => Some(Self::Obj),
                "stl" => Some(Self::Stl),
                "ply" => Some(Self::Ply),
                _ => None,
            }
        }
    }
    pub struct Mesh;
    pub fn load_mesh(_b: &[u8], _f: MeshFormat) -> Result<Mesh, String> {
        Ok(Mesh)
    }
    pub fn validate_solid(_m: &Mesh) -> Result<(), String> {
        Ok(())
    }
}
