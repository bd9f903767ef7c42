//! `preview.html` (`showc::preview`): the data block decodes back to the
//! final splines within its quantisation, the page names nothing outside
//! itself, the player and the data keep to their budgets (the player
//! ≤ 1 MB, the data ≤ 2 × `show.skyc`), the same show gives the same
//! bytes, a failing show gets a preview that says so, `showc verify`
//! writes one, and the player's script parses (with node, when present).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use base64::Engine as _;
use common::{root, showc};
use showc::driver::{Compiled, Passes};

const FIG5: &str = "shows/paper/fig5_sphere_square.show";

/// A show compiled and run through every stage.
fn build(rel: &str) -> (Compiled, Passes) {
    let mut c = showc::driver::compile_file(&root().join(rel));
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Simulate);
    (c, passes)
}

/// The text of the `<script>` element with id `id`.
fn block<'a>(html: &'a str, id: &str) -> &'a str {
    let open = format!("id=\"{id}\">");
    let i = html.find(&open).unwrap_or_else(|| panic!("no block {id}")) + open.len();
    let j = html[i..].find("</script>").unwrap() + i;
    &html[i..j]
}

fn meta(html: &str) -> serde_json::Value {
    serde_json::from_str(block(html, "showc-meta")).unwrap()
}

fn data(html: &str) -> Vec<showc::preview::Decoded> {
    let bytes = base64::engine::general_purpose::STANDARD.decode(block(html, "showc-data").trim()).unwrap();
    showc::preview::decode(&bytes).unwrap()
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn the_data_decodes_to_the_splines_within_the_quantisation() {
    let (c, passes) = build(FIG5);
    assert!(!c.diags.has_errors(), "{:?}", c.diags.codes());
    let ir = c.ir.as_ref().unwrap();
    let scene = showc::preview::of_build(ir, &passes).unwrap();
    assert!(scene.verified && scene.status.is_empty() && scene.findings.is_empty());
    let html = showc::preview::html(&scene);
    let decoded = data(&html);
    let splines = &passes.splines.as_ref().unwrap().vehicles;
    assert_eq!(decoded.len(), splines.len());
    let m = meta(&html);
    assert_eq!(m["verified"], true);
    assert_eq!(m["vehicles"][0], "drone_0000");
    // A control point within half a millimetre per axis, a time within
    // 50 µs: the curve within √3·0.5 mm plus what 50 µs moves it.
    let vmax = passes.verified.as_ref().unwrap().verification.figures.get(showc::verify::Check::Speed).unwrap().value;
    let tol = 3f64.sqrt() * 0.5e-3 + vmax * 0.5 * showc::preview::TIME_UNIT + 1e-9;
    let end = splines[0].spline.period * splines[0].spline.segments() as f64;
    let mut worst = 0.0f64;
    for (d, s) in decoded.iter().zip(splines) {
        for k in 0..=400 {
            let t = end * f64::from(k) / 400.0 + 0.0123;
            let t = t.min(end);
            worst = worst.max(dist(showc::preview::position(&d.pieces, t), s.spline.position(t)));
        }
    }
    eprintln!("worst decoded position error on {FIG5}: {:.4} mm (bound {:.4} mm)", worst * 1e3, tol * 1e3);
    assert!(worst <= tol, "decoded positions off by {worst} m (tolerance {tol} m)");
    // The lights: the same program as the .skyc's, key for key.
    let plan = passes.plan.as_ref().unwrap();
    for (i, d) in decoded.iter().enumerate() {
        let track = &plan.tracks[i];
        let times: Vec<f64> = (0..track.colours.len()).map(|k| plan.time(k)).collect();
        let keys = showc::skyc::lights::decode(&showc::skyc::lights::encode(&times, &track.colours)).unwrap().keys;
        assert_eq!(d.lights, keys, "vehicle {i}'s lights");
    }
    // The keyframes in show and flight time.
    let k0 = &m["keyframes"][0];
    let start = plan.show_start();
    assert!((k0["t"].as_f64().unwrap() - (start + k0["show_t"].as_f64().unwrap())).abs() < 1e-9);
    assert!((m["showStart"].as_f64().unwrap() - start).abs() < 1e-9);
}

#[test]
fn the_encoding_round_trips_holds_gaps_and_jumps() {
    use showc::spline::bezier::Piece;
    let a = [1.0, 2.0, 3.0];
    let b = [4.0, -5.0, 6.5];
    let v = showc::preview::Vehicle {
        name: "x".into(),
        pieces: vec![
            Piece::line(a, a, 0.0, 1.0),
            Piece::line(a, a, 1.0, 2.0),
            Piece::line(a, b, 2.5, 3.5),
            Piece::line([0.0; 3], [0.0; 3], 3.5, 4.0),
        ],
        lights: vec![(0.0, [255, 0, 0], false), (2.0, [0, 0, 255], true)],
    };
    let d = showc::preview::decode(&showc::preview::encode(std::slice::from_ref(&v))).unwrap();
    assert_eq!(d.len(), 1);
    for t in [0.0, 0.5, 1.7, 2.2, 2.5, 3.0, 3.5, 3.9, 4.0] {
        let (x, y) = (showc::preview::position(&d[0].pieces, t), showc::preview::position(&v.pieces, t));
        // The jump at 3.5 s: either side of it, at its instant.
        if (t - 3.5_f64).abs() > 1e-9 {
            assert!(dist(x, y) < 1e-3, "at {t}: {x:?} vs {y:?}");
        }
    }
    assert_eq!(d[0].lights, v.lights);
    // Two still pieces are one.
    assert!(d[0].pieces.len() <= 5, "{:?}", d[0].pieces);
}

#[test]
fn the_page_is_self_contained_deterministic_and_within_its_budgets() {
    let (c, passes) = build(FIG5);
    let ir = c.ir.as_ref().unwrap();
    let scene = showc::preview::of_build(ir, &passes).unwrap();
    let html = showc::preview::html(&scene);
    assert_eq!(html, showc::preview::html(&showc::preview::of_build(ir, &passes).unwrap()));
    assert!(html.starts_with("<!DOCTYPE html>"));
    // Nothing outside the file: no scheme, no scheme-relative URL, no
    // src= or href= (the base64 data may hold "//": left out).
    let data_block = block(&html, "showc-data");
    let page = html.replace(data_block, "");
    for bad in ["http:", "https:", "ftp:", "//", "src=", "href=", "url(", "@import", "fetch(", "XMLHttpRequest"] {
        assert!(!page.contains(bad), "the page holds {bad:?}");
    }
    // The player ≤ 1 MB.
    let player = showc::preview::player_size();
    assert!(player <= 1_000_000, "the player is {player} bytes");
    // The data ≤ 2 × show.skyc.
    let skyc: usize = showc::skyc::export(ir, passes.plan.as_ref().unwrap(), passes.splines.as_ref().unwrap())
        .unwrap()
        .iter()
        .map(|(_, b)| b.len())
        .sum();
    let data = data_block.len() + block(&html, "showc-meta").len();
    eprintln!(
        "{FIG5}: preview.html {} bytes: player {player}, data {data} (binary {} base64 + JSON {}); show.skyc {skyc}",
        html.len(),
        data_block.len(),
        block(&html, "showc-meta").len()
    );
    assert!(data <= 2 * skyc, "the data is {data} bytes, show.skyc {skyc}");
}

#[test]
fn a_show_whose_splines_fail_plays_its_planned_tracks_not_verified() {
    let (c, mut passes) = build("tests/ui/spline/accel.show");
    assert!(c.diags.codes().iter().any(|x| x == "showc::spline::infeasible"), "{:?}", c.diags.codes());
    // The spline stage's own result (its trajectories, beyond a limit) is
    // not verified.
    let scene = showc::preview::of_build(c.ir.as_ref().unwrap(), &passes).unwrap();
    assert!(!scene.verified);
    assert!(scene.status.starts_with("not verified"), "{}", scene.status);
    // Without trajectories at all, the planned tracks.
    passes.splines = None;
    let scene = showc::preview::of_build(c.ir.as_ref().unwrap(), &passes).unwrap();
    assert!(!scene.verified);
    assert!(scene.status.contains("planned tracks"), "{}", scene.status);
    let html = showc::preview::html(&scene);
    let m = meta(&html);
    assert_eq!(m["verified"], false);
    // The planned tracks: at every frame, the plan's position.
    let plan = passes.plan.as_ref().unwrap();
    let decoded = data(&html);
    for (d, track) in decoded.iter().zip(&plan.tracks) {
        for (k, p) in track.positions.iter().enumerate() {
            assert!(dist(showc::preview::position(&d.pieces, plan.time(k)), *p) < 1.5e-3);
        }
    }
}

#[test]
fn a_show_that_fails_verification_lists_its_findings() {
    let dir = tempfile::tempdir().unwrap();
    let show = root().join("tests/ui/verify/outside_fence_passing.show");
    let out = showc(&["build", show.to_str().unwrap(), "-o", "out"], dir.path());
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    // Written though show.skyc is withheld: the preview flies nothing.
    assert!(!dir.path().join("out/show.skyc").exists());
    let html = std::fs::read_to_string(dir.path().join("out/preview.html")).unwrap();
    let m = meta(&html);
    assert_eq!(m["verified"], false);
    let f = m["findings"].as_array().unwrap();
    assert!(!f.is_empty());
    let plural = if f.len() == 1 { "" } else { "s" };
    assert_eq!(m["status"], format!("not verified: {} finding{plural}", f.len()));
    let fence = f.iter().find(|x| x["kind"] == "geofence").expect("a geofence finding");
    assert!(fence["message"].as_str().unwrap().contains("drone_"), "{fence}");
    assert!(fence["t"].as_f64().unwrap() > 0.0);
    // Its position is the vehicle's at its instant, outside the 10 m fence.
    let x = fence["position"][0].as_f64().unwrap();
    assert!(x > 9.0, "{fence}");
    assert_eq!(m["fences"][0].as_array().unwrap().len(), 4);
}

#[test]
fn verify_of_a_skyc_writes_its_preview_from_the_imported_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("show.skyc"), common::skybrush::skyc()).unwrap();
    let out = showc(&["verify", "show.skyc", "-o", "out"], dir.path());
    let code = out.status.code();
    assert!(code == Some(0) || code == Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let html = std::fs::read_to_string(dir.path().join("out/preview.html")).unwrap();
    let m = meta(&html);
    let show = showc::skyc::import::read("show.skyc", &common::skybrush::skyc()).unwrap();
    let names: Vec<&str> = show.drones.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(m["vehicles"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect::<Vec<_>>(), names);
    assert_eq!(m["verified"], code == Some(0));
    let decoded = data(&html);
    for (d, drone) in decoded.iter().zip(&show.drones) {
        let (t0, t1) = (drone.pieces[0].t0, drone.pieces.last().unwrap().t1);
        for k in 0..=50 {
            let t = t0 + (t1 - t0) * f64::from(k) / 50.0;
            let e = dist(showc::preview::position(&d.pieces, t), showc::preview::position(&drone.pieces, t));
            assert!(e < 2e-3, "{} at {t}: {e} m", drone.name);
        }
        // The file's lights, decoded.
        if let Some(code) = &drone.lights {
            assert_eq!(d.lights, showc::skyc::lights::decode(code).unwrap().keys);
        }
    }
    assert!(show.drones.iter().any(|d| d.lights.is_some()), "the fixture's lights were not read");
}

#[test]
fn the_players_script_parses() {
    let Ok(out) = std::process::Command::new("node").arg("--version").output() else {
        eprintln!("skipped: node is not on this machine, so the player's script is not syntax-checked");
        return;
    };
    if !out.status.success() {
        eprintln!("skipped: node does not run here");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("player.js");
    std::fs::write(&path, showc::preview::script()).unwrap();
    let check = std::process::Command::new("node").arg("--check").arg(&path).output().unwrap();
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
}

/// Crafted data that overflows a time, a coordinate or the light clock is
/// an error, never a panic (decode once added them unchecked).
#[test]
fn data_that_overflows_is_refused_not_a_panic() {
    fn varint(out: &mut Vec<u8>, mut v: u64) {
        loop {
            let b = u8::try_from(v & 0x7f).unwrap();
            v >>= 7;
            if v == 0 {
                out.push(b);
                return;
            }
            out.push(b | 0x80);
        }
    }
    let head = |out: &mut Vec<u8>| {
        out.extend_from_slice(b"SHPV");
        varint(out, showc::preview::VERSION);
        varint(out, 1);
    };
    // A start time at i64::MAX (zigzag u64::MAX - 1), then a still piece of
    // the longest duration.
    let mut time = vec![];
    head(&mut time);
    varint(&mut time, 1);
    varint(&mut time, u64::MAX - 1);
    for _ in 0..3 {
        varint(&mut time, 0);
    }
    varint(&mut time, (u64::MAX >> 1) << 1 | 1);
    varint(&mut time, 0);
    // A coordinate at i64::MAX, then a moving piece that adds to it.
    let mut point = vec![];
    head(&mut point);
    varint(&mut point, 1);
    varint(&mut point, 0);
    varint(&mut point, u64::MAX - 1);
    varint(&mut point, 0);
    varint(&mut point, 0);
    varint(&mut point, 2);
    for _ in 0..9 {
        varint(&mut point, 2);
    }
    varint(&mut point, 0);
    // Three light keys each at the largest step (2^63 − 1 frames).
    let mut light = vec![];
    head(&mut light);
    varint(&mut light, 0);
    for _ in 0..4 {
        varint(&mut light, 0);
    }
    varint(&mut light, 3);
    for _ in 0..3 {
        varint(&mut light, u64::MAX);
        light.extend_from_slice(&[1, 2, 3]);
    }
    for (what, bytes) in [("time", time), ("point", point), ("light", light)] {
        let got = showc::preview::decode(&bytes);
        assert!(got.as_ref().is_err_and(|e| e.contains("out of range")), "{what}: {got:?}");
    }
}

#[test]
fn each_audience_camera_has_its_viewpoints_field_of_view() {
    let text = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nshow \"Fov\" {\n    fleet 6 × paper_quadrotor\n    viewpoint near at (0 m, -40 m, 1.7 m) weight 0.5 fov 35°\n    viewpoint far at (40 m, 0 m, 1.7 m)\n    at 0 s hold 2 s { sphere(radius: 2 m) at (0 m, 0 m, 8 m) }\n}\n";
    let mut c = showc::driver::compile_bytes("fov.show", text.as_bytes(), None);
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Assign);
    assert!(!c.diags.has_errors(), "{:?}", c.diags.codes());
    let scene = showc::preview::of_build(c.ir.as_ref().unwrap(), &passes).unwrap();
    let m = meta(&showc::preview::html(&scene));
    let fov = |i: usize| m["viewpoints"][i]["fovDeg"].as_f64().unwrap();
    assert!((fov(0) - 35.0).abs() < 1e-9 && (fov(1) - 60.0).abs() < 1e-9, "{}", m["viewpoints"]);
}

#[test]
fn verify_of_a_skyc_marks_its_cues_as_keyframes() {
    // A show with named keyframes: its .skyc carries them as cues (flight
    // time), and `showc verify` of that file marks them on the timeline.
    let dir = tempfile::tempdir().unwrap();
    let text = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nshow \"Cues\" {\n    fleet 6 × paper_quadrotor\n    at 0 s \"open\" hold 2 s { sphere(radius: 2 m) at (0 m, 0 m, 8 m) }\n    at 6 s \"high\" hold 2 s { sphere(radius: 2 m) at (0 m, 0 m, 12 m) }\n    land\n}\n";
    std::fs::write(dir.path().join("cues.show"), text).unwrap();
    let out = showc(&["build", "-q", "cues.show", "-o", "b", "--emit", "skyc"], dir.path());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(dir.path().join("b/show.skyc")).unwrap();
    let show = showc::skyc::import::read("show.skyc", &bytes).unwrap();
    let names: Vec<&str> = show.cues.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["open", "high"]);
    assert!((show.cues[1].time - show.cues[0].time - 6.0).abs() < 1e-6 && show.cues[0].time > 0.0);
    let out = showc(&["verify", "b/show.skyc", "-o", "v"], dir.path());
    assert!(out.status.code() == Some(0) || out.status.code() == Some(1));
    let m = meta(&std::fs::read_to_string(dir.path().join("v/preview.html")).unwrap());
    for key in ["keyframes", "cues"] {
        let marks = m[key].as_array().unwrap();
        assert_eq!(marks.len(), 2, "{key}: {marks:?}");
        for (mark, cue) in marks.iter().zip(&show.cues) {
            assert_eq!(mark["name"], cue.name.as_str());
            assert!((mark["t"].as_f64().unwrap() - cue.time).abs() < 1e-9, "{mark}");
        }
    }
    // Skybrush's own example has no cues: none read, no error.
    if let Some(p) = common::skybrush::skybrush_example() {
        let show = showc::skyc::import::read("test-show.skyc", &std::fs::read(p).unwrap()).unwrap();
        assert!(show.cues.is_empty());
    }
}
