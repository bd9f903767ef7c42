//! The assignment pass: which vehicle flies to which goal, from its launch
//! position to its landing position, and when — the show's structure on
//! the flight-time axis.
//!
//! - Takeoff: every vehicle climbs straight up from its launch position to
//!   the safe altitude (the site's `min_nav_altitude`, or `min_altitude` if
//!   higher), then flies straight to its place in the first formation. Which
//!   place is an exact assignment of least total squared distance
//!   ([`lsap`]). The durations are the shortest the limits allow
//!   ([`motion`]), rounded up to the frame grid; show time 0 is when the
//!   fleet arrives.
//! - Through the show, goal i of a frame is the continuation of goal i of
//!   the frame before (the goals pass warm-starts k-means and orders
//!   formation changes by the same exact assignment), so each vehicle keeps
//!   its goal index. Where a keyframe uses a different number of vehicles,
//!   the move into it is a hand-over: the keyframe's goals are assigned to
//!   the vehicles where they are when the move starts, each vehicle also
//!   able to be spare at the cost of its way to its spare position; the move
//!   is then flown straight, on the keyframe's easing.
//! - Spares: `spare park` flies a vehicle to its own park position and
//!   holds it there, lights off; `spare dark` keeps it where it was relative
//!   to the formation's centre, lights off. At the first keyframe spares
//!   park (there is no formation yet to stay with).
//! - Landing: after the last frame, the vehicles are assigned to the landing
//!   spots (exactly, least total squared distance), fly straight to above
//!   them at the safe altitude and descend.
//!
//! Every straight-line step between two frames is checked for clearance:
//! the closest any two vehicles come, flying straight at constant speed, is
//! reported per hand-over, and a warning names the pair when it is below the
//! fleet's separation.

mod balance;
pub mod clearance;
/// The exact assignment solver is a module of its own ([`crate::lsap`]),
/// shared with the goals pass.
pub use crate::lsap;
pub mod motion;
pub use crate::lsap::priced;

use miette::Diagnostic;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::goals::Goals;
use crate::ir::{self, Spare};
use crate::math::{AsVec3, dist2};
use crate::source::Span;
use clearance::Closest;
use motion::{Profile, lerp};

/// The version of `assignment.json`'s layout.
pub const ASSIGNMENT_SCHEMA_VERSION: u32 = 1;

/// No goal at this frame.
pub const NO_GOAL: u32 = u32::MAX;

impl crate::diag::Suggest for AssignError {
    fn suggestions(&self) -> Vec<crate::diag::Suggestion> {
        match self {
            AssignError::TooSlow { suggestions, .. } => suggestions.clone(),
            AssignError::Close { .. } => vec![],
        }
    }
}

impl crate::diag::Finding for AssignError {}

/// What the assignment pass reads.
pub struct Input<'a> {
    /// The show.
    pub ir: &'a ir::Show,
    /// Its goals.
    pub goals: &'a Goals,
    /// Whether the goals already break the separation (an error of the
    /// goals pass): every hand-over near them is then close, said once
    /// there, so no `close_handover` warning is given.
    pub quiet_close: bool,
}

/// The assignment pass's value: the plan, and its close hand-overs (the
/// index of each warning among the stage's diagnostics, and the pair), for
/// the verification to resolve.
#[derive(Debug, Serialize, Deserialize)]
pub struct Assigned {
    /// The plan.
    pub plan: Plan,
    /// The close hand-overs' warnings: index and vehicles.
    pub close: Vec<(usize, [usize; 2])>,
}

/// The assignment pass ([`plan`]), in the stages' shape.
pub struct AssignPass;

impl crate::stage::Pass for AssignPass {
    const STAGE: crate::stage::Stage = crate::stage::Stage::Assign;
    type Input<'a> = Input<'a>;
    type Output = Assigned;

    fn run(input: &Input<'_>, progress: &crate::progress::Progress) -> crate::stage::StageOutput<Assigned> {
        let mut o = plan_observed(input.ir, input.goals, progress);
        if progress.is_cancelled() {
            return crate::stage::StageOutput::cancelled(Self::STAGE, o.seconds);
        }
        if input.quiet_close {
            o.warnings.retain(|w| !matches!(w, AssignError::Close { .. }));
        }
        let close = o
            .warnings
            .iter()
            .enumerate()
            .filter_map(|(k, w)| match w {
                AssignError::Close { a, b, .. } => Some((k, [*a, *b])),
                _ => None,
            })
            .collect();
        let d = crate::diag::Diagnostics::findings(o.warnings);
        let value = o.plan.map(|plan| Assigned { plan, close });
        crate::stage::StageOutput::new(Self::STAGE, value, d, o.seconds)
    }
}

impl From<Outcome> for crate::stage::StageOutput<Plan> {
    fn from(o: Outcome) -> Self {
        let d = crate::diag::Diagnostics::findings(o.warnings);
        crate::stage::StageOutput::new(crate::stage::Stage::Assign, o.plan, d, o.seconds)
    }
}

/// Warnings (and errors) of the assignment pass.
#[derive(Debug, Error, Diagnostic, Clone)]
pub enum AssignError {
    /// The takeoff or the landing would take longer than any show: the
    /// vehicle's limits are far too low.
    #[error("the {phase} would take {seconds} s at the vehicles' limits")]
    #[diagnostic(code(showc::assign::too_slow))]
    TooSlow {
        /// Which phase.
        phase: String,
        /// How long, s.
        seconds: String,
        /// The vehicle definition.
        #[label("these limits")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
        /// The edits that fix it.
        suggestions: Vec<crate::diag::Suggestion>,
    },
    /// Two vehicles flying straight between matched positions come closer
    /// than the fleet's separation.
    #[error(
        "vehicles {a} and {b} come {distance} m apart at {time} s (flight time) during {during}, closer than the fleet's separation of {separation} m"
    )]
    #[diagnostic(code(showc::assign::close_handover), severity(Warning))]
    Close {
        /// The first vehicle.
        a: usize,
        /// The second.
        b: usize,
        /// Their closest distance, m.
        distance: String,
        /// Flight time, s.
        time: String,
        /// The hand-over.
        during: String,
        /// The separation, m.
        separation: String,
        /// The keyframe (or statement) of the hand-over.
        #[label("this hand-over")]
        span: Span,
        /// What to change.
        #[help]
        help: Option<String>,
    },
}

/// The most frames a takeoff or landing phase may take (at 2 Hz, about
/// 14 hours): beyond it the vehicle's limits are not a drone's.
pub const MAX_PHASE_FRAMES: usize = 100_000;

