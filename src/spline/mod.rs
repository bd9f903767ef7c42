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
pub mod qp;

use clarabel::solver::SolverStatus;
use miette::Diagnostic;
use rayon::prelude::*;
use thiserror::Error;

use crate::assign::{Plan, Role};
use crate::ir;
use crate::limits::{self, Limit};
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
        solve(input.ir, input.plan, progress).into()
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

/// A limit exceeded by a solved spline.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Excess {
    /// Which limit: its check's name in the table of vehicle limits
    /// ([`crate::limits::VehicleLimit::check`]): "speed",
    /// "horizontal_speed", "climb", "descent", "acceleration",
    /// "vertical_acceleration", "jerk".
    #[serde(deserialize_with = "crate::text::interned")]
    pub check: crate::text::StaticStr,
    /// The segment.
    pub segment: usize,
    /// Local time in it.
    pub at: f64,
    /// The value.
    pub value: f64,
    /// The limit.
    pub limit: f64,
}

/// A speed limit: its name, its value and what it limits of a velocity.
type SpeedCheck = (&'static str, f64, fn([f64; 3]) -> f64);

/// The speed limits of a vehicle.
fn speed_checks(v: &ir::Vehicle) -> [SpeedCheck; 4] {
    [
        ("speed", v.max_speed, |x| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()),
        ("horizontal_speed", v.max_horizontal_speed, |x| x[0].hypot(x[1])),
        ("climb", v.max_climb, |x| x[2]),
        ("descent", v.max_descent, |x| -x[2]),
    ]
}

/// Every limit a spline exceeds (beyond the tolerance), speeds between the
/// samples included; and the largest speed and acceleration.
#[must_use]
pub fn check(s: &Spline, v: &ir::Vehicle) -> (Vec<Excess>, f64, f64) {
    let mut out = vec![];
    let over = |value: f64, limit: f64| value > limit * (1.0 + LIMIT_TOLERANCE);
    let (mut vmax, mut amax) = (0.0f64, 0.0f64);
    for seg in 0..s.segments() {
        for (check, limit, f) in speed_checks(v) {
            // The hull bound settles most segments without a search: one
            // that cannot exceed the limit (nor, for the speed, the largest
            // speed so far) needs no more.
            let bound = s.seg_bound(seg, &f);
            let settled = !over(bound, limit) && (check != "speed" || bound <= vmax);
            if settled {
                continue;
            }
            let (value, at) = s.seg_max(seg, &f);
            if check == "speed" {
                vmax = vmax.max(value);
            }
            if over(value, limit) {
                out.push(Excess { check, segment: seg, at, value, limit });
            }
        }
    }
    // Acceleration is linear on a segment: its extremes are at the knots.
    for k in 0..s.knots() {
        #[allow(clippy::cast_precision_loss)]
        let a = s.acceleration(k as f64 * s.period);
        let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        amax = amax.max(norm);
        let seg = k.min(s.segments().saturating_sub(1));
        let at = if k < s.segments() { 0.0 } else { 1.0 };
        if over(norm, v.max_accel) {
            out.push(Excess { check: "acceleration", segment: seg, at, value: norm, limit: v.max_accel });
        }
        if over(a[2].abs(), v.max_vertical_accel) {
            out.push(Excess {
                check: "vertical_acceleration",
                segment: seg,
                at,
                value: a[2].abs(),
                limit: v.max_vertical_accel,
            });
        }
    }
    // Jerk is constant on a segment.
    if let Some(limit) = v.max_jerk {
        for seg in 0..s.segments() {
            let j = s.jerk(seg);
            let value = (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]).sqrt();
            if over(value, limit) {
                out.push(Excess { check: crate::limits::JERK_CHECK, segment: seg, at: 0.5, value, limit });
            }
        }
    }
    (out, vmax, amax)
}

/// Whether an excess is of a speed limit (the ones bounded at samples,
/// which more samples can settle); acceleration and jerk are bounded
/// everywhere from the first solve.
fn is_speed(e: &Excess) -> bool {
    crate::limits::VehicleLimit::of_check(e.check).is_some_and(|l| l.limit.dim == crate::units::Dim::SPEED)
}

