//! Viewpoint optimisation, section III of the paper, seen through a
//! pinhole at the viewpoint: the points X and the volumetric goals G0 are
//! projected centrally from the viewpoint v onto the plane through the
//! object's centre x̄ facing it (normal n = (x̄ − v)/|x̄ − v|): x goes to
//! where the ray from v through x meets that plane, in metres of that
//! plane, so that the paper's c̃ and ĉ keep their meaning. The adjusted
//! k-means of eq. (1)-(3) moves the projected goals toward an even 2-D
//! coverage, held to G0 with weight c = ĉ·|X|/N; each goal then goes back
//! along the ray from v through its image point, to its original depth
//! n·(g0 − v). The view from v is then exactly the optimised one, for the
//! audience's real, perspective view (the paper's orthographic projection
//! is this one's limit for a viewpoint far away).
//!
//! The viewpoint's field of view is its view cone: a point whose ray makes
//! an angle over fov/2 with n, or that lies behind the eye, is not seen and
//! is left out of the 2-D problem; a goal behind the eye, or whose cluster
//! holds no seen point, keeps its volumetric position. Inside the cone the
//! fov changes nothing: a pinhole's focal length only scales the image,
//! and both terms of eq. (1) are squared 2-D distances, so the optimum is
//! the same.

use rayon::prelude::*;

use super::kmeans::{Clustering, Stop, Update, inertia, lloyd_hinted};
use crate::math::{AsVec3, Vec3};

/// A viewpoint's image plane for a point set, seen through a pinhole at
/// the viewpoint, and its view cone.
#[derive(Clone, Copy, Debug)]
pub struct ViewPlane {
    /// The viewpoint v, the pinhole.
    pub eye: Vec3,
    /// The object centre x̄, where the plane is.
    pub centre: Vec3,
    /// The normal n, from the viewpoint toward the object.
    pub normal: Vec3,
    /// Unit vectors spanning the plane: `u` horizontal (unless the view is
    /// vertical), `w` completing a right-handed frame with n.
    pub u: Vec3,
    /// See `u`.
    pub w: Vec3,
    /// The distance from the eye to the plane, |x̄ − v|, m.
    pub distance: f64,
    /// The field of view, rad: the full angle of the view cone around n.
    pub fov: f64,
    /// cos(fov / 2).
    cos_half: f64,
}

impl ViewPlane {
    /// The plane for a viewpoint at `v` with field of view `fov` (rad) and
    /// the points' centre; `None` when the viewpoint is at the centre (no
    /// direction to view from) or there are no points.
    #[must_use]
    pub fn new(points: &[[f64; 3]], v: [f64; 3], fov: f64) -> Option<ViewPlane> {
        if points.is_empty() {
            return None;
        }
        let mut c = Vec3::zeros();
        for p in points {
            c += p.vec3();
        }
        #[allow(clippy::cast_precision_loss)]
        let centre = c * (1.0 / points.len() as f64);
        let eye = v.vec3();
        let d = centre - eye;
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
        Some(ViewPlane { eye, centre, normal, u, w, distance: len, fov, cos_half: (fov / 2.0).cos() })
    }

    /// The plane of a show's viewpoint (its position and field of view).
    #[must_use]
    pub fn of(points: &[[f64; 3]], v: &crate::ir::Viewpoint) -> Option<ViewPlane> {
        ViewPlane::new(points, v.position, v.fov)
    }

    /// Where the ray from the eye through `p` meets the plane, in plane
    /// coordinates (m, from the centre); `None` for a point not in front
    /// of the eye.
    #[must_use]
    pub fn image(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        let r = p.vec3() - self.eye;
        let z = r.dot(&self.normal);
        (z > 1e-9 * self.distance).then(|| {
            let k = self.distance / z;
            [k * r.dot(&self.u), k * r.dot(&self.w)]
        })
    }

    /// Whether `p` is in the view cone: in front of the eye, its ray at
    /// most fov/2 from n.
    #[must_use]
    pub fn sees(&self, p: [f64; 3]) -> bool {
        let r = p.vec3() - self.eye;
        let z = r.dot(&self.normal);
        z > 0.0 && z >= self.cos_half * r.norm()
    }

    /// The angle between the ray from the eye to `p` and n, rad (over π/2
    /// behind the eye; 0 for the eye itself).
    #[must_use]
    pub fn angle(&self, p: [f64; 3]) -> f64 {
        let r = p.vec3() - self.eye;
        let len = r.norm();
        if len < 1e-12 {
            return 0.0;
        }
        (r.dot(&self.normal) / len).clamp(-1.0, 1.0).acos()
    }

