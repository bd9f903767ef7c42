//! Viewpoint optimisation for an audience area: eq. (1)-(3) of the paper
//! generalised from one eye to a crowd of seats. Each seat s, with weight
//! ω_s (Σ ω_s = 1), sees the points and goals through its own pinhole
//! ([`ViewPlane`] at the seat); the objective is the expected eq. (1) over
//! the seats,
//!
//! E(G) = Σ_s ω_s [ Σ_{x seen by s} |P_s x − P_s g_{a_s(x)}|² + c_s Σ_i |P_s g_i − P_s g0_i|² ],
//!
//! with c_s = ĉ·|X_s|/N as for one viewpoint (|X_s| the points seat s
//! sees) and a_s(x) the goal nearest x in seat s's image. Each goal moves
//! in the plane through its volumetric position g0_i facing the area (the
//! normal n̄ from the area's centre to the object's centre), as one
//! viewpoint's goals keep their depth. With the assignments fixed and each
//! seat's perspective scale k_s = d_s / n_s·(g_i − v_s) taken at the
//! current goal, P_s(g0_i + U t) = B_s t + r_s is affine in the goal's move
//! t ∈ ℝ² (U = [u w], the plane's axes; B_s = k_s M_s U, r_s =
//! k_s M_s (g0_i − v_s), M_s the seat's image axes), and the update is the
//! weighted least squares
//!
//! (Σ_s ω_s (m_si + c_s) B_sᵀB_s) t = Σ_s ω_s B_sᵀ (m_si x̄_si + c_s ã_si − (m_si + c_s) r_s),
//!
//! m_si the points of seat s on goal i, x̄_si their images' mean, ã_si the
//! image of g0_i: a 2×2 system per goal. For a single seat whose plane is
//! the goals' (the area's axis from that seat) k_s is exact, and the
//! update is eq. (3) in that seat's image, lifted back to the goal's depth:
//! the point viewpoint's. The iteration alternates the seats' assignments
//! and this update until the assignments stop changing, E falls by less
//! than the tolerance, the goals stop moving, or the cap; an update that
//! would raise E (the scales k_s taken at the old goals) is not kept.
//!
//! An area of many seats is optimised over a deterministic subset
//! ([`optimisation_seats`]: farthest-point sampling from the centre seat,
//! each chosen seat weighted by the share of the area's seats nearest it);
//! the figures look at every seat.

use std::borrow::Cow;

use rayon::prelude::*;

use super::kmeans::Stop;
use super::viewpoint::ViewPlane;
use crate::geom::kdtree::{KdTree, d2};
use crate::math::{AsVec3, Mat3, Vec3};

/// The most seats of an area the optimisation looks at. Each seat costs
/// a projection and a nearest-goal search of every point per iteration;
/// 9 seats found by farthest-point sampling from the centre spread over
/// the area, out to its far corners.
pub const OPTIMISATION_SEATS: usize = 9;

/// The seats a frame inside a move looks through: the first 3 of the
/// same farthest-point order (the seat by the centre and the two seats
/// farthest from it, the far corners of a rectangle). Such a frame is seen
/// for one frame period and starts from the frame before; a move has
/// many of them.
pub const MOVE_SEATS: usize = 3;

/// The most points a seat's figure looks at: above it, an even subset
/// (every k-th point) whose cost is scaled by the points over the subset.
/// Each figure projects the points and finds each one's nearest goal, for
/// every seat of the area, for the goals and for the volumetric goals.
pub const FIGURE_POINTS: usize = 10_000;

/// Points a chunk of the parallel assignment holds (the sums are in chunk
/// order, whatever the threads).
const CHUNK: usize = 2048;

/// A seat the optimisation looks through: its view and weight.
#[derive(Clone, Copy, Debug)]
pub struct Seat {
    /// The seat's view of the frame's points.
    pub plane: ViewPlane,
    /// Its weight ω_s (the seats' weights sum to 1).
    pub weight: f64,
    /// Its viewpoint's weight ĉ (c_s = ĉ·|X_s|/N).
    pub c_hat: f64,
}

