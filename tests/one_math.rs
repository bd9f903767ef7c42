//! The house keeps one of each: one vector arithmetic (`geom::math`, on
//! nalgebra), one colour type (`geom::math::Rgb`), one k-d tree
//! (`geom::kdtree`), and the ORCA benchmark times the simulation's own
//! step. Read from the sources, so a helper written again in another
//! module fails here.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Whether `line` defines `what` as a whole word (`fn dot(`, `type V3 `).
fn defines(line: &str, keyword: &str, name: &str) -> bool {
    let pattern = format!("{keyword} {name}");
    line.match_indices(&pattern).any(|(at, _)| {
        let before = line[..at].chars().next_back();
        let after = line[at + pattern.len()..].chars().next();
        !before.is_some_and(|c| c.is_alphanumeric() || c == '_')
            && !after.is_some_and(|c| c.is_alphanumeric() || c == '_')
    })
}

#[test]
fn vector_helpers_and_trees_are_defined_once() {
    let mut files = vec![];
    sources(&root().join("src"), &mut files);
    let mut found = vec![];
    for f in &files {
        let rel = f.strip_prefix(root()).unwrap().to_string_lossy().replace('\\', "/");
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            let mut hit = |what: &str| found.push(format!("{rel}:{}: {what}", n + 1));
            if rel != "src/geom/math.rs" {
                for name in ["dot", "cross", "norm", "sub", "unit"] {
                    if defines(line, "fn", name) {
                        hit(name);
                    }
                }
                for (keyword, name) in [("type", "V3"), ("struct", "V3")] {
                    if defines(line, keyword, name) {
                        hit(name);
                    }
                }
            }
            // A colour is its own type, not three numbers typed as a position.
            if defines(line, "type", "Rgb") || rel != "src/geom/math.rs" && defines(line, "struct", "Rgb") {
                hit("Rgb, the colour, defined outside geom::math");
            }
            if rel != "src/geom/kdtree.rs" && defines(line, "struct", "KdTree") {
                hit("a second k-d tree");
            }
            if defines(line, "struct", "FleetStep") {
                hit("FleetStep, a fleet step the simulation does not take");
            }
        }
    }
    assert!(found.is_empty(), "defined outside their one place:\n{}", found.join("\n"));
}

#[test]
fn the_orca_benchmark_times_the_simulations_step() {
    let bench = std::fs::read_to_string(root().join("benches/orca.rs")).unwrap();
    let step = std::fs::read_to_string(root().join("src/sim/flight.rs")).unwrap();
    for f in ["neighbours::avoid(", "search.find("] {
        assert!(step.contains(f) || step.contains(f.trim_start_matches("neighbours::")), "the simulation calls {f}");
    }
    assert!(
        bench.contains("use showc::sim::neighbours::{") && bench.contains("avoid(") && bench.contains("search.find(")
    );
}
