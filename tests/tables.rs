//! The trajectory tables: the CSV's layout and rate, the JSON's exact
//! segments against the compiled splines, lights, and determinism.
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
fn the_json_segments_are_the_compiled_splines_exactly() {
    let dir = build(&["--emit", "tables"]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/trajectories.json")).unwrap()).unwrap();
    assert_eq!(v["schema_version"], 1);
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
