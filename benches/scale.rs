//! End-to-end benchmark of the record-scale shows (`shows/scale/`): each
//! show is built whole (`showc build`, every pass and every output) on 1
//! and 2 threads, and the time of every pass, the total, the wall-clock
//! time of the process and its peak memory are read back from the
//! build's `timings.json`, with the bytes of every file the build wrote
//! (a default build: `show.skyc`, or its parts above 5,000 vehicles, and
//! the report) and the time spent writing them (`emit`).
//!
//! ```text
//! cargo bench --bench scale                                   # record_1000, 1 and 2 threads
//! cargo bench --bench scale -- --shows record_1000,record_5000,record_16000 --threads 1,2
//! cargo bench --bench scale -- --shows record_1000_short,record_1000,record_1000_long --threads 2
//! cargo bench --bench scale -- --results scale.jsonl --plot book/src/figures
//! ```
//!
//! Each run's row is printed as a Markdown table row and, with
//! `--results FILE`, appended to FILE as one JSON object per line, so that
//! long runs (the 16,000-vehicle show takes minutes) can be made one at a
//! time and plotted together: `--plot DIR` (with no `--shows`, only the
//! rows already in FILE) writes `scale_vehicles.svg` (each pass's time
//! against the number of vehicles) and `scale_duration.svg` (against the
//! show's duration, at a fixed fleet) into DIR.
//!
//! A show is a name in `shows/scale/` or a path to any `.show` file (the
//! paper's shows, for instance). `--runs N` builds each show N times and
//! keeps the run of median total (its row says `runs`); `--baseline BIN`
//! builds each show with the showc binary BIN too (a build of the previous
//! code), alternating with the current one run by run so that both meet the
//! same machine, and prints the ratio of each pass's time (baseline over
//! current) after each pair of rows:
//!
//! ```text
//! cargo bench --bench scale -- --shows record_1000 --threads 2 --runs 3 --baseline /tmp/showc-before
//! ```
//!
//! `check` in the rows is the sum of the passes `showc check` runs (every
//! pass from `sample` to `energy`), the figure the speed targets are set on.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use plotters::prelude::*;
use serde_json::{Value, json};

/// The passes, in pipeline order, as `timings.json` names them, then the
/// sum of those `showc check` runs (`check`, added by [`run`]), the
/// outputs' writing and the whole build.
const PASSES: [&str; 11] =
    ["sample", "goals", "viewpoint", "assign", "spline", "verify", "simulate", "energy", "check", "emit", "total"];

/// The passes `showc check` runs, summed into `check`.
const CHECKED: [&str; 8] = ["sample", "goals", "viewpoint", "assign", "spline", "verify", "simulate", "energy"];

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A show's file: a path as given, or a name in `shows/scale/`.
fn show_file(show: &str) -> PathBuf {
    if show.ends_with(".show") { PathBuf::from(show) } else { root().join("shows/scale").join(format!("{show}.show")) }
}

/// Builds `show` on `threads` threads with the showc binary `bin`; its row.
fn run(bin: &Path, show: &str, threads: usize) -> Result<Value, String> {
    let file = show_file(show);
    let stem = file.file_stem().map_or_else(|| "show".into(), |s| s.to_string_lossy().into_owned());
    let out = std::env::temp_dir().join(format!("showc-scale-{stem}-{threads}-{}", std::process::id()));
    let clock = Instant::now();
    let status = Command::new(bin)
        .env("SHOWC_CACHE", "off")
        .args(["build", "-q", "--threads", &threads.to_string(), "-o"])
        .arg(&out)
        .arg(&file)
        .status()
        .map_err(|e| e.to_string())?;
    let wall = clock.elapsed().as_secs_f64();
    let read = |name: &str| -> Result<Value, String> {
        let text = std::fs::read_to_string(out.join(name)).map_err(|e| format!("{name}: {e}"))?;
        serde_json::from_str(&text).map_err(|e| format!("{name}: {e}"))
    };
    let mut timings = read("timings.json")?;
    let report = read("report.json")?;
    let check: f64 = CHECKED.iter().filter_map(|p| timings[*p].as_f64()).sum();
    timings["check"] = json!(check);
    // Every file written, by name (sorted), and their total.
    let mut files = serde_json::Map::new();
    let mut entries: Vec<(String, u64)> = std::fs::read_dir(&out)
        .map_err(|e| e.to_string())?
        .filter_map(Result::ok)
        .filter_map(|e| Some((e.file_name().to_string_lossy().into_owned(), e.metadata().ok()?.len())))
        .collect();
    entries.sort();
    let mut total = 0u64;
    for (name, bytes) in entries {
        total += bytes;
        files.insert(name, json!(bytes));
    }
    let _ = std::fs::remove_dir_all(&out);
    let s = &report["show"];
    Ok(json!({
        "show": stem,
        "binary": bin.display().to_string(),
        "threads": threads,
        "vehicles": s["vehicles"],
        "show_duration_s": s["show_duration_s"],
        "frames": s["frames"],
        "exit": status.code(),
        "wall_s": wall,
        "peak_memory_bytes": timings["peak_memory_bytes"],
        "emit_s": timings["emit"],
        "output_bytes": total,
        "files": files,
        "timings": timings,
    }))
}

