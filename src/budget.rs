//! The work a show asks for, estimated from its IR before any pass runs:
//! the points sampled over all frames, the k-means work, the assignment
//! pairs, the simulation's control steps, the verification's pairs, and the
//! peak memory of `showc check` (the passes through `simulate`). A show
//! whose estimated memory exceeds the machine's (Linux `MemTotal`) or
//! `--max-memory` is refused with `showc::budget::memory` (exit 2), saying
//! the figure and what drives it, before a pass has allocated anything.
//!
//! The same estimate gives the run time of each pass on two cores
//! ([`Estimate::seconds`], calibrated on measured runs; see the comment of
//! the model's constants): a run longer than [`LONG_SECONDS`] is warned of
//! with `showc::budget::long` before the passes start, naming what makes it
//! long and how to shorten it. `--verbose` prints both estimates.
//!
//! The memory model is calibrated on the record shows' measured peaks (see
//! the book's scale chapter): a fixed part, a part per vehicle and flight
//! frame (goals, tracks, splines, Bézier pieces, the simulation's paths),
//! a part per sampled point of the largest frame, and a QP per worker that
//! grows with the length of one vehicle's track. It errs high: 1.7 to 2
//! times the measured peaks of `showc check` on the record shows.

use miette::Diagnostic;
use thiserror::Error;

use crate::ir::{self, Shape};
use crate::math::{AsVec3, hypot_len};
use crate::source::Span;
use crate::stage::Stage;

/// Bytes that do not depend on the show (the binary, the standard
/// library, the thread pools).
const FIXED_BYTES: f64 = 60e6;
/// Bytes per vehicle and flight frame: goals, tracks, B-spline control
/// points, Bézier pieces and the simulation's paths and records.
const PER_VEHICLE_FRAME: f64 = 500.0;
/// Bytes per sampled point of the largest frame: the point set, its
/// assignment and the k-d tree, kept for two frames at once.
const PER_POINT: f64 = 160.0;
/// Bytes per knot of one vehicle's QP (variables, cones, the sparse KKT
/// matrix and its factor), one QP per worker.
const PER_QP_KNOT: f64 = 12_000.0;
/// The fewest workers assumed (the pool may be smaller on a small machine).
const WORKERS: f64 = 2.0;

// The run-time model: seconds of each pass on two cores, fitted to
// `showc check --verbose` (`--threads 2`) on the machine the project is
// measured on: the record shows on a quiet machine (the book's scale
// chapter), the small ones shared with other work.
//
// | show | vehicles × flight frames | goals | spline | verify | simulate |
// | --- | --- | --- | --- | --- | --- |
// | fig5_sphere_square | 15 × 229 | 0.12 s | 0.08 s | 0.004 s | 0.55 s |
// | 8 vehicles, a 1,024 s hold | 8 × 2,217 | 0.01 s | 1.2 s | 0.02 s | 7.2 s |
// | 8 vehicles, a 4,096 s hold | 8 × 8,361 | 0.03 s | 5.4 s | 0.17 s | 35.6 s |
// | 8 vehicles, a 16,384 s hold | 8 × 32,937 | 0.12 s | 26.8 s | – | – |
// | 8 vehicles, a shape 4 km away | 8 × 4,737 | 0.01 s | 3.4 s | 0.10 s | 21.9 s |
// | record_1000 | 1,000 × 1,100 | 6.4 s | 6.5 s | 1.6 s | 18.7 s |
// | record_5000 | 5,000 × 1,210 | 49.1 s | 35.0 s | 14.2 s | 105.8 s |
// | record_16000 | 16,000 × 1,317 | 191.2 s | 120.6 s | 57.7 s | 409.8 s |
//
// The spline's QPs share their matrices across the fleet, so each worker
// pays once for a track's set-up (growing a little faster than its
// length, F^1.2) and every vehicle a part per knot. The simulation pays a
// fixed part per control step of the whole fleet (the step's set-up and
// its hand-out to the workers: most of a small fleet's time) and a part
// per vehicle and control step. The fit is within a factor of 1.5 of
// every figure of the table but the small shows' goals, which are short.
// The model gives fig5 1.1 s, record_1000 41.9 s (measured 34.3 s),
// record_5000 4 min (3.5 min), record_16000 12 min (13.6 min); 8 vehicles
// holding for 65,536 s about 12 min (the spline 3 min, the simulation
// 9 min), and a shape 99 km away about 10 min.

