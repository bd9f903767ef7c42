//! The trajectory tables a show team flies from: `trajectories.csv`, one
//! row per vehicle and sample (position, velocity, acceleration and light
//! at a fixed rate), and `trajectories.json`, per vehicle the exact
//! piecewise polynomial (each B-spline span as its cubic Bézier segment)
//! and the same samples. Flight time throughout (t = 0 s when the first
//! vehicle leaves the ground); numbers printed with a fixed format, so the
//! same show gives the same bytes.

use std::fmt::Write as _;

use rayon::prelude::*;

use crate::assign::{Plan, Track};
use crate::spline::{Spline, Splines};

/// The version of `trajectories.json`'s layout.
pub const SCHEMA_VERSION: u32 = 1;

/// The CSV header, with units.
pub const CSV_HEADER: &str = "vehicle,t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,ax_mps2,ay_mps2,az_mps2,r,g,b";

/// A vehicle's light at flight time `t`: the plan's colour per frame, faded
/// linearly from one frame to the next (0–255 RGB).
#[must_use]
pub fn colour_at(track: &Track, period: f64, t: f64) -> [u8; 3] {
    let n = track.colours.len();
    if n == 0 {
        return [0, 0, 0];
    }
    let u = (t / period).clamp(0.0, (n - 1) as f64);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let k = (u.floor() as usize).min(n - 1);
    let (a, b) = (track.colours[k], track.colours[(k + 1).min(n - 1)]);
    #[allow(clippy::cast_precision_loss)]
    let f = u - k as f64;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    std::array::from_fn(|c| (f64::from(a[c]) + f * (f64::from(b[c]) - f64::from(a[c]))).round() as u8)
}

/// The flight's end: the longest spline's, s.
fn end_of(splines: &Splines) -> f64 {
    #[allow(clippy::cast_precision_loss)]
    splines.vehicles.iter().map(|v| v.spline.period * v.spline.segments() as f64).fold(0.0, f64::max)
}

/// The sample times at `rate` Hz from 0 to the end, the end included.
#[must_use]
pub fn sample_times(splines: &Splines, rate: f64) -> Vec<f64> {
    let end = end_of(splines);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (end * rate + 1e-9).floor() as usize;
    #[allow(clippy::cast_precision_loss)]
    let mut t: Vec<f64> = (0..=n).map(|k| k as f64 / rate).collect();
    if t.last().is_some_and(|&l| end - l > 1e-9) {
        t.push(end);
    }
    t
}

/// One sample: position, velocity, acceleration and light.
struct Sample {
    p: [f64; 3],
    v: [f64; 3],
    a: [f64; 3],
    rgb: [u8; 3],
}

fn sample(s: &Spline, track: Option<&Track>, period: f64, t: f64) -> Sample {
    Sample {
        p: s.position(t),
        v: s.velocity(t),
        a: s.acceleration(t),
        rgb: track.map_or([0, 0, 0], |tr| colour_at(tr, period, t)),
    }
}