fn header() {
    println!(
        "| show | code | vehicles | duration | threads | {} | wall | peak memory | outputs | exit |",
        PASSES.iter().map(|p| (*p).to_string()).collect::<Vec<_>>().join(" | ")
    );
    println!("|{}", " --- |".repeat(10 + PASSES.len()));
}

/// The run of median total among `runs` (the lower middle of an even count).
fn median(mut runs: Vec<Value>) -> Option<Value> {
    let total = |r: &Value| r["timings"]["total"].as_f64().unwrap_or(f64::INFINITY);
    runs.sort_by(|a, b| total(a).total_cmp(&total(b)));
    let n = runs.len();
    let mut m = runs.into_iter().nth(n.saturating_sub(1) / 2)?;
    m["runs"] = json!(n);
    Some(m)
}

/// Each pass's time in `base` over its time in `cur`, as a line.
fn ratios(base: &Value, cur: &Value) -> String {
    let each: Vec<String> = PASSES
        .iter()
        .filter_map(|p| {
            let (b, c) = (base["timings"][*p].as_f64()?, cur["timings"][*p].as_f64()?);
            (c > 0.0 && b > 0.0).then(|| format!("{p} {:.2}×", b / c))
        })
        .collect();
    format!("  baseline / current: {}", each.join(", "))
}

fn row(r: &Value) {
    let t = &r["timings"];
    let secs: Vec<String> = PASSES.iter().map(|p| t[*p].as_f64().map_or("–".into(), |s| format!("{s:.1} s"))).collect();
    println!(
        "| {} | {}{} | {} | {} s | {} | {} | {:.1} s | {:.2} GB | {:.1} MB | {} |",
        r["show"].as_str().unwrap_or("?"),
        r["code"].as_str().unwrap_or("current"),
        r["runs"].as_u64().filter(|&n| n > 1).map_or(String::new(), |n| format!(", median of {n}")),
        r["vehicles"],
        r["show_duration_s"],
        r["threads"],
        secs.join(" | "),
        r["wall_s"].as_f64().unwrap_or(f64::NAN),
        r["peak_memory_bytes"].as_f64().unwrap_or(f64::NAN) / 1e9,
        r["output_bytes"].as_f64().unwrap_or(f64::NAN) / 1e6,
        r["exit"],
    );
    // Each file's bytes, on a line of its own after the row.
    if let Some(files) = r["files"].as_object() {
        let each: Vec<String> =
            files.iter().map(|(name, b)| format!("{name} {:.2} MB", b.as_f64().unwrap_or(f64::NAN) / 1e6)).collect();
        println!("  files: {}; emit {:.1} s", each.join(", "), r["emit_s"].as_f64().unwrap_or(f64::NAN));
    }
}

/// One log-log plot of each pass's time against `x` over `rows`.
fn plot(rows: &[&Value], x: &str, xlabel: &str, path: &Path, title: &str) -> Result<(), Box<dyn std::error::Error>> {
    let xs: Vec<f64> = rows.iter().filter_map(|r| r[x].as_f64()).collect();
    let all: Vec<f64> = rows
        .iter()
        .flat_map(|r| PASSES.iter().filter_map(|p| r["timings"][*p].as_f64()))
        .filter(|s| *s > 0.0)
        .collect();
    if xs.len() < 2 || all.is_empty() {
        return Ok(());
    }
    let (x0, x1) = xs.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let (y0, y1) = all.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let area = SVGBackend::new(path, (720, 480)).into_drawing_area();
    area.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((x0 * 0.8..x1 * 1.25).log_scale(), (y0.max(1e-3) * 0.5..y1 * 2.0).log_scale())?;
    chart.configure_mesh().x_desc(xlabel).y_desc("seconds").draw()?;
    for (i, pass) in PASSES.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| Some((r[x].as_f64()?, r["timings"][*pass].as_f64().filter(|s| *s > 0.0)?)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if pts.is_empty() {
            continue;
        }
        let colour = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))?
            .label(*pass)
            .legend(move |(a, b)| PathElement::new(vec![(a, b), (a + 16, b)], colour.stroke_width(2)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
    }
    chart.configure_series_labels().position(SeriesLabelPosition::UpperLeft).background_style(WHITE).draw()?;
    area.present()?;
    Ok(())
}

