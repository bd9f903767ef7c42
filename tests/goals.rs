//! The goals pass end to end: the paper's Table I ordering, coherence of
//! goals across frames, determinism on any number of threads, the exit
//! codes and goals.json.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{root, showc};

use showc::driver;
use showc::goals::{self, Start};

fn ir_of(file: &str) -> showc::ir::Show {
    let c = driver::compile_file(&root().join(file));
    assert!(!c.diags.has_errors(), "{file}: {:?}", c.diags);
    c.ir.unwrap()
}

/// A show of `fleet` paper quadrotors at 2 frames a second, seen from 200 m
/// with ĉ = 0.5, drawing `keyframes` with the `shapes` imported from the
/// standard library.
fn viewed(shapes: &str, fleet: usize, keyframes: &str) -> String {
    format!(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::{shapes}\nshow \"t\" {{\n    fleet {fleet} × paper_quadrotor\n    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)\n    frames 2 Hz\n    viewpoint crowd at (0 m, -200 m, 2 m) weight 0.5\n    {keyframes}\n    land\n}}\n"
    )
}

/// A show's IR and its goals (the show must compile).
fn goals_of(text: &str) -> (showc::ir::Show, goals::Goals) {
    let c = driver::compile_bytes("test.show", text.as_bytes(), None);
    assert!(!c.diags.has_errors(), "{:?}", c.diags);
    let ir = c.ir.unwrap();
    let g = goals::generate(&ir, &showc::progress::Progress::default()).goals.unwrap();
    (ir, g)
}

fn show(text: &str) -> driver::Compiled {
    let mut c = driver::compile_bytes("test.show", text.as_bytes(), None);
    let _ = driver::run_passes(&mut c, showc::stage::Stage::Viewpoint);
    c
}

#[test]
fn table_one_shape_of_the_result() {
    // From ĉ = ∞ to 0.5 to 0: the 2-D cost falls and the 3-D cost rises,
    // for every object of the paper's Table I.
    for file in [
        "shows/paper/fig1_sphere.show",
        "shows/paper/fig2_human.show",
        "shows/paper/table1_cube.show",
        "shows/paper/table1_rhino.show",
    ] {
        let s = goals::study(&ir_of(file), &[None, Some(0.5), Some(0.0)]).unwrap();
        let c2: Vec<f64> = s.rows.iter().map(|r| r.cost_2d).collect();
        let c3: Vec<f64> = s.rows.iter().map(|r| r.cost_3d).collect();
        assert!(c2[0] > c2[1] && c2[1] > c2[2], "{file}: 2-D {c2:?}");
        assert!(c3[0] < c3[1] && c3[1] < c3[2], "{file}: 3-D {c3:?}");
    }
}

#[test]
fn goals_move_with_a_rigidly_moving_shape() {
    let ir = ir_of("shows/paper/fig5_sphere_square.show");
    let g = goals::generate(&ir, &showc::progress::Progress::default()).goals.unwrap();
    assert_eq!(g.frames.len(), ir.timeline.frames.len());
    assert_eq!(g.frames[0].start, Start::Seeded);
    // Every later frame moved with the sphere and needed at most one
    // iteration: the samples moved with it exactly.
    for f in &g.frames[1..] {
        assert!(matches!(f.start, Start::Moved | Start::Same), "frame {}: {:?}", f.frame, f.start);
        assert_eq!(f.kmeans_iterations, 0, "frame {}: {} iterations", f.frame, f.kmeans_iterations);
    }
    // One goal per vehicle, finite, coloured like the sphere.
    for f in &g.frames {
        assert_eq!(f.positions.len(), 15);
        assert!(f.positions.iter().flatten().all(|x| x.is_finite()));
        assert!(f.colours.iter().all(|c| (c.r() - 1.0).abs() < 1e-9 && (c.g() - 0x88 as f64 / 255.0).abs() < 1e-9));
    }
    // The viewpoint (ĉ = 0.5) lowers the 2-D cost and raises the 3-D one.
    let c = &g.frames[0].coverage;
    assert!(c.cost_2d.unwrap() < c.cost_2d_volumetric.unwrap());
    assert!(c.cost_3d.unwrap() > c.cost_3d_volumetric.unwrap());
}

