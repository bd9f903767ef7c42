//! The goals pass (section III of the paper): each goal frame of the IR
//! becomes one goal position per vehicle drawing it.
//!
//! 1. [`sample`]: the frame's shapes become a point set X that fills them.
//! 2. [`kmeans`]: Lloyd's k-means over X into N centroids G0 — the
//!    centroidal Voronoi tessellation, the optimal volumetric coverage. The
//!    first frame is seeded with k-means++ (the show's seed); every later
//!    frame starts from the previous frame's goals, moved with the shape
//!    where it moved rigidly, so goals move coherently.
//! 3. [`viewpoint`]: G0 optimised for the show's viewpoint (eq. 1-3).
//!
//! A frame whose shapes cannot hold their vehicles at the fleet's minimum
//! separation is a diagnostic at the placement, saying how many fit or how
//! much larger the shape must be.

/// The k-d tree is geometry's ([`crate::geom::kdtree`]), shared with the
/// assignment solver.
pub use crate::geom::kdtree;
use serde::{Deserialize, Serialize};
pub mod kmeans;
pub mod sample;
pub mod viewpoint;

use std::sync::Arc;

use miette::Diagnostic;
use rayon::prelude::*;
use thiserror::Error;

use crate::geom::affine::Affine;
use crate::ir::{self, Actor, Rgb, Scene, Shape};
use crate::rng::Rng;
use crate::source::Span;
use kmeans::{Stop, Update, kmeans_pp, lloyd};
use sample::{FileCache, PointSet};
use viewpoint::ViewPlane;

impl crate::diag::Suggest for GoalError {
    fn suggestions(&self) -> Vec<crate::diag::Suggestion> {
        match self {
            GoalError::TooSmall { suggestions, .. } => suggestions.clone(),
            _ => vec![],
        }
    }
}

impl crate::diag::Finding for GoalError {
    /// A file that changed under the build is an input error.
    fn unflyable(&self) -> bool {
        !matches!(self, GoalError::File { .. })
    }
}

/// The goals and viewpoint pass ([`generate`]), in the stages' shape.
pub struct GoalsPass;

impl crate::stage::Pass for GoalsPass {
    const STAGE: crate::stage::Stage = crate::stage::Stage::Goals;
    type Input<'a> = ir::Show;
    type Output = Goals;

    fn run(show: &ir::Show, progress: &crate::progress::Progress) -> crate::stage::StageOutput<Goals> {
        generate(show, progress).into()
    }
}

impl From<Outcome> for crate::stage::StageOutput<Goals> {
    fn from(o: Outcome) -> Self {
        crate::stage::StageOutput {
            value: o.goals,
            diagnostics: crate::diag::Diagnostics::findings(o.errors),
            timings: vec![("sample", o.sample_seconds), ("goals", o.goals_seconds), ("viewpoint", o.viewpoint_seconds)],
        }
    }
}

/// Errors of the goals pass.
#[derive(Debug, Error, Diagnostic, Clone)]
pub enum GoalError {
    /// The shapes give fewer distinct points than there are vehicles.
    #[error("{what} gives {points} point{} to draw, but {vehicles} vehicles draw it", if *points == 1 { "" } else { "s" })]
    #[diagnostic(code(showc::goals::too_few_points))]
    TooFewPoints {
        /// What is drawn.
        what: String,
        /// Points sampled.
        points: usize,
        /// Vehicles.
        vehicles: usize,
        /// The placement.
        #[label("drawn here")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },
    /// The shapes are too small for their vehicles at the fleet's minimum
    /// separation.
    #[error(
        "{what} is too small for {vehicles} vehicles: at show time {time} s its goals come {spacing} m apart, and the fleet needs {needed} m"
    )]
    #[diagnostic(code(showc::goals::too_small))]
    TooSmall {
        /// What is drawn.
        what: String,
        /// Vehicles.
        vehicles: usize,
        /// Show time of the first frame where it happens.
        time: String,
        /// The smallest distance between two goals, m.
        spacing: String,
        /// The fleet's minimum separation, m.
        needed: String,
        /// The placement.
        #[label("drawn here")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
        /// The edits that fix it.
        suggestions: Vec<crate::diag::Suggestion>,
    },
    /// A mesh or SVG file changed or vanished since the show was checked.
    #[error("`{path}`: {reason}")]
    #[diagnostic(code(showc::io::changed), help("compile again; the file must not change during a build"))]
    File {
        /// The file.
        path: String,
        /// Why.
        reason: String,
        /// The placement.
        #[label("drawn here")]
        span: Span,
    },
}

/// The 2-D coverage cost for one viewpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewCost {
    /// The viewpoint's name.
    pub viewpoint: String,
    /// Eq. (16) of the projected points and goals, m².
    pub cost_2d: f64,
}

/// Coverage of a frame (eq. 16), `None` for a morph frame (its goals are
/// between two shapes' and cover neither).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// Σ over points of the squared distance to the nearest goal, m², for
    /// the emitted goals.
    pub cost_3d: Option<f64>,
    /// The same in the primary viewpoint's image plane (`None` without a
    /// viewpoint).
    pub cost_2d: Option<f64>,
    /// 3-D cost of the volumetric goals G0, before the viewpoint.
    pub cost_3d_volumetric: Option<f64>,
    /// 2-D cost of G0 in the primary viewpoint's plane.
    pub cost_2d_volumetric: Option<f64>,
    /// The 2-D cost for every viewpoint (the first is the primary).
    pub views: Vec<ViewCost>,
}

/// How a frame's k-means started.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// k-means++ seeding.
    Seeded,
    /// From the previous frame's goals.
    Previous,
    /// From the previous frame's goals moved with the shape.
    Moved,
    /// The same shapes as the previous frame: its goals, unchanged.
    Same,
    /// The same points as an earlier keyframe (its shapes again, in other
    /// colours or lights): that keyframe's goals.
    Repeat,
    /// Between two keyframes' goals (a morph).
    Morph,
}

/// The goals of one frame.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrameGoals {
    /// The frame's index.
    pub frame: usize,
    /// Show time, s.
    pub time: f64,
    /// One position per vehicle drawing the frame, m.
    pub positions: Vec<[f64; 3]>,
    /// The LED colour of each goal (0-1).
    pub colours: Vec<Rgb>,
    /// Whether each goal is lit.
    pub lit: Vec<bool>,
    /// Points sampled.
    pub points: usize,
    /// How k-means started.
    pub start: Start,
    /// Lloyd iterations of the volumetric k-means.
    pub kmeans_iterations: usize,
    /// Iterations of the viewpoint's adjusted k-means.
    pub viewpoint_iterations: usize,
    /// How much of the viewpoint's move the goals make, 0 to 1 (less than 1
    /// where the full move would bring goals closer than the separation);
    /// `None` without a viewpoint optimisation.
    pub viewpoint_blend: Option<f64>,
    /// The smallest distance between two goals, m (`None` for a morph
    /// frame or a single goal).
    pub min_spacing: Option<f64>,
    /// One goal of the closest pair.
    #[serde(skip)]
    closest: Option<usize>,
    /// Coverage costs.
    pub coverage: Coverage,
}

/// The pass's result.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Goals {
    /// The primary viewpoint's name, if any.
    pub viewpoint: Option<String>,
    /// Its weight ĉ (`None`: ∞, volumetric only).
    pub weight: Option<f64>,
    /// The goal frames, in order.
    pub frames: Vec<FrameGoals>,
}

/// The goals of one scene.
#[derive(Clone, Debug)]
struct SceneGoals {
    actors: Vec<Actor>,
    /// The points, shared by the frames that show the same shapes.
    set: Arc<PointSet>,
    /// The volumetric goals G0.
    g0: Vec<[f64; 3]>,
    /// Each goal's part (majority of its cluster).
    part: Vec<u32>,
    /// Each point's goal in G0 (where the cost searches start).
    assign: Arc<Vec<u32>>,
    iterations: usize,
    start: Start,
    /// Where the viewpoint optimisation starts: the previous scene's
    /// optimised goals, moved with the shape (`None`: from G0).
    view_init: Option<Vec<[f64; 3]>>,
    /// The goals after the viewpoint, once known.
    view: Option<Vec<[f64; 3]>>,
    /// The earlier keyframe whose goals these are ([`Start::Repeat`]).
    repeats: Option<usize>,
}

