//! The paper's figures 5 and 6, from the compiler: the sphere of
//! `shows/paper/fig5_sphere_square.show` (15 quadrotors, ĉ = 0.5) moving on
//! a 10 m square at z = 10 m, compiled through verification and flown once
//! without disturbance.
//!
//! `cargo run --release --example paper_sim -- [FIGURE_DIR]` prints the
//! traced vehicle's slowest speeds near each corner and writes
//! `fig5_sim.svg` (the fleet at each keyframe, with its mean path) and
//! `fig6_velocity.svg` (one vehicle's |v_sim|, |v_pref| and |v_traj| over
//! show time) into `FIGURE_DIR` (by default `book/src/figures`).

use std::path::{Path, PathBuf};

use showc::ir::Disturbances;
use showc::sim::{self, figures};

const SHOW: &str = "shows/paper/fig5_sphere_square.show";

/// The slowest sample of `v` within `half` s of `at` (times `t`): (time,
/// speed).
fn slowest(t: &[f64], v: &[f64], at: f64, half: f64) -> Option<(f64, f64)> {
    t.iter().zip(v).filter(|(t, _)| (**t - at).abs() <= half).map(|(t, v)| (*t, *v)).min_by(|a, b| a.1.total_cmp(&b.1))
}

/// When `v` last falls through `level` before `until` (linearly
/// interpolated between samples), s.
fn falls_through(t: &[f64], v: &[f64], level: f64, until: f64) -> Option<f64> {
    (1..t.len())
        .rev()
        .find(|&i| t[i] <= until && v[i - 1] > level && v[i] <= level)
        .map(|i| t[i - 1] + (t[i] - t[i - 1]) * (v[i - 1] - level) / (v[i - 1] - v[i]))
}

fn main() -> Result<(), String> {
    let dir = std::env::args().nth(1).map_or_else(|| PathBuf::from("book/src/figures"), PathBuf::from);
    let mut c = showc::driver::compile_file(Path::new(SHOW));
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Verify);
    let show = c.ir.as_ref().ok_or_else(|| format!("{SHOW} does not compile"))?;
    if c.diags.has_errors() {
        return Err(format!("{SHOW} has errors"));
    }
    let (Some(plan), Some(splines), Some(_)) = (&passes.plan, &passes.splines, &passes.verified) else {
        return Err(format!("{SHOW} does not verify"));
    };
    let run = sim::fly(show, plan, splines, &Disturbances::none(), false, &showc::progress::Progress::default());
    let start = plan.show_start();
    let tr = &run.trace;
    let t: Vec<f64> = tr.t.iter().map(|t| t - start).collect();
    println!("vehicle {}, show time 0 at flight time {start:.2} s", tr.vehicle);
    println!(
        "| keyframe | slowest v_traj | slowest v_pref | slowest v_sim | falls through | v_traj | v_pref | v_sim |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    for k in &show.timeline.keyframes {
        let Some((at, low)) = slowest(&t, &tr.traj, k.time, 1.0) else { continue };
        let cell = |v: &[f64]| {
            slowest(&t, v, k.time, 1.0).map_or_else(|| "–".into(), |(t, v)| format!("{v:.2} m/s at {t:.2} s"))
        };
        // Halfway down the slowing into the keyframe.
        let before = t.iter().zip(&tr.traj).rev().find(|(s, _)| **s <= at - 1.5).map_or(low, |(_, v)| *v);
        let level = f64::midpoint(before, low);
        let when = |v: &[f64]| falls_through(&t, v, level, at).map_or_else(|| "–".into(), |s| format!("{s:.3} s"));
        println!(
            "| {} s | {} | {} | {} | {level:.2} m/s | {} | {} | {} |",
            k.time,
            cell(&tr.traj),
            cell(&tr.pref),
            cell(&tr.sim),
            when(&tr.traj),
            when(&tr.pref),
            when(&tr.sim)
        );
    }
    for (name, svg) in [
        ("fig5_sim.svg", figures::positions_figure(&run, show)),
        ("fig6_velocity.svg", figures::velocity_figure(&run, start)),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, svg).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