    /// Depth along the normal, from the eye.
    #[must_use]
    pub fn depth(&self, p: [f64; 3]) -> f64 {
        (p.vec3() - self.eye).dot(&self.normal)
    }

    /// The point at `depth` on the ray from the eye through the image
    /// point `q`.
    #[must_use]
    pub fn lift(&self, q: [f64; 2], depth: f64) -> [f64; 3] {
        let ray = self.normal * self.distance + self.u * q[0] + self.w * q[1];
        (self.eye + ray * (depth / self.distance)).into()
    }
}

/// What a view sees of a point set: the images of the points in its cone,
/// and their indices. A frame's optimisation and its two costs in the
/// primary view (of the optimised and of the volumetric goals) see the same
/// points: [`SeenPoints::of`] once serves the three.
#[derive(Clone, Debug)]
pub struct SeenPoints {
    /// The seen points' images.
    x2: Vec<[f64; 2]>,
    /// Their indices in the point set.
    xi: Vec<usize>,
}

/// Points a task of the view's projection, in parallel.
const SEEN_CHUNK: usize = 4096;

impl SeenPoints {
    /// The points of `points` that `plane` sees ([`ViewPlane::sees`]), their
    /// images ([`ViewPlane::image`]) in point order: the same numbers as
    /// the two calls (the ray and its depth along the normal worked out
    /// once, by the same operations), in parallel.
    #[must_use]
    pub fn of(points: &[[f64; 3]], plane: &ViewPlane) -> SeenPoints {
        let parts: Vec<(Vec<[f64; 2]>, Vec<usize>)> = points
            .par_chunks(SEEN_CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                let (mut x2, mut xi) = (Vec::with_capacity(chunk.len()), Vec::with_capacity(chunk.len()));
                for (j, p) in chunk.iter().enumerate() {
                    let r = p.vec3() - plane.eye;
                    let z = r.dot(&plane.normal);
                    // `sees`, then `image`'s own test and projection.
                    if z > 0.0 && z >= plane.cos_half * r.norm() && z > 1e-9 * plane.distance {
                        let k = plane.distance / z;
                        x2.push([k * r.dot(&plane.u), k * r.dot(&plane.w)]);
                        xi.push(c * SEEN_CHUNK + j);
                    }
                }
                (x2, xi)
            })
            .collect();
        let total = parts.iter().map(|p| p.0.len()).sum();
        let (mut x2, mut xi) = (Vec::with_capacity(total), Vec::with_capacity(total));
        for (a, b) in parts {
            x2.extend(a);
            xi.extend(b);
        }
        SeenPoints { x2, xi }
    }

    /// How many points are seen.
    #[must_use]
    pub fn len(&self) -> usize {
        self.x2.len()
    }

    /// Whether none is.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.x2.is_empty()
    }
}

/// What the view sees of a point set and goals: the seen points' images,
/// the images of the goals in front of the eye, and which goal of the
/// whole set each image is.
struct Seen<'a> {
    /// The seen points' images.
    x2: &'a [[f64; 2]],
    /// Their indices in the point set.
    xi: &'a [usize],
    /// The images of the goals in front of the eye.
    g2: Vec<[f64; 2]>,
    /// Their indices among the goals.
    gi: Vec<usize>,
    /// Per goal, its index in `g2` (`u32::MAX` for none).
    gmap: Vec<u32>,
}

