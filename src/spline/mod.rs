//! The spline pass: each vehicle's planned positions (the assignment pass's
//! frames, Δt̃ apart) become a uniform cubic B-spline, corrected by the
//! convex QP of the paper's section IV ([`qp`]) so that its speed and
//! acceleration stay within the fleet's limits, then checked between the
//! samples and tightened where a limit is exceeded there.
//!
//! Knot k of a vehicle's spline falls at flight frame k (time k·Δt̃); its
//! control points are the planned positions, padded at both ends, and the
//! spline starts at rest on the launch pad and ends at rest on the landing
//! spot. The curve passes near its goals, not through them (the paper's
//! choice: no oscillation); how near is reported as the shape fidelity.

use serde::{Deserialize, Serialize};
pub mod basis;
pub mod bezier;
mod check;
mod explain;
mod fit;
pub mod qp;
mod raise;

use miette::Diagnostic;
use rayon::prelude::*;
use thiserror::Error;

pub use check::{Excess, check};
use explain::explain;
pub use fit::{ACTIVE_MIN_KNOTS, UNCONSTRAINED, fit, fit_until, lazy_structure, limits, sample_times};

use crate::assign::{Plan, Role};
use crate::ir;
use crate::source::Span;

/// The shared tolerance of the limits: a spline passes when every speed and
/// acceleration is at most the limit × (1 + `LIMIT_TOLERANCE`).
pub const LIMIT_TOLERANCE: f64 = 1e-6;

/// The QP is solved against the limits × (1 − `SOLVE_MARGIN`), so that the
/// solver's own tolerance lands below the limit.
pub const SOLVE_MARGIN: f64 = 1e-6;

/// Solves per vehicle at most: the first, one with samples added where the
/// spline exceeds a limit between samples, then with those segments bounded
/// for every t.
pub const MAX_ROUNDS: usize = 6;

/// Segments whose goals come within this fraction of a speed limit have
/// speed rows from the first solve.
const PREDICT: f64 = 0.1;

impl crate::diag::Suggest for SplineError {
    fn suggestions(&self) -> Vec<crate::diag::Suggestion> {
        match self {
            SplineError::Infeasible { suggestions, .. } => suggestions.clone(),
            SplineError::Inexact { .. } => vec![],
        }
    }
}

impl crate::diag::Finding for SplineError {}

/// What the spline pass reads.
pub struct Input<'a> {
    /// The show.
    pub ir: &'a ir::Show,
    /// The assignment's plan.
    pub plan: &'a Plan,
}

/// The spline pass ([`solve`]), in the stages' shape.
pub struct SplinePass;

impl crate::stage::Pass for SplinePass {
    const STAGE: crate::stage::Stage = crate::stage::Stage::Spline;
    type Input<'a> = Input<'a>;
    type Output = Splines;

    fn run(input: &Input<'_>, progress: &crate::progress::Progress) -> crate::stage::StageOutput<Splines> {
        crate::stage::StageOutput::from(solve(input.ir, input.plan, progress)).unless_cancelled(Self::STAGE, progress)
    }
}

impl From<Outcome> for crate::stage::StageOutput<Splines> {
    fn from(o: Outcome) -> Self {
        let d = crate::diag::Diagnostics::findings(o.diagnostics);
        crate::stage::StageOutput::new(crate::stage::Stage::Spline, o.splines, d, o.seconds)
    }
}

/// Diagnostics of the spline pass.
#[derive(Debug, Error, Diagnostic, Clone)]
pub enum SplineError {
    /// A move is faster than the vehicles can fly.
    #[error("{what}")]
    #[diagnostic(code(showc::spline::infeasible))]
    Infeasible {
        /// The whole message.
        what: String,
        /// The keyframe that needs more time (or the statement).
        #[label("{label}")]
        span: Span,
        /// Its label.
        label: String,
        /// The keyframe the move starts from.
        #[label("from here")]
        from: Option<Span>,
        /// What to change.
        #[help]
        help: Option<String>,
        /// The edits that fix it.
        suggestions: Vec<crate::diag::Suggestion>,
    },
    /// The solver did not report `Solved`, but the result passes the dense
    /// check of every limit: kept, with this warning.
    #[error(
        "the trajectory of vehicle {vehicle} was accepted after the solver stopped with {status}: every limit was re-checked and holds"
    )]
    #[diagnostic(code(showc::spline::inexact), severity(Warning))]
    Inexact {
        /// The vehicle.
        vehicle: usize,
        /// The solver's status.
        status: String,
        /// The fleet statement.
        #[label("this fleet")]
        span: Span,
    },
}