/// Options of the pass (from the IR's sampling settings).
struct Settings {
    target: usize,
    pitch: f64,
    stop: Stop,
    seed: u64,
    min_separation: f64,
    /// Seconds spent drawing the shapes' points so far (the sample pass).
    sample_seconds: std::cell::Cell<f64>,
}

/// What the pass gave: the goals (unless a frame could not be computed at
/// all), every problem found, and the time spent.
#[derive(Debug)]
pub struct Outcome {
    /// The goals; present even when some frame is too small for its
    /// vehicles (the show is then not flyable, but its goals are useful).
    pub goals: Option<Goals>,
    /// The problems, one per placement and kind.
    pub errors: Vec<GoalError>,
    /// Seconds drawing the shapes' points (the sample pass).
    pub sample_seconds: f64,
    /// Seconds in k-means (and the rest of the pass but the sampling and
    /// the viewpoint).
    pub goals_seconds: f64,
    /// Seconds in the viewpoint optimisation.
    pub viewpoint_seconds: f64,
}

/// The most iterations of the viewpoint optimisation in a frame inside a
/// move (a turning or travelling shape between two keyframes). Each such
/// frame starts from the one before, moved with the shape, and is seen for
/// one frame period: run to convergence, a turning halo's frames took
/// about 50 iterations each for the same picture (the 2-D cost summed over
/// the move within 0.05 %). Keyframes and holds still run to convergence.
pub const MOVE_VIEW_ITERATIONS: usize = 15;

/// A scene's goals after the viewpoint, kept for the frames that follow.
struct Finished {
    scene: SceneGoals,
    goals: FrameGoals,
}

/// Runs the goals pass on a show.
#[must_use]
pub fn generate(show: &ir::Show, progress: &crate::progress::Progress) -> Outcome {
    generate_visited(show, progress, &mut |_, _| {})
}

/// [`generate`], handing `visit` every frame drawn from shapes (not a
/// morph) with the point set its goals and costs were computed from: for
/// benchmarks and tools that compare the goals with another k-means on the
/// same points.
pub fn generate_visited(
    show: &ir::Show,
    progress: &crate::progress::Progress,
    visit: &mut dyn FnMut(&FrameGoals, &PointSet),
) -> Outcome {
    let (mut out, mut queries) = run_pass(show, progress, visit);
    if !queries.is_empty() {
        let started = std::time::Instant::now();
        progress.phase("goals: checking the suggested fixes");
        #[allow(clippy::cast_possible_truncation)]
        progress.recount((show.timeline.frames.len() * queries.len() * (MAX_FIT_PROBES + MAX_SCALE_PROBES)) as u64);
        // The counts are one fix together: each searched with the counts
        // found before it applied, keeping their placements apart too; and
        // offered only when every placement got one.
        let mut base = show.clone();
        let mut settled: Vec<Span> = vec![];
        let mut fits = vec![];
        let flagged: Vec<Span> = out
            .errors
            .iter()
            .filter_map(|e| match e {
                GoalError::TooSmall { span, .. } | GoalError::TooFewPoints { span, .. } => Some(*span),
                GoalError::File { .. } => None,
            })
            .collect();
        for q in &mut queries {
            if let Some(first) = q.scale {
                q.checked = scale_that_fits(show, progress, q, first, &flagged);
                q.scale = q.checked.or(q.scale);
            }
            let fit = count_that_fits(&base, progress, q, &settled);
            if let Fit::Checked { count, .. } = fit {
                if let Some(k) = keyframe_of(&base, q.span) {
                    set_using(&mut base, k, count);
                }
                settled.push(q.span);
            }
            fits.push(fit);
        }
        let all = fits.iter().all(|f| matches!(f, Fit::Checked { .. }));
        for (q, fit) in queries.iter().zip(fits) {
            let fit = if all { fit } else { Fit::Estimate(q.estimate) };
            if let Some(GoalError::TooSmall { help, suggestions, .. }) =
                out.errors.iter_mut().find(|e| matches!(e, GoalError::TooSmall { span, .. } if *span == q.span))
            {
                let (h, s) = too_small_help(q, fit);
                *help = Some(h);
                *suggestions = s;
            }
        }
        out.goals_seconds += started.elapsed().as_secs_f64();
    }
    out
}

/// The pass itself, without the search for how many vehicles fit: the
/// outcome, and one query per shape found too small.
fn run_pass(
    show: &ir::Show,
    progress: &crate::progress::Progress,
    visit: &mut dyn FnMut(&FrameGoals, &PointSet),
) -> (Outcome, Vec<FitQuery>) {
    let started = std::time::Instant::now();
    let mut viewpoint_seconds = 0.0;
    let vehicle = &show.fleet.vehicle;
    let s = Settings {
        target: show.sampling.points_per_vehicle.max(1),
        pitch: vehicle.min_separation,
        // Goals that move less than a thousandth of the separation in an
        // iteration have settled: nobody sees a millimetre.
        stop: Stop {
            max_iterations: show.sampling.max_iterations,
            tolerance: show.sampling.tolerance,
            min_drift: 1e-3 * vehicle.min_separation,
        },
        seed: show.sampling.seed,
        min_separation: vehicle.min_separation,
        sample_seconds: std::cell::Cell::new(0.0),
    };
    let primary = show.viewpoints.first();
    let kfs = &show.timeline.keyframes;
    let mut files = FileCache::with_assets(show.assets.clone());
    let mut errors: Vec<GoalError> = vec![];
    let mut queries: Vec<FitQuery> = vec![];
    let mut last: Option<Finished> = None;
    // Each keyframe's goals, for the morphs that leave from or go to it.
    let mut at_keyframe: Vec<Option<(SceneGoals, FrameGoals)>> = vec![None; kfs.len()];
    let mut ends: Option<((usize, usize), FrameGoals, FrameGoals)> = None;
    let mut frames = Vec::with_capacity(show.timeline.frames.len());
    let mut timed = |f: &mut dyn FnMut() -> FrameGoals| {
        let t = std::time::Instant::now();
        let out = f();
        viewpoint_seconds += t.elapsed().as_secs_f64();
        out
    };
    for f in &show.timeline.frames {
        progress.tick();
        match &f.scene {
            Scene::Actors(actors) => {
                let n = f.vehicles;
                let prev = last.as_ref().map(|l| &l.scene);
                let sg = match scene_goals(actors, n, prev, &at_keyframe, &s, &mut files) {
                    Ok(sg) => sg,
                    Err(e) => {
                        push_once(&mut errors, *e);
                        last = None;
                        continue;
                    }
                };
                let fg = match &last {
                    // The same shapes: the same goals (lights per frame).
                    Some(l) if sg.start == Start::Same => relabel(&l.goals, f, &sg),
                    _ if let Some(fg) = repeated(&sg, f, &at_keyframe) => fg,
                    _ => timed(&mut || finish(f, &sg, primary, &show.viewpoints, &s, f.toward.is_some())),
                };
                check_fits(&sg, &fg, f, primary, &s, &mut errors, &mut queries);
                visit(&fg, &sg.set);
                if f.toward.is_none() {
                    at_keyframe[f.keyframe] = Some((sg.clone(), fg.clone()));
                }
                frames.push(fg.clone());
                let mut sg = sg;
                sg.view = Some(fg.positions.clone());
                last = Some(Finished { scene: sg, goals: fg });
            }
            Scene::Morph { from, to, alpha } => {
                let Some(k1) = f.toward else { continue };
                let key = (f.keyframe, k1);
                if ends.as_ref().is_none_or(|(k, _, _)| *k != key) {
                    let n0 = kfs[f.keyframe].vehicles;
                    let n1 = kfs[k1].vehicles;
                    // A scene's goals, optimised for the viewpoint.
                    let known = &at_keyframe;
                    let mut solve = |actors: &[Actor], n: usize, prev: Option<&SceneGoals>| {
                        scene_goals(actors, n, prev, known, &s, &mut files).map(|g| {
                            if let Some(fg) = repeated(&g, f, known) {
                                return (g, fg);
                            }
                            let fg = timed(&mut || finish(f, &g, primary, &show.viewpoints, &s, false));
                            (g, fg)
                        })
                    };
                    let a = match at_keyframe[f.keyframe].clone() {
                        Some((g, fg)) if g.actors == *from && g.g0.len() == n0 => Ok((g, fg)),
                        _ => solve(from, n0, last.as_ref().map(|l| &l.scene)),
                    };
                    // The later keyframe's goals start from the earlier's, so
                    // that goal i of one becomes goal i of the other.
                    let ab = a.and_then(|a| solve(to, n1, Some(&a.0)).map(|b| (a, b)));
                    let (a, mut b) = match ab {
                        Ok(ab) => ab,
                        Err(e) => {
                            push_once(&mut errors, *e);
                            continue;
                        }
                    };
                    // A formation change: goal i of the later keyframe is
                    // where goal i of the earlier goes in the matching of
                    // least total squared distance, so that the morph's
                    // straight lines are that matching's.
                    if a.1.positions.len() == b.1.positions.len() {
                        let order = follow(&a.1.positions, &b.1.positions);
                        permute(&mut b.0, &mut b.1, &order);
                    }
                    at_keyframe[k1] = Some(b.clone());
                    let mut sb = b.0;
                    sb.view = Some(b.1.positions.clone());
                    last = Some(Finished { scene: sb, goals: b.1.clone() });
                    ends = Some((key, a.1, b.1));
                }
                if let Some((_, a, b)) = &ends {
                    frames.push(morph(f, a, b, *alpha));
                }
            }
        }
    }
    let complete = frames.len() == show.timeline.frames.len();
    let goals = complete.then(|| Goals {
        viewpoint: primary.map(|v| v.name.clone()),
        weight: primary.and_then(|v| v.weight),
        frames,
    });
    let total = started.elapsed().as_secs_f64();
    let sample_seconds = s.sample_seconds.get();
    let out = Outcome {
        goals,
        errors,
        sample_seconds,
        goals_seconds: (total - viewpoint_seconds - sample_seconds).max(0.0),
        viewpoint_seconds,
    };
    (out, queries)
}

