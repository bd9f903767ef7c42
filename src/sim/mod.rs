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
pub mod orca;
pub mod quad;
pub mod v3;
pub mod wind;

use std::time::Instant;

use miette::{Diagnostic, LabeledSpan};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::assign::Plan;
use crate::ir::{self, Disturbances, FailureMode, Turbulence};
use crate::progress::Progress;
use crate::rng::Rng;
use crate::source::Span;
use crate::spline::Splines;

use v3::{V3, add, norm, scale, sub};

/// A step where |v − v_pref| exceeds this is an avoidance activation, m/s.
pub const ACTIVATION: f64 = 0.05;

/// The controller searches its closest waypoints within this much time of
/// where the vehicle should be, s.
pub const WINDOW_S: f64 = 2.0;

/// Each path keeps the waypoints of this long either side of the clock
/// (and of the look-ahead point), s: those a step usually reads.
const RING_S: f64 = 0.25;

/// The most neighbours each vehicle's avoidance considers.
pub const MAX_NEIGHBOURS: usize = 10;

/// The candidates each vehicle keeps for its neighbour search between two
/// renewals (see [`Candidates`]).
const CANDIDATES: usize = 2 * MAX_NEIGHBOURS;

/// How far beyond the neighbour distance the candidates are searched at a
/// renewal, as a share of it: a vehicle with fewer neighbours than it may
/// have can then tell for a while that nobody has come within reach.
const CANDIDATE_REACH: f64 = 0.25;

/// The candidates are renewed, for every vehicle, after a step in which
/// more than this share of the fleet had to search the whole tree.
const RENEW_SHARE: f64 = 1.0 / 8.0;

/// Rounding allowance of the candidates' guarantee, m: a bound has to
/// hold by this much to be trusted.
const GUARD_SLACK: f64 = 1e-6;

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
    pub positions: Vec<V3>,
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
    pub mean_path: Vec<V3>,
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
    command: V3,
    /// Its rate of change over the last control step, m/s².
    feed: V3,
    sum: f64,
    samples: u64,
}

/// A vehicle's working values in a control step.
#[derive(Clone, Copy, Debug)]
struct Work {
    /// Its offset from its plan, m.
    offset: V3,
    /// Whether it counts in the errors (not failed).
    counted: bool,
    /// |offset|, m.
    error: f64,
    /// Where it senses it is, m.
    sensed: V3,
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
            offset: [0.0; 3],
            counted: false,
            error: 0.0,
            sensed: [0.0; 3],
            agent: orca::Agent { position: [0.0; 3], velocity: [0.0; 3], radius: 0.0 },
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

/// The vehicles among which one's neighbours are looked for between two
/// renewals, so that most steps need no search of the k-d tree (a Verlet
/// list, as molecular dynamics keeps them).
///
/// At a renewal, each vehicle keeps its [`CANDIDATES`] nearest within
/// the neighbour distance and [`CANDIDATE_REACH`] beyond it, and `guard`:
/// how far the nearest of the others was (the next one, or the search's
/// reach). Since then, vehicle i has moved `d_i` and none has moved more
/// than `d_max`, so every other vehicle is still at least
/// `guard − d_i − d_max` away. When that is beyond the farthest neighbour
/// the candidates give (beyond the neighbour distance when they give
/// fewer than [`MAX_NEIGHBOURS`]), the candidates' nearest are exactly
/// the tree's; otherwise the vehicle searches the tree. Either way its
/// neighbours are the same, bit for bit.
#[derive(Clone, Copy, Debug)]
struct Candidates {
    len: usize,
    /// Vehicle indices, the first `len`.
    ids: [u32; CANDIDATES],
    /// Where it was in the squashed space at the renewal.
    origin: V3,
    /// Every vehicle not a candidate was at least this far then, m.
    guard: f64,
    /// The nearest of those (its index), when the renewal found one: with
    /// the candidates, the next renewal's search starts from it.
    next: Option<u32>,
}

impl Candidates {
    /// The candidates of a vehicle at `me` from `found`: its nearest
    /// (squared distance, vehicle index) within `reach`, nearest first (ties
    /// by index), at most [`CANDIDATES`] + 1 of them.
    fn renewed(me: V3, found: &[(f64, usize)], reach: f64) -> Candidates {
        // Vehicle indices fit 32 bits: a fleet's states alone would take
        // hundreds of gigabytes long before they did not.
        #[allow(clippy::cast_possible_truncation)]
        let id = |j: usize| j as u32;
        let mut c =
            Candidates { len: found.len().min(CANDIDATES), ids: [0; CANDIDATES], origin: me, guard: reach, next: None };
        for (d, &(_, j)) in c.ids.iter_mut().zip(found) {
            *d = id(j);
        }
        if let Some(&(e, j)) = found.get(CANDIDATES) {
            c.guard = e.sqrt();
            c.next = Some(id(j));
        }
        c
    }