/// One of the four straight moves of takeoff and landing, timed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundMove {
    /// What the diagnostics call it (`climb`, `descent` …).
    pub name: &'static str,
    /// The limits on the move's shared progress (`None`: nobody moves).
    pub limits: Option<motion::Limits>,
    /// Frames of the frame period it takes.
    pub frames: usize,
}

impl GroundMove {
    /// Its shortest time, s (0 when nobody moves).
    #[must_use]
    pub fn seconds(&self) -> f64 {
        self.limits.map_or(0.0, motion::min_time)
    }

    /// Whether the assignment refuses it (`showc::assign::too_slow`): over
    /// [`MAX_PHASE_FRAMES`] frames, or no finite time.
    #[must_use]
    pub fn refused(&self) -> bool {
        self.frames > MAX_PHASE_FRAMES || !self.seconds().is_finite()
    }
}

/// The takeoff's and the landing's moves of vehicle `i` launched from
/// `launch[i]`, at `first[i]` at the show's first frame and `last[i]` at
/// its last, landing on `spots[i]`: the climb to the safe altitude above
/// its pad, the approach to the first formation, the return to above its
/// landing spot and the descent, each the shortest rest-to-rest move within
/// the limits on the frame grid. The assignment times its tracks by them;
/// the work estimate calls it with the shapes' places for the goals, to
/// tell a show the assignment will refuse.
#[must_use]
pub fn ground_moves(
    show: &ir::Show,
    launch: &[[f64; 3]],
    first: &[[f64; 3]],
    last: &[[f64; 3]],
    spots: &[[f64; 3]],
) -> [GroundMove; 4] {
    let v = &show.fleet.vehicle;
    let period = show.timeline.frame_period;
    let safe = show.site.min_nav_altitude.max(show.site.min_altitude);
    let above = |p: &[f64; 3]| [p[0], p[1], p[2].max(safe)];
    let climb_top: Vec<[f64; 3]> = launch.iter().map(above).collect();
    let land_above: Vec<[f64; 3]> = spots.iter().map(above).collect();
    let phase = |name, from: &[[f64; 3]], to: &[[f64; 3]]| {
        let limits = motion::limits(from, to, v);
        GroundMove { name, limits, frames: motion::frames_needed(limits, period) }
    };
    [
        phase("climb", launch, &climb_top),
        phase("approach to the first formation", &climb_top, first),
        phase("return to the landing spots", last, &land_above),
        phase("descent", &land_above, spots),
    ]
}

/// Frames a vehicle waits at the top of its climb, and above its landing
/// spot before descending: with three equal control points there, its
/// B-spline turns from vertical to horizontal flight only above the safe
/// altitude (a cubic B-spline segment depends on four control points; two
/// waiting frames keep every segment either purely vertical or at the top).
pub const DWELL_FRAMES: usize = 2;

/// What a vehicle does at a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Climbing from its launch position.
    Climb,
    /// Flying to its first place.
    Approach,
    /// Drawing a goal.
    Draw,
    /// In a hand-over move between two keyframes, drawing at both ends.
    Move,
    /// In a hand-over move, to or from its spare position, lights off.
    Transit,
    /// Spare, at its park position.
    Park,
    /// Spare, with the formation, lights off.
    Dark,
    /// Flying to above its landing spot.
    Return,
    /// Descending onto its landing spot.
    Descend,
}

/// A phase of the flight, as a range of frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The vertical climb.
    Climb,
    /// The move to the first formation.
    Approach,
    /// The show itself (show time 0 to its end).
    Show,
    /// The move to above the landing spots.
    Return,
    /// The vertical descent.
    Descend,
}

/// A phase's frames, `from..=to` (flight frames).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PhaseSpan {
    /// The phase.
    pub phase: Phase,
    /// Its first frame.
    pub from: usize,
    /// Its last frame.
    pub to: usize,
}

/// One vehicle's plan, frame by frame on the flight-time grid.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Positions, m.
    pub positions: Vec<[f64; 3]>,
    /// The goal drawn (index into the show frame's goals), or [`NO_GOAL`].
    pub goals: Vec<u32>,
    /// What it does.
    pub roles: Vec<Role>,
    /// Its light (0–255 RGB), black when dark.
    pub colours: Vec<[u8; 3]>,
    /// Its launch position.
    pub launch: [f64; 3],
    /// Its landing spot (which one the landing assignment chose).
    pub landing: [f64; 3],
}

/// How a hand-over's matching was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Solved exactly (least total squared distance).
    Optimal,
    /// Kept from the goals pass's correspondence (goal i stays goal i).
    Kept,
    /// Solved exactly for the energy balance (`balance energy`: each
    /// move's energy, weighted toward the vehicles that have spent most).
    Balanced,
}

/// Which hand-over.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandoverKind {
    /// From the pads to the first formation.
    Takeoff,
    /// The move into a keyframe.
    Keyframe,
    /// From the last formation to the landing spots.
    Landing,
}

/// A hand-over: the takeoff, the move into a keyframe (and its holds), or
/// the landing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Handover {
    /// Which.
    pub kind: HandoverKind,
    /// "takeoff", "landing" or the keyframe's name (`at 5 s` if unnamed).
    pub name: String,
    /// The keyframe it leads into (none for the landing).
    pub keyframe: Option<usize>,
    /// Its first and last flight frames.
    pub from: usize,
    /// See `from`.
    pub to: usize,
    /// How the matching was found.
    pub method: Method,
    /// Σ over vehicles of |p(to) − p(from)|², m².
    pub squared_distance: f64,
    /// Vehicles spare at its end.
    pub spares: usize,
    /// The closest two vehicles come in it, flying straight between frames
    /// (the climb and the descent, which keep the pads' spacing, apart);
    /// `None` if no pair comes within twice the separation.
    pub clearance: Option<(Closest, f64)>,
}

/// The plan of the whole flight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Time between frames Δt̃, s.
    pub frame_period: f64,
    /// Flight frames (0 at the first vehicle leaving the ground).
    pub frames: usize,
    /// The flight frame of the first goal frame.
    pub show_frame0: usize,
    /// The show time of the first goal frame (the first keyframe's), s.
    pub show_time0: f64,
    /// The phases.
    pub phases: Vec<PhaseSpan>,
    /// Per vehicle.
    pub tracks: Vec<Track>,
    /// The hand-overs, in time order.
    pub handovers: Vec<Handover>,
    /// The smallest distance between two launch (or landing) pads, m.
    pub pad_spacing: Option<f64>,
}