/// Keeps one diagnostic per placement and kind (per file for files).
fn push_once(errors: &mut Vec<GoalError>, e: GoalError) {
    let key = |e: &GoalError| match e {
        GoalError::TooFewPoints { span, .. } => (0, *span, String::new()),
        GoalError::TooSmall { span, .. } => (1, *span, String::new()),
        GoalError::File { path, .. } => (2, Span::default(), path.clone()),
    };
    if !errors.iter().any(|x| key(x) == key(&e)) {
        errors.push(e);
    }
}

fn what(actor: &Actor) -> String {
    if actor.name.starts_with('#') { "the shape".to_string() } else { format!("`{}`", actor.name) }
}

/// Samples a scene and runs k-means, warm-started from `prev`; a scene
/// that samples the same points as an earlier keyframe of `known` takes
/// that keyframe's goals.
fn scene_goals(
    actors: &[Actor],
    n: usize,
    prev: Option<&SceneGoals>,
    known: &[Option<(SceneGoals, FrameGoals)>],
    s: &Settings,
    files: &mut FileCache,
) -> Result<SceneGoals, Box<GoalError>> {
    if let Some(p) = prev {
        if p.actors == actors && p.g0.len() == n {
            return Ok(SceneGoals {
                start: Start::Same,
                iterations: 0,
                view_init: None,
                view: None,
                repeats: None,
                ..p.clone()
            });
        }
        if let Some(moved) = moved_scene(p, actors, n) {
            return Ok(moved);
        }
    }
    let clock = std::time::Instant::now();
    let sampled = sample::sample(actors, s.target * n, s.pitch, files);
    s.sample_seconds.set(s.sample_seconds.get() + clock.elapsed().as_secs_f64());
    let set = sampled.map(Arc::new).map_err(|e| match e {
        sample::SampleError::File { path, reason, actor } => {
            Box::new(GoalError::File { path, reason, span: actors.get(actor).map(|a| a.span).unwrap_or_default() })
        }
    })?;
    let distinct = distinct_points(&set.points, n);
    if distinct < n {
        let first = actors.first();
        return Err(Box::new(GoalError::TooFewPoints {
            what: first.map_or_else(|| "the frame".into(), what),
            points: distinct,
            vehicles: n,
            span: first.map(|a| a.span).unwrap_or_default(),
            help: Some(if distinct <= 1 {
                format!(
                    "a point is drawn by one vehicle: draw it `using 1`, or draw a shape that {n} vehicles can fill"
                )
            } else {
                format!(
                    "draw it with at most {distinct} vehicles (`using {distinct}`), or give it length, area or volume"
                )
            }),
        }));
    }
    // The same points as an earlier keyframe (its shapes again, perhaps in
    // other colours): the same k-means problem, so that keyframe's goals,
    // and the same picture. Each goal's part comes from this scene's points.
    let earlier = known.iter().enumerate().find_map(|(k, e)| {
        e.as_ref().filter(|(g, _)| g.g0.len() == n && g.set.points == set.points).map(|(g, _)| (k, g))
    });
    if let Some((k, g)) = earlier {
        let part = majority(&set, &g.assign, n);
        return Ok(SceneGoals {
            actors: actors.to_vec(),
            set,
            g0: g.g0.clone(),
            part,
            assign: g.assign.clone(),
            iterations: 0,
            start: Start::Repeat,
            view_init: None,
            view: None,
            repeats: Some(k),
        });
    }
    let mut rng = Rng::new(s.seed, 0x6b6d_6561_6e73);
    let (init, start, view_init) = match prev {
        Some(p) => {
            let w = warm_start(p, actors, &set, n);
            let mut init = w.goals;
            if init.len() < n {
                // More vehicles than before: the new ones are seeded
                // where the others leave room (k-means++ from them).
                init = kmeans::kmeans_pp_from(&set.points, init, n, &mut rng);
            }
            let start = if w.rigid { Start::Moved } else { Start::Previous };
            (init, start, w.view.filter(|v| v.len() == n))
        }
        None => (kmeans_pp(&set.points, n, &mut rng), Start::Seeded, None),
    };
    let mut c = lloyd(&set.points, init, Update::Mean, s.stop);
    let mut start = start;
    let restructured = prev.is_some_and(|p| !same_structure(&p.actors, actors));
    if start == Start::Previous && restructured {
        // Other shapes, not the same ones with other parameters: the
        // previous goals may be a poor start (a ball's goals for a flat
        // logo). Seed afresh too, keep the better, and order a fresh result
        // like the previous goals so that goal i stays the same vehicle's as
        // far as it can.
        let fresh = lloyd(&set.points, kmeans_pp(&set.points, n, &mut rng), Update::Mean, s.stop);
        if fresh.inertia < c.inertia * 0.98 {
            if let Some(p) = prev {
                let order = follow(&p.g0, &fresh.centres);
                c = reorder(fresh, &order);
            } else {
                c = fresh;
            }
            start = Start::Seeded;
        }
    }
    let part = majority(&set, &c.assign, n);
    Ok(SceneGoals {
        actors: actors.to_vec(),
        set,
        g0: c.centres,
        part,
        assign: Arc::new(c.assign),
        iterations: c.iterations,
        start,
        view_init,
        view: None,
        repeats: None,
    })
}

