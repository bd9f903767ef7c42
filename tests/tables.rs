//! The trajectory tables: the CSV's layout and rate, the JSON's exact
//! segments against the compiled splines (samples only on request),
//! Skybrush's per-drone CSV archive against the splines and lights, and
//! determinism.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{root, showc};
use showc::driver;
use showc::verify::bezier::Piece;

const FIG5: &str = "shows/paper/fig5_sphere_square.show";

fn build(args: &[&str]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut all = vec!["build", FIG5, "-o", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let o = showc(&all, &root());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    dir
}

#[test]
fn the_csv_has_a_row_per_vehicle_and_sample_with_units_in_its_header() {
    let dir = build(&["--emit", "tables"]);
    let text = std::fs::read_to_string(dir.path().join("out/trajectories.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), showc::tables::CSV_HEADER);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.iter().all(|r| r.len() == 14));
    // 15 vehicles, 39 s of flight at the default 10 Hz: 391 samples each.
    assert_eq!(rows.len(), 15 * 391);
    assert_eq!(rows[0][0], "0");
    assert_eq!(rows[390][1], "39.000000");
    assert_eq!(rows[391][0], "1");
    // During the show the sphere is lit (#ff8800), before takeoff dark.
    let at = |v: usize, k: usize| &rows[v * 391 + k];
    assert_eq!(&at(0, 0)[11..], &["0", "0", "0"]);
    assert_eq!(&at(3, 200)[11..], &["255", "136", "0"]);
}

#[test]
fn the_json_carries_the_segments_only_unless_samples_are_asked_for() {
    let dir = build(&["--emit", "tables"]);
    let text = std::fs::read_to_string(dir.path().join("out/trajectories.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["schema_version"], 2);
    assert!(v.get("t_s").is_none() && v.get("rate_hz").is_none(), "sample times written by default");
    for veh in v["vehicles"].as_array().unwrap() {
        assert!(veh.get("samples").is_none(), "samples written by default");
        assert!(!veh["segments"].as_array().unwrap().is_empty());
    }
    // With the flag, the same segments and the samples beside them.
    let with = build(&["--emit", "tables", "--table-samples"]);
    let w: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(with.path().join("out/trajectories.json")).unwrap()).unwrap();
    assert_eq!(w["t_s"].as_array().unwrap().len(), 391);
    for (a, b) in v["vehicles"].as_array().unwrap().iter().zip(w["vehicles"].as_array().unwrap()) {
        assert_eq!(a["segments"], b["segments"]);
        assert_eq!(b["samples"]["z_m"].as_array().unwrap().len(), 391);
    }
    assert!(text.len() * 2 < std::fs::metadata(with.path().join("out/trajectories.json")).unwrap().len() as usize);
}

#[test]
fn the_json_segments_are_the_compiled_splines_exactly() {
    let dir = build(&["--emit", "tables", "--table-samples"]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/trajectories.json")).unwrap()).unwrap();
    assert_eq!(v["schema_version"], 2);
    let mut c = driver::compile_file(&root().join(FIG5));
    let passes = driver::run_passes(&mut c, showc::stage::Stage::Verify);
    let splines = passes.splines.unwrap();
    let times = v["t_s"].as_array().unwrap();
    assert_eq!(times.len(), 391);
    for (i, veh) in v["vehicles"].as_array().unwrap().iter().enumerate() {
        assert_eq!(veh["name"], format!("drone_{i:04}"));
        let s = &splines.vehicles[i].spline;
        let segs = veh["segments"].as_array().unwrap();
        assert_eq!(segs.len(), s.segments());
        for (k, seg) in segs.iter().enumerate() {
            let ctrl: Vec<[f64; 3]> = seg["bezier"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| {
                    let a = p.as_array().unwrap();
                    [a[0].as_f64().unwrap(), a[1].as_f64().unwrap(), a[2].as_f64().unwrap()]
                })
                .collect();
            let piece = Piece {
                t0: seg["t0_s"].as_f64().unwrap(),
                t1: seg["t1_s"].as_f64().unwrap(),
                ctrl: [ctrl[0], ctrl[1], ctrl[2], ctrl[3]],
            };
            // Read back, the segment is the spline's span to the last bit.
            assert_eq!(piece, s.piece(k));
            for u in [0.0, 0.3, 0.7, 1.0] {
                let t = piece.t0 + u * (piece.t1 - piece.t0);
                let (a, b) = (piece.at(u), s.position(t));
                for d in 0..3 {
                    assert!((a[d] - b[d]).abs() < 1e-9, "vehicle {i} segment {k}: {a:?} vs {b:?}");
                }
            }
        }
        // The samples agree with the CSV's precision.
        let x = veh["samples"]["z_m"].as_array().unwrap();
        let t = times[200].as_f64().unwrap();
        assert!((x[200].as_f64().unwrap() - s.position(t)[2]).abs() < 1e-6);
    }
}

#[test]
fn the_table_rate_is_the_shows() {
    let text = std::fs::read_to_string(root().join(FIG5)).unwrap();
    let text = text.replace("    frames 2 Hz\n", "    frames 2 Hz\n    output { table_rate 4 Hz }\n");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("f.show");
    std::fs::write(&file, text).unwrap();
    let o = showc(&["build", file.to_str().unwrap(), "--emit", "tables", "-o", "out"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(dir.path().join("out/trajectories.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 15 * (39 * 4 + 1));
}

#[test]
fn the_tables_are_the_same_bytes_on_any_number_of_threads() {
    let mut manifests = vec![];
    for threads in ["1", "2", "3"] {
        let dir = tempfile::tempdir().unwrap();
        let show = root().join(FIG5);
        let o = showc(
            &["--threads", threads, "build", show.to_str().unwrap(), "--emit", "tables,report", "-o", "out"],
            dir.path(),
        );
        assert_eq!(o.status.code(), Some(0));
        manifests.push(std::fs::read_to_string(dir.path().join("out/manifest.json")).unwrap());
    }
    assert!(manifests.windows(2).all(|w| w[0] == w[1]), "{manifests:?}");
}

/// The entries of a zip: (name, text), in archive order, each checked to
/// be deflated.
fn entries(bytes: &[u8]) -> Vec<(String, String)> {
    use std::io::Read;
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    (0..z.len())
        .map(|k| {
            let mut f = z.by_index(k).unwrap();
            assert_eq!(f.compression(), zip::CompressionMethod::Deflated, "{}", f.name());
            let mut text = String::new();
            f.read_to_string(&mut text).unwrap();
            (f.name().to_string(), text)
        })
        .collect()
}

#[test]
fn the_skybrush_csv_is_one_file_per_drone_in_skybrushs_layout() {
    let dir = build(&["--emit", "skybrush-csv"]);
    let out = dir.path().join("out");
    // Only the archive (and the folder's own files).
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["manifest.json", "skybrush-csv.zip", "timings.json"]);
    let bytes = std::fs::read(out.join("skybrush-csv.zip")).unwrap();
    let files = entries(&bytes);
    assert_eq!(files.len(), 15);
    let mut c = driver::compile_file(&root().join(FIG5));
    let passes = driver::run_passes(&mut c, showc::stage::Stage::Verify);
    let (plan, splines) = (passes.plan.unwrap(), passes.splines.unwrap());
    let mut lit = 0;
    for (i, (name, text)) in files.iter().enumerate() {
        assert_eq!(name, &format!("drone_{i:04}.csv"));
        assert!(!text.ends_with('\n'), "no newline after the last line");
        let mut lines = text.split('\n');
        assert_eq!(lines.next().unwrap(), "Time [msec],x [m],y [m],z [m],Red,Green,Blue");
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        // 39 s of flight at the default 10 Hz: 391 samples, 100 ms apart.
        assert_eq!(rows.len(), 391);
        let s = &splines.vehicles[i].spline;
        for (k, r) in rows.iter().enumerate() {
            assert_eq!(r.len(), 7);
            let ms: i64 = r[0].parse().unwrap();
            assert_eq!(ms, 100 * k as i64);
            let t = ms as f64 / 1000.0;
            let p = s.position(t);
            for d in 0..3 {
                // Python's float text: a decimal point always, at most 3 decimals.
                let (_, frac) = r[1 + d].split_once('.').unwrap();
                assert!(!frac.is_empty() && frac.len() <= 3, "{}", r[1 + d]);
                let x: f64 = r[1 + d].parse().unwrap();
                assert!((x - p[d]).abs() <= 1e-3, "drone {i} at {ms} ms: {x} vs {}", p[d]);
            }
            let rgb: Vec<u8> = r[4..].iter().map(|c| c.parse().unwrap()).collect();
            let want = showc::tables::colour_at(&plan.tracks[i], plan.frame_period, t);
            assert_eq!(rgb, want, "drone {i} at {ms} ms");
            lit += usize::from(rgb != [0, 0, 0]);
        }
    }
    assert!(lit > 1000, "the lights are on during the show ({lit} lit samples)");
    // The same bytes again; and `tables` writes the same archive beside the tables.
    let again = build(&["--emit", "skybrush-csv"]);
    assert_eq!(bytes, std::fs::read(again.path().join("out/skybrush-csv.zip")).unwrap());
    let tables = build(&["--emit", "tables,skybrush-csv"]);
    assert_eq!(bytes, std::fs::read(tables.path().join("out/skybrush-csv.zip")).unwrap());
}

#[test]
fn the_skybrush_csv_follows_the_table_rate() {
    let text = std::fs::read_to_string(root().join(FIG5)).unwrap();
    let text = text.replace("    frames 2 Hz\n", "    frames 2 Hz\n    output { table_rate 3 Hz }\n");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("f.show"), text).unwrap();
    let o = showc(&["build", "f.show", "--emit", "skybrush-csv", "-o", "out"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let files = entries(&std::fs::read(dir.path().join("out/skybrush-csv.zip")).unwrap());
    let (_, first) = &files[0];
    let ms: Vec<i64> = first.split('\n').skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    // 39 s at 3 Hz: 118 samples, whole milliseconds (333, 667, 1000, …).
    assert_eq!(ms.len(), 39 * 3 + 1);
    assert_eq!(&ms[..4], &[0, 333, 667, 1000]);
    assert_eq!(*ms.last().unwrap(), 39_000);
}
