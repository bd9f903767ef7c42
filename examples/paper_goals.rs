//! The paper's Table I and figures 1 and 2, from the compiler.
//!
//! `cargo run --release --example paper_goals -- [FIGURE_DIR]` prints the
//! coverage table (markdown) for the sphere, the human, the cube and the
//! rhino of `shows/paper/`, for ĉ = ∞, 0.5 and 0, and, given a folder,
//! writes `fig1_sphere.svg` and `fig2_human.svg` there: the goals seen from
//! the viewpoint (bottom row) and from another angle (top row).

use std::path::Path;

use showc::goals::{self, Study};
use showc::plot::{Panel, grid};

const WEIGHTS: [Option<f64>; 3] = [None, Some(0.5), Some(0.0)];

fn study(file: &str) -> Result<Study, String> {
    let c = showc::driver::compile_file(Path::new(file));
    let ir = c.ir.ok_or_else(|| format!("{file} does not compile"))?;
    goals::study(&ir, &WEIGHTS).ok_or_else(|| format!("{file}: nothing to study"))
}

fn label(w: Option<f64>) -> String {
    w.map_or_else(|| "ĉ = ∞".to_string(), |c| format!("ĉ = {c}"))
}

fn figure(s: &Study, other: [f64; 3], caption: &str) -> String {
    let plane = s.plane;
    // Another angle: the view from 50 m along `other`.
    let side = goals::viewpoint::ViewPlane::new(
        &s.sample,
        {
            let c = plane.centre;
            [c[0] - other[0] * 50.0, c[1] - other[1] * 50.0, c[2] - other[2] * 50.0]
        },
        plane.fov,
    );
    let mut panels = vec![];
    for (view, name) in [(side, "other angle"), (Some(plane), "from the viewpoint")] {
        let Some(v) = view else { continue };
        for r in &s.rows {
            panels.push(Panel {
                title: format!("{}, {name}", label(r.weight)),
                cloud: s.sample.iter().step_by(4).filter_map(|p| v.image(*p)).collect(),
                dots: r.goals.iter().filter_map(|g| Some((v.image(*g)?, [0.85, 0.25, 0.1]))).collect(),
            });
        }
    }
    grid(&panels, 3, 260.0, caption)
}

fn main() -> Result<(), String> {
    let out = std::env::args().nth(1);
    let objects = [
        ("Sphere", "shows/paper/fig1_sphere.show"),
        ("Human", "shows/paper/fig2_human.show"),
        ("Cube", "shows/paper/table1_cube.show"),
        ("Rhino", "shows/paper/table1_rhino.show"),
    ];
    println!(
        "| object | goals | points | 3D ∞ | 3D 0.5 | 3D 0 | 2D ∞ | 2D 0.5 | 2D 0 | 2D gain 0.5 / 0 | 3D loss 0.5 / 0 |"
    );
    println!("| --- | --: | --: | --: | --: | --: | --: | --: | --: | --: | --: |");
    let mut studies = vec![];
    for (name, file) in objects {
        let s = study(file)?;
        let c3: Vec<f64> = s.rows.iter().map(|r| r.cost_3d).collect();
        let c2: Vec<f64> = s.rows.iter().map(|r| r.cost_2d).collect();
        let pct = |a: f64, b: f64| 100.0 * (b - a) / a;
        println!(
            "| {name} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} % / {:.1} % | +{:.1} % / +{:.1} % |",
            s.goals,
            s.points,
            c3[0],
            c3[1],
            c3[2],
            c2[0],
            c2[1],
            c2[2],
            pct(c2[0], c2[1]),
            pct(c2[0], c2[2]),
            pct(c3[0], c3[1]),
            pct(c3[0], c3[2]),
        );
        studies.push(s);
    }
    if let Some(dir) = out {
        let dir = Path::new(&dir);
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        let f1 =
            figure(&studies[0], [0.0, 1.0, 0.0], "20 goals on a sphere; the view is optimised along x (bottom row).");
        let f2 =
            figure(&studies[1], [1.0, 0.0, 0.0], "40 goals on a human; the view is optimised along y (bottom row).");
        std::fs::write(dir.join("fig1_sphere.svg"), f1).map_err(|e| e.to_string())?;
        std::fs::write(dir.join("fig2_human.svg"), f2).map_err(|e| e.to_string())?;
    }
    Ok(())
}