/// Segments whose speed (any of the speed limits) comes within `frac` of
/// its limit somewhere.
fn near_limit(s: &Spline, v: &ir::Vehicle, frac: f64) -> Vec<usize> {
    (0..s.segments())
        .filter(|&seg| {
            speed_checks(v).iter().any(|(_, limit, f)| {
                let near = limit * (1.0 - frac);
                s.seg_bound(seg, f) > near && s.seg_max(seg, f).0 > near
            })
        })
        .collect()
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
    /// The solver's last status, as clarabel names it.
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

/// The limits in B-spline units for a frame period.
#[must_use]
pub fn limits(v: &ir::Vehicle, period: f64) -> qp::Limits {
    let m = 1.0 - SOLVE_MARGIN;
    let below = |x: f64| (x < v.max_speed).then_some(x * period * m);
    qp::Limits {
        speed: v.max_speed * period * m,
        horizontal: below(v.max_horizontal_speed),
        climb: below(v.max_climb),
        descent: below(v.max_descent),
        accel: v.max_accel * period * period * m,
        vertical_accel: v.max_vertical_accel.min(v.max_accel) * period * period * m,
        jerk: v.max_jerk.map(|j| j * period * period * period * m),
    }
}

/// The structure every vehicle starts from: the acceleration bounded at
/// every knot, the speed nowhere yet. [`fit`] adds the speed samples of a
/// segment when the solved spline exceeds a speed limit there (lazy
/// constraints): the final spline keeps every limit, so it is optimal for
/// the problem with every sample written, which it relaxes.
#[must_use]
pub fn lazy_structure(knots: usize, v: &ir::Vehicle, period: f64) -> qp::Structure {
    qp::Structure::new(
        knots,
        vec![vec![]; knots.saturating_sub(1)],
        vec![false; knots.saturating_sub(1)],
        &limits(v, period),
    )
}

/// The k speed samples of a segment: t = j/k, j = 0..k−1 (the paper's).
#[must_use]
pub fn sample_times(k: usize) -> Vec<f64> {
    #[allow(clippy::cast_precision_loss)]
    (0..k.max(1)).map(|j| j as f64 / k.max(1) as f64).collect()
}

/// One solve's outcome.
struct Attempt {
    control: Vec<[f64; 3]>,
    status: Status,
    excess: Vec<Excess>,
    vmax: f64,
    amax: f64,
}

/// Solves one vehicle's spline from its planned positions (one per knot),
/// given the shared structure and a solver for it.
#[allow(clippy::too_many_arguments)]
pub fn fit(
    goals: &[[f64; 3]],
    period: f64,
    v: &ir::Vehicle,
    base: &qp::Structure,
    solver: Option<&mut clarabel::solver::DefaultSolver<f64>>,
    draws: &[bool],
    speed_samples: usize,
    extra: &[qp::HalfSpace],
) -> VehicleSpline {
    let k = goals.len();
    // Centred: the problem's numbers stay of the show's size.
    #[allow(clippy::cast_precision_loss)]
    let centre: [f64; 3] = std::array::from_fn(|d| goals.iter().map(|g| g[d]).sum::<f64>() / k.max(1) as f64);
    let g: Vec<[f64; 3]> = goals.iter().map(|p| std::array::from_fn(|d| p[d] - centre[d])).collect();
    let mut x = Vec::with_capacity(k + 2);
    x.push(g[0]);
    x.extend_from_slice(&g);
    x.push(g[k - 1]);
    let uncentre = |c: Vec<[f64; 3]>| -> Vec<[f64; 3]> {
        c.into_iter().map(|p| std::array::from_fn(|d| p[d] + centre[d])).collect()
    };
    let (p, q) = (g[0], g[k - 1]);
    let mut solves = 0;
    let mut iterations = 0;
    let mut solver_status = String::from("none");
    // Half-spaces, in the centred frame.
    let extra: Vec<qp::HalfSpace> = extra
        .iter()
        .map(|h| qp::HalfSpace { offset: h.offset - (0..3).map(|d| h.normal[d] * centre[d]).sum::<f64>(), ..*h })
        .collect();
    let mut structure: Option<qp::Structure> = (!extra.is_empty()).then(|| {
        qp::Structure::with_halfspaces(k, base.samples.clone(), base.hull.clone(), &limits(v, period), &extra)
    });
    let mut fresh;
    // Solvers made for later rounds keep the given one's iteration limit.
    let max_iter = solver.as_ref().map(|s| s.settings().max_iter);
    let mut solver = solver;
    let mut result: Option<Attempt> = None;
    let mut peaked = vec![false; k.saturating_sub(1)];
    let uniform = sample_times(speed_samples);
    // The segments where the goals themselves come near a speed limit get
    // their speed rows from the first solve: the correction rarely makes
    // a move faster, and a round saved is a whole solve.
    if structure.is_none() && k >= 3 {
        let raw = Spline { period, control: uncentre(x.clone()) };
        let near = near_limit(&raw, v, PREDICT);
        if !near.is_empty() {
            let mut samples = base.samples.clone();
            for seg in near {
                samples[seg] = uniform.clone();
            }
            structure = Some(qp::Structure::with_halfspaces(k, samples, base.hull.clone(), &limits(v, period), &[]));
        }
    }
    for round in 0..MAX_ROUNDS {
        let st = structure.as_ref().unwrap_or(base);
        let slv = match (round, solver.as_deref_mut()) {
            (0, Some(s)) if structure.is_none() => Some(s),
            _ => {
                fresh = match max_iter {
                    Some(m) => st.solver_limited(m),
                    None => st.solver(),
                };
                fresh.as_mut()
            }
        };
        let Some(slv) = slv else { break };
        let Some((status, its, z)) = st.solve(slv, &x, &p, &q) else { break };
        solves += 1;
        iterations += its;
        solver_status = format!("{status:?}");
        let control = uncentre(st.control(&z, &p, &q));
        let spline = Spline { period, control };
        let (excess, vmax, amax) = check(&spline, v);
        let usable = matches!(
            status,
            SolverStatus::Solved
                | SolverStatus::AlmostSolved
                | SolverStatus::MaxIterations
                | SolverStatus::MaxTime
                | SolverStatus::InsufficientProgress
                | SolverStatus::NumericalError
        ) && z.iter().all(|x| x.is_finite());
        if usable && excess.is_empty() {
            let s = if status == SolverStatus::Solved { Status::Solved } else { Status::Accepted };
            result = Some(Attempt { control: spline.control, status: s, excess: vec![], vmax, amax });
            break;
        }
        let infeasible = matches!(status, SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible);
        let speed: Vec<&Excess> = excess.iter().filter(|e| is_speed(e)).collect();
        result = Some(Attempt {
            control: spline.control.clone(),
            status: Status::Failed,
            excess: excess.clone(),
            vmax,
            amax,
        });
        if infeasible && !extra.is_empty() {
            // The half-spaces cannot all be kept within the limits: the
            // repair says so; the limits themselves are not in question.
            break;
        }
        if infeasible {
            // No spline keeps every limit: find where with the relaxed
            // problem (a slack per knot's acceleration and per segment's
            // speed, at a high cost), and report the limits it loosens.
            if let Some(found) = localise(st, &x, &p, &q, v, period) {
                result =
                    Some(Attempt { control: uncentre(found.0), status: Status::Failed, excess: found.1, vmax, amax });
                solves += 1;
            }
            break;
        }
        // Accelerations are bounded at every knot from the first solve: an
        // excess there is not for more rows to settle.
        if !usable || speed.is_empty() || speed.len() < excess.len() {
            break;
        }
        // Speed exceeded: the segments concerned step up, one stage a round:
        // their k samples join the problem (with every segment near its
        // limit), then a sample where each still peaks, then a bound for
        // every t (the convex hull of their velocity's Bézier points).
        let mut samples = st.samples.clone();
        let mut hull = st.hull.clone();
        let mut fresh_segments = vec![];
        for e in &speed {
            let seg = e.segment;
            if samples[seg].is_empty() {
                fresh_segments.push(seg);
            } else if !peaked[seg] {
                samples[seg].push(e.at);
                samples[seg].sort_by(f64::total_cmp);
                samples[seg].dedup();
                peaked[seg] = true;
            } else {
                hull[seg] = true;
            }
        }
        if !fresh_segments.is_empty() {
            if round >= 1 {
                // Still spreading: write every segment's samples (the
                // paper's full problem) rather than chase it segment by
                // segment.
                fresh_segments = (0..samples.len()).filter(|&s| samples[s].is_empty()).collect();
            } else {
                fresh_segments.extend(near_limit(&spline, v, 0.1).into_iter().filter(|&s| samples[s].is_empty()));
            }
        }
        for seg in fresh_segments {
            samples[seg] = uniform.clone();
        }
        structure = Some(qp::Structure::with_halfspaces(k, samples, hull, &limits(v, period), &extra));
    }
    let Attempt { control, status, excess, vmax: max_speed, amax: max_accel } = result.unwrap_or_else(|| Attempt {
        control: uncentre(x.clone()),
        status: Status::Failed,
        excess: vec![],
        vmax: f64::NAN,
        amax: f64::NAN,
    });
    let spline = Spline { period, control };
    let st = structure.as_ref().unwrap_or(base);
    let centred: Vec<[f64; 3]> = spline.control.iter().map(|c| std::array::from_fn(|d| c[d] - centre[d])).collect();
    let objective = st.objective(&centred, &x) * period;
    let (fidelity_max, fidelity_mean) = fidelity(&spline, goals, draws);
    VehicleSpline {
        spline,
        status,
        solver_status,
        iterations,
        solves,
        objective,
        fidelity_max,
        fidelity_mean,
        max_speed,
        max_accel,
        excess,
    }
}

/// Solves the relaxed form of `st` and lists the limits it had to loosen
/// (their value at the relaxed optimum against the limit, real units).
fn localise(
    st: &qp::Structure,
    x: &[[f64; 3]],
    p: &[f64; 3],
    q: &[f64; 3],
    v: &ir::Vehicle,
    period: f64,
) -> Option<(Vec<[f64; 3]>, Vec<Excess>)> {
    let knots = x.len() - 2;
    let relaxed = qp::Structure::relaxed(knots, st.samples.clone(), st.hull.clone(), &limits(v, period));
    let mut solver = relaxed.solver()?;
    let (status, _, z) = relaxed.solve(&mut solver, x, p, q)?;
    if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return None;
    }
    let control = relaxed.control(&z, p, q);
    // What the relaxed spline exceeds, each limit by its own name.
    let (found, _, _) = check(&Spline { period, control: control.clone() }, v);
    if !found.is_empty() {
        return Some((control, found));
    }
    let segments = knots - 1;
    let m = 1.0 - SOLVE_MARGIN;
    let excess = relaxed
        .slacks(&z)
        .into_iter()
        .filter(|(_, s)| *s > 1e-6)
        .filter_map(|(g, s)| match g {
            qp::Group::Accel(k) => Some(Excess {
                check: "acceleration",
                segment: k.min(segments - 1),
                at: if k < segments { 0.0 } else { 1.0 },
                value: v.max_accel * m + s / (period * period),
                limit: v.max_accel,
            }),
            qp::Group::Speed(seg) => Some(Excess {
                check: "speed",
                segment: seg,
                at: 0.5,
                value: v.max_speed * m + s / period,
                limit: v.max_speed,
            }),
            qp::Group::Jerk(seg) => v.max_jerk.map(|j| Excess {
                check: crate::limits::JERK_CHECK,
                segment: seg,
                at: 0.5,
                value: j * m + s / (period * period * period),
                limit: j,
            }),
            qp::Group::Separation => None,
        })
        .collect();
    Some((control, excess))
}