    /// The vehicles it kept (the candidates, then the next nearest).
    fn kept(&self) -> impl Iterator<Item = usize> + '_ {
        self.ids[..self.len].iter().chain(&self.next).map(|&j| j as usize)
    }
}

/// Keeps of `found` (nearest first) its neighbours: the first, at most
/// [`MAX_NEIGHBOURS`], strictly within `distance`.
fn keep_nearest(found: &mut Vec<(f64, usize)>, distance: f64) {
    let range = distance * distance;
    let within = found.iter().take(MAX_NEIGHBOURS).take_while(|&&(e, _)| e < range).count();
    found.truncate(within);
}

/// One control step's neighbour search over the flying vehicles: their
/// squashed positions `points` (the tree's, by index among the flying),
/// each vehicle's index there (`slot`, `usize::MAX` once it has dropped)
/// and back (`active`).
struct Neighbours<'a> {
    tree: &'a orca::KdTree,
    points: &'a [V3],
    slot: &'a [usize],
    active: &'a [usize],
    /// The neighbour distance, and the candidates' search reach, m.
    distance: f64,
    reach: f64,
    /// Whether every vehicle renews its candidates this step.
    renew: bool,
    /// The most any vehicle has moved since the last renewal, m.
    d_max: f64,
}

impl Neighbours<'_> {
    /// Vehicle `i`'s neighbours into `found` as (squared distance, vehicle
    /// index), nearest first, ties by index: at most [`MAX_NEIGHBOURS`]
    /// strictly within the distance, bit for bit the tree's. From its
    /// candidates `c` when they are certain of them (it having moved
    /// `moved` since the renewal), else from the tree, the search started
    /// from the candidates; renewing them first when the step does. `true`
    /// when it searched the tree for want of certainty.
    fn find(
        &self,
        i: usize,
        c: &mut Candidates,
        moved: f64,
        seeds: &mut Vec<(f64, usize)>,
        found: &mut Vec<(f64, usize)>,
    ) -> bool {
        let me = self.points[self.slot[i]];
        let unsure = !self.renew && !self.among_candidates(c, me, moved, found);
        if self.renew || unsure {
            let (range, max) = if self.renew { (self.reach, CANDIDATES + 1) } else { (self.distance, MAX_NEIGHBOURS) };
            let last = c.kept().map(|j| self.slot[j]);
            self.tree.nearest_warm(self.points, self.slot[i], range, max, last, seeds, found);
            for x in found.iter_mut() {
                x.1 = self.active[x.1];
            }
        }
        if self.renew {
            *c = Candidates::renewed(me, found, self.reach);
            keep_nearest(found, self.distance);
        }
        unsure
    }

    /// The neighbours among the candidates into `found`: `true` when they
    /// are certainly the fleet's (see [`Candidates`]).
    fn among_candidates(&self, c: &Candidates, me: V3, moved: f64, found: &mut Vec<(f64, usize)>) -> bool {
        found.clear();
        let range = self.distance * self.distance;
        for &j in &c.ids[..c.len] {
            let j = j as usize;
            // A dropped vehicle is not among the flying.
            let Some(&p) = self.points.get(self.slot[j]) else { continue };
            // As the tree computes it: the same bits.
            let d = sub(p, me);
            let e = v3::dot(d, d);
            if e < range {
                found.push((e, j));
            }
        }
        found.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        found.truncate(MAX_NEIGHBOURS);
        let farthest = if found.len() == MAX_NEIGHBOURS { found[MAX_NEIGHBOURS - 1].0.sqrt() } else { self.distance };
        c.guard - moved - self.d_max > farthest + GUARD_SLACK
    }
}

