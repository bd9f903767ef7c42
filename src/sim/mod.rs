//! The simulation pass: the fleet flown through its verified trajectories
//! by quadrotor models ([`quad`]), each steered by the trajectory-following
//! controller of the paper's eq. (12)-(15) ([`follow`]), the preferred
//! velocities made collision-free by 3-D reciprocal avoidance with the
//! acceleration limit inside its linear program ([`orca`]), under wind,
//! turbulence ([`wind`]), sensing noise and vehicle failures.
//!
//! Two runs: `nominal` (no disturbance) and `disturbed` (the show's
//! disturbances and the command line's, or light default ones when none is
//! set). Each measures how far the vehicles stray from their plan (tracking
//! error), how much the formation deforms (synchrony error: the same after
//! removing the fleet's mean offset at that instant), how close they come,
//! and how often the avoidance changes a velocity.
//!
//! Two rates: the controller and the avoidance run at the control rate
//! (the rate a ground station or an onboard planner sends set-points); the
//! vehicles' own loops and dynamics run at the integration step.

pub mod figures;
pub mod follow;
pub mod neighbours;
pub mod orca;
pub mod quad;
pub mod wind;

use std::time::Instant;

use miette::{Diagnostic, LabeledSpan};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::assign::Plan;
use crate::ir::{self, Disturbances, FailureMode, Turbulence};
use crate::progress::Progress;
use crate::rng::Rng;
use crate::source::Span;
use crate::spline::Splines;
use crate::verify::Figure;

use crate::geom::kdtree::KdTree;
use crate::math::{Vec3, clamp_norm};
pub use neighbours::MAX_NEIGHBOURS;
use neighbours::{CANDIDATE_REACH, Candidates, Neighbours};

/// A step where |v − v_pref| exceeds this is an avoidance activation, m/s.
pub const ACTIVATION: f64 = 0.05;

/// The controller searches its closest waypoints within this much time of
/// where the vehicle should be, s.
pub const WINDOW_S: f64 = 2.0;

/// Each path keeps the waypoints of this long either side of the clock
/// (and of the look-ahead point), s: those a step usually reads.
const RING_S: f64 = 0.25;

/// The trajectories are flown this long past their end, s, so that the
/// last descent settles on the ground.
const SETTLE_S: f64 = 1.0;

/// Histogram resolution of the error percentiles, m.
const BIN_M: f64 = 1e-4;

/// The steady wind of the default disturbed run, m/s.
pub const DEFAULT_WIND: f64 = 3.0;

/// The sensing noise of the default disturbed run, m.
pub const DEFAULT_NOISE: f64 = 0.02;

/// The disturbed run's disturbances: those set (in the show or on the
/// command line), or the defaults — a 3 m/s wind from +X with light
/// turbulence and 2 cm of sensing noise — when none is.
#[must_use]
pub fn disturbed_conditions(d: &Disturbances) -> (Disturbances, bool) {
    let none =
        d.wind_speed == 0.0 && d.turbulence == Turbulence::None && d.position_noise == 0.0 && d.failures.is_empty();
    if none {
        (
            Disturbances {
                wind_speed: DEFAULT_WIND,
                wind_from: 0.0,
                turbulence: Turbulence::Light,
                position_noise: DEFAULT_NOISE,
                failures: vec![],
            },
            true,
        )
    } else {
        (d.clone(), false)
    }
}

/// The avoidance's volume: an ellipsoid (semi-axes `xy`, `z`, m, for the
/// distance between two centres) inscribed in the clearance the
/// verification checks — as wide as the required separation or the two
/// bodies plus margin side by side, whichever is more, and as tall as the
/// separation or the two stacked. It touches the clearance cylinder's
/// sides and caps, so it never pushes apart two vehicles whose verified
/// plan is clear, and it holds every pair off the faces of the cylinder.
#[must_use]
pub fn avoidance_volume(v: &ir::Vehicle) -> (f64, f64) {
    let s = v.min_separation;
    let (c, d) = crate::verify::model_of(v).sizes();
    (c.max(s), d.max(s))
}

/// Statistics of an error over every (vehicle, sample).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Mean, m.
    pub mean: f64,
    /// 99th percentile, m (to the histogram's 0.1 mm).
    pub p99: f64,
    /// Largest, m.
    pub max: f64,
    /// The vehicle of the largest.
    pub vehicle: usize,
    /// Flight time of the largest, s.
    pub t_s: f64,
}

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

/// One vehicle's figures in a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VehicleFigures {
    /// Mean tracking error, m.
    pub tracking_mean: f64,
    /// Largest tracking error, m.
    pub tracking_max: f64,
    /// When, s.
    pub tracking_max_t: f64,
    /// Control steps where its avoidance changed its velocity.
    pub activations: u64,
    /// Whether it failed in the run (and from when it is left out).
    pub failed_at: Option<f64>,
}

