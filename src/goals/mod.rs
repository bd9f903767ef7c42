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
pub mod area;
mod error;
mod fit;
mod frame;
pub mod kmeans;
mod moved;
pub mod sample;
mod scale;
mod scene;
mod study;
pub mod viewpoint;

use std::sync::Arc;

pub use error::GoalError;
use fit::{Fit, FitQuery, MAX_FIT_PROBES, check_fits, count_that_fits, keyframe_of, set_using, too_small_help};
use frame::{finish, morph, relabel, repeated};
use kmeans::Stop;
use sample::{FileCache, PointSet};
use scale::{MAX_SCALE_PROBES, scale_that_fits};
use scene::{follow, permute, scene_goals};
pub use study::{Study, StudyRow, study};

use crate::ir::{self, Actor, Rgb, Scene};
use crate::source::Span;

/// The goals and viewpoint pass ([`generate`]), in the stages' shape.
pub struct GoalsPass;

impl crate::stage::Pass for GoalsPass {
    const STAGE: crate::stage::Stage = crate::stage::Stage::Goals;
    type Input<'a> = ir::Show;
    type Output = Goals;

    fn run(show: &ir::Show, progress: &crate::progress::Progress) -> crate::stage::StageOutput<Goals> {
        crate::stage::StageOutput::from(generate(show, progress)).unless_cancelled(Self::STAGE, progress)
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

/// The 2-D coverage cost for one viewpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewCost {
    /// The viewpoint's name.
    pub viewpoint: String,
    /// Eq. (16) of the projected points and goals, m²; for an audience
    /// area, the mean over its seats.
    pub cost_2d: f64,
    /// For an audience area, its seats' figures (best, median, worst and
    /// mean seat) at a keyframe or a hold; none for a point viewpoint, and
    /// in a move's frames (whose `cost_2d` is then the weighted mean over
    /// the optimisation's seats).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seats: Option<area::SeatCosts>,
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
    /// Where the colours and lights come from, so that they can be found
    /// again for an IR that differs only in its colour values
    /// ([`recolour`]). Kept by the pass cache; not written to `goals.json`.
    #[serde(default)]
    pub source: LightSource,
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
    /// One goal of the closest pair (kept by the pass cache, for a run
    /// resumed from a [`Snapshot`]; not written to `goals.json`).
    #[serde(default)]
    closest: Option<usize>,
    /// Coverage costs.
    pub coverage: Coverage,
}

/// How a scene's goals are lit: goal i as part `part[i]` of the scene's
/// point set (leaf `part[i]` of its shapes, [`sample::part_lights`]).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PartLights {
    /// Each goal's part.
    pub part: Vec<u32>,
    /// Whether the frame they were lit in is dark (every goal unlit).
    pub dark: bool,
}

/// Where a frame's colours and lights come from. Only the colour values
/// are read from the IR again; everything else here is decided without
/// them, so goals computed for one IR are lit for another that differs
/// only in its colours by [`recolour`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LightSource {
    /// The parts of the frame's own scene (its actors).
    Parts(PartLights),
    /// A morph frame: goal i between goal i of the earlier keyframe's
    /// goals, lit as `from` (parts of the morph's `from` actors), and goal
    /// i of the later one's, lit as `to` (parts of its `to` actors).
    Morph {
        /// How the earlier keyframe's goals were lit.
        from: PartLights,
        /// How the later keyframe's goals were lit.
        to: PartLights,
    },
}

impl Default for LightSource {
    fn default() -> Self {
        LightSource::Parts(PartLights::default())
    }
}

impl LightSource {
    /// The parts of a scene's goals (empty for a morph's, which no scene
    /// lights by).
    fn parts(&self) -> PartLights {
        match self {
            LightSource::Parts(p) => p.clone(),
            LightSource::Morph { .. } => PartLights::default(),
        }
    }
}

