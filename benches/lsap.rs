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
    for (name, large) in [("dense", false), ("tree", true)] {
        let t = Instant::now();
        let solved = if large { lsap::solve_large(&rows, &cols) } else { lsap::solve_stats(&rows, &cols, &[]) };
        let (m, st) = solved.unwrap_or_else(|| std::process::exit(3));
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{name:>6} {:>6} {secs:>10.4} {:>22.12e} early {} searches {} scanned {}",
            rows.len(),
            m.cost,
            st.matched_early,
            st.searches,
            st.scanned
        );
        if std::env::args().any(|a| a == "--tree-only") {
            continue;
        }
    }
    Ok(())
}

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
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
