//! The energy pass: each vehicle's battery drawn along its planned
//! trajectory, takeoff to landing, and the check that it lands with its
//! reserve.
//!
//! The power at each instant is the rotor model of [`model`] (momentum
//! theory: induced, profile, climb, kinetic and parasitic power, over the
//! drives' efficiency, plus the avionics). The airspeed is the ground
//! velocity of the trajectory (the spline pass's exact pieces, after the
//! verification's repair) minus the wind: the simulation's disturbed run's
//! wind (its steady wind and Dryden turbulence, from the same seed's
//! stream for each vehicle) where the simulation ran, still air otherwise.
//! The integral is the midpoint rule at a fixed step ([`STEP_S`]), each
//! vehicle on its own (in parallel, the same bytes on any thread count).
//!
//! A vehicle that would land with less than its reserve is
//! `showc::energy::battery` (exit 1), at the keyframe where it spends its
//! battery fastest, with the capacity that would suffice.

/// The rotor power model lives below the passes ([`crate::rotor`]): the
/// assignment's energy balance reads it too.
pub use crate::rotor as model;

use std::time::Instant;

use miette::{Diagnostic, LabeledSpan};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::assign::Plan;
use crate::ir;
use crate::progress::Progress;
use crate::sim::wind::Wind;
use crate::source::Span;
use crate::spline::Splines;
use crate::verify::Figure;

pub use model::{Model, Power};

/// The integration step, s.
pub const STEP_S: f64 = 0.05;

/// Joules per watt-hour.
pub const WH: f64 = 3600.0;

/// How many vehicles' energy over time the pass keeps (the worst, for
/// `report.html`'s plot).
pub const CURVES: usize = 3;

/// Seconds between the kept curves' samples.
const CURVE_EVERY_S: f64 = 1.0;

/// The wind the energy was computed in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindUsed {
    /// Where it blows from, rad, counter-clockwise from +X.
    pub from_rad: f64,
    /// Where it comes from: `disturbed` (the simulation's disturbed run's
    /// conditions) or `still_air` (the simulation did not run).
    pub source: String,
    /// The steady wind's speed, m/s.
    pub speed_mps: f64,
    /// The Dryden turbulence's level (`none`, `light`, `moderate`,
    /// `severe`).
    pub turbulence: String,
}

/// One vehicle's flight on its battery.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleEnergy {
    /// When it leaves the ground, s (flight time).
    pub takeoff_s: f64,
    /// When it is down, s.
    pub landing_s: f64,
    /// Energy drawn from takeoff to landing, Wh.
    pub used_wh: f64,
    /// The largest electrical power, W.
    pub peak_power_w: f64,
    /// When, s.
    pub peak_t_s: f64,
    /// When the energy left reaches the reserve, s, if it does in flight.
    pub reserve_reached_s: Option<f64>,
    /// The keyframe whose part of the show (its hold, or the move into
    /// it) it draws the most power in, on average; `None` without
    /// keyframes or flight.
    pub fastest_keyframe: Option<usize>,
    /// That part's mean power, W.
    pub fastest_power_w: f64,
}

/// A vehicle's energy drawn over time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Curve {
    /// Flight times, s.
    pub t_s: Vec<f64>,
    /// The vehicle.
    pub vehicle: usize,
    /// Energy drawn by then, Wh.
    pub wh: Vec<f64>,
}

/// What the energy pass gives.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Energy {
    /// Per vehicle, in order.
    pub vehicles: Vec<VehicleEnergy>,
    /// The usable energy of a vehicle (capacity × usable share), Wh.
    pub usable_wh: f64,
    /// The reserve to land with (usable × reserve share), Wh.
    pub reserve_wh: f64,
    /// The wind.
    pub wind: WindUsed,
    /// The integration step, s.
    pub step_s: f64,
    /// The energy over time of the [`CURVES`] vehicles that draw the most.
    pub curves: Vec<Curve>,
    /// Vehicles landing below their reserve.
    pub diagnostics: Vec<EnergyError>,
    /// Wall-clock time, s.
    pub seconds: f64,
}

impl Energy {
    /// Whether every vehicle lands with its reserve.
    #[must_use]
    pub fn passed(&self) -> bool {
        self.vehicles.iter().all(|v| v.used_wh <= self.usable_wh - self.reserve_wh)
    }
}

