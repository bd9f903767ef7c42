//! The standard library: `.show` files shipped inside the compiler and
//! imported as `std::NAME`.

/// Every stdlib module: its path and its source.
pub const MODULES: &[(&str, &str)] = &[
    ("std::vehicles", include_str!("../stdlib/vehicles.show")),
    ("std::shapes", include_str!("../stdlib/shapes.show")),
    ("std::colors", include_str!("../stdlib/colors.show")),
];

/// The source of a stdlib module.
#[must_use]
pub fn source(module: &str) -> Option<&'static str> {
    MODULES.iter().find(|(m, _)| *m == module).map(|(_, s)| *s)
}

/// The stdlib's module paths.
#[must_use]
pub fn module_names() -> Vec<&'static str> {
    MODULES.iter().map(|(m, _)| *m).collect()
}

/// Every name the stdlib defines, with its module. Read from the sources
/// without parsing: a name is what follows `vehicle`, `shape` or `let` at
/// the start of a line.
#[must_use]
pub fn all_exports() -> Vec<(&'static str, &'static str)> {
    let mut out = Vec::new();
    for (m, src) in MODULES {
        for line in src.lines() {
            for kw in ["vehicle ", "shape ", "let "] {
                if let Some(rest) = line.strip_prefix(kw) {
                    let end = rest.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(rest.len());
                    if end > 0 {
                        out.push((*m, &rest[..end]));
                    }
                }
            }
        }
    }
    out
}

/// The module that defines `name`, if any.
#[must_use]
pub fn exporter(name: &str) -> Option<&'static str> {
    all_exports().into_iter().find(|(_, n)| *n == name).map(|(m, _)| m)
}