/// Up to `max` seats of `seats` (eyes, m) for the optimisation and their
/// weights: the seat nearest the seats' mean first, then each time the seat
/// farthest (on the ground) from those chosen, ties to the lower index;
/// each chosen seat weighs the share of all the seats nearest it (ties to
/// the one chosen first). Deterministic, and every seat when there are at
/// most `max`, each weighing 1/n.
#[must_use]
pub fn optimisation_seats(seats: &[[f64; 3]], max: usize) -> Vec<([f64; 3], f64)> {
    let n = seats.len();
    if n == 0 || max == 0 {
        return vec![];
    }
    #[allow(clippy::cast_precision_loss)]
    let inv = 1.0 / n as f64;
    if n <= max {
        return seats.iter().map(|s| (*s, inv)).collect();
    }
    let flat = |s: &[f64; 3]| [s[0], s[1]];
    let mean = seats.iter().fold([0.0, 0.0], |m, s| [m[0] + s[0] * inv, m[1] + s[1] * inv]);
    let first = (0..n).fold(0, |b, j| if d2(&flat(&seats[j]), &mean) < d2(&flat(&seats[b]), &mean) { j } else { b });
    let mut chosen = vec![first];
    // Each seat's distance² to the nearest chosen seat, and which.
    let mut near: Vec<(f64, usize)> = seats.iter().map(|s| (d2(&flat(s), &flat(&seats[first])), 0)).collect();
    while chosen.len() < max {
        let far = (0..n).fold(0, |b, j| if near[j].0 > near[b].0 { j } else { b });
        if near[far].0 <= 0.0 {
            break;
        }
        let k = chosen.len();
        chosen.push(far);
        for (s, nr) in seats.iter().zip(&mut near) {
            let d = d2(&flat(s), &flat(&seats[far]));
            if d < nr.0 {
                *nr = (d, k);
            }
        }
    }
    let mut count = vec![0usize; chosen.len()];
    for &(_, k) in &near {
        count[k] += 1;
    }
    #[allow(clippy::cast_precision_loss)]
    chosen.iter().zip(&count).map(|(&j, &c)| (seats[j], c as f64 * inv)).collect()
}

/// The result of optimising goals for an area.
#[derive(Clone, Debug)]
pub struct AreaOptimised {
    /// The goals, 3-D.
    pub goals: Vec<[f64; 3]>,
    /// Iterations run (assignment and update).
    pub iterations: usize,
    /// The objective E after each iteration's assignment, the last that of
    /// the goals returned.
    pub history: Vec<f64>,
    /// Whether the assignments stopped changing.
    pub converged: bool,
}

/// One seat's part of an iteration: per goal, the points on it and their
/// images' sum; the seat's eq. (16) of the goals; each seen point's goal.
struct Look {
    count: Vec<f64>,
    sum: Vec<[f64; 2]>,
    inertia: f64,
    assign: Vec<u32>,
}

/// What a seat sees of the points: their images (fixed: the points do not
/// move), and the anchor weight c_s.
struct SeatView {
    seat: Seat,
    x2: Vec<[f64; 2]>,
    c: f64,
}