/// The closest two vehicles came.
#[derive(Clone, Debug, PartialEq)]
pub struct Closest {
    /// Centre distance, m.
    pub distance: f64,
    /// The pair.
    pub vehicles: [usize; 2],
    /// Flight time, s.
    pub t_s: f64,
}

/// One vehicle's speeds over a run (figure 6).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// The vehicle.
    pub vehicle: usize,
    /// Flight times, s.
    pub t: Vec<f64>,
    /// |v_sim|, m/s.
    pub sim: Vec<f64>,
    /// |v_pref|, m/s.
    pub pref: Vec<f64>,
    /// |v_traj| (the trajectory's own), m/s.
    pub traj: Vec<f64>,
}

/// The fleet's positions at an instant (figure 5).
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Flight time, s.
    pub t_s: f64,
    /// Show time, s.
    pub show_t_s: f64,
    /// Every vehicle's simulated position, m.
    pub positions: Vec<Vec3>,
}

/// The result of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// The disturbances flown.
    pub disturbances: Disturbances,
    /// Whether they are the defaults (none was set).
    pub default_disturbances: bool,
    /// |p_sim − p_plan| over every vehicle and sample.
    pub tracking: Stats,
    /// The same after removing the fleet's mean offset at each instant.
    pub synchrony: Stats,
    /// The closest two vehicles came (pairs on the ground left out).
    pub closest: Option<Closest>,
    /// Control steps × vehicles where |v − v_pref| > 0.05 m/s.
    pub activations: u64,
    /// Per vehicle.
    pub vehicles: Vec<VehicleFigures>,
    /// Control steps flown.
    pub steps: usize,
    /// The first vehicle's speeds.
    pub trace: Trace,
    /// The fleet at each keyframe, with the mean path.
    pub snapshots: Vec<Snapshot>,
    /// The fleet's mean simulated position at each control step.
    pub mean_path: Vec<Vec3>,
    /// Wall-clock time of the run, s.
    pub seconds: f64,
}

/// The thresholds a run must keep, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thresholds {
    /// Largest p99 tracking error.
    pub tracking_p99: f64,
    /// Largest p99 synchrony error.
    pub synchrony_p99: f64,
    /// Smallest centre distance.
    pub min_separation: f64,
    /// Whether the tracking threshold was set by the show.
    pub tracking_set: bool,
    /// Whether the synchrony threshold was set by the show.
    pub synchrony_set: bool,
}

/// The thresholds of a show: as set, or by default half the required
/// separation for the p99 tracking and synchrony errors — the shape's
/// points are at least that far apart, so a vehicle further than half of
/// it from its place is nearer another's: the picture breaks — and, for
/// the closest approach in flight, the bodies themselves (2r): below it
/// they touch.
#[must_use]
pub fn thresholds(show: &ir::Show) -> Thresholds {
    thresholds_of(&show.fleet.vehicle, &show.simulation.thresholds)
}

/// The thresholds for vehicle type `v` with the settings `t`.
#[must_use]
pub fn thresholds_of(v: &ir::Vehicle, t: &ir::SimThresholds) -> Thresholds {
    let body = match v.separation {
        ir::SeparationModel::Cylinder => 2.0 * v.radius,
        ir::SeparationModel::Ellipsoid { horizontal, .. } => 2.0 * horizontal,
    };
    let half = v.min_separation / 2.0;
    Thresholds {
        tracking_p99: t.max_tracking_p99.unwrap_or(half),
        synchrony_p99: t.max_synchrony_p99.unwrap_or(half),
        min_separation: body,
        tracking_set: t.max_tracking_p99.is_some(),
        synchrony_set: t.max_synchrony_p99.is_some(),
    }
}