/// Whether two scenes show the same shapes up to their numbers (a stride,
/// a radius, a placement): the same actors, the same tree of primitives and
/// transforms, the same text and files.
fn same_structure(a: &[Actor], b: &[Actor]) -> bool {
    fn shape(x: &Shape, y: &Shape) -> bool {
        if std::mem::discriminant(x) != std::mem::discriminant(y) {
            return false;
        }
        match (x, y) {
            (Shape::Union(p), Shape::Union(q)) => p.len() == q.len() && p.iter().zip(q).all(|(p, q)| shape(p, q)),
            (Shape::Translate { shape: p, .. }, Shape::Translate { shape: q, .. })
            | (Shape::Rotate { shape: p, .. }, Shape::Rotate { shape: q, .. })
            | (Shape::Scale { shape: p, .. }, Shape::Scale { shape: q, .. })
            | (Shape::Colour { shape: p, .. }, Shape::Colour { shape: q, .. })
            | (Shape::Dark(p), Shape::Dark(q)) => shape(p, q),
            (Shape::Text { text: p, .. }, Shape::Text { text: q, .. }) => p == q,
            (Shape::Svg { path: p, .. }, Shape::Svg { path: q, .. })
            | (Shape::Mesh { path: p, .. }, Shape::Mesh { path: q, .. }) => p == q,
            (Shape::Polygon { points: p }, Shape::Polygon { points: q }) => p.len() == q.len(),
            _ => true,
        }
    }
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.name == y.name && shape(&x.shape, &y.shape))
}

/// From this many goals a square matching is solved with
/// [`crate::assign::lsap::solve_large`].
const LARGE_MATCHING: usize = 1024;

/// An order of `new` following `old`: goal i of the result is the goal of
/// `new` that goal i of `old` moves to in the assignment of least total
/// squared distance (exact, [`crate::assign::lsap`]). Where `new` has more
/// goals, the unmatched ones follow in index order; where fewer, the new
/// goals keep the order of the old goals they are matched to.
fn follow(old: &[[f64; 3]], new: &[[f64; 3]]) -> Vec<usize> {
    use crate::lsap;
    let identity = || (0..new.len()).collect::<Vec<usize>>();
    if old.len() == new.len() && old.len() >= LARGE_MATCHING {
        // A large formation change: the exact solver on candidate pairs,
        // from duals estimated on a coarse problem (the same optimum).
        let Some((m, _)) = lsap::solve_large(old, new) else { return identity() };
        return m.goal;
    }
    if old.len() <= new.len() {
        let Some(m) = lsap::solve_with(old, new, &[]) else { return identity() };
        let mut used = vec![false; new.len()];
        let mut order = m.goal.clone();
        for &j in &order {
            used[j] = true;
        }
        order.extend((0..new.len()).filter(|&j| !used[j]));
        order
    } else {
        let Some(m) = lsap::solve_with(new, old, &[]) else { return identity() };
        let mut order = identity();
        order.sort_by_key(|&j| m.goal[j]);
        order
    }
}

/// Renumbers a scene's goals and its frame's: new goal i is old `order[i]`
/// (a permutation).
fn permute(sg: &mut SceneGoals, fg: &mut FrameGoals, order: &[usize]) {
    fn apply<T: Clone>(v: &mut Vec<T>, order: &[usize]) {
        if v.len() == order.len() {
            *v = order.iter().map(|&j| v[j].clone()).collect();
        }
    }
    apply(&mut sg.g0, order);
    apply(&mut sg.part, order);
    if order.len() == sg.g0.len() {
        let mut rank = vec![u32::MAX; order.len()];
        for (i, &j) in order.iter().enumerate() {
            #[allow(clippy::cast_possible_truncation)]
            {
                rank[j] = i as u32;
            }
        }
        sg.assign = Arc::new(sg.assign.iter().map(|&a| rank.get(a as usize).copied().unwrap_or(a)).collect());
    }
    if let Some(v) = sg.view.as_mut() {
        apply(v, order);
    }
    if let Some(v) = sg.view_init.as_mut() {
        apply(v, order);
    }
    apply(&mut fg.positions, order);
    apply(&mut fg.colours, order);
    apply(&mut fg.lit, order);
}

/// The clustering with its centres renumbered: new centre i is old
/// `order[i]`.
fn reorder(c: kmeans::Clustering<3>, order: &[usize]) -> kmeans::Clustering<3> {
    let mut rank = vec![0u32; order.len()];
    for (i, &j) in order.iter().enumerate() {
        #[allow(clippy::cast_possible_truncation)]
        {
            rank[j] = i as u32;
        }
    }
    kmeans::Clustering {
        centres: order.iter().map(|&j| c.centres[j]).collect(),
        assign: c.assign.iter().map(|&a| rank[a as usize]).collect(),
        ..c
    }
}

/// Distinct points, counted up to `enough`.
fn distinct_points(points: &[[f64; 3]], enough: usize) -> usize {
    let mut seen = std::collections::BTreeSet::new();
    for p in points {
        seen.insert(p.map(|c| (c + 0.0).to_bits()));
        if seen.len() >= enough {
            break;
        }
    }
    seen.len()
}

/// Each goal's part: the part most of its cluster's points belong to (ties
/// to the lower part index).
fn majority(set: &PointSet, assign: &[u32], n: usize) -> Vec<u32> {
    let parts = set.parts.len().max(1);
    let mut counts = vec![0u32; n * parts];
    for (&a, &p) in assign.iter().zip(&set.part) {
        counts[a as usize * parts + p as usize] += 1;
    }
    (0..n)
        .map(|g| {
            let row = &counts[g * parts..(g + 1) * parts];
            let mut best = 0usize;
            for (i, &c) in row.iter().enumerate() {
                if c > row[best] {
                    best = i;
                }
            }
            #[allow(clippy::cast_possible_truncation)]
            let b = best as u32;
            b
        })
        .collect()
}

/// The outer placement of a shape (its leading translate / rotate / scale)
/// and what it places.
fn placement(s: &Shape) -> (Affine, &Shape) {
    match s {
        Shape::Translate { offset, shape } => {
            let (a, inner) = placement(shape);
            (Affine::translation(*offset).then_after(&a), inner)
        }
        Shape::Rotate { angles, shape } => {
            let (a, inner) = placement(shape);
            (Affine::rotation(*angles).then_after(&a), inner)
        }
        Shape::Scale { factors, shape } => {
            let (a, inner) = placement(shape);
            (Affine::scaling(*factors).then_after(&a), inner)
        }
        other => (Affine::IDENTITY, other),
    }
}

/// The map taking shape `a` onto shape `b` when `b` is `a` placed
/// otherwise (the same shape, colours and lights under other outer
/// transforms).
fn placed_map(a: &Shape, b: &Shape) -> Option<Affine> {
    match (a, b) {
        (Shape::Colour { rgb: ca, shape: sa }, Shape::Colour { rgb: cb, shape: sb }) if ca == cb => placed_map(sa, sb),
        (Shape::Dark(sa), Shape::Dark(sb)) => placed_map(sa, sb),
        _ => {
            let (pa, ia) = placement(a);
            let (pb, ib) = placement(b);
            (ia == ib).then(|| pa.inverse().map(|inv| pb.then_after(&inv))).flatten()
        }
    }
}

/// Per actor, the map from the previous scene's shape to this one's, when
/// every actor only changed its placement.
fn rigid_maps(prev: &SceneGoals, actors: &[Actor]) -> Option<Vec<Affine>> {
    (prev.actors.len() == actors.len())
        .then(|| {
            prev.actors
                .iter()
                .zip(actors)
                .map(|(a, b)| (a.name == b.name).then(|| placed_map(&a.shape, &b.shape)).flatten())
                .collect()
        })
        .flatten()
}