/// Each seat's assignment of its seen points to the goals' images.
fn look(view: &SeatView, goals: &[[f64; 3]], hint: &[u32]) -> Look {
    let k = goals.len();
    let images: Vec<Option<[f64; 2]>> = goals.iter().map(|g| view.seat.plane.image(*g)).collect();
    let index: Vec<u32> =
        (0..k).filter(|&i| images[i].is_some()).map(|i| u32::try_from(i).unwrap_or(u32::MAX)).collect();
    let front: Vec<[f64; 2]> = images.iter().filter_map(|q| *q).collect();
    let mut count = vec![0.0; k];
    let mut sum = vec![[0.0; 2]; k];
    if front.is_empty() || view.x2.is_empty() {
        return Look { count, sum, inertia: 0.0, assign: vec![u32::MAX; view.x2.len()] };
    }
    // Per goal, its place among the images.
    let mut place = vec![u32::MAX; k];
    for (p, &i) in index.iter().enumerate() {
        place[i as usize] = u32::try_from(p).unwrap_or(u32::MAX);
    }
    let tree = KdTree::new(&front);
    // A point nearer its hint than half the way from the hint to its
    // nearest other image has the hint as its nearest, strictly (Elkan's
    // lemma): no search, the same result. The margin keeps rounding from
    // making a tie of it.
    let reach: Vec<f64> =
        if front.len() > 1 { front.par_iter().map(|c| tree.nearest2(c).d2 * (0.25 - 1e-9)).collect() } else { vec![] };
    let mut assign = vec![u32::MAX; view.x2.len()];
    let parts: Vec<f64> = assign
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, a)| {
            let mut s = 0.0;
            for (j, aj) in a.iter_mut().enumerate() {
                let at = c * CHUNK + j;
                let q = &view.x2[at];
                let h = hint
                    .get(at)
                    .and_then(|&g| place.get(g as usize))
                    .filter(|&&p| p != u32::MAX)
                    .map(|&p| (p, d2(&front[p as usize], q)));
                let (p, d) = match h {
                    Some((p, d)) if reach.get(p as usize).is_some_and(|&r| d < r) => (p, d),
                    _ => tree.nearest_from(q, h),
                };
                *aj = index[p as usize];
                s += d;
            }
            s
        })
        .collect();
    for (q, &a) in view.x2.iter().zip(&assign) {
        let i = a as usize;
        count[i] += 1.0;
        sum[i][0] += q[0];
        sum[i][1] += q[1];
    }
    Look { count, sum, inertia: parts.iter().sum(), assign }
}

/// The anchor term of seat s: c_s Σ_i |P_s g_i − P_s g0_i|² over the goals
/// both in front of it.
fn anchor(view: &SeatView, goals: &[[f64; 3]], g0: &[[f64; 3]]) -> f64 {
    if view.c == 0.0 {
        return 0.0;
    }
    let p = &view.seat.plane;
    view.c * goals.iter().zip(g0).filter_map(|(g, h)| Some(d2(&p.image(*g)?, &p.image(*h)?))).sum::<f64>()
}

