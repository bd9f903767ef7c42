//! Real mesh sizes: a 2-million-triangle OBJ (a UV sphere, about 80 MB,
//! written by this program) loaded, validated and indexed by lowering,
//! then sampled by the goals pass, with the time of each and the process's
//! peak memory. The goal is under 5 s and under 1 GB in all.
//!
//! ```text
//! cargo bench --bench mesh                      # 2,000,000 triangles, 200 vehicles
//! cargo bench --bench mesh -- --rings 300 --fleet 100
//! cargo bench --bench mesh -- --cylinder-only --segments 40 --ratio 1000
//! ```
//!
//! Then the inside test alone on a long thin mesh: a cylinder 1000 times as
//! long as it is wide, along x, queried at points spread over its bounding
//! box (peak memory is the sphere's: it is printed first).

use std::fmt::Write as _;
use std::io::Write as _;
use std::time::Instant;

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

/// The process's peak resident memory, MB (Linux; 0 elsewhere).
fn peak_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// The process's resident memory now, MB (Linux; 0 elsewhere).
fn current_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// A UV sphere of radius 10 with `n` rings and 2n segments (4n(n-1)
/// triangles), as OBJ text written to `out` in chunks.
fn write_sphere(out: &mut impl std::io::Write, n: usize) -> std::io::Result<usize> {
    let seg = 2 * n;
    let mut buf = String::new();
    let flush = |buf: &mut String, out: &mut dyn std::io::Write| -> std::io::Result<()> {
        out.write_all(buf.as_bytes())?;
        buf.clear();
        Ok(())
    };
    let _ = writeln!(buf, "v 0 0 10");
    for i in 1..n {
        let th = std::f64::consts::PI * i as f64 / n as f64;
        for j in 0..seg {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / seg as f64;
            let _ = writeln!(
                buf,
                "v {:.6} {:.6} {:.6}",
                10.0 * th.sin() * ph.cos(),
                10.0 * th.sin() * ph.sin(),
                10.0 * th.cos()
            );
        }
        flush(&mut buf, out)?;
    }
    let _ = writeln!(buf, "v 0 0 -10");
    let bottom = 2 + (n - 1) * seg;
    let at = |i: usize, j: usize| 2 + (i - 1) * seg + (j % seg);
    let mut triangles = 0;
    for j in 0..seg {
        let _ = writeln!(buf, "f 1 {} {}", at(1, j), at(1, j + 1));
        let _ = writeln!(buf, "f {bottom} {} {}", at(n - 1, j + 1), at(n - 1, j));
        triangles += 2;
    }
    for i in 1..n - 1 {
        for j in 0..seg {
            let _ = writeln!(buf, "f {} {} {}", at(i, j), at(i + 1, j), at(i + 1, j + 1));
            let _ = writeln!(buf, "f {} {} {}", at(i, j), at(i + 1, j + 1), at(i, j + 1));
            triangles += 2;
        }
        flush(&mut buf, out)?;
    }
    flush(&mut buf, out)?;
    Ok(triangles)
}

/// The inside test on a long thin cylinder: the index's build time and
/// the time per query of points spread over its bounding box.
fn bench_long_cylinder() {
    let segments: u32 = arg("--segments").and_then(|s| s.parse().ok()).unwrap_or(40);
    let ratio: f64 = arg("--ratio").and_then(|s| s.parse().ok()).unwrap_or(1000.0);
    let queries: usize = arg("--queries").and_then(|s| s.parse().ok()).unwrap_or(200_000);
    let m = showc::geom::mesh::long_cylinder(segments, ratio);
    let t = Instant::now();
    let index = match showc::geom::mesh::MeshIndex::new(&m) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("the cylinder is not a solid: {e}");
            std::process::exit(1);
        }
    };
    let build = t.elapsed().as_secs_f64();
    let (lo, hi) = (index.stats().bbox_min, index.stats().bbox_max);
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let points: Vec<[f64; 3]> = (0..queries).map(|_| [0, 1, 2].map(|k| lo[k] + (hi[k] - lo[k]) * next())).collect();
    let t = Instant::now();
    let inside = points.iter().filter(|&&p| index.contains(p)).count();
    let query = t.elapsed().as_secs_f64();
    println!(
        "long cylinder {ratio}:1 along x: {} triangles, index built in {build:.2} s; \
         {queries} queries in {query:.2} s ({:.2} µs each, {:.1} % inside)",
        m.triangles.len(),
        query / queries as f64 * 1e6,
        100.0 * inside as f64 / queries as f64
    );
}