impl Plan {
    /// Flight time of flight frame `k`, s.
    #[must_use]
    pub fn time(&self, k: usize) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let k = k as f64;
        k * self.frame_period
    }

    /// The flight time of show time 0, s (`show_start_s` in the report):
    /// the first goal frame is at flight frame `show_frame0` and at show
    /// time `show_time0` (the first keyframe's time).
    #[must_use]
    pub fn show_start(&self) -> f64 {
        self.time(self.show_frame0) - self.show_time0
    }

    /// The flight's duration, s.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.time(self.frames.saturating_sub(1))
    }
}

/// The pass's result.
#[derive(Debug, Default)]
pub struct Outcome {
    /// The plan (none when the goals are missing).
    pub plan: Option<Plan>,
    /// Warnings.
    pub warnings: Vec<AssignError>,
    /// Seconds spent.
    pub seconds: f64,
}

/// What a vehicle is at a show frame.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Slot {
    Goal(u32),
    Park,
    /// Spare with the formation: its offset from the formation's centre.
    Dark([f64; 3]),
}

fn centroid(ps: &[[f64; 3]]) -> [f64; 3] {
    if ps.is_empty() {
        return [0.0; 3];
    }
    #[allow(clippy::cast_precision_loss)]
    let n = ps.len() as f64;
    let mut c = [0.0; 3];
    for p in ps {
        for d in 0..3 {
            c[d] += p[d];
        }
    }
    c.map(|x| x / n)
}

/// One show frame's state: per vehicle its position, slot and light.
#[derive(Clone)]
struct State {
    pos: Vec<[f64; 3]>,
    slot: Vec<Slot>,
    role: Vec<Role>,
}

/// Assigns `goals` (one set per show frame) to the vehicles where they are
/// (`from`): the goals are the rows, the vehicles the columns, and a vehicle
/// left out costs the way to its spare position (`spare_cost`).
fn hand_over(goals: &[[f64; 3]], from: &[[f64; 3]], spare_cost: &[f64]) -> Option<Vec<Option<u32>>> {
    let n = from.len();
    let m = goals.len().min(n);
    let goals = &goals[..m];
    // Drawing instead of being spare saves the spare's cost: an offset of
    // minus that cost on the vehicle's column. Square problems need none.
    let offsets: Vec<f64> = if m < n { spare_cost.iter().map(|c| -c).collect() } else { vec![] };
    let matched = if m == n { square(goals, from)? } else { lsap::solve_with(goals, from, &offsets)? };
    let mut goal_of = vec![None; n];
    for (g, &v) in matched.goal.iter().enumerate() {
        #[allow(clippy::cast_possible_truncation)]
        {
            goal_of[v] = Some(g as u32);
        }
    }
    Some(goal_of)
}

/// A square hand-over (every vehicle draws, or lands): large ones are solved
/// on candidate pairs priced against all ([`lsap::solve_large`]), same optimum.
fn square(rows: &[[f64; 3]], cols: &[[f64; 3]]) -> Option<lsap::Matching> {
    if rows.len() >= lsap::LARGE { lsap::solve_large(rows, cols).map(|(m, _)| m) } else { lsap::solve(rows, cols) }
}

fn fmt(x: f64) -> String {
    crate::text::fmt_num(x)
}

/// Runs the pass.
#[must_use]
pub fn plan(show: &ir::Show, goals: &Goals) -> Outcome {
    plan_observed(show, goals, &crate::progress::Progress::default())
}

/// [`plan`], ticking `progress` at each show frame and each hand-over's
/// clearance, and stopping at the next of them once it is cancelled (no
/// plan then).
#[must_use]
pub fn plan_observed(show: &ir::Show, goals: &Goals, progress: &crate::progress::Progress) -> Outcome {
    let started = std::time::Instant::now();
    let mut out = Outcome::default();
    match build(show, goals, progress) {
        Ok(p) => {
            out.warnings = warnings(show, &p);
            out.plan = Some(p);
        }
        Err(Some(e)) => out.warnings.push(*e),
        Err(None) => {}
    }
    out.seconds = started.elapsed().as_secs_f64();
    out
}

/// What the pass's steps give up with: `None` when the inputs leave no plan
/// to make (an earlier pass has said why), else the diagnostic.
type Refusal = Option<Box<AssignError>>;

/// A hand-over solved in the show: the show frame where it ends, how it was
/// found, and the keyframe it leads to.
type ShowHandover = (usize, Method, usize);

/// The show's states, its hand-overs solved in the show, and the energy
/// balance after them (when it is on).
type ShowStates = (Vec<State>, Vec<ShowHandover>, Option<balance::Balance>);

/// The first show frame of keyframe `k` (not a move toward another).
fn first_of_keyframe(frames: &[ir::Frame], k: usize) -> Option<usize> {
    frames.iter().position(|f| f.keyframe == k && f.toward.is_none())
}

/// A step of the show after its first frame.
#[derive(Clone, Copy, Debug)]
enum Step {
    /// Show frame k: goal i continues goal i.
    Frame(usize),
    /// A move from keyframe `from` to keyframe `to` whose count of vehicles
    /// changes, handed over whole at its end: show frames `first` (after
    /// the state at `first - 1`) up to `end`, the later keyframe's first.
    Handover {
        /// The keyframe the move leaves.
        from: usize,
        /// The keyframe it goes to.
        to: usize,
        /// Its first show frame.
        first: usize,
        /// The later keyframe's first show frame, where it is solved.
        end: usize,
    },
}

/// The show's steps after its first frame, from the timeline alone: what
/// the pass places the vehicles by, and [`recolour`] lights them by.
///
/// With `balance energy` (`balanced`), every move into a keyframe is a
/// hand-over, as one whose count changes is: the balance matches again at
/// each keyframe.
fn steps(tl: &ir::Timeline, balanced: bool) -> Result<Vec<Step>, Refusal> {
    let frames = &tl.frames;
    let mut out = vec![];
    let mut k = 1;
    while k < frames.len() {
        let f = &frames[k];
        if let Some(b) = f.toward {
            let a = f.keyframe;
            if balanced || tl.keyframes[a].vehicles != tl.keyframes[b].vehicles {
                let e = first_of_keyframe(frames, b).ok_or(None)?;
                out.push(Step::Handover { from: a, to: b, first: k, end: e });
                k = e + 1;
                continue;
            }
        }
        // A keyframe entered with no move before it (right after the last
        // one's hold).
        let a = frames[k - 1].keyframe;
        if balanced && f.toward.is_none() && f.keyframe != a && first_of_keyframe(frames, f.keyframe) == Some(k) {
            out.push(Step::Handover { from: a, to: f.keyframe, first: k, end: k });
            k += 1;
            continue;
        }
        out.push(Step::Frame(k));
        k += 1;
    }
    Ok(out)
}

