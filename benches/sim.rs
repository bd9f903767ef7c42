//! Simulation benchmark: the whole simulation of the 1000-vehicle,
//! five-minute record show (`shows/scale/record_1000.show`), and how its
//! time grows with the fleet (the first 250, 500 and 1000 vehicles of the
//! same show flown alone).
//!
//! `cargo bench --bench sim` compiles the show as far as its trajectories
//! (not timed), then flies it: per fleet size, the nominal run's time, its
//! control steps, the time per vehicle-step, and the ratio of the show's
//! flight time to the simulation's (how much faster than real time); and
//! for the whole fleet, the disturbed run (wind, turbulence, noise) too.
//! `-- --quick` flies 250 vehicles only. `-- --show FILE` flies that
//! show's whole fleet instead (with `--quick`, the nominal run only).
//! `-- --compile-only` stops before the flights: under callgrind, its
//! instruction count taken from a whole run's is the flights' alone.
//!
//! `-- --parts` instead times a vehicle's control step taken apart (the
//! quadrotor's integration steps, the turbulence's with its filters worked
//! out at each step or held over the control step, with the polar
//! method's normal draws or the ziggurat's), and one normal draw by
//! either method.
//!
//! `-- --gains` instead sweeps the controller's gains on the paper's
//! figure 5 show (15 vehicles, nominal run) and prints the tracking and
//! synchrony errors of each combination, best first: how the defaults
//! were chosen.

use std::time::Instant;

use showc::driver;
use showc::ir::{Disturbances, Turbulence};

fn sweep() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/paper/fig5_sphere_square.show");
    let mut c = driver::compile_file(&path);
    let passes = driver::run_passes(&mut c, showc::stage::Stage::Verify);
    let (Some(show), Some(plan), Some(splines)) = (c.ir.as_ref(), passes.plan.as_ref(), passes.splines.as_ref()) else {
        eprintln!("the show did not compile");
        std::process::exit(1);
    };
    let mut show = show.clone();
    let mut rows = vec![];
    for lookahead in [0.0, 0.05, 0.1, 0.2] {
        for along_p in [1.0, 2.0, 3.0] {
            for along_d in [0.0, 0.2, 0.5] {
                for cross_p in [1.0, 1.5, 3.0] {
                    for feed_forward in [0.0, 0.1, 0.3] {
                        let g = showc::ir::Gains { along_p, along_d, cross_p, cross_d: 0.2, feed_forward, lookahead };
                        show.simulation.gains = g.clone();
                        let r = showc::sim::fly(
                            &show,
                            plan,
                            splines,
                            &Disturbances::none(),
                            false,
                            &showc::progress::Progress::default(),
                        );
                        rows.push((r.tracking.p99, r.tracking.mean, r.synchrony.p99, r.activations, g));
                    }
                }
            }
        }
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    println!("fig5_sphere_square, nominal run, {} combinations (cross_d 0.2), best first:", rows.len());
    println!("tracking p99  mean   synchrony p99  activations  along_p along_d cross_p feed_forward lookahead");
    for (p99, mean, sync, act, g) in rows.iter().take(15) {
        println!(
            "{p99:12.3} {mean:6.3} {sync:14.3} {act:12}  {:7} {:7} {:7} {:12} {:9}",
            g.along_p, g.along_d, g.cross_p, g.feed_forward, g.lookahead
        );
    }
    let d = showc::ir::Gains::default();
    if let Some((p99, mean, sync, act, _)) = rows.iter().find(|r| r.4 == d) {
        println!("defaults: tracking p99 {p99:.3} m, mean {mean:.3} m, synchrony p99 {sync:.3} m, {act} activations");
    }
}

