//! Assignment benchmark: squared distances between random points in a 50 m
//! cube (N = 1000, 2000, 5000), and consecutive frames (B = A + Gaussian
//! noise of 1 m), solved exactly; and a re-plan: the consecutive-frame
//! problem again with the vehicles 10 cm off, warm-started from its first
//! solution (matching and duals), against which "resolve cold" compares.
//!
//! `cargo bench --bench lsap` prints the time, the optimal cost and what
//! the solve did; `-- --dump DIR` also writes the instances (little-endian
//! f64, row-major) and our figures for `benches/lsap_vs_scipy.py`;
//! `-- --large` solves N = 10,000 alone and prints the process's peak
//! memory (run it by itself: the peak is the process's).
//!
//! `-- --show FILE` runs a show's goals (the goals and viewpoint passes),
//! then solves its large hand-overs twice — the takeoff (pads at the safe
//! altitude to the first frame), each keyframe change (the last goals of
//! one keyframe to the fresh goals of the next, in a shuffled order, as the
//! goals pass meets them) and the landing — with the dense searches and
//! with [`lsap::solve_large`] (candidate pairs, priced against all): times,
//! costs, the gap between them, and whether each result's optimality
//! certificate holds over every pair. With `--dump DIR` the instances are
//! written too, for `--pair`; `--priced-only` skips the dense solves.
//!
//! `-- --weighted` times the energy balance's matchings
//! ([`lsap::general::solve_weighted`]: every pair's cost, a weight per
//! vehicle) on consecutive frames of N = 500, 1000 and 2000, the
//! weights exp(z/2) of a standard normal z, against the distance matching
//! of the same frames.
//!
//! `-- --takeoff N` solves a record-sized takeoff alone with
//! [`lsap::solve_large`]: N pads on a 2 m grid at 5 m to N random points in
//! a ball sized like `shows/scale/record.show`'s globe.

mod common;

use common::{dump_dir, write_f64s};
use std::time::Instant;

use showc::assign::lsap::{self, Warm};
use showc::rng::Rng;

fn cube(n: usize, rng: &mut Rng) -> Vec<[f64; 3]> {
    (0..n).map(|_| [rng.next_f64() * 50.0, rng.next_f64() * 50.0, rng.next_f64() * 50.0]).collect()
}

fn gauss(rng: &mut Rng) -> f64 {
    // Box–Muller.
    let u = rng.next_f64().max(1e-300);
    let v = rng.next_f64();
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

fn noisy(a: &[[f64; 3]], rng: &mut Rng) -> Vec<[f64; 3]> {
    a.iter().map(|p| [p[0] + gauss(rng), p[1] + gauss(rng), p[2] + gauss(rng)]).collect()
}

/// The process's peak resident memory, MB (Linux; 0 elsewhere).
fn peak_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .unwrap_or(0.0);
    kb / 1024.0
}

/// Points read from a little-endian f64 file, row-major (as `--dump` writes).
fn read_f64s(path: &str) -> std::io::Result<Vec<[f64; 3]>> {
    let bytes = std::fs::read(path)?;
    let xs: Vec<f64> = bytes.chunks_exact(8).map(|c| f64::from_le_bytes(std::array::from_fn(|k| c[k]))).collect();
    Ok(xs.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// `-- --pair A B`: one instance from files (rows A, columns B), solved
/// and timed, with what the solve did.
fn pair(a: &str, b: &str) -> std::io::Result<()> {
    let (rows, cols) = (read_f64s(a)?, read_f64s(b)?);
    let tree_only = std::env::args().any(|a| a == "--tree-only");
    for (name, large) in [("dense", false), ("tree", true)] {
        if tree_only && !large {
            continue;
        }
        let t = Instant::now();
        let solved = if large { lsap::solve_large(&rows, &cols) } else { lsap::solve_stats(&rows, &cols, &[]) };
        let (m, st) = solved.unwrap_or_else(|| std::process::exit(3));
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{name:>6} {:>6} {secs:>10.4} {:>22.12e} early {} searches {} scanned {} rounds {}",
            rows.len(),
            m.cost,
            st.matched_early,
            st.searches,
            st.scanned,
            st.rounds
        );
    }
    Ok(())
}

/// A named hand-over: its rows and columns.
type Problem = (String, Vec<[f64; 3]>, Vec<[f64; 3]>);

/// The large hand-overs of a show.
fn show_problems(file: &str) -> Vec<Problem> {
    let mut c = showc::driver::compile_file(std::path::Path::new(file));
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Viewpoint);
    let (Some(ir), Some(goals)) = (c.ir.as_ref(), passes.goals.as_ref()) else {
        eprintln!("{file}: no goals");
        std::process::exit(2)
    };
    let n = ir.fleet.count;
    let safe = ir.site.min_nav_altitude.max(ir.site.min_altitude);
    let lift = |ps: &[[f64; 3]]| -> Vec<[f64; 3]> { ps[..n].iter().map(|p| [p[0], p[1], p[2].max(safe)]).collect() };
    let frames = &goals.frames;
    let tl = &ir.timeline.frames;
    let mut out = vec![("takeoff".to_string(), frames[0].positions.clone(), lift(&ir.launch.positions))];
    for k in 1..frames.len() {
        // A keyframe's first frame, and the last held frame of the one
        // before (the frames of the move between already lead to it).
        let fresh = tl[k].keyframe != tl[k - 1].keyframe && tl[k].toward.is_none();
        let held = (0..k).rev().find(|&j| tl[j].toward.is_none() && tl[j].keyframe != tl[k].keyframe);
        let Some(j) = held.filter(|_| fresh) else { continue };
        let (a, b) = (&frames[j].positions, &frames[k].positions);
        if a.len() == b.len() {
            let mut b = b.clone();
            let mut r = Rng::new(7, k as u64);
            for i in (1..b.len()).rev() {
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
                let j = ((r.next_f64() * (i + 1) as f64) as usize).min(i);
                b.swap(i, j);
            }
            out.push((format!("keyframe {}", tl[k].keyframe), a.clone(), b));
        }
    }
    if let Some(last) = frames.last() {
        out.push(("landing".to_string(), last.positions.clone(), lift(&ir.landing.positions)));
    }
    out
}

