//! Machine-readable outputs of a run: the IR as RON, the report (JSON), and
//! the CI formats (JUnit XML, SARIF 2.1.0). Everything here is
//! deterministic: sorted keys, fixed float formatting, no times.

use std::fmt::Write as _;
use std::path::Path;

use miette::Severity;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::assign::Method;
use crate::compiled::{Compiled, Passes};
pub use crate::diag::Level;
use crate::diag::{JsonDiag, primary_span};
use crate::ir;
use crate::sim::SimulationReport;
use crate::stage::{Skip, Stage};
use crate::text::sha256_hex;
use crate::verify::{Figure, VerificationReport};

/// The version of `report.json`'s layout.
pub const REPORT_SCHEMA_VERSION: u32 = 1;

/// The IR as pretty RON.
///
/// # Errors
/// Serialisation failed (it does not for IR values).
pub fn ir_ron(ir: &ir::Show) -> Result<String, String> {
    let cfg = ron::ser::PrettyConfig::new().depth_limit(8).struct_names(true);
    let mut s = ron::ser::to_string_pretty(ir, cfg).map_err(|e| e.to_string())?;
    s.push('\n');
    Ok(s)
}

fn input_hash(c: &Compiled) -> Option<String> {
    c.sources.files().next().map(|(_, f)| sha256_hex(f.text.as_bytes()))
}

fn diag_list(c: &Compiled) -> Vec<JsonDiag> {
    c.diags.iter_with_suggestions().map(|(d, fixes)| crate::diag::json_diag(d.as_ref(), fixes, &c.sources)).collect()
}

/// `v` written with every object's keys sorted, as the whole report is:
/// the diagnostics are `--format json`'s objects ([`JsonDiag`]), whose
/// fields are in that line's order.
fn sorted_keys<T: Serialize, S: serde::Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    // serde_json's map is sorted (its `preserve_order` feature is off).
    serde_json::to_value(v).map_err(serde::ser::Error::custom)?.serialize(s)
}

/// `report.json`, typed: what every reader of the report (report.html,
/// the tests, tools outside showc) relies on. Fields are in the order of
/// their keys, so the file's bytes are those of a sorted map; every
/// section is a type of its own, `null` (`None`) when its stage did not
/// run. A reader that meets a key it does not know fails
/// (`deny_unknown_fields`), so a key renamed on one side only is found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Report {
    /// The assignment section (none: the assign stage did not run).
    pub assignment: Option<Assignment>,
    /// The audience areas' seat figures (left out when the show has no
    /// area viewpoint or the goals stage did not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audience: Option<Audience>,
    /// The compiler that wrote it.
    pub compiler: Compiler,
    /// Every diagnostic, with the fields `--format json` prints (its
    /// type), keys sorted.
    #[serde(serialize_with = "sorted_keys")]
    pub diagnostics: Vec<JsonDiag>,
    /// The energy section; left out where the energy stage did not run
    /// (reports written before the stage existed read back byte for byte).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<crate::energy::EnergyReport>,
    /// SHA-256 of the main file.
    pub input_sha256: Option<String>,
    /// The layout's version ([`REPORT_SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The show's summary (none when it was not understood).
    pub show: Option<Summary>,
    /// The flight time of show time 0.
    pub show_start_s: Option<f64>,
    /// The simulation section (none: the simulate stage did not run).
    pub simulation: Option<SimulationReport>,
    /// Which stages ran, and why the others did not.
    pub stages: Stages,
    /// The trajectories section (none: the spline stage did not run).
    pub trajectories: Option<Trajectories>,
    /// Whether the input was understood (a show lowered, or a library
    /// without errors).
    pub understood: bool,
    /// The verification section (none: the verify stage did not run).
    pub verification: Option<VerificationReport>,
}

/// `audience`: per audience area (a viewpoint written `area …`), the 2-D
/// cost of its seats at each keyframe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Audience {
    /// The areas, in the show's viewpoint order.
    pub areas: Vec<AreaReport>,
}

/// One audience area's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaReport {
    /// Its keyframes, in order: the figures of each keyframe's first goal
    /// frame.
    pub keyframes: Vec<AreaKeyframe>,
    /// Whether the goals were optimised for it (a finite weight: with
    /// others, by its share).
    pub optimised: bool,
    /// Its seats.
    pub seats: usize,
    /// The viewpoint's name.
    pub viewpoint: String,
}