/// `-- --parts`: a vehicle's control step taken apart, each part timed on
/// one thread over many steps: the quadrotor's five integration steps
/// (`quad::Stepper::steps`), and the Dryden turbulence's five steps with
/// the filters worked out at each (`wind::Wind::step`) or once for the
/// control step (`wind::Wind::coefficients`, then `step_with`), with the
/// polar method's normal draws or the ziggurat's (as the simulation
/// does); and a normal draw alone by either.
fn parts() {
    use showc::math::Vec3;
    use showc::sim::{quad, wind};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/paper/fig5_sphere_square.show");
    let c = driver::compile_file(&path);
    let Some(show) = c.ir.as_ref() else {
        eprintln!("the show did not compile");
        std::process::exit(1);
    };
    let p = quad::Params::of(&show.fleet.vehicle);
    let h = show.simulation.step;
    let stepper = quad::Stepper::new(&p, h);
    let steps = 200_000u32;
    // A vehicle climbing and weaving through a gusty wind.
    let mut s = quad::State::at_rest(Vec3::new(0.0, 0.0, 10.0), 0.0);
    let t = Instant::now();
    for k in 0..steps {
        let a = f64::from(k) * 0.05;
        let cmd = Vec3::new(3.0 * a.sin(), 2.0 * a.cos(), 0.5 * (0.3 * a).sin());
        stepper.steps(&mut s, cmd, Vec3::zeros(), 5, |q| Vec3::new(3.0, 0.5 * q.position[2].sin(), 0.0));
    }
    let quad_ns = t.elapsed().as_secs_f64() / f64::from(steps) * 1e9;
    let mut fresh = wind::Wind::new(3.0, 0.0, Turbulence::Light, 1, 0);
    let mut sum = 0.0;
    let t = Instant::now();
    for k in 0..steps {
        let alt = 20.0 + 10.0 * (f64::from(k) * 1e-3).sin();
        for _ in 0..5 {
            sum += fresh.step(h, alt, 4.0)[0];
        }
    }
    let fresh_ns = t.elapsed().as_secs_f64() / f64::from(steps) * 1e9;
    // The coefficients held over a control step's five integration steps,
    // with the polar method's normal draws and with the ziggurat's (the
    // simulation's).
    let mut held_run = |mut w: wind::Wind| {
        let t = Instant::now();
        for k in 0..steps {
            let alt = 20.0 + 10.0 * (f64::from(k) * 1e-3).sin();
            if let Some(c) = w.coefficients(h, alt, 4.0) {
                for _ in 0..5 {
                    sum += w.step_with(&c)[0];
                }
            }
        }
        t.elapsed().as_secs_f64() / f64::from(steps) * 1e9
    };
    let held_ns = held_run(wind::Wind::new(3.0, 0.0, Turbulence::Light, 1, 0));
    let zig_ns = held_run(wind::Wind::new(3.0, 0.0, Turbulence::Light, 1, 0).drawing(wind::Normals::Ziggurat));
    // A normal number alone, by either method.
    let draws = 2_000_000u32;
    let mut rng = showc::rng::Rng::new(1, 2);
    let t = Instant::now();
    for _ in 0..draws {
        sum += rng.next_normal();
    }
    let polar_ns = t.elapsed().as_secs_f64() / f64::from(draws) * 1e9;
    let table = wind::Ziggurat::tables();
    let t = Instant::now();
    for _ in 0..draws {
        sum += table.normal(&mut rng);
    }
    let ziggurat_ns = t.elapsed().as_secs_f64() / f64::from(draws) * 1e9;
    println!("one vehicle's control step (5 integration steps of {:.0} ms), {steps} steps, one thread:", h * 1e3);
    println!("  quadrotor                      {quad_ns:8.0} ns (ends at {:.1} m)", s.position.norm());
    println!("  turbulence, filters per step   {fresh_ns:8.0} ns");
    println!("  turbulence, filters held       {held_ns:8.0} ns");
    println!("  the same, ziggurat draws       {zig_ns:8.0} ns (checksum {sum:.3})");
    println!("one normal number: polar method {polar_ns:.1} ns, ziggurat {ziggurat_ns:.1} ns");
}

fn main() {
    if std::env::args().any(|a| a == "--gains") {
        sweep();
        return;
    }
    if std::env::args().any(|a| a == "--parts") {
        parts();
        return;
    }
    let quick = std::env::args().any(|a| a == "--quick");
    let args: Vec<String> = std::env::args().collect();
    let file = args.iter().position(|a| a == "--show").and_then(|i| args.get(i + 1));
    let path = match file {
        Some(f) => std::path::PathBuf::from(f),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/scale/record_1000.show"),
    };
    let t = Instant::now();
    let mut c = driver::compile_file(&path);
    let passes = driver::run_passes(&mut c, showc::stage::Stage::Spline);
    let (Some(show), Some(plan), Some(splines)) = (c.ir.as_ref(), passes.plan.as_ref(), passes.splines.as_ref()) else {
        eprintln!("the show did not compile");
        std::process::exit(1);
    };
    println!(
        "{}: {} vehicles, {:.0} s of flight, compiled in {:.1} s (not timed below); {} threads",
        path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        splines.vehicles.len(),
        plan.duration(),
        t.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    if std::env::args().any(|a| a == "--compile-only") {
        return;
    }
    let all = splines.vehicles.len();
    let sizes: Vec<usize> = match (file, quick) {
        (Some(_), _) => vec![all],
        (None, true) => vec![250],
        (None, false) => vec![250, 500, 1000],
    };
    for &n in &sizes {
        let mut sub = splines.clone();
        sub.vehicles.truncate(n);
        let r = showc::sim::fly(show, plan, &sub, &Disturbances::none(), false, &showc::progress::Progress::default());
        let vs = (n * r.steps) as f64;
        println!(
            "nominal   N {n:5}: {:7.2} s, {} control steps, {:.2} µs per vehicle-step, {:.1}× real time; tracking p99 {:.3} m, activations {}",
            r.seconds,
            r.steps,
            r.seconds / vs * 1e6,
            plan.duration() / r.seconds,
            r.tracking.p99,
            r.activations
        );
    }
    if !quick {
        let d = Disturbances {
            wind_speed: 5.0,
            wind_from: 0.0,
            turbulence: Turbulence::Light,
            position_noise: 0.02,
            failures: vec![],
        };
        let r = showc::sim::fly(show, plan, splines, &d, false, &showc::progress::Progress::default());
        println!(
            "disturbed N {:5}: {:7.2} s ({:.1}× real time), 5 m/s wind, light turbulence, 2 cm noise; tracking p99 {:.3} m",
            splines.vehicles.len(),
            r.seconds,
            plan.duration() / r.seconds,
            r.tracking.p99
        );
    }
}