/// What the simulation pass returns.
#[derive(Debug)]
pub struct Outcome {
    /// The two runs.
    pub nominal: Run,
    /// With disturbances.
    pub disturbed: Run,
    /// Thresholds broken.
    pub diagnostics: Vec<SimError>,
    /// The thresholds they were held to.
    pub thresholds: Thresholds,
    /// Wall-clock time, s.
    pub seconds: f64,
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
    /// How far it has moved in the squashed space since its candidates
    /// were renewed, m.
    moved: f64,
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
            moved: 0.0,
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

/// Flies the fleet once under `dist`.
#[must_use]
#[allow(clippy::too_many_lines)]
pub fn fly(
    show: &ir::Show,
    plan: &Plan,
    splines: &Splines,
    dist: &Disturbances,
    default: bool,
    progress: &Progress,
) -> Run {
    #[allow(clippy::cast_precision_loss)]
    let end = splines.vehicles.iter().map(|v| v.spline.period * v.spline.segments() as f64).fold(0.0, f64::max);
    let ctrl = 1.0 / show.simulation.control_rate;
    let paths = splines.vehicles.iter().map(|v| follow::Path::of(&v.spline, ctrl, end)).collect();
    let setup = Setup {
        sim: &show.simulation,
        vehicle: &show.fleet.vehicle,
        ground: crate::verify::ground_height(show),
        end,
        snapshots: snapshot_times(show, plan),
        progress: Some(progress),
    };
    fly_paths(&setup, paths, dist, default)
}

/// What a run needs besides the trajectories.
#[derive(Clone, Debug)]
pub struct Setup<'a> {
    /// The simulation settings (rates, gains, seed).
    pub sim: &'a ir::Simulation,
    /// The vehicle type.
    pub vehicle: &'a ir::Vehicle,
    /// Below this altitude a pair both low is on its pads: left out of the
    /// closest approach, m.
    pub ground: f64,
    /// The end of the trajectories, s.
    pub end: f64,
    /// The instants of figure 5, (flight time, show time).
    pub snapshots: Vec<(f64, f64)>,
    /// Told the control steps to fly and each one flown.
    pub progress: Option<&'a Progress>,
}