/// Whether `m` keeps distances (a rotation and a translation), to 1e-9.
fn is_isometry(m: &Affine) -> bool {
    (0..3).all(|i| {
        (0..3).all(|j| {
            let d: f64 = (0..3).map(|k| m.m[i][k] * m.m[j][k]).sum();
            (d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-9
        })
    })
}

/// The previous scene moved rigidly onto `actors`: its points and goals
/// carried by each actor's map. A centroidal Voronoi tessellation of a
/// shape, moved with the shape, is one of the moved shape (k-means' cost
/// is invariant under isometries), so no sampling and no iteration is
/// needed: the shape's goals move with it.
fn moved_scene(prev: &SceneGoals, actors: &[Actor], n: usize) -> Option<SceneGoals> {
    if prev.g0.len() != n {
        return None;
    }
    let maps = rigid_maps(prev, actors)?;
    if !maps.iter().all(is_isometry) {
        return None;
    }
    let set = &prev.set;
    let map_of = |part: u32| set.parts.get(part as usize).and_then(|q| maps.get(q.actor));
    let points: Vec<[f64; 3]> =
        set.points.par_iter().zip(&set.part).map(|(x, &q)| map_of(q).map_or(*x, |m| m.apply(*x))).collect();
    let carry = |goals: &[[f64; 3]]| -> Vec<[f64; 3]> {
        goals.iter().zip(&prev.part).map(|(g, &q)| map_of(q).map_or(*g, |m| m.apply(*g))).collect()
    };
    Some(SceneGoals {
        actors: actors.to_vec(),
        set: Arc::new(PointSet { points, part: set.part.clone(), parts: set.parts.clone() }),
        g0: carry(&prev.g0),
        part: prev.part.clone(),
        assign: prev.assign.clone(),
        iterations: 0,
        start: Start::Moved,
        view_init: prev.view.as_ref().map(|v| carry(v)),
        view: None,
        repeats: None,
    })
}

/// A warm start: the previous goals (at most `n` of them), moved.
struct Warm {
    goals: Vec<[f64; 3]>,
    /// Whether every actor only changed its placement (the goals moved
    /// with it exactly).
    rigid: bool,
    /// The previous frame's optimised goals, moved the same way (rigid
    /// moves only).
    view: Option<Vec<[f64; 3]>>,
}

/// Where every actor only changed its placement, each goal moves with its
/// actor; otherwise the goals are mapped from the previous points'
/// bounding box onto the new one.
fn warm_start(prev: &SceneGoals, actors: &[Actor], set: &PointSet, n: usize) -> Warm {
    let keep = prev.g0.len().min(n);
    if let Some(maps) = rigid_maps(prev, actors) {
        let move_all = |goals: &[[f64; 3]]| -> Vec<[f64; 3]> {
            goals
                .iter()
                .zip(&prev.part)
                .take(keep)
                .map(|(g, &p)| {
                    let actor = prev.set.parts.get(p as usize).map_or(0, |q| q.actor);
                    maps.get(actor).map_or(*g, |m| m.apply(*g))
                })
                .collect()
        };
        return Warm { goals: move_all(&prev.g0), rigid: true, view: prev.view.as_ref().map(|v| move_all(v)) };
    }
    let (lo0, hi0) = bbox(&prev.set.points);
    let (lo1, hi1) = bbox(&set.points);
    let goals = prev
        .g0
        .iter()
        .take(keep)
        .map(|g| {
            let mut out = [0.0; 3];
            for d in 0..3 {
                let w0 = hi0[d] - lo0[d];
                let w1 = hi1[d] - lo1[d];
                let c0 = (lo0[d] + hi0[d]) / 2.0;
                let c1 = (lo1[d] + hi1[d]) / 2.0;
                out[d] = if w0 > 1e-9 && w1 > 1e-9 { lo1[d] + (g[d] - lo0[d]) / w0 * w1 } else { c1 + (g[d] - c0) };
            }
            out
        })
        .collect();
    Warm { goals, rigid: false, view: None }
}
fn bbox(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    if !lo[0].is_finite() {
        return ([0.0; 3], [0.0; 3]);
    }
    (lo, hi)
}

/// Two goals and their distance, m.
type Pair = (f64, usize, usize);

/// The smallest distance between two goals, and the two (ties to the
/// lowest-numbered pair).
fn closest_pair(goals: &[[f64; 3]]) -> Option<Pair> {
    crate::geom::closest::closest_pair(goals)
}

/// Flags a frame whose emitted goals come closer than the fleet's minimum
/// separation; the first time a placement is flagged, `queries` gets what
/// the search for the count that fits needs.
fn check_fits(
    sg: &SceneGoals,
    fg: &FrameGoals,
    f: &ir::Frame,
    primary: Option<&ir::Viewpoint>,
    s: &Settings,
    errors: &mut Vec<GoalError>,
    queries: &mut Vec<FitQuery>,
) {
    let min_sep = s.min_separation;
    let (Some(d), Some(i)) = (fg.min_spacing, fg.closest) else { return };
    // A little slack for rounding.
    if d >= min_sep * 0.999 {
        return;
    }
    let n = fg.positions.len();
    let part = sg.part.get(i).and_then(|&p| sg.set.parts.get(p as usize));
    let actor = part.and_then(|p| sg.actors.get(p.actor)).or(sg.actors.first());
    let dim = part.map_or(3, |p| p.dim.max(1));
    let volumetric_ok = closest_pair(&sg.g0).is_some_and(|(d0, _, _)| d0 >= min_sep * 0.999);
    let k = min_sep / d.max(1e-12);
    #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let estimate = ((n as f64) / k.powi(i32::from(dim))).floor().clamp(1.0, n.saturating_sub(1).max(1) as f64) as usize;
    let weight = if volumetric_ok {
        primary.and_then(|v| v.weight).map(|w| {
            format!(
                "; the volumetric goals are far enough apart, so a larger viewpoint weight (now {}) also helps",
                fmt(w)
            )
        })
    } else {
        None
    };
    let q = FitQuery {
        span: actor.map(|a| a.span).unwrap_or_default(),
        estimate,
        // Rounded up: a factor rounded to the nearest could fall short.
        scale: (d > 0.0).then(|| (k * 100.0 - 1e-9).ceil() / 100.0),
        weight: weight.unwrap_or_default(),
        checked: None,
    };
    let before = errors.len();
    let (help, suggestions) = too_small_help(&q, Fit::Estimate(q.estimate));
    push_once(
        errors,
        GoalError::TooSmall {
            what: actor.map_or_else(|| "the frame".into(), what),
            vehicles: n,
            time: fmt(f.time),
            spacing: fmt(d),
            needed: fmt(min_sep),
            span: q.span,
            help: Some(help),
            suggestions,
        },
    );
    if errors.len() > before {
        queries.push(q);
    }
}

/// What the search for the count that fits a shape needs.
struct FitQuery {
    /// The placement found too small.
    span: Span,
    /// The count the spacing predicts (`n / k^dim`), where the search
    /// starts.
    estimate: usize,
    /// The scale factor that brings the closest goals to the separation,
    /// rounded up (`None`: two goals coincide).
    scale: Option<f64>,
    /// The help's note on the viewpoint's weight, if any.
    weight: String,
    /// The scale, once the goals pass checked it.
    checked: Option<f64>,
}

/// How many vehicles fit, as far as the search found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fit {
    /// Not searched (yet, or the show is beyond the search's budget): the
    /// spacing's estimate, unchecked.
    Estimate(usize),
    /// `using N` on the keyframe, checked by the pass itself: that show's
    /// goals keep the separation at this placement.
    Checked {
        /// The count.
        count: usize,
        /// The keyframe's head.
        head: Span,
        /// Its `using` value, if written.
        using: Option<Span>,
    },
}

/// The help and suggestions of a shape too small: the scale (the
/// machine-applicable edit), and `using N` where the pass checked it (the
/// alternative edit, maybe-incorrect: fewer vehicles draw the keyframe).
fn too_small_help(q: &FitQuery, fit: Fit) -> (String, Vec<crate::diag::Suggestion>) {
    use crate::diag::{Anchor, Applicability, Suggestion};
    let vehicles = |m: usize| if m == 1 { "1 vehicle".to_string() } else { format!("{m} vehicles") };
    let fewer = match fit {
        Fit::Checked { count, .. } => format!(
            "draw it with at most {} (`using {count}`, the alternative edit: the goals pass checked that {count} fit)",
            vehicles(count)
        ),
        Fit::Estimate(m) => format!("draw it with fewer vehicles (about {m}, not checked)"),
    };
    let checked = if q.checked.is_some() {
        "the suggested edit, checked by the goals pass over the keyframe's hold and the move out of it"
    } else {
        "not checked: the goals pass could not confirm a factor for the keyframe's hold and the move out of it"
    };
    let mut help = match q.scale {
        None => format!("two goals coincide: {fewer}, or make the shape larger"),
        Some(k) => format!(
            "scale the shape by {k:.2} ({checked}; a larger shape has longer moves, which the later passes check: they may then need more time or fail the simulation's tracking), or {fewer}"
        ),
    };
    help.push_str(&q.weight);
    let mut out = vec![];
    if let Some(k) = q.scale {
        let mut s = Suggestion::insert(q.span, Anchor::BeforeLastAt, format!("scale {k:.2} "));
        if q.checked.is_none() {
            s.applicability = Applicability::MaybeIncorrect;
        }
        out.push(s);
    }
    if let Fit::Checked { count, head, using } = fit {
        let mut s = match using {
            Some(u) => Suggestion::replace(u, count.to_string()),
            None => Suggestion::insert(head, Anchor::AfterKeyframeName, format!(" using {count}")),
        };
        s.applicability = Applicability::MaybeIncorrect;
        out.push(s);
    }
    (help, out)
}

