//! Meshes and SVG end to end: a mesh made of closed parts that overlap is
//! the union of its parts, an SVG's `fill-rule` decides a pentagram's
//! centre, the goals pass reads the assets lowering read (never the files
//! again), and a mesh file over the limit says what to do.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Write as _;
use std::path::Path;

use miette::Diagnostic;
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
        "import std::vehicles::paper_quadrotor\nimport std::shapes::{{mesh, sphere, svg}}\nshow \"t\" {{\n    fleet {FLEET} × paper_quadrotor\n    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)\n    frames 2 Hz\n    at 0 s {{ {body} at (0 m, 0 m, 30 m) }}\n}}\n"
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

/// A show drawing `two.obj` and then `logo.svg`, in `dir`.
fn assets_show(dir: &Path) -> std::path::PathBuf {
    std::fs::write(dir.join("two.obj"), two_spheres()).unwrap();
    std::fs::write(
        dir.join("logo.svg"),
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 20 10"><rect width="20" height="10"/></svg>"#,
    )
    .unwrap();
    let text = "import std::vehicles::paper_quadrotor\nimport std::shapes::{mesh, svg}\nshow \"t\" {\n    fleet 60 × paper_quadrotor\n    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)\n    frames 2 Hz\n    at 0 s { mesh(file: \"two.obj\", size: 16 m) at (0 m, 0 m, 30 m) }\n    at 10 s { svg(file: \"logo.svg\", height: 10 m) at (0 m, 0 m, 30 m) }\n}\n";
    let path = dir.join("test.show");
    std::fs::write(&path, text).unwrap();
    path
}

fn positions(g: &goals::Goals) -> Vec<Vec<[f64; 3]>> {
    g.frames.iter().map(|f| f.positions.clone()).collect()
}

#[test]
fn the_goals_pass_reads_what_lowering_read_not_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = assets_show(dir.path());
    let c = driver::compile_file(&path);
    assert!(!c.diags.has_errors(), "{:?}", c.diags);
    let ir = c.ir.unwrap();
    let expected = positions(&goals::generate(&ir, &showc::progress::Progress::default()).goals.unwrap());
    // Between lowering and the passes, one file is removed and the other
    // replaced: the passes use the assets lowering stored under the hashes
    // the IR names, so nothing changes.
    std::fs::remove_file(dir.path().join("two.obj")).unwrap();
    std::fs::write(dir.path().join("logo.svg"), r#"<svg xmlns="http://www.w3.org/2000/svg"><circle r="3"/></svg>"#)
        .unwrap();
    let o = goals::generate(&ir, &showc::progress::Progress::default());
    assert!(o.errors.is_empty(), "{:?}", o.errors);
    assert_eq!(positions(&o.goals.unwrap()), expected);
    // An IR read back from its RON has no store but equals the IR; the
    // goals pass reads no file, so it finds the contents missing.
    let bare: showc::ir::Show = ron::from_str(&showc::report::ir_ron(&ir).unwrap()).unwrap();
    assert_eq!(bare, ir);
    assert!(bare.assets.is_empty() && !ir.assets.is_empty());
    let o = goals::generate(&bare, &showc::progress::Progress::default());
    assert!(o.goals.is_none());
    let codes: Vec<String> = o.errors.iter().map(|e| miette::Diagnostic::code(e).unwrap().to_string()).collect();
    assert!(codes.iter().all(|c| c == "showc::io::changed"), "{codes:?}");
}

#[test]
fn a_mesh_is_stored_under_the_hash_of_all_its_bytes() {
    // A PLY tetrahedron followed by 200 kB the parser never needs (it stops
    // after the last element): the file is parsed as it is read, and the
    // rest read too, so the store's key is the SHA-256 of the whole file.
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n".to_vec();
    bytes.extend((0..200_000u32).map(|i| b'a' + (i % 26) as u8));
    std::fs::write(dir.path().join("t.ply"), &bytes).unwrap();
    std::fs::write(
        dir.path().join("test.show"),
        "import std::vehicles::paper_quadrotor\nimport std::shapes::mesh\nshow \"t\" {\n    fleet 4 × paper_quadrotor\n    at 0 s { mesh(file: \"t.ply\") at (0 m, 0 m, 30 m) }\n}\n",
    )
    .unwrap();
    let c = driver::compile_file(&dir.path().join("test.show"));
    assert!(!c.diags.has_errors(), "{:?}", c.diags);
    let ir = c.ir.unwrap();
    let index = ir.assets.mesh(&showc::text::sha256_hex(&bytes)).expect("stored under the file's hash");
    assert_eq!(index.stats().triangles, 4);
    // A syntax error keeps its line number.
    std::fs::write(dir.path().join("t.ply"), b"ply\nformat ascii 1.0\nelement vertex 1\nbogus line\n").unwrap();
    let c = driver::compile_file(&dir.path().join("test.show"));
    let e = c.diags.iter().next().unwrap().to_string();
    assert!(e.contains("PLY line 4"), "{e}");
}