/// Optimises `g0` (the volumetric goals of `points`) for the seats (each
/// with its viewpoint's ĉ), each goal moving in its plane facing `axis`
/// (the area's centre's view, or [`common_axis`] for several viewpoints). The iteration starts at `init` if given (put back into
/// each goal's plane), else at G0. Stops as [`super::viewpoint::optimise`]
/// does, and once `progress` is cancelled.
#[must_use]
#[allow(clippy::too_many_lines, clippy::too_many_arguments)]
pub fn optimise_until(
    points: &[[f64; 3]],
    g0: &[[f64; 3]],
    init: Option<&[[f64; 3]]>,
    seats: &[Seat],
    axis: &ViewPlane,
    stop: Stop,
    progress: Option<&crate::progress::Progress>,
) -> AreaOptimised {
    let (u, w, n) = (axis.u, axis.w, axis.normal);
    let k = g0.len();
    // Into goal i's plane: g0_i + U Uᵀ (g − g0_i).
    let in_plane = |g: &[f64; 3], i: usize| -> [f64; 3] {
        let d = g.vec3() - g0[i].vec3();
        (g0[i].vec3() + d - n * d.dot(&n)).into()
    };
    let mut goals: Vec<[f64; 3]> = match init {
        Some(s) if s.len() == k => s.iter().enumerate().map(|(i, g)| in_plane(g, i)).collect(),
        _ => g0.to_vec(),
    };
    #[allow(clippy::cast_precision_loss)]
    let views: Vec<SeatView> = seats
        .iter()
        .map(|s| {
            let x2: Vec<[f64; 2]> =
                points.iter().filter(|p| s.plane.sees(**p)).filter_map(|p| s.plane.image(*p)).collect();
            let c = if k == 0 { 0.0 } else { s.c_hat * x2.len() as f64 / k as f64 };
            SeatView { seat: *s, x2, c }
        })
        .collect();
    let mut hints: Vec<Vec<u32>> = views.iter().map(|_| vec![]).collect();
    let mut history = vec![];
    let mut iterations = 0;
    let mut converged = false;
    let mut previous: Option<(Vec<[f64; 3]>, f64)> = None;
    let mut looks: Vec<Look>;
    // The goals barely moved: one more assignment gives their objective.
    let mut last = false;
    loop {
        looks = views.iter().zip(&hints).map(|(v, h)| look(v, &goals, h)).collect();
        let e: f64 = views.iter().zip(&looks).map(|(v, l)| v.seat.weight * (l.inertia + anchor(v, &goals, g0))).sum();
        if let Some((old, before)) = &previous {
            if e > *before {
                // The update's scales, taken at the old goals, overshot:
                // keep those.
                goals.clone_from(old);
                looks = views.iter().zip(&hints).map(|(v, h)| look(v, &goals, h)).collect();
                break;
            }
            let same = looks.iter().zip(&hints).all(|(l, h)| l.assign == *h);
            history.push(e);
            if same {
                converged = true;
                break;
            }
            if stop.tolerance > 0.0 && before - e < stop.tolerance * before {
                break;
            }
        } else {
            history.push(e);
        }
        if last {
            break;
        }
        if iterations >= stop.max_iterations || progress.is_some_and(crate::progress::Progress::is_cancelled) {
            break;
        }
        iterations += 1;
        // The update: a 2×2 weighted least squares per goal.
        let old = goals.clone();
        let mut drift: f64 = 0.0;
        for i in 0..k {
            let (mut h, mut b) = ([[0.0; 2]; 2], [0.0; 2]);
            for (v, l) in views.iter().zip(&looks) {
                let p = &v.seat.plane;
                let (Some(a0), true) = (p.image(g0[i]), p.image(goals[i]).is_some()) else { continue };
                let z = (goals[i].vec3() - p.eye).dot(&p.normal);
                let scale = p.distance / z;
                let r0 = g0[i].vec3() - p.eye;
                let r = [scale * r0.dot(&p.u), scale * r0.dot(&p.w)];
                // B = k M U: the image's axes against the plane's.
                let bm = [[scale * p.u.dot(&u), scale * p.u.dot(&w)], [scale * p.w.dot(&u), scale * p.w.dot(&w)]];
                let m = l.count[i];
                let mc = m + v.c;
                if mc == 0.0 {
                    continue;
                }
                let target = [l.sum[i][0] + v.c * a0[0] - mc * r[0], l.sum[i][1] + v.c * a0[1] - mc * r[1]];
                let om = v.seat.weight;
                // H += ω (m + c) BᵀB, b += ω Bᵀ·target.
                let col = |a: usize| [bm[0][a], bm[1][a]];
                let (c0, c1) = (col(0), col(1));
                let dot = |x: [f64; 2], y: [f64; 2]| x[0] * y[0] + x[1] * y[1];
                h[0][0] += om * mc * dot(c0, c0);
                h[0][1] += om * mc * dot(c0, c1);
                h[1][0] += om * mc * dot(c1, c0);
                h[1][1] += om * mc * dot(c1, c1);
                b[0] += om * dot(c0, target);
                b[1] += om * dot(c1, target);
            }
            let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
            let size = h[0][0].abs() + h[1][1].abs();
            if det.is_nan() || det.abs() <= 1e-12 * size * size {
                continue;
            }
            let t = [(h[1][1] * b[0] - h[0][1] * b[1]) / det, (h[0][0] * b[1] - h[1][0] * b[0]) / det];
            let g: [f64; 3] = (g0[i].vec3() + u * t[0] + w * t[1]).into();
            drift = drift.max((g.vec3() - goals[i].vec3()).norm());
            goals[i] = g;
        }
        hints = looks.iter().map(|l| l.assign.clone()).collect();
        previous = Some((old, history.last().copied().unwrap_or(f64::INFINITY)));
        last = stop.min_drift > 0.0 && drift < stop.min_drift;
    }
    // A goal no seat sees a point on keeps its place in G0.
    let mut held = vec![false; k];
    for l in &looks {
        for (hd, &c) in held.iter_mut().zip(&l.count) {
            *hd |= c > 0.0;
        }
    }
    for (i, hd) in held.iter().enumerate() {
        if !hd {
            goals[i] = g0[i];
        }
    }
    AreaOptimised { goals, iterations, history, converged }
}