impl<'a> Seen<'a> {
    /// The view of `goals`, with the points' view `seen` (of the same
    /// plane).
    fn with(seen: &'a SeenPoints, goals: &[[f64; 3]], plane: &ViewPlane) -> Seen<'a> {
        let (mut g2, mut gi, mut gmap) = (vec![], vec![], vec![u32::MAX; goals.len()]);
        for (i, g) in goals.iter().enumerate() {
            if let Some(q) = plane.image(*g) {
                #[allow(clippy::cast_possible_truncation)]
                {
                    gmap[i] = g2.len() as u32;
                }
                g2.push(q);
                gi.push(i);
            }
        }
        Seen { x2: &seen.x2, xi: &seen.xi, g2, gi, gmap }
    }

    /// A per-point hint of goals (of the whole set) for the seen points,
    /// in the images' indices.
    fn hint(&self, hint: Option<&[u32]>) -> Option<Vec<u32>> {
        hint.map(|h| {
            self.xi
                .iter()
                .map(|&j| h.get(j).and_then(|&g| self.gmap.get(g as usize)).copied().unwrap_or(u32::MAX))
                .collect()
        })
    }
}

/// The result of optimising goals for a viewpoint.
#[derive(Clone, Debug)]
pub struct ViewOptimised {
    /// The goals, 3-D.
    pub goals: Vec<[f64; 3]>,
    /// The 2-D clustering: the images of the goals in front of the eye
    /// (in goal order), the seen points' assignment among them, the
    /// eq. (1) history.
    pub clustering: Clustering<2>,
    /// Each point's goal in the image (an index among all the goals), or
    /// `u32::MAX` for a point not seen.
    pub assign: Vec<u32>,
    /// How many points are seen.
    pub seen_points: usize,
}

/// Optimises `g0` (the volumetric goals of `points`) for a viewpoint's
/// image plane with weight `c_hat` (ĉ ≥ 0; ĉ = 0 is the optimal 2-D
/// coverage). The iteration starts at `init` if given (the previous frame's
/// result, moved with the shape: fewer iterations for the same fixed point
/// of eq. 1-3), else at G0 as in the paper. Only the points in the view
/// cone take part, and c is ĉ·(seen points)/N; a goal behind the eye or
/// without a seen point keeps its place in G0.
#[must_use]
pub fn optimise(
    points: &[[f64; 3]],
    g0: &[[f64; 3]],
    init: Option<&[[f64; 3]]>,
    plane: &ViewPlane,
    c_hat: f64,
    stop: Stop,
) -> ViewOptimised {
    optimise_until(points, g0, init, plane, c_hat, stop, None)
}

/// [`optimise`], whose iterations stop once `progress` is cancelled (the
/// goals are then of the iterations run).
#[must_use]
pub fn optimise_until(
    points: &[[f64; 3]],
    g0: &[[f64; 3]],
    init: Option<&[[f64; 3]]>,
    plane: &ViewPlane,
    c_hat: f64,
    stop: Stop,
    progress: Option<&crate::progress::Progress>,
) -> ViewOptimised {
    optimise_hinted(points, g0, init, None, plane, c_hat, stop, progress)
}

/// [`optimise_until`] whose first assignment of the points' images starts
/// from `hint`, a goal per point (such as the frame before's
/// [`ViewOptimised::assign`], moved with the shape): faster for a good
/// hint, the same result whatever it holds.
#[must_use]
#[allow(clippy::too_many_arguments)]
pub fn optimise_hinted(
    points: &[[f64; 3]],
    g0: &[[f64; 3]],
    init: Option<&[[f64; 3]]>,
    hint: Option<&[u32]>,
    plane: &ViewPlane,
    c_hat: f64,
    stop: Stop,
    progress: Option<&crate::progress::Progress>,
) -> ViewOptimised {
    optimise_seen(&SeenPoints::of(points, plane), points, g0, init, hint, plane, c_hat, stop, progress)
}

/// [`optimise_hinted`] with the points' view already worked out (`seen`,
/// [`SeenPoints::of`] of `points` and `plane`): the same result.
#[must_use]
#[allow(clippy::too_many_arguments)]
pub fn optimise_seen(
    seen: &SeenPoints,
    points: &[[f64; 3]],
    g0: &[[f64; 3]],
    init: Option<&[[f64; 3]]>,
    hint: Option<&[u32]>,
    plane: &ViewPlane,
    c_hat: f64,
    stop: Stop,
    progress: Option<&crate::progress::Progress>,
) -> ViewOptimised {
    let seen = Seen::with(seen, g0, plane);
    let start: Vec<[f64; 2]> = match init {
        Some(i) if i.len() == g0.len() => {
            seen.gi.iter().zip(&seen.g2).map(|(&k, a)| plane.image(i[k]).unwrap_or(*a)).collect()
        }
        _ => seen.g2.clone(),
    };
    #[allow(clippy::cast_precision_loss)]
    let c = if g0.is_empty() { 0.0 } else { c_hat * seen.x2.len() as f64 / g0.len() as f64 };
    let hint = seen.hint(hint);
    let clustering =
        lloyd_hinted(seen.x2, start, hint.as_deref(), Update::Anchored { anchors: &seen.g2, c }, stop, progress);
    let mut held = vec![0usize; seen.g2.len()];
    for &a in &clustering.assign {
        if let Some(h) = held.get_mut(a as usize) {
            *h += 1;
        }
    }
    let mut goals = g0.to_vec();
    for ((&i, q), &n) in seen.gi.iter().zip(&clustering.centres).zip(&held) {
        if n > 0 {
            goals[i] = plane.lift(*q, plane.depth(g0[i]));
        }
    }
    let mut assign = vec![u32::MAX; points.len()];
    for (&j, &a) in seen.xi.iter().zip(&clustering.assign) {
        #[allow(clippy::cast_possible_truncation)]
        if let Some(&i) = seen.gi.get(a as usize) {
            assign[j] = i as u32;
        }
    }
    ViewOptimised { goals, clustering, assign, seen_points: seen.x2.len() }
}

/// Eq. (16) in the image plane: Σ over the seen points' images of the
/// squared distance to the nearest image of a goal in front of the eye.
#[must_use]
pub fn cost_2d(points: &[[f64; 3]], goals: &[[f64; 3]], plane: &ViewPlane) -> f64 {
    cost_2d_from(points, goals, plane, None)
}

/// [`cost_2d`], the search for each point's nearest goal starting at
/// `hint` (a goal per point, e.g. an earlier assignment): faster, the same
/// result.
#[must_use]
pub fn cost_2d_from(points: &[[f64; 3]], goals: &[[f64; 3]], plane: &ViewPlane, hint: Option<&[u32]>) -> f64 {
    cost_2d_seen(&SeenPoints::of(points, plane), goals, plane, hint)
}

/// [`cost_2d_from`] with the points' view already worked out (`seen`,
/// [`SeenPoints::of`] of the points and `plane`): the same cost.
#[must_use]
pub fn cost_2d_seen(seen: &SeenPoints, goals: &[[f64; 3]], plane: &ViewPlane, hint: Option<&[u32]>) -> f64 {
    let seen = Seen::with(seen, goals, plane);
    let hint = seen.hint(hint);
    inertia(seen.x2, &seen.g2, hint.as_deref())
}

/// The largest angle from the view's axis n of any of `points` and
/// `goals`, rad: the field of view that would see them all is twice it.
#[must_use]
pub fn reach(points: &[[f64; 3]], goals: &[[f64; 3]], plane: &ViewPlane) -> f64 {
    // The widest angle is that of the smallest cosine (arccos falls): one
    // arccos, not one per point. The eye itself counts as angle 0.
    // The smallest of a set whatever the order: the points in parallel.
    let cosine = |p: &[f64; 3]| {
        let r = p.vec3() - plane.eye;
        let len = r.norm();
        (len >= 1e-12).then(|| (r.dot(&plane.normal) / len).clamp(-1.0, 1.0))
    };
    let least = |c: &[[f64; 3]]| c.iter().filter_map(cosine).fold(f64::INFINITY, f64::min);
    let smallest = points.par_chunks(SEEN_CHUNK).map(least).reduce(|| f64::INFINITY, f64::min).min(least(goals));
    if smallest.is_finite() { smallest.acos().max(0.0) } else { 0.0 }
}

/// How many of `goals` the view does not see (outside its cone or behind
/// the eye).
#[must_use]
pub fn unseen(goals: &[[f64; 3]], plane: &ViewPlane) -> usize {
    goals.iter().filter(|g| !plane.sees(**g)).count()
}

/// What each viewpoint of a show sees over the goals pass: whether any
/// frame has goals outside its view cone, where first, and the widest
/// angle from its axis of any point or goal of any frame (the field of
/// view that would see them all is twice it).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Watch {
    views: Vec<Watched>,
}