/// The most probes of the search for the count that fits: a bisection
/// between 1 and the vehicles drawing the shape, started at the spacing's
/// estimate (12 probes settle 4,096 counts).
const MAX_FIT_PROBES: usize = 12;

/// The most work one probe may do, in vehicles × frames that run k-means
/// (a keyframe's first frame and every frame of a move; a hold repeats its
/// first frame's goals): a probe reruns the goals pass over the frames up to
/// the end of the keyframe's move out, so the searches cost at most
/// [`MAX_FIT_PROBES`] + [`MAX_SCALE_PROBES`] such passes for each shape
/// too small. 5,000 is a 12 s move of 28 vehicles at 10 Hz, or 5 frames of
/// 1,000; beyond it the help gives the spacing's estimate, unchecked, and
/// the scale unchecked (the old k-means search for the count, 10 fresh
/// k-means of 1,000 goals, took minutes on such a show).
const MAX_FIT_WORK: usize = 5_000;

/// The keyframe whose placement `span` is, and the show cut after the end
/// of that keyframe's frames (its hold and the move out of it) for the
/// trial runs of the searches; `None` when no keyframe holds the placement
/// or the trial is beyond [`MAX_FIT_WORK`].
fn trial_show(show: &ir::Show, span: Span) -> Option<(usize, ir::Show)> {
    let k = keyframe_of(show, span)?;
    let keep = |f: &&ir::Frame| f.keyframe <= k;
    let frames: Vec<ir::Frame> = show.timeline.frames.iter().take_while(keep).cloned().collect();
    let work: usize = frames
        .iter()
        .enumerate()
        .filter(|(i, f)| {
            let prev = i.checked_sub(1).and_then(|j| frames.get(j));
            f.toward.is_some() || prev.is_none_or(|p| p.keyframe != f.keyframe || p.toward.is_some())
        })
        .map(|(_, f)| f.vehicles)
        .sum();
    (work <= MAX_FIT_WORK)
        .then(|| (k, ir::Show { timeline: ir::Timeline { frames, ..show.timeline.clone() }, ..show.clone() }))
}

/// The keyframe that holds the placement `span`.
fn keyframe_of(show: &ir::Show, span: Span) -> Option<usize> {
    show.timeline.keyframes.iter().position(|kf| kf.actors.iter().any(|a| a.span == span))
}

/// `using m` on keyframe `k`: its count and its frames', as the timeline
/// sets them (a move uses the larger of its two keyframes' counts).
fn set_using(show: &mut ir::Show, k: usize, m: usize) {
    let Some(kf) = show.timeline.keyframes.get_mut(k) else { return };
    kf.vehicles = m;
    let counts: Vec<usize> = show.timeline.keyframes.iter().map(|kf| kf.vehicles).collect();
    let count = |i: usize| counts.get(i).copied().unwrap_or(0);
    for f in &mut show.timeline.frames {
        f.vehicles = match f.toward {
            Some(b) => count(f.keyframe).max(count(b)),
            None => count(f.keyframe),
        };
    }
}

/// Whether the goals pass, run on `trial`, finds the placement `span` (and
/// every one of `also`) far enough apart.
fn passes_at(trial: &ir::Show, progress: &crate::progress::Progress, span: Span, also: &[Span]) -> bool {
    let (o, _) = run_pass(trial, progress, &mut |_, _| {});
    !o.errors.iter().any(|e| match e {
        GoalError::TooSmall { span: s, .. } | GoalError::TooFewPoints { span: s, .. } => *s == span || also.contains(s),
        GoalError::File { .. } => true,
    })
}

/// `shape` with `scale k` written before its last top-level `at` (what the
/// suggested edit does): the outermost translation's shape scaled about
/// its own origin; `None` when it has no translation.
fn scaled_before_at(shape: &Shape, k: f64) -> Option<Shape> {
    Some(match shape {
        Shape::Translate { offset, shape } => Shape::Translate {
            offset: *offset,
            shape: Box::new(Shape::Scale { factors: [k; 3], shape: shape.clone() }),
        },
        Shape::Rotate { angles, shape } => {
            Shape::Rotate { angles: *angles, shape: Box::new(scaled_before_at(shape, k)?) }
        }
        Shape::Scale { factors, shape } => {
            Shape::Scale { factors: *factors, shape: Box::new(scaled_before_at(shape, k)?) }
        }
        Shape::Colour { rgb, shape } => Shape::Colour { rgb: *rgb, shape: Box::new(scaled_before_at(shape, k)?) },
        Shape::Dark(shape) => Shape::Dark(Box::new(scaled_before_at(shape, k)?)),
        _ => return None,
    })
}

/// The most probes of the search for a scale that fits: from the factor
/// that brings the closest goals to the separation, 3 % more each time
/// (six probes reach 1.19 × the first).
const MAX_SCALE_PROBES: usize = 6;

/// The scale the suggested edit writes, checked by the goals pass on the
/// same settings and seed: the keyframe's frames, its hold and the move out
/// of it, as the show with the edit lowers them ([`scaled_scene`]), the
/// first factor of at most [`MAX_SCALE_PROBES`] whose goals keep the
/// separation at this placement and bring no other placement of those
/// frames too close (`flagged`: the placements the pass found too small as
/// written, which their own searches fix). A sampled shape is not exactly
/// its scaled copy, and the goals start from the previous keyframe's and
/// follow the viewpoint: the first factor can fall a centimetre short.
/// `None`: not checked (no keyframe, beyond the budget, a move whose
/// lowering the IR cannot tell, or no probe passed).
fn scale_that_fits(
    show: &ir::Show,
    progress: &crate::progress::Progress,
    q: &FitQuery,
    first: f64,
    flagged: &[Span],
) -> Option<f64> {
    let (k, mut trial) = trial_show(show, q.span)?;
    let original: Vec<ir::Frame> = trial.timeline.frames.clone();
    let mut factor = first;
    for _ in 0..MAX_SCALE_PROBES {
        for (f, o) in trial.timeline.frames.iter_mut().zip(&original) {
            if f.keyframe == k {
                f.scene = scaled_scene(o, &show.timeline.keyframes, q.span, factor)?;
            }
        }
        let (o, _) = run_pass(&trial, progress, &mut |_, _| {});
        let clear = !o.errors.iter().any(|e| match e {
            GoalError::TooSmall { span: s, .. } | GoalError::TooFewPoints { span: s, .. } => {
                *s == q.span || !flagged.contains(s)
            }
            GoalError::File { .. } => true,
        });
        if clear {
            return Some(factor);
        }
        factor = (factor * 103.0 - 1e-9).ceil() / 100.0;
    }
    None
}