/// How far along a hand-over move from keyframe `a` to keyframe `b` frame
/// `fj` is, 0 to 1, eased as the later keyframe says.
fn move_alpha(tl: &ir::Timeline, a: usize, b: usize, fj: &ir::Frame) -> f64 {
    let hold_end = tl.keyframes[a].time + tl.keyframes[a].hold;
    let span = tl.keyframes[b].time - hold_end;
    let raw = if span > 0.0 { (fj.time - hold_end) / span } else { 1.0 };
    tl.keyframes[b].ease.apply(raw)
}

/// Sets every track's `colours` as the assignment pass sets them for `ir`,
/// given `goals` lit for `ir` and a `plan` made by the pass for an IR that
/// differs from `ir` only in its colour values (where the vehicles go never
/// depends on them). The pass itself lights its tracks with this function,
/// so the result is the pass's own for `ir`. A vehicle drawing goal g of a
/// show frame shows that goal's light (black when unlit or in a dark
/// frame); one that draws at both ends of a hand-over move shows its colour
/// blended between the two ends (black in a dark frame); every other frame
/// is black. A plan that does not fit `ir` (its frames or vehicles) is
/// left as it is.
pub fn recolour(ir: &ir::Show, goals: &Goals, plan: &mut Plan) {
    let tl = &ir.timeline;
    let frames = &tl.frames;
    let Ok(steps) = steps(tl, ir.assignment.balance_energy.is_some()) else { return };
    if goals.frames.len() != frames.len() {
        return;
    }
    // Each hand-over move's frames: the show frames of its two ends and how
    // far along the frame is.
    let mut blend: Vec<Option<(usize, usize, f64)>> = vec![None; frames.len()];
    for step in steps {
        if let Step::Handover { from: a, to: b, first, end } = step {
            for (j, fj) in frames.iter().enumerate().take(end).skip(first) {
                blend[j] = Some((first - 1, end, move_alpha(tl, a, b, fj)));
            }
        }
    }
    let show0 = plan.show_frame0;
    for t in &mut plan.tracks {
        let draws = |j: usize| -> [u8; 3] {
            match (t.roles.get(show0 + j), t.goals.get(show0 + j)) {
                (Some(Role::Draw), Some(&gi)) => light(&goals.frames[j], gi as usize, frames[j].dark),
                _ => [0, 0, 0],
            }
        };
        let colours: Vec<[u8; 3]> = (0..t.roles.len())
            .map(|k| {
                let Some(j) = k.checked_sub(show0).filter(|&j| j < frames.len()) else { return [0, 0, 0] };
                match t.roles[k] {
                    Role::Draw => draws(j),
                    Role::Move if !frames[j].dark => match blend[j] {
                        Some((s, e, alpha)) => mix(draws(s), draws(e), alpha),
                        None => [0, 0, 0],
                    },
                    _ => [0, 0, 0],
                }
            })
            .collect();
        t.colours = colours;
    }
}

/// A colour `alpha` of the way from `p` to `q`, rounded.
fn mix(p: [u8; 3], q: [u8; 3], alpha: f64) -> [u8; 3] {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    std::array::from_fn(|c| (f64::from(p[c]) + (f64::from(q[c]) - f64::from(p[c])) * alpha).round() as u8)
}

/// Builds the plan: the show's states, the flight around them, the tracks,
/// their phases and hand-overs, and the pads' spacing.
fn build(show: &ir::Show, goals: &Goals, progress: &crate::progress::Progress) -> Result<Plan, Refusal> {
    let n = show.fleet.count;
    let tl = &show.timeline;
    let period = tl.frame_period;
    let frames = &tl.frames;
    if n == 0 || goals.frames.len() != frames.len() || frames.is_empty() || period.is_nan() || period <= 0.0 {
        return Err(None);
    }
    let launch = &show.launch.positions;
    let park = &show.park.positions;
    let landing = &show.landing.positions;
    if launch.len() < n || park.len() < n || landing.len() < n {
        return Err(None);
    }
    let safe = show.site.min_nav_altitude.max(show.site.min_altitude);
    let above = |p: &[f64; 3]| [p[0], p[1], p[2].max(safe)];
    let climb_top: Vec<[f64; 3]> = launch[..n].iter().map(above).collect();
    let (states, handovers_show, balance) = show_states(show, goals, &climb_top, progress)?;
    // Cancelled: no plan (a step's result is then of a run cut short).
    let go_on = || if progress.is_cancelled() { Err(None) } else { Ok(()) };
    go_on()?;
    let around = around_show(show, &states, climb_top, balance.as_ref())?;
    go_on()?;
    let tracks = tracks_of(show, &around, states);
    if tracks.iter().any(|t| t.positions.len() != around.total) {
        return Err(None);
    }
    let phases = phases_of(&around);
    let handovers = handovers_of(show, &tracks, &around, &handovers_show, progress);
    go_on()?;
    let pads = |ps: &[[f64; 3]]| clearance::step(ps, ps, radius_of(show)).map(|c| c.distance);
    let pad_spacing = match (pads(&launch[..n]), pads(&landing[..n])) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    let mut plan = Plan {
        frame_period: period,
        frames: around.total,
        show_frame0: around.show0,
        show_time0: frames[0].time,
        phases,
        tracks,
        handovers,
        pad_spacing,
    };
    // The lights, from the goals' and the tracks' roles alone.
    recolour(show, goals, &mut plan);
    Ok(plan)
}

/// Whether a balanced hand-over from `from` to `balanced` keeps its
/// vehicles apart, flying straight, as well as the least squared distance
/// (to `least`) does, or by one and a half times the separation: the least
/// squared distance never sends two vehicles across each other's way (for
/// any two, (a − c)·(b − d) ≥ 0), a weighted cost may. Where it would bring
/// two closer, the hand-over stays the least squared distance.
fn clear_enough(show: &ir::Show, from: &[[f64; 3]], balanced: &[[f64; 3]], least: &[[f64; 3]]) -> bool {
    let radius = radius_of(show);
    let closest = |to: &[[f64; 3]]| clearance::step(from, to, radius).map_or(f64::INFINITY, |c| c.distance);
    let b = closest(balanced);
    b >= 1.5 * show.fleet.vehicle.min_separation || b >= closest(least)
}

