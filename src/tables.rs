//! The trajectory tables a show team flies from: `trajectories.csv`, one
//! row per vehicle and sample (position, velocity, acceleration and light
//! at a fixed rate), and `trajectories.json`, per vehicle the exact
//! piecewise polynomial (each B-spline span as its cubic Bézier segment)
//! and, when asked for (`--table-samples`), the same samples. Flight time throughout (t = 0 s when the first
//! vehicle leaves the ground); numbers printed with a fixed format, so the
//! same show gives the same bytes.

use std::fmt::Write as _;

use rayon::prelude::*;

use crate::assign::{Plan, Track};
use crate::spline::{Spline, Splines};

/// The version of `trajectories.json`'s layout.
/// 2: the samples are present only when asked for.
pub const SCHEMA_VERSION: u32 = 2;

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

/// `x` with six decimals, appended to `out`. Zero is printed without a
/// sign (`-0.000000` would differ from `0.000000` for the same value).
/// Written digit by digit: the tables hold hundreds of millions of numbers
/// at record scale, and `format!` was most of their cost.
fn push_fixed(out: &mut String, x: f64) {
    // Micro-units, rounded; beyond 2^53 (or not finite) the general path.
    let m = (x.abs() * 1e6).round();
    if !m.is_finite() || m >= 9.007_199_254_740_992e15 {
        let _ = write!(out, "{x:.6}");
        return;
    }
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let m = m as u64;
    if x < 0.0 && m > 0 {
        out.push('-');
    }
    let (int, frac) = (m / 1_000_000, m % 1_000_000);
    let mut digits = [0u8; 27];
    let mut at = digits.len();
    let mut f = frac;
    for _ in 0..6 {
        at -= 1;
        #[allow(clippy::cast_possible_truncation)]
        let d = (f % 10) as u8;
        digits[at] = b'0' + d;
        f /= 10;
    }
    at -= 1;
    digits[at] = b'.';
    let mut i = int;
    loop {
        at -= 1;
        #[allow(clippy::cast_possible_truncation)]
        let d = (i % 10) as u8;
        digits[at] = b'0' + d;
        i /= 10;
        if i == 0 {
            break;
        }
    }
    // Only ASCII digits and a dot were written.
    out.push_str(std::str::from_utf8(&digits[at..]).unwrap_or_default());
}

/// Formats the vehicles `0..n` in chunks of [`CHUNK`] (each chunk in
/// parallel) while the chunk before is written: `write` gets each
/// vehicle's text, in order, on this thread.
fn pipelined(
    n: usize,
    format: &(dyn Fn(usize) -> String + Sync),
    write: &mut dyn FnMut(usize, &str) -> std::io::Result<()>,
) -> std::io::Result<()> {
    std::thread::scope(|scope| {
        // Two chunks in flight at most: the memory stays bounded.
        let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Vec<String>)>(1);
        scope.spawn(move || {
            for from in (0..n).step_by(CHUNK) {
                let blocks: Vec<String> = (from..(from + CHUNK).min(n)).into_par_iter().map(format).collect();
                if tx.send((from, blocks)).is_err() {
                    // The writer stopped (a write failed).
                    return;
                }
            }
        });
        for (from, blocks) in rx {
            for (k, b) in blocks.iter().enumerate() {
                write(from + k, b)?;
            }
        }
        Ok(())
    })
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
    let format = |i: usize| {
        let v = &splines.vehicles[i];
        let mut out = String::with_capacity(times.len() * 120);
        let id = i.to_string();
        for &t in &times {
            let s = sample(&v.spline, plan.tracks.get(i), plan.frame_period, t);
            out.push_str(&id);
            out.push(',');
            push_fixed(&mut out, t);
            for x in s.p.iter().chain(&s.v).chain(&s.a) {
                out.push(',');
                push_fixed(&mut out, *x);
            }
            let _ = writeln!(out, ",{},{},{}", s.rgb[0], s.rgb[1], s.rgb[2]);
        }
        out
    };
    pipelined(splines.vehicles.len(), &format, &mut |_, b| w.write_all(b.as_bytes()))
}

/// A number exactly (the shortest decimal that reads back to the same f64).
fn exact(x: f64) -> String {
    if x == 0.0 { "0".into() } else { format!("{x:?}") }
}