/// Flies trajectories sampled at the control step (each a [`follow::Path`]
/// from flight time 0 to `setup.end`). Each path keeps only the waypoints
/// the controller reads around the clock ([`follow::Path::slide`]): the
/// run's memory grows with the fleet, not with the fleet times the flight.
#[must_use]
#[allow(clippy::too_many_lines)]
pub fn fly_paths(setup: &Setup<'_>, paths: Vec<follow::Path<'_>>, dist: &Disturbances, default: bool) -> Run {
    let clock = Instant::now();
    let sim = setup.sim;
    let veh = setup.vehicle;
    let params = quad::Params::of(veh);
    let n = paths.len();
    let end = setup.end;
    let ctrl = 1.0 / sim.control_rate;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let sub_steps = ((ctrl / sim.step).round() as usize).max(1);
    #[allow(clippy::cast_precision_loss)]
    let h = ctrl / sub_steps as f64;
    let (axy, az) = avoidance_volume(veh);
    let kz = axy / az;
    let ground = setup.ground;
    let tau = sim.horizon;
    let neighbour_distance = axy + 2.0 * veh.max_speed * tau;
    // The avoidance works in a space squashed along z, where its volume is
    // a sphere; speed and reach are bounded there by the smaller of their
    // real-space bounds (the ellipsoid's inner ball).
    let shrink = kz.min(1.0);
    let max_dv = veh.max_accel * ctrl * shrink;
    let max_speed = veh.max_speed * shrink;
    let mut fleet: Vec<Vehicle<'_>> = paths
        .into_iter()
        .enumerate()
        .map(|(i, path)| {
            let (start, last) = (path.first(), path.last());
            let floor = start[2].min(last[2]);
            let failure = dist.failures.iter().find(|f| f.vehicle == i).map(|f| (f.at, f.mode));
            Vehicle {
                path,
                state: quad::State::at_rest(start, floor),
                wind: wind::Wind::new(dist.wind_speed, dist.wind_from, dist.turbulence, sim.seed, i),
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
    let mut tracking = Collector::new();
    let mut synchrony = Collector::new();
    let mut closest: Option<Closest> = None;
    let mut activations = 0u64;
    let traced = 0usize;
    let mut trace = Trace { vehicle: traced, ..Trace::default() };
    let mut mean_path = Vec::with_capacity(steps + 1);
    let shows: &[(f64, f64)] = &setup.snapshots;
    let mut snapshots: Vec<Snapshot> = vec![];
    let noise = dist.position_noise;
    let drops = fleet.iter().any(|f| matches!(f.failure, Some((_, FailureMode::Drop))));
    let stepper = quad::Stepper::new(&params, h);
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
    let mut active: Vec<usize> = (0..n).collect();
    let mut slot: Vec<usize> = (0..n).collect();
    let mut flying = vec![true; n];
    let mut work: Vec<Work> = vec![Work::default(); n];
    let mut near: Vec<Near> = vec![Near { len: 0, ids: [0; MAX_NEIGHBOURS] }; n];
    let mut candidates: Vec<Candidates> = vec![Candidates::default(); n];
    let reach = neighbour_distance * (1.0 + CANDIDATE_REACH);
    let mut renew = true;
    let mut points: Vec<[f64; 3]> = vec![];
    let mut tree = KdTree::default();
    let mut out: Vec<Out> = vec![];
    if let Some(p) = setup.progress {
        p.recount(steps as u64 + 1);
    }
    for k in 0..=steps {
        if let Some(p) = setup.progress {
            p.tick();
        }
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * ctrl;
        // Who is flying: a dropped vehicle leaves the show.
        if drops {
            let dropped = |f: &Vehicle<'_>| matches!(f.failure, Some((at, FailureMode::Drop)) if t >= at);
            active.clear();
            active.extend((0..n).filter(|&i| !dropped(&fleet[i])));
            for (i, f) in fleet.iter().enumerate() {
                flying[i] = !dropped(f);
                slot[i] = usize::MAX;
            }
            for (a, &i) in active.iter().enumerate() {
                slot[i] = a;
            }
        }
        let measure = t <= end + 1e-9;
        // Each vehicle's offset from its plan and its own figures; what it
        // senses (with noise) and what the avoidance sees of it, in its
        // squashed space. In parallel: each touches its own state only.
        fleet.par_iter_mut().zip(&mut work).zip(&flying).zip(&candidates).for_each(|(((f, w), &on), c)| {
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
                Vec3::new(
                    p[0] + noise * r.next_normal(),
                    p[1] + noise * r.next_normal(),
                    p[2] + noise * r.next_normal(),
                )
            } else {
                p
            };
            let v = f.state.velocity;
            w.agent = orca::Agent {
                position: Vec3::new(w.sensed[0], w.sensed[1], w.sensed[2] * kz),
                velocity: Vec3::new(v[0], v[1], v[2] * kz),
                radius: axy / 2.0,
            };
            w.moved = (w.agent.position - c.origin()).norm();
            w.responsive = !matches!(f.failure, Some((at, FailureMode::Hover)) if t >= at);
        });
        // The fleet's errors and mean position, in vehicle order.
        if measure {
            let mut sum = Vec3::zeros();
            let mut ok = 0usize;
            for &i in &active {
                if work[i].counted {
                    sum += work[i].offset;
                    ok += 1;
                }
            }
            #[allow(clippy::cast_precision_loss)]
            let mean = if ok == 0 { Vec3::zeros() } else { sum * (1.0 / ok as f64) };
            for &i in &active {
                let w = &work[i];
                if w.counted {
                    tracking.add(w.error, i, t);
                    synchrony.add((w.offset - mean).norm(), i, t);
                }
            }
            #[allow(clippy::cast_precision_loss)]
            let centre = if active.is_empty() {
                Vec3::zeros()
            } else {
                active.iter().fold(Vec3::zeros(), |s, &i| s + fleet[i].state.position) * (1.0 / active.len() as f64)
            };
            mean_path.push(centre);
            for &(ft, st) in shows {
                if (t - ft).abs() < ctrl / 2.0 {
                    snapshots.push(Snapshot {
                        t_s: t,
                        show_t_s: st,
                        positions: fleet.iter().map(|v| v.state.position).collect(),
                    });
                }
            }
        }
        if k == steps {
            break;
        }
        points.clear();
        points.extend(active.iter().map(|&i| <[f64; 3]>::from(work[i].agent.position)));
        tree.build(&points);
        // The most any vehicle has moved since the candidates' renewal; a
        // vehicle lost to NaN counts as having gone anywhere (no tree search
        // finds it, but nothing else is assumed of it).
        let d_max = active
            .iter()
            .fold(0.0f64, |m, &i| m.max(if work[i].moved.is_nan() { f64::INFINITY } else { work[i].moved }));
        let gains = &sim.gains;
        // Each vehicle's neighbours — its ten nearest: from its candidates
        // when they tell them for certain, else from the tree, the search
        // started from its candidates (the same result, found sooner) —,
        // then v_pref,
        // the velocity without neighbours (v_pref within reach), the
        // avoidance's velocity, and the closest of its pairs.
        let fleet_ref = &fleet;
        let work_ref = &work;
        let search = Neighbours {
            tree: &tree,
            points: &points,
            slot: &slot,
            active: &active,
            distance: neighbour_distance,
            reach,
            renew,
            d_max,
        };
        fleet
            .par_iter()
            .zip(&mut near)
            .zip(&mut candidates)
            .zip(&flying)
            .enumerate()
            .map_init(
                || Scratch { planes: Vec::with_capacity(MAX_NEIGHBOURS), ..Scratch::default() },
                |s, (i, (((f, nb), c), &on))| {
                    let mut o = Out::default();
                    if !on {
                        return o;
                    }
                    o.searched = search.find(i, c, work_ref[i].moved, &mut s.seeds, &mut s.found);
                    nb.len = s.found.len();
                    for (d, &(_, j)) in nb.ids.iter_mut().zip(s.found.iter()) {
                        *d = j;
                    }
                    let near = &nb.ids[..nb.len];
                    if measure {
                        o.closest = closest_of(fleet_ref, i, near, ground, t);
                    }
                    let w = &work_ref[i];
                    if !w.responsive {
                        return o;
                    }
                    let c = follow::preferred(&f.path, gains, t, WINDOW_S, w.sensed, f.state.velocity);
                    let pref = clamp_norm(c.preferred, veh.max_speed);
                    let sq = Vec3::new(pref[0], pref[1], pref[2] * kz);
                    let last = Vec3::new(f.command[0], f.command[1], f.command[2] * kz);
                    let others = near.iter().map(|&j| (&work_ref[j].agent, work_ref[j].responsive));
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
            .collect_into_vec(&mut out);
        renew = neighbours::renew_after(out.iter().filter(|o| o.searched).count(), active.len());
        // The closest pair: the first smallest in vehicle order, then
        // neighbour order (a vehicle's own candidates already reduced so).
        if measure {
            for &i in &active {
                if let Some((first, best)) = out[i].closest.take() {
                    let now = closest.as_ref().map_or(first.distance, |c| c.distance);
                    if closest.is_none() {
                        closest = Some(first);
                    }
                    if best.distance < now {
                        closest = Some(best);
                    }
                }
            }
        }
        if flying.get(traced).copied().unwrap_or(false) {
            let f = &fleet[traced];
            trace.t.push(t);
            trace.sim.push(f.state.velocity.norm());
            trace.pref.push(out[traced].pref.norm());
            let pk = f.path.index(t);
            trace.traj.push(f.path.v(pk).norm());
        }
        // Take the commands, and fly.
        activations += fleet
            .par_iter_mut()
            .zip(&out)
            .zip(&work)
            .zip(&flying)
            .map(|(((v, o), w), &on)| {
                if !on {
                    return 0;
                }
                let act = w.responsive && (o.v - o.free).norm() > ACTIVATION;
                if act {
                    v.figures.activations += 1;
                }
                v.feed = (o.v - v.command) * (1.0 / ctrl);
                v.command = o.v;
                let (cmd, feed) = (v.command, v.feed);
                for _ in 0..sub_steps {
                    let air = v.state.velocity.norm();
                    let wnd = v.wind.step(h, v.state.position[2], air);
                    stepper.step(&mut v.state, cmd, feed, wnd.into());
                }
                u64::from(act)
            })
            .sum::<u64>();
    }
    for f in &mut fleet {
        #[allow(clippy::cast_precision_loss)]
        let m = if f.samples > 0 { f.sum / f.samples as f64 } else { 0.0 };
        f.figures.tracking_mean = m;
    }
    Run {
        disturbances: dist.clone(),
        default_disturbances: default,
        tracking: tracking.stats(),
        synchrony: synchrony.stats(),
        closest,
        activations,
        vehicles: fleet.into_iter().map(|f| f.figures).collect(),
        steps,
        trace,
        snapshots,
        mean_path,
        seconds: clock.elapsed().as_secs_f64(),
    }
}

/// The instants of figure 5: each keyframe's show time (at most eight),
/// as (flight time, show time).
fn snapshot_times(show: &ir::Show, plan: &Plan) -> Vec<(f64, f64)> {
    let kfs = &show.timeline.keyframes;
    let pick: Vec<usize> =
        if kfs.len() <= 8 { (0..kfs.len()).collect() } else { (0..8).map(|k| k * (kfs.len() - 1) / 7).collect() };
    pick.into_iter().map(|k| (plan.show_start() + kfs[k].time, kfs[k].time)).collect()
}

/// Whether a run keeps its thresholds (a run under the default
/// disturbances always does: it is for information).
#[must_use]
pub fn passes(r: &Run, th: &Thresholds) -> bool {
    r.default_disturbances
        || r.tracking.p99 <= th.tracking_p99
            && r.synchrony.p99 <= th.synchrony_p99
            && r.closest.as_ref().is_none_or(|c| c.distance >= th.min_separation)
}

/// Runs both flights and checks them against the thresholds.
#[must_use]
pub fn run(show: &ir::Show, plan: &Plan, splines: &Splines, progress: &Progress) -> Outcome {
    let clock = Instant::now();
    progress.phase("simulate: nominal (control steps)");
    let nominal = fly(show, plan, splines, &Disturbances::none(), false, progress);
    let (d, default) = disturbed_conditions(&show.simulation.disturbances);
    progress.phase("simulate: disturbed (control steps)");
    let disturbed = fly(show, plan, splines, &d, default, progress);
    let th = thresholds(show);
    let mut diagnostics = vec![];
    diagnostics.extend(judge(show, plan, "nominal", &nominal, &th));
    // The default disturbances are for information: a show is held to
    // the disturbances it (or the command line) asks to stand.
    if !default {
        diagnostics.extend(judge(show, plan, "disturbed", &disturbed, &th));
    }
    Outcome { nominal, disturbed, diagnostics, thresholds: th, seconds: clock.elapsed().as_secs_f64() }
}

/// A simulation threshold broken.
#[derive(Clone, Debug, thiserror::Error)]
#[error("{what}")]
pub struct SimError {
    /// Its code.
    pub code: &'static str,
    /// The message.
    pub what: String,
    /// The keyframe around the worst instant (or the fleet).
    pub span: Span,
    /// The label there.
    pub label: String,
    /// What to change.
    pub help: String,
    /// The edits that fix it.
    pub suggestions: Vec<crate::diag::Suggestion>,
}

impl crate::diag::Suggest for SimError {
    fn suggestions(&self) -> Vec<crate::diag::Suggestion> {
        self.suggestions.clone()
    }
}

impl crate::diag::Finding for SimError {}

/// The simulate pass ([`run`]), in the stages' shape.
pub struct SimulatePass;

impl crate::stage::Pass for SimulatePass {
    const STAGE: crate::stage::Stage = crate::stage::Stage::Simulate;
    type Input<'a> = crate::verify::Input<'a>;
    type Output = Outcome;

    fn run(input: &crate::verify::Input<'_>, progress: &Progress) -> crate::stage::StageOutput<Outcome> {
        run(input.ir, input.plan, input.splines, progress).into()
    }
}

impl From<Outcome> for crate::stage::StageOutput<Outcome> {
    fn from(o: Outcome) -> Self {
        let d = crate::diag::Diagnostics::findings(o.diagnostics.clone());
        let seconds = o.seconds;
        crate::stage::StageOutput::new(crate::stage::Stage::Simulate, Some(o), d, seconds)
    }
}

impl Diagnostic for SimError {
    fn code<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        Some(Box::new(self.code))
    }

    fn help<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        Some(Box::new(&self.help))
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        Some(Box::new(std::iter::once(LabeledSpan::new_with_span(Some(self.label.clone()), self.span))))
    }
}

/// The keyframe span around flight time `t`, and its label.
fn place(show: &ir::Show, plan: &Plan, t: f64) -> (Span, String) {
    let keys = crate::verify::keyframes_around(show, plan, t);
    let show_t = t - plan.show_start();
    match keys.last().and_then(|&k| show.timeline.keyframes.get(k)) {
        Some(kf) => (kf.span, format!("at show time {show_t:.1} s, in this part of the show")),
        None => (show.spans.fleet, format!("at flight time {t:.1} s")),
    }
}

fn judge(show: &ir::Show, plan: &Plan, run: &str, r: &Run, th: &Thresholds) -> Vec<SimError> {
    let mut out = vec![];
    let errors = [
        (
            "showc::sim::tracking",
            &r.tracking,
            th.tracking_p99,
            th.tracking_set,
            "the vehicles stray {p99} m from their trajectories (p99",
            "slow the moves here (longer between keyframes), lower the vehicle's max_accel for planning, or raise min_separation; the report's simulation section lists each vehicle's error",
        ),
        (
            "showc::sim::synchrony",
            &r.synchrony,
            th.synchrony_p99,
            th.synchrony_set,
            "the formation deforms by {p99} m (p99 synchrony error",
            "slow the moves here, or space the goals further apart so that avoidance is not needed",
        ),
    ];
    for (code, st, limit, set, what, help) in errors {
        if st.p99 <= limit {
            continue;
        }
        let (span, label) = place(show, plan, st.t_s);
        let from = if set {
            "set in the show's `simulation { thresholds { … } }`"
        } else {
            "by default half of min_separation"
        };
        out.push(SimError {
            code,
            what: format!(
                "in the {run} simulation {}; worst {:.3} m, vehicle {} at {:.1} s), more than the {limit:.3} m allowed ({from})",
                what.replace("{p99}", &format!("{:.3}", st.p99)),
                st.max,
                st.vehicle,
                st.t_s,
            ),
            span,
            label,
            help: help.into(),
            suggestions: vec![],
        });
    }
    if let Some(c) = &r.closest
        && c.distance < th.min_separation
    {
        let (span, label) = place(show, plan, c.t_s);
        out.push(SimError {
            code: "showc::sim::separation",
            what: format!(
                "in the {run} simulation vehicles {} and {} come {:.3} m apart at {:.1} s: their bodies ({:.3} m) touch",
                c.vehicles[0], c.vehicles[1], c.distance, c.t_s, th.min_separation
            ),
            span,
            label,
            help: "raise min_separation (room for the vehicles to stray), or lower the disturbances the show must stand".into(),
            suggestions: vec![],
        });
    }
    out
}

/// `report.json`'s `simulation` section (and `showc verify`'s), fields in
/// key order: both runs, the thresholds and the settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationReport {
    /// The disturbed run.
    pub disturbed: RunReport,
    /// The nominal run.
    pub nominal: RunReport,
    /// Whether the simulation passed.
    pub passed: bool,
    /// The settings flown (a build's report; `showc verify` flies the
    /// defaults and leaves them out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<SettingsReport>,
    /// The thresholds.
    pub thresholds: ThresholdsReport,
}

/// The thresholds a run is held to, m.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdsReport {
    /// The closest approach allowed.
    pub min_separation_m: f64,
    /// The synchrony error's p99.
    pub synchrony_p99_m: f64,
    /// The tracking error's p99.
    pub tracking_p99_m: f64,
}

