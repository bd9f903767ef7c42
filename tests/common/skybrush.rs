//! A Skybrush show made by hand, the project's own fixture for the import
//! and light-program tests: three drones in a row 5 m apart, each with its
//! own `takeoffTime`, straight segments only (so a velocity jump at every
//! join), a 1.44 m/s climb, and light programs written byte by byte from
//! the format's command table (set gray, set colour, fades, a loop, a wait
//! until). Files outside the repository (Skybrush's own example show) are
//! used as well where they are present; see [`external`].
#![allow(dead_code, clippy::unwrap_used)]

use std::io::Write as _;
use std::path::PathBuf;

use base64::Engine as _;

/// Where each drone stands (its `home`), its takeoff time, and how many
/// frames (1/50 s) its lights hold gray 26 before turning dark red.
pub const DRONES: [([f64; 3], f64, u32); 3] =
    [([17.5, 10.0, 0.0], 11.66, 0), ([12.5, 10.0, 0.0], 11.94, 6), ([7.5, 10.0, 0.0], 12.21, 11)];

/// Appends `v` as the format's varint (7 bits a byte, low bits first).
fn varint(out: &mut Vec<u8>, mut v: u32) {
    loop {
        let b = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(b);
            return;
        }
        out.push(b | 0x80);
    }
}

/// The light program of a drone that holds gray 26 for `gray` frames
/// first: dark red, a white flash, five pulses of a fade from red to
/// black, a wait until 30 s, a fade to white and the end.
pub fn lights(gray: u32) -> Vec<u8> {
    let mut p = Vec::new();
    if gray > 0 {
        p.push(5); // set gray
        p.push(26);
        varint(&mut p, gray);
    }
    p.extend([4, 128, 0, 0]); // set colour, dark red
    varint(&mut p, 0);
    p.push(2); // sleep 10 s
    varint(&mut p, 500);
    p.push(7); // set white for a second
    varint(&mut p, 50);
    p.extend([12, 5]); // loop 5 times
    p.extend([4, 255, 0, 0]);
    varint(&mut p, 25);
    p.push(10); // fade to black
    varint(&mut p, 25);
    p.push(13); // loop end
    p.push(3); // wait until 30 s
    varint(&mut p, 1500);
    p.extend([8, 0, 255, 0]); // fade to green over 2 s
    varint(&mut p, 100);
    p.push(9); // fade to gray 128
    p.push(128);
    varint(&mut p, 100);
    p.push(11); // fade to white
    varint(&mut p, 150);
    p.push(0);
    p
}

/// Its trajectory's points, relative to its takeoff time: a climb of 0.72 m
/// every 0.5 s to 10.36 m, a move of 4 m along +Y and back, a hold, and
/// the descent to its pad; all straight segments.
pub fn points(home: [f64; 3]) -> Vec<(f64, [f64; 3])> {
    let [x, y, _] = home;
    let mut pts = vec![(0.0, [x, y, 0.0])];
    let mut t = 0.0;
    let mut z = 0.0;
    for _ in 0..13 {
        t += 0.5;
        z += 0.72;
        pts.push((t, [x, y, z]));
    }
    for (dt, dy) in [(2.0, 2.0), (2.0, 4.0), (3.0, 4.0), (2.0, 2.0), (2.0, 0.0)] {
        t += dt;
        pts.push((t, [x, y + dy, z]));
    }
    for _ in 0..13 {
        t += 0.75;
        z = (z - 0.72).max(0.0);
        pts.push((t, [x, y, z]));
    }
    pts
}