/// Sets every frame's `colours` and `lit` as the goals pass sets them for
/// `ir`, given `goals` computed by the pass for an IR that differs from
/// `ir` only in its colour values (the goals' positions never depend on
/// them). The pass itself lights every frame through the same functions,
/// so the result is the pass's own for `ir`. A frame that `ir` does not
/// have, or whose scene is of another kind, is left as it is.
pub fn recolour(ir: &ir::Show, goals: &mut Goals) {
    let frames = &ir.timeline.frames;
    for fg in &mut goals.frames {
        let f = match frames.get(fg.frame) {
            Some(f) if f.index == fg.frame => Some(f),
            _ => frames.iter().find(|f| f.index == fg.frame),
        };
        if let Some((colours, lit)) = f.and_then(|f| frame::frame_lights(&fg.source, &f.scene, f.dark)) {
            fg.colours = colours;
            fg.lit = lit;
        }
    }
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
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    /// Each point's goal in the primary viewpoint's image at the last frame
    /// optimised for it with these points (moved with them): where the next
    /// optimisation's first assignment starts looking. A hint only, never
    /// the result; not kept in a snapshot.
    #[serde(skip)]
    view_assign: Option<Arc<Vec<u32>>>,
    /// The earlier keyframe whose goals these are ([`Start::Repeat`]).
    repeats: Option<usize>,
}

/// Options of the pass (from the IR's sampling settings).
struct Settings<'a> {
    /// Looked at for cancellation inside a frame's k-means and viewpoint
    /// iterations.
    progress: &'a crate::progress::Progress,
    target: usize,
    pitch: f64,
    stop: Stop,
    seed: u64,
    min_separation: f64,
    /// Seconds spent drawing the shapes' points so far (the sample pass).
    sample_seconds: std::cell::Cell<f64>,
    /// Per viewpoint, its seats if it is an area.
    areas: Vec<Option<AreaSeats>>,
}

/// An audience area's seats: all of them (for the figures) and those the
/// optimisation looks through, with their weights.
struct AreaSeats {
    /// Every seat's eye.
    all: Vec<[f64; 3]>,
    /// The optimisation's seats and weights.
    chosen: Vec<([f64; 3], f64)>,
    /// Those of a frame inside a move, fewer.
    in_move: Vec<([f64; 3], f64)>,
}

impl AreaSeats {
    fn of(v: &ir::Viewpoint) -> Option<AreaSeats> {
        let all = v.area.as_ref()?.seats();
        let chosen = area::optimisation_seats(&all, area::OPTIMISATION_SEATS);
        let in_move = area::optimisation_seats(&all, area::MOVE_SEATS);
        Some(AreaSeats { all, chosen, in_move })
    }

    /// The seats the optimisation of a frame looks through: fewer inside
    /// a move.
    fn optimised(&self, in_move: bool) -> &[([f64; 3], f64)] {
        if in_move { &self.in_move } else { &self.chosen }
    }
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
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    generate_from(show, progress, visit, None, None)
}

/// [`generate`], the frame loop resumed from `resume` (a [`Snapshot`] of
/// this show's loop, or of one whose frames before it read the same:
/// [`prefix_reads`]) instead of the first frame, and `keep` handed the
/// loop's state at every [`prefix_boundaries`] frame it reaches, before
/// the frame (never once the run is cancelled). The result is the
/// pass's own for `show`, bit for bit: the loop's state before a frame is
/// a function of what the frames before it read, and nothing else.
pub fn generate_resumed(
    show: &ir::Show,
    progress: &crate::progress::Progress,
    resume: Option<Snapshot>,
    keep: &mut dyn FnMut(&Snapshot),
) -> Outcome {
    generate_from(show, progress, &mut |_, _| {}, resume, Some(keep))
}