/// Goals: seconds per point sampled and per log2 of the fleet (k-means'
/// tree searches).
const GOALS_POINT: f64 = 14e-9;
/// Goals: how many times a point viewpoint's pass the goals take when the
/// goals are optimised for an audience area (its seats, 9 at a keyframe
/// and 3 inside a move): record_1000 with a 500-seat field took 5 to 9
/// times its point viewpoint's pass (the goals chapter).
const GOALS_CROWD: f64 = 6.0;

/// Assign: seconds per vehicle–goal pair of an assignment.
const ASSIGN_PAIR: f64 = 25e-9;
/// Assign: seconds per vehicle-frame of the tracks.
const ASSIGN_FRAME: f64 = 1e-6;
/// Spline: seconds per vehicle-knot.
const SPLINE_KNOT: f64 = 5.8e-6;
/// Spline: a worker's set-up of a track of F knots is `SPLINE_SETUP` ×
/// F^1.2 seconds.
const SPLINE_SETUP: f64 = 5.5e-5;
/// Verify: seconds per vehicle-piece.
const VERIFY_PIECE: f64 = 0.5e-6;
/// Verify: seconds per pair tested in a window.
const VERIFY_PAIR: f64 = 35e-9;
/// Simulate: seconds per control step of the fleet (both runs counted).
const SIM_FLEET_STEP: f64 = 200e-6;
/// Simulate: seconds per vehicle and control step (both runs counted).
const SIM_STEP: f64 = 0.85e-6;
/// Energy: seconds per vehicle and integration step of
/// [`crate::energy::STEP_S`] (an estimate from the power model's
/// operations: a spline evaluation, a wind step and a Newton solve).
const ENERGY_STEP: f64 = 0.4e-6;

/// A run of the passes estimated longer than this, s, is warned of
/// (`showc::budget::long`) before they start: five minutes, past which a
/// user waiting at a terminal or a CI job's log deserves to know why and
/// how to shorten it. No shipped show but record_16000 (13.6 min on two
/// cores) reaches it; record_5000 (3.5 min) does not.
pub const LONG_SECONDS: f64 = 300.0;

/// What a show asks the passes to do.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Vehicles.
    pub vehicles: usize,
    /// The flight's length, s (approach, show and return).
    pub flight_s: f64,
    /// Flight frames per vehicle (the B-spline's knots).
    pub flight_frames: f64,
    /// Points sampled, summed over every goal frame.
    pub points_sampled: f64,
    /// Points of the largest frame.
    pub frame_points: f64,
    /// Point–centre distance evaluations of k-means (points × vehicles ×
    /// iterations, before pruning), summed over frames: an upper bound.
    pub kmeans_work: f64,
    /// Vehicle–goal pairs of the assignments (takeoff, landing and each
    /// change of the vehicle count).
    pub assignment_pairs: f64,
    /// Control steps × vehicles of the two simulation runs.
    pub sim_steps: f64,
    /// Vehicle pairs the verification may have to test per piece window
    /// (neighbours within reach, at most 64 per vehicle), × windows.
    pub verify_pairs: f64,
    /// Peak memory of the passes, bytes.
    pub memory_bytes: f64,
    /// The run time of each pass, s, on two cores (the model's
    /// calibration: the constants below): goals (with the viewpoint), assign,
    /// spline, verify, simulate. The same on any machine, so that what
    /// the show is told does not depend on where it is compiled.
    pub seconds: Vec<(Stage, f64)>,
    /// What the memory is mostly for: `(what, bytes)`, largest first.
    pub parts: Vec<(&'static str, f64)>,
    /// The span most responsible (the longest keyframe hold, the
    /// farthest shape, the fleet), where there is one.
    pub blame: Option<Span>,
    /// How to lower it, in words.
    pub advice: String,
}

