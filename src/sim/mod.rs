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
mod flight;
pub mod follow;
pub mod neighbours;
pub mod orca;
pub mod quad;
pub mod wind;

use std::time::Instant;

use miette::{Diagnostic, LabeledSpan};
use serde::{Deserialize, Serialize};

use crate::assign::Plan;
use crate::ir::{self, Disturbances, FailureMode, Turbulence};
use crate::progress::Progress;
use crate::source::Span;
use crate::spline::Splines;
use crate::verify::Figure;

use crate::math::Vec3;
pub use flight::fly_paths;
pub use neighbours::MAX_NEIGHBOURS;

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
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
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

/// One vehicle's figures in a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Closest {
    /// Centre distance, m.
    pub distance: f64,
    /// The pair.
    pub vehicles: [usize; 2],
    /// Flight time, s.
    pub t_s: f64,
}

/// One vehicle's speeds over a run (figure 6).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Flight time, s.
    pub t_s: f64,
    /// Show time, s.
    pub show_t_s: f64,
    /// Every vehicle's simulated position, m.
    pub positions: Vec<Vec3>,
}

/// The result of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Debug, Serialize, Deserialize)]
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
    let th = thresholds(show);
    // Cancelled: neither the second flight nor a judgement of runs cut
    // short (the pass gives nothing).
    if progress.is_cancelled() {
        let seconds = clock.elapsed().as_secs_f64();
        return Outcome { disturbed: nominal.clone(), nominal, diagnostics: vec![], thresholds: th, seconds };
    }
    let (d, default) = disturbed_conditions(&show.simulation.disturbances);
    progress.phase("simulate: disturbed (control steps)");
    let disturbed = fly(show, plan, splines, &d, default, progress);
    if progress.is_cancelled() {
        let seconds = clock.elapsed().as_secs_f64();
        return Outcome { nominal, disturbed, diagnostics: vec![], thresholds: th, seconds };
    }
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
#[derive(Clone, Debug, thiserror::Error, Serialize, Deserialize)]
#[error("{what}")]
pub struct SimError {
    /// Its code.
    #[serde(deserialize_with = "crate::text::interned")]
    pub code: crate::text::StaticStr,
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
        crate::stage::StageOutput::from(run(input.ir, input.plan, input.splines, progress))
            .unless_cancelled(Self::STAGE, progress)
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
