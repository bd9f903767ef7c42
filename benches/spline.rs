//! Trajectory QP benchmark: one vehicle's goals a 3-D random walk (fixed
//! seed) whose steps are uniform in a ball of radius 0.8·vmax·dt, dt 0.5 s,
//! vmax 3 m/s, amax 2 m/s², k = 4 speed samples per segment, at rest at both
//! ends; N = 60, 200, 600 control points, and 1000 vehicles at N = 200.
//!
//! Timed per vehicle: everything from its goals to its solved control points
//! (its q and b, the solve, reading the result, the dense check of every
//! limit). The problem's structure, shared by every vehicle of a show, is
//! built once and timed apart.
//!
//! Each case also runs with clarabel on every round (a solver limited
//! below the standard iterations turns the fast paths off): `clarabel s`
//! is its time per vehicle, `active` how many vehicles the fast paths
//! settled without clarabel (their splines differ from its), and `rel obj` the largest relative
//! difference of the objectives of the two.
//!
//! `cargo bench --bench spline` prints the figures; `-- --dump DIR` also
//! writes the instances and our objectives for `benches/spline_vs_python.py`.

mod common;
#[path = "common/walk.rs"]
mod walk;

use common::{dump_dir, write_f64s};
use rayon::prelude::*;
use std::time::Instant;

use showc::rng::Rng;
use showc::spline;
use walk::{DT, vehicle, walk};

const K: usize = 4;

fn main() -> std::io::Result<()> {
    let dump = dump_dir();
    let v = vehicle();
    let mut json = vec![];
    println!(
        "{:>6} {:>9} {:>12} {:>14} {:>10} {:>8} {:>9} {:>11} {:>7} {:>9}",
        "N",
        "vehicles",
        "structure s",
        "per vehicle s",
        "total s",
        "iters",
        "solves",
        "clarabel s",
        "active",
        "rel obj"
    );
    for (n, vehicles) in [(60usize, 50usize), (200, 50), (600, 20), (200, 1000)] {
        let knots = n - 2;
        let mut rng = Rng::new(42, n as u64);
        let goals: Vec<Vec<[f64; 3]>> = (0..vehicles).map(|_| walk(knots, &mut rng)).collect();
        let t = Instant::now();
        let base = spline::lazy_structure(knots, &v, DT);
        let structure = t.elapsed().as_secs_f64();
        let draws = vec![true; knots];
        let fleet = vehicles > 100;
        let t = Instant::now();
        let out: Vec<spline::VehicleSpline> = if fleet {
            goals
                .par_iter()
                .map_init(|| base.solver(), |s, g| spline::fit(g, DT, &v, &base, s.as_mut(), &draws, K, &[]))
                .collect()
        } else {
            let mut s = base.solver();
            goals.iter().map(|g| spline::fit(g, DT, &v, &base, s.as_mut(), &draws, K, &[])).collect()
        };
        let total = t.elapsed().as_secs_f64();
        let per = total / vehicles as f64;
        let iters = out.iter().map(|o| o.iterations).sum::<u32>() as f64 / vehicles as f64;
        let solves = out.iter().map(|o| o.solves).sum::<usize>() as f64 / vehicles as f64;
        assert!(out.iter().all(|o| o.status == spline::Status::Solved), "every vehicle solved");
        let limit = spline::qp::MAX_ITER - 1;
        let t = Instant::now();
        let slow: Vec<spline::VehicleSpline> = if fleet {
            goals
                .par_iter()
                .map_init(
                    || base.solver_limited(limit),
                    |s, g| spline::fit(g, DT, &v, &base, s.as_mut(), &draws, K, &[]),
                )
                .collect()
        } else {
            let mut s = base.solver_limited(limit);
            goals.iter().map(|g| spline::fit(g, DT, &v, &base, s.as_mut(), &draws, K, &[])).collect()
        };
        let slow_per = t.elapsed().as_secs_f64() / vehicles as f64;
        // clarabel's fallback gives the old spline bit for bit: a vehicle
        // whose spline differs took the fast path.
        let active = out.iter().zip(&slow).filter(|(o, s)| o.spline.control != s.spline.control).count();
        let rel = out
            .iter()
            .zip(&slow)
            .map(|(o, s)| (o.objective - s.objective).abs() / s.objective.max(f64::MIN_POSITIVE))
            .fold(0.0, f64::max);
        println!(
            "{n:>6} {vehicles:>9} {structure:>12.4} {per:>14.5} {total:>10.3} {iters:>8.1} {solves:>9.2} {slow_per:>11.5} {active:>7} {rel:>9.2e}"
        );
        let objectives: Vec<String> = out.iter().map(|o| format!("{:e}", o.objective / DT)).collect();
        json.push(format!(
            "{{\"n\": {n}, \"vehicles\": {vehicles}, \"per_vehicle_s\": {per}, \"total_s\": {total}, \"objectives\": [{}]}}",
            objectives.join(", ")
        ));
        if let Some(dir) = &dump {
            std::fs::create_dir_all(dir)?;
            let flat: Vec<[f64; 3]> = goals.iter().flatten().copied().collect();
            write_f64s(&dir.join(format!("walk_{n}_{vehicles}.f64")), &flat)?;
        }
    }
    if let Some(dir) = &dump {
        std::fs::write(dir.join("showc.json"), format!("[{}]\n", json.join(",\n")))?;
    }
    Ok(())
}