/// |S(t_k) − g_k| over the knots where the vehicle draws (all knots if it
/// never does): largest and mean.
fn fidelity(s: &Spline, goals: &[[f64; 3]], draws: &[bool]) -> (f64, f64) {
    let any = draws.iter().any(|&d| d);
    let mut worst = 0.0f64;
    let mut sum = 0.0;
    let mut count = 0usize;
    for (k, g) in goals.iter().enumerate() {
        if any && !draws.get(k).copied().unwrap_or(false) {
            continue;
        }
        #[allow(clippy::cast_precision_loss)]
        let p = s.position(k as f64 * s.period);
        let d = crate::math::dist2(p, *g).sqrt();
        worst = worst.max(d);
        sum += d;
        count += 1;
    }
    #[allow(clippy::cast_precision_loss)]
    let mean = if count == 0 { 0.0 } else { sum / count as f64 };
    (worst, mean)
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
        vehicles = plan
            .tracks
            .par_iter()
            .map_init(
                || base.solver(),
                |slv, t| {
                    let draws: Vec<bool> = t.roles.iter().map(|r| *r == Role::Draw).collect();
                    let fitted = fit(&t.positions, period, v, &base, slv.as_mut(), &draws, samples, &[]);
                    progress.tick();
                    fitted
                },
            )
            .collect();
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

/// The move a flight frame belongs to: the keyframe it leads into and the
/// one it leaves, by the plan's show frames.
fn move_at(show: &ir::Show, plan: &Plan, frame: usize) -> Option<(Option<usize>, usize)> {
    let frames = &show.timeline.frames;
    if frame < plan.show_frame0 {
        return Some((None, 0));
    }
    let s = frame - plan.show_frame0;
    let f = frames.get(s.min(frames.len().saturating_sub(1)))?;
    if s >= frames.len() {
        return None;
    }
    Some(match f.toward {
        Some(b) => (Some(f.keyframe), b),
        None => (f.keyframe.checked_sub(1), f.keyframe),
    })
}

/// What a move needs beyond a limit.
#[derive(Clone, Debug)]
struct Need {
    /// needed / limit (> 1).
    ratio: f64,
    vehicle: usize,
    /// The flight frames it spans.
    from: usize,
    to: usize,
    /// "speed", "horizontal speed", "climb rate", "descent rate",
    /// "acceleration", "jerk" (the quantities of the table of vehicle
    /// limits), or "time" (a stop-to-stop move).
    what: &'static str,
    needed: f64,
    limit: f64,
    /// For "time": the distance, m.
    distance: f64,
    /// For "time": the shortest time within the share of the limits the
    /// planned moves use (`motion::PLAN_MARGIN`), room for the spline to
    /// smooth the move, s; 0 otherwise.
    plan_time: f64,
    /// For "time": the limits that bind, as the message quotes them.
    limits: String,
    /// The keyframe the move leads into (none: takeoff or landing).
    key: Option<usize>,
}

/// The closed-form checks of the planned positions, before any solve:
/// every step of the show against the speed limits (a spline that stays
/// near its goals cannot be faster than them on average), and every move
/// between two stops (holds, the first and the last frame) against the
/// shortest rest-to-rest time, d/v + v/a or 2√(d/a).
fn closed_form(show: &ir::Show, plan: &Plan) -> Vec<Need> {
    let v = &show.fleet.vehicle;
    let period = plan.frame_period;
    let over = 1.0 + LIMIT_TOLERANCE;
    let mut out = vec![];
    let show_frames = show.timeline.frames.len();
    let (s0, s1) = (plan.show_frame0, plan.show_frame0 + show_frames - 1);
    // What the audience sees: steps that end drawing (a vehicle flying to or
    // from its park position has no goal to keep up with; the verification
    // pass checks where it goes).
    let visible = |t: &crate::assign::Track, k: usize| matches!(t.roles[k], Role::Draw | Role::Move);
    for (i, t) in plan.tracks.iter().enumerate() {
        let g = &t.positions;
        for k in s0..s1 {
            if !visible(t, k + 1) {
                continue;
            }
            let d: [f64; 3] = std::array::from_fn(|c| (g[k + 1][c] - g[k][c]) / period);
            let checks = [
                ("speed", (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(), v.max_speed),
                ("horizontal speed", d[0].hypot(d[1]), v.max_horizontal_speed),
                ("climb rate", d[2], v.max_climb),
                ("descent rate", -d[2], v.max_descent),
            ];
            for (what, needed, limit) in checks {
                if needed > limit * over {
                    let key = move_at(show, plan, k + 1).map(|m| m.1);
                    out.push(Need {
                        ratio: needed / limit,
                        vehicle: i,
                        from: k,
                        to: k + 1,
                        what,
                        needed,
                        limit,
                        distance: 0.0,
                        plan_time: 0.0,
                        limits: String::new(),
                        key,
                    });
                }
            }
        }
    }
    // Stops: the first show frame, each keyframe with a hold (its frame and
    // the end of the hold), the last show frame.
    let kfs = &show.timeline.keyframes;
    let first_of = |kf: usize| show.timeline.frames.iter().position(|f| f.keyframe == kf && f.toward.is_none());
    let last_of = |kf: usize| show.timeline.frames.iter().rposition(|f| f.keyframe == kf && f.toward.is_none());
    for b in 1..kfs.len() {
        let a = b - 1;
        let stops_a = kfs[a].hold > 0.0 || a == 0;
        let stops_b = kfs[b].hold > 0.0 || b + 1 == kfs.len();
        if !(stops_a && stops_b) {
            continue;
        }
        let (Some(fa), Some(fb)) = (last_of(a), first_of(b)) else { continue };
        #[allow(clippy::cast_precision_loss)]
        let dur = (fb - fa) as f64 * period;
        for (i, t) in plan.tracks.iter().enumerate() {
            if !(visible(t, s0 + fa) && visible(t, s0 + fb)) {
                continue;
            }
            let (p, q) = (t.positions[s0 + fa], t.positions[s0 + fb]);
            let d = crate::math::dist2(p, q).sqrt();
            // The straight line's own limits: a vertical move is bound by
            // the climb or descent rate and the vertical acceleration.
            let Some(lp) = crate::assign::motion::limits(&[p], &[q], v) else { continue };
            let m = crate::assign::motion::PLAN_MARGIN;
            let full = crate::assign::motion::Limits { rate: lp.rate / m, accel: lp.accel / m, jerk: lp.jerk / m };
            // With a jerk limit, the S-curve's time (at least (32 d / j)^(1/3),
            // jerk +j, −j, −j, +j a quarter each, whatever the other limits).
            let need = crate::assign::motion::min_time(full);
            let plan_time = crate::assign::motion::min_time(lp);
            if need > dur * over {
                out.push(Need {
                    ratio: need / dur,
                    vehicle: i,
                    from: s0 + fa,
                    to: s0 + fb,
                    what: "time",
                    needed: need,
                    limit: dur,
                    distance: d,
                    plan_time,
                    limits: binding_limits(v, p, q),
                    key: Some(b),
                });
            }
        }
    }
    out
}

/// One diagnostic per failing move: the vehicle that needs the most, what
/// it needs against the limit, and the change that makes it possible.
fn explain(show: &ir::Show, plan: &Plan, vehicles: &[VehicleSpline]) -> Vec<SplineError> {
    let mut needs = closed_form(show, plan);
    // A spline that failed without a closed-form reason: where it exceeds.
    for (i, s) in vehicles.iter().enumerate() {
        if s.status == Status::Failed && !needs.iter().any(|n| n.vehicle == i) {
            if let Some(e) = s.excess.first() {
                let what = if e.check == crate::limits::JERK_CHECK {
                    "jerk"
                } else if e.check.contains("acceleration") {
                    "acceleration"
                } else {
                    "speed"
                };
                needs.push(Need {
                    ratio: e.value / e.limit,
                    vehicle: i,
                    from: e.segment,
                    to: e.segment + 1,
                    what,
                    needed: e.value,
                    limit: e.limit,
                    distance: 0.0,
                    plan_time: 0.0,
                    limits: String::new(),
                    key: if e.segment < plan.show_frame0 {
                        None
                    } else {
                        move_at(show, plan, e.segment + 1).map(|m| m.1)
                    },
                });
            }
        }
    }
    let mut out = vec![];
    for (i, s) in vehicles.iter().enumerate() {
        if s.status == Status::Failed && s.excess.is_empty() && !needs.iter().any(|n| n.vehicle == i) {
            out.push(SplineError::Infeasible {
                what: format!(
                    "no trajectory could be computed for vehicle {i} (the solver stopped with {})",
                    s.solver_status
                ),
                span: show.spans.fleet,
                label: "this fleet".into(),
                from: None,
                help: Some(
                    "this is a bug of showc if the show's moves are within the limits: please report the show".into(),
                ),
                suggestions: vec![],
            });
        }
    }
    // The worst need of each move (keyed by the keyframe it leads into).
    let mut worst: Vec<(Option<usize>, Need)> = vec![];
    for n in needs {
        let key = n.key;
        match worst.iter_mut().find(|w| w.0 == key) {
            Some(w) if n.ratio > w.1.ratio => w.1 = n,
            Some(_) => {}
            None => worst.push((key, n)),
        }
    }
    let retimed = retime(show, plan, &worst);
    let raised = limit_override(show, plan, &worst);
    out.extend(worst.into_iter().map(|(key, n)| diagnose(show, plan, key, &n, &retimed, raised.as_ref())));
    out
}

/// The rate limits (m/s) and acceleration limits (m/s²) a vehicle has:
/// rows of the table of limits, in the order a vehicle lists them.
const RATE_LIMITS: [&Limit; 4] =
    [&limits::MAX_SPEED, &limits::MAX_HORIZONTAL_SPEED, &limits::MAX_CLIMB, &limits::MAX_DESCENT];
const ACCEL_LIMITS: [&Limit; 2] = [&limits::MAX_ACCEL, &limits::MAX_VERTICAL_ACCEL];

/// The vehicle's value of the limit `l` (one of [`RATE_LIMITS`] and
/// [`ACCEL_LIMITS`]), read through the table of vehicle limits.
fn limit_of(v: &ir::Vehicle, l: &Limit) -> f64 {
    limits::VehicleLimit::of_limit(l).and_then(|row| v.limit(row)).unwrap_or(f64::INFINITY)
}

/// The limits a straight move along `d` needs so that its own limits (the
/// smallest of the rate limits along the line, and of the acceleration
/// limits) grow by `s` and `s²`: a rest-to-rest move within them then
/// takes 1/s of its time. Each limit that binds along the line below that
/// is raised to it; the others are kept.
fn raise_along(v: &ir::Vehicle, d: [f64; 3], s: f64, out: &mut Vec<(&'static Limit, f64)>) {
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if len <= 1e-9 || !s.is_finite() || s <= 1.0 {
        return;
    }
    let horiz = d[0].hypot(d[1]) / len;
    let vert = d[2].abs() / len;
    // Each limit's share of the motion along the line (0: not bound), in
    // the order of [`RATE_LIMITS`] and [`ACCEL_LIMITS`].
    let [speed, horizontal, climb, descent] = RATE_LIMITS;
    let [accel, vertical] = ACCEL_LIMITS;
    let rates = [
        (speed, 1.0),
        (horizontal, horiz),
        (climb, if d[2] > 0.0 { vert } else { 0.0 }),
        (descent, if d[2] < 0.0 { vert } else { 0.0 }),
    ];
    let accels = [(accel, 1.0), (vertical, vert)];
    for (rows, factor) in [(&rates[..], s), (&accels[..], s * s)] {
        // The line's own limit: the smallest of limit / share.
        let along = rows
            .iter()
            .filter(|(_, share)| *share > 1e-9)
            .map(|&(l, share)| limit_of(v, l) / share)
            .fold(f64::INFINITY, f64::min);
        if !along.is_finite() {
            continue;
        }
        let want = along * factor;
        for &(l, share) in rows {
            let need = want * share;
            if share > 1e-9 && need > limit_of(v, l) {
                push_max(out, l, need);
            }
        }
    }
}

fn push_max(out: &mut Vec<(&'static Limit, f64)>, limit: &'static Limit, value: f64) {
    match out.iter_mut().find(|(l, _)| l.name == limit.name) {
        Some(x) => x.1 = x.1.max(value),
        None => out.push((limit, value)),
    }
}

/// The factor k by which the jerk limit alone must grow for a planned move
/// under `lp` to take at most `time`: `None` when the rate and acceleration
/// limits alone already need that long (or a factor past 10⁶ would). The
/// S-curve's time falls as the jerk limit grows, so bisection finds it.
fn jerk_alone(lp: crate::assign::motion::Limits, time: f64) -> Option<f64> {
    use crate::assign::motion::{Limits, min_time};
    let with = |k: f64| min_time(Limits { jerk: lp.jerk * k, ..lp });
    if with(1e6) > time {
        return None;
    }
    if with(1.0) <= time {
        return Some(1.0);
    }
    let (mut lo, mut hi) = (1.0_f64, 1e6_f64);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if with(mid) > time { lo = mid } else { hi = mid }
    }
    Some(hi)
}

/// The alternative to more time: a vehicle with higher limits, written in
/// the show (never in the standard library). Each failing move's limits
/// along its line are raised by what it lacks: the planned share of the
/// new limits (`motion::PLAN_MARGIN`) flies it in the time it has (a
/// rest-to-rest move: its rate limit × s, its acceleration × s², s the
/// time it needs within that share over the time it has; a step: s its
/// speed over the limit, over that share). The limits then kept
/// consistent (a component at most `max_speed`, the vertical acceleration
/// at most `max_accel`), rounded up to 0.1; `None` past a limit's range.
/// The edits: where the show defines the vehicle, its properties (the
/// written value replaced, or the property added after the last one);
/// otherwise a vehicle extending the fleet's, inserted before the show,
/// and the fleet flying it. The values and the edit text, for the help.
fn limit_override(
    show: &ir::Show,
    plan: &Plan,
    worst: &[(Option<usize>, Need)],
) -> Option<(Vec<crate::diag::Suggestion>, String)> {
    use crate::diag::{Anchor, Applicability, Suggestion};
    let v = &show.fleet.vehicle;
    let m = crate::assign::motion::PLAN_MARGIN;
    let mut raise: Vec<(&'static Limit, f64)> = vec![];
    for (_, n) in worst {
        let track = plan.tracks.get(n.vehicle)?;
        let (p, q) = (track.positions.get(n.from)?, track.positions.get(n.to)?);
        let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        if n.what == "jerk" {
            // Jerk alone: the limit raised to what the move needs, over the
            // planned share.
            push_max(&mut raise, &limits::MAX_JERK, n.needed / m);
            continue;
        }
        if let (Some(j), "time", Some(lp)) = (v.max_jerk, n.what, crate::assign::motion::limits(&[*p], &[*q], v)) {
            // Bound with the jerk: the planned S-curve (within the planned
            // share of each limit) must fit the time the move has.
            if let Some(k) = jerk_alone(lp, n.limit) {
                // The jerk limit alone raised, when the rate and
                // acceleration limits leave room: the smallest factor that
                // fits.
                push_max(&mut raise, &limits::MAX_JERK, j * k);
            } else {
                // Else every limit scaled as time is: rates × s, accelerations
                // × s², the jerk × s³ fly the same S-curve s times faster.
                let s = crate::assign::motion::min_time(lp) / n.limit.max(1e-9);
                push_max(&mut raise, &limits::MAX_JERK, j * s.powi(3));
                raise_along(v, d, s, &mut raise);
            }
            continue;
        }
        let s = match n.what {
            "time" => n.plan_time / n.limit.max(1e-9),
            "acceleration" => (n.ratio / m).sqrt(),
            _ => n.ratio / m,
        };
        raise_along(v, d, s, &mut raise);
    }
    if raise.is_empty() {
        return None;
    }
    // Consistent: the components within the overall limits.
    let get = |raise: &[(&Limit, f64)], l: &Limit| {
        raise.iter().find(|(n, _)| n.name == l.name).map_or(limit_of(v, l), |x| x.1)
    };
    let [speed, components @ ..] = RATE_LIMITS;
    let [accel, vertical] = ACCEL_LIMITS;
    let top = components.iter().map(|l| get(&raise, l)).fold(0.0, f64::max);
    if top > v.max_speed {
        push_max(&mut raise, speed, top);
    }
    let va = get(&raise, vertical);
    if va > v.max_accel {
        push_max(&mut raise, accel, va);
    }
    let order = |l: &Limit| RATE_LIMITS.iter().chain(&ACCEL_LIMITS).position(|x| x.name == l.name).unwrap_or(9);
    raise.sort_by_key(|(l, _)| order(l));
    let mut props = vec![];
    for (range, value) in &raise {
        let value = ((value * 10.0) - 1e-9).ceil() / 10.0;
        if !value.is_finite() || value > range.max {
            return None;
        }
        let (name, unit) = (range.name, range.unit);
        props.push((name, format!("{name} {} {unit}", crate::text::fmt_num(value))));
    }
    let edit = &show.spans.vehicle_edit;
    let maybe = |mut s: Suggestion| {
        s.applicability = Applicability::MaybeIncorrect;
        s
    };
    let mut out = vec![];
    let text = props.iter().map(|(_, t)| t.as_str()).collect::<Vec<_>>().join(", ");
    if edit.local {
        let mut added = vec![];
        for (name, t) in &props {
            match edit.props.iter().find(|(k, _)| k == name) {
                Some((_, span)) => out.push(maybe(Suggestion::replace(*span, t.clone()))),
                None => added.push(t.as_str()),
            }
        }
        if !added.is_empty() {
            let list = added.join(", ");
            out.push(maybe(match edit.props.last() {
                Some((_, last)) => {
                    Suggestion::insert(Span::new(last.end, last.end), Anchor::Replace, format!(", {list}"))
                }
                None => Suggestion::insert(
                    Span::new(edit.body.start + 1, edit.body.start + 1),
                    Anchor::Replace,
                    format!(" {list} "),
                ),
            }));
        }
        Some((out, format!("`{text}` in `vehicle {}`", v.name)))
    } else {
        let name = format!("fast_{}", v.name);
        let item = format!("vehicle {name} : {} {{ {text} }}\n\n", edit.path);
        let at = show.spans.show.start;
        out.push(maybe(Suggestion::insert(Span::new(at, at), Anchor::Replace, item)));
        out.push(maybe(Suggestion::replace(edit.fleet_path, name.clone())));
        Some((out, format!("`{text}` in a vehicle `{name}` that extends `{}`, flown by the fleet", edit.path)))
    }
}

/// The limits a straight rest-to-rest move from `p` to `q` is bound by, in
/// words: its speed limit (max_speed, max_horizontal_speed, max_climb or
/// max_descent, whichever is smallest along the line) and its acceleration
/// limit (max_accel or max_vertical_accel).
fn binding_limits(v: &ir::Vehicle, p: [f64; 3], q: [f64; 3]) -> String {
    let fmt = |x: f64| crate::text::fmt_num((x * 100.0).round() / 100.0);
    let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
    let horiz = d[0].hypot(d[1]);
    let mut speed = (limits::MAX_SPEED.name, v.max_speed, v.max_speed);
    let mut candidates = vec![];
    if horiz > 1e-9 {
        candidates.push((
            limits::MAX_HORIZONTAL_SPEED.name,
            v.max_horizontal_speed,
            v.max_horizontal_speed * len / horiz,
        ));
    }
    if d[2] > 1e-9 {
        candidates.push((limits::MAX_CLIMB.name, v.max_climb, v.max_climb * len / d[2]));
    } else if d[2] < -1e-9 {
        candidates.push((limits::MAX_DESCENT.name, v.max_descent, v.max_descent * len / -d[2]));
    }
    for c in candidates {
        if c.2 < speed.2 {
            speed = c;
        }
    }
    let mut accel = (limits::MAX_ACCEL.name, v.max_accel, v.max_accel);
    if d[2].abs() > 1e-9 {
        let along = v.max_vertical_accel * len / d[2].abs();
        if along < accel.2 {
            accel = (limits::MAX_VERTICAL_ACCEL.name, v.max_vertical_accel, along);
        }
    }
    let text = format!("{} {} m/s and {} {} m/s²", speed.0, fmt(speed.1), accel.0, fmt(accel.1));
    match v.max_jerk {
        Some(j) => format!("{text} (and {} {} {})", limits::MAX_JERK.name, fmt(j), limits::MAX_JERK.unit),
        None => text,
    }
}

/// The show retimed so that every failing move gets the time it needs:
/// each keyframe's new show time (`None`: unchanged). A move needs its
/// duration × the worst ratio of its speeds (speeds scale with 1/T) or,
/// between two stops, the shortest rest-to-rest time within the planned
/// share of the limits; rounded up to the frame grid. Every later keyframe
/// moves by as much, so that the moves after a lengthened one keep their
/// time (a fix here never shortens the next move).
fn retime(show: &ir::Show, plan: &Plan, worst: &[(Option<usize>, Need)]) -> Vec<Option<f64>> {
    let period = plan.frame_period;
    let kfs = &show.timeline.keyframes;
    let mut extra = vec![0.0; kfs.len()];
    for (key, n) in worst {
        let Some(b) = *key else { continue };
        let (_, dur, need_dur) = move_times(show, period, b, n);
        extra[b] = f64::max(extra[b], need_dur - dur);
    }
    let mut shift = 0.0;
    let mut out = vec![None; kfs.len()];
    for (k, kf) in kfs.iter().enumerate() {
        shift += extra[k];
        if shift > 0.0 {
            out[k] = Some(kf.time + shift);
        }
    }
    out
}

/// A move into keyframe `b`: its start (the end of the previous
/// keyframe's hold), its duration and the duration it needs, on the frame
/// grid.
fn move_times(show: &ir::Show, period: f64, b: usize, n: &Need) -> (f64, f64, f64) {
    let kfs = &show.timeline.keyframes;
    let a = b.checked_sub(1).map(|a| &kfs[a]);
    let start = a.map_or(0.0, |a| a.time + a.hold);
    let dur = (kfs[b].time - start).max(period);
    let want = (dur * n.ratio).max(n.plan_time);
    let mut need_dur = ((want / period - 1e-9).ceil() * period).max(dur + period);
    if n.what != "time" && n.limit > 0.0 {
        // The steps sample the move's ease on the frame grid: the fastest
        // step of N frames is the largest rise of the eased progress
        // between two frames, which does not scale exactly with 1/N. Grow
        // N until that step is within the limit.
        let ease = kfs[b].ease;
        #[allow(clippy::cast_precision_loss)]
        let peak = |frames: usize| {
            let f = frames.max(1) as f64;
            (0..frames.max(1)).map(|j| ease.apply((j as f64 + 1.0) / f) - ease.apply(j as f64 / f)).fold(0.0, f64::max)
        };
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n0 = (dur / period).round().max(1.0) as usize;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let mut frames = (need_dur / period).round().max(1.0) as usize;
        let p0 = peak(n0);
        while p0 > 0.0 && n.needed * peak(frames) / p0 > n.limit * (1.0 - SOLVE_MARGIN) && frames < n0 * 1000 {
            frames += 1;
        }
        #[allow(clippy::cast_precision_loss)]
        let grown = frames as f64 * period;
        need_dur = need_dur.max(grown);
    }
    (start, dur, need_dur)
}

fn diagnose(
    show: &ir::Show,
    plan: &Plan,
    key: Option<usize>,
    n: &Need,
    retimed: &[Option<f64>],
    raised: Option<&(Vec<crate::diag::Suggestion>, String)>,
) -> SplineError {
    let fmt = |x: f64| crate::text::fmt_num((x * 100.0).round() / 100.0);
    let period = plan.frame_period;
    let (t0, t1) = (plan.time(n.from), plan.time(n.to));
    // Show time: the plan knows the flight time of show time 0.
    let show_t = |t: f64| t - plan.show_start();
    // The limit by the quantity's name in the table ("time": a move's).
    let (unit, limit_name) = crate::limits::VEHICLE_LIMITS
        .iter()
        .find(|l| l.quantity == n.what)
        .map_or(("s", "max_speed"), |l| (l.unit_symbol(), l.name()));
    let Some(b) = key else {
        return SplineError::Infeasible {
            what: format!(
                "vehicle {} cannot follow its takeoff or landing between {} s and {} s: it needs {} {unit} of {}, and the fleet's {limit_name} is {} {unit}",
                n.vehicle,
                fmt(t0),
                fmt(t1),
                fmt(n.needed),
                n.what,
                fmt(n.limit)
            ),
            span: show.spans.fleet,
            label: "this fleet".into(),
            from: None,
            help: Some(
                "the takeoff and landing are timed from the vehicle's limits: check that they are consistent".into(),
            ),
            suggestions: vec![],
        };
    };
    let kfs = &show.timeline.keyframes;
    let kb = &kfs[b];
    let a = b.checked_sub(1).map(|a| &kfs[a]);
    let (start, dur, need_dur) = move_times(show, period, b, n);
    // The move's start may itself move (an earlier move retimed).
    let new_start = a.and_then(|a| retimed.get(a.index).copied().flatten().map(|t| t + a.hold)).unwrap_or(start);
    let need_t = retimed.get(b).copied().flatten().unwrap_or(new_start + need_dur);
    let name = kb.label();
    let what = if n.what == "time" {
        format!(
            "vehicle {} cannot fly the move into {name}: it stops at both ends and flies {} m in {} s (flight time {} s to {} s, show time {} s to {} s); with {} that takes at least {} s",
            n.vehicle,
            fmt(n.distance),
            fmt(n.limit),
            fmt(t0),
            fmt(t1),
            fmt(show_t(t0)),
            fmt(show_t(t1)),
            n.limits,
            fmt(n.needed)
        )
    } else {
        format!(
            "vehicle {} cannot fly the move into {name}: between {} s and {} s (show time {} s to {} s) it needs {} {unit} of {}, and the fleet's {limit_name} is {} {unit}",
            n.vehicle,
            fmt(t0),
            fmt(t1),
            fmt(show_t(t0)),
            fmt(show_t(t1)),
            fmt(n.needed),
            n.what,
            fmt(n.limit)
        )
    };
    // The alternative: higher limits, in a vehicle of the show's own.
    let raise = match raised {
        Some((_, text)) => format!(
            "; or, if the vehicles can fly it, give them higher limits: {text} (the alternative edit; every move is then planned, verified and simulated again with them, which may find more)"
        ),
        None => String::new(),
    };
    let later = retimed.iter().skip(b + 1).filter(|t| t.is_some()).count();
    let also = if later > 0 {
        format!(
            "; the {later} later keyframe{} move{} with it, so that their moves keep their time",
            if later == 1 { "" } else { "s" },
            if later == 1 { "s" } else { "" }
        )
    } else {
        String::new()
    };
    let mut suggestions: Vec<crate::diag::Suggestion> = retimed
        .iter()
        .enumerate()
        .filter_map(|(k, t)| {
            t.map(|t| crate::diag::Suggestion::replace(kfs[k].span, format!("at {} s", crate::text::fmt_num(t))))
        })
        .collect();
    if let Some((edits, _)) = raised {
        suggestions.extend(edits.iter().cloned());
    }
    SplineError::Infeasible {
        what,
        span: kb.span,
        label: "needs more time".into(),
        from: a.map(|a| a.span),
        help: Some(format!(
            "move this keyframe to {} s (the move then has {} s instead of {} s){also}{raise}",
            crate::text::fmt_num(need_t),
            crate::text::fmt_num(need_t - new_start),
            crate::text::fmt_num(dur),
        )),
        suggestions,
    }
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
