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
    // Airborne starts and ends in motion (Skybrush's example starts at
    // 1 m climbing and ends at 15 m): a jump from or to rest.
    let mut ends = 0;
    for x in viol {
        assert_eq!(x["check"], "acceleration");
        assert_eq!(x["unbounded"], true);
        let d = x["vehicles"][0].as_u64().unwrap() as usize;
        let t = x["t_s"].as_f64().unwrap();
        let k = pts[d].iter().position(|p| (p.0 - t).abs() < 1e-9).expect("a join of the file");
        let vel = |a: (f64, [f64; 3]), b: (f64, [f64; 3])| [0, 1, 2].map(|c| (b.1[c] - a.1[c]) / (b.0 - a.0));
        let n = pts[d].len();
        if k == 0 || k == n - 1 {
            let v = if k == 0 { vel(pts[d][0], pts[d][1]) } else { vel(pts[d][n - 2], pts[d][n - 1]) };
            assert!(v.iter().any(|c| c.abs() > 1e-6) && pts[d][k].1[2] > 0.5, "not moving in the air at {t} s");
            ends += 1;
            continue;
        }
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
    assert_eq!(viol.len(), jumps + ends);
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
        ("showc::skyc::reference", vec![("show.json", ONE)]),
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

/// Reads an archive through the library, as `showc verify` does.
fn read(bytes: &[u8]) -> Result<showc::skyc::import::Show, Box<showc::skyc::import::ImportError>> {
    showc::skyc::import::read("t.skyc", bytes).map_err(Box::new)
}

fn code_of(e: &showc::skyc::import::ImportError) -> String {
    miette::Diagnostic::code(e).map(|c| c.to_string()).unwrap_or_default()
}

const LINE: &str = r#"{"version": 1, "points": [[0, [0,0,10], []], [4, [4,0,10], []]]}"#;

fn drone_ref(r: &str) -> String {
    format!(
        r#"{{"version": 1, "swarm": {{"drones": [{{"settings": {{"name": "d", "trajectory": {{"$ref": "{r}"}}}}}}]}}}}"#
    )
}

fn zip_of(entries: &[(&str, &str)]) -> Vec<u8> {
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, text) in entries {
        z.start_file(*name, zip::write::SimpleFileOptions::default()).unwrap();
        z.write_all(text.as_bytes()).unwrap();
    }
    z.finish().unwrap().into_inner()
}

