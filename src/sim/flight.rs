//! One run of the simulation: the fleet set up from its paths and the
//! disturbances, flown control step by control step (who flies, what each
//! vehicle senses, the fleet's errors, the avoidance, the dynamics), and
//! the run's figures at the end.

use std::time::Instant;

use rayon::prelude::*;

use super::neighbours::{self, CANDIDATE_REACH, Candidates, LazyTree, MAX_NEIGHBOURS, Neighbours};
use super::{
    ACTIVATION, BIN_M, Closest, RING_S, Run, SETTLE_S, Setup, Snapshot, Stats, Trace, VehicleFigures, WINDOW_S,
    avoidance_volume, follow, orca, quad, wind,
};
use crate::geom::kdtree::KdTree;
use crate::ir::{self, Disturbances, FailureMode};
use crate::math::{Vec3, clamp_norm};
use crate::progress::Progress;
use crate::rng::Rng;

/// Collects an error's samples: exact mean and maximum, percentiles from
/// a fine histogram (deterministic, and small at any fleet size).
struct Collector {
    bins: Vec<u64>,
    over: Vec<f64>,
    sum: f64,
    count: u64,
    max: (f64, usize, f64),
}

impl Collector {
    fn new() -> Collector {
        Collector { bins: vec![0; 200_000], over: vec![], sum: 0.0, count: 0, max: (f64::NEG_INFINITY, 0, 0.0) }
    }

    fn add(&mut self, e: f64, vehicle: usize, t: f64) {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let b = (e / BIN_M) as usize;
        match self.bins.get_mut(b) {
            Some(c) => *c += 1,
            None => self.over.push(e),
        }
        self.sum += e;
        self.count += 1;
        if e > self.max.0 {
            self.max = (e, vehicle, t);
        }
    }

    fn stats(&self) -> Stats {
        if self.count == 0 {
            return Stats::default();
        }
        #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let rank = ((self.count as f64) * 0.99).ceil() as u64;
        let mut seen = 0;
        let mut p99 = None;
        for (b, c) in self.bins.iter().enumerate() {
            seen += c;
            if seen >= rank {
                #[allow(clippy::cast_precision_loss)]
                let top = (b + 1) as f64 * BIN_M;
                p99 = Some(top.min(self.max.0));
                break;
            }
        }
        let p99 = p99.unwrap_or_else(|| {
            let mut o = self.over.clone();
            o.sort_by(f64::total_cmp);
            #[allow(clippy::cast_possible_truncation)]
            let k = (rank - seen) as usize;
            o.get(k.saturating_sub(1)).copied().unwrap_or(self.max.0)
        });
        #[allow(clippy::cast_precision_loss)]
        let mean = self.sum / self.count as f64;
        Stats { mean, p99, max: self.max.0, vehicle: self.max.1, t_s: self.max.2 }
    }
}

/// A vehicle and what it does in a run.
struct Vehicle<'a> {
    path: follow::Path<'a>,
    state: quad::State,
    wind: wind::Wind,
    noise: Rng,
    failure: Option<(f64, FailureMode)>,
    figures: VehicleFigures,
    /// The velocity last commanded: the avoidance's next one is within
    /// reach of it at the acceleration limit.
    command: Vec3,
    /// Its rate of change over the last control step, m/s².
    feed: Vec3,
    sum: f64,
    samples: u64,
}

/// A vehicle's working values in a control step.
#[derive(Clone, Copy, Debug)]
struct Work {
    /// Its offset from its plan, m.
    offset: Vec3,
    /// Whether it counts in the errors (not failed).
    counted: bool,
    /// |offset|, m.
    error: f64,
    /// Where it senses it is, m.
    sensed: Vec3,
    /// What the avoidance sees of it (squashed space).
    agent: orca::Agent,
    /// Whether it avoids (not hovering after a failure).
    responsive: bool,
    /// Its displacement in the squashed space since its candidates were
    /// renewed, m.
    shift: Vec3,
}

impl Default for Work {
    fn default() -> Work {
        Work {
            offset: Vec3::zeros(),
            counted: false,
            error: 0.0,
            sensed: Vec3::zeros(),
            agent: orca::Agent { position: Vec3::zeros(), velocity: Vec3::zeros(), radius: 0.0 },
            responsive: false,
            shift: Vec3::zeros(),
        }
    }
}

