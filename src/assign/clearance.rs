//! Clearance of straight-line moves: between two frames every vehicle flies
//! a straight line at constant speed, and the closest two vehicles come is
//! found exactly (the distance between two linear motions is smallest at a
//! closed-form instant). Pairs are found with a grid of cells, so a step
//! costs about O(N), not O(N²).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The closest approach of two vehicles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Closest {
    /// Centre-to-centre distance, m.
    pub distance: f64,
    /// The two vehicles, lower index first.
    pub vehicles: [usize; 2],
    /// When, as a fraction of the step (0 to 1).
    pub at: f64,
}

impl Closest {
    /// The smaller of two, ties to the lower vehicles (deterministic).
    #[must_use]
    pub fn min(a: Option<Closest>, b: Option<Closest>) -> Option<Closest> {
        match (a, b) {
            (Some(x), Some(y)) => Some(if (y.distance, y.vehicles) < (x.distance, x.vehicles) { y } else { x }),
            (x, None) => x,
            (None, y) => y,
        }
    }
}

/// The closest approach between `i` moving `p0 → p1` and `j` moving
/// `q0 → q1` over the same step.
#[must_use]
pub fn approach(p0: &[f64; 3], p1: &[f64; 3], q0: &[f64; 3], q1: &[f64; 3]) -> (f64, f64) {
    let w = [p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]];
    let dw = [p1[0] - q1[0] - w[0], p1[1] - q1[1] - w[1], p1[2] - q1[2] - w[2]];
    let dd = dw[0] * dw[0] + dw[1] * dw[1] + dw[2] * dw[2];
    let t = if dd > 0.0 { (-(w[0] * dw[0] + w[1] * dw[1] + w[2] * dw[2]) / dd).clamp(0.0, 1.0) } else { 0.0 };
    let d = [w[0] + t * dw[0], w[1] + t * dw[1], w[2] + t * dw[2]];
    ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(), t)
}

/// The closest approach over one step (`from[i] → to[i]` for every
/// vehicle i), exact when it is below `radius`; pairs farther apart than
/// `radius` throughout may be skipped (then `None` if every pair is).
#[must_use]
pub fn step(from: &[[f64; 3]], to: &[[f64; 3]], radius: f64) -> Option<Closest> {
    let n = from.len().min(to.len());
    if n < 2 {
        return None;
    }
    let pair = |i: usize, j: usize| {
        let (d, at) = approach(&from[i], &to[i], &from[j], &to[j]);
        Closest { distance: d, vehicles: [i, j], at }
    };
    if n <= 48 {
        let mut best = None;
        for i in 0..n {
            for j in i + 1..n {
                best = Closest::min(best, Some(pair(i, j)));
            }
        }
        return best;
    }
    // Cells of side radius + the longest move: two vehicles whose midpoints
    // are not in neighbouring cells are farther apart than `radius` all
    // along the step.
    let mid: Vec<[f64; 3]> = (0..n)
        .map(|i| [0.5 * (from[i][0] + to[i][0]), 0.5 * (from[i][1] + to[i][1]), 0.5 * (from[i][2] + to[i][2])])
        .collect();
    let longest = (0..n).map(|i| crate::math::dist2(from[i], to[i]).sqrt()).fold(0.0f64, f64::max);
    let cell = (radius + longest).max(1e-6);
    let key = |p: &[f64; 3]| -> [i64; 3] {
        #[allow(clippy::cast_possible_truncation)]
        p.map(|x| (x / cell).floor().clamp(-1e15, 1e15) as i64)
    };
    let mut cells: Vec<([i64; 3], usize)> = mid.iter().enumerate().map(|(i, p)| (key(p), i)).collect();
    cells.sort_unstable();
    let mut best = None;
    for &(k, i) in &cells {
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let nk = [k[0] + dx, k[1] + dy, k[2] + dz];
                    let start = cells.partition_point(|c| c.0 < nk);
                    for &(ck, j) in &cells[start..] {
                        if ck != nk {
                            break;
                        }
                        if j > i {
                            best = Closest::min(best, Some(pair(i, j)));
                        }
                    }
                }
            }
        }
    }
    best
}

/// The closest approach over consecutive frames `k → k + 1` for k in
/// `range`, the positions of frame k given by `frame(k)` (one per
/// vehicle), each step exact below `radius`: the step index with it.
#[must_use]
pub fn over(
    frame: impl Fn(usize) -> Vec<[f64; 3]> + Sync,
    range: std::ops::Range<usize>,
    radius: f64,
) -> Option<(usize, Closest)> {
    let found: Vec<(usize, Closest)> =
        range.into_par_iter().filter_map(|k| step(&frame(k), &frame(k + 1), radius).map(|c| (k, c))).collect();
    found.into_iter().fold(None, |acc: Option<(usize, Closest)>, (k, c)| match acc {
        Some((ak, a)) if (a.distance, ak, a.vehicles) <= (c.distance, k, c.vehicles) => Some((ak, a)),
        _ => Some((k, c)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn crossing_lines_meet_between_frames() {
        // Two vehicles swap places through the same point: 0 m apart half
        // way, though 10 m apart at both frames.
        let (d, t) = approach(&[0.0, 0.0, 0.0], &[10.0, 0.0, 0.0], &[10.0, 0.0, 0.0], &[0.0, 0.0, 0.0]);
        assert!(d.abs() < 1e-12 && (t - 0.5).abs() < 1e-12);
        // Parallel moves keep their distance.
        let (d, _) = approach(&[0.0, 0.0, 0.0], &[5.0, 0.0, 0.0], &[0.0, 2.0, 0.0], &[5.0, 2.0, 0.0]);
        assert!((d - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_grid_finds_what_every_pair_finds() {
        let mut r = Rng::new(5, 0);
        for n in [50, 200, 600] {
            let from: Vec<[f64; 3]> =
                (0..n).map(|_| [r.next_f64() * 40.0, r.next_f64() * 40.0, r.next_f64() * 20.0]).collect();
            let to: Vec<[f64; 3]> = from.iter().map(|p| p.map(|x| x + (r.next_f64() - 0.5) * 6.0)).collect();
            let mut brute: Option<Closest> = None;
            for i in 0..n {
                for j in i + 1..n {
                    let (d, at) = approach(&from[i], &to[i], &from[j], &to[j]);
                    brute = Closest::min(brute, Some(Closest { distance: d, vehicles: [i, j], at }));
                }
            }
            let brute = brute.unwrap();
            let got = step(&from, &to, 2.0);
            if brute.distance < 2.0 {
                assert_eq!(got, Some(brute), "n = {n}");
            } else {
                assert!(got.is_none_or(|g| g.distance >= brute.distance), "n = {n}");
            }
        }
    }
}