/// The clearance checks' search radius: twice the required separation.
fn radius_of(show: &ir::Show) -> f64 {
    2.0 * show.fleet.vehicle.min_separation.max(1e-3)
}

/// Through the show: a state per show frame, from the first frame's
/// hand-over at the climb tops (spares to their park positions) on; each
/// frame's goal i continuing goal i, or a move whose count of vehicles
/// changes handed over whole at its end. With the hand-overs solved.
fn show_states(
    show: &ir::Show,
    goals: &Goals,
    climb_top: &[[f64; 3]],
    progress: &crate::progress::Progress,
) -> Result<ShowStates, Refusal> {
    let n = show.fleet.count;
    let tl = &show.timeline;
    let frames = &tl.frames;
    let park = &show.park.positions;
    let mut states: Vec<State> = Vec::with_capacity(frames.len());
    let mut handovers_show: Vec<ShowHandover> = vec![];
    if progress.is_cancelled() {
        return Err(None);
    }
    // The first frame: from the climb tops, spares to their park positions.
    let first = &goals.frames[0];
    let park_cost: Vec<f64> = (0..n).map(|i| dist2(climb_top[i], park[i])).collect();
    let goal_of = hand_over(&first.positions, climb_top, &park_cost).ok_or(None)?;
    states.push(place(&goal_of, first, park));
    // The balance starts at the climb tops (every vehicle alike there) and
    // follows the approach to the first state.
    let mut balance = balance::Balance::of(show, climb_top);
    if let Some(b) = balance.as_mut() {
        let to = &states[0].pos;
        let limits = motion::limits(climb_top, to, &show.fleet.vehicle);
        let frames = motion::frames_needed(limits, tl.frame_period);
        if let Some(l) = limits {
            #[allow(clippy::cast_precision_loss)]
            let prof = Profile::new(l, frames as f64 * tl.frame_period);
            for s in 1..frames {
                #[allow(clippy::cast_precision_loss)]
                let a = prof.at(s as f64 * tl.frame_period);
                let at: Vec<[f64; 3]> = climb_top.iter().zip(to).map(|(p, q)| lerp(p, q, a)).collect();
                b.advance(&at);
            }
        }
        b.advance(to);
    }
    progress.tick();
    let balanced = balance.is_some();
    for step in steps(tl, balanced)? {
        // A frame (or a move's hand-over, solved at its first frame) at a
        // time; cancelled: no further one.
        if progress.is_cancelled() {
            return Err(None);
        }
        progress.tick();
        let k = match step {
            Step::Frame(k) => k,
            Step::Handover { from: a, to: b, first: k, end: e } => {
                // The whole move is one hand-over, solved at its end.
                let s = k - 1;
                let ge = &goals.frames[e];
                let from = states[s].clone();
                let from = &from;
                let shift: [f64; 3] =
                    (centroid(&ge.positions).vec3() - centroid(&goals.frames[s].positions).vec3()).into();
                let spare = tl.keyframes[b].spare;
                let spare_cost: Vec<f64> = (0..n).map(|i| spare_cost(from, i, spare, park)).collect();
                let least = hand_over(&ge.positions, &from.pos, &spare_cost).ok_or(None)?;
                let (goal_of, method) = match balance.as_ref() {
                    Some(bal) => {
                        // Where each vehicle would go as a spare.
                        let spare_at = place_from(&vec![None; n], ge, from, park, &shift, spare).pos;
                        let balanced = bal.hand_over(&ge.positions, &from.pos, &spare_at).ok_or(None)?;
                        let end_of = |g: &[Option<u32>]| place_from(g, ge, from, park, &shift, spare).pos;
                        if clear_enough(show, &from.pos, &end_of(&balanced), &end_of(&least)) {
                            (balanced, Method::Balanced)
                        } else {
                            (least, Method::Optimal)
                        }
                    }
                    None => (least, Method::Optimal),
                };
                let end = place_from(&goal_of, ge, from, park, &shift, spare);
                for (j, fj) in frames.iter().enumerate().take(e).skip(k) {
                    states.push(between(from, &end, move_alpha(tl, a, b, fj)));
                    debug_assert_eq!(states.len(), j + 1);
                    if let Some(bal) = balance.as_mut() {
                        bal.advance(&states[j].pos);
                    }
                }
                if let Some(bal) = balance.as_mut() {
                    bal.advance(&end.pos);
                }
                states.push(end);
                handovers_show.push((e, method, b));
                continue;
            }
        };
        let f = &frames[k];
        let prev = &states[k - 1];
        let g = &goals.frames[k];
        // Goal i continues goal i.
        let m = g.positions.len();
        let coherent = prev.slot.iter().all(|s| !matches!(s, Slot::Goal(i) if *i as usize >= m))
            && prev.slot.iter().filter(|s| matches!(s, Slot::Goal(_))).count() == m;
        let state = if coherent {
            let c = centroid(&g.positions);
            let mut st = prev.clone();
            // Three arrays of the state by vehicle.
            #[allow(clippy::needless_range_loop)]
            for i in 0..n {
                match prev.slot[i] {
                    Slot::Goal(gi) => {
                        st.pos[i] = g.positions[gi as usize];
                        st.role[i] = Role::Draw;
                    }
                    Slot::Park => st.pos[i] = park[i],
                    Slot::Dark(off) => st.pos[i] = (c.vec3() + off.vec3()).into(),
                }
            }
            st
        } else {
            // Not expected from the goals pass, but safe: re-match here.
            let spare_cost: Vec<f64> = (0..n).map(|i| spare_cost(prev, i, f.spare, park)).collect();
            let goal_of = hand_over(&g.positions, &prev.pos, &spare_cost).ok_or(None)?;
            let shift: [f64; 3] =
                (centroid(&g.positions).vec3() - centroid(&goals.frames[k - 1].positions).vec3()).into();
            handovers_show.push((k, Method::Optimal, f.toward.unwrap_or(f.keyframe)));
            place_from(&goal_of, g, prev, park, &shift, f.spare)
        };
        if let Some(bal) = balance.as_mut() {
            bal.advance(&state.pos);
        }
        states.push(state);
    }
    Ok((states, handovers_show, balance))
}

/// The flight around the show: where each vehicle climbs to and where it
/// lands, the four timed moves, and the frames of each part.
struct AroundShow {
    /// Above each pad, at the safe altitude: the climb's ends.
    climb_top: Vec<[f64; 3]>,
    /// Above each vehicle's landing spot: the return's ends.
    targets: Vec<[f64; 3]>,
    /// Each vehicle's landing spot.
    spots: Vec<[f64; 3]>,
    /// The climb, the approach, the return and the descent.
    moves: [GroundMove; 4],
    /// Frames waited at the top of the climb.
    dwell_up: usize,
    /// Frames waited above the landing spot.
    dwell_down: usize,
    /// The plan's frame of show frame 0.
    show0: usize,
    /// The plan's frame of the last show frame.
    show_last: usize,
    /// The plan's frames.
    total: usize,
}