fn generate_from(
    show: &ir::Show,
    progress: &crate::progress::Progress,
    visit: &mut dyn FnMut(&FrameGoals, &PointSet),
    resume: Option<Snapshot>,
    keep: Option<&mut dyn FnMut(&Snapshot)>,
) -> Outcome {
    let (mut out, mut queries) = run_pass(show, progress, visit, resume, keep);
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
                GoalError::File { .. } | GoalError::OutOfView { .. } => None,
            })
            .collect();
        for q in &mut queries {
            if progress.is_cancelled() {
                break;
            }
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

/// The frame loop's state before one of its frames: the goals and
/// problems of the frames before it, the scene the next frame starts
/// from, each keyframe's goals so far (for the repeats and morphs), the
/// morph in progress and what the viewpoints saw. The frames before a
/// [`prefix_boundaries`] frame read only the show's settings, their own
/// frames and the vehicle counts of their keyframes ([`prefix_reads`]), so
/// the state there is the same for every show that agrees on those: the
/// pass cache keeps it, and [`generate_resumed`] goes on from it. The
/// assets are not in it: the frames name them by hash, and a resumed run
/// looks them up in its own show's store.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Snapshot {
    /// The frame it is the state before (an index of the timeline's frames).
    next: usize,
    last: Option<Finished>,
    at_keyframe: Vec<Option<(SceneGoals, FrameGoals)>>,
    ends: Option<((usize, usize), FrameGoals, FrameGoals)>,
    frames: Vec<FrameGoals>,
    errors: Vec<GoalError>,
    queries: Vec<FitQuery>,
    watch: viewpoint::Watch,
}

impl Snapshot {
    /// The frame it is the state before.
    #[must_use]
    pub fn at(&self) -> usize {
        self.next
    }
}

/// Whether frame `j` starts a keyframe's hold or a move (its keyframe or
/// the keyframe it moves toward is not the previous frame's): every frame
/// before it is then computed without a later keyframe's shapes (a move
/// toward keyframe b is made from b's, a morph's first frame solves b).
fn is_boundary(frames: &[ir::Frame], j: usize) -> bool {
    match (j.checked_sub(1).and_then(|i| frames.get(i)), frames.get(j)) {
        (Some(a), Some(b)) => (a.keyframe, a.toward) != (b.keyframe, b.toward),
        _ => false,
    }
}

/// The frames a snapshot may be taken before, in order: the first frame of
/// every keyframe's hold and of every move but the show's first. An edit
/// of keyframe k leaves the state before the move toward it unchanged.
#[must_use]
pub fn prefix_boundaries(show: &ir::Show) -> Vec<usize> {
    let frames = &show.timeline.frames;
    (1..frames.len()).filter(|&j| is_boundary(frames, j)).collect()
}

/// What every frame of the loop reads of the show besides its own frame:
/// the sampling settings, the fleet's vehicle, the viewpoints.
#[derive(Serialize)]
pub struct PrefixHead<'a> {
    sampling: &'a ir::Sampling,
    vehicle: &'a ir::Vehicle,
    viewpoints: &'a [ir::Viewpoint],
}

/// What frame j of the loop reads besides the [`PrefixHead`]: the frame
/// (its scene, with the assets by hash), and the vehicle counts of its
/// keyframe and of the one it moves toward (a morph's two formations).
#[derive(Serialize)]
pub struct PrefixFrame<'a> {
    frame: &'a ir::Frame,
    vehicles: Option<usize>,
    toward: Option<usize>,
}

/// Exactly what the loop reads before each frame: the state before frame
/// j (a [`Snapshot`]) is a function of the head and the first j frames'
/// reads, nothing else of the show.
#[must_use]
pub fn prefix_reads(show: &ir::Show) -> (PrefixHead<'_>, Vec<PrefixFrame<'_>>) {
    let kfs = &show.timeline.keyframes;
    let head = PrefixHead { sampling: &show.sampling, vehicle: &show.fleet.vehicle, viewpoints: &show.viewpoints };
    let frames = show
        .timeline
        .frames
        .iter()
        .map(|f| PrefixFrame {
            frame: f,
            vehicles: kfs.get(f.keyframe).map(|k| k.vehicles),
            toward: f.toward.and_then(|k| kfs.get(k)).map(|k| k.vehicles),
        })
        .collect();
    (head, frames)
}