/// `-- --show FILE`: see the module's documentation.
fn show(file: &str) {
    println!(
        "{:>12} {:>6} {:>10} {:>10} {:>22} {:>10} {:>6} {:>6} {:>7} {:>7} {:>8} {:>11}",
        "hand-over",
        "N",
        "dense s",
        "priced s",
        "cost",
        "gap",
        "dense",
        "priced",
        "rounds",
        "early",
        "searches",
        "relaxed"
    );
    let priced_only = std::env::args().any(|a| a == "--priced-only");
    let dump = dump_dir();
    for (name, rows, cols) in show_problems(file) {
        if let Some(dir) = &dump {
            let stem = name.replace(' ', "_");
            let wrote = std::fs::create_dir_all(dir)
                .and_then(|()| write_f64s(&dir.join(format!("{stem}_a.f64")), &rows))
                .and_then(|()| write_f64s(&dir.join(format!("{stem}_b.f64")), &cols));
            if let Err(e) = wrote {
                eprintln!("{}: {e}", dir.display());
                std::process::exit(2);
            }
        }
        let t = Instant::now();
        let (priced, st) = lsap::solve_large(&rows, &cols).unwrap_or_else(|| std::process::exit(3));
        let priced_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let dense = if priced_only {
            priced.clone()
        } else {
            lsap::solve_stats(&rows, &cols, &[]).unwrap_or_else(|| std::process::exit(3)).0
        };
        let dense_s = t.elapsed().as_secs_f64();
        let gap = (priced.cost - dense.cost) / dense.cost.max(f64::MIN_POSITIVE);
        let ok = |m: &lsap::Matching| if lsap::is_certified(&rows, &cols, m, 1e-9) { "yes" } else { "NO" };
        println!(
            "{name:>12} {:>6} {dense_s:>10.3} {priced_s:>10.3} {:>22.12e} {gap:>10.1e} {:>6} {:>6} {:>7} {:>7} {:>8} {:>11}",
            rows.len(),
            dense.cost,
            ok(&dense),
            ok(&priced),
            st.rounds,
            st.matched_early,
            st.searches,
            st.scanned
        );
    }
}

/// `-- --takeoff N`: see the module's documentation.
fn takeoff(n: usize) {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
    let side = (n as f64).sqrt().ceil() as usize;
    #[allow(clippy::cast_precision_loss)]
    let grid: Vec<[f64; 3]> = (0..n).map(|k| [2.0 * (k % side) as f64, 2.0 * (k / side) as f64, 5.0]).collect();
    #[allow(clippy::cast_precision_loss)]
    let (nf, sf) = (n as f64, side as f64);
    let radius = 2.5 * (3.0 * nf / (4.0 * std::f64::consts::PI)).cbrt();
    let height = 25.0 + 15.0 * (nf / (10.0 * std::f64::consts::PI.powi(2))).cbrt();
    let mut r = Rng::new(13, n as u64);
    let mut ball = Vec::with_capacity(n);
    while ball.len() < n {
        let p = [r.next_f64() * 2.0 - 1.0, r.next_f64() * 2.0 - 1.0, r.next_f64() * 2.0 - 1.0];
        if p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= 1.0 {
            ball.push([sf + radius * p[0], sf + radius * p[1], height + radius * p[2]]);
        }
    }
    let t = Instant::now();
    let (m, st) = lsap::solve_large(&ball, &grid).unwrap_or_else(|| std::process::exit(3));
    println!(
        "takeoff {n}: {:.3} s, cost {:.12e}, early {} searches {} relaxed {} rounds {}",
        t.elapsed().as_secs_f64(),
        m.cost,
        st.matched_early,
        st.searches,
        st.scanned,
        st.rounds
    );
}