/// The whole show as a `.skyc` archive.
pub fn skyc() -> Vec<u8> {
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default();
    let drones: Vec<serde_json::Value> = (1..=DRONES.len())
        .map(|d| {
            let home = DRONES[d - 1].0;
            serde_json::json!({
                "type": "generic",
                "settings": {
                    "trajectory": { "$ref": format!("./drones/drone_0{d}/trajectory.json#") },
                    "lights": { "$ref": format!("./drones/drone_0{d}/lights.json#") },
                    "mode": "show",
                    "home": home,
                }
            })
        })
        .collect();
    let show = serde_json::json!({
        "version": 1,
        "meta": { "title": "Three in a row" },
        "swarm": { "drones": drones },
    });
    z.start_file("show.json", opts).unwrap();
    z.write_all(show.to_string().as_bytes()).unwrap();
    for (d, (home, takeoff, gray)) in DRONES.iter().enumerate() {
        let pts = points(*home);
        let end = takeoff + pts[pts.len() - 1].0;
        let traj = serde_json::json!({
            "version": 1,
            "takeoffTime": takeoff,
            "landingTime": end,
            "points": pts.iter().map(|(t, p)| serde_json::json!([t, p, []])).collect::<Vec<_>>(),
        });
        z.start_file(format!("drones/drone_0{}/trajectory.json", d + 1), opts).unwrap();
        z.write_all(traj.to_string().as_bytes()).unwrap();
        let data = base64::engine::general_purpose::STANDARD.encode(lights(*gray));
        z.start_file(format!("drones/drone_0{}/lights.json", d + 1), opts).unwrap();
        z.write_all(serde_json::json!({ "version": 1, "data": data }).to_string().as_bytes()).unwrap();
    }
    z.finish().unwrap().into_inner()
}

/// The fixture written to a file of its own (kept while the handle lives).
pub fn skyc_file() -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".skyc").tempfile().unwrap();
    f.write_all(&skyc()).unwrap();
    f
}

/// A file outside the repository, beside its checkout (CI has it; a user's
/// clone does not): its path, or `None` with a line on stderr saying the
/// extra case is skipped.
pub fn external(rel: &str) -> Option<PathBuf> {
    let p = super::root().join("..").join(rel);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipped: {rel} is not beside the checkout; the project's own fixture covers this case");
        None
    }
}

/// Skybrush's own example show, where it is present.
pub fn skybrush_example() -> Option<PathBuf> {
    external("shared/fixtures/skybrush/test-show.skyc")
}

/// Any show as a `.skyc` archive: `show.json`, then the entries given
/// (name, JSON), in that order.
pub fn archive(show: &serde_json::Value, entries: &[(&str, serde_json::Value)]) -> Vec<u8> {
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default();
    z.start_file("show.json", opts).unwrap();
    z.write_all(show.to_string().as_bytes()).unwrap();
    for (name, v) in entries {
        z.start_file(*name, opts).unwrap();
        z.write_all(v.to_string().as_bytes()).unwrap();
    }
    z.finish().unwrap().into_inner()
}

/// A point of a trajectory: its time, its end and its segment's inner
/// control points.
pub type Point = (f64, [f64; 3], Vec<[f64; 3]>);

/// A trajectory entry from its points.
pub fn trajectory(points: &[Point]) -> serde_json::Value {
    serde_json::json!({
        "version": 1,
        "takeoffTime": 0.0,
        "points": points.iter().map(|(t, p, c)| serde_json::json!([t, p, c])).collect::<Vec<_>>(),
    })
}

/// A show of drones `drone_NN` with the trajectories given (each in its
/// own entry, `drones/<name>/trajectory.json`, by `$ref`) and the
/// validation settings given.
pub fn show_of(trajectories: &[serde_json::Value], validation: &serde_json::Value) -> Vec<u8> {
    let names: Vec<String> = (1..=trajectories.len()).map(|i| format!("drone_{i:02}")).collect();
    let drones: Vec<serde_json::Value> = names
        .iter()
        .map(|n| {
            serde_json::json!({ "type": "generic", "settings": {
                "name": n, "trajectory": { "$ref": format!("./drones/{n}/trajectory.json#") } } })
        })
        .collect();
    let show = serde_json::json!({
        "version": 1,
        "settings": { "validation": validation },
        "swarm": { "drones": drones },
    });
    let paths: Vec<String> = names.iter().map(|n| format!("drones/{n}/trajectory.json")).collect();
    let entries: Vec<(&str, serde_json::Value)> =
        paths.iter().zip(trajectories).map(|(p, t)| (p.as_str(), t.clone())).collect();
    archive(&show, &entries)
}

/// Bytes written to a `.skyc` file of their own (kept while the handle
/// lives).
pub fn file_of(bytes: &[u8]) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".skyc").tempfile().unwrap();
    f.write_all(bytes).unwrap();
    f
}