/// A uniform cubic B-spline on the flight-time axis: knot k at k·period.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spline {
    /// Time between knots, s.
    pub period: f64,
    /// Control points (knots + 2).
    pub control: Vec<[f64; 3]>,
}

fn comb(w: &[f64; 4], c: &[[f64; 3]]) -> [f64; 3] {
    std::array::from_fn(|d| w[0] * c[0][d] + w[1] * c[1][d] + w[2] * c[2][d] + w[3] * c[3][d])
}

impl Spline {
    /// Knots.
    #[must_use]
    pub fn knots(&self) -> usize {
        self.control.len().saturating_sub(2)
    }

    /// Segments (knots − 1).
    #[must_use]
    pub fn segments(&self) -> usize {
        self.knots().saturating_sub(1)
    }

    /// The segment and local time of flight time `t` (clamped).
    #[must_use]
    pub fn locate(&self, t: f64) -> (usize, f64) {
        let segs = self.segments().max(1);
        let u = (t / self.period).clamp(0.0, segs as f64);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let i = (u.floor() as usize).min(segs - 1);
        #[allow(clippy::cast_precision_loss)]
        (i, u - i as f64)
    }

    /// The four control points of a segment (the last repeated when the
    /// spline has fewer than four: a flight of one frame stays put).
    fn points(&self, seg: usize) -> [[f64; 3]; 4] {
        let last = self.control.len().saturating_sub(1);
        std::array::from_fn(|a| self.control.get((seg + a).min(last)).copied().unwrap_or([0.0; 3]))
    }

    /// Position at flight time `t`, m.
    #[must_use]
    pub fn position(&self, t: f64) -> [f64; 3] {
        let (i, u) = self.locate(t);
        comb(&basis::weights(u), &self.points(i))
    }

    /// Velocity at flight time `t`, m/s.
    #[must_use]
    pub fn velocity(&self, t: f64) -> [f64; 3] {
        let (i, u) = self.locate(t);
        comb(&basis::d_weights(u), &self.points(i)).map(|x| x / self.period)
    }

    /// Acceleration at flight time `t`, m/s².
    #[must_use]
    pub fn acceleration(&self, t: f64) -> [f64; 3] {
        let (i, u) = self.locate(t);
        comb(&basis::dd_weights(u), &self.points(i)).map(|x| x / (self.period * self.period))
    }

    /// Position, velocity and acceleration at flight time `t`, from one
    /// look-up of the segment: [`Spline::position`], [`Spline::velocity`]
    /// and [`Spline::acceleration`], bit for bit (the same operations).
    #[must_use]
    pub fn state(&self, t: f64) -> [[f64; 3]; 3] {
        let (i, u) = self.locate(t);
        let c = self.points(i);
        [
            comb(&basis::weights(u), &c),
            comb(&basis::d_weights(u), &c).map(|x| x / self.period),
            comb(&basis::dd_weights(u), &c).map(|x| x / (self.period * self.period)),
        ]
    }

    /// Jerk on segment `seg` (constant there), m/s³: the third difference
    /// of its control points over Δt̃³.
    #[must_use]
    pub fn jerk(&self, seg: usize) -> [f64; 3] {
        comb(&qp::JERK_WEIGHTS, &self.points(seg)).map(|x| x / (self.period * self.period * self.period))
    }

    /// Segment `seg` as a cubic Bézier piece on its flight-time interval.
    #[must_use]
    pub fn piece(&self, seg: usize) -> bezier::Piece {
        #[allow(clippy::cast_precision_loss)]
        let t0 = seg as f64 * self.period;
        bezier::Piece::from_bspline(&self.points(seg), t0, t0 + self.period)
    }

    /// Velocity on segment `seg` at local time `u`, m/s.
    fn seg_velocity(&self, seg: usize, u: f64) -> [f64; 3] {
        comb(&basis::d_weights(u), &self.points(seg)).map(|x| x / self.period)
    }