/// Takeoff and landing timing: each vehicle's landing spot (the least
/// squared way from the show's last frame), the four moves timed, refused
/// when one is beyond any show's length (`showc::assign::too_slow`). With
/// the energy balance, the landing spots are the balance's.
fn around_show(
    show: &ir::Show,
    states: &[State],
    climb_top: Vec<[f64; 3]>,
    balance: Option<&balance::Balance>,
) -> Result<AroundShow, Refusal> {
    let n = show.fleet.count;
    let period = show.timeline.frame_period;
    let launch = &show.launch.positions;
    let landing = &show.landing.positions;
    let safe = show.site.min_nav_altitude.max(show.site.min_altitude);
    let above = |p: &[f64; 3]| [p[0], p[1], p[2].max(safe)];
    let first_pos = &states[0].pos;
    let last_pos = &states[states.len() - 1].pos;
    let land_above: Vec<[f64; 3]> = landing[..n].iter().map(above).collect();
    let mut land_of = square(last_pos, &land_above).ok_or(None)?.goal;
    if let Some(b) = balance {
        let at = |g: &[usize]| -> Vec<[f64; 3]> { g.iter().map(|&j| land_above[j]).collect() };
        let balanced = b.landing(last_pos, &land_above).ok_or(None)?;
        if clear_enough(show, last_pos, &at(&balanced), &at(&land_of)) {
            land_of = balanced;
        }
    }
    let targets: Vec<[f64; 3]> = land_of.iter().map(|&j| land_above[j]).collect();
    let spots: Vec<[f64; 3]> = land_of.iter().map(|&j| landing[j]).collect();
    let timed = ground_moves(show, &launch[..n], first_pos, last_pos, &spots);
    let [climb, approach, back, descend] = timed;

    // Phases beyond any show's length: limits that are not a drone's.
    #[allow(clippy::cast_precision_loss)]
    let max_phase_s = MAX_PHASE_FRAMES as f64 * period;
    if let Some(p) = timed.iter().find(|p| p.refused()) {
        return Err(Some(Box::new(AssignError::TooSlow {
            phase: p.name.into(),
            seconds: fmt(p.seconds().min(1e300)),
            span: show.spans.vehicle,
            help: Some(format!(
                "takeoff and landing are timed from max_speed, max_climb, max_descent, max_accel and max_vertical_accel: raise them (a phase may last at most {} frames, {} s at this frame rate)",
                MAX_PHASE_FRAMES,
                fmt(max_phase_s)
            )),
            suggestions: vec![],
        })));
    }
    // Waits only where there is a climb or a descent.
    let dwell_up = if climb.frames > 0 { DWELL_FRAMES } else { 0 };
    let dwell_down = if descend.frames > 0 { DWELL_FRAMES } else { 0 };
    let show0 = climb.frames + dwell_up + approach.frames;
    let show_last = show0 + show.timeline.frames.len() - 1;
    let total = show_last + back.frames + dwell_down + descend.frames + 1;
    Ok(AroundShow { climb_top, targets, spots, moves: timed, dwell_up, dwell_down, show0, show_last, total })
}

/// The tracks, frame by frame: on the pads, the climb, the wait at its
/// top, the approach, the show's states, the return, the wait above the
/// landing spot and the descent.
fn tracks_of(show: &ir::Show, around: &AroundShow, mut states: Vec<State>) -> Vec<Track> {
    let n = show.fleet.count;
    let period = show.timeline.frame_period;
    let launch = &show.launch.positions;
    let [climb, approach, back, descend] = around.moves;
    let (climb_frames, approach_frames) = (climb.frames, approach.frames);
    let (approach_limits, return_limits, descend_limits) = (approach.limits, back.limits, descend.limits);
    let (return_frames, descend_frames) = (back.frames, descend.frames);
    let (climb_top, targets, spots) = (&around.climb_top, &around.targets, &around.spots);
    let (dwell_up, dwell_down, total) = (around.dwell_up, around.dwell_down, around.total);
    let first_pos = &states[0].pos.clone();
    let last_pos = &states[states.len() - 1].pos.clone();
    let mut tracks: Vec<Track> = (0..n)
        .map(|i| Track {
            positions: Vec::with_capacity(total),
            goals: Vec::with_capacity(total),
            roles: Vec::with_capacity(total),
            colours: vec![],
            launch: launch[i],
            landing: spots[i],
        })
        .collect();
    // Each move on its profile over `count` frames, steps `steps` of it.
    let segment = |tracks: &mut Vec<Track>,
                   from: &[[f64; 3]],
                   to: &[[f64; 3]],
                   count: usize,
                   lim: Option<motion::Limits>,
                   role: Role,
                   steps: std::ops::RangeInclusive<usize>| {
        #[allow(clippy::cast_precision_loss)]
        let prof = lim.map(|l| Profile::new(l, count as f64 * period));
        for step in steps {
            #[allow(clippy::cast_precision_loss)]
            let s = prof.map_or(1.0, |p| p.at(step as f64 * period));
            for (i, t) in tracks.iter_mut().enumerate() {
                t.positions.push(lerp(&from[i], &to[i], s));
                t.goals.push(NO_GOAL);
                t.roles.push(role);
            }
        }
    };
    // Waiting `count` frames at `at`.
    let wait = |tracks: &mut Vec<Track>, at: &[[f64; 3]], count: usize, role: Role| {
        for _ in 0..count {
            for (i, t) in tracks.iter_mut().enumerate() {
                t.positions.push(at[i]);
                t.goals.push(NO_GOAL);
                t.roles.push(role);
            }
        }
    };
    // Frame 0 on the pads, the climb, the wait at its top, then the
    // approach, whose last frame is show frame 0 (written by the show
    // below). With nothing to approach, show frame 0 is the wait's last
    // frame.
    let climb_limits = climb.limits;
    let climb_last =
        if approach_frames == 0 && dwell_up == 0 { climb_frames.checked_sub(1) } else { Some(climb_frames) };
    if let Some(last) = climb_last {
        segment(&mut tracks, &launch[..n], climb_top, climb_frames, climb_limits, Role::Climb, 0..=last);
    }
    wait(&mut tracks, climb_top, if approach_frames == 0 { dwell_up.saturating_sub(1) } else { dwell_up }, Role::Climb);
    if approach_frames > 1 {
        segment(
            &mut tracks,
            climb_top,
            first_pos,
            approach_frames,
            approach_limits,
            Role::Approach,
            1..=approach_frames - 1,
        );
    }
    // Into the tracks; the states are not needed after this.
    for st in std::mem::take(&mut states) {
        for (i, t) in tracks.iter_mut().enumerate() {
            t.positions.push(st.pos[i]);
            t.goals.push(match st.slot[i] {
                Slot::Goal(g) if st.role[i] == Role::Draw => g,
                _ => NO_GOAL,
            });
            t.roles.push(st.role[i]);
        }
    }
    if return_frames > 0 {
        segment(&mut tracks, last_pos, targets, return_frames, return_limits, Role::Return, 1..=return_frames);
    }
    wait(&mut tracks, targets, dwell_down, Role::Descend);
    if descend_frames > 0 {
        segment(&mut tracks, targets, spots, descend_frames, descend_limits, Role::Descend, 1..=descend_frames);
    }
    debug_assert!(tracks.iter().all(|t| t.positions.len() == total));
    tracks
}