/// The budget refused.
#[derive(Debug, Error, Diagnostic)]
pub enum BudgetError {
    /// The estimated memory is more than the machine (or `--max-memory`)
    /// allows.
    #[error("this show needs about {need} of memory to compile, more than the {have} {source_of_limit}")]
    #[diagnostic(code(showc::budget::memory))]
    Memory {
        /// The estimate, formatted.
        need: String,
        /// The limit, formatted.
        have: String,
        /// Where the limit comes from.
        source_of_limit: &'static str,
        /// The span responsible.
        #[label("{label}")]
        span: Option<Span>,
        /// What the label says.
        label: String,
        /// How to lower it.
        #[help]
        help: Option<String>,
    },
}

/// A warning of the budget: the show is admitted, but will take long.
#[derive(Debug, Error, Diagnostic)]
pub enum BudgetWarning {
    /// The passes' estimated run time is over [`LONG_SECONDS`].
    #[error("this show will take about {time} to compile (estimated for two cores), {most} of it in the {stage} pass")]
    #[diagnostic(code(showc::budget::long), severity(Warning))]
    Long {
        /// The estimate, formatted.
        time: String,
        /// The share of the longest pass, formatted.
        most: String,
        /// The longest pass.
        stage: &'static str,
        /// The span responsible.
        #[label("{label}")]
        span: Option<Span>,
        /// What the label says.
        label: String,
        /// How to lower it.
        #[help]
        help: Option<String>,
    },
}

impl Estimate {
    /// The estimated run time of the passes through `through`, s.
    #[must_use]
    pub fn seconds_through(&self, through: Stage) -> f64 {
        self.seconds.iter().filter(|(s, _)| *s <= through).map(|(_, t)| t).sum()
    }
}

/// [`GOALS_CROWD`] for a show whose goals are optimised for an audience
/// area, else 1.
fn crowd_factor(ir: &ir::Show) -> f64 {
    if ir.viewpoints.iter().any(|v| v.optimised() && v.area.is_some()) { GOALS_CROWD } else { 1.0 }
}

/// The warning for a run of the passes through `through` estimated to take
/// longer than [`LONG_SECONDS`]: how long, the pass that takes most of it,
/// what makes it long (the frames, the vehicles, the flight's length) and
/// how to lower it. `None` for a shorter run.
#[must_use]
pub fn long(est: &Estimate, through: Stage) -> Option<BudgetWarning> {
    let total = est.seconds_through(through);
    if total.is_nan() || total <= LONG_SECONDS {
        return None;
    }
    let (stage, most) = est
        .seconds
        .iter()
        .filter(|(s, _)| *s <= through)
        .fold((Stage::Simulate, 0.0), |(bs, bt), &(s, t)| if t > bt { (s, t) } else { (bs, bt) });
    Some(BudgetWarning::Long {
        time: fmt_duration(total),
        most: fmt_duration(most),
        stage: stage.name(),
        span: est.blame,
        label: format!(
            "{} vehicles × {} flight frames ({} s of flight)",
            est.vehicles,
            fmt1(est.flight_frames.round()),
            fmt1(est.flight_s.round())
        ),
        help: Some(format!(
            "{}; the run time follows vehicles × flight frames (the spline and the simulation); `--verbose` prints the estimate per pass",
            est.advice
        )),
    })
}

/// `12 min`, `1.5 h`, `40 s`.
#[must_use]
pub fn fmt_duration(s: f64) -> String {
    if !s.is_finite() {
        "an unbounded time".into()
    } else if s >= 5400.0 {
        format!("{} h", fmt1((s / 360.0).round() / 10.0))
    } else if s >= 90.0 {
        format!("{} min", fmt1((s / 60.0).round()))
    } else {
        format!("{} s", fmt1(s))
    }
}