/// Zero printed without a sign: `-0.000000` would differ from `0.000000`
/// for the same value.
fn fixed(x: f64) -> String {
    let s = format!("{x:.6}");
    if s.trim_start_matches('-').bytes().all(|b| b == b'0' || b == b'.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// `trajectories.csv`.
#[must_use]
pub fn csv(plan: &Plan, splines: &Splines, rate: f64) -> String {
    let mut out = Vec::new();
    let _ = write_csv(&mut out, plan, splines, rate);
    String::from_utf8(out).unwrap_or_default()
}

/// Vehicles formatted at once (in parallel) before their text is written:
/// the memory a table needs is this many vehicles' rows, whatever the
/// fleet's size.
const CHUNK: usize = 256;

/// [`csv`], streamed into `w`.
///
/// # Errors
/// A write fails.
pub fn write_csv(w: &mut dyn std::io::Write, plan: &Plan, splines: &Splines, rate: f64) -> std::io::Result<()> {
    let times = sample_times(splines, rate);
    w.write_all(CSV_HEADER.as_bytes())?;
    w.write_all(b"\n")?;
    let n = splines.vehicles.len();
    for from in (0..n).step_by(CHUNK) {
        let blocks: Vec<String> = (from..(from + CHUNK).min(n))
            .into_par_iter()
            .map(|i| {
                let v = &splines.vehicles[i];
                let mut out = String::with_capacity(times.len() * 120);
                for &t in &times {
                    let s = sample(&v.spline, plan.tracks.get(i), plan.frame_period, t);
                    let _ = write!(out, "{i},{}", fixed(t));
                    for x in s.p.iter().chain(&s.v).chain(&s.a) {
                        let _ = write!(out, ",{}", fixed(*x));
                    }
                    let _ = writeln!(out, ",{},{},{}", s.rgb[0], s.rgb[1], s.rgb[2]);
                }
                out
            })
            .collect();
        for b in blocks {
            w.write_all(b.as_bytes())?;
        }
    }
    Ok(())
}

/// A number exactly (the shortest decimal that reads back to the same f64).
fn exact(x: f64) -> String {
    if x == 0.0 { "0".into() } else { format!("{x:?}") }
}

fn point(p: [f64; 3]) -> String {
    format!("[{},{},{}]", exact(p[0]), exact(p[1]), exact(p[2]))
}

/// `trajectories.json`: per vehicle its Bézier segments (exact) and its
/// samples, with the sample times once for all.
#[must_use]
pub fn json(plan: &Plan, splines: &Splines, rate: f64) -> String {
    let mut out = Vec::new();
    let _ = write_json(&mut out, plan, splines, rate);
    String::from_utf8(out).unwrap_or_default()
}

/// One vehicle's object of `trajectories.json`.
fn vehicle_json(plan: &Plan, i: usize, v: &crate::spline::VehicleSpline, times: &[f64]) -> String {
    let s = &v.spline;
    let mut o = String::new();
    let _ = write!(o, "{{\"id\":{i},\"name\":\"drone_{i:04}\",\"segments\":[");
    for k in 0..s.segments() {
        let p = s.piece(k);
        if k > 0 {
            o.push(',');
        }
        let _ = write!(
            o,
            "{{\"t0_s\":{},\"t1_s\":{},\"bezier\":[{},{},{},{}]}}",
            exact(p.t0),
            exact(p.t1),
            point(p.ctrl[0]),
            point(p.ctrl[1]),
            point(p.ctrl[2]),
            point(p.ctrl[3])
        );
    }
    o.push_str("],\"samples\":{");
    let samples: Vec<Sample> = times.iter().map(|&t| sample(s, plan.tracks.get(i), plan.frame_period, t)).collect();
    let names = ["x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "ax_mps2", "ay_mps2", "az_mps2"];
    for (c, name) in names.iter().enumerate() {
        let _ = write!(o, "\"{name}\":[");
        for (n, x) in samples.iter().enumerate() {
            let val = match c / 3 {
                0 => x.p[c % 3],
                1 => x.v[c % 3],
                _ => x.a[c % 3],
            };
            if n > 0 {
                o.push(',');
            }
            o.push_str(&fixed(val));
        }
        o.push_str("],");
    }
    o.push_str("\"rgb\":[");
    for (n, x) in samples.iter().enumerate() {
        if n > 0 {
            o.push(',');
        }
        let _ = write!(o, "[{},{},{}]", x.rgb[0], x.rgb[1], x.rgb[2]);
    }
    o.push_str("]}}");
    o
}

/// [`json`], streamed into `w`.
///
/// # Errors
/// A write fails.
pub fn write_json(w: &mut dyn std::io::Write, plan: &Plan, splines: &Splines, rate: f64) -> std::io::Result<()> {
    let times = sample_times(splines, rate);
    let mut out = String::new();
    let _ = write!(
        out,
        "{{\"schema_version\":{SCHEMA_VERSION},\"time\":\"flight time, s (0 when the first vehicle leaves the ground)\",\"show_start_s\":{},\"duration_s\":{},\"rate_hz\":{},\"segments\":\"cubic Bezier, four control points per segment, m; position at u = (t - t0)/(t1 - t0) is the Bernstein sum\",\"t_s\":[",
        exact(plan.show_start()),
        exact(end_of(splines)),
        exact(rate)
    );
    for (n, t) in times.iter().enumerate() {
        if n > 0 {
            out.push(',');
        }
        out.push_str(&fixed(*t));
    }
    out.push_str("],\"vehicles\":[\n");
    w.write_all(out.as_bytes())?;
    let n = splines.vehicles.len();
    for from in (0..n).step_by(CHUNK) {
        let blocks: Vec<String> = (from..(from + CHUNK).min(n))
            .into_par_iter()
            .map(|i| vehicle_json(plan, i, &splines.vehicles[i], &times))
            .collect();
        for (k, b) in blocks.iter().enumerate() {
            if from + k > 0 {
                w.write_all(b",\n")?;
            }
            w.write_all(b.as_bytes())?;
        }
    }
    w.write_all(b"\n]}\n")
}