/// What a vehicle's avoidance step gives.
#[derive(Clone, Debug, Default)]
struct Out {
    /// v_pref, m/s.
    pref: V3,
    /// The velocity without neighbours (v_pref within reach), m/s.
    free: V3,
    /// The avoidance's velocity, m/s.
    v: V3,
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
        let d = norm(sub(p, q));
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
                command: [0.0; 3],
                feed: [0.0; 3],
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
    let mut candidates: Vec<Candidates> =
        vec![Candidates { len: 0, ids: [0; CANDIDATES], origin: [0.0; 3], guard: 0.0, next: None }; n];
    let reach = neighbour_distance * (1.0 + CANDIDATE_REACH);
    let mut renew = true;
    let mut points: Vec<V3> = vec![];
    let mut tree = orca::KdTree::default();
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
                w.offset = sub(f.state.position, f.path.position(t));
                w.counted = !f.figures.failed_at.is_some_and(|at| t >= at);
                if w.counted {
                    let e = norm(w.offset);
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
                [p[0] + noise * r.next_normal(), p[1] + noise * r.next_normal(), p[2] + noise * r.next_normal()]
            } else {
                p
            };
            let v = f.state.velocity;
            w.agent = orca::Agent {
                position: [w.sensed[0], w.sensed[1], w.sensed[2] * kz],
                velocity: [v[0], v[1], v[2] * kz],
                radius: axy / 2.0,
            };
            w.moved = norm(sub(w.agent.position, c.origin));
            w.responsive = !matches!(f.failure, Some((at, FailureMode::Hover)) if t >= at);
        });
        // The fleet's errors and mean position, in vehicle order.
        if measure {
            let mut sum = [0.0; 3];
            let mut ok = 0usize;
            for &i in &active {
                if work[i].counted {
                    sum = add(sum, work[i].offset);
                    ok += 1;
                }
            }
            #[allow(clippy::cast_precision_loss)]
            let mean = if ok == 0 { [0.0; 3] } else { scale(sum, 1.0 / ok as f64) };
            for &i in &active {
                let w = &work[i];
                if w.counted {
                    tracking.add(w.error, i, t);
                    synchrony.add(norm(sub(w.offset, mean)), i, t);
                }
            }
            #[allow(clippy::cast_precision_loss)]
            let centre = if active.is_empty() {
                [0.0; 3]
            } else {
                scale(active.iter().fold([0.0; 3], |s, &i| add(s, fleet[i].state.position)), 1.0 / active.len() as f64)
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
        points.extend(active.iter().map(|&i| work[i].agent.position));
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
                    let pref = v3::clamp_norm(c.preferred, veh.max_speed);
                    let me = w.agent;
                    s.planes.clear();
                    s.planes.extend(near.iter().map(|&j| {
                        let b = &work_ref[j];
                        let pl = orca::plane(&me, &b.agent, tau, ctrl);
                        if b.responsive {
                            pl
                        } else {
                            // It will not avoid: all the avoidance is ours.
                            orca::Plane { point: add(me.velocity, scale(sub(pl.point, me.velocity), 2.0)), ..pl }
                        }
                    }));
                    let sq = [pref[0], pref[1], pref[2] * kz];
                    let last = [f.command[0], f.command[1], f.command[2] * kz];
                    let free = s.solver.solve_reachable(&[], sq, max_speed, last, max_dv);
                    let v = if s.planes.is_empty() {
                        free
                    } else {
                        s.solver.solve_reachable(&s.planes, sq, max_speed, last, max_dv)
                    };
                    o.pref = pref;
                    o.free = [free[0], free[1], free[2] / kz];
                    o.v = [v[0], v[1], v[2] / kz];
                    o
                },
            )
            .collect_into_vec(&mut out);
        let searched = out.iter().filter(|o| o.searched).count();
        #[allow(clippy::cast_precision_loss)]
        let share = searched as f64 / active.len().max(1) as f64;
        renew = share > RENEW_SHARE;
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
            trace.sim.push(norm(f.state.velocity));
            trace.pref.push(norm(out[traced].pref));
            let pk = f.path.index(t);
            trace.traj.push(norm(f.path.v(pk)));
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
                let act = w.responsive && norm(sub(o.v, o.free)) > ACTIVATION;
                if act {
                    v.figures.activations += 1;
                }
                v.feed = scale(sub(o.v, v.command), 1.0 / ctrl);
                v.command = o.v;
                let (cmd, feed) = (v.command, v.feed);
                for _ in 0..sub_steps {
                    let air = norm(v.state.velocity);
                    let wnd = v.wind.step(h, v.state.position[2], air);
                    stepper.step(&mut v.state, cmd, feed, wnd);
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

fn stats_json(s: &Stats, limit: Option<f64>) -> Value {
    json!({
        "mean": s.mean,
        "p99": { "value": s.p99, "limit": limit },
        "max": { "value": s.max, "limit": null, "vehicles": [s.vehicle], "t_s": s.t_s },
    })
}

/// One run's part of the report (`simulation.nominal`, `.disturbed`).
#[must_use]
pub fn run_json(r: &Run, th: &Thresholds) -> Value {
    let d = &r.disturbances;
    let turb = match d.turbulence {
        Turbulence::None => "none",
        Turbulence::Light => "light",
        Turbulence::Moderate => "moderate",
        Turbulence::Severe => "severe",
    };
    let passed = r.default_disturbances
        || r.tracking.p99 <= th.tracking_p99
            && r.synchrony.p99 <= th.synchrony_p99
            && r.closest.as_ref().is_none_or(|c| c.distance >= th.min_separation);
    json!({
        "passed": passed,
        "tracking_error_m": stats_json(&r.tracking, Some(th.tracking_p99)),
        "synchrony_error_m": stats_json(&r.synchrony, Some(th.synchrony_p99)),
        "min_separation_m": r.closest.as_ref().map(|c| json!({
            "value": c.distance, "limit": th.min_separation, "vehicles": c.vehicles, "t_s": c.t_s,
        })),
        "avoidance_activations": r.activations,
        "disturbances": {
            "default": r.default_disturbances,
            "wind_mps": d.wind_speed,
            "wind_from_deg": d.wind_from.to_degrees(),
            "turbulence": turb,
            "position_noise_m": d.position_noise,
            "failures": d.failures.iter().map(|f| json!({
                "vehicle": f.vehicle,
                "t_s": f.at,
                "mode": match f.mode { FailureMode::Hover => "hover", FailureMode::Drop => "drop" },
            })).collect::<Vec<_>>(),
        },
        "control_steps": r.steps,
        "vehicles": r.vehicles.iter().enumerate().map(|(i, v)| json!({
            "vehicle": i,
            "tracking_mean_m": v.tracking_mean,
            "tracking_max_m": { "value": v.tracking_max, "limit": null, "vehicles": [i], "t_s": v.tracking_max_t },
            "avoidance_activations": v.activations,
            "failed_at_s": v.failed_at,
        })).collect::<Vec<_>>(),
    })
}

/// The report's `simulation` section.
#[must_use]
pub fn report(show: &ir::Show, o: &Outcome) -> Value {
    let th = o.thresholds;
    let s = &show.simulation;
    let (axy, az) = avoidance_volume(&show.fleet.vehicle);
    json!({
        "passed": o.diagnostics.is_empty(),
        "nominal": run_json(&o.nominal, &th),
        "disturbed": run_json(&o.disturbed, &th),
        "thresholds": {
            "tracking_p99_m": th.tracking_p99,
            "synchrony_p99_m": th.synchrony_p99,
            "min_separation_m": th.min_separation,
        },
        "settings": {
            "step_s": s.step,
            "control_rate_hz": s.control_rate,
            "horizon_s": s.horizon,
            "seed": s.seed,
            "avoidance_volume_m": { "xy": axy, "z": az },
            "gains": s.gains,
        },
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use crate::ir;

    use super::*;

    /// Points that drift, some in groups, some alone, some not at all, half
    /// of them from a grid (ties of distance), some dropping out on the
    /// way: each step, every vehicle's neighbours are the tree's, bit for
    /// bit, whether the candidates were sure of them, the tree was searched
    /// or the candidates renewed; most steps they are sure; and often
    /// enough a vehicle's neighbours include one that was not among its
    /// candidates, so the guarantee is what keeps it right.
    #[test]
    fn candidates_give_the_trees_neighbours_when_they_are_sure() {
        let n = 400;
        let mut rng = Rng::new(7, 1);
        let mut u = || rng.next_f64();
        #[allow(clippy::cast_precision_loss)]
        let mut p: Vec<V3> = (0..n)
            .map(|i| {
                if i < n / 2 {
                    [2.0 * (i % 10) as f64, 2.0 * (i / 10 % 10) as f64, 2.0 * (i / 100) as f64]
                } else {
                    [40.0 * u(), 40.0 * u(), 12.0 * u()]
                }
            })
            .collect();
        let v: Vec<V3> = (0..n)
            .map(|i| match i % 4 {
                0 => [0.0; 3],
                1 => [0.25, 0.0, 0.05],
                _ if i < n / 2 => [0.0; 3],
                _ => [0.3 * (u() - 0.5), 0.3 * (u() - 0.5), 0.1 * (u() - 0.5)],
            })
            .collect();
        let (distance, reach) = (6.0, 6.0 * (1.0 + CANDIDATE_REACH));
        let mut flying = vec![true; n];
        let mut cands = vec![Candidates { len: 0, ids: [0; CANDIDATES], origin: [0.0; 3], guard: 0.0, next: None }; n];
        let (mut renew, mut renewals, mut sure_count, mut unsure_count, mut stale) = (true, 0, 0, 0, 0);
        let (mut found, mut exact, mut seeds) = (vec![], vec![], vec![]);
        for step in 0..60 {
            // Some drop out between two renewals (their candidates' lists
            // still hold them).
            if step >= 10 && !renew && flying[0] {
                for i in (0..n).step_by(7) {
                    flying[i] = false;
                }
            }
            // The tree over the flying vehicles, as the simulation has it.
            let active: Vec<usize> = (0..n).filter(|&i| flying[i]).collect();
            let mut slot = vec![usize::MAX; n];
            for (a, &i) in active.iter().enumerate() {
                slot[i] = a;
            }
            let points: Vec<V3> = active.iter().map(|&i| p[i]).collect();
            let tree = orca::KdTree::new(&points);
            let moved: Vec<f64> = (0..n).map(|i| norm(sub(p[i], cands[i].origin))).collect();
            let d_max = active.iter().fold(0.0f64, |m, &i| m.max(moved[i]));
            let search = Neighbours {
                tree: &tree,
                points: &points,
                slot: &slot,
                active: &active,
                distance,
                reach,
                renew,
                d_max,
            };
            let mut searched = 0;
            for (a, &i) in active.iter().enumerate() {
                tree.nearest(p[i], a, distance, MAX_NEIGHBOURS, &mut exact);
                for x in &mut exact {
                    x.1 = active[x.1];
                }
                if !renew && exact.iter().any(|&(_, j)| !cands[i].kept().any(|k| k == j)) {
                    stale += 1;
                }
                let unsure = search.find(i, &mut cands[i], moved[i], &mut seeds, &mut found);
                assert_eq!(found, exact, "vehicle {i} at step {step} (renewal: {renew})");
                if renew {
                    continue;
                }
                if unsure {
                    unsure_count += 1;
                    searched += 1;
                } else {
                    sure_count += 1;
                }
            }
            renewals += usize::from(renew);
            #[allow(clippy::cast_precision_loss)]
            let share = f64::from(searched) / active.len() as f64;
            renew = share > RENEW_SHARE;
            for (x, d) in p.iter_mut().zip(&v) {
                *x = add(*x, *d);
            }
        }
        assert!(sure_count > 4 * unsure_count && unsure_count > 0, "{sure_count} sure, {unsure_count} searched");
        assert!(stale > 0, "no vehicle ever had a neighbour outside its candidates");
        assert!(renewals > 1, "renewed only at the start");
    }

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