/// The direction the goals move across when several viewpoints share
/// them: the seats' viewing directions n_s (each from the seat to the
/// points' centre) averaged with the seats' weights, as a plane through the
/// centre facing it. Where the directions cancel (audiences on opposite
/// sides: the mean shorter than a tenth), the axis they look along, sign
/// aside: the principal eigenvector of Σ ω_s n_s n_sᵀ, turned toward the
/// heavier side. `None` without seats.
#[must_use]
pub fn common_axis(points: &[[f64; 3]], seats: &[Seat], fov: f64) -> Option<ViewPlane> {
    let first = seats.first()?;
    let mut mean = Vec3::zeros();
    let mut m = Mat3::zeros();
    for s in seats {
        let n = s.plane.normal;
        mean += n * s.weight;
        m += n * n.transpose() * s.weight;
    }
    let total: f64 = seats.iter().map(|s| s.weight).sum();
    let n = if mean.norm() > 0.1 * total {
        mean.normalize()
    } else {
        let e = nalgebra::SymmetricEigen::new(m);
        let k = e.eigenvalues.imax();
        let v: Vec3 = e.eigenvectors.column(k).into_owned();
        if v.dot(&mean) < 0.0 { -v } else { v }
    };
    let centre = first.plane.centre;
    ViewPlane::new(points, (centre - n * first.plane.distance).into(), fov)
}

/// The expected eq. (1) of `goals` over the seats (the objective the
/// optimisation lowers), for tests and figures.
#[must_use]
pub fn objective(points: &[[f64; 3]], g0: &[[f64; 3]], goals: &[[f64; 3]], seats: &[Seat]) -> f64 {
    let k = g0.len();
    seats
        .iter()
        .map(|s| {
            let x2: Vec<[f64; 2]> =
                points.iter().filter(|p| s.plane.sees(**p)).filter_map(|p| s.plane.image(*p)).collect();
            #[allow(clippy::cast_precision_loss)]
            let c = if k == 0 { 0.0 } else { s.c_hat * x2.len() as f64 / k as f64 };
            let v = SeatView { seat: *s, x2, c };
            let l = look(&v, goals, &[]);
            s.weight * (l.inertia + anchor(&v, goals, g0))
        })
        .sum()
}

/// The seats' views of a frame's points with their weights, for a
/// viewpoint of field of view `fov` and weight `c_hat` (none for a seat at
/// the points' centre).
#[must_use]
pub fn seats_of(points: &[[f64; 3]], seats: &[([f64; 3], f64)], fov: f64, c_hat: f64) -> Vec<Seat> {
    seats
        .iter()
        .filter_map(|(s, wt)| ViewPlane::new(points, *s, fov).map(|plane| Seat { plane, weight: *wt, c_hat }))
        .collect()
}

/// Seat figures of an area: the 2-D cost (eq. 16 in the seat's image) of
/// its best, median and worst seat, and their mean.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeatCosts {
    /// Seats looked at.
    pub seats: usize,
    /// The lowest seat's cost, m².
    pub best: f64,
    /// The median seat's (the lower middle one of an even count), m².
    pub median: f64,
    /// The highest seat's, m².
    pub worst: f64,
    /// The mean over the seats, m².
    pub mean: f64,
}

impl SeatCosts {
    /// The figures of a list of seat costs (`None` for none).
    #[must_use]
    pub fn of(costs: &[f64]) -> Option<SeatCosts> {
        if costs.is_empty() {
            return None;
        }
        let mut c = costs.to_vec();
        c.sort_by(f64::total_cmp);
        #[allow(clippy::cast_precision_loss)]
        let mean = c.iter().sum::<f64>() / c.len() as f64;
        Some(SeatCosts { seats: c.len(), best: c[0], median: c[(c.len() - 1) / 2], worst: c[c.len() - 1], mean })
    }
}

