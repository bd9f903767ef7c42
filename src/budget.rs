//! The work a show asks for, estimated from its IR before any pass runs:
//! the points sampled over all frames, the k-means work, the assignment
//! pairs, the simulation's control steps, the verification's pairs, and the
//! peak memory of `showc check` (the passes through `simulate`). A show
//! whose estimated memory exceeds the machine's (Linux `MemTotal`) or
//! `--max-memory` is refused with `showc::budget::memory` (exit 2), saying
//! the figure and what drives it, before a pass has allocated anything.
//!
//! The memory model is calibrated on the record shows' measured peaks (see
//! the book's scale chapter): a fixed part, a part per vehicle and flight
//! frame (goals, tracks, splines, Bézier pieces, the simulation's paths),
//! a part per sampled point of the largest frame, and a QP per worker that
//! grows with the length of one vehicle's track. It errs high: 1.5 to 3.2
//! times the measured peaks of `showc check` on the record shows.

use miette::Diagnostic;
use thiserror::Error;

use crate::ir;
use crate::source::Span;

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

/// Estimates the work and memory of the passes on `ir`.
#[must_use]
#[allow(clippy::cast_precision_loss)]
pub fn estimate(ir: &ir::Show) -> Estimate {
    let n = ir.fleet.count as f64;
    let v = &ir.fleet.vehicle;
    let period = ir.timeline.frame_period.max(1e-3);
    let frames = ir.timeline.frames.len() as f64;
    let show_s = (ir.timeline.end() - ir.timeline.keyframes.first().map_or(0.0, |k| k.time)).max(0.0);
    // The approach and the return: from the pads to the farthest shape and
    // back, at the slower of the speeds, plus the climb.
    let pads = ir.launch.positions.iter().chain(&ir.landing.positions).map(|p| crate::limits::norm(p));
    let pad_reach = pads.fold(0.0, f64::max);
    let (far, far_span) = ir
        .timeline
        .keyframes
        .iter()
        .flat_map(|k| k.actors.iter())
        .map(|a| (a.shape.reach(), a.span))
        .fold((0.0, None), |(m, s), (r, sp)| if r > m { (r, Some(sp)) } else { (m, s) });
    let speed = v.max_horizontal_speed.min(v.max_speed).max(1e-3);
    let climb = v.max_climb.min(v.max_descent).max(1e-3);
    let travel_s = 2.0 * ((far + pad_reach) / speed + ir.site.max_altitude.min(far + 100.0) / climb);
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
        parts,
        blame,
        advice,
    }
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

/// Estimates the work of a compiled show and pushes the refusal, if any,
/// into its diagnostics (so that no pass runs): what `showc build` and
/// `showc check` do right after lowering. `None` when nothing was lowered.
pub fn apply(c: &mut crate::driver::Compiled, max_bytes: Option<u64>) -> Option<Estimate> {
    let ir = c.ir.as_ref()?;
    if c.diags.has_errors() {
        return None;
    }
    let est = estimate(ir);
    if let Err(e) = check(ir, &est, max_bytes) {
        c.diags.push(e);
    }
    Some(est)
}

/// The machine's memory, bytes (Linux `MemTotal`; `None` elsewhere).
#[must_use]
pub fn machine_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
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