/// What the pass reads: the IR, the plan (for the keyframes' flight
/// times and when each vehicle is airborne), the verified trajectories and
/// the wind (`None`: still air).
pub struct Input<'a> {
    /// The show.
    pub ir: &'a ir::Show,
    /// The plan.
    pub plan: &'a Plan,
    /// The trajectories (repaired, where the verification repaired them).
    pub splines: &'a Splines,
    /// The disturbed run's conditions, where the simulation ran.
    pub wind: Option<ir::Disturbances>,
}

/// A vehicle landing below its reserve.
#[derive(Clone, Debug, thiserror::Error, Serialize, Deserialize)]
#[error("{what}")]
pub struct EnergyError {
    /// The message.
    pub what: String,
    /// The keyframe where the battery is spent fastest (or the fleet).
    pub span: Span,
    /// The label there.
    pub label: String,
    /// What to change.
    pub help: String,
    /// The edits that fix it.
    pub suggestions: Vec<crate::diag::Suggestion>,
}

impl crate::diag::Suggest for EnergyError {
    fn suggestions(&self) -> Vec<crate::diag::Suggestion> {
        self.suggestions.clone()
    }
}

impl crate::diag::Finding for EnergyError {}

impl Diagnostic for EnergyError {
    fn code<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        Some(Box::new("showc::energy::battery"))
    }

    fn help<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        Some(Box::new(&self.help))
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        Some(Box::new(std::iter::once(LabeledSpan::new_with_span(Some(self.label.clone()), self.span))))
    }
}

/// The energy pass ([`run`]), in the stages' shape.
pub struct EnergyPass;

impl crate::stage::Pass for EnergyPass {
    const STAGE: crate::stage::Stage = crate::stage::Stage::Energy;
    type Input<'a> = Input<'a>;
    type Output = Energy;

    fn run(input: &Input<'_>, progress: &Progress) -> crate::stage::StageOutput<Energy> {
        let e = run(input, progress);
        let d = crate::diag::Diagnostics::findings(e.diagnostics.clone());
        let seconds = e.seconds;
        crate::stage::StageOutput::new(Self::STAGE, Some(e), d, seconds).unless_cancelled(Self::STAGE, progress)
    }
}

/// When the vehicle of `track` is airborne: from the frame before it first
/// leaves its launch position to the frame after it last moves, s.
fn airborne(plan: &Plan, track: &crate::assign::Track) -> (f64, f64) {
    let p = &track.positions;
    let (Some(first), Some(last)) = (p.first(), p.last()) else { return (0.0, 0.0) };
    let off = p.iter().position(|x| x != first);
    let on = p.iter().rposition(|x| x != last);
    match (off, on) {
        (Some(a), Some(b)) => (plan.time(a.saturating_sub(1)), plan.time((b + 1).min(p.len() - 1))),
        _ => (0.0, 0.0),
    }
}

/// The flight times where each keyframe's part of the show ends (its
/// hold's end): a time belongs to the first keyframe whose part has not
/// ended, the last keyframe taking the rest, as
/// [`crate::verify::keyframes_around`] names the keyframe of a time.
fn part_ends(show: &ir::Show, plan: &Plan) -> Vec<f64> {
    let start = plan.show_start();
    show.timeline.keyframes.iter().map(|k| start + k.time + k.hold).collect()
}

/// One vehicle's integral.
struct Flown {
    energy: VehicleEnergy,
    /// Energy (J) and time (s) in each keyframe's part.
    parts: Vec<(f64, f64)>,
    curve: Curve,
}