/// An area's figures at one keyframe: each seat's eq. (16) in its own view
/// (m²), of the goals flown, beside their 3-D cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaKeyframe {
    /// The best seat's 2-D cost, m².
    pub cost_2d_best: f64,
    /// The mean over the seats, m².
    pub cost_2d_mean: f64,
    /// The median seat's, m².
    pub cost_2d_median: f64,
    /// The worst seat's, m².
    pub cost_2d_worst: f64,
    /// The goals' 3-D cost, m².
    pub cost_3d: f64,
    /// The keyframe's name, if it has one.
    pub name: Option<String>,
    /// Its show time, s.
    pub show_time_s: f64,
}

/// The `audience` section: none without an area viewpoint or goals.
fn audience(c: &Compiled, passes: &Passes) -> Option<Audience> {
    let (ir, goals) = (c.ir.as_ref()?, passes.goals.as_ref()?);
    let areas: Vec<AreaReport> = ir
        .viewpoints
        .iter()
        .filter_map(|v| {
            let area = v.area.as_ref()?;
            let keyframes = ir
                .timeline
                .keyframes
                .iter()
                .filter_map(|k| {
                    let fg = goals.frames.iter().find(|g| {
                        ir.timeline.frames.get(g.frame).is_some_and(|f| f.keyframe == k.index && f.toward.is_none())
                            && g.coverage.views.iter().any(|w| w.viewpoint == v.name && w.seats.is_some())
                    })?;
                    let seats = fg.coverage.views.iter().find(|w| w.viewpoint == v.name)?.seats?;
                    Some(AreaKeyframe {
                        cost_2d_best: seats.best,
                        cost_2d_mean: seats.mean,
                        cost_2d_median: seats.median,
                        cost_2d_worst: seats.worst,
                        cost_3d: fg.coverage.cost_3d?,
                        name: k.name.clone(),
                        show_time_s: k.time,
                    })
                })
                .collect();
            Some(AreaReport {
                keyframes,
                optimised: v.optimised(),
                seats: area.seats().len(),
                viewpoint: v.name.clone(),
            })
        })
        .collect();
    (!areas.is_empty()).then_some(Audience { areas })
}

/// `assignment`: the flight's timing and its hand-overs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Assignment {
    /// From the first takeoff to the last touchdown, s.
    pub flight_duration_s: f64,
    /// The hand-overs, in flight order.
    pub handovers: Vec<Handover>,
    /// From the end of the show to the last touchdown, s.
    pub landing_s: f64,
    /// The flight time of show time 0, s.
    pub takeoff_s: f64,
}

/// A hand-over of the assignment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Handover {
    /// The closest two vehicles come in it flying straight, with the
    /// separation as its limit (none if no pair comes within twice the
    /// separation).
    pub clearance_m: Option<Figure>,
    /// Its first flight time, s.
    pub from_s: f64,
    /// How the matching was found.
    pub method: Method,
    /// `takeoff`, `landing` or the keyframe's name.
    pub name: String,
    /// Vehicles spare at its end.
    pub spares: usize,
    /// Σ over vehicles of the squared distance moved, m².
    pub squared_distance_m2: f64,
    /// Its last flight time, s.
    pub to_s: f64,
}

/// `trajectories`: the spline pass's results over the fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trajectories {
    /// The largest distance from a goal at a drawing knot, m (no limit).
    pub fidelity_max_m: Worst,
    /// Its mean over the vehicles, m.
    pub fidelity_mean_m: f64,
    /// The largest acceleration at the dense checks, m/s².
    pub max_accel_mps2: Worst,
    /// The largest speed at the dense checks, m/s.
    pub max_speed_mps: Worst,
    /// Vehicles whose trajectory was accepted without a full solve.
    pub vehicles_accepted: usize,
    /// Vehicles without a trajectory.
    pub vehicles_failed: usize,
    /// Vehicles solved.
    pub vehicles_solved: usize,
}

/// The worst value over the fleet, its limit and the vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Worst {
    /// The limit, if any.
    pub limit: Option<f64>,
    /// The value.
    pub value: f64,
    /// The vehicle (one).
    pub vehicles: Vec<usize>,
}

/// The compiler's name and version.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Compiler {
    /// Always `showc`.
    pub name: String,
    /// Its version.
    pub version: String,
}

