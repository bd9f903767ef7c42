//! The pipeline benchmark of the record-scale issue: goals, assignment and
//! trajectory QPs of a show, timed two ways, for
//! `benches/pipeline_vs_python.py` to run the Python pipeline on the same
//! point sets.
//!
//! `cargo bench --bench pipeline -- --show FILE [--dump DIR]`
//!
//! 1. As built: the passes `showc build` runs, through the library
//!    (`driver::run_passes` through `spline`), with the pass timings
//!    `showc build` writes to `timings.json` (`goals`, `viewpoint`,
//!    `assign`, `spline`). The goals pass carries a rigidly moved shape's
//!    goals with it instead of re-running Lloyd, goal i of a frame is the
//!    continuation of goal i of the frame before (no matching between
//!    frames), and the spline pass solves each vehicle's whole flight
//!    (takeoff and landing included) under the vehicle's own limits.
//! 2. The Python pipeline's algorithm, with showc's parts (library calls):
//!    Lloyd on every goal frame, the first from k-means++ and each later one
//!    from the previous frame's centres; an exact assignment (least total
//!    squared distance) between consecutive frames' centres; one QP per
//!    vehicle through the goal frames (`spline::fit`, the formulation of
//!    `benches/spline_vs_python.py`: one speed and one acceleration limit,
//!    the vehicle's for a level move, at rest at both ends). The same assignment
//!    and QPs are also solved on the as-built goals, so that every cost has
//!    a showc figure on the same problem as Python's.
//!
//! With `--dump DIR` it writes, per goal frame f, `points_f.f64` (the
//! points the goals pass used) and `goals_f.f64` (its goals; goal i of
//! every frame is the same vehicle), little-endian f64 row-major, and
//! `showc.json` with the timings and costs.

mod common;

use common::{dump_dir, write_f64s};
use rayon::prelude::*;
use serde_json::json;
use std::time::Instant;

use showc::assign::lsap;
use showc::goals::kmeans::{Stop, Update, kmeans_pp, lloyd};
use showc::rng::Rng;
use showc::spline;

/// Speed samples per segment, as the spline pass and the Python script.
const K: usize = 4;

/// Σ over vehicles of |goal i at frame f − goal i at frame f − 1|², over
/// every pair of consecutive frames: the cost of keeping the goal indices.
fn chain_cost(frames: &[Vec<[f64; 3]>]) -> f64 {
    frames.windows(2).map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| d2(a, b)).sum::<f64>()).sum()
}

fn d2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|d| (a[d] - b[d]) * (a[d] - b[d])).sum()
}

/// Goal frames: one position per vehicle, per frame.
type Frames = Vec<Vec<[f64; 3]>>;

/// Exact assignments between consecutive frames; the frames reordered so
/// that goal i follows its matching, the total cost and the seconds.
fn chain(frames: &[Vec<[f64; 3]>]) -> Option<(Frames, f64, f64)> {
    let t = Instant::now();
    let mut out: Frames = vec![frames.first()?.clone()];
    let mut cost = 0.0;
    for next in &frames[1..] {
        let prev = out.last()?;
        let m = lsap::solve(prev, next)?;
        cost += m.cost;
        out.push(m.goal.iter().map(|&j| next[j]).collect());
    }
    Some((out, cost, t.elapsed().as_secs_f64()))
}

/// One QP per vehicle through `frames`; the objectives (as
/// `benches/spline_vs_python.py` reports f) and the seconds.
fn qps(frames: &[Vec<[f64; 3]>], v: &showc::ir::Vehicle, dt: f64) -> (Vec<f64>, f64, usize) {
    let knots = frames.len();
    let vehicles = frames.first().map_or(0, Vec::len);
    let t = Instant::now();
    let base = spline::lazy_structure(knots, v, dt);
    let draws = vec![true; knots];
    let out: Vec<spline::VehicleSpline> = (0..vehicles)
        .into_par_iter()
        .map_init(
            || base.solver(),
            |s, i| {
                let goals: Vec<[f64; 3]> = frames.iter().map(|f| f[i]).collect();
                spline::fit(&goals, dt, v, &base, s.as_mut(), &draws, K, &[])
            },
        )
        .collect();
    let secs = t.elapsed().as_secs_f64();
    let unsolved = out.iter().filter(|o| o.status != spline::Status::Solved).count();
    (out.iter().map(|o| o.objective / dt).collect(), secs, unsolved)
}