#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct Watched {
    /// The widest angle from the axis, rad, over every frame looked at.
    reach: f64,
    /// The first frame with goals unseen: its keyframe, show time, the
    /// goals unseen and all its goals.
    first: Option<(usize, f64, usize, usize)>,
    /// Every keyframe with goals unseen, in order.
    keyframes: Vec<usize>,
}

impl Watch {
    /// Looks at one frame's points and goals from every viewpoint.
    pub fn frame(
        &mut self,
        views: &[crate::ir::Viewpoint],
        points: &[[f64; 3]],
        goals: &[[f64; 3]],
        f: &crate::ir::Frame,
    ) {
        let looked = Watch::look(views, points, goals);
        self.seen(&looked, goals.len(), f);
    }

    /// What every viewpoint sees of a frame's points and goals: its widest
    /// angle from the axis and how many goals it does not see (`None` for a
    /// viewpoint with no view of them). The same for the same points and
    /// goals: a frame that shows its predecessor's again need not look.
    #[must_use]
    pub fn look(views: &[crate::ir::Viewpoint], points: &[[f64; 3]], goals: &[[f64; 3]]) -> Vec<Option<(f64, usize)>> {
        views
            .iter()
            .map(|v| ViewPlane::of(points, v).map(|plane| (reach(points, goals, &plane), unseen(goals, &plane))))
            .collect()
    }