    /// An upper bound of `f(velocity)` on a segment, for `f` convex (a norm)
    /// or linear: the velocity of a segment is a quadratic Bézier curve, in
    /// the convex hull of its three control points, so `f` is at most its
    /// largest value there.
    fn seg_bound(&self, seg: usize, f: &fn([f64; 3]) -> f64) -> f64 {
        let c = self.points(seg);
        let mid: [f64; 3] = std::array::from_fn(|d| (c[2][d] - c[1][d]) / self.period);
        f(self.seg_velocity(seg, 0.0)).max(f(mid)).max(f(self.seg_velocity(seg, 1.0)))
    }

    /// The largest value of `f(velocity)` on a segment and where (local
    /// time): a dense scan then a golden-section refinement around the best
    /// sample. The functions used are polynomials of degree ≤ 4 in u.
    fn seg_max(&self, seg: usize, f: &fn([f64; 3]) -> f64) -> (f64, f64) {
        const N: usize = 64;
        let mut best = (f64::NEG_INFINITY, 0.0);
        for i in 0..=N {
            #[allow(clippy::cast_precision_loss)]
            let u = i as f64 / N as f64;
            let v = f(self.seg_velocity(seg, u));
            if v > best.0 {
                best = (v, u);
            }
        }
        #[allow(clippy::cast_precision_loss)]
        let (mut lo, mut hi) = ((best.1 - 1.0 / N as f64).max(0.0), (best.1 + 1.0 / N as f64).min(1.0));
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..60 {
            let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
            if f(self.seg_velocity(seg, a)) >= f(self.seg_velocity(seg, b)) {
                hi = b;
            } else {
                lo = a;
            }
        }
        let u = 0.5 * (lo + hi);
        let v = f(self.seg_velocity(seg, u));
        if v > best.0 { (v, u) } else { best }
    }
}

/// How a vehicle's QP ended.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Solved and every limit verified.
    Solved,
    /// The solver stopped short of `Solved` but every limit verified.
    Accepted,
    /// Too few frames for a QP: the padded goals as they are.
    Trivial,
    /// No flyable spline found.
    Failed,
}

/// One vehicle's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleSpline {
    /// The spline.
    pub spline: Spline,
    /// How it ended.
    pub status: Status,
    /// The solver's last status, as clarabel names it, or [`UNCONSTRAINED`]
    /// when the last round's optimum was the unconstrained one (no
    /// interior-point solve).
    pub solver_status: String,
    /// Interior-point iterations, all rounds.
    pub iterations: u32,
    /// Solves (1 + tightening rounds).
    pub solves: usize,
    /// ∫ |S̃ − S|² dt over the flight, m²·s (eq. 7–8).
    pub objective: f64,
    /// |S(t_k) − g_k| over the frames where it draws: largest and mean, m.
    pub fidelity_max: f64,
    /// See `fidelity_max`.
    pub fidelity_mean: f64,
    /// Largest speed and acceleration of the spline.
    pub max_speed: f64,
    /// See `max_speed`.
    pub max_accel: f64,
    /// What is exceeded, if it failed.
    pub excess: Vec<Excess>,
}

/// The pass's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Splines {
    /// Time between knots Δt̃, s.
    pub period: f64,
    /// Knots per spline (the plan's frames).
    pub knots: usize,
    /// Speed samples per segment (the paper's k).
    pub speed_samples: usize,
    /// Unknowns and constraint rows of the shared QP.
    pub variables: usize,
    /// See `variables`.
    pub constraints: usize,
    /// Per vehicle.
    pub vehicles: Vec<VehicleSpline>,
}

/// What the pass gives.
#[derive(Debug, Default)]
pub struct Outcome {
    /// The splines (none without a plan).
    pub splines: Option<Splines>,
    /// Errors and warnings.
    pub diagnostics: Vec<SplineError>,
    /// Seconds spent.
    pub seconds: f64,
}

