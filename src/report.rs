//! Machine-readable outputs of a run: the IR as RON, the report (JSON), and
//! the CI formats (JUnit XML, SARIF 2.1.0). Everything here is
//! deterministic: sorted keys, fixed float formatting, no times.

use std::fmt::Write as _;
use std::path::Path;

use miette::Severity;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::compiled::{Compiled, Passes};
use crate::diag::primary_span;
use crate::ir;
use crate::stage::{Skip, Stage};
use crate::text::sha256_hex;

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

fn diag_list(c: &Compiled) -> Vec<Value> {
    c.diags
        .iter_with_suggestions()
        .map(|(d, fixes)| {
            serde_json::from_str(&crate::diag::render_json_with(d.as_ref(), fixes, &c.sources)).unwrap_or(Value::Null)
        })
        .collect()
}

/// `report.json`, typed: what every reader of the report (report.html,
/// the tests, tools outside showc) relies on. Fields are in the order of
/// their keys, so the file's bytes are those of a sorted map. The pass
/// sections that are still built as JSON trees are [`Value`]s (`null`
/// when their stage did not run).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Report {
    /// The assignment section (`null`: the assign stage did not run).
    pub assignment: Value,
    /// The compiler that wrote it.
    pub compiler: Compiler,
    /// Every diagnostic, as `--format json` prints it.
    pub diagnostics: Vec<Value>,
    /// SHA-256 of the main file.
    pub input_sha256: Option<String>,
    /// The layout's version ([`REPORT_SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The show's summary (none when it was not understood).
    pub show: Option<Summary>,
    /// The flight time of show time 0.
    pub show_start_s: Option<f64>,
    /// The simulation section.
    pub simulation: Value,
    /// Which stages ran, and why the others did not.
    pub stages: Stages,
    /// The trajectories section.
    pub trajectories: Value,
    /// Whether the input was understood (a show lowered, or a library
    /// without errors).
    pub understood: bool,
    /// The verification section.
    pub verification: Value,
}

/// The compiler's name and version.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Compiler {
    /// Always `showc`.
    pub name: String,
    /// Its version.
    pub version: String,
}

/// The show at a glance.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Cue {
    /// Its name.
    pub name: String,
    /// Its show time.
    pub show_time_s: f64,
}

/// `stages`: what ran, and what did not with why.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Serialize, Deserialize)]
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

/// `report.json` for what has run: the show's summary, the stages run and
/// the diagnostics. Later stages add their sections (`verification`,
/// `simulation`); keys are never renamed.
#[must_use]
pub fn report_json(c: &Compiled, passes: &Passes) -> String {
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
        let fig = |h: &crate::assign::Handover| {
            h.clearance.map(|(cl, t)| {
                json!({
                    "value": cl.distance,
                    "limit": c.ir.as_ref().map(|ir| ir.fleet.vehicle.min_separation),
                    "vehicles": cl.vehicles,
                    "t_s": t,
                })
            })
        };
        json!({
            "flight_duration_s": p.duration(),
            "takeoff_s": p.show_start(),
            "landing_s": p.duration() - p.time(p.phases.iter().find(|s| s.phase == crate::assign::Phase::Show).map_or(0, |s| s.to)),
            "handovers": p.handovers.iter().map(|h| json!({
                "name": h.name,
                "from_s": p.time(h.from),
                "to_s": p.time(h.to),
                "method": h.method,
                "squared_distance_m2": h.squared_distance,
                "spares": h.spares,
                "clearance_m": fig(h),
            })).collect::<Vec<_>>(),
        })
    });
    let trajectories = passes.splines.as_ref().map(|sp| {
        let vs = &sp.vehicles;
        let worst = |f: &dyn Fn(&crate::spline::VehicleSpline) -> f64| {
            vs.iter()
                .enumerate()
                .map(|(i, v)| (f(v), i))
                .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a })
        };
        let (vmax, amax) = c.ir.as_ref().map(|ir| (ir.fleet.vehicle.max_speed, ir.fleet.vehicle.max_accel)).unzip();
        let (speed, sv) = worst(&|v| v.max_speed);
        let (accel, av) = worst(&|v| v.max_accel);
        let (fid, fv) = worst(&|v| v.fidelity_max);
        #[allow(clippy::cast_precision_loss)]
        let mean_fid = vs.iter().map(|v| v.fidelity_mean).sum::<f64>() / vs.len().max(1) as f64;
        let count = |s: crate::spline::Status| vs.iter().filter(|v| v.status == s).count();
        json!({
            "vehicles_solved": count(crate::spline::Status::Solved),
            "vehicles_accepted": count(crate::spline::Status::Accepted),
            "vehicles_failed": count(crate::spline::Status::Failed),
            "max_speed_mps": { "value": speed, "limit": vmax, "vehicles": [sv] },
            "max_accel_mps2": { "value": accel, "limit": amax, "vehicles": [av] },
            "fidelity_max_m": { "value": fid, "limit": null, "vehicles": [fv] },
            "fidelity_mean_m": mean_fid,
        })
    });
    let verification = match (c.ir.as_ref(), passes.verified.as_ref()) {
        (Some(ir), Some(v)) => crate::verify::report(ir, v),
        _ => Value::Null,
    };
    let simulation = match (c.ir.as_ref(), passes.simulated.as_ref()) {
        (Some(ir), Some(o)) => crate::sim::report(ir, o),
        _ => Value::Null,
    };
    let v = Report {
        schema_version: REPORT_SCHEMA_VERSION,
        simulation,
        trajectories: trajectories.unwrap_or(Value::Null),
        verification,
        show_start_s: passes.plan.as_ref().map(crate::assign::Plan::show_start),
        assignment: assignment.unwrap_or(Value::Null),
        compiler: Compiler { name: "showc".into(), version: env!("CARGO_PKG_VERSION").into() },
        input_sha256: input_hash(c),
        understood: c.ir.is_some() || (c.library && !c.diags.has_errors()),
        show: summary,
        stages: Stages::of(&c.stages),
        diagnostics: diag_list(c),
    };
    let mut s = serde_json::to_string_pretty(&v).unwrap_or_default();
    s.push('\n');
    s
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
    ("simulation: tracking error", "showc::sim::tracking", "simulate"),
    ("simulation: synchrony error", "showc::sim::synchrony", "simulate"),
    ("simulation: no two vehicles touch", "showc::sim::separation", "simulate"),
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