#[allow(clippy::too_many_arguments)]
fn fly(
    model: &Model,
    spline: &crate::spline::Spline,
    (t_off, t_land): (f64, f64),
    wind: Option<&ir::Disturbances>,
    seed: u64,
    vehicle: usize,
    ends: &[f64],
    budget_j: f64,
) -> Flown {
    let mut w = wind.map(|d| Wind::new(d.wind_speed, d.wind_from, d.turbulence, seed, vehicle));
    let span = (t_land - t_off).max(0.0);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let steps = (span / STEP_S - 1e-9).ceil().max(0.0) as usize;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let every = (CURVE_EVERY_S / STEP_S).round().max(1.0) as usize;
    let mut used = 0.0;
    let (mut peak, mut peak_t) = (0.0, t_off);
    let mut reached = None;
    let mut parts = vec![(0.0, 0.0); ends.len()];
    let mut part = 0;
    let mut curve = Curve { t_s: vec![t_off], vehicle, wh: vec![0.0] };
    let mut gust = [0.0; 3];
    for j in 0..steps {
        #[allow(clippy::cast_precision_loss)]
        let t0 = t_off + j as f64 * STEP_S;
        let t1 = (t0 + STEP_S).min(t_land);
        let (tm, dt) = (0.5 * (t0 + t1), t1 - t0);
        let [p, v, a] = spline.state(tm);
        if let Some(w) = w.as_mut() {
            let rel = [v[0] - gust[0], v[1] - gust[1], v[2] - gust[2]];
            let airspeed = (rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]).sqrt();
            gust = w.step(dt, p[2], airspeed);
        }
        let air = [v[0] - gust[0], v[1] - gust[1], v[2] - gust[2]];
        let pw = model.power(air, a).electrical;
        let before = used;
        used += pw * dt;
        if pw > peak {
            (peak, peak_t) = (pw, tm);
        }
        if reached.is_none() && used > budget_j {
            reached = Some(t0 + dt * ((budget_j - before) / (used - before).max(1e-300)).clamp(0.0, 1.0));
        }
        while part + 1 < ends.len() && tm > ends[part] {
            part += 1;
        }
        if let Some(x) = parts.get_mut(part) {
            x.0 += pw * dt;
            x.1 += dt;
        }
        if (j + 1) % every == 0 || j + 1 == steps {
            curve.t_s.push(t1);
            curve.wh.push(used / WH);
        }
    }
    let fastest = parts
        .iter()
        .enumerate()
        .filter(|(_, x)| x.1 > 0.0)
        .map(|(k, x)| (k, x.0 / x.1))
        .fold(None, |best: Option<(usize, f64)>, x| if best.is_none_or(|b| x.1 > b.1) { Some(x) } else { best });
    Flown {
        energy: VehicleEnergy {
            takeoff_s: t_off,
            landing_s: t_land,
            used_wh: used / WH,
            peak_power_w: peak,
            peak_t_s: peak_t,
            reserve_reached_s: reached,
            fastest_keyframe: fastest.map(|f| f.0),
            fastest_power_w: fastest.map_or(0.0, |f| f.1),
        },
        parts,
        curve,
    }
}

/// The wind's description.
fn wind_used(d: Option<&ir::Disturbances>) -> WindUsed {
    let name = |t: ir::Turbulence| match t {
        ir::Turbulence::None => "none",
        ir::Turbulence::Light => "light",
        ir::Turbulence::Moderate => "moderate",
        ir::Turbulence::Severe => "severe",
    };
    match d {
        Some(d) => WindUsed {
            from_rad: d.wind_from,
            source: "disturbed".into(),
            speed_mps: d.wind_speed,
            turbulence: name(d.turbulence).into(),
        },
        None => WindUsed { from_rad: 0.0, source: "still_air".into(), speed_mps: 0.0, turbulence: "none".into() },
    }
}

/// Integrates every vehicle's power along its trajectory and checks the
/// reserve at landing.
#[must_use]
pub fn run(input: &Input<'_>, progress: &Progress) -> Energy {
    let clock = Instant::now();
    let (show, plan, splines) = (input.ir, input.plan, input.splines);
    let vehicle = &show.fleet.vehicle;
    let model = Model::of(vehicle);
    let b = vehicle.battery();
    let usable_j = b.capacity * b.usable;
    let reserve_j = usable_j * b.reserve;
    let budget_j = usable_j - reserve_j;
    let ends = part_ends(show, plan);
    let wind = input.wind.as_ref();
    progress.phase("energy (vehicles)");
    let flown: Vec<Flown> = splines
        .vehicles
        .par_iter()
        .enumerate()
        .map(|(i, vs)| {
            let times = plan.tracks.get(i).map_or((0.0, 0.0), |t| airborne(plan, t));
            fly(&model, &vs.spline, times, wind, show.simulation.seed, i, &ends, budget_j)
        })
        .collect();
    // The curves of the vehicles that draw the most (ties by index).
    let mut order: Vec<usize> = (0..flown.len()).collect();
    order.sort_by(|&a, &b| flown[b].energy.used_wh.total_cmp(&flown[a].energy.used_wh).then(a.cmp(&b)));
    let curves = order.iter().take(CURVES).map(|&i| flown[i].curve.clone()).collect();
    let vehicles: Vec<VehicleEnergy> = flown.iter().map(|f| f.energy.clone()).collect();
    let mut e = Energy {
        vehicles,
        usable_wh: usable_j / WH,
        reserve_wh: reserve_j / WH,
        wind: wind_used(wind),
        step_s: STEP_S,
        curves,
        diagnostics: vec![],
        seconds: 0.0,
    };
    if let Some(&worst) = order.first() {
        if !e.passed() {
            e.diagnostics.push(diagnose(show, &e, worst, &flown[worst].parts));
        }
    }
    e.seconds = clock.elapsed().as_secs_f64();
    e
}