/// Estimates the work and memory of the passes on `ir`.
#[must_use]
#[allow(clippy::cast_precision_loss)]
pub fn estimate(ir: &ir::Show) -> Estimate {
    let n = ir.fleet.count as f64;
    let period = ir.timeline.frame_period.max(1e-3);
    let frames = ir.timeline.frames.len() as f64;
    let show_s = (ir.timeline.end() - ir.timeline.keyframes.first().map_or(0.0, |k| k.time)).max(0.0);
    let (_, far_span) = ir
        .timeline
        .keyframes
        .iter()
        .flat_map(|k| k.actors.iter())
        .map(|a| (a.shape.reach(), a.span))
        .fold((0.0, None), |(m, s), (r, sp)| if r > m { (r, Some(sp)) } else { (m, s) });
    // The takeoff and landing as the assignment times them (the same
    // function), the goals stood in for by the first and last keyframes'
    // shapes, at the point of a ball around them nearest each pad. A phase
    // it refuses stops the flight there: the passes after it do not run.
    let pads = ir.fleet.count.min(ir.launch.positions.len()).min(ir.landing.positions.len());
    let (launch, spots) = (&ir.launch.positions[..pads], &ir.landing.positions[..pads]);
    let near = |k: Option<&ir::Keyframe>, pads: &[[f64; 3]]| -> Vec<[f64; 3]> {
        let b = k.map_or(([0.0; 3], 0.0), |k| ball_of(k.actors.iter().map(|a| &a.shape)));
        pads.iter().map(|p| nearest_in_ball(b, p)).collect()
    };
    let first = near(ir.timeline.keyframes.first(), launch);
    let last = near(ir.timeline.keyframes.last(), spots);
    let phases = crate::assign::ground_moves(ir, launch, &first, &last, spots);
    let refused = phases.iter().any(crate::assign::GroundMove::refused);
    let travel_s = if refused { 0.0 } else { phases.iter().map(crate::assign::GroundMove::seconds).sum() };
    // The longest way from a pad to the shapes or back, m.
    let far = launch
        .iter()
        .zip(&first)
        .chain(spots.iter().zip(&last))
        .map(|(p, q)| hypot_len((p.vec3() - q.vec3()).as_slice()))
        .fold(0.0, f64::max);
    let flight_s = show_s + travel_s + 10.0;
    let flight_frames = flight_s / period;
    let ppv = ir.sampling.points_per_vehicle as f64;
    let frame_points = ir.timeline.frames.iter().map(|f| f.vehicles as f64).fold(0.0, f64::max) * ppv;
    let points_sampled = frames * n * ppv;
    let iters = ir.sampling.max_iterations.min(100) as f64;
    let kmeans_work = points_sampled * n.min(64.0) * iters;
    let changes = 2.0 + ir.timeline.keyframes.windows(2).filter(|w| w[0].vehicles != w[1].vehicles).count() as f64;
    let assignment_pairs = changes * n * n;
    let ctrl = ir.simulation.control_rate.max(1.0);
    let sim_steps = 2.0 * (flight_s + 5.0) * ctrl * n;
    let verify_pairs = n * n.min(64.0) * flight_frames;
    let per_frame = n * flight_frames * PER_VEHICLE_FRAME;
    let points = frame_points * PER_POINT;
    let workers = (rayon::current_num_threads() as f64).max(WORKERS).min(n.max(1.0));
    let qp = flight_frames * PER_QP_KNOT * workers;
    let memory_bytes = FIXED_BYTES + per_frame + points + qp;
    let mut parts = vec![
        ("vehicles × flight frames (goals, tracks, splines, simulation)", per_frame),
        ("the sampled points of the largest frame", points),
        ("one trajectory QP per worker", qp),
    ];
    parts.sort_by(|a, b| b.1.total_cmp(&a.1));
    // The longest hold, if the show's length is mostly holds.
    let hold = ir.timeline.keyframes.iter().max_by(|a, b| a.hold.total_cmp(&b.hold));
    let (blame, advice) = if travel_s > show_s && far > 5_000.0 && far_span.is_some() {
        (
            far_span,
            format!(
                "the vehicles fly {} km to reach the farthest shape and back; place the shapes nearer the pads",
                fmt1(far / 1000.0)
            ),
        )
    } else if let Some(h) = hold.filter(|h| h.hold > show_s / 2.0) {
        (
            Some(h.span),
            format!("the hold of {} s is most of the flight; shorten it (or lower the frame rate)", fmt1(h.hold)),
        )
    } else {
        (
            Some(ir.spans.fleet),
            format!(
                "{} vehicles × {} flight frames; fly fewer vehicles, a shorter show, or fewer frames (`frames 1 Hz`)",
                ir.fleet.count,
                fmt1(flight_frames)
            ),
        )
    };
    let knots = n * flight_frames;
    let setups = n.min(WORKERS) * SPLINE_SETUP * flight_frames.max(0.0).powf(1.2);
    let fleet_steps = if n > 0.0 { sim_steps / n } else { 0.0 };
    // A takeoff or a return longer than the assignment's longest phase is
    // refused there (`showc::assign::too_slow`, at once): the passes after
    // it do not run, and take no time.
    let after_assign = if refused { 0.0 } else { 1.0 };
    let seconds = vec![
        (Stage::Goals, points_sampled * GOALS_POINT * n.max(2.0).log2() * crowd_factor(ir)),
        (Stage::Assign, assignment_pairs * ASSIGN_PAIR + knots * ASSIGN_FRAME),
        (Stage::Spline, after_assign * (knots * SPLINE_KNOT + setups)),
        (Stage::Verify, after_assign * (knots * VERIFY_PIECE + verify_pairs * VERIFY_PAIR)),
        (Stage::Simulate, after_assign * (fleet_steps * SIM_FLEET_STEP + sim_steps * SIM_STEP)),
        (Stage::Energy, after_assign * n * flight_s / crate::energy::STEP_S * ENERGY_STEP),
    ];
    Estimate {
        vehicles: ir.fleet.count,
        flight_s,
        flight_frames,
        points_sampled,
        frame_points,
        kmeans_work,
        assignment_pairs,
        sim_steps,
        verify_pairs,
        memory_bytes,
        seconds,
        parts,
        blame,
        advice,
    }
}