    /// Records what [`Watch::look`] saw of frame `f`, which has `goals`
    /// goals.
    pub fn seen(&mut self, looked: &[Option<(f64, usize)>], goals: usize, f: &crate::ir::Frame) {
        if self.views.len() < looked.len() {
            self.views.resize(looked.len(), Watched::default());
        }
        for (l, w) in looked.iter().zip(&mut self.views) {
            let Some((r, n)) = *l else { continue };
            w.reach = w.reach.max(r);
            if n > 0 {
                w.first.get_or_insert((f.keyframe, f.time, n, goals));
                if !w.keyframes.contains(&f.keyframe) {
                    w.keyframes.push(f.keyframe);
                }
            }
        }
    }

    /// A warning per viewpoint that does not see every goal, with the field
    /// of view that sees every point and goal of the show: a whole degree
    /// over it, at most 179°; none when that is wider (a goal behind the
    /// eye), and the help says to move the viewpoint back instead.
    #[must_use]
    pub fn warnings(&self, views: &[crate::ir::Viewpoint], keyframes: &[crate::ir::Keyframe]) -> Vec<super::GoalError> {
        let mut out = vec![];
        for (v, w) in views.iter().zip(&self.views) {
            let Some((k, time, unseen, goals)) = w.first else { continue };
            let Some(kf) = keyframes.get(k) else { continue };
            let needed = 2.0 * w.reach.to_degrees();
            let max = crate::limits::FOV.max.to_degrees().round();
            let wider = (needed.ceil() + 1.0).min(max);
            let (help, suggestions) = if wider > needed {
                let text = format!("{}°", crate::text::fmt_num(wider));
                let edit = match v.fov_span {
                    Some(span) => crate::diag::Suggestion::replace(span, text.clone()),
                    None => crate::diag::Suggestion::replace(
                        crate::source::Span::new(v.span.end, v.span.end),
                        format!(" fov {text}"),
                    ),
                };
                (
                    format!(
                        "a field of view of {text} sees all the show draws (`fov {text}`); or move the viewpoint back, farther from the formations"
                    ),
                    vec![edit],
                )
            } else {
                (
                    format!(
                        "no field of view under 180° sees them all ({} would be needed: goals beside or behind the eye); move the viewpoint back, farther from the formations",
                        if needed >= 180.0 {
                            "180° or more".to_string()
                        } else {
                            format!("{}°", crate::text::fmt_num(needed.ceil()))
                        }
                    ),
                    vec![],
                )
            };
            let more = w.keyframes.len() - 1;
            out.push(super::GoalError::OutOfView {
                viewpoint: v.name.clone(),
                unseen,
                goals,
                time: crate::text::fmt_num((time * 1000.0).round() / 1000.0),
                fov: crate::text::fmt_num((v.fov.to_degrees() * 10.0).round() / 10.0),
                more: if more == 0 {
                    String::new()
                } else {
                    format!(" (and at {more} more keyframe{})", if more == 1 { "" } else { "s" })
                },
                span: v.span,
                keyframe: kf.span,
                help: Some(help),
                suggestions,
            });
        }
        out
    }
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
pub(crate) mod tests {
    use super::*;
    use crate::goals::kmeans::{kmeans_pp, lloyd};
    use crate::rng::Rng;