#[test]
fn a_coloured_shape_turning_and_moving_carries_its_goals_exactly() {
    // A torus in a colour, turned and moved between two keyframes (the
    // record shows' halo): every frame of the move is the first frame's
    // goals under the frame's rotation and translation, with no sampling
    // and no iteration.
    let text = r#"
import std::vehicles::paper_quadrotor
import std::shapes::torus
show "turn" {
    fleet 40 × paper_quadrotor
    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)
    frames 2 Hz
    at 0 s { ring: torus(major: 8 m, minor: 2 m) rotate (90°, 0°, 0°) at (0 m, 0 m, 15 m) color #ff00ff }
    at 10 s { ring: torus(major: 8 m, minor: 2 m) rotate (90°, 0°, 90°) at (5 m, 0 m, 15 m) color #ff00ff }
    land
}
"#;
    let (_, g) = goals_of(text);
    let first = &g.frames[0];
    let moved: Vec<_> = g.frames.iter().filter(|f| f.start == Start::Moved).collect();
    assert!(moved.len() >= 18, "{} moved frames", moved.len());
    for f in moved {
        assert_eq!(f.kmeans_iterations, 0);
        // Fit the frame's rotation about Z and translation from two goals,
        // then check every goal (the turn is about the vertical through
        // the ring's centre, which moves along X).
        let yaw_of = |p: [f64; 3], c: [f64; 3]| (p[1] - c[1]).atan2(p[0] - c[0]);
        let alpha = f.time / 10.0; // linear ease
        let (c0, c1) = ([0.0, 0.0, 15.0], [5.0 * alpha, 0.0, 15.0]);
        let turn = 90f64.to_radians() * alpha;
        for (a, b) in first.positions.iter().zip(&f.positions) {
            let r = ((a[0] - c0[0]).powi(2) + (a[1] - c0[1]).powi(2)).sqrt();
            let want = [c1[0] + r * (yaw_of(*a, c0) + turn).cos(), c1[1] + r * (yaw_of(*a, c0) + turn).sin(), a[2]];
            for d in 0..3 {
                assert!((b[d] - want[d]).abs() < 1e-9, "frame {}: {b:?} against {want:?}", f.frame);
            }
        }
    }
}

#[test]
fn frames_inside_a_move_cap_the_viewpoint_iterations_and_keyframes_do_not() {
    // A ring turning for the audience: each frame of the move starts its
    // viewpoint optimisation from the last and stops at the cap; the
    // keyframes run to convergence.
    let text = viewed(
        "torus",
        200,
        "at 0 s { ring: torus(major: 20 m, minor: 4 m) rotate (90°, 0°, 0°) at (0 m, 0 m, 30 m) }
    at 10 s { ring: torus(major: 20 m, minor: 4 m) rotate (90°, 0°, 80°) at (0 m, 0 m, 30 m) }",
    );
    let (ir, g) = goals_of(&text);
    let cap = goals::MOVE_VIEW_ITERATIONS;
    let inside: Vec<_> = g.frames.iter().zip(&ir.timeline.frames).filter(|(_, f)| f.toward.is_some()).collect();
    assert!(inside.len() >= 18, "{} frames inside the move", inside.len());
    for (fg, _) in &inside {
        assert!(
            fg.viewpoint_iterations >= 1 && fg.viewpoint_iterations <= cap,
            "frame {}: {}",
            fg.frame,
            fg.viewpoint_iterations
        );
    }
    assert!(inside.iter().any(|(fg, _)| fg.viewpoint_iterations == cap), "no frame reached the cap");
    let keys: Vec<usize> = g
        .frames
        .iter()
        .zip(&ir.timeline.frames)
        .filter(|(_, f)| f.toward.is_none())
        .map(|(fg, _)| fg.viewpoint_iterations)
        .collect();
    assert!(keys.iter().any(|&k| k > cap), "keyframes {keys:?}");
}

#[test]
fn a_shape_drawn_again_in_another_colour_takes_its_first_goals() {
    // A ball, a box, the ball again in white: the same points as the
    // first keyframe, so the same goals and the same picture, lit white.
    let text = viewed(
        "{sphere, cube}",
        60,
        "at 0 s hold 2 s { sphere(radius: 6 m) at (0 m, 0 m, 20 m) color #ff0000 }
    at 10 s hold 2 s { cube(size: 9 m) at (0 m, 0 m, 20 m) }
    at 20 s hold 2 s { sphere(radius: 6 m) at (0 m, 0 m, 20 m) color #ffffff }",
    );
    let (_, g) = goals_of(&text);
    let at = |t: f64| g.frames.iter().find(|f| (f.time - t).abs() < 1e-9).unwrap();
    let (first, box_, again) = (at(0.0), at(10.0), at(20.0));
    let sorted = |f: &goals::FrameGoals| {
        let mut p = f.positions.clone();
        p.sort_by(|a, b| a.partial_cmp(b).unwrap());
        p
    };
    // The same goals (in the order the morph from the box gives them).
    assert_eq!(sorted(first), sorted(again));
    assert_ne!(sorted(first), sorted(box_));
    assert_eq!(first.coverage.cost_2d, again.coverage.cost_2d);
    assert!(first.colours.iter().all(|c| c.0 == [1.0, 0.0, 0.0]), "{:?}", first.colours[0]);
    assert!(again.colours.iter().all(|c| c.0 == [1.0, 1.0, 1.0]), "{:?}", again.colours[0]);
}

#[test]
fn viewpoint_infinite_keeps_the_volumetric_goals() {
    let text = std::fs::read_to_string(root().join("shows/paper/fig1_sphere.show")).unwrap();
    let c = driver::compile_bytes("t.show", text.replace("weight 0.5", "weight inf").as_bytes(), None);
    let g = goals::generate(c.ir.as_ref().unwrap(), &showc::progress::Progress::default()).goals.unwrap();
    let cov = &g.frames[0].coverage;
    assert_eq!(cov.cost_3d, cov.cost_3d_volumetric);
    assert_eq!(g.frames[0].viewpoint_iterations, 0);
}

#[test]
fn same_goals_on_any_number_of_threads() {
    let ir = ir_of("shows/paper/fig7_walking_human.show");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            goals::to_json(&goals::generate(&ir, &showc::progress::Progress::default()).goals.unwrap()).unwrap()
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

#[test]
fn a_shape_too_small_for_its_vehicles_says_how_much_larger() {
    let c = show(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"s\" {\n    fleet 30 × paper_quadrotor\n    at 0 s { sphere(radius: 1 m) at (0 m, 0 m, 5 m) }\n}\n",
    );
    assert_eq!(c.diags.codes(), vec!["showc::goals::too_small"]);
    assert!(c.diags.has_flight_errors() && !c.diags.has_input_errors());
    let text = showc::diag::render(&c.diags, &c.sources, showc::diag::Format::Human { colour: false });
    assert!(text.contains("suggested edit (line 5): insert `scale 1.88`"), "{text}");
    // The count is the goals pass's own: `using 6`, the alternative edit.
    let help: String =
        c.diags.iter().filter_map(|d| miette::Diagnostic::help(d.as_ref()).map(|h| h.to_string())).collect();
    assert!(help.starts_with("scale the shape by 1.88 (the suggested edit, checked by the goals pass"), "{help}");
    assert!(help.contains("(`using 6`, the alternative edit: the goals pass checked that 6 fit)"), "{help}");
    let kinds: Vec<showc::diag::Applicability> =
        c.diags.iter_with_suggestions().flat_map(|(_, s)| s.iter().map(|x| x.applicability)).collect();
    assert_eq!(kinds, [showc::diag::Applicability::MachineApplicable, showc::diag::Applicability::MaybeIncorrect]);
}

#[test]
fn a_point_for_many_vehicles_is_too_few_points() {
    let c = show(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::point\nshow \"p\" {\n    fleet 3 × paper_quadrotor\n    at 0 s { point() at (0 m, 0 m, 5 m) }\n}\n",
    );
    assert_eq!(c.diags.codes(), vec!["showc::goals::too_few_points"]);
}

#[test]
fn build_emits_goals_json_and_exit_one_still_writes_it() {
    let dir = tempfile::tempdir().unwrap();
    let fig5 = root().join("shows/paper/fig5_sphere_square.show");
    let out = showc(&["build", "--emit", "goals", "-o", "ok", fig5.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("ok/goals.json")).unwrap()).unwrap();
    assert_eq!(v["schema_version"], 1);
    assert_eq!(v["weight"], 0.5);
    let f0 = &v["frames"][0];
    assert_eq!(f0["positions"].as_array().unwrap().len(), 15);
    assert!(f0["coverage"]["cost_3d"].as_f64().unwrap() > 0.0);
    assert!(f0["coverage"]["cost_2d"].as_f64().unwrap() > 0.0);
    // The manifest lists goals.json.
    let m = std::fs::read_to_string(dir.path().join("ok/manifest.json")).unwrap();
    assert!(m.contains("goals.json"), "{m}");

    let small = dir.path().join("small.show");
    std::fs::write(
        &small,
        "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"s\" {\n    fleet 30 × paper_quadrotor\n    at 0 s { sphere(radius: 1 m) at (0 m, 0 m, 5 m) }\n}\n",
    )
    .unwrap();
    let out = showc(&["build", "--emit", "goals", "-o", "bad", "small.show"], dir.path());
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.path().join("bad/goals.json").exists());
    let out = showc(&["check", "small.show"], dir.path());
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn a_mesh_that_changed_after_the_check_is_reported() {
    let mut ir = ir_of("shows/examples/gem_site.show");
    // As if the file had changed between lowering and the goals pass.
    fn poison(s: &mut showc::ir::Shape) {
        use showc::ir::Shape;
        match s {
            Shape::Mesh { sha256, .. } => *sha256 = "0".repeat(64),
            Shape::Translate { shape, .. }
            | Shape::Rotate { shape, .. }
            | Shape::Scale { shape, .. }
            | Shape::Colour { shape, .. }
            | Shape::Dark(shape) => poison(shape),
            Shape::Union(v) => v.iter_mut().for_each(poison),
            _ => {}
        }
    }
    for f in &mut ir.timeline.frames {
        if let showc::ir::Scene::Actors(a) = &mut f.scene {
            a.iter_mut().for_each(|a| poison(&mut a.shape));
        }
    }
    let o = goals::generate(&ir, &showc::progress::Progress::default());
    assert!(o.goals.is_none());
    let codes: Vec<String> = o.errors.iter().map(|e| miette::Diagnostic::code(e).unwrap().to_string()).collect();
    assert_eq!(codes, vec!["showc::io::changed"]);
    assert!(o.errors[0].to_string().contains("changed since the show was checked"));
}
