//! Coverage of one shape for several viewpoint weights (the paper's
//! Table I): the first frame's goals optimised for each weight in turn.

use serde::Serialize;

use super::kmeans::{Stop, Update, kmeans_pp, lloyd};
use super::sample::{self, FileCache};
use super::viewpoint::{self, ViewPlane};
use crate::ir::{self, Scene};
use crate::rng::Rng;

/// Coverage of one shape for several viewpoint weights (the paper's Table I).
#[derive(Clone, Debug, Serialize)]
pub struct Study {
    /// Points sampled.
    pub points: usize,
    /// Goals.
    pub goals: usize,
    /// Per weight (`None` = ∞): the goals, the 3-D cost and the 2-D cost.
    pub rows: Vec<StudyRow>,
    /// The sample points (for figures).
    #[serde(skip)]
    pub sample: Vec<[f64; 3]>,
    /// The viewpoint's image plane.
    #[serde(skip)]
    pub plane: ViewPlane,
}

/// One weight of a [`Study`].
#[derive(Clone, Debug, Serialize)]
pub struct StudyRow {
    /// ĉ, `None` for ∞.
    pub weight: Option<f64>,
    /// Eq. (16) in 3-D.
    pub cost_3d: f64,
    /// Eq. (16) in the image plane.
    pub cost_2d: f64,
    /// The goals.
    #[serde(skip)]
    pub goals: Vec<[f64; 3]>,
}

/// The first frame of `show` with its first viewpoint, optimised for each
/// weight in turn, exactly as the paper's section III (no separation
/// safeguard): volumetric goals G0 by k-means to convergence, then eq. 1-3.
/// `None` when the show has no frame, no viewpoint, or cannot be sampled.
#[must_use]
pub fn study(show: &ir::Show, weights: &[Option<f64>]) -> Option<Study> {
    let f = show.timeline.frames.first()?;
    let v = show.viewpoints.first()?;
    let Scene::Actors(actors) = &f.scene else { return None };
    let n = f.vehicles;
    let pitch = show.fleet.vehicle.min_separation;
    let set = sample::sample(
        actors,
        show.sampling.points_per_vehicle * n,
        pitch,
        &mut FileCache::with_assets(show.assets.clone()),
    )
    .ok()?;
    let stop = Stop { max_iterations: 1000, tolerance: 0.0, min_drift: 0.0 };
    let mut rng = Rng::new(show.sampling.seed, 0x6b6d_6561_6e73);
    let g0 = lloyd(&set.points, kmeans_pp(&set.points, n, &mut rng), Update::Mean, stop).centres;
    let plane = ViewPlane::of(&set.points, v)?;
    let rows = weights
        .iter()
        .map(|w| {
            let goals = match w {
                None => g0.clone(),
                Some(c) => viewpoint::optimise(&set.points, &g0, None, &plane, *c, stop).goals,
            };
            StudyRow {
                weight: *w,
                cost_3d: viewpoint::cost_3d(&set.points, &goals),
                cost_2d: viewpoint::cost_2d(&set.points, &goals, &plane),
                goals,
            }
        })
        .collect();
    Some(Study { points: set.points.len(), goals: n, rows, sample: set.points, plane })
}