/// The show at a glance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    /// Named keyframes.
    pub cues: Vec<Cue>,
    /// Seconds between goal frames.
    pub frame_period_s: f64,
    /// Goal frames.
    pub frames: usize,
    /// Keyframes.
    pub keyframes: usize,
    /// From the first keyframe to the end of the last.
    pub show_duration_s: f64,
    /// The show's title.
    pub title: String,
    /// The vehicle type's name.
    pub vehicle_type: String,
    /// The fleet's size.
    pub vehicles: usize,
}

/// A named keyframe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cue {
    /// Its name.
    pub name: String,
    /// Its show time.
    pub show_time_s: f64,
}

/// `stages`: what ran, and what did not with why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stages {
    /// Whether every stage ran: `false` for a build that stopped early on
    /// request and for any run that stopped on an error.
    pub complete: bool,
    /// The stages that ran, in order.
    pub run: Vec<Stage>,
    /// The stages that did not run, in order.
    pub skipped: Vec<Skipped>,
}

/// A stage that did not run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Skipped {
    /// Why, for people (`not requested`, `spline found the show not
    /// flyable`, …).
    pub reason: String,
    /// The stage.
    pub stage: Stage,
    /// Why, for tools: `kind` (`not_requested`, `input_errors`, `library`,
    /// `failed`, `no_result`) and the stage responsible where there is one.
    pub why: Skip,
}

impl Stages {
    /// The record of a run, as the report gives it.
    #[must_use]
    pub fn of(r: &crate::stage::Record) -> Stages {
        Stages {
            complete: r.complete(),
            run: r.run(),
            skipped: r
                .skipped_list()
                .into_iter()
                .map(|(stage, why)| Skipped { reason: why.reason(), stage, why })
                .collect(),
        }
    }
}

/// The report of what has run: the show's summary, the stages run, the
/// diagnostics and each pass's section (`None` for a stage that did not
/// run); keys are never renamed.
#[must_use]
pub fn report(c: &Compiled, passes: &Passes) -> Report {
    let summary = c.ir.as_ref().map(|ir| Summary {
        title: ir.title.clone(),
        vehicles: ir.fleet.count,
        vehicle_type: ir.fleet.vehicle.name.clone(),
        keyframes: ir.timeline.keyframes.len(),
        frames: ir.timeline.frames.len(),
        frame_period_s: ir.timeline.frame_period,
        show_duration_s: ir.timeline.end() - ir.timeline.keyframes.first().map_or(0.0, |k| k.time),
        cues: ir
            .timeline
            .keyframes
            .iter()
            .filter_map(|k| k.name.as_ref().map(|n| Cue { name: n.clone(), show_time_s: k.time }))
            .collect(),
    });
    // The flight-time axis (contract): show time 0 is `show_start_s`.
    let assignment = passes.plan.as_ref().map(|p| {
        let limit = c.ir.as_ref().map(|ir| ir.fleet.vehicle.min_separation);
        let show_end = p.phases.iter().find(|s| s.phase == crate::assign::Phase::Show).map_or(0, |s| s.to);
        Assignment {
            flight_duration_s: p.duration(),
            handovers: p
                .handovers
                .iter()
                .map(|h| Handover {
                    clearance_m: h.clearance.map(|(cl, t)| Figure {
                        limit,
                        t_s: t,
                        value: cl.distance,
                        vehicles: cl.vehicles.to_vec(),
                    }),
                    from_s: p.time(h.from),
                    method: h.method,
                    name: h.name.clone(),
                    spares: h.spares,
                    squared_distance_m2: h.squared_distance,
                    to_s: p.time(h.to),
                })
                .collect(),
            landing_s: p.duration() - p.time(show_end),
            takeoff_s: p.show_start(),
        }
    });
    let trajectories = passes.splines.as_ref().map(|sp| {
        let vs = &sp.vehicles;
        let worst = |f: &dyn Fn(&crate::spline::VehicleSpline) -> f64, limit: Option<f64>| {
            let (value, i) = vs
                .iter()
                .enumerate()
                .map(|(i, v)| (f(v), i))
                .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a });
            Worst { limit, value, vehicles: vec![i] }
        };
        let (vmax, amax) = c.ir.as_ref().map(|ir| (ir.fleet.vehicle.max_speed, ir.fleet.vehicle.max_accel)).unzip();
        #[allow(clippy::cast_precision_loss)]
        let mean_fid = vs.iter().map(|v| v.fidelity_mean).sum::<f64>() / vs.len().max(1) as f64;
        let count = |s: crate::spline::Status| vs.iter().filter(|v| v.status == s).count();
        Trajectories {
            fidelity_max_m: worst(&|v| v.fidelity_max, None),
            fidelity_mean_m: mean_fid,
            max_accel_mps2: worst(&|v| v.max_accel, amax),
            max_speed_mps: worst(&|v| v.max_speed, vmax),
            vehicles_accepted: count(crate::spline::Status::Accepted),
            vehicles_failed: count(crate::spline::Status::Failed),
            vehicles_solved: count(crate::spline::Status::Solved),
        }
    });
    let verification = c.ir.as_ref().zip(passes.verified.as_ref()).map(|(ir, v)| crate::verify::report(ir, v));
    let simulation = c.ir.as_ref().zip(passes.simulated.as_ref()).map(|(ir, o)| crate::sim::report(ir, o));
    Report {
        assignment,
        audience: audience(c, passes),
        compiler: Compiler { name: "showc".into(), version: env!("CARGO_PKG_VERSION").into() },
        diagnostics: diag_list(c),
        energy: passes.energy.as_ref().map(crate::energy::report),
        input_sha256: input_hash(c),
        schema_version: REPORT_SCHEMA_VERSION,
        show: summary,
        show_start_s: passes.plan.as_ref().map(crate::assign::Plan::show_start),
        simulation,
        stages: Stages::of(&c.stages),
        trajectories,
        understood: c.ir.is_some() || (c.library && !c.diags.has_errors()),
        verification,
    }
}