/// One thread's buffers for the avoidance step.
#[derive(Default)]
struct Scratch {
    seeds: Vec<(f64, usize)>,
    found: Vec<(f64, usize)>,
    planes: Vec<orca::Plane>,
    solver: orca::Solver,
}

/// A vehicle's neighbours, nearest first: up to [`MAX_NEIGHBOURS`]
/// vehicles, the first `len` of `ids`.
#[derive(Clone, Copy, Debug)]
struct Near {
    len: usize,
    ids: [usize; MAX_NEIGHBOURS],
}

/// What a vehicle's avoidance step gives.
#[derive(Clone, Debug, Default)]
struct Out {
    /// v_pref, m/s.
    pref: Vec3,
    /// The velocity without neighbours (v_pref within reach), m/s.
    free: Vec3,
    /// The avoidance's velocity, m/s.
    v: Vec3,
    /// Its pairs' candidates for the closest approach: the first, and the
    /// first smallest (NaN distances aside).
    closest: Option<(Closest, Closest)>,
    /// Whether it searched the k-d tree for its neighbours (its candidates
    /// could not tell them for certain).
    searched: bool,
}

/// The candidates for the closest approach among vehicle `i`'s pairs with
/// its neighbours `near` (the later vehicle of each pair counting it; pairs
/// both below `ground` left out): the first, and the first of the smallest
/// distance (NaN distances aside; the first when all are NaN).
fn closest_of(fleet: &[Vehicle<'_>], i: usize, near: &[usize], ground: f64, t: f64) -> Option<(Closest, Closest)> {
    let p = fleet[i].state.position;
    let mut first: Option<Closest> = None;
    let mut best: Option<Closest> = None;
    for &j in near {
        if i > j {
            continue;
        }
        let q = fleet[j].state.position;
        if p[2] < ground && q[2] < ground {
            continue;
        }
        let d = (p - q).norm();
        let c = Closest { distance: d, vehicles: [i, j], t_s: t };
        if first.is_none() {
            first = Some(c.clone());
        }
        if !d.is_nan() && best.as_ref().is_none_or(|b| d < b.distance) {
            best = Some(c);
        }
    }
    first.map(|f| {
        let b = best.unwrap_or_else(|| f.clone());
        (f, b)
    })
}

/// The vehicle whose speeds a run traces (figure 6).
const TRACED: usize = 0;

/// A run in progress: its fixed quantities, the fleet, each step's working
/// arrays (kept from step to step) and what the run has measured so far.
struct Flight<'s, 'p> {
    /// The simulation settings.
    sim: &'s ir::Simulation,
    /// The vehicle type.
    veh: &'s ir::Vehicle,
    /// The instants of figure 5, (flight time, show time).
    shows: &'s [(f64, f64)],
    /// The run's progress, told of each step.
    progress: Option<&'s Progress>,
    /// The number of vehicles.
    n: usize,
    /// The end of the trajectories, s.
    end: f64,
    /// The control step, s.
    ctrl: f64,
    /// Integration steps per control step.
    sub_steps: usize,
    /// The integration step, s.
    h: f64,
    /// The avoidance volume's horizontal semi-axis, m.
    axy: f64,
    /// The squash of z that makes the avoidance volume a sphere.
    kz: f64,
    /// Below this altitude a pair both low is left out of the closest approach, m.
    ground: f64,
    /// The avoidance's time horizon, s.
    tau: f64,
    /// How far the avoidance looks for neighbours (squashed space), m.
    neighbour_distance: f64,
    /// The largest velocity change in a control step (squashed space), m/s.
    max_dv: f64,
    /// The largest speed (squashed space), m/s.
    max_speed: f64,
    /// The sensing noise, m.
    noise: f64,
    /// Whether some vehicle drops out.
    drops: bool,
    /// The waypoints each path keeps behind the clock, s.
    behind: f64,
    /// And ahead of it, s.
    ahead: f64,
    /// How far the neighbour candidates reach, m.
    reach: f64,
    /// Control steps to fly.
    steps: usize,
    /// The vehicles' integrator.
    stepper: quad::Stepper,
    /// The fleet.
    fleet: Vec<Vehicle<'p>>,
    /// The tracking errors.
    tracking: Collector,
    /// The synchrony errors.
    synchrony: Collector,
    /// The closest approach so far.
    closest: Option<Closest>,
    /// Avoidance activations so far.
    activations: u64,
    /// The traced vehicle's speeds.
    trace: Trace,
    /// The fleet's mean position at each measured step.
    mean_path: Vec<Vec3>,
    /// The fleet at the instants of figure 5.
    snapshots: Vec<Snapshot>,
    /// The flying vehicles, in vehicle order.
    active: Vec<usize>,
    /// Each vehicle's index among the flying (`usize::MAX` once dropped).
    slot: Vec<usize>,
    /// Whether each vehicle flies.
    flying: Vec<bool>,
    /// Each vehicle's working values in the step.
    work: Vec<Work>,
    /// Each vehicle's neighbours.
    near: Vec<Near>,
    /// Each vehicle's neighbour candidates.
    candidates: Vec<Candidates>,
    /// Whether the candidates are renewed this step.
    renew: bool,
    /// The flying vehicles' squashed positions (the k-d tree's points).
    points: Vec<[f64; 3]>,
    /// The k-d tree's buffers (built over `points` when a step needs it).
    tree: KdTree<3>,
    /// Each vehicle's avoidance step.
    out: Vec<Out>,
    /// Each vehicle's wind for each integration step of the control step
    /// (`sub_steps` a vehicle), m/s.
    air: Vec<Vec3>,
    /// Whether every step renews every vehicle's candidates (each vehicle's
    /// neighbours from the tree at every step): the plain search, which
    /// the tests compare the candidates' with.
    plain: bool,
}

impl<'s, 'p> Flight<'s, 'p> {
    /// Sets a run up: the rates, the avoidance's space and bounds, the
    /// vehicles at rest at their paths' starts with their wind, noise and
    /// failure, and empty working arrays.
    fn new(setup: &'s Setup<'s>, params: &'p quad::Params, paths: Vec<follow::Path<'p>>, dist: &Disturbances) -> Self {
        let sim = setup.sim;
        let veh = setup.vehicle;
        let n = paths.len();
        let end = setup.end;
        let ctrl = 1.0 / sim.control_rate;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let sub_steps = ((ctrl / sim.step).round() as usize).max(1);
        #[allow(clippy::cast_precision_loss)]
        let h = ctrl / sub_steps as f64;
        let (axy, az) = avoidance_volume(veh);
        let kz = axy / az;
        let tau = sim.horizon;
        let neighbour_distance = axy + 2.0 * veh.max_speed * tau;
        // The avoidance works in a space squashed along z, where its volume is
        // a sphere; speed and reach are bounded there by the smaller of their
        // real-space bounds (the ellipsoid's inner ball).
        let shrink = kz.min(1.0);
        let fleet: Vec<Vehicle<'p>> = paths
            .into_iter()
            .enumerate()
            .map(|(i, path)| {
                let (start, last) = (path.first(), path.last());
                let floor = start[2].min(last[2]);
                let failure = dist.failures.iter().find(|f| f.vehicle == i).map(|f| (f.at, f.mode));
                Vehicle {
                    path,
                    state: quad::State::at_rest(start, floor),
                    wind: wind::Wind::new(dist.wind_speed, dist.wind_from, dist.turbulence, sim.seed, i)
                        .drawing(wind::Normals::Ziggurat),
                    noise: Rng::new(sim.seed, 0x5EED_0000 + i as u64),
                    failure,
                    figures: VehicleFigures { failed_at: failure.map(|f| f.0), ..VehicleFigures::default() },
                    command: Vec3::zeros(),
                    feed: Vec3::zeros(),
                    sum: 0.0,
                    samples: 0,
                }
            })
            .collect();
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let steps = ((end + SETTLE_S) / ctrl).ceil() as usize;
        let drops = fleet.iter().any(|f| matches!(f.failure, Some((_, FailureMode::Drop))));
        // The waypoints each path keeps, s behind and ahead of the clock: those
        // a step usually reads (the clock's, the closest ones a few steps
        // either side, the look-ahead point), a step's margin either side for
        // the rounding to waypoints. The controller may search further, within
        // WINDOW_S, and evaluates what it reads there again (the same values);
        // keeping only these keeps a large fleet's paths in the cache.
        let behind = RING_S + ctrl;
        let ahead = RING_S + sim.gains.lookahead.max(0.0) + 2.0 * ctrl;
        // Each step's working arrays, kept from step to step: by vehicle, what
        // it sensed and what the avoidance sees of it, its neighbours, its
        // commands; by index among the flying vehicles, where it is in the
        // squashed space (the k-d tree's points).
        Flight {
            sim,
            veh,
            shows: &setup.snapshots,
            progress: setup.progress,
            n,
            end,
            ctrl,
            sub_steps,
            h,
            axy,
            kz,
            ground: setup.ground,
            tau,
            neighbour_distance,
            max_dv: veh.max_accel * ctrl * shrink,
            max_speed: veh.max_speed * shrink,
            noise: dist.position_noise,
            drops,
            behind,
            ahead,
            reach: neighbour_distance * (1.0 + CANDIDATE_REACH),
            steps,
            stepper: quad::Stepper::new(params, h),
            fleet,
            tracking: Collector::new(),
            synchrony: Collector::new(),
            closest: None,
            activations: 0,
            trace: Trace { vehicle: TRACED, ..Trace::default() },
            mean_path: Vec::with_capacity(steps + 1),
            snapshots: vec![],
            active: (0..n).collect(),
            slot: (0..n).collect(),
            flying: vec![true; n],
            work: vec![Work::default(); n],
            near: vec![Near { len: 0, ids: [0; MAX_NEIGHBOURS] }; n],
            candidates: vec![Candidates::default(); n],
            renew: true,
            points: vec![],
            tree: KdTree::default(),
            out: vec![],
            air: vec![],
            plain: false,
        }
    }

    /// Who is flying at `t`: a dropped vehicle leaves the show.
    fn who_flies(&mut self, t: f64) {
        if !self.drops {
            return;
        }
        let n = self.n;
        let fleet = &self.fleet;
        let dropped = |f: &Vehicle<'_>| matches!(f.failure, Some((at, FailureMode::Drop)) if t >= at);
        self.active.clear();
        self.active.extend((0..n).filter(|&i| !dropped(&fleet[i])));
        for (i, f) in fleet.iter().enumerate() {
            self.flying[i] = !dropped(f);
            self.slot[i] = usize::MAX;
        }
        for (a, &i) in self.active.iter().enumerate() {
            self.slot[i] = a;
        }
    }

    /// Each vehicle's offset from its plan and its own figures (when
    /// `measure`); what it senses (with noise) and what the avoidance sees
    /// of it, in its squashed space (but for the last step, `k == steps`).
    /// In parallel: each touches its own state only.
    fn sense(&mut self, k: usize, t: f64, measure: bool) {
        let (behind, ahead, steps, noise, kz, axy) =
            (self.behind, self.ahead, self.steps, self.noise, self.kz, self.axy);
        let zig = wind::Ziggurat::tables();
        self.fleet.par_iter_mut().zip(&mut self.work).zip(&self.flying).zip(&self.candidates).for_each(
            |(((f, w), &on), c)| {
                if !on {
                    return;
                }
                // The waypoints this step usually reads (see RING_S): around the
                // clock and the look-ahead point.
                f.path.slide(t - behind, t + ahead);
                if measure {
                    w.offset = f.state.position - f.path.position(t);
                    w.counted = !f.figures.failed_at.is_some_and(|at| t >= at);
                    if w.counted {
                        let e = w.offset.norm();
                        w.error = e;
                        f.sum += e;
                        f.samples += 1;
                        if e > f.figures.tracking_max {
                            f.figures.tracking_max = e;
                            f.figures.tracking_max_t = t;
                        }
                    }
                }
                if k == steps {
                    return;
                }
                let p = f.state.position;
                w.sensed = if noise > 0.0 {
                    let r = &mut f.noise;
                    Vec3::new(p[0] + noise * zig.normal(r), p[1] + noise * zig.normal(r), p[2] + noise * zig.normal(r))
                } else {
                    p
                };
                let v = f.state.velocity;
                w.agent = orca::Agent {
                    position: Vec3::new(w.sensed[0], w.sensed[1], w.sensed[2] * kz),
                    velocity: Vec3::new(v[0], v[1], v[2] * kz),
                    radius: axy / 2.0,
                };
                w.shift = w.agent.position - c.origin();
                w.responsive = !matches!(f.failure, Some((at, FailureMode::Hover)) if t >= at);
            },
        );
    }

    /// The fleet's errors and mean position at `t`, in vehicle order, and
    /// its positions when `t` is an instant of figure 5.
    fn measure(&mut self, t: f64) {
        let (active, work, fleet) = (&self.active, &self.work, &self.fleet);
        let mut sum = Vec3::zeros();
        let mut ok = 0usize;
        for &i in active {
            if work[i].counted {
                sum += work[i].offset;
                ok += 1;
            }
        }
        #[allow(clippy::cast_precision_loss)]
        let mean = if ok == 0 { Vec3::zeros() } else { sum * (1.0 / ok as f64) };
        for &i in active {
            let w = &work[i];
            if w.counted {
                self.tracking.add(w.error, i, t);
                self.synchrony.add((w.offset - mean).norm(), i, t);
            }
        }
        #[allow(clippy::cast_precision_loss)]
        let centre = if active.is_empty() {
            Vec3::zeros()
        } else {
            active.iter().fold(Vec3::zeros(), |s, &i| s + fleet[i].state.position) * (1.0 / active.len() as f64)
        };
        self.mean_path.push(centre);
        for &(ft, st) in self.shows {
            if (t - ft).abs() < self.ctrl / 2.0 {
                self.snapshots.push(Snapshot {
                    t_s: t,
                    show_t_s: st,
                    positions: fleet.iter().map(|v| v.state.position).collect(),
                });
            }
        }
    }

    /// Each vehicle's neighbours — its ten nearest: from its candidates
    /// when they tell them for certain, else from the k-d tree, the search
    /// started from its candidates (the same result, found sooner) —, then
    /// v_pref, the velocity without neighbours (v_pref within reach), the
    /// avoidance's velocity, and (when `measure`) the closest of its pairs:
    /// into `out`.
    fn avoid(&mut self, t: f64, measure: bool) {
        let work = &self.work;
        self.points.clear();
        self.points.extend(self.active.iter().map(|&i| <[f64; 3]>::from(work[i].agent.position)));
        // A renewal searches the tree for every vehicle: built now (in
        // parallel when large); otherwise when some vehicle first needs it.
        let spare = std::mem::take(&mut self.tree);
        let tree = if self.renew { LazyTree::built(spare, &self.points) } else { LazyTree::new(spare) };
        // How the fleet has moved since the candidates' renewal; a vehicle
        // lost to NaN counts as having gone anywhere (no tree search finds
        // it, but nothing else is assumed of it).
        let drift = neighbours::Drift::of(self.active.iter().map(|&i| work[i].shift));
        let gains = &self.sim.gains;
        let (veh, kz, ground, ctrl, tau) = (self.veh, self.kz, self.ground, self.ctrl, self.tau);
        let (max_speed, max_dv) = (self.max_speed, self.max_dv);
        let fleet_ref = &self.fleet;
        let search = Neighbours {
            tree: &tree,
            points: &self.points,
            slot: &self.slot,
            active: &self.active,
            distance: self.neighbour_distance,
            reach: self.reach,
            renew: self.renew,
            drift,
        };
        self.fleet
            .par_iter()
            .zip(&mut self.near)
            .zip(&mut self.candidates)
            .zip(&self.flying)
            .enumerate()
            .map_init(
                || Scratch { planes: Vec::with_capacity(MAX_NEIGHBOURS), ..Scratch::default() },
                |s, (i, (((f, nb), c), &on))| {
                    let mut o = Out::default();
                    if !on {
                        return o;
                    }
                    o.searched = search.find(i, c, work[i].shift, &mut s.seeds, &mut s.found);
                    nb.len = s.found.len();
                    for (d, &(_, j)) in nb.ids.iter_mut().zip(s.found.iter()) {
                        *d = j;
                    }
                    let near = &nb.ids[..nb.len];
                    if measure {
                        o.closest = closest_of(fleet_ref, i, near, ground, t);
                    }
                    let w = &work[i];
                    if !w.responsive {
                        return o;
                    }
                    let c = follow::preferred(&f.path, gains, t, WINDOW_S, w.sensed, f.state.velocity);
                    let pref = clamp_norm(c.preferred, veh.max_speed);
                    let sq = Vec3::new(pref[0], pref[1], pref[2] * kz);
                    let last = Vec3::new(f.command[0], f.command[1], f.command[2] * kz);
                    let others = near.iter().map(|&j| (&work[j].agent, work[j].responsive));
                    let (free, v) = neighbours::avoid(
                        &w.agent,
                        others,
                        sq,
                        last,
                        max_speed,
                        max_dv,
                        tau,
                        ctrl,
                        &mut s.planes,
                        &mut s.solver,
                    );
                    o.pref = pref;
                    o.free = Vec3::new(free[0], free[1], free[2] / kz);
                    o.v = Vec3::new(v[0], v[1], v[2] / kz);
                    o
                },
            )
            .collect_into_vec(&mut self.out);
        self.tree = tree.into_inner();
        self.renew =
            self.plain || neighbours::renew_after(self.out.iter().filter(|o| o.searched).count(), self.active.len());
    }

    /// The closest pair so far (when `measure`): the first smallest in
    /// vehicle order, then neighbour order (a vehicle's own candidates
    /// already reduced so); and the traced vehicle's speeds at `t`.
    fn record(&mut self, t: f64, measure: bool) {
        if measure {
            for &i in &self.active {
                if let Some((first, best)) = self.out[i].closest.take() {
                    let now = self.closest.as_ref().map_or(first.distance, |c| c.distance);
                    if self.closest.is_none() {
                        self.closest = Some(first);
                    }
                    if best.distance < now {
                        self.closest = Some(best);
                    }
                }
            }
        }
        if self.flying.get(TRACED).copied().unwrap_or(false) {
            let f = &self.fleet[TRACED];
            self.trace.t.push(t);
            self.trace.sim.push(f.state.velocity.norm());
            self.trace.pref.push(self.out[TRACED].pref.norm());
            let pk = f.path.index(t);
            self.trace.traj.push(f.path.v(pk).norm());
        }
    }

    /// Takes the avoidance's commands and flies the control step (the
    /// vehicles' own loops and dynamics at the integration step, in the
    /// wind), counting the activations. Each vehicle's gusts for the step
    /// are drawn first (they do not depend on its state within the step);
    /// then the fleet is flown four vehicles at a time, side by side
    /// ([`quad::Stepper::steps4`]: each vehicle as it flies alone, bit for
    /// bit).
    fn fly_step(&mut self) {
        let (ctrl, sub_steps, h) = (self.ctrl, self.sub_steps, self.h);
        self.air.resize(self.n * sub_steps, Vec3::zeros());
        self.activations += self
            .fleet
            .par_iter_mut()
            .zip(self.air.par_chunks_mut(sub_steps))
            .zip(&self.out)
            .zip(&self.work)
            .zip(&self.flying)
            .map(|((((v, air), o), w), &on)| {
                if !on {
                    return 0;
                }
                let act = w.responsive && (o.v - o.free).norm() > ACTIVATION;
                if act {
                    v.figures.activations += 1;
                }
                v.feed = (o.v - v.command) * (1.0 / ctrl);
                v.command = o.v;
                // The turbulence's filters at the altitude and airspeed of
                // the control step's start, held over its sub-steps (each
                // still drawing its own gust).
                let gusts = &mut v.wind;
                match gusts.coefficients(h, v.state.position[2], v.state.velocity.norm()) {
                    Some(c) => air.iter_mut().for_each(|a| *a = gusts.step_with(&c).into()),
                    None => air.fill(gusts.steady().into()),
                }
                u64::from(act)
            })
            .sum::<u64>();
        let stepper = &self.stepper;
        self.fleet.par_chunks_mut(4).zip(self.air.par_chunks(4 * sub_steps)).zip(self.flying.par_chunks(4)).for_each(
            |((vs, air), on)| {
                // A lane without a flying vehicle flies a copy of the first
                // lane's, and is let go.
                let Some(first) = on.iter().position(|&f| f) else { return };
                let pick = |l: usize| if on.get(l).copied().unwrap_or(false) { l } else { first };
                let mut states: [quad::State; 4] = std::array::from_fn(|l| vs[pick(l)].state);
                let command = std::array::from_fn(|l| vs[pick(l)].command);
                let feed = std::array::from_fn(|l| vs[pick(l)].feed);
                let winds = std::array::from_fn(|l| &air[pick(l) * sub_steps..(pick(l) + 1) * sub_steps]);
                stepper.steps4(&mut states, &command, &feed, winds);
                for (l, v) in vs.iter_mut().enumerate() {
                    if on[l] {
                        v.state = states[l];
                    }
                }
            },
        );
    }

    /// The run's figures: each vehicle's mean tracking error, the fleet's
    /// statistics, its closest approach and what was traced.
    fn finish(mut self, dist: &Disturbances, default: bool, clock: Instant) -> Run {
        for f in &mut self.fleet {
            #[allow(clippy::cast_precision_loss)]
            let m = if f.samples > 0 { f.sum / f.samples as f64 } else { 0.0 };
            f.figures.tracking_mean = m;
        }
        Run {
            disturbances: dist.clone(),
            default_disturbances: default,
            tracking: self.tracking.stats(),
            synchrony: self.synchrony.stats(),
            closest: self.closest,
            activations: self.activations,
            vehicles: self.fleet.into_iter().map(|f| f.figures).collect(),
            steps: self.steps,
            trace: self.trace,
            snapshots: self.snapshots,
            mean_path: self.mean_path,
            seconds: clock.elapsed().as_secs_f64(),
        }
    }
}

/// Flies trajectories sampled at the control step (each a [`follow::Path`]
/// from flight time 0 to `setup.end`). Each path keeps only the waypoints
/// the controller reads around the clock ([`follow::Path::slide`]): the
/// run's memory grows with the fleet, not with the fleet times the flight.
#[must_use]
pub fn fly_paths(setup: &Setup<'_>, paths: Vec<follow::Path<'_>>, dist: &Disturbances, default: bool) -> Run {
    fly_searching(setup, paths, dist, default, false)
}

/// [`fly_paths`], each vehicle's neighbours searched in the tree at every
/// step when `plain` (else from its candidates when they are sure).
fn fly_searching(
    setup: &Setup<'_>,
    paths: Vec<follow::Path<'_>>,
    dist: &Disturbances,
    default: bool,
    plain: bool,
) -> Run {
    let clock = Instant::now();
    let params = quad::Params::of(setup.vehicle);
    let mut run = Flight::new(setup, &params, paths, dist);
    run.plain = plain;
    let steps = run.steps;
    if let Some(p) = run.progress {
        p.recount(steps as u64 + 1);
    }
    for k in 0..=steps {
        if let Some(p) = run.progress {
            // Cancelled: no further step (the run is then of the steps
            // flown, and the pass gives nothing).
            if p.is_cancelled() {
                break;
            }
            p.tick();
        }
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * run.ctrl;
        run.who_flies(t);
        let measure = t <= run.end + 1e-9;
        run.sense(k, t, measure);
        if measure {
            run.measure(t);
        }
        if k == steps {
            break;
        }
        run.avoid(t, measure);
        run.record(t, measure);
        run.fly_step();
    }
    run.finish(dist, default, clock)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's figure 5 show (fifteen vehicles that take off, fly a
    /// sphere and a square and land together), flown nominal and in 5 m/s
    /// of wind with light turbulence and 2 cm of sensing noise: the flight
    /// whose neighbours come from the candidates when they are sure of
    /// them is the flight whose neighbours come from the tree at every
    /// step, bit for bit (every figure, every vehicle's, the trace and
    /// the snapshots).
    #[test]
    fn the_candidates_fly_the_plain_searchs_flight() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shows/paper/fig5_sphere_square.show");
        let mut c = crate::driver::compile_file(&path);
        let passes = crate::driver::run_passes(&mut c, crate::stage::Stage::Spline);
        let (Some(show), Some(plan), Some(splines)) = (c.ir.as_ref(), passes.plan.as_ref(), passes.splines.as_ref())
        else {
            panic!("fig5 did not compile: {:?}", c.diags);
        };
        #[allow(clippy::cast_precision_loss)]
        let end = splines.vehicles.iter().map(|v| v.spline.period * v.spline.segments() as f64).fold(0.0, f64::max);
        let ctrl = 1.0 / show.simulation.control_rate;
        let setup = Setup {
            sim: &show.simulation,
            vehicle: &show.fleet.vehicle,
            ground: crate::verify::ground_height(show),
            end,
            snapshots: super::super::snapshot_times(show, plan),
            progress: None,
        };
        let windy = Disturbances {
            wind_speed: 5.0,
            wind_from: 30.0,
            turbulence: ir::Turbulence::Light,
            position_noise: 0.02,
            failures: vec![],
        };
        for dist in [Disturbances::none(), windy] {
            let paths = || splines.vehicles.iter().map(|v| follow::Path::of(&v.spline, ctrl, end)).collect();
            let fast = fly_searching(&setup, paths(), &dist, false, false);
            let plain = fly_searching(&setup, paths(), &dist, false, true);
            assert_eq!(Run { seconds: 0.0, ..fast }, Run { seconds: 0.0, ..plain }, "wind {}", dist.wind_speed);
        }
    }
}