/// Runs the pass on a plan.
#[must_use]
pub fn solve(show: &ir::Show, plan: &Plan, progress: &crate::progress::Progress) -> Outcome {
    let started = std::time::Instant::now();
    let mut out = Outcome::default();
    let v = &show.fleet.vehicle;
    let k = plan.frames;
    let period = plan.frame_period;
    let samples = show.spline.speed_samples.max(1);
    let vehicles: Vec<VehicleSpline>;
    let (mut variables, mut constraints) = (0, 0);
    if k < 3 {
        vehicles = plan
            .tracks
            .iter()
            .map(|t| {
                let mut c = vec![t.positions[0]];
                c.extend_from_slice(&t.positions);
                c.push(t.positions[k - 1]);
                let spline = Spline { period, control: c };
                let (excess, max_speed, max_accel) = check(&spline, v);
                VehicleSpline {
                    spline,
                    status: if excess.is_empty() { Status::Trivial } else { Status::Failed },
                    solver_status: "none".into(),
                    iterations: 0,
                    solves: 0,
                    objective: 0.0,
                    fidelity_max: 0.0,
                    fidelity_mean: 0.0,
                    max_speed,
                    max_accel,
                    excess,
                }
            })
            .collect();
    } else {
        let base = lazy_structure(k, v, period);
        variables = base.variables();
        constraints = base.constraints();
        // A vehicle at a time; cancelled: no further one, and no splines.
        let fitted: Option<Vec<VehicleSpline>> = plan
            .tracks
            .par_iter()
            .map_init(
                || base.solver(),
                |slv, t| {
                    if progress.is_cancelled() {
                        return None;
                    }
                    let draws: Vec<bool> = t.roles.iter().map(|r| *r == Role::Draw).collect();
                    let fitted =
                        fit_until(&t.positions, period, v, &base, slv.as_mut(), &draws, samples, &[], Some(progress));
                    progress.tick();
                    Some(fitted)
                },
            )
            .collect();
        let Some(fitted) = fitted.filter(|_| !progress.is_cancelled()) else {
            out.seconds = started.elapsed().as_secs_f64();
            return out;
        };
        vehicles = fitted;
    }
    for (i, s) in vehicles.iter().enumerate() {
        if s.status == Status::Accepted {
            out.diagnostics.push(SplineError::Inexact {
                vehicle: i,
                status: s.solver_status.clone(),
                span: show.spans.fleet,
            });
        }
    }
    out.diagnostics.extend(explain(show, plan, &vehicles));
    out.splines = Some(Splines { period, knots: k, speed_samples: samples, variables, constraints, vehicles });
    out.seconds = started.elapsed().as_secs_f64();
    out
}

/// `splines.json`.
///
/// # Errors
/// Serialisation failed (not expected for finite data).
pub fn to_json(s: &Splines) -> Result<String, String> {
    use serde_json::json;
    let vehicles: Vec<serde_json::Value> = s
        .vehicles
        .iter()
        .enumerate()
        .map(|(i, v)| {
            json!({
                "id": i,
                "status": v.status,
                "solver_status": v.solver_status,
                "iterations": v.iterations,
                "solves": v.solves,
                "objective_m2s": v.objective,
                "fidelity_m": { "max": v.fidelity_max, "mean": v.fidelity_mean },
                "max_speed_mps": v.max_speed,
                "max_accel_mps2": v.max_accel,
                "excess": v.excess,
                "control_points": v.spline.control,
            })
        })
        .collect();
    let v = json!({
        "schema_version": 1,
        "kind": "uniform_cubic_bspline",
        "knot_period_s": s.period,
        "knots": s.knots,
        "knot_times": "knot k at k * knot_period_s (flight time); segment k spans knots k and k + 1 and uses control points k to k + 3",
        "speed_samples": s.speed_samples,
        "qp": { "variables": s.variables, "constraints": s.constraints },
        "vehicles": vehicles,
    });
    let mut out = serde_json::to_string(&v).map_err(|e| e.to_string())?;
    out.push('\n');
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_is_the_three_evaluations_bit_for_bit() {
        // A short spline (fewer control points than a segment reads), a
        // long one, and times before, inside, on the knots and after.
        let long: Vec<[f64; 3]> = (0..12).map(f64::from).map(|x| [x.sin() * 3.0, x * x * 0.1, 1.0 + x.cos()]).collect();
        for control in [vec![[1.0, 2.0, 3.0], [2.0, 2.5, 3.5]], long] {
            let s = Spline { period: 0.5, control };
            for k in -4..60 {
                let t = f64::from(k) * 0.0937;
                let [p, v, a] = s.state(t);
                assert_eq!(p.map(f64::to_bits), s.position(t).map(f64::to_bits), "t {t}");
                assert_eq!(v.map(f64::to_bits), s.velocity(t).map(f64::to_bits), "t {t}");
                assert_eq!(a.map(f64::to_bits), s.acceleration(t).map(f64::to_bits), "t {t}");
            }
        }
    }
}