/// A number for a message, to 0.1.
fn num(x: f64) -> String {
    crate::text::fmt_num((x * 10.0).round() / 10.0)
}

/// The diagnostic of the vehicle `worst` (drawing the most) and of how
/// many others land below their reserve.
fn diagnose(show: &ir::Show, e: &Energy, worst: usize, parts: &[(f64, f64)]) -> EnergyError {
    let v = &e.vehicles[worst];
    let budget = e.usable_wh - e.reserve_wh;
    let short = e.vehicles.iter().filter(|x| x.used_wh > budget).count();
    let others = match short - 1 {
        0 => String::new(),
        1 => " (and 1 other vehicle)".into(),
        n => format!(" (and {n} other vehicles)"),
    };
    let left = e.usable_wh - v.used_wh;
    let when = v.reserve_reached_s.map_or(String::new(), |t| {
        format!("; it reaches the reserve at flight time {} s, {} s before it lands", num(t), num(v.landing_s - t))
    });
    let landing = if left >= 0.0 {
        format!("landing with {} Wh", num(left))
    } else {
        format!("its usable energy runs out {} Wh before it lands", num(-left))
    };
    let what = format!(
        "vehicle {worst}{others} lands below its battery reserve: it draws {} Wh, more than the {} Wh its battery gives above the reserve of {} Wh ({landing}){when}",
        num(v.used_wh),
        num(budget),
        num(e.reserve_wh),
    );
    let (span, label) = match v.fastest_keyframe.and_then(|k| show.timeline.keyframes.get(k)) {
        Some(kf) => {
            let (energy, time) = parts.get(kf.index).copied().unwrap_or((0.0, 0.0));
            (
                kf.span,
                format!(
                    "its battery is spent fastest here: {} W on average, {} Wh in {} s",
                    num(v.fastest_power_w),
                    num(energy / WH),
                    num(time)
                ),
            )
        }
        None => (show.spans.fleet, format!("vehicle {worst}'s battery runs short")),
    };
    let (suggestions, edit) = capacity_edit(show, v.used_wh);
    let fix = edit.map_or_else(
        || "a vehicle type with a larger battery".to_string(),
        |t| format!("a larger battery ({t} lands every vehicle with its reserve)"),
    );
    let help = format!(
        "shorten the show (fewer or shorter holds), slow the moves here (more time between these keyframes, a lower max_speed), or fly {fix}"
    );
    EnergyError { what, span, label, help, suggestions }
}

/// The capacity (whole Wh, rounded up) with which a vehicle drawing
/// `used_wh` lands with its reserve, as edits: where the show defines the
/// vehicle, its `battery_capacity` (replaced, or added after its last
/// property); otherwise a vehicle extending the fleet's, inserted before
/// the show, and the fleet flying it. `None` beyond the property's range.
fn capacity_edit(show: &ir::Show, used_wh: f64) -> (Vec<crate::diag::Suggestion>, Option<String>) {
    use crate::diag::{Anchor, Suggestion};
    let v = &show.fleet.vehicle;
    let b = v.battery();
    let needed = used_wh / (b.usable * (1.0 - b.reserve));
    let wh = (needed + 1e-6).ceil();
    if !wh.is_finite() || !crate::limits::BATTERY_CAPACITY.contains(wh * WH) {
        return (vec![], None);
    }
    let prop = format!("battery_capacity {} Wh", crate::text::fmt_num(wh));
    let edit = &show.spans.vehicle_edit;
    if edit.local {
        let s = match edit.props.iter().find(|(k, _)| k == "battery_capacity") {
            Some((_, span)) => Suggestion::replace(*span, prop.clone()),
            None => match edit.props.last() {
                Some((_, last)) => {
                    Suggestion::insert(Span::new(last.end, last.end), Anchor::Replace, format!(", {prop}"))
                }
                None => Suggestion::insert(
                    Span::new(edit.body.start + 1, edit.body.start + 1),
                    Anchor::Replace,
                    format!(" {prop} "),
                ),
            },
        };
        (vec![s], Some(format!("`{prop}` in `vehicle {}`", v.name)))
    } else {
        let name = format!("{}_{}wh", v.name, crate::text::fmt_num(wh));
        let item = format!("vehicle {name} : {} {{ {prop} }}\n\n", edit.path);
        let at = show.spans.show.start;
        (
            vec![
                Suggestion::insert(Span::new(at, at), Anchor::Replace, item),
                Suggestion::replace(edit.fleet_path, name.clone()),
            ],
            Some(format!("`{prop}` in a vehicle `{name}` that extends `{}`, flown by the fleet", edit.path)),
        )
    }
}