#[test]
fn references_are_followed_as_json_references() {
    // A chain through two entries, the last with a pointer; relative to
    // the entry that holds each reference.
    let chain = zip_of(&[
        ("show.json", &drone_ref("./drones/d/trajectory.json#")),
        ("drones/d/trajectory.json", r#"{"$ref": "../../shared/all.json#/trajectories/0"}"#),
        ("shared/all.json", &format!(r#"{{"trajectories": [{LINE}]}}"#)),
    ]);
    let s = read(&chain).unwrap();
    assert_eq!(s.drones[0].pieces.len(), 1);
    assert_eq!(s.drones[0].pieces[0].at(1.0), [4.0, 0.0, 10.0]);
    // A pointer into show.json itself, with an escaped key; and a
    // reference with a sibling key (the target extended by it).
    let inline = format!(
        r##"{{"version": 1, "defs": {{"a/b": {LINE}}}, "swarm": {{"drones": [{{"settings": {{"name": "d", "trajectory": {{"$ref": "#/defs/a~1b", "takeoffTime": 5}}}}}}]}}}}"##
    );
    let s = read(&zip_of(&[("show.json", &inline)])).unwrap();
    assert_eq!(s.drones[0].takeoff_time, 5.0);
    assert_eq!(s.drones[0].pieces[0].t0, 5.0);
    // The drone list and the points behind references too.
    let deep = zip_of(&[
        ("show.json", r#"{"version": 1, "swarm": {"drones": {"$ref": "d.json#/list"}}}"#),
        ("d.json", r#"{"list": [{"settings": {"trajectory": {"version": 1, "points": {"$ref": "p.json"}}}}]}"#),
        ("p.json", r#"[[0, [0,0,10], []], [4, [4,0,10], []]]"#),
    ]);
    assert_eq!(read(&deep).unwrap().drones[0].pieces.len(), 1);
}

#[test]
fn reference_loops_depths_and_dead_ends_are_refused_by_name() {
    let err = |entries: &[(&str, &str)]| {
        let e = read(&zip_of(entries)).unwrap_err();
        (code_of(&e), e.to_string())
    };
    // A loop through two entries.
    let (code, msg) = err(&[
        ("show.json", &drone_ref("a.json")),
        ("a.json", r#"{"$ref": "b.json#"}"#),
        ("b.json", r#"{"$ref": "a.json"}"#),
    ]);
    assert_eq!(code, "showc::skyc::reference");
    assert!(msg.contains("loop") && msg.contains("a.json → b.json → a.json"), "{msg}");
    assert!(!msg.contains("no points"), "{msg}");
    // A self-reference names its entry.
    let (code, msg) = err(&[
        ("show.json", &drone_ref("./drones/d1/trajectory.json#")),
        ("drones/d1/trajectory.json", r##"{"$ref": "#"}"##),
    ]);
    assert_eq!(code, "showc::skyc::reference");
    assert!(msg.contains("drones/d1/trajectory.json") && msg.contains("refers to itself"), "{msg}");
    // A chain of 40 entries: beyond the depth followed.
    let names: Vec<String> = (0..40).map(|i| format!("r{i}.json")).collect();
    let texts: Vec<String> = (0..40).map(|i| format!(r#"{{"$ref": "r{}.json"}}"#, i + 1)).collect();
    let mut entries: Vec<(&str, &str)> = vec![];
    let first = drone_ref("r0.json");
    entries.push(("show.json", &first));
    for (n, t) in names.iter().zip(&texts) {
        entries.push((n, t));
    }
    let (code, msg) = err(&entries);
    assert_eq!(code, "showc::skyc::reference");
    assert!(msg.contains("at most 32"), "{msg}");
    // A pointer to nothing, an entry that is not there, a way out.
    for (r, says) in [("a.json#/nope", "/nope"), ("b.json", "b.json"), ("../../x.json", "out of the archive")] {
        let (code, msg) = err(&[("show.json", &drone_ref(r)), ("a.json", LINE)]);
        assert_eq!(code, "showc::skyc::reference", "{r}");
        assert!(msg.contains(says), "{r}: {msg}");
    }
}

#[test]
fn a_number_that_is_not_one_is_refused_as_skybrush_refuses_it() {
    for (key, v) in [("takeoffTime", r#""soon""#), ("landingTime", "[]"), ("takeoffTime", "true")] {
        let t = format!(r#"{{"version": 1, "{key}": {v}, "points": [[0, [0,0,10], []], [4, [4,0,10], []]]}}"#);
        let e = read(&zip_of(&[("show.json", &drone_ref("t.json")), ("t.json", &t)])).unwrap_err();
        assert_eq!(code_of(&e), "showc::skyc::invalid");
        let msg = e.to_string();
        assert!(msg.contains(key) && msg.contains(v) && msg.contains("not a number"), "{msg}");
    }
    let show = r#"{"version": 1, "settings": {"validation": {"minDistance": "3 m"}}, "swarm": {"drones": [{"settings": {"trajectory": {"$ref": "t.json"}}}]}}"#;
    let e = read(&zip_of(&[("show.json", show), ("t.json", LINE)])).unwrap_err();
    assert!(e.to_string().contains("minDistance"), "{e}");
    // A trajectory without a version, or with no points: Skybrush refuses both.
    for t in [r#"{"points": [[0, [0,0,0], []]]}"#, r#"{"version": 1, "points": []}"#] {
        let e = read(&zip_of(&[("show.json", &drone_ref("t.json")), ("t.json", t)])).unwrap_err();
        assert_eq!(code_of(&e), "showc::skyc::invalid", "{t}: {e}");
    }
}

#[test]
fn times_and_coordinates_beyond_a_shows_domain_are_refused_naming_drone_and_piece() {
    // One piece of 1e9 s: refused before anything is simulated (it once
    // asked for 480 GB and aborted).
    let t = r#"{"version": 1, "points": [[0, [0,0,10], []], [4, [4,0,10], []], [1e9, [4,0,10], []]]}"#;
    let f = common::skybrush::file_of(&zip_of(&[("show.json", &drone_ref("t.json")), ("t.json", t)]));
    let (code, _, err) = verify(&[f.path().to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("showc::skyc::out_of_range"), "{err}");
    let e = read(&zip_of(&[("show.json", &drone_ref("t.json")), ("t.json", t)])).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("d's piece 2") && msg.contains("/points/2") && msg.contains("86400 s"), "{msg}");
    // A coordinate 1,000 km out, in a control point; a takeoff time of a year.
    for (t, says) in [
        (r#"{"version": 1, "points": [[0, [0,0,10], []], [4, [4,0,10], [[1e6,0,0]]]]}"#, "100000 m"),
        (r#"{"version": 1, "takeoffTime": 31536000, "points": [[0, [0,0,10], []]]}"#, "takeoffTime"),
    ] {
        let e = read(&zip_of(&[("show.json", &drone_ref("t.json")), ("t.json", t)])).unwrap_err();
        assert_eq!(code_of(&e), "showc::skyc::out_of_range");
        assert!(e.to_string().contains(says), "{e}");
    }
}

#[test]
fn a_zip_bomb_is_refused_at_the_cap_without_inflating_it() {
    // 300 MiB of spaces deflate to a few hundred kB: over the 256 MiB an
    // entry may decompress to.
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    z.start_file("show.json", opts).unwrap();
    let block = vec![b' '; 1 << 20];
    for _ in 0..300 {
        z.write_all(&block).unwrap();
    }
    let bytes = z.finish().unwrap().into_inner();
    assert!(bytes.len() < 2 << 20, "{}", bytes.len());
    let e = read(&bytes).unwrap_err();
    assert_eq!(code_of(&e), "showc::skyc::too_large");
    assert!(e.to_string().contains("256 MiB"), "{e}");
}

#[test]
fn more_drones_than_skybrush_loads_is_a_warning_naming_its_rule() {
    let one =
        showc::skyc::import::Drone { name: "d".into(), home: None, takeoff_time: 0.0, pieces: vec![], lights: None };
    let mut show = showc::skyc::import::Show {
        title: None,
        drones: vec![one; 5000],
        validation: showc::skyc::import::Validation::default(),
        fences: vec![],
        keep_out: vec![],
        location: None,
        cues: vec![],
        audio: None,
        audio_skipped: None,
    };
    assert!(showc::skyc::import::warnings("f.skyc", &show).is_empty());
    show.drones.push(show.drones[0].clone());
    let w = showc::skyc::import::warnings("f.skyc", &show);
    assert_eq!(w.len(), 1);
    let msg = w[0].to_string();
    assert!(msg.contains("5001 drones") && msg.contains("more than 5000") && msg.contains("MAX_DRONE_COUNT"), "{msg}");
    assert_eq!(miette::Diagnostic::code(&w[0]).unwrap().to_string(), "showc::skyc::too_many_drones");
    assert_eq!(miette::Diagnostic::severity(&w[0]), Some(miette::Severity::Warning));
}

/// The messages of `showc --format json verify FILE`.
fn messages(f: &std::path::Path) -> (Option<i32>, Vec<(String, String)>, Value) {
    let dir = tempfile::tempdir().unwrap();
    let rp = dir.path().join("r.json");
    let o = showc(&["--format", "json", "verify", f.to_str().unwrap(), "--report", rp.to_str().unwrap()], &root());
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let all = err
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .map(|d| (d["code"].as_str().unwrap_or("").to_string(), d["message"].as_str().unwrap_or("").to_string()))
        .collect();
    let r = std::fs::read_to_string(&rp).ok().map_or(Value::Null, |t| serde_json::from_str(&t).unwrap());
    (o.status.code(), all, r)
}

#[test]
fn verification_messages_give_each_violation_once_with_its_worst_figure_and_unit() {
    use common::skybrush::trajectory;
    let at = |x: f64, y: f64, z: f64| [x, y, z];
    // drone_01 hovers; drone_02 comes within 3 m of it, then within 4 m.
    let a = trajectory(&[(0.0, at(0.0, 0.0, 10.0), vec![]), (50.0, at(0.0, 0.0, 10.0), vec![])]);
    let b = trajectory(&[
        (0.0, at(10.0, 0.0, 10.0), vec![]),
        (5.0, at(3.0, 0.0, 10.0), vec![]),
        (10.0, at(30.0, 0.0, 10.0), vec![]),
        (40.0, at(30.0, 0.0, 10.0), vec![]),
        (45.0, at(4.0, 0.0, 10.0), vec![]),
        (50.0, at(30.0, 0.0, 10.0), vec![]),
    ]);
    // drone_03: a cubic whose own acceleration is 6.4 m/s² at its start,
    // ending at 2.6 m/s into a hold (a jump beside it), then a move with a
    // jump at each end.
    let d = 6.4 / 1.5;
    let c = trajectory(&[
        (0.0, at(40.0, 0.0, 10.0), vec![]),
        (2.0, at(40.0, 0.0, 10.0), vec![]),
        (4.0, at(46.0, 0.0, 10.0), vec![at(40.0, 0.0, 10.0), at(40.0 + d, 0.0, 10.0)]),
        (10.0, at(46.0, 0.0, 10.0), vec![]),
        (15.0, at(46.0, 5.0, 10.0), vec![]),
        (20.0, at(46.0, 5.0, 10.0), vec![]),
    ]);
    // drone_04 ends moving: 0.6 m/s, 5 m up.
    let e = trajectory(&[
        (0.0, at(-40.0, 0.0, 5.0), vec![]),
        (10.0, at(-40.0, 0.0, 5.0), vec![]),
        (20.0, at(-40.0, 6.0, 5.0), vec![]),
    ]);
    let validation = serde_json::json!({ "minDistance": 5, "maxAccelerationXY": 4, "maxAccelerationZ": 4,
        "maxVelocityXY": 8, "maxVelocityZ": 3, "maxAltitude": 150 });
    let f = common::skybrush::file_of(&common::skybrush::show_of(&[a, b, c, e], &validation));
    let (code, msgs, r) = messages(f.path());
    assert_eq!(code, Some(1), "{msgs:?}");
    let find = |who: &str, has: &str| {
        msgs.iter()
            .find(|m| m.1.starts_with(who) && m.1.contains(has))
            .unwrap_or_else(|| panic!("no `{who}…{has}` in {msgs:#?}"))
    };
    // The pair's worst is its smallest distance, in metres.
    let sep = find("drone_01 and drone_02", "distance below the limit 5 m");
    assert!(sep.1.contains("the worst 3.000 m at 5.00 s") && sep.1.contains("2 times, at "), "{}", sep.1);
    assert_eq!(sep.0, "showc::verify::separation");
    // The jumps beside the in-piece acceleration are counted, and the
    // in-piece acceleration is listed, each once.
    let jumps = find("drone_03's velocity jumps", "3 joins");
    assert!(
        jumps.1.contains("4.00 s, 10.00 s, 15.00 s") && jumps.1.contains("by up to 2.600 m/s (at 4.00 s)"),
        "{}",
        jumps.1
    );
    assert!(jumps.1.contains("beyond the limit 4 m/s²"), "{}", jumps.1);
    let acc = find("drone_03: acceleration", "beyond the limit 4 m/s²");
    assert!(acc.1.contains("the worst 6.400 m/s² at 2.00 s"), "{}", acc.1);
    // The end in motion.
    let end = find("drone_04's trajectory ends moving", "0.600 m/s");
    assert!(end.1.contains("5.000 m up at 20.00 s"), "{}", end.1);
    assert_eq!(end.0, "showc::verify::acceleration");
    // drone_04's join at 10 s is its own message; drone_01 has none.
    find("drone_04's velocity jumps", "1 join of");
    assert!(!msgs.iter().any(|m| m.1.starts_with("drone_01:") || m.1.starts_with("drone_01's")), "{msgs:#?}");
    // Every violation once in the report: drone_03's three jumps and one
    // stretch of in-piece acceleration.
    let viol = r["verification"]["violations"].as_array().unwrap();
    let of =
        |d: u64, check: &str| viol.iter().filter(|v| v["vehicles"][0] == d && v["check"] == check).collect::<Vec<_>>();
    let c3 = of(2, "acceleration");
    assert_eq!(c3.len(), 4, "{c3:#?}");
    assert_eq!(c3.iter().filter(|v| v["unbounded"] == true).count(), 3);
    assert_eq!(of(3, "acceleration").len(), 2);
    // No message without a unit where its figure has one.
    for (_, m) in &msgs {
        assert!(!m.contains("(worst"), "{m}");
    }
}

/// A show of 10,000 drones, twice what Skybrush loads (skybrush.js's
/// `MAX_DRONE_COUNT`, 5,000), verified end to end: `showc verify` warns
/// that Skybrush would refuse it, still checks every drone and pair, and
/// passes. The trajectories are short (one smooth 0.5 m climb over 2 s
/// each) so that the run is quick (about 4 s of processor time); the work
/// is bounded by an address-space limit on the process, two worker threads
/// (the run needs under 100 MB; a quadratic pair list or a per-drone copy
/// of the archive would not fit), not by the clock.
#[test]
fn ten_thousand_drones_are_verified_with_skybrushs_limit_named() {
    use common::skybrush::trajectory;
    const N: usize = 10_000;
    let trajectories: Vec<Value> = (0..N)
        .map(|i| {
            // A 100 × 100 grid, 6 m apart: never within the 5 m limit.
            let (x, y) = ((i % 100) as f64 * 6.0, (i / 100) as f64 * 6.0);
            let (a, b) = ([x, y, 10.0], [x, y, 10.5]);
            // At rest at both ends: control points on the ends.
            trajectory(&[(0.0, a, vec![]), (2.0, b, vec![a, b])])
        })
        .collect();
    let validation = serde_json::json!({ "minDistance": 5, "maxAccelerationXY": 4, "maxAccelerationZ": 4,
        "maxVelocityXY": 8, "maxVelocityZ": 3, "maxAltitude": 150 });
    let f = common::skybrush::file_of(&common::skybrush::show_of(&trajectories, &validation));
    let dir = tempfile::tempdir().unwrap();
    let rp = dir.path().join("r.json");
    let out = dir.path().join("out");
    let args = ["--format", "json", "verify", f.path().to_str().unwrap(), "--report", rp.to_str().unwrap(), "-o"];
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_showc"));
    cmd.env("SHOWC_CACHE", "off");
    // Few threads, so that the address space is the show's, not the
    // allocator's arenas of many cores.
    cmd.env("RAYON_NUM_THREADS", "2");
    if cfg!(target_os = "linux") && std::path::Path::new("/bin/sh").exists() {
        // 4 GiB of address space in all (threads' stacks and allocator
        // arenas included): what the show itself needs is a few hundred MB.
        cmd = std::process::Command::new("/bin/sh");
        cmd.env("RAYON_NUM_THREADS", "2").env("SHOWC_CACHE", "off");
        cmd.args(["-c", "ulimit -v 4194304 && exec \"$0\" \"$@\"", env!("CARGO_BIN_EXE_showc")]);
    } else {
        eprintln!("no /bin/sh with ulimit here: the memory bound is not applied");
    }
    let o = cmd.args(args).arg(&out).current_dir(root()).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let diags: Vec<Value> = err.lines().filter_map(|l| serde_json::from_str::<Value>(l).ok()).collect();
    assert_eq!(o.status.code(), Some(0), "{err}");
    let warning = diags
        .iter()
        .find(|d| d["code"] == "showc::skyc::too_many_drones")
        .unwrap_or_else(|| panic!("no too_many_drones warning in {err}"));
    assert_eq!(warning["severity"], "warning", "{warning}");
    let msg = warning["message"].as_str().unwrap();
    assert!(msg.contains("10000 drones") && msg.contains("MAX_DRONE_COUNT"), "{msg}");
    assert!(diags.iter().all(|d| d["severity"] != "error"), "{err}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&rp).unwrap()).unwrap();
    assert_eq!(r["source"]["drones"], N);
    assert_eq!(r["verification"]["passed"], true);
    let closest = r["verification"]["min_separation_m"]["value"].as_f64().unwrap();
    assert!((closest - 6.0).abs() < 1e-6, "{closest}");
}

#[test]
fn cues_are_read_in_time_order_named_and_those_not_understood_left_out() {
    let show = r#"{"version": 1, "settings": {"cues": {"version": 1, "items": [{"time": 12.5, "name": "spiral"}, {"time": 3}, {"time": "soon", "name": "bad"}, {"name": "no time"}, {"time": 1e300, "name": "far"}]}}, "swarm": {"drones": [{"settings": {"trajectory": {"$ref": "t.json"}}}]}}"#;
    let s = read(&zip_of(&[("show.json", show), ("t.json", LINE)])).unwrap();
    let cues: Vec<(f64, &str)> = s.cues.iter().map(|c| (c.time, c.name.as_str())).collect();
    assert_eq!(cues, [(3.0, "cue 2"), (12.5, "spiral")]);
    // No cues: none.
    let s = read(&zip_of(&[("show.json", &drone_ref("t.json")), ("t.json", LINE)])).unwrap();
    assert!(s.cues.is_empty());
}

/// A zip of entries given as bytes.
fn zip_bytes(entries: &[(&str, &[u8])]) -> Vec<u8> {
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, bytes) in entries {
        z.start_file(*name, zip::write::SimpleFileOptions::default()).unwrap();
        z.write_all(bytes).unwrap();
    }
    z.finish().unwrap().into_inner()
}

/// A show.json of one drone (its trajectory in `t.json`) with `media`.
fn with_media(media: &str) -> String {
    format!(
        r#"{{"version": 1, "media": {media}, "swarm": {{"drones": [{{"settings": {{"name": "d", "trajectory": {{"$ref": "t.json"}}}}}}]}}}}"#
    )
}

fn fixture_mp3() -> Vec<u8> {
    std::fs::read(root().join("tests/fixtures/music/click120.mp3")).unwrap()
}

fn base64_of(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

#[test]
fn a_skyc_soundtrack_is_read_in_each_form_the_format_allows() {
    let mp3 = fixture_mp3();
    let length = showc::music::decode(&mp3, Some("mp3"), false).unwrap().duration_s();
    let b64 = base64_of(&mp3);
    // As the export writes it: an entry of the archive, named by a $ref.
    let media = r#"{"audio": {"data": {"$ref": "./media/audio.mp3"}, "filename": "song.mp3", "mediaType": "audio/mpeg", "startTime": 3.5}}"#;
    let s = read(&zip_bytes(&[
        ("show.json", with_media(media).as_bytes()),
        ("t.json", LINE.as_bytes()),
        ("media/audio.mp3", &mp3),
    ]))
    .unwrap();
    let a = s.audio.as_ref().unwrap();
    assert_eq!((a.name.as_str(), a.format, a.start), ("song.mp3", showc::music::AudioFormat::Mp3, 3.5));
    assert_eq!(*a.bytes, mp3);
    assert!((a.duration - length).abs() < 1e-9, "{} vs {length}", a.duration);
    assert!(s.audio_skipped.is_none() && showc::skyc::import::warnings("t.skyc", &s).is_empty());
    // Inline base64, with a data: URL's prefix or without, and with no name
    // or start (the format's name, the clock's 0).
    for data in [b64.clone(), format!("data:audio/mpeg;base64,{b64}")] {
        let s = read(&zip_of(&[
            ("show.json", &with_media(&format!(r#"{{"audio": {{"data": "{data}"}}}}"#))),
            ("t.json", LINE),
        ]))
        .unwrap();
        let a = s.audio.as_ref().unwrap();
        assert_eq!((a.name.as_str(), a.start), ("audio.mp3", 0.0));
        assert_eq!(*a.bytes, mp3);
    }
    // media itself by $ref, into another entry; the data by a $ref with a
    // pointer to a base64 string there.
    let s = read(&zip_of(&[
        ("show.json", &with_media(r#"{"$ref": "m.json#"}"#)),
        ("m.json", &format!(r##"{{"audio": {{"data": {{"$ref": "#/blob"}}, "startTime": -1.25}}, "blob": "{b64}"}}"##)),
        ("t.json", LINE),
    ]))
    .unwrap();
    let a = s.audio.as_ref().unwrap();
    assert_eq!(a.start, -1.25);
    assert_eq!(*a.bytes, mp3);
    // No media, or media without audio: silent, without a word.
    for media in ["null", "{}", r#"{"audio": null}"#] {
        let s = read(&zip_of(&[("show.json", &with_media(media)), ("t.json", LINE)])).unwrap();
        assert!(s.audio.is_none() && s.audio_skipped.is_none(), "{media}");
    }
}

/// A soundtrack is optional in the format (a show flies without one), so
/// one that cannot be played is a warning naming where and why, the file
/// is checked as it would be without it, and its preview is silent.
#[test]
fn a_broken_skyc_soundtrack_is_a_warning_and_a_silent_preview() {
    let b64 = base64_of(&fixture_mp3());
    let cases: Vec<(String, &str, &str)> = vec![
        (r#"{"audio": {"data": "not base64!"}}"#.into(), "/media/audio/data", "not the file in base64"),
        (r#"{"audio": {"filename": "a.mp3", "mediaType": "audio/mpeg"}}"#.into(), "/media/audio/data", "has no data"),
        (
            r#"{"audio": {"data": {"$ref": "./media/gone.mp3"}}}"#.into(),
            "/media/audio/data",
            "names media/gone.mp3, which the archive does not have",
        ),
        (
            r#"{"audio": {"data": {"$ref": "../up.mp3"}}}"#.into(),
            "/media/audio/data",
            "climbs out of the archive's root",
        ),
        (r#"{"audio": {"data": {"$ref": "./t.json"}}}"#.into(), "/media/audio/data", "do not decode"),
        (r#"{"audio": {"data": "aGVsbG8="}}"#.into(), "/media/audio/data", "do not decode"),
        (r#"{"audio": {"data": 42}}"#.into(), "/media/audio/data", "neither base64 nor a $ref"),
        (format!(r#"{{"audio": {{"data": "{b64}", "startTime": "soon"}}}}"#), "/media/audio/startTime", "not a number"),
        (format!(r#"{{"audio": {{"data": "{b64}", "startTime": 1e9}}}}"#), "/media/audio/startTime", "more than 24 h"),
        (format!(r#"{{"audio": {{"data": "{b64}", "mediaType": 3}}}}"#), "/media/audio/mediaType", "not a string"),
        (r#"{"audio": "song.mp3"}"#.into(), "/media/audio", "not an object"),
        (r#"{"$ref": "nowhere.json#"}"#.into(), "/media", "which the archive does not have"),
    ];
    for (media, at, reason) in &cases {
        let s = read(&zip_of(&[("show.json", &with_media(media)), ("t.json", LINE)]))
            .unwrap_or_else(|e| panic!("{media}: refused, not warned: {e}"));
        assert!(s.audio.is_none(), "{media}");
        let w = showc::skyc::import::warnings("t.skyc", &s);
        assert_eq!(w.len(), 1, "{media}: {w:?}");
        let msg = w[0].to_string();
        assert!(msg.contains(&format!("show.json at {at}:")) && msg.contains(reason), "{media}: {msg}");
        assert!(msg.ends_with("the preview is silent"), "{msg}");
        assert_eq!(miette::Diagnostic::code(&w[0]).unwrap().to_string(), "showc::skyc::audio");
        assert_eq!(miette::Diagnostic::severity(&w[0]), Some(miette::Severity::Warning));
        assert!(miette::Diagnostic::help(&w[0]).is_some_and(|h| !h.to_string().is_empty()));
    }
    // Where a $ref led: the entry the fault is in.
    let s = read(&zip_of(&[
        ("show.json", &with_media(r#"{"$ref": "m.json#"}"#)),
        ("m.json", r#"{"audio": {"data": 42}}"#),
        ("t.json", LINE),
    ]))
    .unwrap();
    let msg = showc::skyc::import::warnings("t.skyc", &s)[0].to_string();
    assert!(msg.contains("`t.skyc`: m.json at /audio/data: data is 42, neither base64 nor a $ref"), "{msg}");
    // On the command line: the warning with its code, the same verdict as
    // the file without media, and a preview without a track.
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, media: &str| {
        let f = dir.path().join(name);
        std::fs::write(&f, zip_of(&[("show.json", &with_media(media)), ("t.json", LINE)])).unwrap();
        let out = dir.path().join(format!("{name}.out"));
        let o = showc(&["verify", f.to_str().unwrap(), "-o", out.to_str().unwrap(), "--format", "json"], dir.path());
        let page = std::fs::read_to_string(out.join("preview.html")).unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned(), page)
    };
    let (plain_code, plain_err, plain_page) = run("plain.skyc", "null");
    assert!(!plain_err.contains("showc::skyc::audio") && !plain_page.contains("showc-audio"), "{plain_err}");
    let (code, err, page) = run("broken.skyc", r#"{"audio": {"data": "not base64!"}}"#);
    assert_eq!(code, plain_code, "{err}");
    let warning = err
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .find(|d| d["code"] == "showc::skyc::audio")
        .unwrap_or_else(|| panic!("no showc::skyc::audio warning: {err}"));
    assert_eq!(warning["severity"], "warning", "{warning}");
    assert!(!page.contains("showc-audio"), "a broken track in the preview");
}
