//! `showc verify FILE.skyc`: Skybrush's own fixture (straight segments,
//! per-drone takeoff times, no validation settings), round trips of
//! compiled shows, the flags, and every kind of bad file.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::{Read as _, Write as _};

use common::{root, showc};
use serde_json::Value;
use showc::driver;

/// The Skybrush shows the import tests read: the project's own fixture
/// (always) and Skybrush's example show where it is beside the checkout.
fn fixtures() -> Vec<(std::path::PathBuf, Option<tempfile::NamedTempFile>)> {
    let own = common::skybrush::skyc_file();
    let mut all = vec![(own.path().to_path_buf(), Some(own))];
    if let Some(p) = common::skybrush::skybrush_example() {
        all.push((p, None));
    }
    all
}

fn verify(args: &[&str]) -> (Option<i32>, Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let rp = dir.path().join("r.json");
    let mut all = vec!["verify"];
    all.extend_from_slice(args);
    // The folder too (`build/<stem>/` by default), inside the scratch.
    let out = dir.path().join("out");
    all.extend_from_slice(&["--report", rp.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let o = showc(&all, &root());
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let r = std::fs::read_to_string(&rp).ok().map_or(Value::Null, |t| serde_json::from_str(&t).unwrap());
    (o.status.code(), r, err)
}

/// The fixture's trajectories read independently: per drone, (t, position)
/// of each point on the show clock (takeoffTime added).
fn fixture_points(file: &std::path::Path) -> Vec<Vec<(f64, [f64; 3])>> {
    let bytes = std::fs::read(file).unwrap();
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    (1..=3)
        .map(|d| {
            let mut s = String::new();
            z.by_name(&format!("drones/drone_0{d}/trajectory.json")).unwrap().read_to_string(&mut s).unwrap();
            let v: Value = serde_json::from_str(&s).unwrap();
            let t0 = v["takeoffTime"].as_f64().unwrap();
            v["points"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| {
                    let q = p[1].as_array().unwrap();
                    (t0 + p[0].as_f64().unwrap(), [0, 1, 2].map(|k| q[k].as_f64().unwrap()))
                })
                .collect()
        })
        .collect()
}

fn at(pts: &[(f64, [f64; 3])], t: f64) -> [f64; 3] {
    if t <= pts[0].0 {
        return pts[0].1;
    }
    for w in pts.windows(2) {
        if t <= w[1].0 && w[1].0 > w[0].0 {
            let f = (t - w[0].0) / (w[1].0 - w[0].0);
            return [0, 1, 2].map(|k| w[0].1[k] + f * (w[1].1[k] - w[0].1[k]));
        }
    }
    pts[pts.len() - 1].1
}

#[test]
fn skybrush_shows_fail_on_their_velocity_jumps() {
    for (f, _keep) in fixtures() {
        fails_on_its_velocity_jumps(&f);
    }
}

fn fails_on_its_velocity_jumps(f: &std::path::Path) {
    let (code, r, err) = verify(&[f.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    let v = &r["verification"];
    assert_eq!(v["passed"], false);
    // Every violation is an unbounded acceleration at a join, with its
    // drone and time; each is a point where the file's straight segments
    // change velocity.
    let pts = fixture_points(f);
    let viol = v["violations"].as_array().unwrap();
    assert!(!viol.is_empty());
    for x in viol {
        assert_eq!(x["check"], "acceleration");
        assert_eq!(x["unbounded"], true);
        let d = x["vehicles"][0].as_u64().unwrap() as usize;
        let t = x["t_s"].as_f64().unwrap();
        let k = pts[d].iter().position(|p| (p.0 - t).abs() < 1e-9).expect("a join of the file");
        let vel = |a: (f64, [f64; 3]), b: (f64, [f64; 3])| [0, 1, 2].map(|c| (b.1[c] - a.1[c]) / (b.0 - a.0));
        let (v0, v1) = (vel(pts[d][k - 1], pts[d][k]), vel(pts[d][k], pts[d][k + 1]));
        assert!((0..3).any(|c| (v0[c] - v1[c]).abs() > 1e-6), "no jump at {t} s");
    }
    // Every jump of the file is reported.
    let jumps: usize = pts
        .iter()
        .map(|p| {
            let vs: Vec<[f64; 3]> = p
                .windows(2)
                .filter(|w| w[1].0 > w[0].0)
                .map(|w| [0, 1, 2].map(|c| (w[1].1[c] - w[0].1[c]) / (w[1].0 - w[0].0)))
                .collect();
            vs.windows(2).filter(|w| (0..3).any(|c| (w[0][c] - w[1][c]).abs() > 1e-6)).count()
        })
        .sum();
    assert_eq!(viol.len(), jumps);
    assert!(err.contains("showc::verify::acceleration") && err.contains("drone_01"), "{err}");
    // The closest approach is what dense sampling of the file finds.
    let mut dense = f64::INFINITY;
    let end = pts.iter().map(|p| p[p.len() - 1].0).fold(0.0, f64::max);
    let mut t = 0.0;
    while t <= end {
        for i in 0..3 {
            for j in i + 1..3 {
                let (a, b) = (at(&pts[i], t), at(&pts[j], t));
                dense = dense.min(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt());
            }
        }
        t += 0.01;
    }
    let got = v["min_separation_m"]["value"].as_f64().unwrap();
    assert!(got <= dense + 1e-9 && got >= dense - 1e-3, "{got} vs dense {dense}");
    // It is flown too: nominal and default disturbances.
    let sim = &r["simulation"];
    assert!(sim["nominal"]["tracking_error_m"]["p99"]["value"].as_f64().unwrap() > 0.0);
    assert_eq!(sim["disturbed"]["disturbances"]["default"], true);
    assert_eq!(sim["nominal"]["vehicles"].as_array().unwrap().len(), 3);
    // No validation settings: the limits are the vehicle model's.
    assert_eq!(r["limits"]["from"]["max_speed_xy"], "vehicle");
    assert_eq!(r["vehicle_model"], "show_drone");
}

#[test]
fn flags_replace_the_files_limits() {
    for (f, _keep) in fixtures() {
        flags_replace_limits(&f);
    }
}

fn flags_replace_limits(f: &std::path::Path) {
    let (_, r, _) =
        verify(&[f.to_str().unwrap(), "--min-distance", "6m", "--max-climb", "1m/s", "--vehicle", "heavy_show_drone"]);
    assert_eq!(r["limits"]["min_distance_m"], 6.0);
    assert_eq!(r["limits"]["from"]["min_distance"], "flag");
    assert_eq!(r["vehicle_model"], "heavy_show_drone");
    let checks: Vec<&str> =
        r["verification"]["violations"].as_array().unwrap().iter().map(|x| x["check"].as_str().unwrap()).collect();
    assert!(checks.contains(&"separation"), "{checks:?}");
    // Both fixtures climb at 1.44 m/s.
    assert!(checks.contains(&"climb"), "{checks:?}");
    assert_eq!(r["limits"]["max_climb_mps"], 1.0);
}

#[test]
fn a_compiled_show_round_trips_through_skyc() {
    let dir = tempfile::tempdir().unwrap();
    let show = root().join("shows/paper/fig5_sphere_square.show");
    let o = showc(&["build", show.to_str().unwrap(), "--emit", "skyc", "-o", "out"], dir.path());
    assert_eq!(o.status.code(), Some(0));
    let file = dir.path().join("out/show.skyc");
    let imported = showc::skyc::import::read("show.skyc", &std::fs::read(&file).unwrap()).unwrap();
    let mut c = driver::compile_file(&show);
    let passes = driver::run_passes(&mut c, showc::stage::Stage::Verify);
    let splines = passes.splines.unwrap();
    assert_eq!(imported.drones.len(), splines.vehicles.len());
    for (d, v) in imported.drones.iter().zip(&splines.vehicles) {
        for p in &d.pieces {
            for u in [0.0, 0.5, 1.0] {
                let t = p.t0 + u * (p.t1 - p.t0);
                let (a, b) = (p.at(u), v.spline.position(t));
                for k in 0..3 {
                    assert!((a[k] - b[k]).abs() < 1e-9, "{} at {t}: {a:?} vs {b:?}", d.name);
                }
            }
        }
    }
    // Verified against its own limits, it passes.
    let (code, r, err) = verify(&[file.to_str().unwrap(), "--vehicle", "paper_quadrotor"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(r["limits"]["from"]["min_distance"], "file");
    assert_eq!(r["verification"]["passed"], true);
    // Flown from the file, it tracks as the build's own simulation does.
    let p99 = r["simulation"]["nominal"]["tracking_error_m"]["p99"]["value"].as_f64().unwrap();
    assert!(p99 < 0.1, "{p99}");
}

fn skyc_with(entries: &[(&str, &str)]) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".skyc").tempfile().unwrap();
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, text) in entries {
        z.start_file(*name, zip::write::SimpleFileOptions::default()).unwrap();
        z.write_all(text.as_bytes()).unwrap();
    }
    f.write_all(&z.finish().unwrap().into_inner()).unwrap();
    f
}

const ONE: &str =
    r#"{"version": 1, "swarm": {"drones": [{"type": "generic", "settings": {"trajectory": {"$ref": "./t.json#"}}}]}}"#;

#[test]
fn bad_files_are_input_errors() {
    let cases: Vec<(&str, Vec<(&str, &str)>)> = vec![
        ("showc::skyc::invalid", vec![("other.json", "{}")]),
        ("showc::skyc::version", vec![("show.json", r#"{"version": 2, "swarm": {"drones": []}}"#)]),
        ("showc::skyc::invalid", vec![("show.json", r#"{"version": 1, "swarm": {"drones": []}}"#)]),
        ("showc::skyc::invalid", vec![("show.json", r#"{"version": 1, "swarm": {"drones": [{"settings": {}}]}}"#)]),
        ("showc::skyc::invalid", vec![("show.json", ONE)]),
        ("showc::skyc::invalid", vec![("show.json", "{not json")]),
        (
            "showc::skyc::invalid",
            vec![
                ("show.json", ONE),
                ("t.json", r#"{"version": 1, "points": [[0, [0,0,0], []], [1, [1,0,0], [[0,0,0],[0,0,1],[1,1,1]]]]}"#),
            ],
        ),
        (
            "showc::skyc::invalid",
            vec![("show.json", ONE), ("t.json", r#"{"version": 1, "points": [[2, [0,0,0], []], [1, [1,0,0], []]]}"#)],
        ),
        ("showc::skyc::version", vec![("show.json", ONE), ("t.json", r#"{"version": 7, "points": []}"#)]),
        (
            "showc::skyc::invalid",
            vec![("show.json", ONE), ("t.json", r#"{"version": 1, "points": [[0, "here", []]]}"#)],
        ),
    ];
    for (code, entries) in cases {
        let f = skyc_with(&entries);
        let (got, _, err) = verify(&[f.path().to_str().unwrap()]);
        assert_eq!(got, Some(2), "{entries:?}: {err}");
        assert!(err.contains(code), "{entries:?}: expected {code}: {err}");
    }
    // Not a zip at all, and a truncated one.
    let mut f = tempfile::Builder::new().suffix(".skyc").tempfile().unwrap();
    f.write_all(b"this is not a zip").unwrap();
    let (got, _, err) = verify(&[f.path().to_str().unwrap()]);
    assert_eq!(got, Some(2));
    assert!(err.contains("showc::skyc::unreadable"), "{err}");
    let whole = common::skybrush::skyc();
    let mut f = tempfile::Builder::new().suffix(".skyc").tempfile().unwrap();
    f.write_all(&whole[..whole.len() / 2]).unwrap();
    let (got, _, err) = verify(&[f.path().to_str().unwrap()]);
    assert_eq!(got, Some(2), "{err}");
    // A vehicle model that does not exist.
    let own = common::skybrush::skyc_file();
    let (got, _, err) = verify(&[own.path().to_str().unwrap(), "--vehicle", "jumbo_jet"]);
    assert_eq!(got, Some(2));
    assert!(err.contains("showc::usage::vehicle"), "{err}");
}