/// `report.json`'s text: `r` as pretty JSON, with a final newline.
#[must_use]
pub fn to_json(r: &Report) -> String {
    let mut s = serde_json::to_string_pretty(r).unwrap_or_default();
    s.push('\n');
    s
}

/// `report.json` for what has run ([`report`] as text).
#[must_use]
pub fn report_json(c: &Compiled, passes: &Passes) -> String {
    to_json(&report(c, passes))
}

/// Text escaped for XML and HTML (element content and quoted attributes).
#[must_use]
pub fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' => {}
            c => o.push(c),
        }
    }
    o
}

/// The checks of a show as JUnit test cases: a name, the code prefix of
/// the errors that fail it, and the stage whose running makes it a test
/// (before then it is skipped). The first, the front end, takes every
/// error no later check claims.
const JUNIT_CHECKS: &[(&str, &str, &str)] = &[
    ("the show is understood (syntax, names, units, types, timeline)", "", "lower"),
    ("the shapes fit their vehicles (goals)", "showc::goals::", "goals"),
    ("the assignment of vehicles to goals", "showc::assign::", "assign"),
    ("the trajectories keep the speed and acceleration limits (spline QP)", "showc::spline::", "spline"),
    ("separation and clearance at every instant", "showc::verify::separation", "verify"),
    ("speed limits at every instant", "showc::verify::speed", "verify"),
    ("acceleration limits at every instant", "showc::verify::acceleration", "verify"),
    ("altitude limits at every instant", "showc::verify::altitude", "verify"),
    ("vertical moves below the navigation altitude", "showc::verify::nav_altitude", "verify"),
    ("inside the geofences at every instant", "showc::verify::geofence", "verify"),
    ("out of the keep-out volumes at every instant", "showc::verify::keep_out", "verify"),
    ("the audience distance at every instant", "showc::verify::audience", "verify"),
    ("simulation: tracking error", "showc::sim::tracking", "simulate"),
    ("simulation: synchrony error", "showc::sim::synchrony", "simulate"),
    ("simulation: no two vehicles touch", "showc::sim::separation", "simulate"),
    ("every battery lands with its reserve", "showc::energy::", "energy"),
];