    /// `n` points uniform in a ball of radius 3 m about (0, 0, 10 m), also
    /// the area optimisation's test object.
    pub(crate) fn ball(n: usize) -> Vec<[f64; 3]> {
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

    const FOV: f64 = std::f64::consts::FRAC_PI_3;

    #[test]
    fn projection_round_trips_and_keeps_depth() {
        let pts = ball(1000);
        let plane = ViewPlane::new(&pts, [40.0, 0.0, 10.0], FOV).unwrap();
        assert!(plane.normal.dot(&-Vec3::x()) > 0.999);
        for p in pts.iter().take(50) {
            let back = plane.lift(plane.image(*p).unwrap(), plane.depth(*p));
            assert!((back.vec3() - p.vec3()).norm() < 1e-12);
            // The image is on the ray from the eye: the eye, the point and
            // its image on the plane are in a line.
            let q = plane.image(*p).unwrap();
            let on_plane = plane.centre + plane.u * q[0] + plane.w * q[1];
            let (a, b) = (p.vec3() - plane.eye, on_plane - plane.eye);
            assert!(a.cross(&b).norm() < 1e-9 * a.norm() * b.norm());
        }
        // The centre is its own image, at the origin of the plane.
        let c = plane.image(plane.centre.into()).unwrap();
        assert!(c[0].abs() < 1e-12 && c[1].abs() < 1e-12);
        assert!(ViewPlane::new(&pts, plane.centre.into(), FOV).is_none());
        // Behind the eye: no image, not seen.
        assert!(plane.image([50.0, 0.0, 10.0]).is_none() && !plane.sees([50.0, 0.0, 10.0]));
        // Looking straight down still gives a frame.
        let down = ViewPlane::new(&pts, (plane.centre + Vec3::new(0.0, 0.0, 50.0)).into(), FOV).unwrap();
        assert!((down.u.norm() - 1.0).abs() < 1e-12 && down.u.dot(&down.normal).abs() < 1e-12);
    }

    #[test]
    fn the_shared_projection_is_the_plain_one() {
        // The eye inside a ball, looking across it through a narrow cone:
        // points behind the eye, outside the cone and inside it, more than
        // one task takes. The parallel projection keeps the points `sees`
        // and `image` keep, with their images, in order; the costs and the
        // optimisation from it are those from the points.
        let pts = ball(3 * SEEN_CHUNK + 17);
        let eye = [1.0, 0.0, 10.0];
        let plane = ViewPlane::new(&pts, eye, 0.6).unwrap();
        let seen = SeenPoints::of(&pts, &plane);
        let plain: Vec<(usize, [f64; 2])> = pts
            .iter()
            .enumerate()
            .filter(|(_, p)| plane.sees(**p))
            .filter_map(|(j, p)| plane.image(*p).map(|q| (j, q)))
            .collect();
        assert!(plain.len() > 100 && plain.len() < pts.len() / 2, "{} of {} seen", plain.len(), pts.len());
        assert_eq!(seen.len(), plain.len());
        for ((j, q), (sj, sq)) in plain.iter().zip(seen.xi.iter().zip(&seen.x2)) {
            assert_eq!(j, sj);
            assert_eq!(q.map(f64::to_bits), sq.map(f64::to_bits), "point {j}");
        }
        // The widest angle, in parallel: the largest of the arc cosines.
        let widest = pts.iter().map(|p| plane.angle(*p)).fold(0.0, f64::max);
        assert_eq!(reach(&pts, &[], &plane).to_bits(), widest.to_bits());
        let g0 = kmeans_pp(&pts, 40, &mut Rng::new(3, 1));
        let stop = Stop { max_iterations: 5, tolerance: 0.0, min_drift: 0.0 };
        let a = optimise_hinted(&pts, &g0, None, None, &plane, 0.5, stop, None);
        let b = optimise_seen(&seen, &pts, &g0, None, None, &plane, 0.5, stop, None);
        assert_eq!(a.goals, b.goals);
        assert_eq!(a.assign, b.assign);
        let plain_cost = cost_2d_from(&pts, &a.goals, &plane, None);
        assert_eq!(cost_2d_seen(&seen, &a.goals, &plane, None).to_bits(), plain_cost.to_bits());
    }

    #[test]
    fn the_cone_is_the_field_of_view() {
        let pts = ball(100);
        let plane = ViewPlane::new(&pts, [40.0, 0.0, 10.0], FOV).unwrap();
        // 29° and 31° off the axis, 10 m from the eye.
        let at = |deg: f64| -> [f64; 3] {
            let a = f64::to_radians(deg);
            (plane.eye + (plane.normal * a.cos() + plane.w * a.sin()) * 10.0).into()
        };
        assert!(plane.sees(at(29.0)) && !plane.sees(at(31.0)));
        assert!((plane.angle(at(31.0)) - 31f64.to_radians()).abs() < 1e-12);
        assert!(!plane.sees(at(150.0)));
        assert_eq!(unseen(&[at(29.0), at(31.0), at(150.0)], &plane), 2);
    }

    #[test]
    fn weights_trade_2d_against_3d_coverage() {
        let pts = ball(20_000);
        let stop = Stop { max_iterations: 300, tolerance: 0.0, min_drift: 0.0 };
        let init = kmeans_pp(&pts, 20, &mut Rng::new(1, 0));
        let g0 = lloyd(&pts, init, Update::Mean, stop).centres;
        let plane = ViewPlane::new(&pts, [40.0, 0.0, 10.0], FOV).unwrap();
        let mut costs = vec![];
        for c_hat in [1e12, 0.5, 0.0] {
            let o = optimise(&pts, &g0, None, &plane, c_hat, stop);
            assert_eq!(o.seen_points, pts.len());
            // Eq. (1) never increases.
            assert!(o.clustering.history.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-12)));
            for ((g, h), q) in o.goals.iter().zip(&g0).zip(&o.clustering.centres) {
                // Depth kept.
                assert!((plane.depth(*g) - plane.depth(*h)).abs() < 1e-9);
                // The viewpoint sees each goal where the 2-D optimum put it.
                let p = plane.image(*g).unwrap();
                assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
            }
            costs.push((cost_3d(&pts, &o.goals), cost_2d(&pts, &o.goals, &plane)));
        }
        // From ĉ = ∞ to 0: the 2-D cost falls, the 3-D cost rises.
        assert!(costs[0].1 > costs[1].1 && costs[1].1 > costs[2].1, "{costs:?}");
        assert!(costs[0].0 < costs[1].0 && costs[1].0 < costs[2].0, "{costs:?}");
    }

