//! One vehicle's spline: the limits in B-spline units, the lazy structure
//! every vehicle starts from, and the fit (solve, check, add the speed
//! samples where a limit is exceeded, solve again), with the relaxed solve
//! that localises a failure and the fidelity to the goals.

use clarabel::solver::SolverStatus;

use super::check::{check, is_speed, near_limit};
use super::{Excess, MAX_ROUNDS, PREDICT, SOLVE_MARGIN, Spline, Status, VehicleSpline, qp};
use crate::ir;

/// The solver status of a vehicle whose last round's optimum was the
/// unconstrained one (no interior-point solve: see
/// [`qp::Structure::unconstrained`]).
pub const UNCONSTRAINED: &str = "Unconstrained";

/// Knots from which the fast paths are tried: below, the whole problem
/// is cheap (tens of milliseconds a show), the small dense problem can
/// cost more than it (the paper's Fig. 5: 17 % more instructions), and the
/// shows keep clarabel's splines bit for bit (the repair's choices, which
/// side two vehicles pass on in a symmetric swap, follow from the last
/// digits of the splines it starts from).
pub const ACTIVE_MIN_KNOTS: usize = 200;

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
#[must_use]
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
    fit_until(goals, period, v, base, solver, draws, speed_samples, extra, None)
}

/// [`fit`], which solves no further round once `progress` is cancelled
/// (the spline is then of the rounds solved).
#[allow(clippy::too_many_arguments)]
pub fn fit_until(
    goals: &[[f64; 3]],
    period: f64,
    v: &ir::Vehicle,
    base: &qp::Structure,
    solver: Option<&mut clarabel::solver::DefaultSolver<f64>>,
    draws: &[bool],
    speed_samples: usize,
    extra: &[qp::HalfSpace],
    progress: Option<&crate::progress::Progress>,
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
    // The unconstrained optimum (one banded solve), from which each round
    // finds its QP's optimum by the constraints it breaks
    // ([`qp::Structure::solve_active`]); where that does not settle, the
    // round is clarabel's on the whole problem. A solver limited below the
    // standard iterations is a request to see that solver stop early:
    // it gets every round.
    let limited = max_iter.is_some_and(|m| m < qp::MAX_ITER);
    let free_optimum = (k >= ACTIVE_MIN_KNOTS && !limited)
        .then(|| structure.as_ref().unwrap_or(base).unconstrained(&x, &p, &q))
        .flatten();
    for round in 0..MAX_ROUNDS {
        // Cancelled: no further round (the spline is then of the rounds
        // solved, and the pass gives nothing).
        if round > 0 && progress.is_some_and(crate::progress::Progress::is_cancelled) {
            break;
        }
        let st = structure.as_ref().unwrap_or(base);
        let active = free_optimum.as_ref().and_then(|z| st.solve_active(&p, &q, z, qp::MAX_ITER));
        let (status, z) = if let Some((status, its, z, kept)) = active {
            iterations += its;
            solver_status = if kept == 0 { String::from(UNCONSTRAINED) } else { format!("{status:?}") };
            (status, z)
        } else {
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
            iterations += its;
            solver_status = format!("{status:?}");
            (status, z)
        };
        solves += 1;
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
                check: crate::limits::ACCEL_ROW.check,
                segment: k.min(segments - 1),
                at: if k < segments { 0.0 } else { 1.0 },
                value: v.max_accel * m + s / (period * period),
                limit: v.max_accel,
            }),
            qp::Group::Speed(seg) => Some(Excess {
                check: crate::limits::SPEED_ROW.check,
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