/// The plan's phases: the climb (with the wait at its top), the approach,
/// the show, the return and the descent (with the wait before it); those
/// of no frames left out, but for the show.
fn phases_of(around: &AroundShow) -> Vec<PhaseSpan> {
    let [climb, _, back, _] = around.moves;
    let (show0, show_last, total) = (around.show0, around.show_last, around.total);
    let mut phases = vec![];
    let mut push = |phase, from: usize, to: usize| {
        if to > from || (phase == Phase::Show) {
            phases.push(PhaseSpan { phase, from, to });
        }
    };
    let climbed = climb.frames + around.dwell_up;
    let returned = show_last + back.frames;
    push(Phase::Climb, 0, climbed);
    push(Phase::Approach, climbed, show0);
    push(Phase::Show, show0, show_last);
    push(Phase::Return, show_last, returned);
    push(Phase::Descend, returned, total - 1);
    phases
}

/// The hand-overs and their clearance: the takeoff, one a keyframe after
/// the first (kept, or solved in the show: `handovers_show`), the landing.
fn handovers_of(
    show: &ir::Show,
    tracks: &[Track],
    around: &AroundShow,
    handovers_show: &[ShowHandover],
    progress: &crate::progress::Progress,
) -> Vec<Handover> {
    let tl = &show.timeline;
    let period = tl.frame_period;
    let frames = &tl.frames;
    let [climb, _, back, _] = around.moves;
    let (show0, total) = (around.show0, around.total);
    let returned = around.show_last + back.frames;
    // Positions of one frame, gathered from the tracks when a step needs
    // them (no frame-major copy of the whole flight).
    let at = |k: usize| -> Vec<[f64; 3]> { tracks.iter().map(|t| t.positions[k]).collect() };
    let radius = radius_of(show);
    // Each hand-over's clearance is a unit; cancelled: none computed.
    let closest = |from: usize, to: usize| {
        if progress.is_cancelled() {
            return None;
        }
        progress.tick();
        clearance::over(at, from..to.min(total - 1), radius).map(|(k, c)| {
            #[allow(clippy::cast_precision_loss)]
            let t = (k as f64 + c.at) * period;
            (c, t)
        })
    };
    let sq = |from: usize, to: usize| -> f64 { tracks.iter().map(|t| dist2(t.positions[from], t.positions[to])).sum() };
    let spares_at = |k: usize| tracks.iter().filter(|t| matches!(t.roles[k], Role::Park | Role::Dark)).count();
    let mut handovers = vec![Handover {
        kind: HandoverKind::Takeoff,
        name: "takeoff".into(),
        keyframe: Some(0),
        from: 0,
        to: show0,
        method: Method::Optimal,
        squared_distance: sq(0, show0),
        spares: spares_at(show0),
        clearance: closest(climb.frames, show0),
    }];
    for kf in tl.keyframes.iter().skip(1) {
        let Some(e) = first_of_keyframe(frames, kf.index) else { continue };
        let Some(s0) = first_of_keyframe(frames, kf.index - 1) else { continue };
        let (from, to) = (show0 + s0, show0 + e);
        let method =
            handovers_show.iter().find(|(end, _, b)| *b == kf.index && *end <= e).map_or(Method::Kept, |(_, m, _)| *m);
        handovers.push(Handover {
            kind: HandoverKind::Keyframe,
            name: kf.name.clone().unwrap_or_else(|| format!("at {} s", fmt(kf.time))),
            keyframe: Some(kf.index),
            from,
            to,
            method,
            squared_distance: sq(from, to),
            spares: spares_at(to),
            clearance: closest(from, to),
        });
    }
    let last_kf_first = first_of_keyframe(frames, tl.keyframes.len().saturating_sub(1)).unwrap_or(0);
    let from = show0 + last_kf_first;
    handovers.push(Handover {
        kind: HandoverKind::Landing,
        name: "landing".into(),
        keyframe: None,
        from,
        to: total - 1,
        method: if show.assignment.balance_energy.is_some() { Method::Balanced } else { Method::Optimal },
        squared_distance: sq(from, total - 1),
        spares: 0,
        clearance: closest(from, returned),
    });
    handovers
}

/// What being spare costs vehicle `i` of state `st` under a keyframe's
/// spare mode: a vehicle already spare stays as it is (nothing); a drawing
/// one flies to its park position (park) or stays with the formation (dark).
fn spare_cost(st: &State, i: usize, mode: Spare, park: &[[f64; 3]]) -> f64 {
    match (st.slot[i], mode) {
        (Slot::Park | Slot::Dark(_), _) | (Slot::Goal(_), Spare::Dark) => 0.0,
        (Slot::Goal(_), Spare::Park) => dist2(st.pos[i], park[i]),
    }
}

/// The light of goal `g` of a frame (black when unlit or in a dark frame).
fn light(g: &crate::goals::FrameGoals, gi: usize, dark: bool) -> [u8; 3] {
    if dark || !g.lit.get(gi).copied().unwrap_or(false) {
        [0, 0, 0]
    } else {
        g.colours.get(gi).map_or([0, 0, 0], |c| c.to_bytes())
    }
}

/// The first show frame's state, from a hand-over (spares park).
fn place(goal_of: &[Option<u32>], g: &crate::goals::FrameGoals, park: &[[f64; 3]]) -> State {
    let n = goal_of.len();
    let parked = State { pos: park[..n].to_vec(), slot: vec![Slot::Park; n], role: vec![Role::Park; n] };
    place_from(goal_of, g, &parked, park, &[0.0; 3], Spare::Park)
}

