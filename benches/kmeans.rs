//! k-means benchmark: Lloyd's algorithm on a thick spherical shell, the
//! sizes of the goals pass at scale (50k points / 500 goals, 100k / 1000,
//! 200k / 2000), 30 iterations from the same initial centres.
//!
//! `cargo bench --bench kmeans` prints the time per iteration and the
//! inertia. `cargo bench --bench kmeans -- --dump DIR` also writes the
//! points and initial centres (little-endian f64, row-major) and our
//! figures as JSON, for `benches/kmeans_vs_sklearn.py` to run scikit-learn
//! on the same data in the same run.
//!
//! Then, at each size, what the hinted searches save: the coverage cost
//! (eq. 16) of the result, searched from the tree alone and from the
//! assignment as a hint; and a turning frame's 2-D optimisation (the
//! shell's points projected, its converged centres turned by 1.5° as the
//! start), its first assignment from the tree and from the frame before's.
//! Each pair gives the same bits (checked), only the time differs.
//!
//! Last, the k-means++ seeding at those sizes and on to the record's
//! largest (1.6 million points, 16,000 goals): its time and its time per
//! goal, which a seeding that tested every block of points for every new
//! centre would see grow with the points.
//!
//! `cargo bench --bench kmeans -- --show FILE [--goals OUT]` instead runs
//! only the goals pass (sampling, k-means, viewpoint) on a show, prints the
//! time of its two stages, and writes `goals.json` to OUT if given: the
//! pass alone, without the stages after it that `showc build` runs.

mod common;

use common::{dump_dir, write_f64s};
use std::time::Instant;

use showc::goals::kmeans::{Stop, Update, inertia, kmeans_pp, lloyd, lloyd_hinted};
use showc::rng::Rng;

/// Points uniformly in the shell between radii 8 and 10 m.
fn shell(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut r = Rng::new(seed, 0);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let p = [r.next_f64() * 20.0 - 10.0, r.next_f64() * 20.0 - 10.0, r.next_f64() * 20.0 - 10.0];
        let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        if (8.0..=10.0).contains(&d) {
            out.push(p);
        }
    }
    out
}

/// Initial centres: k of the points, chosen at random without repeats.
fn init(points: &[[f64; 3]], k: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut r = Rng::new(seed, 1);
    let mut idx: Vec<usize> = (0..points.len()).collect();
    for i in 0..k {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
        let j = i + (r.next_f64() * (points.len() - i) as f64) as usize;
        idx.swap(i, j.min(points.len() - 1));
    }
    idx[..k].iter().map(|&i| points[i]).collect()
}

/// The goals pass alone on a show file.
fn goals_of(file: &str, out: Option<&String>) -> std::io::Result<()> {
    let c = showc::driver::compile_file(std::path::Path::new(file));
    let Some(ir) = c.ir.as_ref().filter(|_| !c.diags.has_errors()) else {
        return Err(std::io::Error::other(format!("{file} does not compile")));
    };
    let t = Instant::now();
    let o = showc::goals::generate(ir, &showc::progress::Progress::default());
    let total = t.elapsed().as_secs_f64();
    println!(
        "{file}: sample {:.0} ms, goals {:.0} ms, viewpoint {:.0} ms, total {:.0} ms, {} errors",
        o.sample_seconds * 1e3,
        o.goals_seconds * 1e3,
        o.viewpoint_seconds * 1e3,
        total * 1e3,
        o.errors.len()
    );
    if let (Some(path), Some(g)) = (out, o.goals.as_ref()) {
        std::fs::write(path, showc::goals::to_json(g).map_err(std::io::Error::other)?)?;
    }
    Ok(())
}

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let after = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1));
    if let Some(file) = after("--show") {
        return goals_of(file, after("--goals"));
    }
    let dump = dump_dir();
    let quick = args.iter().any(|a| a == "--quick");
    let iterations = 30;
    let repeats = if quick { 1 } else { 5 };
    println!("{:>8} {:>6} {:>12} {:>12} {:>22}", "points", "goals", "ms/iter", "total ms", "inertia");
    let mut results = vec![];
    for (n, k) in [(50_000, 500), (100_000, 1000), (200_000, 2000)] {
        let pts = shell(n, 7);
        let c0 = init(&pts, k, 7);
        let stop = Stop { max_iterations: iterations, tolerance: 0.0, min_drift: 0.0 };
        let mut best = f64::INFINITY;
        let mut inertia = 0.0;
        let mut ran = 0;
        for _ in 0..repeats {
            let t = Instant::now();
            let r = lloyd(&pts, c0.clone(), Update::Mean, stop);
            let secs = t.elapsed().as_secs_f64();
            best = best.min(secs);
            inertia = r.inertia;
            ran = r.iterations;
        }
        #[allow(clippy::cast_precision_loss)]
        let per = best / ran.max(1) as f64;
        println!("{n:>8} {k:>6} {:>12.3} {:>12.1} {inertia:>22.12e}", per * 1e3, best * 1e3);
        results.push(format!(
            "{{\"points\": {n}, \"goals\": {k}, \"iterations\": {ran}, \"seconds\": {best}, \"inertia\": {inertia:e}}}"
        ));
        if let Some(dir) = &dump {
            std::fs::create_dir_all(dir)?;
            write_f64s(&dir.join(format!("points_{n}.f64")), &pts)?;
            write_f64s(&dir.join(format!("init_{n}.f64")), &c0)?;
        }
    }
    if let Some(dir) = &dump {
        std::fs::write(dir.join("showc.json"), format!("[{}]\n", results.join(",\n")))?;
    }
    hinted(repeats);
    seeding(if quick { 1 } else { 3 });
    Ok(())
}

