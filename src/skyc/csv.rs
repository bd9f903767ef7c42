//! Skybrush's CSV exchange format (`skybrush-csv.zip`): one CSV file per
//! drone inside one deflated zip, the layout of the CSV exporter of
//! Skybrush Studio for Blender, which other show tools import.
//!
//! Each drone's file is named after the drone (every character outside
//! `A-Z a-z 0-9 . + -` replaced by `_`, then `.csv`; names that would
//! meet after that replacement are made unique), and holds the header
//! [`HEADER`] and one line per sample at the show's `output { table_rate }`:
//! the time in whole milliseconds of flight time, the position in metres
//! rounded to three decimals and printed as Python prints a float (`1.5`,
//! `2.0`, `-0.0`), and the light as three integers 0–255. Lines are joined
//! by `\n`, with no newline after the last. The position is the spline's
//! at the millisecond written, so that a line is exact to its rounding.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::io::Write;

use rayon::prelude::*;

use crate::assign::Plan;
use crate::spline::Splines;

/// The file `--emit skybrush-csv` writes.
pub const FILE: &str = "skybrush-csv.zip";

/// The header line of every drone's CSV file, as Skybrush's exporter
/// writes it.
pub const HEADER: &str = "Time [msec],x [m],y [m],z [m],Red,Green,Blue";

/// Drones whose files are made at once (in parallel) before they are
/// compressed: the memory the archive needs is theirs, not the fleet's.
const CHUNK: usize = 64;

/// The name a drone's file would have in Skybrush's exporter: every
/// character outside `[A-Za-z0-9.+-]` replaced by `_`.
#[must_use]
pub fn safe_name(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || matches!(c, '.' | '+' | '-') { c } else { '_' }).collect()
}

/// The entry names of drones named `names`, in order: [`safe_name`] plus
/// `.csv`; a name met before (letter case ignored, so that no two files
/// meet on a file system that ignores it) gets `_2`, `_3`, … before its
/// `.csv`, the first number that is free. No entry overwrites another.
#[must_use]
pub fn entry_names(names: &[String]) -> Vec<String> {
    let mut taken = BTreeSet::new();
    names
        .iter()
        .map(|n| {
            let base = safe_name(n);
            let base = if base.is_empty() { "_".to_string() } else { base };
            let mut name = base.clone();
            let mut k = 2usize;
            while !taken.insert(name.to_ascii_lowercase()) {
                name = format!("{base}_{k}");
                k += 1;
            }
            format!("{name}.csv")
        })
        .collect()
}

/// `x` rounded to three decimals as Python's `round(x, 3)` does (the
/// exact value rounded, ties to even): the nearest f64 to the rounded
/// decimal.
#[must_use]
pub fn round3(x: f64) -> f64 {
    let m = x * 1000.0;
    let r = m.round();
    // Away from a tie, the product's rounding cannot change the integer.
    if ((m - m.trunc()).abs() - 0.5).abs() > 1e-6 || !m.is_finite() {
        return r / 1000.0;
    }
    // Near a tie: the exact decimal expansion decides.
    format!("{x:.3}").parse().unwrap_or(r / 1000.0)
}

/// The sample times of the file, in whole milliseconds of flight time:
/// the tables' times at `rate` Hz, rounded (a time met twice once).
#[must_use]
pub fn sample_ms(splines: &Splines, rate: f64) -> Vec<i64> {
    let mut ms: Vec<i64> = crate::tables::sample_times(splines, rate)
        .iter()
        .map(|&t| {
            #[allow(clippy::cast_possible_truncation)]
            let m = (t * 1000.0).round() as i64;
            m
        })
        .collect();
    ms.dedup();
    ms
}

/// Drone `i`'s CSV file.
fn drone_csv(plan: &Plan, splines: &Splines, i: usize, ms: &[i64]) -> String {
    let s = &splines.vehicles[i].spline;
    let track = plan.tracks.get(i);
    let mut out = String::with_capacity(HEADER.len() + ms.len() * 40);
    out.push_str(HEADER);
    for &m in ms {
        #[allow(clippy::cast_precision_loss)]
        let t = m as f64 / 1000.0;
        let p = s.position(t);
        let rgb = track.map_or([0, 0, 0], |tr| crate::tables::colour_at(tr, plan.frame_period, t));
        let _ = write!(
            out,
            "\n{m},{:?},{:?},{:?},{},{},{}",
            round3(p[0]),
            round3(p[1]),
            round3(p[2]),
            rgb[0],
            rgb[1],
            rgb[2]
        );
    }
    out
}

/// Writes `skybrush-csv.zip` into `w`: the drones' files in vehicle order
/// (drone `i` named `drone_0000` and up, as in the `.skyc` file), each
/// deflated, with the zip epoch as its time, so that the same show gives
/// the same bytes. Streamed: the archive is never held whole.
///
/// # Errors
/// A write fails.
pub fn write_zip(w: &mut dyn Write, plan: &Plan, splines: &Splines, rate: f64) -> std::io::Result<()> {
    let ms = sample_ms(splines, rate);
    let n = splines.vehicles.len();
    let names = entry_names(&(0..n).map(super::drone_name).collect::<Vec<_>>());
    let mut zip = zip::ZipWriter::new_stream(w);
    let opts = super::entry_options();
    let ids: Vec<usize> = (0..n).collect();
    for chunk in ids.chunks(CHUNK) {
        let made: Vec<String> = chunk.par_iter().map(|&i| drone_csv(plan, splines, i, &ms)).collect();
        for (&i, text) in chunk.iter().zip(made) {
            zip.start_file(names[i].as_str(), opts).map_err(std::io::Error::other)?;
            zip.write_all(text.as_bytes())?;
        }
    }
    zip.finish().map_err(std::io::Error::other)?;
    Ok(())
}

#[cfg(test)]
#[cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used))]
mod tests {
    use super::{entry_names, round3, safe_name};

    #[test]
    fn rounding_is_pythons() {
        // Each pair as Python 3 prints `repr(round(x, 3))`.
        let cases = [
            (0.0625, "0.062"),
            (2.0005, "2.001"),
            (1.0005, "1.0"),
            (-0.0004, "-0.0"),
            (0.0015, "0.002"),
            (2.675, "2.675"),
            (1234.5675, "1234.568"),
            (-1.2345, "-1.234"),
            (1.5, "1.5"),
            (2.0, "2.0"),
            (0.0, "0.0"),
        ];
        for (x, want) in cases {
            assert_eq!(format!("{:?}", round3(x)), want, "{x}");
        }
    }

    #[test]
    fn names_are_made_safe_and_unique() {
        assert_eq!(safe_name("drone_0001"), "drone_0001");
        assert_eq!(safe_name("Drone 1/ä+x.y-z"), "Drone_1__+x.y-z");
        let names: Vec<String> =
            ["a b", "a_b", "a/b", "A_B", "a_b_2", "", "drone_0000"].iter().map(|s| (*s).to_string()).collect();
        let got = entry_names(&names);
        assert_eq!(got, ["a_b.csv", "a_b_2.csv", "a_b_3.csv", "A_B_4.csv", "a_b_2_2.csv", "_.csv", "drone_0000.csv"]);
        let lower: std::collections::BTreeSet<String> = got.iter().map(|n| n.to_ascii_lowercase()).collect();
        assert_eq!(lower.len(), got.len());
    }
}