/// A ball (centre, radius, m) holding every point of `shapes`: each
/// shape's translations followed down to its parts, a rotated part taken
/// about the origin.
fn ball_of<'a>(shapes: impl Iterator<Item = &'a Shape>) -> ([f64; 3], f64) {
    let balls: Vec<([f64; 3], f64)> = shapes.map(ball).collect();
    enclose(&balls)
}

/// A ball holding the balls `balls`: about their centres' mean.
fn enclose(balls: &[([f64; 3], f64)]) -> ([f64; 3], f64) {
    if balls.is_empty() {
        return ([0.0; 3], 0.0);
    }
    #[allow(clippy::cast_precision_loss)]
    let m = balls.len() as f64;
    let mut c = [0.0; 3];
    for (b, _) in balls {
        for (x, y) in c.iter_mut().zip(b) {
            *x += y / m;
        }
    }
    let r = balls.iter().map(|(b, r)| hypot_len((b.vec3() - c.vec3()).as_slice()) + r).fold(0.0, f64::max);
    (c, r)
}

/// A ball (centre, radius, m) holding every point of `s`.
fn ball(s: &Shape) -> ([f64; 3], f64) {
    match s {
        Shape::Translate { offset, shape } => {
            let (c, r) = ball(shape);
            ([c[0] + offset[0], c[1] + offset[1], c[2] + offset[2]], r)
        }
        Shape::Scale { factors, shape } => {
            let (c, r) = ball(shape);
            let k = factors.iter().fold(0.0_f64, |a, f| a.max(f.abs()));
            ([c[0] * factors[0], c[1] * factors[1], c[2] * factors[2]], r * k)
        }
        Shape::Rotate { shape, .. } => {
            let (c, r) = ball(shape);
            ([0.0; 3], hypot_len(&c) + r)
        }
        Shape::Colour { shape, .. } | Shape::Dark(shape) => ball(shape),
        Shape::Union(parts) => enclose(&parts.iter().map(ball).collect::<Vec<_>>()),
        other => ([0.0; 3], other.reach()),
    }
}