/// Every seat's 2-D cost of `goals` (the seats' eyes, m), in seat order.
#[must_use]
pub fn seat_costs(points: &[[f64; 3]], goals: &[[f64; 3]], seats: &[[f64; 3]], fov: f64) -> Vec<f64> {
    seat_costs_from(points, goals, seats, fov, None)
}

/// [`seat_costs`], each point's nearest-goal search starting at `hint` (a
/// goal per point, such as the volumetric assignment): faster, the same
/// result. Over at most [`FIGURE_POINTS`] of the points (an even subset,
/// scaled to all of them), the seat's view still the whole set's.
#[must_use]
pub fn seat_costs_from(
    points: &[[f64; 3]],
    goals: &[[f64; 3]],
    seats: &[[f64; 3]],
    fov: f64,
    hint: Option<&[u32]>,
) -> Vec<f64> {
    let n = points.len();
    let stride = n.div_ceil(FIGURE_POINTS).max(1);
    // At most FIGURE_POINTS points: all of them, borrowed.
    let few: Cow<'_, [[f64; 3]]> =
        if stride == 1 { Cow::Borrowed(points) } else { Cow::Owned(points.iter().step_by(stride).copied().collect()) };
    let few_hint: Option<Cow<'_, [u32]>> = hint
        .map(|h| if stride == 1 { Cow::Borrowed(h) } else { Cow::Owned(h.iter().step_by(stride).copied().collect()) });
    #[allow(clippy::cast_precision_loss)]
    let scale = if few.is_empty() { 1.0 } else { n as f64 / few.len() as f64 };
    seats
        .par_iter()
        .map(|s| {
            // The seat's view is that of every point (its centre the
            // shape's), its cost the subset's.
            ViewPlane::new(points, *s, fov).map_or(0.0, |p| {
                let c = super::viewpoint::cost_2d_from(&few, goals, &p, few_hint.as_deref());
                if stride == 1 { c } else { c * scale }
            })
        })
        .collect()
}