/// The best of `repeats` timings of `f`, s, and its last result.
fn best_of<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = f();
    for _ in 0..repeats {
        let t = Instant::now();
        out = f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, out)
}

/// The hinted searches against the tree alone, at the three sizes.
fn hinted(repeats: usize) {
    println!(
        "{:>8} {:>6} {:>14} {:>14} {:>16} {:>16}",
        "points", "goals", "cost ms", "cost hinted", "turn 2-D ms", "turn hinted"
    );
    for (n, k) in [(50_000, 500), (100_000, 1000), (200_000, 2000)] {
        let pts = shell(n, 7);
        let full = Stop { max_iterations: 30, tolerance: 0.0, min_drift: 0.0 };
        let r = lloyd(&pts, init(&pts, k, 7), Update::Mean, full);
        let (plain, a) = best_of(repeats, || inertia(&pts, &r.centres, None));
        let (fast, b) = best_of(repeats, || inertia(&pts, &r.centres, Some(&r.assign)));
        assert_eq!(a.to_bits(), b.to_bits(), "the hinted cost differs");
        // A turning frame: the 2-D problem of the frame before converged,
        // its centres turned by 1.5° as this one's start.
        let flat: Vec<[f64; 2]> = pts.iter().map(|p| [p[0], p[1]]).collect();
        let before = lloyd(&flat, init(&pts, k, 7).iter().map(|c| [c[0], c[1]]).collect(), Update::Mean, full);
        let (s, c) = 1.5f64.to_radians().sin_cos();
        let turned: Vec<[f64; 2]> = before.centres.iter().map(|g| [c * g[0] - s * g[1], s * g[0] + c * g[1]]).collect();
        let moves = Stop { max_iterations: 15, tolerance: 0.0, min_drift: 0.0 };
        let update = Update::Anchored { anchors: &turned, c: 50.0 };
        let (slow2, x) = best_of(repeats, || lloyd(&flat, turned.clone(), update, moves));
        let (fast2, y) =
            best_of(repeats, || lloyd_hinted(&flat, turned.clone(), Some(&before.assign), update, moves, None));
        assert!(x.assign == y.assign && x.centres == y.centres, "the hinted optimisation differs");
        println!(
            "{n:>8} {k:>6} {:>14.2} {:>14.2} {:>16.2} {:>16.2}",
            plain * 1e3,
            fast * 1e3,
            slow2 * 1e3,
            fast2 * 1e3
        );
    }
}

/// The k-means++ seeding of the shell, 100 points per goal, up to the
/// record's largest frame.
fn seeding(repeats: usize) {
    println!("{:>8} {:>6} {:>14} {:>16}", "points", "goals", "seeding ms", "us per goal");
    for k in [500, 1000, 2000, 5000, 16_000] {
        let pts = shell(100 * k, 7);
        let (secs, c) = best_of(repeats, || kmeans_pp(&pts, k, &mut Rng::new(7, 2)));
        assert_eq!(c.len(), k);
        #[allow(clippy::cast_precision_loss)]
        let per = secs / k as f64;
        println!("{:>8} {k:>6} {:>14.1} {:>16.2}", 100 * k, secs * 1e3, per * 1e6);
    }
}