fn main() {
    if std::env::args().any(|a| a == "--cylinder-only") {
        bench_long_cylinder();
        return;
    }
    let rings: usize = arg("--rings").and_then(|s| s.parse().ok()).unwrap_or(708);
    let fleet: usize = arg("--fleet").and_then(|s| s.parse().ok()).unwrap_or(200);
    let Ok(dir) = tempfile::tempdir() else {
        eprintln!("cannot make a temporary folder");
        std::process::exit(2);
    };
    let obj = dir.path().join("big.obj");
    let written = std::fs::File::create(&obj)
        .map(std::io::BufWriter::new)
        .and_then(|mut f| write_sphere(&mut f, rings).and_then(|n| f.flush().map(|()| n)));
    let triangles = match written {
        Ok(n) => n,
        Err(e) => {
            eprintln!("cannot write the mesh: {e}");
            std::process::exit(2);
        }
    };
    let bytes = std::fs::metadata(&obj).map(|m| m.len()).unwrap_or(0);
    let before = peak_mb();
    let show = format!(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::mesh\nshow \"big mesh\" {{\n    fleet {fleet} × paper_quadrotor\n    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)\n    frames 2 Hz\n    at 0 s {{ mesh(file: \"big.obj\", size: 40 m) at (0 m, 0 m, 40 m) }}\n}}\n"
    );
    let t = Instant::now();
    let c = showc::driver::compile_bytes("big.show", show.as_bytes(), Some(dir.path().to_path_buf()));
    let lower = t.elapsed().as_secs_f64();
    if c.diags.has_errors() {
        eprintln!("{:?}", c.diags);
        std::process::exit(1);
    }
    let Some(ir) = c.ir else {
        eprintln!("no IR");
        std::process::exit(1);
    };
    let t = Instant::now();
    let o = showc::goals::generate(&ir, &showc::progress::Progress::default());
    let goals = t.elapsed().as_secs_f64();
    let Some(g) = o.goals else {
        eprintln!("{:?}", o.errors);
        std::process::exit(1);
    };
    println!("mesh: {triangles} triangles, {:.1} MB of OBJ", bytes as f64 / 1e6);
    println!("lower (read, hash, parse, validate, index): {lower:.2} s");
    println!("goals ({} points sampled, {fleet} goals): {goals:.2} s", g.frames[0].points);
    println!("load + sample: {:.2} s", lower + goals);
    println!("peak memory: {:.0} MB (before loading: {before:.0} MB)", peak_mb());
    drop(g);
    drop(ir);
    // Parsing alone, streamed and from the file read whole first: the peak
    // memory above what the process held before (Linux resets the peak
    // when 5 is written to /proc/self/clear_refs).
    for streamed in [true, false] {
        let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
        let base = current_mb();
        let t = Instant::now();
        let mesh = if streamed {
            std::fs::File::open(&obj).ok().and_then(|f| {
                showc::geom::mesh::load_mesh_from(
                    &mut std::io::BufReader::with_capacity(1 << 16, f),
                    showc::geom::mesh::MeshFormat::Obj,
                    Some(bytes),
                )
                .ok()
            })
        } else {
            std::fs::read(&obj)
                .ok()
                .and_then(|b| showc::geom::mesh::load_mesh(&b, showc::geom::mesh::MeshFormat::Obj).ok())
        };
        let took = t.elapsed().as_secs_f64();
        let n = mesh.as_ref().map_or(0, |m| m.triangles.len());
        let peak = if reset { format!("{:.0} MB", peak_mb() - base) } else { "unknown".into() };
        println!(
            "parse alone, {}: {n} triangles in {took:.2} s, peak {peak} above the {base:.0} MB held before",
            if streamed { "streamed" } else { "file read whole first" }
        );
    }
    if std::env::args().all(|a| a != "--sphere-only") {
        bench_long_cylinder();
    }
}