fn run(file: &str, dump: Option<&std::path::Path>) -> Result<(), String> {
    let mut c = showc::driver::compile_file(std::path::Path::new(file));
    if c.ir.is_none() || c.diags.has_errors() {
        return Err(format!("{file} does not compile"));
    }
    // 1. As built.
    let t = Instant::now();
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Spline);
    let built_total = t.elapsed().as_secs_f64();
    let timing = |k: &str| c.timings.iter().find(|(n, _)| *n == k).map_or(f64::NAN, |(_, s)| *s);
    let built = json!({
        "goals": timing("goals"), "viewpoint": timing("viewpoint"), "assign": timing("assign"),
        "spline": timing("spline"), "total": built_total,
    });
    let (Some(ir), Some(goals), Some(splines)) = (c.ir.as_ref(), passes.goals.as_ref(), passes.splines.as_ref()) else {
        return Err(format!("{file}: the passes did not run through the spline"));
    };
    let solved = splines.vehicles.iter().filter(|v| v.status == spline::Status::Solved).count();
    let flight_knots = splines.knots;
    let frames: Frames = goals.frames.iter().map(|f| f.positions.clone()).collect();
    let energies: Vec<f64> = goals.frames.iter().map(|f| f.coverage.cost_3d_volumetric.unwrap_or(f64::NAN)).collect();
    let starts: Vec<String> = goals.frames.iter().map(|f| format!("{:?}", f.start).to_lowercase()).collect();
    let dt = ir.timeline.frame_period;
    println!(
        "{file}: {} goal frames of {} goals; as built: goals {:.3} s, viewpoint {:.3} s, assign {:.3} s, spline {:.3} s \
         ({solved} of {} vehicles solved, {flight_knots} knots)",
        frames.len(),
        frames.first().map_or(0, Vec::len),
        timing("goals"),
        timing("viewpoint"),
        timing("assign"),
        timing("spline"),
        splines.vehicles.len()
    );

    // The points of every goal frame, as the pass used them (a second,
    // untimed run of the pass; the same show gives the same goals).
    let mut points: Frames = Vec::with_capacity(frames.len());
    let again = showc::goals::generate_visited(ir, &showc::progress::Progress::default(), &mut |fg, set| {
        if fg.frame == points.len() {
            points.push(set.points.clone());
        }
    });
    let same = again.goals.as_ref().is_some_and(|g| g.frames.iter().zip(&frames).all(|(a, b)| a.positions == *b));
    if points.len() != frames.len() || !same {
        return Err(format!("{file}: every goal frame must be drawn from shapes, the same on a second run"));
    }

    // The QP's vehicle: one speed and one acceleration limit, those of a
    // level move (the shape moves level; its goals' heights change by
    // centimetres), the same in every direction as the Python formulation.
    let mut v = ir.fleet.vehicle.clone();
    let vmax = v.max_speed.min(v.max_horizontal_speed);
    let amax = v.max_accel;
    (v.max_speed, v.max_horizontal_speed, v.max_climb, v.max_descent) = (vmax, vmax, vmax, vmax);
    (v.max_accel, v.max_vertical_accel) = (amax, amax);

    // 2a. The as-built goals, matched between frames and solved as QPs.
    let keep_cost = chain_cost(&frames);
    let (_, lsap_cost, lsap_secs) = chain(&frames).ok_or("the assignment failed")?;
    let (qp_built, qp_built_secs, unsolved_built) = qps(&frames, &v, dt);

    // 2b. The Python pipeline's algorithm with showc's parts.
    let s = &ir.sampling;
    let stop = Stop {
        max_iterations: s.max_iterations,
        tolerance: s.tolerance,
        min_drift: 1e-3 * ir.fleet.vehicle.min_separation,
    };
    let n = frames.first().map_or(0, Vec::len);
    let t = Instant::now();
    let mut rng = Rng::new(s.seed, 0x6b6d_6561_6e73);
    let mut centres = kmeans_pp(&points[0], n, &mut rng);
    let mut lloyd_frames = Vec::with_capacity(points.len());
    let mut lloyd_energies = Vec::with_capacity(points.len());
    let mut lloyd_iterations = Vec::with_capacity(points.len());
    for p in &points {
        let r = lloyd(p, centres, Update::Mean, stop);
        lloyd_energies.push(r.inertia);
        lloyd_iterations.push(r.iterations);
        centres = r.centres;
        lloyd_frames.push(centres.clone());
    }
    let lloyd_secs = t.elapsed().as_secs_f64();
    let (lloyd_chain, lloyd_lsap_cost, lloyd_lsap_secs) = chain(&lloyd_frames).ok_or("the assignment failed")?;
    let (qp_lloyd, qp_lloyd_secs, unsolved_lloyd) = qps(&lloyd_chain, &v, dt);
    println!(
        "as built, matched and solved again: assignment {lsap_secs:.3} s (cost {lsap_cost:.6e}; indices kept \
         {keep_cost:.6e}), QPs {qp_built_secs:.3} s ({unsolved_built} unsolved)"
    );
    println!(
        "Lloyd on every frame: k-means {lloyd_secs:.3} s ({} iterations), assignment {lloyd_lsap_secs:.3} s, QPs \
         {qp_lloyd_secs:.3} s ({unsolved_lloyd} unsolved)",
        lloyd_iterations.iter().sum::<usize>()
    );
    let report = json!({
        "show": file,
        "threads": rayon::current_num_threads(),
        "frames": frames.len(),
        "vehicles": n,
        "points": points.iter().map(Vec::len).collect::<Vec<_>>(),
        "frame_period": dt,
        "qp_vmax": vmax,
        "qp_amax": amax,
        "speed_samples": K,
        "built": built,
        "built_spline": {"vehicles": splines.vehicles.len(), "solved": solved, "knots": flight_knots},
        "starts": starts,
        "energies": energies,
        "keep_cost": keep_cost,
        "lsap": {"seconds": lsap_secs, "cost": lsap_cost},
        "qp": {"seconds": qp_built_secs, "objectives": qp_built, "unsolved": unsolved_built},
        "lloyd": {
            "seconds": lloyd_secs, "energies": lloyd_energies, "iterations": lloyd_iterations,
            "lsap_seconds": lloyd_lsap_secs, "lsap_cost": lloyd_lsap_cost,
            "qp_seconds": qp_lloyd_secs, "qp_objectives": qp_lloyd, "qp_unsolved": unsolved_lloyd,
        },
    });
    if let Some(dir) = dump {
        let io = |e: std::io::Error| e.to_string();
        std::fs::create_dir_all(dir).map_err(io)?;
        for (f, (p, g)) in points.iter().zip(&frames).enumerate() {
            write_f64s(&dir.join(format!("points_{f}.f64")), p).map_err(io)?;
            write_f64s(&dir.join(format!("goals_{f}.f64")), g).map_err(io)?;
        }
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        std::fs::write(dir.join("showc.json"), text + "\n").map_err(io)?;
    }
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let after = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1));
    let file = after("--show").map_or("shows/scale/shell_square.show", String::as_str);
    if let Err(e) = run(file, dump_dir().as_deref()) {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