    /// The paper's orthographic optimisation (the plane through x̄, each
    /// goal back along n to its depth): the central projection's limit.
    fn orthographic(pts: &[[f64; 3]], g0: &[[f64; 3]], plane: &ViewPlane, c_hat: f64, stop: Stop) -> Vec<[f64; 3]> {
        let flat = |p: &[f64; 3]| {
            let r = p.vec3() - plane.centre;
            [r.dot(&plane.u), r.dot(&plane.w)]
        };
        let x2: Vec<[f64; 2]> = pts.iter().map(flat).collect();
        let g2: Vec<[f64; 2]> = g0.iter().map(flat).collect();
        #[allow(clippy::cast_precision_loss)]
        let c = c_hat * pts.len() as f64 / g0.len() as f64;
        let o = lloyd(&x2, g2.clone(), Update::Anchored { anchors: &g2, c }, stop);
        o.centres
            .iter()
            .zip(g0)
            .map(|(q, g)| {
                let d = (g.vec3() - plane.centre).dot(&plane.normal);
                (plane.centre + plane.u * q[0] + plane.w * q[1] + plane.normal * d).into()
            })
            .collect()
    }

    #[test]
    fn far_away_the_central_projection_is_the_papers_orthographic_one() {
        let pts = ball(5000);
        let stop = Stop { max_iterations: 300, tolerance: 0.0, min_drift: 0.0 };
        let g0 = lloyd(&pts, kmeans_pp(&pts, 20, &mut Rng::new(1, 0)), Update::Mean, stop).centres;
        for c_hat in [0.5, 0.0] {
            let far = ViewPlane::new(&pts, [1e6, 3.0, 10.0], FOV).unwrap();
            let central = optimise(&pts, &g0, None, &far, c_hat, stop).goals;
            let ortho = orthographic(&pts, &g0, &far, c_hat, stop);
            let worst = central.iter().zip(&ortho).map(|(a, b)| (a.vec3() - b.vec3()).norm()).fold(0.0, f64::max);
            assert!(worst < 2e-5, "ĉ = {c_hat}: {worst} m apart");
            eprintln!("ĉ = {c_hat}: from 10⁶ m, the goals within {worst:.1e} m of the orthographic ones");
            // From 40 m the perspective differs, visibly.
            let near = ViewPlane::new(&pts, [40.0, 3.0, 10.0], FOV).unwrap();
            let central = optimise(&pts, &g0, None, &near, c_hat, stop).goals;
            let ortho = orthographic(&pts, &g0, &near, c_hat, stop);
            let worst = central.iter().zip(&ortho).map(|(a, b)| (a.vec3() - b.vec3()).norm()).fold(0.0, f64::max);
            let mean = central.iter().zip(&ortho).map(|(a, b)| (a.vec3() - b.vec3()).norm()).sum::<f64>() / 20.0;
            eprintln!(
                "ĉ = {c_hat}: from 40 m, the goals {mean:.3} m from the orthographic ones on average, at most {worst:.3} m"
            );
            assert!(worst > 1e-2, "ĉ = {c_hat}: only {worst} m apart from 40 m");
        }
    }

