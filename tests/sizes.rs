//! Outputs sized for people: what a default build writes, and how many
//! bytes per vehicle-second of flight. A default build writes `show.skyc`,
//! the report and the preview (no tables: they are on request), and its size per
//! vehicle-second is held under a bound, so that a change that puts the
//! sampled tables (or samples in any file) back into the defaults fails
//! here.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{root, showc};

/// A small shipped show: 15 vehicles, 39 s of flight.
const FIG5: &str = "shows/paper/fig5_sphere_square.show";

/// Bytes per vehicle-second a default build of [`FIG5`] may write (every
/// file in the manifest, and the manifest). Measured at 555 B/(vehicle·s):
/// 324,882 bytes (show.skyc 69,312, report.json 20,214, report.html
/// 235,031, manifest.json 325) for 15 vehicles × 39 s; the bound is that
/// plus a margin of 26 % for the report's growth. The tables back in the
/// default would add 1,692 (trajectories.csv 1,053, trajectories.json 538,
/// skybrush-csv.zip 101), the samples in trajectories.json 961 more: either
/// fails here. (A default item added later brings its own allowance here,
/// measured the same way.) The preview, `preview.html`, is 60,197 bytes of
/// fig5's build (the player 35,290, its data 24,913: under half of
/// show.skyc), 102 B/(vehicle·s): its allowance is 120.
const MAX_BYTES_PER_VEHICLE_SECOND: f64 = 700.0 + 120.0;

#[test]
fn a_default_build_writes_the_skyc_and_the_report_within_its_size() {
    let dir = tempfile::tempdir().unwrap();
    let show = root().join(FIG5);
    let o = showc(&["build", show.to_str().unwrap(), "-o", "out", "-q"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.path().join("out");
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["manifest.json", "preview.html", "report.html", "report.json", "show.skyc", "timings.json"]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let vehicles = report["show"]["vehicles"].as_f64().unwrap();
    let flight = report["assignment"]["flight_duration_s"].as_f64().unwrap();
    // timings.json is not deterministic and not in the manifest: not counted.
    let bytes: u64 =
        names.iter().filter(|n| *n != "timings.json").map(|n| std::fs::metadata(out.join(n)).unwrap().len()).sum();
    #[allow(clippy::cast_precision_loss)]
    let per = bytes as f64 / (vehicles * flight);
    eprintln!("a default build of {FIG5}: {bytes} bytes, {vehicles} vehicles × {flight} s: {per:.0} B/(vehicle·s)");
    assert!(
        per <= MAX_BYTES_PER_VEHICLE_SECOND,
        "a default build writes {per:.0} bytes per vehicle-second (at most {MAX_BYTES_PER_VEHICLE_SECOND}): {names:?}"
    );
}