/// `-- --weighted`: the balance's weighted matchings, timed.
fn weighted() {
    println!("{:>6} {:>12} {:>12} {:>22}", "N", "weighted s", "distance s", "weighted cost");
    for n in [500, 1000, 2000] {
        let mut rng = Rng::new(13, n as u64);
        let a = cube(n, &mut rng);
        let b = noisy(&a, &mut rng);
        let w: Vec<f64> = (0..n).map(|_| (0.5 * gauss(&mut rng)).exp()).collect();
        let t = Instant::now();
        let m = lsap::general::solve_weighted(&a, &b, &w, &[]).unwrap_or_else(|| std::process::exit(3));
        let weighted_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let _ = lsap::solve(&a, &b).unwrap_or_else(|| std::process::exit(3));
        let distance_s = t.elapsed().as_secs_f64();
        println!("{n:>6} {weighted_s:>12.3} {distance_s:>12.3} {:>22.6}", m.cost);
    }
}

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--weighted") {
        weighted();
        return Ok(());
    }
    if let Some(i) = args.iter().position(|a| a == "--takeoff") {
        let Some(n) = args.get(i + 1).and_then(|s| s.parse().ok()) else { std::process::exit(2) };
        takeoff(n);
        return Ok(());
    }
    if let Some(i) = args.iter().position(|a| a == "--show") {
        let Some(file) = args.get(i + 1) else { std::process::exit(2) };
        show(file);
        return Ok(());
    }
    if let Some(i) = args.iter().position(|a| a == "--pair") {
        let (Some(a), Some(b)) = (args.get(i + 1), args.get(i + 2)) else { std::process::exit(2) };
        return pair(a, b);
    }
    let dump = dump_dir();
    let large = std::env::args().any(|a| a == "--large");
    let sizes: &[usize] = if large { &[10_000] } else { &[1000, 2000, 5000] };
    let mut out = vec![];
    println!(
        "{:>12} {:>6} {:>10} {:>22} {:>8} {:>8} {:>14}",
        "case", "N", "seconds", "cost", "early", "searches", "scanned"
    );
    for kind in ["random", "consecutive", "resolve"] {
        for &n in sizes {
            let mut rng = Rng::new(11, n as u64);
            let a = cube(n, &mut rng);
            let b = if kind == "random" { cube(n, &mut rng) } else { noisy(&a, &mut rng) };
            // A re-plan: the consecutive-frame hand-over solved, then the
            // vehicles found 10 cm off their planned positions; solved again
            // from the first solution (its matching and duals).
            let (rows, prev) = if kind == "resolve" {
                let prev = lsap::solve(&a, &b).unwrap_or_else(|| std::process::exit(3));
                let mut r = Rng::new(12, n as u64);
                (a.iter().map(|p| p.map(|x| x + 0.1 * gauss(&mut r))).collect(), Some(prev))
            } else {
                (a.clone(), None)
            };
            let cols = b;
            let t = Instant::now();
            let solved = match &prev {
                Some(p) => lsap::solve_warm(&rows, &cols, Warm { goal: &p.goal, v: Some(&p.v) }),
                None => lsap::solve_stats(&rows, &cols, &[]),
            };
            let (m, st) = solved.unwrap_or_else(|| std::process::exit(3));
            let secs = t.elapsed().as_secs_f64();
            println!(
                "{kind:>12} {n:>6} {secs:>10.4} {:>22.12e} {:>8} {:>8} {:>14}",
                m.cost, st.matched_early, st.searches, st.scanned
            );
            out.push(format!("{{\"case\": \"{kind}\", \"n\": {n}, \"seconds\": {secs}, \"cost\": {:e}}}", m.cost));
            if let Some(dir) = &dump {
                std::fs::create_dir_all(dir)?;
                write_f64s(&dir.join(format!("{kind}_{n}_a.f64")), &rows)?;
                write_f64s(&dir.join(format!("{kind}_{n}_b.f64")), &cols)?;
            }
        }
    }
    if large {
        println!("peak memory: {:.1} MB", peak_mb());
    }
    if let Some(dir) = &dump {
        std::fs::write(dir.join("showc.json"), format!("[{}]\n", out.join(",\n")))?;
    }
    Ok(())
}