impl ThresholdsReport {
    /// The thresholds as the report gives them.
    #[must_use]
    pub fn of(th: &Thresholds) -> ThresholdsReport {
        ThresholdsReport {
            min_separation_m: th.min_separation,
            synchrony_p99_m: th.synchrony_p99,
            tracking_p99_m: th.tracking_p99,
        }
    }
}

/// The simulation's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingsReport {
    /// The avoidance volume's half sizes, m.
    pub avoidance_volume_m: AvoidanceVolume,
    /// The controller's rate, Hz.
    pub control_rate_hz: f64,
    /// The controller's gains.
    pub gains: GainsReport,
    /// The avoidance's time horizon, s.
    pub horizon_s: f64,
    /// The seed of the disturbances.
    pub seed: u64,
    /// The integration step, s.
    pub step_s: f64,
}

/// The avoidance volume: horizontal and vertical, m.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AvoidanceVolume {
    /// Horizontal.
    pub xy: f64,
    /// Vertical.
    pub z: f64,
}

/// The controller gains ([`ir::Gains`]) in the report's key order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainsReport {
    /// K_atd.
    pub along_d: f64,
    /// K_atp, 1/s.
    pub along_p: f64,
    /// K_ctd.
    pub cross_d: f64,
    /// K_ctp, 1/s.
    pub cross_p: f64,
    /// K_ff, s.
    pub feed_forward: f64,
    /// How far ahead x_j is taken, s.
    pub lookahead: f64,
}