    #[test]
    fn inside_the_cone_the_fov_and_the_image_scale_change_nothing() {
        let pts = ball(5000);
        let stop = Stop { max_iterations: 300, tolerance: 0.0, min_drift: 0.0 };
        let g0 = lloyd(&pts, kmeans_pp(&pts, 20, &mut Rng::new(1, 0)), Update::Mean, stop).centres;
        let narrow = ViewPlane::new(&pts, [40.0, 0.0, 10.0], 20f64.to_radians()).unwrap();
        let wide = ViewPlane::new(&pts, [40.0, 0.0, 10.0], 170f64.to_radians()).unwrap();
        let a = optimise(&pts, &g0, None, &narrow, 0.5, stop);
        let b = optimise(&pts, &g0, None, &wide, 0.5, stop);
        assert_eq!(a.seen_points, pts.len());
        assert_eq!(a.goals, b.goals);
        // A pinhole image at another focal length is this one scaled by k:
        // both terms of eq. (1) scale by k², the optimum by k.
        let x2: Vec<[f64; 2]> = pts.iter().map(|p| narrow.image(*p).unwrap()).collect();
        let g2: Vec<[f64; 2]> = g0.iter().map(|p| narrow.image(*p).unwrap()).collect();
        let k = 0.037;
        let scaled = |v: &[[f64; 2]]| -> Vec<[f64; 2]> { v.iter().map(|q| [q[0] * k, q[1] * k]).collect() };
        let (x2k, g2k) = (scaled(&x2), scaled(&g2));
        #[allow(clippy::cast_precision_loss)]
        let c = 0.5 * pts.len() as f64 / g0.len() as f64;
        let one = lloyd(&x2, g2.clone(), Update::Anchored { anchors: &g2, c }, stop);
        let other = lloyd(&x2k, g2k.clone(), Update::Anchored { anchors: &g2k, c }, stop);
        assert_eq!(one.assign, other.assign);
        for (p, q) in scaled(&one.centres).iter().zip(&other.centres) {
            assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn unseen_points_are_left_out_and_goals_without_them_keep_their_place() {
        // A long bar along y, seen from x through a narrow cone: its ends
        // are outside.
        let mut r = Rng::new(3, 0);
        let pts: Vec<[f64; 3]> =
            (0..6000).map(|_| [r.next_f64() - 0.5, 40.0 * (r.next_f64() - 0.5), 10.0 + r.next_f64() - 0.5]).collect();
        let stop = Stop { max_iterations: 300, tolerance: 0.0, min_drift: 0.0 };
        let g0 = lloyd(&pts, kmeans_pp(&pts, 30, &mut Rng::new(1, 0)), Update::Mean, stop).centres;
        let plane = ViewPlane::new(&pts, [-30.0, 0.0, 10.0], 40f64.to_radians()).unwrap();
        let o = optimise(&pts, &g0, None, &plane, 0.0, stop);
        let seen = pts.iter().filter(|p| plane.sees(**p)).count();
        assert!(seen > 1000 && seen < 5000, "{seen}");
        assert_eq!(o.seen_points, seen);
        assert_eq!(o.assign.iter().filter(|&&a| a == u32::MAX).count(), pts.len() - seen);
        let held: Vec<bool> = (0..g0.len()).map(|i| o.assign.contains(&(i as u32))).collect();
        assert!(held.iter().any(|h| !h) && held.iter().any(|h| *h));
        for ((g, h), held) in o.goals.iter().zip(&g0).zip(&held) {
            if *held {
                assert!((plane.depth(*g) - plane.depth(*h)).abs() < 1e-9);
            } else {
                assert_eq!(g, h, "a goal with no seen point moved");
            }
        }
        // The 2-D cost counts the seen points only.
        let all_seen = ViewPlane::new(&pts, [-30.0, 0.0, 10.0], 170f64.to_radians()).unwrap();
        assert!(cost_2d(&pts, &g0, &plane) < cost_2d(&pts, &g0, &all_seen));
        assert!(reach(&pts, &[], &plane) > 20f64.to_radians());
    }
}