/// The scene of frame `f` (of the keyframe holding the placement `span`:
/// its hold or its move out) in the show with `scale factor` written before
/// the placement's last `at`, as lowering makes it. The hold shows the
/// scaled shape. A move blends each shape with its namesake in the next
/// keyframe where their structures match (`lower::interp::lerp_shape`),
/// else it is a morph between the two keyframes: the scale written on one
/// side turns a blended move into a morph, and can turn a morph into a
/// blend (the next keyframe's shape scaled there too). `None` when the IR
/// cannot tell which lowering gives (two different primitives, which
/// lowering may blend by their parameters) or the shape has no `at`.
fn scaled_scene(f: &ir::Frame, kfs: &[ir::Keyframe], span: Span, factor: f64) -> Option<Scene> {
    let scaled = |actors: &[Actor]| -> Option<Vec<Actor>> {
        actors
            .iter()
            .map(|a| {
                if a.span == span {
                    Some(Actor { shape: scaled_before_at(&a.shape, factor)?, ..a.clone() })
                } else {
                    Some(a.clone())
                }
            })
            .collect()
    };
    let Some(b) = f.toward else {
        return match &f.scene {
            Scene::Actors(actors) => Some(Scene::Actors(scaled(actors)?)),
            Scene::Morph { .. } => None,
        };
    };
    let (kf, next) = (kfs.get(f.keyframe)?, kfs.get(b)?);
    let alpha = kf.move_alpha(next, f.time);
    let from = scaled(&kf.actors)?;
    let morph = Scene::Morph { from: from.clone(), to: next.actors.clone(), alpha };
    let namesake = |a: &Actor| next.actors.iter().find(|b| b.name == a.name);
    if from.len() != next.actors.len() || from.iter().any(|a| namesake(a).is_none()) {
        return Some(morph);
    }
    let mut actors = Vec::with_capacity(from.len());
    let mut unknown = false;
    for a in &from {
        let original = match &f.scene {
            Scene::Actors(o) if a.span != span => o.iter().find(|x| x.span == a.span),
            _ => None,
        };
        if let Some(o) = original {
            // Not edited, and blended as written: the same blend.
            actors.push(o.clone());
            continue;
        }
        match blend_ir(&a.shape, &namesake(a)?.shape, alpha) {
            Blend::Shape(shape) => actors.push(Actor { shape, ..a.clone() }),
            Blend::Morph => return Some(morph),
            Blend::Unknown => unknown = true,
        }
    }
    (!unknown).then_some(Scene::Actors(actors))
}

/// What lowering makes of two keyframes' shapes at a point of the move
/// between them, as far as their IR tells.
enum Blend {
    /// They blend into this shape.
    Shape(Shape),
    /// Their structures differ: the move is a morph.
    Morph,
    /// Two different primitives (or files): lowering may blend their
    /// parameters or not.
    Unknown,
}

/// [`Blend`] of `a` and `b` at `t`, wrapper by wrapper as
/// `lower::interp::lerp_shape` blends them (a shape of the show's own
/// `shape` definitions is taken as its body).
fn blend_ir(a: &Shape, b: &Shape, t: f64) -> Blend {
    use crate::lower::interp::lerp3;
    if a == b {
        return Blend::Shape(a.clone());
    }
    let inner = |x: &Shape, y: &Shape, wrap: &dyn Fn(Box<Shape>) -> Shape| match blend_ir(x, y, t) {
        Blend::Shape(s) => Blend::Shape(wrap(Box::new(s))),
        other => other,
    };
    match (a, b) {
        (Shape::Translate { offset: o, shape: x }, Shape::Translate { offset: p, shape: y }) => {
            inner(x, y, &|s| Shape::Translate { offset: lerp3(*o, *p, t), shape: s })
        }
        (Shape::Rotate { angles: o, shape: x }, Shape::Rotate { angles: p, shape: y }) => {
            inner(x, y, &|s| Shape::Rotate { angles: lerp3(*o, *p, t), shape: s })
        }
        (Shape::Scale { factors: o, shape: x }, Shape::Scale { factors: p, shape: y }) => {
            inner(x, y, &|s| Shape::Scale { factors: lerp3(*o, *p, t), shape: s })
        }
        (Shape::Colour { rgb: o, shape: x }, Shape::Colour { rgb: p, shape: y }) => {
            inner(x, y, &|s| Shape::Colour { rgb: Rgb(lerp3(o.0, p.0, t)), shape: s })
        }
        (Shape::Dark(x), Shape::Dark(y)) => inner(x, y, &Shape::Dark),
        (Shape::Union(x), Shape::Union(y)) if x.len() == y.len() => {
            let mut parts = Vec::with_capacity(x.len());
            let mut unknown = false;
            for (p, q) in x.iter().zip(y) {
                match blend_ir(p, q, t) {
                    Blend::Shape(s) => parts.push(s),
                    Blend::Morph => return Blend::Morph,
                    Blend::Unknown => unknown = true,
                }
            }
            if unknown { Blend::Unknown } else { Blend::Shape(Shape::Union(parts)) }
        }
        (x, y) if is_wrapper(x) || is_wrapper(y) => Blend::Morph,
        _ => Blend::Unknown,
    }
}

/// Whether `s` is a transform, a colour, darkness or a union (what
/// lowering blends part by part), not a primitive or a file.
fn is_wrapper(s: &Shape) -> bool {
    matches!(
        s,
        Shape::Translate { .. }
            | Shape::Rotate { .. }
            | Shape::Scale { .. }
            | Shape::Colour { .. }
            | Shape::Dark(_)
            | Shape::Union(_)
    )
}

/// How many vehicles the keyframe of the placement `q.span` can use so
/// that the goals pass, on the same settings and seed, finds the
/// placement's goals far enough apart: the pass rerun on the show with
/// that keyframe's `using` changed (the frames up to the end of its move
/// out: later frames do not change earlier goals), the largest count found
/// by bisection within [`MAX_FIT_PROBES`] probes. `show` carries the counts
/// found for the placements before (`settled`), which must stay apart too.
fn count_that_fits(show: &ir::Show, progress: &crate::progress::Progress, q: &FitQuery, settled: &[Span]) -> Fit {
    let unchecked = Fit::Estimate(q.estimate);
    let kfs = &show.timeline.keyframes;
    let Some((k, mut trial)) = trial_show(show, q.span) else { return unchecked };
    if kfs[k].vehicles < 2 {
        return unchecked;
    }
    let mut fits = |m: usize| {
        set_using(&mut trial, k, m);
        passes_at(&trial, progress, q.span, settled)
    };
    // `lo` fits (once probed), `hi` does not.
    let (mut lo, mut hi) = (0usize, kfs[k].vehicles);
    let mut probe = q.estimate.clamp(1, hi - 1);
    for _ in 0..MAX_FIT_PROBES {
        if fits(probe) {
            lo = probe;
        } else {
            hi = probe;
        }
        if hi - lo <= 1 || hi <= 1 {
            break;
        }
        probe = if lo == 0 { (hi / 2).max(1) } else { lo + (hi - lo) / 2 };
    }
    if lo == 0 {
        return unchecked;
    }
    Fit::Checked { count: lo, head: kfs[k].span, using: kfs[k].using_span }
}

