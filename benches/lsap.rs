//! Assignment benchmark: squared distances between random points in a 50 m
//! cube (N = 1000, 2000, 5000), and consecutive frames (B = A + Gaussian
//! noise of 1 m), solved exactly.
//!
//! `cargo bench --bench lsap` prints the time and the optimal cost;
//! `-- --dump DIR` also writes the instances (little-endian f64, row-major)
//! and our figures for `benches/lsap_vs_scipy.py`.

mod common;

use common::{dump_dir, write_f64s};
use std::time::Instant;

use showc::assign::lsap;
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

fn main() -> std::io::Result<()> {
    let dump = dump_dir();
    let mut out = vec![];
    println!("{:>12} {:>6} {:>10} {:>22}", "case", "N", "seconds", "cost");
    for kind in ["random", "consecutive"] {
        for n in [1000usize, 2000, 5000] {
            let mut rng = Rng::new(11, n as u64);
            let a = cube(n, &mut rng);
            let b = if kind == "random" {
                cube(n, &mut rng)
            } else {
                a.iter().map(|p| [p[0] + gauss(&mut rng), p[1] + gauss(&mut rng), p[2] + gauss(&mut rng)]).collect()
            };
            let t = Instant::now();
            let m = lsap::solve(&a, &b).unwrap_or_else(|| std::process::exit(3));
            let secs = t.elapsed().as_secs_f64();
            println!("{kind:>12} {n:>6} {secs:>10.4} {:>22.12e}", m.cost);
            out.push(format!("{{\"case\": \"{kind}\", \"n\": {n}, \"seconds\": {secs}, \"cost\": {:e}}}", m.cost));
            if let Some(dir) = &dump {
                std::fs::create_dir_all(dir)?;
                write_f64s(&dir.join(format!("{kind}_{n}_a.f64")), &a)?;
                write_f64s(&dir.join(format!("{kind}_{n}_b.f64")), &b)?;
            }
        }
    }
    if let Some(dir) = &dump {
        std::fs::write(dir.join("showc.json"), format!("[{}]\n", out.join(",\n")))?;
    }
    Ok(())
}