/// The point of the ball `(c, r)` nearest `p` (`p` itself inside it).
fn nearest_in_ball((c, r): ([f64; 3], f64), p: &[f64; 3]) -> [f64; 3] {
    let d = p.vec3() - c.vec3();
    let len = hypot_len(d.as_slice());
    if len <= r {
        return *p;
    }
    let k = r / len;
    [c[0] + d[0] * k, c[1] + d[1] * k, c[2] + d[2] * k]
}

/// Refuses the show when the estimate's memory exceeds `max_bytes` (the
/// `--max-memory` flag) or, without it, the machine's memory.
///
/// # Errors
/// [`BudgetError::Memory`] with the figure, the limit and how to lower it.
pub fn check(ir: &ir::Show, est: &Estimate, max_bytes: Option<u64>) -> Result<(), BudgetError> {
    let (limit, source_of_limit) = match max_bytes {
        Some(b) => (Some(b), "allowed (`--max-memory`)"),
        None => (machine_memory(), "this machine has"),
    };
    let Some(limit) = limit else { return Ok(()) };
    #[allow(clippy::cast_precision_loss)]
    let have = limit as f64;
    if est.memory_bytes.is_finite() && est.memory_bytes <= have {
        return Ok(());
    }
    let biggest = est.parts.first().map_or("", |p| p.0);
    let _ = ir;
    Err(BudgetError::Memory {
        need: fmt_bytes(est.memory_bytes),
        have: fmt_bytes(have),
        source_of_limit,
        span: est.blame,
        label: format!("most of it: {biggest}"),
        help: Some(format!(
            "{} ({} flight frames of {} vehicles, {} s of flight)",
            est.advice,
            fmt1(est.flight_frames),
            est.vehicles,
            fmt1(est.flight_s)
        )),
    })
}

/// The machine's memory, bytes (Linux `MemTotal`; `None` elsewhere).
#[must_use]
pub fn machine_memory() -> Option<u64> {
    proc_bytes("/proc/meminfo", "MemTotal:")
}

/// The process's peak resident memory so far, bytes (Linux `VmHWM`;
/// `None` elsewhere).
#[must_use]
pub fn peak_memory() -> Option<u64> {
    proc_bytes("/proc/self/status", "VmHWM:")
}

/// The figure of the line starting with `key` in the Linux file `path`
/// (`KEY: N kB`), bytes.
fn proc_bytes(path: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

/// Parses a size such as `4GB`, `512 MB`, `1.5GiB` or `1000000` (bytes).
///
/// # Errors
/// A sentence saying what a size looks like.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let x: f64 = num.parse().map_err(|_| format!("`{text}` is not a size: write it as 4GB, 512MB or 1.5GiB"))?;
    let k = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "kb" | "k" => 1e3,
        "mb" | "m" => 1e6,
        "gb" | "g" => 1e9,
        "tb" | "t" => 1e12,
        "kib" => 1024.0,
        "mib" => 1024.0 * 1024.0,
        "gib" => 1024.0 * 1024.0 * 1024.0,
        "tib" => 1024.0 * 1024.0 * 1024.0 * 1024.0,
        _ => return Err(format!("`{unit}` is not a unit of size: use B, kB, MB, GB, TB (or KiB, MiB, GiB, TiB)")),
    };
    let bytes = x * k;
    if !(1.0..1.8e19).contains(&bytes) {
        return Err(format!("`{text}` is not a size a machine has"));
    }
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    Ok(bytes as u64)
}

