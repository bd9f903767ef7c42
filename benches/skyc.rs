//! Benchmark of the `.skyc` export, the largest part of a big show's
//! `emit`: a real show (fig5 by default) is compiled through the spline
//! pass, its fleet tiled in space to `--vehicles N` (vehicle j flies
//! vehicle j mod n's trajectory, moved by a few metres per copy, so that
//! no two drones' files are the same), and `skyc::export_each` is timed
//! on 1 and 2 threads. Each row gives the bytes written, the seconds and
//! the throughput in megabytes of archive a second, from which the export
//! of a record-scale show follows (record_16000 writes 595 MB of parts).
//!
//! ```text
//! cargo bench --bench skyc                                    # fig5 tiled to 5,000 vehicles
//! cargo bench --bench skyc -- --vehicles 16000 --threads 1,2 --runs 3
//! cargo bench --bench skyc -- --show shows/scale/record_1000.show --vehicles 1000
//! ```
//!
//! The archive's bytes are the same on every thread count; the benchmark
//! checks that too, and fails if they differ.

use std::time::Instant;

use showc::skyc;

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

/// The fleet of `plan` and `splines` tiled to `n` vehicles.
fn tile(plan: &mut showc::assign::Plan, splines: &mut showc::spline::Splines, n: usize) {
    let base = splines.vehicles.len();
    for j in base..n {
        let copy = j / base;
        #[allow(clippy::cast_precision_loss)]
        let shift = [3.1 * (copy % 40) as f64, 2.7 * (copy / 40) as f64, 0.0];
        let moved = |p: [f64; 3]| [p[0] + shift[0], p[1] + shift[1], p[2]];
        let mut v = splines.vehicles[j % base].clone();
        for c in &mut v.spline.control {
            *c = moved(*c);
        }
        splines.vehicles.push(v);
        if let Some(t) = plan.tracks.get(j % base).cloned() {
            let mut t = t;
            t.launch = moved(t.launch);
            t.landing = moved(t.landing);
            plan.tracks.push(t);
        }
    }
}

fn main() -> Result<(), String> {
    let file =
        arg("--show").unwrap_or_else(|| format!("{}/shows/paper/fig5_sphere_square.show", env!("CARGO_MANIFEST_DIR")));
    let mut c = showc::driver::compile_file(std::path::Path::new(&file));
    if c.ir.is_none() || c.diags.has_errors() {
        return Err(format!("{file} does not compile"));
    }
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Spline);
    let (Some(show), Some(mut plan), Some(mut splines)) = (c.ir.as_ref(), passes.plan, passes.splines) else {
        return Err(format!("{file}: the passes did not run through the spline"));
    };
    let n = arg("--vehicles").and_then(|s| s.parse().ok()).unwrap_or(5000).max(splines.vehicles.len());
    tile(&mut plan, &mut splines, n);
    let runs: usize = arg("--runs").and_then(|s| s.parse().ok()).unwrap_or(1).max(1);
    let threads: Vec<usize> =
        arg("--threads").unwrap_or_else(|| "1,2".into()).split(',').filter_map(|s| s.trim().parse().ok()).collect();
    println!("| show | vehicles | threads | files | bytes | best s | MB/s |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let mut first: Option<Vec<(String, Vec<u8>)>> = None;
    for &t in &threads {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().map_err(|e| e.to_string())?;
        let mut best = f64::INFINITY;
        let mut files = vec![];
        for _ in 0..runs {
            let clock = Instant::now();
            files = pool.install(|| skyc::export(show, &plan, &splines))?;
            best = best.min(clock.elapsed().as_secs_f64());
        }
        let bytes: usize = files.iter().map(|(_, b)| b.len()).sum();
        #[allow(clippy::cast_precision_loss)]
        let rate = bytes as f64 / 1e6 / best;
        let name = std::path::Path::new(&file).file_stem().map_or(String::new(), |s| s.to_string_lossy().into_owned());
        println!("| {name} | {n} | {t} | {} | {bytes} | {best:.3} | {rate:.1} |", files.len());
        match &first {
            None => first = Some(files),
            Some(f) if *f != files => return Err(format!("the archive on {t} threads differs from the first")),
            Some(_) => {}
        }
    }
    Ok(())
}
