//! `report.json` as types (`showc::report::Report`, and `showc verify`'s
//! `showc::skyc::check::VerifyReport`): the pinned reports in
//! `tests/reports/` (written by the compiler before the report was typed)
//! read into the types and write back byte for byte, so a key renamed,
//! added or dropped on one side only, or a field out of key order, fails
//! here; every object refuses a key it does not know; and a real build's
//! report round-trips.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use serde_json::Value;
use showc::report::Report;
use showc::skyc::check::VerifyReport;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The pinned build reports: fig5 with wind, turbulence and two failures
/// (a full simulation, warnings); a head-on swap (a repair, a violation
/// with its keyframes, a stage skipped); a shape too small (suggested
/// edits, stages not run); a geofence crossed (a violation's fence).
const BUILD_REPORTS: [&str; 4] =
    ["fig5_disturbed.json", "swap_head_on.json", "goals_too_small.json", "outside_fence_passing.json"];

/// `showc verify`'s report of the Skybrush test show with tight limits
/// (violations, the limits' sources, the simulation without settings).
const VERIFY_REPORT: &str = "verify_test_show.json";

fn pinned(name: &str) -> String {
    std::fs::read_to_string(root().join("tests/reports").join(name)).unwrap()
}

fn pretty<T: serde::Serialize>(v: &T) -> String {
    let mut s = serde_json::to_string_pretty(v).unwrap();
    s.push('\n');
    s
}

#[test]
fn pinned_reports_read_into_the_types_and_write_back_byte_for_byte() {
    for name in BUILD_REPORTS {
        let text = pinned(name);
        let r: Report = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(showc::report::to_json(&r), text, "{name} written back differs");
    }
    let text = pinned(VERIFY_REPORT);
    let r: VerifyReport = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{VERIFY_REPORT}: {e}"));
    assert_eq!(pretty(&r), text, "{VERIFY_REPORT} written back differs");
}

/// Every object in `v` with its path, outermost first.
fn objects(v: &Value, path: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            out.push(path.clone());
            for (k, x) in m {
                objects(x, format!("{path}/{k}"), out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                objects(x, format!("{path}/{i}"), out);
            }
        }
        _ => {}
    }
}

/// `v` with a key `renamed_key` added to the object at `path`.
fn with_extra_key(v: &Value, path: &str) -> Value {
    let mut v = v.clone();
    let target = if path.is_empty() { Some(&mut v) } else { v.pointer_mut(path) };
    if let Some(Value::Object(m)) = target {
        m.insert("renamed_key".into(), Value::Null);
    }
    v
}

/// A key the types do not know, in any object of a report, is refused:
/// what a key renamed in the compiler but not in a reader (or the other
/// way round) looks like. (`stages.skipped[].why`, the stage module's
/// tagged `Skip`, is the one object left out.)
#[test]
fn a_key_the_types_do_not_know_is_refused_at_every_level() {
    let check = |name: &str, read: &dyn Fn(Value) -> bool| {
        let v: Value = serde_json::from_str(&pinned(name)).unwrap();
        let mut paths = vec![];
        objects(&v, String::new(), &mut paths);
        assert!(paths.len() > 20, "{name}: only {} objects", paths.len());
        for p in paths.iter().filter(|p| !p.ends_with("/why")) {
            assert!(!read(with_extra_key(&v, p)), "{name}: an unknown key at {p:?} was accepted");
        }
    };
    for name in BUILD_REPORTS {
        check(name, &|v| serde_json::from_value::<Report>(v).is_ok());
    }
    check(VERIFY_REPORT, &|v| serde_json::from_value::<VerifyReport>(v).is_ok());
    // And a key dropped is missed.
    let mut v: Value = serde_json::from_str(&pinned("swap_head_on.json")).unwrap();
    v["verification"].as_object_mut().unwrap().remove("pairs_checked");
    assert!(serde_json::from_value::<Report>(v).is_err(), "a report without pairs_checked was accepted");
}

/// fig5 built through the simulation: its `Report` written as JSON and
/// read back is the same `Report`, and the text is `report_json`'s.
#[test]
fn fig5s_report_round_trips() {
    let mut c = showc::driver::compile_file(&root().join("shows/paper/fig5_sphere_square.show"));
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Simulate);
    assert!(!c.diags.has_errors(), "{:?}", c.diags.codes());
    let r = showc::report::report(&c, &passes);
    assert!(r.assignment.is_some() && r.trajectories.is_some() && r.verification.is_some() && r.simulation.is_some());
    let text = showc::report::to_json(&r);
    let back: Report = serde_json::from_str(&text).unwrap();
    assert_eq!(back, r);
    assert_eq!(showc::report::to_json(&back), text);
    assert_eq!(showc::report::report_json(&c, &passes), text);
    // The sections are where the contract puts them.
    let v: Value = serde_json::from_str(&text).unwrap();
    assert!(v["verification"]["min_separation_m"]["value"].is_f64());
    assert!(v["simulation"]["settings"]["gains"]["along_p"].is_f64());
    assert!(v["trajectories"]["max_speed_mps"]["limit"].is_f64());
    assert!(v["assignment"]["handovers"][0]["method"].is_string());
}

/// `showc verify`'s page says where each limit came from. Seen: the
/// page looked the sources up under the limits' report keys
/// (`min_distance_m`) in a map keyed by their names (`min_distance`), so
/// the column was always empty; typed, the two cannot drift apart.
#[test]
fn the_verify_page_says_where_each_limit_came_from() {
    let r: VerifyReport = serde_json::from_str(&pinned(VERIFY_REPORT)).unwrap();
    let h = showc::html::verify_html(&r);
    assert!(h.contains("<tr><td>min_distance_m</td><td>3.000</td><td>flag</td></tr>"), "{h}");
    assert!(h.contains("<tr><td>max_accel_mps2</td><td>4.000</td><td>vehicle</td></tr>"), "{h}");
    let limits = &h[h.find("id=\"limits\"").unwrap()..];
    let limits = &limits[..limits.find("</section>").unwrap()];
    assert_eq!(limits.matches("<tr>").count(), 8, "{limits}");
    assert!(!limits.contains("<td></td>"), "an empty source cell: {limits}");
}