/// A frame's point set and goals, and what each viewpoint saw of them
/// ([`viewpoint::Watch::look`]).
type Looked = (Arc<PointSet>, Vec<[f64; 3]>, Vec<Option<(f64, usize)>>);

/// The pass itself, without the search for how many vehicles fit: the
/// outcome, and one query per shape found too small. From `resume`'s
/// frame on when given (its goals lit again for `show`, whose colours the
/// snapshot's key leaves out), `keep` handed the state at each boundary
/// after it.
fn run_pass(
    show: &ir::Show,
    progress: &crate::progress::Progress,
    visit: &mut dyn FnMut(&FrameGoals, &PointSet),
    resume: Option<Snapshot>,
    mut keep: Option<&mut dyn FnMut(&Snapshot)>,
) -> (Outcome, Vec<FitQuery>) {
    let started = std::time::Instant::now();
    let mut viewpoint_seconds = 0.0;
    let vehicle = &show.fleet.vehicle;
    let s = Settings {
        progress,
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
        areas: show.viewpoints.iter().map(AreaSeats::of).collect(),
    };
    let primary = show.viewpoints.first();
    let kfs = &show.timeline.keyframes;
    let mut files = FileCache::with_assets(show.assets.clone());
    let resumed = resume.is_some();
    let mut st = resume.unwrap_or_else(|| Snapshot {
        next: 0,
        last: None,
        // Each keyframe's goals, for the morphs that leave from or go to it.
        at_keyframe: vec![],
        ends: None,
        frames: Vec::with_capacity(show.timeline.frames.len()),
        errors: vec![],
        queries: vec![],
        watch: viewpoint::Watch::default(),
    });
    // A snapshot holds the keyframes its frames reached; the rest are none.
    st.at_keyframe.resize(kfs.len(), None);
    let Snapshot { next: first, mut last, mut at_keyframe, mut ends, mut frames, mut errors, mut queries, mut watch } =
        st;
    // The points, goals and view of the last frame the viewpoints looked at.
    let mut looked: Option<Looked> = None;
    let mut timed = |f: &mut dyn FnMut() -> FrameGoals| {
        let t = std::time::Instant::now();
        let out = f();
        viewpoint_seconds += t.elapsed().as_secs_f64();
        out
    };
    for (j, f) in show.timeline.frames.iter().enumerate().skip(first) {
        // Cancelled: no further frame (the pass then gives nothing).
        if progress.is_cancelled() {
            break;
        }
        if j > first && is_boundary(&show.timeline.frames, j) {
            if let Some(keep) = keep.as_mut() {
                let snap = Snapshot {
                    next: j,
                    last: last.clone(),
                    at_keyframe: at_keyframe.clone(),
                    ends: ends.clone(),
                    frames: frames.clone(),
                    errors: errors.clone(),
                    queries: queries.clone(),
                    watch: watch.clone(),
                };
                keep(&snap);
            }
        }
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
                let mut view_assign = None;
                let fg = match &last {
                    // The same shapes: the same goals (lights per frame).
                    Some(l) if sg.start == Start::Same => relabel(&l.goals, f, &sg),
                    _ if let Some(fg) = repeated(&sg, f, &at_keyframe) => fg,
                    _ => timed(&mut || {
                        let (fg, assign) = finish(f, &sg, primary, &show.viewpoints, &s, f.toward.is_some());
                        view_assign = assign;
                        fg
                    }),
                };
                check_fits(&sg, &fg, f, primary, &s, &mut errors, &mut queries);
                // A frame showing the points and goals looked at last (a
                // hold) is seen as they were: no need to look again.
                let again =
                    looked.as_ref().is_some_and(|(set, goals, _)| Arc::ptr_eq(set, &sg.set) && *goals == fg.positions);
                if !again {
                    let seen = viewpoint::Watch::look(&show.viewpoints, &sg.set.points, &fg.positions);
                    looked = Some((sg.set.clone(), fg.positions.clone(), seen));
                }
                if let Some((_, _, seen)) = &looked {
                    watch.seen(seen, fg.positions.len(), f);
                }
                visit(&fg, &sg.set);
                let mut sg = sg;
                if let Some(a) = view_assign {
                    sg.view_assign = Some(Arc::new(a));
                }
                if f.toward.is_none() {
                    at_keyframe[f.keyframe] = Some((sg.clone(), fg.clone()));
                }
                frames.push(fg.clone());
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
                            let fg = timed(&mut || finish(f, &g, primary, &show.viewpoints, &s, false).0);
                            (g, fg)
                        })
                    };
                    let a = match at_keyframe[f.keyframe].clone() {
                        Some((g, fg)) if ir::same_actors_but_colours(&g.actors, from) && g.g0.len() == n0 => {
                            Ok((g, fg))
                        }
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
    errors.extend(watch.warnings(&show.viewpoints, kfs));
    let complete = frames.len() == show.timeline.frames.len();
    let mut goals = complete.then(|| Goals {
        viewpoint: primary.map(|v| v.name.clone()),
        weight: primary.and_then(|v| v.weight),
        frames,
    });
    // The snapshot's frames were lit for the show it was made in, which
    // may differ in its colours: every frame is lit again for this one.
    if resumed {
        if let Some(g) = goals.as_mut() {
            recolour(show, g);
        }
    }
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
        GoalError::OutOfView { span, .. } => (3, *span, String::new()),
    };
    if !errors.iter().any(|x| key(x) == key(&e)) {
        errors.push(e);
    }
}

