//! Viewpoint optimisation, section III of the paper: the points X and the
//! volumetric goals G0 are projected on the plane through the object's
//! centre x̄ facing the viewpoint (normal n = (x̄ − v)/|x̄ − v|); the adjusted
//! k-means of eq. (1)-(3) moves the projected goals toward an even 2-D
//! coverage, held to G0 with weight c = ĉ·|X|/N; each goal then goes back to
//! its original depth n·(g0 − x̄), so the view from v is the optimised one.

use super::kmeans::{Clustering, Stop, Update, inertia, lloyd};
use crate::math::{AsVec3, Vec3};

/// The image plane of a viewpoint for a point set.
#[derive(Clone, Copy, Debug)]
pub struct ViewPlane {
    /// The object centre x̄.
    pub centre: Vec3,
    /// The normal n, from the viewpoint toward the object.
    pub normal: Vec3,
    /// Unit vectors spanning the plane: `u` horizontal (unless the view is
    /// vertical), `w` completing a right-handed frame with n.
    pub u: Vec3,
    /// See `u`.
    pub w: Vec3,
}

impl ViewPlane {
    /// The plane for viewpoint `v` and the points' centre; `None` when the
    /// viewpoint is at the centre (no direction to view from) or there are
    /// no points.
    #[must_use]
    pub fn new(points: &[[f64; 3]], v: [f64; 3]) -> Option<ViewPlane> {
        if points.is_empty() {
            return None;
        }
        let mut c = Vec3::zeros();
        for p in points {
            c += p.vec3();
        }
        #[allow(clippy::cast_precision_loss)]
        let centre = c * (1.0 / points.len() as f64);
        let d = centre - v.vec3();
        let len = d.norm();
        if len.is_nan() || len < 1e-9 {
            return None;
        }
        let normal = d * (1.0 / len);
        // Horizontal axis: n × z, unless n is (nearly) vertical.
        let mut u = normal.cross(&Vec3::z());
        if u.norm() < 1e-6 {
            u = normal.cross(&Vec3::y());
        }
        let u = u * (1.0 / u.norm());
        let w = u.cross(&normal);
        Some(ViewPlane { centre, normal, u, w })
    }

    /// A point in plane coordinates.
    #[must_use]
    pub fn project(&self, p: [f64; 3]) -> [f64; 2] {
        let r = p.vec3() - self.centre;
        [r.dot(&self.u), r.dot(&self.w)]
    }

    /// Depth along the normal, from the centre.
    #[must_use]
    pub fn depth(&self, p: [f64; 3]) -> f64 {
        (p.vec3() - self.centre).dot(&self.normal)
    }

    /// Back to 3-D at `depth`.
    #[must_use]
    pub fn lift(&self, q: [f64; 2], depth: f64) -> [f64; 3] {
        (self.centre + (self.u * q[0] + (self.w * q[1] + self.normal * depth))).into()
    }
}

/// The result of optimising goals for a viewpoint.
#[derive(Clone, Debug)]
pub struct ViewOptimised {
    /// The goals, 3-D.
    pub goals: Vec<[f64; 3]>,
    /// The 2-D clustering (projected goals, assignment, eq. (1) history).
    pub clustering: Clustering<2>,
}

/// Optimises `g0` (the volumetric goals of `points`) for a viewpoint's
/// image plane with weight `c_hat` (ĉ ≥ 0; ĉ = 0 is the optimal 2-D
/// coverage). The iteration starts at `init` if given (the previous frame's
/// result, moved with the shape: fewer iterations for the same fixed point
/// of eq. 1-3), else at G0 as in the paper.
#[must_use]
pub fn optimise(
    points: &[[f64; 3]],
    g0: &[[f64; 3]],
    init: Option<&[[f64; 3]]>,
    plane: &ViewPlane,
    c_hat: f64,
    stop: Stop,
) -> ViewOptimised {
    let x2: Vec<[f64; 2]> = points.iter().map(|p| plane.project(*p)).collect();
    let g2: Vec<[f64; 2]> = g0.iter().map(|g| plane.project(*g)).collect();
    let start = match init {
        Some(i) if i.len() == g0.len() => i.iter().map(|g| plane.project(*g)).collect(),
        _ => g2.clone(),
    };
    #[allow(clippy::cast_precision_loss)]
    let c = if g0.is_empty() { 0.0 } else { c_hat * points.len() as f64 / g0.len() as f64 };
    let clustering = lloyd(&x2, start, Update::Anchored { anchors: &g2, c }, stop);
    let goals = clustering.centres.iter().zip(g0).map(|(q, g)| plane.lift(*q, plane.depth(*g))).collect();
    ViewOptimised { goals, clustering }
}