fn main() {
    let results = arg("--results").map(PathBuf::from);
    let shows: Vec<String> = match arg("--shows") {
        Some(s) => s.split(',').map(str::to_string).collect(),
        None if arg("--plot").is_some() => vec![],
        None => vec!["record_1000".into()],
    };
    let threads: Vec<usize> =
        arg("--threads").unwrap_or_else(|| "1,2".into()).split(',').filter_map(|t| t.parse().ok()).collect();
    let mut rows: Vec<Value> = results
        .as_ref()
        .and_then(|p| std::fs::read_to_string(p).ok())
        .map(|t| {
            t.lines()
                .filter_map(|l| serde_json::from_str::<Value>(l).ok())
                .filter(|r| r["code"] != "baseline")
                .collect()
        })
        .unwrap_or_default();
    if !shows.is_empty() {
        header();
    }
    let current = PathBuf::from(env!("CARGO_BIN_EXE_showc"));
    let baseline = arg("--baseline").map(PathBuf::from);
    let runs: usize = arg("--runs").and_then(|r| r.parse().ok()).unwrap_or(1).max(1);
    for show in &shows {
        for &t in &threads {
            // Current and baseline alternate, run by run.
            let (mut cur, mut base) = (vec![], vec![]);
            for _ in 0..runs {
                for (bin, into) in
                    std::iter::once((&current, &mut cur)).chain(baseline.as_ref().map(|b| (b, &mut base)))
                {
                    match run(bin, show, t) {
                        Ok(r) => into.push(r),
                        Err(e) => eprintln!("{show} on {t} threads ({}): {e}", bin.display()),
                    }
                }
            }
            let picked: Vec<Value> = [("current", median(cur)), ("baseline", median(base))]
                .into_iter()
                .filter_map(|(code, r)| {
                    let mut r = r?;
                    r["code"] = json!(code);
                    Some(r)
                })
                .collect();
            for r in &picked {
                row(r);
                if let Some(p) = &results {
                    use std::io::Write as _;
                    let line = format!("{r}\n");
                    let written = std::fs::OpenOptions::new()
                        .create(true)
                        .append(true)
                        .open(p)
                        .and_then(|mut f| f.write_all(line.as_bytes()));
                    if let Err(e) = written {
                        eprintln!("{}: {e}", p.display());
                    }
                }
            }
            if let [c, b] = picked.as_slice() {
                println!("{}", ratios(b, c));
            }
            // Only the current code's rows are plotted.
            rows.extend(picked.into_iter().filter(|r| r["code"] == "current"));
        }
    }
    if let Some(dir) = arg("--plot") {
        let dir = PathBuf::from(dir);
        // By fleet size: the five-minute shows, on the most threads measured.
        let most = rows.iter().filter_map(|r| r["threads"].as_u64()).max().unwrap_or(1);
        let five: Vec<&Value> = rows
            .iter()
            .filter(|r| r["threads"].as_u64() == Some(most))
            .filter(|r| r["show"].as_str().is_some_and(|s| !s.ends_with("_short") && !s.ends_with("_long")))
            .collect();
        let by_duration: Vec<&Value> = rows
            .iter()
            .filter(|r| r["threads"].as_u64() == Some(most) && r["vehicles"].as_u64() == Some(1000))
            .collect();
        let title = format!("each pass against the fleet's size ({most} threads)");
        if let Err(e) = plot(&five, "vehicles", "vehicles", &dir.join("scale_vehicles.svg"), &title) {
            eprintln!("plot: {e}");
        }
        let title = format!("each pass against the show's duration, 1,000 vehicles ({most} threads)");
        if let Err(e) =
            plot(&by_duration, "show_duration_s", "show duration, s", &dir.join("scale_duration.svg"), &title)
        {
            eprintln!("plot: {e}");
        }
    }
}
