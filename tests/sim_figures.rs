//! The simulation's figures (the paper's figures 5 and 6): what they hold,
//! and that the book's copies are what `examples/paper_sim.rs` draws.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use showc::ir::{Disturbances, Show};
use showc::sim::{self, Run, figures};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The show of figure 5, flown once without disturbance, with the flight
/// time of show time 0.
fn flown() -> (Show, Run, f64) {
    let mut c = showc::driver::compile_file(&root().join("shows/paper/fig5_sphere_square.show"));
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Verify);
    assert!(!c.diags.has_errors());
    let (plan, splines) = (passes.plan.unwrap(), passes.splines.unwrap());
    assert!(passes.verified.is_some());
    let show = c.ir.unwrap();
    let run = sim::fly(&show, &plan, &splines, &Disturbances::none(), false, &showc::progress::Progress::default());
    (show, run, plan.show_start())
}

#[test]
fn the_velocity_figure_has_the_three_speeds_over_show_time() {
    let (_, run, start) = flown();
    let svg = figures::velocity_figure(&run, start);
    assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
    for name in ["v_sim", "v_pref", "v_traj", "keyframes"] {
        assert!(svg.contains(&format!(">{name}</text>")), "no legend {name}");
    }
    assert!(svg.contains(&format!("Vehicle {}", run.trace.vehicle)));
    assert!(svg.contains("show time (s)") && svg.contains("speed (m/s)"));
    // The whole flight (from the takeoff, before show time 0), then the show.
    assert!(svg.contains(&format!(">{:.3}</text>", run.trace.t[0] - start)), "the flight starts at its first sample");
    assert!(svg.contains("speed during the show, 0 s to 20 s"));
    assert_eq!(svg, figures::velocity_figure(&run, start), "deterministic");
}

#[test]
fn the_positions_figure_has_a_panel_per_snapshot() {
    let (show, run, _) = flown();
    let times: Vec<f64> = run.snapshots.iter().map(|s| s.show_t_s).collect();
    assert_eq!(times, [0.0, 5.0, 10.0, 15.0, 20.0]);
    let svg = figures::positions_figure(&run, &show);
    assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
    let panels = |s: &str| s.matches("stroke=\"#cccccc\"").count();
    assert_eq!(panels(&svg), run.snapshots.len());
    for t in [0, 5, 10, 15, 20] {
        assert!(svg.contains(&format!(">t = {t} s</text>")), "no panel at {t} s");
    }
    // A dot per vehicle per panel, the mean path in every panel.
    assert_eq!(svg.matches("r=\"4.5\"").count(), run.snapshots.len() * show.fleet.count);
    let path = svg.matches("r=\"0.8\"").count();
    assert!(path > 100 * run.snapshots.len() && path % run.snapshots.len() == 0, "{path}");
    assert_eq!(svg, figures::positions_figure(&run, &show), "deterministic");
    // Fewer snapshots, fewer panels.
    let mut two = run.clone();
    two.snapshots.truncate(2);
    assert_eq!(panels(&figures::positions_figure(&two, &show)), 2);
    two.snapshots.clear();
    let none = figures::positions_figure(&two, &show);
    assert!(panels(&none) == 0 && none.ends_with("</svg>\n"));
}

#[test]
fn the_books_figures_five_and_six_are_what_the_example_draws() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO"))
        .args(["run", "--release", "--quiet", "--example", "paper_sim", "--"])
        .arg(dir.path())
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for name in ["fig5_sim.svg", "fig6_velocity.svg"] {
        let drawn = std::fs::read_to_string(dir.path().join(name)).unwrap();
        let shipped = std::fs::read_to_string(Path::new(&root()).join("book/src/figures").join(name)).unwrap();
        assert!(drawn == shipped, "book/src/figures/{name} is stale: run the example to redraw it");
    }
}
