//! Meshes end to end: a mesh made of closed parts that overlap is the union
//! of its parts, the goals pass reads the asset lowering read (never the
//! file again), and large files load.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Write as _;
use std::path::Path;

use showc::driver;
use showc::goals;

/// A UV sphere of radius `r` centred at `c`, as OBJ lines appended to
/// `out`; its vertices are numbered from `base` + 1.
fn obj_sphere(out: &mut String, base: usize, c: [f64; 3], r: f64, n: usize) -> usize {
    let seg = 2 * n;
    let mut count = 0;
    let mut v = |out: &mut String, p: [f64; 3]| {
        writeln!(out, "v {} {} {}", c[0] + r * p[0], c[1] + r * p[1], c[2] + r * p[2]).unwrap();
        count += 1;
    };
    v(out, [0.0, 0.0, 1.0]);
    for i in 1..n {
        let th = std::f64::consts::PI * i as f64 / n as f64;
        for j in 0..seg {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / seg as f64;
            v(out, [th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]);
        }
    }
    v(out, [0.0, 0.0, -1.0]);
    let bottom = base + 2 + (n - 1) * seg;
    let at = |i: usize, j: usize| base + 2 + (i - 1) * seg + (j % seg);
    for j in 0..seg {
        writeln!(out, "f {} {} {}", base + 1, at(1, j), at(1, j + 1)).unwrap();
        writeln!(out, "f {} {} {}", bottom, at(n - 1, j + 1), at(n - 1, j)).unwrap();
    }
    for i in 1..n - 1 {
        for j in 0..seg {
            writeln!(out, "f {} {} {}", at(i, j), at(i + 1, j), at(i + 1, j + 1)).unwrap();
            writeln!(out, "f {} {} {}", at(i, j), at(i + 1, j + 1), at(i, j + 1)).unwrap();
        }
    }
    count
}

/// Two closed spheres of radius 5 m, centres 6 m apart on x, in one OBJ
/// file, not unioned: how modelling tools export a figure made of parts.
fn two_spheres() -> String {
    let mut s = String::from("# two overlapping parts\n");
    let n = obj_sphere(&mut s, 0, [-3.0, 0.0, 0.0], 5.0, 32);
    obj_sphere(&mut s, n, [3.0, 0.0, 0.0], 5.0, 32);
    s
}

const FLEET: usize = 400;

fn show_with(body: &str) -> String {
    format!(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::{{mesh, sphere}}\nshow \"t\" {{\n    fleet {FLEET} × paper_quadrotor\n    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)\n    frames 2 Hz\n    at 0 s {{ {body} at (0 m, 0 m, 30 m) }}\n}}\n"
    )
}

/// The goals of the first frame of the show in `dir/test.show`.
fn first_goals(dir: &Path, text: &str) -> Vec<[f64; 3]> {
    let path = dir.join("test.show");
    std::fs::write(&path, text).unwrap();
    let c = driver::compile_file(&path);
    assert!(!c.diags.has_errors(), "{:?}", c.diags);
    let ir = c.ir.unwrap();
    let g = goals::generate(&ir, &showc::progress::Progress::default());
    let g = g.goals.unwrap_or_else(|| panic!("{:?}", g.errors));
    g.frames[0].positions.clone()
}

/// Goals inside both spheres (the lens where they overlap), the shape's
/// centre at (0, 0, 30 m).
fn in_overlap(goals: &[[f64; 3]]) -> usize {
    let d2 = |p: &[f64; 3], cx: f64| (p[0] - cx).powi(2) + p[1].powi(2) + (p[2] - 30.0).powi(2);
    goals.iter().filter(|p| d2(p, -3.0) < 25.0 && d2(p, 3.0) < 25.0).count()
}

#[test]
fn overlapping_parts_of_a_mesh_are_filled_like_their_union() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("two.obj"), two_spheres()).unwrap();
    let mesh = first_goals(dir.path(), &show_with("mesh(file: \"two.obj\", size: 16 m)"));
    let union = first_goals(
        dir.path(),
        &show_with("union(sphere(radius: 5 m) at (-3 m, 0 m, 0 m), sphere(radius: 5 m) at (3 m, 0 m, 0 m))"),
    );
    assert_eq!(mesh.len(), FLEET);
    let (m, u) = (in_overlap(&mesh), in_overlap(&union));
    eprintln!("goals in the overlap: mesh {m}, union {u} of {FLEET}");
    // The lens is about 11.6 % of the union's volume.
    assert!(u >= 30, "the union has {u} goals in the overlap");
    assert!(m as f64 >= 0.8 * u as f64, "the mesh has {m} goals in the overlap, the union {u}");
}