/// `1.2 GB`, `340 MB`.
#[must_use]
pub fn fmt_bytes(b: f64) -> String {
    if !b.is_finite() {
        return "an unbounded amount".into();
    }
    if b >= 1e10 {
        format!("{:.0} GB", b / 1e9)
    } else if b >= 1e9 {
        format!("{} GB", fmt1(b / 1e9))
    } else {
        format!("{} MB", fmt1(b / 1e6))
    }
}

fn fmt1(x: f64) -> String {
    if x.abs() >= 1e6 {
        return format!("{x:.3e}");
    }
    let s = format!("{x:.1}");
    s.strip_suffix(".0").map_or(s.clone(), str::to_string)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lowered(fleet: usize, hold_s: u32, x: &str) -> ir::Show {
        let text = format!(
            "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"s\" {{\n    fleet {fleet} × paper_quadrotor\n    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)\n    frames 2 Hz\n    at 0 s hold {hold_s} s {{ sphere(radius: 3 m) at ({x}, 0 m, 10 m) }}\n    land\n}}\n"
        );
        let c = crate::driver::compile_bytes("s.show", text.as_bytes(), None);
        assert!(!c.diags.has_errors(), "{:?}", c.diags);
        c.ir.unwrap()
    }

    #[test]
    fn a_long_hold_or_a_far_shape_is_warned_of_and_a_small_show_is_not() {
        // The two cases: a 65,536 s hold and a shape 99 km away.
        for ir in [lowered(8, 65_536, "0 m"), lowered(8, 1, "99 km")] {
            let est = estimate(&ir);
            let total = est.seconds_through(Stage::LAST);
            assert!(total > LONG_SECONDS, "{total} s");
            let w = long(&est, Stage::LAST).unwrap();
            let text = w.to_string();
            assert!(text.contains("min"), "{text}");
            let help = miette::Diagnostic::help(&w).map(|h| h.to_string()).unwrap_or_default();
            assert!(help.contains("shorten") || help.contains("nearer"), "{help}");
            // Only the passes asked for count: through the goals it is short.
            assert!(long(&est, Stage::Viewpoint).is_none());
            assert!(long(&est, Stage::Lower).is_none());
        }
        // A vehicle too slow for its takeoff is refused by the assignment
        // at once: not a long run.
        let text = "import std::shapes::sphere\nvehicle snail {\n    radius 0.2 m\n    height 0.3 m\n    max_speed 0.000001 m/s\n    max_accel 2 m/s²\n}\nshow \"Slow\" {\n    fleet 4 × snail\n    at 0 s { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }\n}\n";
        let c = crate::driver::compile_bytes("s.show", text.as_bytes(), None);
        assert!(!c.diags.has_errors(), "{:?}", c.diags);
        let est = estimate(c.ir.as_ref().unwrap());
        assert!(long(&est, Stage::LAST).is_none(), "{:?}", est.seconds);
        let small = estimate(&lowered(8, 60, "0 m"));
        assert!(small.seconds_through(Stage::LAST) < 60.0, "{:?}", small.seconds);
        assert!(long(&small, Stage::LAST).is_none());
    }

    #[test]
    fn a_crowd_optimised_for_costs_the_goals_more_than_a_point() {
        let mut ir = lowered(8, 60, "0 m");
        let goals = |ir: &ir::Show| estimate(ir).seconds.iter().find(|(s, _)| *s == Stage::Goals).unwrap().1;
        let alone = goals(&ir);
        let area = crate::ir::Area {
            corners: vec![[-30.0, -60.0], [30.0, -60.0], [30.0, -40.0], [-30.0, -40.0]],
            eye_height: 1.7,
            spacing: 2.0,
        };
        let mut v = crate::ir::Viewpoint {
            name: "field".into(),
            position: area.centre(),
            weight: None,
            fov: crate::ir::DEFAULT_FOV,
            span: Span::default(),
            fov_span: None,
            area: Some(area),
            share: None,
        };
        // Watched only: no optimisation, no more time.
        ir.viewpoints = vec![v.clone()];
        assert_eq!(goals(&ir), alone);
        v.weight = Some(0.5);
        ir.viewpoints = vec![v];
        assert!((goals(&ir) - GOALS_CROWD * alone).abs() < 1e-9 * alone);
    }

    #[test]
    fn pads_and_a_shape_far_from_the_origin_are_timed_from_each_other() {
        // Pads and the shape 5 km from the origin, metres apart: the
        // takeoff is short, as the assignment times it. Measured from the
        // origin (10 km at 0.1 m/s, over the 50,000 s a phase may last at
        // 2 Hz), it was predicted refused, and the long run not warned of.
        let text = |hold: u32| {
            format!(
                "import std::shapes::sphere\nvehicle snail {{\n    radius 0.2 m\n    height 0.3 m\n    max_speed 0.1 m/s\n    max_accel 2 m/s²\n}}\nshow \"Far\" {{\n    fleet 8 × snail\n    launch grid(spacing: 2 m) at (5 km, 0 m, 0 m)\n    frames 2 Hz\n    at 0 s hold {hold} s {{ sphere(radius: 3 m) at (5 km, 0 m, 10 m) }}\n    land\n}}\n"
            )
        };
        let of = |est: &Estimate, s: Stage| est.seconds.iter().find(|(x, _)| *x == s).map_or(0.0, |x| x.1);
        let mut c = crate::driver::compile_bytes("far.show", text(2).as_bytes(), None);
        assert!(!c.diags.has_errors(), "{:?}", c.diags);
        let est = estimate(c.ir.as_ref().unwrap());
        assert!(of(&est, Stage::Spline) > 0.0, "{:?}", est.seconds);
        assert!(est.flight_s < 2_000.0, "{} s", est.flight_s);
        let _ = crate::driver::run_passes(&mut c, Stage::Assign);
        let codes = c.diags.codes();
        assert!(!codes.iter().any(|k| k == "showc::assign::too_slow"), "{codes:?}");
        let c = crate::driver::compile_bytes("far.show", text(65_536).as_bytes(), None);
        let est = estimate(c.ir.as_ref().unwrap());
        assert!(of(&est, Stage::Spline) > 0.0, "{:?}", est.seconds);
        assert!(long(&est, Stage::LAST).is_some(), "{:?}", est.seconds);
    }

    #[test]
    fn the_model_is_within_its_stated_factor_of_the_measured_runs() {
        // (hold s, measured spline s, measured simulate s): the table of the
        // model's comment, 8 vehicles on two cores.
        for (hold, spline, sim) in [(1024, 1.2, 7.2), (4096, 5.4, 35.6)] {
            let est = estimate(&lowered(8, hold, "0 m"));
            let of = |s: Stage| est.seconds.iter().find(|(x, _)| *x == s).map_or(0.0, |x| x.1);
            for (model, measured) in [(of(Stage::Spline), spline), (of(Stage::Simulate), sim)] {
                let ratio: f64 = model / measured;
                assert!((1.0 / 1.5..=1.5).contains(&ratio), "hold {hold}: {model} s against {measured} s");
            }
        }
    }

    #[test]
    fn durations_read_as_people_say_them() {
        assert_eq!(fmt_duration(0.04), "0 s");
        assert_eq!(fmt_duration(42.0), "42 s");
        assert_eq!(fmt_duration(720.0), "12 min");
        assert_eq!(fmt_duration(22_320.0), "6.2 h");
        assert_eq!(fmt_duration(f64::INFINITY), "an unbounded time");
    }

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("4GB"), Ok(4_000_000_000));
        assert_eq!(parse_size("512 MB"), Ok(512_000_000));
        assert_eq!(parse_size("1GiB"), Ok(1 << 30));
        assert_eq!(parse_size("100"), Ok(100));
        assert!(parse_size("lots").is_err());
        assert!(parse_size("4 parsecs").is_err());
        assert!(parse_size("0GB").is_err());
        assert!(parse_size("1e400GB").is_err());
    }
}