/// `report.json`'s `energy`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergyReport {
    /// The energy drawn over time (at 1 s) of the vehicles that draw the
    /// most, the most first.
    pub curves: Vec<Curve>,
    /// The largest electrical power of any vehicle, W (no limit).
    pub max_power_w: Figure,
    /// The most energy a vehicle draws, Wh, with the energy its battery
    /// gives above the reserve as the limit, at its landing.
    pub max_used_wh: Figure,
    /// The least energy a vehicle lands with, Wh, with the reserve as the
    /// limit, at its landing.
    pub min_left_wh: Figure,
    /// Whether every vehicle lands with its reserve.
    pub passed: bool,
    /// The reserve, Wh.
    pub reserve_wh: f64,
    /// The integration step, s.
    pub step_s: f64,
    /// The fleet's energy, Wh.
    pub total_wh: f64,
    /// A vehicle's usable energy, Wh.
    pub usable_wh: f64,
    /// Per vehicle, in order.
    pub vehicles: Vec<VehicleReport>,
    /// The wind the airspeed was taken in.
    pub wind: WindUsed,
}

/// One vehicle in `energy.vehicles`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleReport {
    /// When it is down, s.
    pub landing_s: f64,
    /// Energy left at landing, Wh (usable minus used).
    pub left_wh: f64,
    /// Its largest electrical power, W.
    pub peak_power_w: f64,
    /// When the energy left reaches the reserve, s (`null`: it lands
    /// first).
    pub reserve_reached_s: Option<f64>,
    /// When it leaves the ground, s.
    pub takeoff_s: f64,
    /// Energy drawn, Wh.
    pub used_wh: f64,
}

/// The report section of `e`.
#[must_use]
pub fn report(e: &Energy) -> EnergyReport {
    let vs = &e.vehicles;
    let pick = |f: &dyn Fn(&VehicleEnergy) -> f64, largest: bool| {
        vs.iter().enumerate().fold(None, |best: Option<(usize, f64)>, (i, v)| {
            let x = f(v);
            let better = best.is_none_or(|b| if largest { x > b.1 } else { x < b.1 });
            if better { Some((i, x)) } else { best }
        })
    };
    let fig = |best: Option<(usize, f64)>, limit: Option<f64>, t: &dyn Fn(&VehicleEnergy) -> f64| match best {
        Some((i, value)) => Figure { limit, t_s: t(&vs[i]), value, vehicles: vec![i] },
        None => Figure { limit, t_s: 0.0, value: 0.0, vehicles: vec![] },
    };
    let budget = e.usable_wh - e.reserve_wh;
    EnergyReport {
        curves: e.curves.clone(),
        max_power_w: fig(pick(&|v| v.peak_power_w, true), None, &|v| v.peak_t_s),
        max_used_wh: fig(pick(&|v| v.used_wh, true), Some(budget), &|v| v.landing_s),
        min_left_wh: fig(pick(&|v| e.usable_wh - v.used_wh, false), Some(e.reserve_wh), &|v| v.landing_s),
        passed: e.passed(),
        reserve_wh: e.reserve_wh,
        step_s: e.step_s,
        total_wh: vs.iter().map(|v| v.used_wh).sum(),
        usable_wh: e.usable_wh,
        vehicles: vs
            .iter()
            .map(|v| VehicleReport {
                landing_s: v.landing_s,
                left_wh: e.usable_wh - v.used_wh,
                peak_power_w: v.peak_power_w,
                reserve_reached_s: v.reserve_reached_s,
                takeoff_s: v.takeoff_s,
                used_wh: v.used_wh,
            })
            .collect(),
        wind: e.wind.clone(),
    }
}