/// Eq. (16) in the image plane: Σ over projected points of the squared
/// distance to the nearest projected goal.
#[must_use]
pub fn cost_2d(points: &[[f64; 3]], goals: &[[f64; 3]], plane: &ViewPlane) -> f64 {
    cost_2d_from(points, goals, plane, None)
}

/// [`cost_2d`], the search for each point's nearest goal starting at
/// `hint` (a goal per point, e.g. an earlier assignment): faster, the same
/// result.
#[must_use]
pub fn cost_2d_from(points: &[[f64; 3]], goals: &[[f64; 3]], plane: &ViewPlane, hint: Option<&[u32]>) -> f64 {
    let x2: Vec<[f64; 2]> = points.iter().map(|p| plane.project(*p)).collect();
    let g2: Vec<[f64; 2]> = goals.iter().map(|g| plane.project(*g)).collect();
    inertia(&x2, &g2, hint)
}

/// Eq. (16) in 3-D.
#[must_use]
pub fn cost_3d(points: &[[f64; 3]], goals: &[[f64; 3]]) -> f64 {
    inertia(points, goals, None)
}

/// [`cost_3d`] with a starting goal per point (see [`cost_2d_from`]).
#[must_use]
pub fn cost_3d_from(points: &[[f64; 3]], goals: &[[f64; 3]], hint: Option<&[u32]>) -> f64 {
    inertia(points, goals, hint)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::goals::kmeans::kmeans_pp;
    use crate::rng::Rng;

    fn ball(n: usize) -> Vec<[f64; 3]> {
        let mut r = Rng::new(5, 0);
        let mut out = vec![];
        while out.len() < n {
            let p = [r.next_f64() * 2.0 - 1.0, r.next_f64() * 2.0 - 1.0, r.next_f64() * 2.0 - 1.0];
            if p.vec3().dot(&p.vec3()) <= 1.0 {
                out.push((p.vec3() * 3.0 + Vec3::new(0.0, 0.0, 10.0)).into());
            }
        }
        out
    }

    #[test]
    fn projection_round_trips_and_keeps_depth() {
        let pts = ball(1000);
        let plane = ViewPlane::new(&pts, [40.0, 0.0, 10.0]).unwrap();
        assert!(plane.normal.dot(&-Vec3::x()) > 0.999);
        for p in pts.iter().take(50) {
            let back = plane.lift(plane.project(*p), plane.depth(*p));
            assert!((back.vec3() - p.vec3()).norm() < 1e-12);
        }
        assert!(ViewPlane::new(&pts, plane.centre.into()).is_none());
        // Looking straight down still gives a frame.
        let down = ViewPlane::new(&pts, (plane.centre + Vec3::new(0.0, 0.0, 50.0)).into()).unwrap();
        assert!((down.u.norm() - 1.0).abs() < 1e-12 && down.u.dot(&down.normal).abs() < 1e-12);
    }

    #[test]
    fn weights_trade_2d_against_3d_coverage() {
        let pts = ball(20_000);
        let stop = Stop { max_iterations: 300, tolerance: 0.0, min_drift: 0.0 };
        let init = kmeans_pp(&pts, 20, &mut Rng::new(1, 0));
        let g0 = lloyd(&pts, init, Update::Mean, stop).centres;
        let plane = ViewPlane::new(&pts, [40.0, 0.0, 10.0]).unwrap();
        let mut costs = vec![];
        for c_hat in [1e12, 0.5, 0.0] {
            let o = optimise(&pts, &g0, None, &plane, c_hat, stop);
            // Eq. (1) never increases.
            assert!(o.clustering.history.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-12)));
            // Depth kept.
            for (g, h) in o.goals.iter().zip(&g0) {
                assert!((plane.depth(*g) - plane.depth(*h)).abs() < 1e-9);
            }
            costs.push((cost_3d(&pts, &o.goals), cost_2d(&pts, &o.goals, &plane)));
        }
        // From ĉ = ∞ to 0: the 2-D cost falls, the 3-D cost rises.
        assert!(costs[0].1 > costs[1].1 && costs[1].1 > costs[2].1, "{costs:?}");
        assert!(costs[0].0 < costs[1].0 && costs[1].0 < costs[2].0, "{costs:?}");
    }
}