/// The direction from `eye` to the points' centre (for tests).
#[cfg(test)]
fn axis_of(points: &[[f64; 3]], eye: [f64; 3]) -> Vec3 {
    ViewPlane::new(points, eye, 1.0).map_or(Vec3::x(), |p| p.normal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::goals::kmeans::{Update, kmeans_pp, lloyd};
    use crate::goals::viewpoint;
    use crate::rng::Rng;

    use crate::goals::viewpoint::tests::ball;

    const FOV: f64 = std::f64::consts::FRAC_PI_3;
    const STOP: Stop = Stop { max_iterations: 300, tolerance: 0.0, min_drift: 0.0 };

    #[test]
    fn one_seat_is_the_point_viewpoint_at_it() {
        let pts = ball(5000);
        let g0 = lloyd(&pts, kmeans_pp(&pts, 20, &mut Rng::new(1, 0)), Update::Mean, STOP).centres;
        let eye = [3.0, -40.0, 1.7];
        let plane = ViewPlane::new(&pts, eye, FOV).unwrap();
        for c_hat in [0.5, 0.0] {
            let point = viewpoint::optimise(&pts, &g0, None, &plane, c_hat, STOP);
            let seats = seats_of(&pts, &[(eye, 1.0)], FOV, c_hat);
            let area = optimise_until(&pts, &g0, None, &seats, &plane, STOP, None);
            let worst =
                point.goals.iter().zip(&area.goals).map(|(a, b)| (a.vec3() - b.vec3()).norm()).fold(0.0, f64::max);
            assert!(worst < 1e-9, "ĉ = {c_hat}: {worst} m apart");
            assert!(area.converged);
            assert_eq!(axis_of(&pts, eye), plane.normal);
        }
    }

    #[test]
    fn the_area_objective_decreases() {
        let pts = ball(8000);
        let g0 = lloyd(&pts, kmeans_pp(&pts, 30, &mut Rng::new(1, 0)), Update::Mean, STOP).centres;
        let area = crate::ir::Area {
            corners: vec![[-30.0, -60.0], [30.0, -60.0], [30.0, -40.0], [-30.0, -40.0]],
            eye_height: 1.7,
            spacing: 2.0,
        };
        let all = area.seats();
        assert_eq!(all.len(), 300);
        let chosen = optimisation_seats(&all, OPTIMISATION_SEATS);
        assert_eq!(chosen.len(), OPTIMISATION_SEATS);
        assert!((chosen.iter().map(|s| s.1).sum::<f64>() - 1.0).abs() < 1e-12);
        let axis = ViewPlane::new(&pts, area.centre(), FOV).unwrap();
        for c_hat in [0.5, 0.0] {
            let seats = seats_of(&pts, &chosen, FOV, c_hat);
            let o = optimise_until(&pts, &g0, None, &seats, &axis, STOP, None);
            assert!(o.history.windows(2).all(|w| w[1] <= w[0]), "{:?}", o.history);
            let (start, end) = (objective(&pts, &g0, &g0, &seats), objective(&pts, &g0, &o.goals, &seats));
            assert!(end < 0.95 * start, "ĉ = {c_hat}: {start} → {end}");
            // Depth along the area's axis kept.
            for (g, h) in o.goals.iter().zip(&g0) {
                assert!((g.vec3() - h.vec3()).dot(&axis.normal).abs() < 1e-9);
            }
            // The mean 2-D cost over all seats falls too.
            let mean = |g: &[[f64; 3]]| seat_costs(&pts, g, &all, FOV).iter().sum::<f64>() / all.len() as f64;
            assert!(mean(&o.goals) < mean(&g0), "ĉ = {c_hat}");
        }
    }

    #[test]
    fn the_subset_is_deterministic_and_spans_the_area() {
        let area = crate::ir::Area {
            corners: vec![[-30.0, -60.0], [30.0, -60.0], [30.0, -40.0], [-30.0, -40.0]],
            eye_height: 1.7,
            spacing: 2.0,
        };
        let all = area.seats();
        let a = optimisation_seats(&all, 9);
        assert_eq!(a, optimisation_seats(&all, 9));
        // A seat next to the centre first (four are as near the mean), then
        // the two far corners (the farthest seats from it).
        assert!(a[0].0[0].abs() == 1.0 && (a[0].0[1] + 50.0).abs() == 1.0, "{:?}", a[0]);
        for corner in [[-29.0, -59.0], [29.0, -59.0]] {
            assert!(a[1..3].iter().any(|s| s.0[0] == corner[0] && s.0[1] == corner[1]), "{corner:?} not in {a:?}");
        }
        // Few seats: all of them, equal weights.
        let few = optimisation_seats(&all[..5], 9);
        assert_eq!(few.len(), 5);
        assert!(few.iter().all(|s| s.1 == 0.2));
        let f = SeatCosts::of(&[3.0, 1.0, 2.0, 10.0]).unwrap();
        assert_eq!((f.best, f.median, f.worst, f.mean, f.seats), (1.0, 2.0, 10.0, 4.0, 4));
    }

    #[test]
    fn several_viewpoints_lower_their_shared_objective_below_either_alone() {
        let pts = ball(6000);
        let g0 = lloyd(&pts, kmeans_pp(&pts, 24, &mut Rng::new(3, 0)), Update::Mean, STOP).centres;
        let (front, side) = ([0.0, -40.0, 10.0], [40.0, 0.0, 10.0]);
        for c_hat in [0.5, 0.0] {
            let both: Vec<Seat> = [front, side].iter().flat_map(|e| seats_of(&pts, &[(*e, 0.5)], FOV, c_hat)).collect();
            let axis = common_axis(&pts, &both, FOV).unwrap();
            let o = optimise_until(&pts, &g0, None, &both, &axis, STOP, None);
            let shared = objective(&pts, &g0, &o.goals, &both);
            for eye in [front, side] {
                let plane = ViewPlane::new(&pts, eye, FOV).unwrap();
                let alone = viewpoint::optimise(&pts, &g0, None, &plane, c_hat, STOP).goals;
                let theirs = objective(&pts, &g0, &alone, &both);
                assert!(shared < theirs, "ĉ = {c_hat}, {eye:?}: {shared} shared against {theirs} for its goals");
            }
            assert!(shared < objective(&pts, &g0, &g0, &both));
        }
    }

    #[test]
    fn the_common_axis_is_the_mean_view_or_the_line_they_look_along() {
        let pts = ball(2000);
        let c = ViewPlane::new(&pts, [0.0, -40.0, 0.0], FOV).unwrap().centre;
        let at = |e: [f64; 3], w: f64| seats_of(&pts, &[(e, w)], FOV, 0.5);
        let axis = |seats: Vec<Seat>| common_axis(&pts, &seats, FOV).unwrap().normal;
        let toward = |e: [f64; 3]| (c - Vec3::from(e)).normalize();
        // One seat: its own view.
        let one = axis(at([0.0, -40.0, c[2]], 1.0));
        assert!((one - toward([0.0, -40.0, c[2]])).norm() < 1e-9);
        // A front and a side of equal shares: halfway between.
        let (f, s) = ([c[0], c[1] - 40.0, c[2]], [c[0] + 40.0, c[1], c[2]]);
        let mid = axis([at(f, 0.5), at(s, 0.5)].concat());
        assert!((mid - (toward(f) + toward(s)).normalize()).norm() < 1e-9, "{mid:?}");
        // Unequal shares lean toward the heavier.
        let lean = axis([at(f, 0.2), at(s, 0.8)].concat());
        assert!(lean.dot(&toward(s)) > mid.dot(&toward(s)));
        // Opposite sides: the line between them, toward the heavier side
        // (the mean alone would be nearly nothing).
        let b = [c[0], c[1] + 40.0, c[2]];
        let line = axis([at(f, 0.52), at(b, 0.48)].concat());
        assert!((line - toward(f)).norm() < 1e-9, "{line:?}");
        let line = axis([at(f, 0.48), at(b, 0.52)].concat());
        assert!((line - toward(b)).norm() < 1e-9, "{line:?}");
        assert!(common_axis(&pts, &[], FOV).is_none());
    }

    #[test]
    fn the_figures_look_at_a_subset_of_a_large_point_set() {
        let eyes = [[0.0, -40.0, 1.7], [25.0, -45.0, 1.7], [-25.0, -35.0, 1.7]];
        // Few points: every one of them, with or without a hint.
        let pts = ball(3000);
        let g0 = lloyd(&pts, kmeans_pp(&pts, 30, &mut Rng::new(1, 0)), Update::Mean, STOP).centres;
        let tree = KdTree::new(&g0);
        let hint: Vec<u32> = pts.iter().map(|p| tree.nearest_from(p, None).0).collect();
        assert_eq!(seat_costs_from(&pts, &g0, &eyes, FOV, Some(&hint)), seat_costs(&pts, &g0, &eyes, FOV));
        let full: Vec<f64> =
            eyes.iter().map(|e| viewpoint::cost_2d(&pts, &g0, &ViewPlane::new(&pts, *e, FOV).unwrap())).collect();
        assert_eq!(seat_costs(&pts, &g0, &eyes, FOV), full);
        // Many: an even subset, scaled, within 3 % of every point's cost.
        let pts = ball(4 * FIGURE_POINTS);
        let few = Stop { max_iterations: 10, ..STOP };
        let g0 = lloyd(&pts, kmeans_pp(&pts, 300, &mut Rng::new(1, 0)), Update::Mean, few).centres;
        for (e, est) in eyes.iter().zip(seat_costs(&pts, &g0, &eyes, FOV)) {
            let all = viewpoint::cost_2d(&pts, &g0, &ViewPlane::new(&pts, *e, FOV).unwrap());
            assert!((est - all).abs() < 0.03 * all, "{e:?}: {est} estimated, {all} over every point");
            assert_ne!(est, all, "a subset was looked at");
        }
    }
}