/// One run (`simulation.nominal`, `.disturbed`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunReport {
    /// Control steps where some vehicle's avoidance changed its velocity.
    pub avoidance_activations: u64,
    /// Control steps flown.
    pub control_steps: usize,
    /// The disturbances flown.
    pub disturbances: DisturbancesReport,
    /// The closest two vehicles came (none when no pair came near).
    pub min_separation_m: Option<Figure>,
    /// Whether the run kept its thresholds (a run with the default
    /// disturbances, for information, always does).
    pub passed: bool,
    /// The synchrony error.
    pub synchrony_error_m: StatsReport,
    /// The tracking error.
    pub tracking_error_m: StatsReport,
    /// Each vehicle's figures.
    pub vehicles: Vec<VehicleReport>,
}

/// An error's statistics over a run, m.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatsReport {
    /// The largest, where and when (no limit).
    pub max: Figure,
    /// The mean.
    pub mean: f64,
    /// The 99th percentile and its threshold.
    pub p99: Bound,
}

/// A value and its limit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bound {
    /// The limit, if any.
    pub limit: Option<f64>,
    /// The value.
    pub value: f64,
}

/// The disturbances of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbancesReport {
    /// Whether they are the light defaults, for information.
    pub default: bool,
    /// The vehicles that fail.
    pub failures: Vec<FailureReport>,
    /// Position-sensing noise, m (standard deviation per axis).
    pub position_noise_m: f64,
    /// The turbulence.
    pub turbulence: TurbulenceReport,
    /// Where the wind blows from, degrees counter-clockwise from +X.
    pub wind_from_deg: f64,
    /// The steady wind, m/s.
    pub wind_mps: f64,
}