/// JUnit XML: one test case per check, failed by the errors of its code
/// (with their messages and places), skipped when its stage did not run.
#[must_use]
pub fn junit(c: &Compiled, passes: &Passes, file: &Path) -> String {
    let ran = |stage: &str| match stage {
        "lower" => true,
        "goals" => passes.goals.is_some(),
        "assign" => passes.plan.is_some(),
        "spline" => passes.splines.is_some(),
        "verify" => passes.verified.is_some(),
        "energy" => passes.energy.is_some(),
        _ => passes.simulated.is_some(),
    };
    let mut cases: Vec<(&str, Vec<String>, bool)> =
        JUNIT_CHECKS.iter().map(|(n, _, st)| (*n, vec![], ran(st))).collect();
    for d in c.diags.iter().filter(|d| matches!(d.severity(), None | Some(Severity::Error))) {
        let code = d.code().map(|x| x.to_string()).unwrap_or_default();
        let loc = primary_span(d.as_ref()).and_then(|s| c.sources.locate(s));
        let at = loc.map(|l| format!("{}:{}:{}: ", l.file, l.line, l.column)).unwrap_or_default();
        let k = JUNIT_CHECKS.iter().skip(1).position(|(_, p, _)| code.starts_with(p)).map_or(0, |k| k + 1);
        cases[k].1.push(format!("{at}{d} [{code}]"));
        // A check with an error ran, whatever the passes kept.
        cases[k].2 = true;
    }
    let failures = cases.iter().filter(|(_, e, _)| !e.is_empty()).count();
    let skipped = cases.iter().filter(|(_, _, r)| !r).count();
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let suite = xml_escape(&file.to_string_lossy());
    let _ = writeln!(s, "<testsuites tests=\"{}\" failures=\"{failures}\" skipped=\"{skipped}\">", cases.len());
    let _ = writeln!(
        s,
        "  <testsuite name=\"{suite}\" tests=\"{}\" failures=\"{failures}\" skipped=\"{skipped}\">",
        cases.len()
    );
    for (name, errs, ran) in &cases {
        let _ = write!(s, "    <testcase classname=\"showc.check\" name=\"{}\"", xml_escape(name));
        if !errs.is_empty() {
            let _ = writeln!(
                s,
                ">\n      <failure message=\"{} error(s)\">{}</failure>\n    </testcase>",
                errs.len(),
                xml_escape(&errs.join("\n"))
            );
        } else if !ran {
            s.push_str(
                ">\n      <skipped message=\"an earlier check failed, or the stage was not run\"/>\n    </testcase>\n",
            );
        } else {
            s.push_str("/>\n");
        }
    }
    s.push_str("  </testsuite>\n</testsuites>\n");
    s
}

/// SARIF 2.1.0: every diagnostic as a result with its source location.
#[must_use]
pub fn sarif(c: &Compiled) -> String {
    let mut rules: Vec<String> = c.diags.iter().filter_map(|d| d.code().map(|x| x.to_string())).collect();
    rules.sort();
    rules.dedup();
    let results: Vec<Value> = c
        .diags
        .iter()
        .map(|d| {
            let level = match d.severity() {
                Some(Severity::Warning) => "warning",
                Some(Severity::Advice) => "note",
                _ => "error",
            };
            let mut msg = d.to_string();
            if let Some(h) = d.help() {
                let _ = write!(msg, "\nhelp: {h}");
            }
            let locations: Vec<Value> = primary_span(d.as_ref())
                .and_then(|s| c.sources.locate(s).map(|l| (s, l)))
                .map(|(s, l)| {
                    let end = c.sources.locate(crate::source::Span::new(s.end, s.end));
                    vec![json!({
                        "physicalLocation": {
                            "artifactLocation": { "uri": l.file.replace('\\', "/") },
                            "region": {
                                "startLine": l.line,
                                "startColumn": l.column,
                                "endLine": end.map_or(l.line, |e| e.line),
                                "endColumn": end.map_or(l.column, |e| e.column),
                                "byteOffset": l.start,
                                "byteLength": l.end - l.start,
                            }
                        }
                    })]
                })
                .unwrap_or_default();
            json!({
                "ruleId": d.code().map(|x| x.to_string()),
                "level": level,
                "message": { "text": msg },
                "locations": locations,
            })
        })
        .collect();
    let v = json!({
        "$schema": "https://json.schemastore.org/sarif-2.1.0.json",
        "version": "2.1.0",
        "runs": [{
            "tool": { "driver": {
                "name": "showc",
                "version": env!("CARGO_PKG_VERSION"),
                "rules": rules.iter().map(|r| json!({"id": r})).collect::<Vec<_>>(),
            }},
            "results": results,
        }],
    });
    let mut s = serde_json::to_string_pretty(&v).unwrap_or_default();
    s.push('\n');
    s
}

/// The IR as JSON with every source position removed: two texts that say
/// the same thing (before and after `showc fmt`) give equal values.
#[must_use]
pub fn ir_without_spans(ir: &ir::Show) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.retain(|k, _| !matches!(k.as_str(), "span" | "line" | "spans" | "using_span"));
                m.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v = serde_json::to_value(ir).unwrap_or(Value::Null);
    strip(&mut v);
    v
}