fn what(actor: &Actor) -> String {
    if actor.name.starts_with('#') { "the shape".to_string() } else { format!("`{}`", actor.name) }
}

/// Two goals and their distance, m.
type Pair = (f64, usize, usize);

/// The smallest distance between two goals, and the two (ties to the
/// lowest-numbered pair).
fn closest_pair(goals: &[[f64; 3]]) -> Option<Pair> {
    crate::geom::closest::closest_pair(goals)
}

/// `goals.json`: the pass's result with a schema version.
///
/// # Errors
/// Serialisation failed (not expected for finite data).
pub fn to_json(goals: &Goals) -> Result<String, String> {
    /// A frame as `goals.json` has it: [`FrameGoals`]' fields in order,
    /// without the light source (the cache's, not the user's).
    #[derive(Serialize)]
    struct Frame<'a> {
        frame: usize,
        time: f64,
        positions: &'a [[f64; 3]],
        colours: &'a [Rgb],
        lit: &'a [bool],
        points: usize,
        start: Start,
        kmeans_iterations: usize,
        viewpoint_iterations: usize,
        viewpoint_blend: Option<f64>,
        min_spacing: Option<f64>,
        coverage: &'a Coverage,
    }
    impl<'a> From<&'a FrameGoals> for Frame<'a> {
        fn from(f: &'a FrameGoals) -> Self {
            let FrameGoals {
                frame,
                time,
                positions,
                colours,
                lit,
                source: _,
                points,
                start,
                kmeans_iterations,
                viewpoint_iterations,
                viewpoint_blend,
                min_spacing,
                closest: _,
                coverage,
            } = f;
            Frame {
                frame: *frame,
                time: *time,
                positions,
                colours,
                lit,
                points: *points,
                start: *start,
                kmeans_iterations: *kmeans_iterations,
                viewpoint_iterations: *viewpoint_iterations,
                viewpoint_blend: *viewpoint_blend,
                min_spacing: *min_spacing,
                coverage,
            }
        }
    }
    #[derive(Serialize)]
    struct File<'a> {
        schema_version: u32,
        viewpoint: &'a Option<String>,
        weight: Option<f64>,
        frames: Vec<Frame<'a>>,
    }
    let Goals { viewpoint, weight, frames } = goals;
    let file = File { schema_version: 1, viewpoint, weight: *weight, frames: frames.iter().map(Frame::from).collect() };
    serde_json::to_string_pretty(&file).map(|s| s + "\n").map_err(|e| e.to_string())
}
