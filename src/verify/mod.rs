//! The verification pass (in progress): proves the compiled trajectories
//! keep their limits for every t, not at samples. Today it holds the
//! foundation, [`bezier`]: trajectories as piecewise cubic Bézier curves,
//! the certified minimum distance between two of them, certified speed and
//! altitude extremes of a piece, and the sweep-and-prune that finds the
//! pairs worth checking; the pass that uses them over a whole fleet comes
//! with the verification issue.

pub mod bezier;

use crate::spline::Spline;
use bezier::{MinDistance, Piece, close_pairs, min_distance};
use rayon::prelude::*;

/// The closest two vehicles come, certified.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    /// The minimum distance, bracketed.
    pub distance: MinDistance,
    /// The two vehicles, lower index first.
    pub vehicles: [usize; 2],
}

/// The certified smallest centre-to-centre distance between any two of the
/// splines (all on the same knots) over the whole flight, looking at pairs
/// whose control-point boxes come within `radius` on a segment: exact to
/// `tol` when the minimum is below `radius`, `None` when no pair comes
/// that close.
#[must_use]
pub fn min_separation(splines: &[Spline], radius: f64, tol: f64) -> Option<Closest> {
    let segments = splines.iter().map(Spline::segments).min().unwrap_or(0);
    let found: Vec<Closest> = (0..segments)
        .into_par_iter()
        .filter_map(|seg| {
            let pieces: Vec<Piece> = splines.iter().map(|s| s.piece(seg)).collect();
            let mut best: Option<Closest> = None;
            for (i, j) in close_pairs(&pieces, radius) {
                let d = min_distance(&pieces[i], &pieces[j], tol);
                if best.is_none_or(|b| d.upper < b.distance.upper) {
                    best = Some(Closest { distance: d, vehicles: [i, j] });
                }
            }
            best
        })
        .collect();
    found.into_iter().fold(None, |acc: Option<Closest>, c| match acc {
        Some(a) if (a.distance.upper, a.vehicles) <= (c.distance.upper, c.vehicles) => Some(a),
        _ => Some(c),
    })
}
