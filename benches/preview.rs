//! Frame rate of `preview.html` in headless Chromium (its software WebGL,
//! SwiftShader, the only renderer on a machine without a GPU): a real show
//! (fig5 by default) is compiled, its scene tiled in space to each
//! `--vehicles` count (copy k flies the show's trajectories moved by a few
//! metres, with their lights), written as a page, opened at 1280×720 from
//! the orbit camera, and played: the page counts `requestAnimationFrame`
//! frames (`showcPreview.measureFps`). Each row gives the page's size, the
//! time to its first frame and the frames a second, the median of
//! `--runs`.
//!
//! ```text
//! cargo bench --bench preview                                   # 100, 1,000 and 16,000 vehicles
//! cargo bench --bench preview -- --vehicles 1000 --frames 240 --runs 5
//! ```
//!
//! Needs Chromium (`scripts/install-test-deps.sh`); says so and stops
//! without it.

#[path = "../tests/common/browser.rs"]
mod browser;

use std::time::Instant;

use showc::preview;

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

/// The scene's fleet (its vehicles `base`) tiled to `n` vehicles.
fn tile(scene: &preview::Scene, base: &[preview::Vehicle], n: usize) -> preview::Scene {
    let mut out = scene.clone();
    out.pads.clear();
    out.findings.clear();
    for j in 0..n {
        out.pads.push(moved(scene.pads[j % base.len()], j / base.len()));
    }
    out.fleet = preview::Fleet::of(n, |j| {
        let copy = j / base.len();
        let mut v = base[j % base.len()].clone();
        v.name = format!("drone_{j:05}");
        for p in &mut v.pieces {
            for c in &mut p.ctrl {
                *c = moved(*c, copy);
            }
        }
        v
    });
    out
}

/// A point of copy `copy` of the fleet: the copies side by side, 40 a row.
fn moved(p: [f64; 3], copy: usize) -> [f64; 3] {
    #[allow(clippy::cast_precision_loss)]
    let shift = [3.1 * (copy % 40) as f64, 2.7 * (copy / 40) as f64];
    [p[0] + shift[0], p[1] + shift[1], p[2]]
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), String> {
    let show = arg("--show").unwrap_or_else(|| "shows/paper/fig5_sphere_square.show".into());
    let counts: Vec<usize> = arg("--vehicles")
        .unwrap_or_else(|| "100,1000,16000".into())
        .split(',')
        .map(|s| s.trim().parse().map_err(|e| format!("--vehicles: {e}")))
        .collect::<Result<_, _>>()?;
    let frames: u32 = arg("--frames").map_or(Ok(120), |s| s.parse()).map_err(|e| format!("--frames: {e}"))?;
    let runs: usize = arg("--runs").map_or(Ok(3), |s| s.parse()).map_err(|e| format!("--runs: {e}"))?;
    let mut b = match browser::Browser::launch() {
        Ok(b) => b,
        Err(why) => {
            println!("preview benchmark not run: {why}");
            return Ok(());
        }
    };
    let mut c = showc::driver::compile_file(std::path::Path::new(&show));
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Verify);
    let ir = c.ir.as_ref().ok_or("the show has no IR")?;
    let scene = preview::of_build(ir, &passes).ok_or("the show has no preview")?;
    let plan = passes.plan.as_ref().ok_or("the show has no plan")?;
    let base: Vec<preview::Vehicle> =
        (0..plan.tracks.len()).map(|i| preview::build_vehicle(plan, passes.splines.as_ref(), i)).collect();
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    println!("{show}, tiled; {frames} frames a run, median of {runs}, 1280×720, orbit camera");
    println!("{:>9} {:>12} {:>14} {:>8}", "vehicles", "page, MB", "first frame, s", "fps");
    for n in counts {
        let page_path = dir.path().join(format!("preview_{n}.html"));
        let html = preview::html(&tile(&scene, &base, n));
        std::fs::write(&page_path, &html).map_err(|e| e.to_string())?;
        let (mut fps, mut ready) = (vec![], vec![]);
        for _ in 0..runs {
            let start = Instant::now();
            let page = b.open(&browser::file_url(&page_path), 1280, 720)?;
            b.eval(&page, "showcPreview.ready.then(() => true)")?;
            ready.push(start.elapsed().as_secs_f64());
            let f = b.eval(&page, &format!("showcPreview.measureFps({frames})"))?;
            fps.push(f.as_f64().ok_or("measureFps gave no number")?);
            let faults = b.faults(&page);
            if !faults.is_empty() {
                return Err(format!("{n} vehicles: {faults:?}"));
            }
            b.close(&page)?;
        }
        #[allow(clippy::cast_precision_loss)]
        let mb = html.len() as f64 / 1e6;
        println!("{n:>9} {mb:>12.1} {:>14.2} {:>8.1}", median(ready), median(fps));
    }
    Ok(())
}
