//! The simulation pass end to end: the report's `simulation` section (the
//! contract's keys), the disturbances from the show and the command line,
//! failures, thresholds and exit codes, and determinism.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{root, showc};
use serde_json::Value;

fn report(args: &[&str], file: &str) -> (Option<i32>, Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.json");
    let mut all = vec!["check", file, "--report", path.to_str().unwrap()];
    all.extend_from_slice(args);
    let out = showc(&all, &root());
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let text = std::fs::read_to_string(&path).unwrap_or_else(|_| panic!("no report: {stderr}"));
    (out.status.code(), serde_json::from_str(&text).unwrap(), stderr)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

const FIG5: &str = "shows/paper/fig5_sphere_square.show";

#[test]
fn the_report_has_the_contracts_simulation_section() {
    let (code, r, err) = report(&[], FIG5);
    assert_eq!(code, Some(0), "{err}");
    let s = &r["simulation"];
    assert_eq!(s["passed"], true);
    for run in ["nominal", "disturbed"] {
        let x = &s[run];
        for e in ["tracking_error_m", "synchrony_error_m"] {
            let mean = f(&x[e]["mean"]);
            let p99 = f(&x[e]["p99"]["value"]);
            let max = f(&x[e]["max"]["value"]);
            assert!(0.0 <= mean && mean <= p99 && p99 <= max, "{run} {e}: {mean} {p99} {max}");
            assert!(x[e]["max"]["vehicles"].as_array().unwrap().len() == 1);
        }
        let sep = &x["min_separation_m"];
        assert!(f(&sep["value"]) > f(&sep["limit"]), "{run}: {sep}");
        assert_eq!(sep["vehicles"].as_array().unwrap().len(), 2);
        assert!(x["avoidance_activations"].is_u64());
        assert!(x["disturbances"].is_object());
        assert_eq!(x["vehicles"].as_array().unwrap().len(), 15);
    }
    // The nominal run follows its plan closely (measured 0.057 m p99 when
    // written); no disturbance was set, so the disturbed run's are the
    // defaults, and it strays further.
    let nominal = &s["nominal"];
    assert!(f(&nominal["tracking_error_m"]["p99"]["value"]) < 0.1, "{nominal}");
    assert_eq!(nominal["disturbances"]["wind_mps"], 0.0);
    let d = &s["disturbed"];
    assert_eq!(d["disturbances"]["default"], true);
    assert!(f(&d["disturbances"]["wind_mps"]) > 0.0);
    assert!(f(&d["tracking_error_m"]["mean"]) > f(&nominal["tracking_error_m"]["mean"]));
    // The settings and thresholds it ran with are reported.
    assert!((f(&s["thresholds"]["tracking_p99_m"]) - 0.4).abs() < 1e-12);
    assert_eq!(f(&s["settings"]["control_rate_hz"]), 20.0);
}

#[test]
fn a_steady_wind_moves_the_fleet_together() {
    // Steady wind alone pushes every vehicle alike: the formation keeps its
    // shape (synchrony) far better than the vehicles keep their places.
    let (code, r, err) = report(&["--wind", "6m/s", "--wind-from", "90deg"], FIG5);
    assert_eq!(code, Some(0), "{err}");
    let d = &r["simulation"]["disturbed"];
    assert_eq!(d["disturbances"]["default"], false);
    assert_eq!(f(&d["disturbances"]["wind_mps"]), 6.0);
    assert!((f(&d["disturbances"]["wind_from_deg"]) - 90.0).abs() < 1e-9);
    assert_eq!(d["disturbances"]["turbulence"], "none");
    let track = f(&d["tracking_error_m"]["mean"]);
    let sync = f(&d["synchrony_error_m"]["mean"]);
    assert!(sync < 0.5 * track, "synchrony {sync} vs tracking {track}");
}

#[test]
fn turbulence_and_noise_from_the_command_line_are_used() {
    let (_, calm, _) = report(&["--wind", "3m/s"], FIG5);
    let (_, rough, _) = report(&["--wind", "3m/s", "--turbulence", "moderate", "--noise", "5cm"], FIG5);
    let d = &rough["simulation"]["disturbed"];
    assert_eq!(d["disturbances"]["turbulence"], "moderate");
    assert_eq!(f(&d["disturbances"]["position_noise_m"]), 0.05);
    let e = |r: &Value| f(&r["simulation"]["disturbed"]["synchrony_error_m"]["p99"]["value"]);
    assert!(e(&rough) > 1.5 * e(&calm), "{} vs {}", e(&rough), e(&calm));
}

#[test]
fn a_vehicle_that_stops_is_avoided_by_the_others() {
    // The sphere flies out and back: vehicle 4 stops half way out and
    // hovers; on the way back the others pass its place and must go round
    // it, taking all of the avoidance (it does not respond).
    let text = r#"import std::vehicles::paper_quadrotor
import std::shapes::sphere

show "Out and back" {
    fleet 8 × paper_quadrotor
    at 0 s { sphere(radius: 1.5 m) at (0 m, 0 m, 10 m) }
    at 8 s { sphere(radius: 1.5 m) at (12 m, 0 m, 10 m) }
    at 16 s { sphere(radius: 1.5 m) at (0 m, 0 m, 10 m) }
}
"#;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("out_and_back.show");
    std::fs::write(&file, text).unwrap();
    let (_, nominal, _) = report(&[], file.to_str().unwrap());
    let (_, r, err) = report(&["--fail", "4@14s:hover"], file.to_str().unwrap());
    let d = &r["simulation"]["disturbed"];
    assert_eq!(d["disturbances"]["failures"][0]["vehicle"], 4, "{err}");
    assert_eq!(d["disturbances"]["failures"][0]["mode"], "hover");
    assert_eq!(f(&d["vehicles"][4]["failed_at_s"]), 14.0);
    // Nobody touches it (or anyone).
    let sep = &d["min_separation_m"];
    assert!(f(&sep["value"]) >= f(&sep["limit"]), "{sep}");
    // The others had to avoid more than in the nominal run.
    let act = |r: &Value, run: &str| r["simulation"][run]["avoidance_activations"].as_u64().unwrap();
    assert!(
        act(&r, "disturbed") > act(&nominal, "nominal"),
        "{} vs {}",
        act(&r, "disturbed"),
        act(&nominal, "nominal")
    );
    // A vehicle that drops out leaves the others nothing to avoid.
    let (_, dropped, _) = report(&["--fail", "4@14s:drop"], file.to_str().unwrap());
    assert_eq!(dropped["simulation"]["disturbed"]["disturbances"]["failures"][0]["mode"], "drop");
}

#[test]
fn bodies_that_touch_in_a_storm_fail_the_show() {
    // Thirty vehicles packed in a small sphere in a 12 m/s wind with severe
    // turbulence, thresholds left to their defaults: the gusts push
    // vehicles into each other faster than avoidance can part them.
    let text = r#"import std::vehicles::paper_quadrotor
import std::shapes::sphere

show "Gusty" {
    fleet 30 × paper_quadrotor
    simulation {
        wind {
            speed 12 m/s
            turbulence severe
        }
    }
    at 0 s hold 20 s { sphere(radius: 2 m) at (0 m, 0 m, 10 m) }
}
"#;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("gusty.show");
    std::fs::write(&file, text).unwrap();
    let (code, r, err) = report(&["--format", "json"], file.to_str().unwrap());
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("\"code\":\"showc::sim::separation\""), "{err}");
    assert!(err.contains("\"code\":\"showc::sim::tracking\""), "{err}");
    // The threshold is the default one, and the message says so.
    assert!(err.contains("by default half of min_separation"), "{err}");
    let s = &r["simulation"];
    assert_eq!(s["passed"], false);
    assert_eq!(s["nominal"]["passed"], true);
    assert_eq!(s["disturbed"]["passed"], false);
    let sep = &s["disturbed"]["min_separation_m"];
    assert!(f(&sep["value"]) < f(&sep["limit"]), "{sep}");
}