/// A state after a hand-over from `from`: drawing vehicles at their goals,
/// spares parked or kept with the formation (moved by `shift`, the move of
/// its centre).
fn place_from(
    goal_of: &[Option<u32>],
    g: &crate::goals::FrameGoals,
    from: &State,
    park: &[[f64; 3]],
    shift: &[f64; 3],
    spare: Spare,
) -> State {
    let n = goal_of.len();
    let c = centroid(&g.positions);
    let mut st = from.clone();
    for i in 0..n {
        if let Some(gi) = goal_of[i] {
            st.pos[i] = g.positions[gi as usize];
            st.slot[i] = Slot::Goal(gi);
            st.role[i] = Role::Draw;
            continue;
        }
        // A vehicle already spare stays as it is; a new spare takes the
        // keyframe's mode.
        let slot = match (from.slot[i], spare) {
            (Slot::Park, _) | (Slot::Goal(_), Spare::Park) => Slot::Park,
            (Slot::Dark(off), _) => Slot::Dark(off),
            (Slot::Goal(_), Spare::Dark) => {
                let p = from.pos[i].vec3() + shift.vec3();
                Slot::Dark((p - c.vec3()).into())
            }
        };
        st.slot[i] = slot;
        match slot {
            Slot::Park => {
                st.pos[i] = park[i];
                st.role[i] = Role::Park;
            }
            Slot::Dark(off) => {
                st.pos[i] = (c.vec3() + off.vec3()).into();
                st.role[i] = Role::Dark;
            }
            Slot::Goal(_) => {}
        }
    }
    st
}

/// A frame of a hand-over move: every vehicle `alpha` of the way along its
/// straight line; moving as a drawing vehicle only if it draws at both ends
/// (lit so by [`recolour`]).
fn between(a: &State, b: &State, alpha: f64) -> State {
    let n = a.pos.len();
    let mut st = b.clone();
    for i in 0..n {
        st.pos[i] = lerp(&a.pos[i], &b.pos[i], alpha);
        let draws = a.role[i] == Role::Draw && b.role[i] == Role::Draw;
        // Spare at both ends in the same way: still spare; anyone else is
        // on the move (to a goal, or to a spare position).
        let spare = matches!((a.slot[i], b.slot[i]), (Slot::Park, Slot::Park) | (Slot::Dark(_), Slot::Dark(_)));
        st.role[i] = if spare {
            b.role[i]
        } else if draws {
            Role::Move
        } else {
            Role::Transit
        };
    }
    st
}

/// A warning for each hand-over whose straight-line clearance is below the
/// fleet's separation.
fn warnings(show: &ir::Show, p: &Plan) -> Vec<AssignError> {
    let sep = show.fleet.vehicle.min_separation;
    let mut out = vec![];
    for h in &p.handovers {
        let Some((c, t)) = h.clearance else { continue };
        if c.distance >= sep {
            continue;
        }
        let (during, span) = match (h.kind, h.keyframe) {
            (HandoverKind::Takeoff, _) => ("the takeoff".to_string(), show.spans.launch.unwrap_or(show.spans.fleet)),
            (HandoverKind::Keyframe, Some(k)) => {
                let kf = &show.timeline.keyframes[k];
                (format!("the move into {}", kf.label()), kf.span)
            }
            _ => ("the landing".to_string(), show.spans.land.or(show.spans.launch).unwrap_or(show.spans.fleet)),
        };
        out.push(AssignError::Close {
            a: c.vehicles[0],
            b: c.vehicles[1],
            distance: format!("{:.2}", c.distance),
            time: format!("{t:.2}"),
            during,
            separation: fmt(sep),
            span,
            help: Some(
                "flying straight at constant speed between their matched positions, these two pass too close; \
                 the trajectory passes must keep them apart. More room between the pads or the goals, or more \
                 time for the move, makes that easier"
                    .into(),
            ),
        });
    }
    out
}

/// `assignment.json`.
///
/// # Errors
/// Serialisation failed (not expected for finite data).
pub fn to_json(show: &ir::Show, p: &Plan) -> Result<String, String> {
    use serde_json::{Value, json};
    let closest = |c: &Option<(Closest, f64)>| match c {
        Some((c, t)) => json!({
            "value": c.distance,
            "limit": show.fleet.vehicle.min_separation,
            "vehicles": c.vehicles,
            "t_s": t,
        }),
        None => Value::Null,
    };
    let handovers: Vec<Value> = p
        .handovers
        .iter()
        .map(|h| {
            json!({
                "kind": h.kind,
                "name": h.name,
                "keyframe": h.keyframe,
                "from_frame": h.from,
                "to_frame": h.to,
                "from_s": p.time(h.from),
                "to_s": p.time(h.to),
                "method": h.method,
                "squared_distance_m2": h.squared_distance,
                "spares": h.spares,
                "clearance_m": closest(&h.clearance),
            })
        })
        .collect();
    let vehicles: Vec<Value> = p
        .tracks
        .iter()
        .enumerate()
        .map(|(i, t)| {
            // Runs of equal roles keep the file readable.
            let mut runs: Vec<Value> = vec![];
            let mut start = 0;
            for k in 1..=t.roles.len() {
                if k == t.roles.len() || t.roles[k] != t.roles[start] {
                    runs.push(json!({"role": t.roles[start], "from_frame": start, "to_frame": k - 1}));
                    start = k;
                }
            }
            json!({
                "id": i,
                "launch": t.launch,
                "landing": t.landing,
                "roles": runs,
                "goals": t.goals.iter().map(|&g| if g == NO_GOAL { Value::Null } else { json!(g) }).collect::<Vec<_>>(),
                "positions": t.positions,
                "colours": t.colours,
            })
        })
        .collect();
    let v = json!({
        "schema_version": ASSIGNMENT_SCHEMA_VERSION,
        "frame_period_s": p.frame_period,
        "frames": p.frames,
        "times_s": (0..p.frames).map(|k| p.time(k)).collect::<Vec<_>>(),
        "show_start_s": p.show_start(),
        "show_start_frame": p.show_frame0,
        "flight_duration_s": p.duration(),
        "phases": p.phases,
        "pad_spacing_m": p.pad_spacing,
        "handovers": handovers,
        "vehicles": vehicles,
    });
    let mut s = serde_json::to_string(&v).map_err(|e| e.to_string())?;
    s.push('\n');
    Ok(s)
}