#[test]
fn a_mesh_file_over_the_limit_says_what_to_do() {
    let dir = tempfile::tempdir().unwrap();
    // A sparse file just over 1 GiB: no disk space used, never read.
    let f = std::fs::File::create(dir.path().join("huge.obj")).unwrap();
    f.set_len((1 << 30) + 1).unwrap();
    drop(f);
    std::fs::write(
        dir.path().join("test.show"),
        "import std::vehicles::paper_quadrotor\nimport std::shapes::mesh\nshow \"t\" {\n    fleet 4 × paper_quadrotor\n    at 0 s { mesh(file: \"huge.obj\") at (0 m, 0 m, 30 m) }\n}\n",
    )
    .unwrap();
    let c = driver::compile_file(&dir.path().join("test.show"));
    assert_eq!(c.diags.codes(), vec!["showc::shape::invalid"]);
    let e: &dyn Diagnostic = c.diags.iter().next().unwrap().as_ref();
    assert!(e.to_string().contains("1073741825 bytes; the limit is 1073741824"), "{e}");
    let help = e.help().unwrap().to_string();
    assert!(help.contains("1 GiB") && help.contains("decimate"), "{help}");
}

#[test]
fn an_svg_pentagram_is_filled_by_its_fill_rule() {
    let dir = tempfile::tempdir().unwrap();
    let star: Vec<String> = (0..5)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_2 + f64::from(k * 2) * 2.0 * std::f64::consts::PI / 5.0;
            format!("{:.4},{:.4}", 50.0 + 45.0 * a.cos(), 50.0 - 45.0 * a.sin())
        })
        .collect();
    // Goals within 2.5 m of the middle, inside the centre pentagon (its
    // inradius is 0.31 of the star's outer radius: about 3.4 m here).
    let centre = |rule: &str| {
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100"><path fill-rule="{rule}" d="M{} Z"/></svg>"#,
            star.join(" L")
        );
        std::fs::write(dir.path().join("star.svg"), svg).unwrap();
        let g = first_goals(dir.path(), &show_with("svg(file: \"star.svg\", height: 20 m)"));
        let mid = g.iter().fold([0.0; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]).map(|c| c / g.len() as f64);
        g.iter().filter(|p| (p[0] - mid[0]).hypot(p[2] - mid[2]) < 2.5).count()
    };
    let (nonzero, evenodd) = (centre("nonzero"), centre("evenodd"));
    assert!(nonzero >= 10, "nonzero: {nonzero} goals in the centre");
    assert_eq!(evenodd, 0, "evenodd: {evenodd} goals in the centre");
}

#[test]
fn the_goals_pass_reads_no_file_even_when_the_files_are_there() {
    // The files are untouched, but an IR read back from RON has no store:
    // the pass refuses it instead of reading them.
    let dir = tempfile::tempdir().unwrap();
    let path = assets_show(dir.path());
    let c = driver::compile_file(&path);
    assert!(!c.diags.has_errors(), "{:?}", c.diags);
    let ir = c.ir.unwrap();
    let bare: showc::ir::Show = ron::from_str(&showc::report::ir_ron(&ir).unwrap()).unwrap();
    let o = goals::generate(&bare, &showc::progress::Progress::default());
    assert!(o.goals.is_none());
    let codes: Vec<String> = o.errors.iter().map(|e| miette::Diagnostic::code(e).unwrap().to_string()).collect();
    assert!(!codes.is_empty() && codes.iter().all(|c| c == "showc::io::changed"), "{codes:?}");
    // The stage's output says it is an input error (exit 2), by its type.
    let out: showc::stage::StageOutput<goals::Goals> = o.into();
    assert!(out.diagnostics.has_input_errors() && !out.diagnostics.has_flight_errors());
}