fn point(p: [f64; 3]) -> String {
    format!("[{},{},{}]", exact(p[0]), exact(p[1]), exact(p[2]))
}

/// `trajectories.json`: per vehicle its Bézier segments (exact) and, with
/// `samples`, its samples at `rate` Hz, with the sample times once for all.
#[must_use]
pub fn json(plan: &Plan, splines: &Splines, rate: f64, samples: bool) -> String {
    let mut out = Vec::new();
    let _ = write_json(&mut out, plan, splines, rate, samples);
    String::from_utf8(out).unwrap_or_default()
}

/// One vehicle's object of `trajectories.json`.
fn vehicle_json(plan: &Plan, i: usize, v: &crate::spline::VehicleSpline, times: Option<&[f64]>) -> String {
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
    let Some(times) = times else {
        o.push_str("]}");
        return o;
    };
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
            push_fixed(&mut o, val);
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
pub fn write_json(
    w: &mut dyn std::io::Write,
    plan: &Plan,
    splines: &Splines,
    rate: f64,
    samples: bool,
) -> std::io::Result<()> {
    let times = samples.then(|| sample_times(splines, rate));
    let mut out = String::new();
    let _ = write!(
        out,
        "{{\"schema_version\":{SCHEMA_VERSION},\"time\":\"flight time, s (0 when the first vehicle leaves the ground)\",\"show_start_s\":{},\"duration_s\":{},\"segments\":\"cubic Bezier, four control points per segment, m; position at u = (t - t0)/(t1 - t0) is the Bernstein sum\",",
        exact(plan.show_start()),
        exact(end_of(splines)),
    );
    if let Some(times) = &times {
        let _ = write!(out, "\"rate_hz\":{},\"t_s\":[", exact(rate));
        for (n, t) in times.iter().enumerate() {
            if n > 0 {
                out.push(',');
            }
            push_fixed(&mut out, *t);
        }
        out.push_str("],");
    }
    out.push_str("\"vehicles\":[\n");
    w.write_all(out.as_bytes())?;
    let format = |i: usize| vehicle_json(plan, i, &splines.vehicles[i], times.as_deref());
    pipelined(splines.vehicles.len(), &format, &mut |i, b| {
        if i > 0 {
            w.write_all(b",\n")?;
        }
        w.write_all(b.as_bytes())
    })?;
    w.write_all(b"\n]}\n")
}

#[cfg(test)]
#[cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used))]
mod tests {
    use super::push_fixed;

    fn fixed(x: f64) -> String {
        let mut s = String::new();
        push_fixed(&mut s, x);
        s
    }

    #[test]
    fn six_decimals_as_format_prints_them() {
        assert_eq!(fixed(0.0), "0.000000");
        assert_eq!(fixed(-0.0), "0.000000");
        assert_eq!(fixed(-1e-9), "0.000000");
        assert_eq!(fixed(-1.5), "-1.500000");
        assert_eq!(fixed(12.345_678_9), "12.345679");
        assert_eq!(fixed(1e300), format!("{:.6}", 1e300));
        assert_eq!(fixed(f64::NAN), "NaN");
        // A spread of magnitudes and signs: the same text as `format!`, or
        // (at a tie of the seventh decimal) the other of the two nearest.
        let mut x = 0.123_456_789_f64;
        let mut differ = 0;
        for k in 0..200_000 {
            x = (x * 7.31 + 0.37).fract();
            let v = (x - 0.5) * 10f64.powi(k % 9 - 2);
            let (ours, theirs) = (fixed(v), format!("{v:.6}"));
            let theirs = if theirs.trim_start_matches('-').bytes().all(|b| b == b'0' || b == b'.') {
                theirs.trim_start_matches('-').to_string()
            } else {
                theirs
            };
            if ours != theirs {
                differ += 1;
                let (a, b): (f64, f64) = (ours.parse().unwrap(), theirs.parse().unwrap());
                assert!((a - b).abs() <= 1.000_001e-6 * (1.0 + v.abs() * 1e-9), "{v}: {ours} vs {theirs}");
                assert!((a - v).abs() <= 0.500_001e-6 + v.abs() * 1e-15, "{v}: {ours}");
            }
        }
        assert!(differ < 100, "{differ} differ from format!");
    }
}