#[test]
fn bad_disturbances_on_the_command_line_are_usage_errors() {
    for args in [
        vec!["--wind", "5kg"],
        vec!["--wind", "fast"],
        vec!["--wind", "100m/s"],
        vec!["--noise", "-1m"],
        vec!["--fail", "3"],
        vec!["--fail", "3@2s:explode"],
        vec!["--turbulence", "extreme"],
    ] {
        let mut all = vec!["check", FIG5];
        all.extend_from_slice(&args);
        let out = showc(&all, &root());
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
    let out = showc(&["check", FIG5, "--fail", "40@20s"], &root());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("showc::usage::fail") && err.contains("has 15"), "{err}");
}

#[test]
fn the_same_show_gives_the_same_simulation_on_any_number_of_threads() {
    let dir = tempfile::tempdir().unwrap();
    let mut texts = vec![];
    for threads in ["1", "2"] {
        let path = dir.path().join(format!("r{threads}.json"));
        let out = showc(
            &["--threads", threads, "check", FIG5, "--turbulence", "light", "--report", path.to_str().unwrap()],
            &root(),
        );
        assert!(out.status.code().is_some());
        texts.push(std::fs::read_to_string(&path).unwrap());
    }
    assert!(texts[0] == texts[1], "the reports differ between 1 and 2 threads");
}