fn fmt(x: f64) -> String {
    let s = format!("{x:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// Colours and lights of goals from their parts (a dark frame is unlit).
fn lights(sg: &SceneGoals, dark: bool) -> (Vec<Rgb>, Vec<bool>) {
    sg.part
        .iter()
        .map(|&p| {
            let part = sg.set.parts.get(p as usize);
            (part.map_or(sample::DEFAULT_RGB, |q| q.rgb), !dark && part.is_none_or(|q| q.lit))
        })
        .unzip()
}

/// The frame goals of a scene that repeats an earlier keyframe of `known`
/// (its goals, in this frame's lights); `None` for any other scene.
fn repeated(sg: &SceneGoals, f: &ir::Frame, known: &[Option<(SceneGoals, FrameGoals)>]) -> Option<FrameGoals> {
    sg.repeats.and_then(|k| known.get(k)?.as_ref()).map(|(_, kg)| relabel(kg, f, sg))
}

/// The goals of `prev` — the previous frame's for a frame that shows the
/// same shapes, an earlier keyframe's for one that repeats its points —
/// in this frame's colours and lights.
fn relabel(prev: &FrameGoals, f: &ir::Frame, sg: &SceneGoals) -> FrameGoals {
    let (colours, lit) = lights(sg, f.dark);
    FrameGoals {
        frame: f.index,
        time: f.time,
        colours,
        lit,
        start: sg.start,
        kmeans_iterations: 0,
        viewpoint_iterations: 0,
        ..prev.clone()
    }
}

/// A frame's goals from its scene's: optimised for the primary viewpoint,
/// with their coverage costs. `in_move` is a frame inside a move (between
/// two keyframes), whose viewpoint optimisation runs at most
/// [`MOVE_VIEW_ITERATIONS`] iterations.
fn finish(
    f: &ir::Frame,
    sg: &SceneGoals,
    primary: Option<&ir::Viewpoint>,
    views: &[ir::Viewpoint],
    s: &Settings,
    in_move: bool,
) -> FrameGoals {
    let points = &sg.set.points;
    let plane = primary.and_then(|v| ViewPlane::new(points, v.position));
    let mut positions = sg.g0.clone();
    let mut viewpoint_iterations = 0;
    let mut blend = None;
    let mut closest = None;
    let mut view_assign = None;
    if let (Some(v), Some(plane)) = (primary, plane.as_ref()) {
        if let Some(c_hat) = v.weight {
            let stop = if in_move {
                Stop { max_iterations: s.stop.max_iterations.min(MOVE_VIEW_ITERATIONS), ..s.stop }
            } else {
                s.stop
            };
            let o = viewpoint::optimise(points, &sg.g0, sg.view_init.as_deref(), plane, c_hat, stop);
            viewpoint_iterations = o.clustering.iterations;
            view_assign = Some(o.clustering.assign);
            let (safe, lambda, pair) = keep_apart(&sg.g0, &o.goals, s.min_separation);
            positions = safe;
            blend = Some(lambda);
            closest = Some(pair);
        }
    }
    let closest = closest.unwrap_or_else(|| closest_pair(&positions));
    // The costs' nearest-goal searches start from the assignments known:
    // the volumetric one, and the primary viewpoint's in its plane.
    let hint3 = Some(sg.assign.as_slice());
    let view_costs: Vec<ViewCost> = views
        .iter()
        .enumerate()
        .filter_map(|(i, v)| {
            let hint = if i == 0 { view_assign.as_deref().or(hint3) } else { hint3 };
            ViewPlane::new(points, v.position).map(|pl| ViewCost {
                viewpoint: v.name.clone(),
                cost_2d: viewpoint::cost_2d_from(points, &positions, &pl, hint),
            })
        })
        .collect();
    // Without a viewpoint optimisation the goals are the volumetric ones,
    // and so are their costs: computed once.
    let optimised = positions != sg.g0;
    let volumetric_3d = viewpoint::cost_3d_from(points, &sg.g0, hint3);
    let volumetric_2d = match (optimised, view_costs.first()) {
        (false, Some(primary)) => plane.as_ref().map(|_| primary.cost_2d),
        _ => plane.as_ref().map(|pl| viewpoint::cost_2d_from(points, &sg.g0, pl, hint3)),
    };
    let coverage = Coverage {
        cost_3d: Some(if optimised { viewpoint::cost_3d_from(points, &positions, hint3) } else { volumetric_3d }),
        cost_2d: view_costs.first().map(|v| v.cost_2d),
        cost_3d_volumetric: Some(volumetric_3d),
        cost_2d_volumetric: volumetric_2d,
        views: view_costs,
    };
    let (colours, lit) = lights(sg, f.dark);
    FrameGoals {
        frame: f.index,
        time: f.time,
        positions,
        colours,
        lit,
        points: points.len(),
        start: sg.start,
        kmeans_iterations: sg.iterations,
        viewpoint_iterations,
        viewpoint_blend: blend,
        min_spacing: closest.map(|(d, _, _)| d),
        closest: closest.map(|(_, i, _)| i),
        coverage,
    }
}

/// The viewpoint's goals, pulled back toward the volumetric goals as far as
/// needed to keep them the fleet's separation apart: `g0 + λ·(opt − g0)`
/// with the largest λ in [0, 1] (to 1/256) that does. Moving goals in the
/// image plane and back to their depth can bring two goals closer in 3-D
/// than the volumetric coverage had them; a show must not fly them so.
/// When G0 itself is too dense, λ = 1 (the check reports the shape).
fn keep_apart(g0: &[[f64; 3]], opt: &[[f64; 3]], min_sep: f64) -> (Vec<[f64; 3]>, f64, Option<Pair>) {
    let at = |l: f64| -> Vec<[f64; 3]> {
        g0.iter()
            .zip(opt)
            .map(|(a, b)| [a[0] + l * (b[0] - a[0]), a[1] + l * (b[1] - a[1]), a[2] + l * (b[2] - a[2])])
            .collect()
    };
    let apart = |pair: &Option<Pair>| pair.is_none_or(|(d, _, _)| d >= min_sep);
    let full = closest_pair(opt);
    if apart(&full) {
        return (opt.to_vec(), 1.0, full);
    }
    let start = closest_pair(g0);
    if !apart(&start) {
        return (opt.to_vec(), 1.0, full);
    }
    // Bisection on λ; `best` is the last blend found apart, with its pair.
    let (mut lo, mut hi) = (0.0, 1.0);
    let mut best = (g0.to_vec(), start);
    for _ in 0..8 {
        let mid = f64::midpoint(lo, hi);
        let g = at(mid);
        let pair = closest_pair(&g);
        if apart(&pair) {
            lo = mid;
            best = (g, pair);
        } else {
            hi = mid;
        }
    }
    (best.0, lo, best.1)
}

/// A morph frame: each goal between its place in the earlier keyframe and
/// its place in the later one (the later goals were warm-started from the
/// earlier, so goal i of one becomes goal i of the other). Where the two
/// keyframes use different numbers of vehicles, the goals only one of them
/// has stay where that keyframe has them, unlit: those vehicles are spare
/// in the other keyframe, and the assignment pass takes them to their place.
fn morph(f: &ir::Frame, a: &FrameGoals, b: &FrameGoals, alpha: f64) -> FrameGoals {
    let lerp = |p: &[f64; 3], q: &[f64; 3]| {
        [p[0] + (q[0] - p[0]) * alpha, p[1] + (q[1] - p[1]) * alpha, p[2] + (q[2] - p[2]) * alpha]
    };
    let common = a.positions.len().min(b.positions.len());
    let mut positions: Vec<[f64; 3]> = a.positions.iter().zip(&b.positions).map(|(p, q)| lerp(p, q)).collect();
    let mut colours: Vec<Rgb> = a.colours.iter().zip(&b.colours).map(|(p, q)| Rgb(lerp(&p.0, &q.0))).collect();
    let mut lit: Vec<bool> =
        a.lit.iter().zip(&b.lit).map(|(x, y)| !f.dark && if alpha < 0.5 { *x } else { *y }).collect();
    let longer = if a.positions.len() > common { a } else { b };
    positions.extend_from_slice(&longer.positions[common..]);
    colours.extend_from_slice(&longer.colours[common..]);
    lit.extend(std::iter::repeat_n(false, longer.positions.len() - common));
    FrameGoals {
        frame: f.index,
        time: f.time,
        positions,
        colours,
        lit,
        points: 0,
        start: Start::Morph,
        kmeans_iterations: 0,
        viewpoint_iterations: 0,
        viewpoint_blend: None,
        min_spacing: None,
        closest: None,
        coverage: Coverage {
            cost_3d: None,
            cost_2d: None,
            cost_3d_volumetric: None,
            cost_2d_volumetric: None,
            views: vec![],
        },
    }
}

/// `goals.json`: the pass's result with a schema version.
///
/// # Errors
/// Serialisation failed (not expected for finite data).
pub fn to_json(goals: &Goals) -> Result<String, String> {
    #[derive(Serialize)]
    struct File<'a> {
        schema_version: u32,
        #[serde(flatten)]
        goals: &'a Goals,
    }
    serde_json::to_string_pretty(&File { schema_version: 1, goals }).map(|s| s + "\n").map_err(|e| e.to_string())
}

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
    let plane = ViewPlane::new(&set.points, v.position)?;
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