/// The turbulence's strength, as the report names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurbulenceReport {
    /// None.
    None,
    /// Light.
    Light,
    /// Moderate.
    Moderate,
    /// Severe.
    Severe,
}

impl TurbulenceReport {
    /// Its name in the report.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            TurbulenceReport::None => "none",
            TurbulenceReport::Light => "light",
            TurbulenceReport::Moderate => "moderate",
            TurbulenceReport::Severe => "severe",
        }
    }
}

/// A vehicle that fails.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailureReport {
    /// What it does.
    pub mode: FailureModeReport,
    /// When, s (flight time).
    pub t_s: f64,
    /// Which vehicle.
    pub vehicle: usize,
}

/// What a failing vehicle does, as the report names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureModeReport {
    /// It hovers in place.
    Hover,
    /// It drops out.
    Drop,
}

/// One vehicle's figures in a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleReport {
    /// Control steps where its avoidance changed its velocity.
    pub avoidance_activations: u64,
    /// When it failed, s (none if it did not).
    pub failed_at_s: Option<f64>,
    /// Its largest tracking error, when (no limit).
    pub tracking_max_m: Figure,
    /// Its mean tracking error, m.
    pub tracking_mean_m: f64,
    /// Its index.
    pub vehicle: usize,
}

fn stats_report(s: &Stats, limit: Option<f64>) -> StatsReport {
    StatsReport {
        max: Figure { limit: None, t_s: s.t_s, value: s.max, vehicles: vec![s.vehicle] },
        mean: s.mean,
        p99: Bound { limit, value: s.p99 },
    }
}

impl RunReport {
    /// One run's part of the report.
    #[must_use]
    pub fn of(r: &Run, th: &Thresholds) -> RunReport {
        let d = &r.disturbances;
        RunReport {
            avoidance_activations: r.activations,
            control_steps: r.steps,
            disturbances: DisturbancesReport {
                default: r.default_disturbances,
                failures: d
                    .failures
                    .iter()
                    .map(|f| FailureReport {
                        mode: match f.mode {
                            FailureMode::Hover => FailureModeReport::Hover,
                            FailureMode::Drop => FailureModeReport::Drop,
                        },
                        t_s: f.at,
                        vehicle: f.vehicle,
                    })
                    .collect(),
                position_noise_m: d.position_noise,
                turbulence: match d.turbulence {
                    Turbulence::None => TurbulenceReport::None,
                    Turbulence::Light => TurbulenceReport::Light,
                    Turbulence::Moderate => TurbulenceReport::Moderate,
                    Turbulence::Severe => TurbulenceReport::Severe,
                },
                wind_from_deg: d.wind_from.to_degrees(),
                wind_mps: d.wind_speed,
            },
            min_separation_m: r.closest.as_ref().map(|c| Figure {
                limit: Some(th.min_separation),
                t_s: c.t_s,
                value: c.distance,
                vehicles: c.vehicles.to_vec(),
            }),
            passed: passes(r, th),
            synchrony_error_m: stats_report(&r.synchrony, Some(th.synchrony_p99)),
            tracking_error_m: stats_report(&r.tracking, Some(th.tracking_p99)),
            vehicles: r
                .vehicles
                .iter()
                .enumerate()
                .map(|(i, v)| VehicleReport {
                    avoidance_activations: v.activations,
                    failed_at_s: v.failed_at,
                    tracking_max_m: Figure {
                        limit: None,
                        t_s: v.tracking_max_t,
                        value: v.tracking_max,
                        vehicles: vec![i],
                    },
                    tracking_mean_m: v.tracking_mean,
                    vehicle: i,
                })
                .collect(),
        }
    }
}

/// The report's `simulation` section.
#[must_use]
pub fn report(show: &ir::Show, o: &Outcome) -> SimulationReport {
    let th = &o.thresholds;
    let s = &show.simulation;
    let (xy, z) = avoidance_volume(&show.fleet.vehicle);
    let g = &s.gains;
    SimulationReport {
        disturbed: RunReport::of(&o.disturbed, th),
        nominal: RunReport::of(&o.nominal, th),
        passed: o.diagnostics.is_empty(),
        settings: Some(SettingsReport {
            avoidance_volume_m: AvoidanceVolume { xy, z },
            control_rate_hz: s.control_rate,
            gains: GainsReport {
                along_d: g.along_d,
                along_p: g.along_p,
                cross_d: g.cross_d,
                cross_p: g.cross_p,
                feed_forward: g.feed_forward,
                lookahead: g.lookahead,
            },
            horizon_s: s.horizon,
            seed: s.seed,
            step_s: s.step,
        }),
        thresholds: ThresholdsReport::of(th),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use crate::ir;

    /// A small show with the paper's quadrotor, lowered; `body` goes in
    /// the show block after the fleet.
    pub(crate) fn show(body: &str) -> ir::Show {
        let text = format!(
            "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"t\" {{\n    fleet 4 × paper_quadrotor\n    {body}\n    at 0 s {{\n        sphere(radius: 2 m) at (0 m, 0 m, 10 m)\n    }}\n    at 6 s {{\n        sphere(radius: 2 m) at (6 m, 0 m, 10 m)\n    }}\n    land\n}}\n"
        );
        let c = crate::driver::compile_bytes("t.show", text.as_bytes(), None);
        assert!(!c.diags.has_errors(), "{:?}", c.diags);
        c.ir.unwrap_or_else(|| panic!("no show"))
    }
}
