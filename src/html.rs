//! `report.html`: the report as one self-contained page for the show's
//! designer. The verdict first, then the show's summary, the checks
//! (verification and simulation) with their margins, plots of the flight
//! (speed, acceleration and nearest-neighbour envelopes, tracking errors,
//! the paper's figures 5 and 6) and the audience's view of every keyframe.
//!
//! Everything but the plots is read from the typed report
//! ([`crate::report::Report`], what `report.json` is written from), so
//! the page says what the JSON says; the plots sample the passes' results. No network: inline CSS and SVG
//! only, no script, no font. Deterministic: same input, same bytes (fixed
//! float formatting, results gathered in order, no times).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::assign::Method;
use crate::report::{Level, Report};
use crate::sim::{RunReport, SimulationReport, StatsReport, TurbulenceReport};
use crate::skyc::check::VerifyReport;
use crate::verify::{Check, GroundPhase};
use plotters::prelude::*;
use rayon::prelude::*;

use crate::compiled::{Compiled, Passes};
use crate::geom::closest::closest_pair;
use crate::math::{AsVec3, Vec3, try_unit, unit_or};

/// The envelopes are sampled at least at this rate, Hz, on every knot
/// and evenly between them…
const SAMPLE_HZ: f64 = 5.0;
/// …but with at most this many samples over the flight.
const MAX_SAMPLES: usize = 2000;
/// A scatter plot draws at most this many points (every k-th vehicle
/// above it).
const MAX_POINTS: usize = 2000;
/// The nearest-neighbour envelope uses at most this many vehicles (every
/// k-th above it).
const NN_MAX_VEHICLES: usize = 2000;
/// Plot sizes, px.
const PLOT_W: u32 = 960;
const PLOT_H: u32 = 300;
/// An audience-view panel, px.
const VIEW_W: f64 = 312.0;
const VIEW_H: f64 = 234.0;

const CSS: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:0;color:#1d1d1f;background:#f4f5f7;line-height:1.4}
main{max-width:1000px;margin:0 auto;padding:0 16px 32px}
header.verdict{padding:20px 24px;color:#fff}
header.verdict h1{margin:0;font-size:32px}
header.verdict p{margin:6px 0 0;font-size:15px}
.ok{background:#1b7f3b}.fail{background:#b3261e}.warn{background:#8a6100}
nav{background:#fff;border-bottom:1px solid #ddd;padding:8px 24px;font-size:14px}
nav a{margin-right:16px;color:#0b57d0;text-decoration:none}
section{background:#fff;border:1px solid #ddd;border-radius:6px;margin:16px 0;padding:12px 18px}
h2{font-size:20px;margin:4px 0 10px}
h3{font-size:16px;margin:14px 0 6px}
table{border-collapse:collapse;width:100%;font-size:14px;margin:6px 0}
th,td{border-bottom:1px solid #e4e4e4;padding:4px 8px;text-align:left;vertical-align:top}
th{background:#f0f1f3;font-weight:600}
table.sim td:first-child{width:30%}table.sim td:last-child{text-align:right}
td.w{white-space:nowrap}
td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
.pass{color:#1b7f3b;font-weight:600}.bad{color:#b3261e;font-weight:600}.na{color:#777}
tr.failed td{background:#fdecea}
code{font-family:ui-monospace,SFMono-Regular,Menlo,Consolas,monospace;font-size:13px}
.missing{color:#8a6100;background:#fff8e1;border-left:4px solid #e0b000;padding:6px 10px;margin:8px 0}
figure{margin:10px 0}
figure svg{max-width:100%;height:auto;display:block}
figcaption{font-size:13px;color:#555;margin-top:4px}
ul.diags{padding-left:18px}ul.diags li{margin:4px 0}
.views{display:flex;flex-wrap:wrap;gap:8px}
footer{font-size:12px;color:#777;text-align:center;padding:12px}
";

/// `report.html` for what has run (see the module's documentation), from
/// the report `r` of the same compilation and passes: the same
/// compilation and passes give the same bytes.
#[must_use]
pub fn report_html(c: &Compiled, passes: &Passes, r: &Report) -> String {
    let title = r.show.as_ref().map_or("(no show)", |s| s.title.as_str());
    let mut s = String::with_capacity(1 << 16);
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{} — showc report</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n",
        esc(title)
    );
    verdict(&mut s, c, r);
    s.push_str(
        "<nav><a href=\"#diagnostics\">Diagnostics</a><a href=\"#summary\">Summary</a><a href=\"#checks\">Checks</a><a href=\"#simulation\">Simulation</a><a href=\"#plots\">Plots</a><a href=\"#audience\">Audience view</a></nav>\n<main>\n",
    );
    diagnostics(&mut s, r);
    summary(&mut s, c, r);
    checks(&mut s, r);
    simulation(&mut s, r.simulation.as_ref());
    energy(&mut s, r.energy.as_ref());
    plots(&mut s, c, passes, r);
    audience(&mut s, c, passes);
    areas(&mut s, r);
    let _ = writeln!(
        s,
        "</main>\n<footer>showc {} · input SHA-256 <code>{}</code> · report schema {}</footer>\n</body>\n</html>",
        esc(&r.compiler.version),
        esc(r.input_sha256.as_deref().unwrap_or("—")),
        r.schema_version
    );
    s
}

// ---------------------------------------------------------------- text

/// Text escaped for HTML (element content and quoted attributes).
fn esc(s: &str) -> String {
    crate::report::xml_escape(s)
}

/// `x` with `d` decimals ("—" when not finite; no "-0").
fn num(x: f64, d: usize) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    let s = format!("{x:.d$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') { s[1..].to_string() } else { s }
}

/// A number as the report has it: none when it is not finite (the JSON
/// writes those as `null`).
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// An optional number with `d` decimals, "—" when absent.
fn onum(x: Option<f64>, d: usize) -> String {
    x.map_or_else(|| "—".into(), |x| num(x, d))
}

/// Optional text, escaped; "—" when absent.
fn otext(x: Option<&str>) -> String {
    x.map_or_else(|| "—".into(), esc)
}

/// Vehicles as "#3" or "#3 and #7".
fn vehicles(v: &[usize]) -> String {
    let list: Vec<String> = v.iter().map(|x| format!("#{x}")).collect();
    list.join(" and ")
}

/// Seconds with at most two decimals, trailing zeros dropped.
fn secs(x: f64) -> String {
    let s = num(x, 2);
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn missing(s: &mut String, what: &str) {
    let _ = writeln!(s, "<p class=\"missing\">{}</p>", esc(what));
}

// ---------------------------------------------------------------- sections

fn verdict(s: &mut String, c: &Compiled, r: &Report) {
    let errors = c.diags.error_count();
    let warnings = c.diags.len() - errors;
    let warn_note =
        if warnings > 0 { format!(" {} below.", plural(warnings, "warning", "warnings")) } else { String::new() };
    let ver = r.verification.as_ref();
    let sim = r.simulation.as_ref();
    let (class, head, line) = if c.diags.has_input_errors() {
        (
            "fail",
            format!("Not understood: {}", plural(errors, "error", "errors")),
            "The input has errors (exit code 2): the show cannot be compiled, nothing is flown.".to_string(),
        )
    } else if c.diags.has_flight_errors() || ver.is_some_and(|v| !v.passed) || sim.is_some_and(|x| !x.passed) {
        (
            "fail",
            format!("Fails {}", plural(errors.max(1), "check", "checks")),
            "The show is understood but must not be flown as it is (exit code 1): see the diagnostics below."
                .to_string(),
        )
    } else if c.ir.is_none() {
        ("warn", "No show".to_string(), "The file defines no show (a library module).".to_string())
    } else if ver.is_none() || !c.stages.complete() {
        (
            "warn",
            "Not verified".to_string(),
            "No error was found, but the verification did not run: the show is not known to be safe.".to_string(),
        )
    } else if sim.is_none() {
        (
            "warn",
            "Verified, not simulated".to_string(),
            "Every verification check passed; the simulation did not run.".to_string(),
        )
    } else {
        let pairs = ver.map_or(0, |v| v.pairs_checked);
        (
            "ok",
            "Ready to fly".to_string(),
            format!(
                "Every check passed: the certified verification ({pairs} vehicle pairs checked) and the simulation, nominal and disturbed."
            ),
        )
    };
    let _ = writeln!(
        s,
        "<header class=\"verdict {class}\" id=\"verdict\"><h1>{}</h1><p>{}{}</p>{}</header>",
        esc(&head),
        esc(&line),
        esc(&warn_note),
        stages_line(c)
    );
}

/// What ran, and why the rest did not, as the terminal says it.
fn stages_line(c: &Compiled) -> String {
    let run: Vec<&str> = c.stages.run().iter().map(|s| s.name()).collect();
    let mut text = format!("Stages run: {}.", if run.is_empty() { "none".to_string() } else { run.join(", ") });
    for (why, stages) in c.stages.skipped_by_reason() {
        let names: Vec<&str> = stages.iter().map(|s| s.name()).collect();
        let _ = write!(text, " Not run: {} ({}).", names.join(", "), why.reason());
    }
    format!("<p class=\"stages\">{}</p>", esc(&text))
}

fn diagnostics(s: &mut String, r: &Report) {
    s.push_str("<section id=\"diagnostics\"><h2>Diagnostics</h2>\n");
    if r.diagnostics.is_empty() {
        s.push_str("<p>None: the compiler reported no error and no warning.</p>\n");
    } else {
        s.push_str("<ul class=\"diags\">\n");
        for d in &r.diagnostics {
            let sev = d.severity.name();
            let class = if d.severity == Level::Error { "bad" } else { "na" };
            let at = match (d.file.as_deref(), d.line) {
                (Some(f), Some(l)) => format!(" at <code>{}:{l}:{}</code>", esc(f), d.column.unwrap_or(1)),
                _ => String::new(),
            };
            let help = d
                .help
                .as_deref()
                .map(|h| format!("<br><span class=\"na\">help: {}</span>", esc(h)))
                .unwrap_or_default();
            let _ = writeln!(
                s,
                "<li><span class=\"{class}\">{}</span> <code>{}</code>{at}: {}{help}</li>",
                esc(sev),
                esc(d.code.as_deref().unwrap_or("(no code)")),
                esc(&d.message)
            );
        }
        s.push_str("</ul>\n");
    }
    s.push_str("</section>\n");
}

fn row(s: &mut String, k: &str, v: &str) {
    let _ = writeln!(s, "<tr><th>{}</th><td>{v}</td></tr>", esc(k));
}

/// A hand-over's method, as the report names it.
fn method_name(m: Method) -> &'static str {
    match m {
        Method::Optimal => "optimal",
        Method::Kept => "kept",
        Method::Balanced => "balanced",
    }
}

fn summary(s: &mut String, c: &Compiled, r: &Report) {
    s.push_str("<section id=\"summary\"><h2>Summary</h2>\n");
    if r.show.is_none() {
        missing(s, "No show summary: the input was not understood, so there is no show to describe.");
    }
    s.push_str("<table>\n");
    if let Some((_, f)) = c.sources.files().next() {
        row(s, "File", &format!("<code>{}</code>", esc(&f.name)));
    }
    if let Some(show) = &r.show {
        row(s, "Title", &esc(&show.title));
        row(s, "Vehicles", &format!("{} × <code>{}</code>", show.vehicles, esc(&show.vehicle_type)));
        row(s, "Show duration", &format!("{} s (show time)", num(show.show_duration_s, 2)));
        if let Some(a) = &r.assignment {
            row(
                s,
                "Flight",
                &format!(
                    "{} s in all; show time 0 is flight time {} s (<code>show_start_s</code>); the landing takes {} s",
                    num(a.flight_duration_s, 2),
                    onum(r.show_start_s, 2),
                    num(a.landing_s, 2)
                ),
            );
        }
        row(s, "Frames", &format!("{} goal frames, every {} s", show.frames, num(show.frame_period_s, 3)));
        let cues: Vec<String> =
            show.cues.iter().map(|q| format!("{} ({} s)", esc(&q.name), num(q.show_time_s, 2))).collect();
        let cues = if cues.is_empty() { "none named".to_string() } else { cues.join(", ") };
        row(s, "Keyframes", &format!("{}; cues: {cues}", show.keyframes));
    }
    let reached: Vec<String> = [
        ("assignment", r.assignment.is_some()),
        ("trajectories", r.trajectories.is_some()),
        ("verification", r.verification.is_some()),
        ("simulation", r.simulation.is_some()),
    ]
    .iter()
    .map(|&(k, ran)| {
        if ran { format!("<span class=\"pass\">{k} ✓</span>") } else { format!("<span class=\"na\">{k} —</span>") }
    })
    .collect();
    row(s, "Results", &reached.join(" · "));
    row(s, "Compiler", &format!("showc {}", esc(&r.compiler.version)));
    row(s, "Input SHA-256", &format!("<code>{}</code>", otext(r.input_sha256.as_deref())));
    s.push_str("</table>\n");
    if let Some(h) = r.assignment.as_ref().map(|a| &a.handovers).filter(|h| !h.is_empty()) {
        s.push_str("<h3>Hand-overs</h3>\n<table><tr><th>name</th><th>flight time</th><th>method</th><th>spares</th><th>closest straight-line approach</th></tr>\n");
        for x in h {
            let clear = x.clearance_m.as_ref().map_or_else(
                || "—".to_string(),
                |cl| {
                    format!(
                        "{} m (limit {} m), {} at {} s",
                        num(cl.value, 3),
                        onum(cl.limit, 3),
                        vehicles(&cl.vehicles),
                        num(cl.t_s, 2)
                    )
                },
            );
            let _ = writeln!(
                s,
                "<tr><td>{}</td><td class=\"n\">{}–{} s</td><td>{}</td><td class=\"n\">{}</td><td>{clear}</td></tr>",
                esc(&x.name),
                num(x.from_s, 2),
                num(x.to_s, 2),
                method_name(x.method),
                x.spares
            );
        }
        s.push_str("</table>\n");
    }
    s.push_str("</section>\n");
}

/// Whether a figure must stay below its limit (`Max`) or above it (`Min`).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Dir {
    Max,
    Min,
}

fn checks(s: &mut String, r: &Report) {
    s.push_str("<section id=\"checks\"><h2>Checks</h2>\n");
    if let Some(ver) = &r.verification {
        let tol = ver.tolerance_rel;
        let violated: Vec<Check> = ver.violations.iter().map(|x| x.check).collect();
        let _ = writeln!(
            s,
            "<p>Certified over every instant of the flight (Bernstein bounds, relative tolerance {tol:e}); times are flight times, from the first takeoff.</p>"
        );
        s.push_str("<table><tr><th>check</th><th>value</th><th>limit</th><th>margin</th><th>margin %</th><th>where</th><th>result</th></tr>\n");
        // A row per figure, in the table's order; its label and unit are
        // its row's (a vehicle limit's from the table of vehicle limits).
        // An optional limit left unset has no figure, and no row.
        for (row, f) in ver.figures.rows() {
            let Some(f) = f else { continue };
            let (label, unit, check) = (row.label(), row.unit_symbol(), row.check);
            let dir = if row.largest { Dir::Max } else { Dir::Min };
            let value = finite(f.value);
            let limit = f.limit.and_then(finite);
            let margin = match (value, limit) {
                (Some(x), Some(l)) => Some(if dir == Dir::Max { l - x } else { x - l }),
                _ => None,
            };
            let pct = match (margin, limit) {
                (Some(m), Some(l)) if l.abs() > 1e-12 => format!("{} %", num(m / l.abs() * 100.0, 1)),
                _ => "—".into(),
            };
            let broken =
                violated.contains(&check) || margin.zip(limit).is_some_and(|(m, l)| m < -(tol * l.abs()).max(1e-9));
            let result = if limit.is_none() {
                "<td class=\"na\">no limit</td>"
            } else if broken {
                "<td class=\"bad\">FAIL</td>"
            } else {
                "<td class=\"pass\">pass</td>"
            };
            let u = if unit.is_empty() { String::new() } else { format!(" {unit}") };
            let at = format!("{} at {} s", vehicles(&f.vehicles), num(f.t_s, 2));
            let _ = writeln!(
                s,
                "<tr{}><td>{}</td><td class=\"n\">{}{u}</td><td class=\"n\">{}{u}</td><td class=\"n\">{}{u}</td><td class=\"n\">{pct}</td><td class=\"w\">{at}</td>{result}</tr>",
                if broken { " class=\"failed\"" } else { "" },
                esc(label),
                onum(value, 3),
                onum(limit, 3),
                onum(margin, 3),
            );
        }
        s.push_str("</table>\n");
        let list = &ver.violations;
        if !list.is_empty() {
            let total = ver.violations_total;
            let _ = writeln!(
                s,
                "<h3>Violations ({total}{})</h3>\n<table><tr><th>check</th><th>vehicles</th><th>worst at</th><th>from–to</th><th>value</th><th>limit</th><th>keyframes</th></tr>",
                if total > list.len() { format!(", the first {} listed", list.len()) } else { String::new() }
            );
            for x in list {
                let kfs: Vec<String> = x
                    .keyframes
                    .iter()
                    .map(|k| {
                        let name = k.name.as_deref().map(|n| format!("“{}” ", esc(n))).unwrap_or_default();
                        format!("{name}at {} s (line {})", num(k.show_time_s, 2), k.line)
                    })
                    .collect();
                let _ = writeln!(
                    s,
                    "<tr class=\"failed\"><td>{}</td><td>{}</td><td class=\"n\">{} s</td><td class=\"n\">{}–{} s</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
                    x.check.name(),
                    vehicles(&x.vehicles),
                    num(x.t_s, 2),
                    num(x.from_s, 2),
                    num(x.to_s, 2),
                    num(x.value, 3),
                    num(x.limit, 3),
                    kfs.join("; ")
                );
            }
            s.push_str("</table>\n");
        }
        if !ver.exemptions.is_empty() {
            s.push_str("<h3>Exempt ground phases</h3>\n<ul>\n");
            for e in &ver.exemptions {
                let when = match e.until_s.and_then(finite) {
                    None => format!("from {} s", onum(e.from_s, 2)),
                    Some(t) => format!("until {} s", num(t, 2)),
                };
                let list: Vec<&str> = e.checks.iter().map(|c| c.name()).collect();
                let phase = match e.phase {
                    GroundPhase::Takeoff => "takeoff",
                    GroundPhase::Landing => "landing",
                };
                let _ = writeln!(
                    s,
                    "<li>{phase}: below {} m, {when} ({}): {}</li>",
                    num(e.below_m, 2),
                    list.join(", "),
                    esc(&e.why)
                );
            }
            s.push_str("</ul>\n");
        }
        let rep = &ver.repair;
        if rep.rounds > 0 {
            let _ = writeln!(
                s,
                "<p>Repair: {} round(s), {} separating constraints on {} vehicle(s), control points moved by at most {} m.</p>",
                rep.rounds,
                rep.constraints,
                rep.vehicles.len(),
                num(rep.max_shift_m, 3)
            );
        }
    } else {
        missing(
            s,
            "Not verified: the verification runs only when every vehicle's trajectory was solved and no earlier flight error was reported.",
        );
    }
    if let Some(tr) = &r.trajectories {
        let _ = writeln!(
            s,
            "<h3>Trajectory fit</h3>\n<p>{} vehicles solved, {} accepted, {} failed; the splines stay within {} m of the plan (mean {} m).</p>",
            tr.vehicles_solved,
            tr.vehicles_accepted,
            tr.vehicles_failed,
            num(tr.fidelity_max_m.value, 3),
            num(tr.fidelity_mean_m, 3)
        );
    }
    s.push_str("</section>\n");
}

/// The energy section: the fleet's figures and the worst vehicles'
/// energy over time against the energy their batteries give above the
/// reserve.
fn energy(s: &mut String, e: Option<&crate::energy::EnergyReport>) {
    s.push_str("<section id=\"energy\"><h2>Energy</h2>\n");
    let Some(e) = e else {
        missing(s, "No energy figures: the energy check runs where the simulation ran.");
        s.push_str("</section>\n");
        return;
    };
    let verdict = if e.passed { "every vehicle lands with its reserve" } else { "a vehicle lands below its reserve" };
    let _ = writeln!(
        s,
        "<p>{verdict}: the most drawn {} Wh (vehicle {}), of {} Wh usable with {} Wh kept in reserve; the fleet {} Wh; peak power {} W. Wind: {} ({} m/s, {} turbulence).</p>",
        num(e.max_used_wh.value, 2),
        e.max_used_wh.vehicles.first().map_or(String::new(), ToString::to_string),
        num(e.usable_wh, 2),
        num(e.reserve_wh, 2),
        num(e.total_wh, 2),
        num(e.max_power_w.value, 1),
        esc(&e.wind.source),
        num(e.wind.speed_mps, 1),
        esc(&e.wind.turbulence),
    );
    let palette = [[0.85, 0.2, 0.2], [0.2, 0.4, 0.85], [0.2, 0.65, 0.3]];
    let series = e
        .curves
        .iter()
        .zip(palette.iter().cycle())
        .map(|(c, col)| crate::plot::Series {
            label: format!("vehicle {}", c.vehicle),
            colour: *col,
            dashed: false,
            points: c.t_s.iter().zip(&c.wh).map(|(t, w)| [*t, *w]).collect(),
        })
        .collect();
    let panel = crate::plot::LinePanel {
        title: "Energy drawn, the vehicles that draw the most".into(),
        axes: ["flight time (s)".into(), "energy (Wh)".into()],
        series,
        levels: vec![(e.usable_wh - e.reserve_wh, "usable above the reserve".into())],
        equal: false,
    };
    s.push_str(&crate::plot::lines(&[panel], 640.0, 260.0, "energy drawn over time"));
    s.push_str("</section>\n");
}

fn simulation(s: &mut String, sim: Option<&SimulationReport>) {
    s.push_str("<section id=\"simulation\"><h2>Simulation</h2>\n");
    let Some(sim) = sim else {
        missing(s, "Not simulated: the simulation runs only when the verification ran and passed.");
        s.push_str("</section>\n");
        return;
    };
    let (n, d) = (&sim.nominal, &sim.disturbed);
    let th = &sim.thresholds;
    let _ = writeln!(
        s,
        "<p>The verified trajectories flown twice by the quadrotor model with the paper's controller and 3-D reciprocal avoidance: nominal (no disturbance) and disturbed. Thresholds: tracking p99 {} m, synchrony p99 {} m, separation {} m.</p>",
        num(th.tracking_p99_m, 3),
        num(th.synchrony_p99_m, 3),
        num(th.min_separation_m, 3)
    );
    s.push_str("<table class=\"sim\"><tr><th>figure</th><th>nominal</th><th>disturbed</th><th>limit</th></tr>\n");
    let stat_rows = |s: &mut String, a: &StatsReport, b: &StatsReport, label: &str| {
        let limit = a.p99.limit.and_then(finite);
        let cell = |x: &StatsReport| {
            let vbad = finite(x.p99.value).zip(limit).is_some_and(|(v, l)| v > l);
            format!("<td class=\"n{}\">{} m</td>", if vbad { " bad" } else { "" }, num(x.p99.value, 3))
        };
        let _ = writeln!(
            s,
            "<tr><td>{} p99</td>{}{}<td class=\"n\">{} m</td></tr>",
            esc(label),
            cell(a),
            cell(b),
            onum(limit, 3)
        );
        let _ = writeln!(
            s,
            "<tr><td>{} mean</td><td class=\"n\">{} m</td><td class=\"n\">{} m</td><td class=\"na\">—</td></tr>",
            esc(label),
            num(a.mean, 3),
            num(b.mean, 3)
        );
        let where_ = |x: &StatsReport| {
            let m = &x.max;
            format!("{} m ({} at {} s)", num(m.value, 3), vehicles(&m.vehicles), num(m.t_s, 2))
        };
        let _ = writeln!(
            s,
            "<tr><td>{} max</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"na\">—</td></tr>",
            esc(label),
            where_(a),
            where_(b)
        );
    };
    stat_rows(s, &n.tracking_error_m, &d.tracking_error_m, "Tracking error");
    stat_rows(s, &n.synchrony_error_m, &d.synchrony_error_m, "Synchrony error");
    let sep = |x: &RunReport| {
        let Some(m) = &x.min_separation_m else {
            return "<td class=\"na\">—</td>".to_string();
        };
        let bad = finite(m.value).zip(m.limit.and_then(finite)).is_some_and(|(v, l)| v < l);
        format!(
            "<td class=\"n{}\">{} m ({} at {} s)</td>",
            if bad { " bad" } else { "" },
            num(m.value, 3),
            vehicles(&m.vehicles),
            num(m.t_s, 2)
        )
    };
    let _ = writeln!(
        s,
        "<tr><td>Closest approach</td>{}{}<td class=\"n\">{} m</td></tr>",
        sep(n),
        sep(d),
        num(th.min_separation_m, 3)
    );
    let _ = writeln!(
        s,
        "<tr><td>Avoidance activations (steps with |v − v_pref| &gt; 0.05 m/s)</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"na\">—</td></tr>",
        n.avoidance_activations, d.avoidance_activations
    );
    let dist = |x: &RunReport| {
        let q = &x.disturbances;
        let fails = q.failures.len();
        let calm = q.wind_mps == 0.0 && q.position_noise_m == 0.0 && q.turbulence == TurbulenceReport::None;
        if calm && fails == 0 {
            return "none".to_string();
        }
        format!(
            "wind {} m/s from {}°, turbulence {}, position noise {} m, {}{}",
            num(q.wind_mps, 1),
            num(q.wind_from_deg, 0),
            q.turbulence.name(),
            num(q.position_noise_m, 3),
            plural(fails, "failure", "failures"),
            if q.default { " (defaults, for information)" } else { "" }
        )
    };
    let _ =
        writeln!(s, "<tr><td>Disturbances</td><td>{}</td><td>{}</td><td class=\"na\">—</td></tr>", dist(n), dist(d));
    let pass = |x: &RunReport| if x.passed { "<td class=\"pass\">pass</td>" } else { "<td class=\"bad\">FAIL</td>" };
    let _ = writeln!(s, "<tr><td>Result</td>{}{}<td></td></tr>", pass(n), pass(d));
    s.push_str("</table>\n</section>\n");
}

// ---------------------------------------------------------------- plots

/// Flight times from 0 to `duration` for splines with knots every
/// `period`: every knot (where a cubic B-spline's acceleration peaks) and
/// evenly between them, at least [`SAMPLE_HZ`]; with more than
/// [`MAX_SAMPLES`], every k-th knot only. The last is `duration`.
fn sample_times(duration: f64, period: f64) -> Vec<f64> {
    if !duration.is_finite() || duration <= 0.0 {
        return vec![0.0];
    }
    let period = if period > 0.0 && period.is_finite() { period } else { duration };
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let (segments, per) = (((duration / period).ceil() as usize).max(1), ((period * SAMPLE_HZ).ceil() as usize).max(1));
    #[allow(clippy::cast_precision_loss)]
    let step = if segments * per <= MAX_SAMPLES {
        period / per as f64
    } else {
        period * segments.div_ceil(MAX_SAMPLES) as f64
    };
    #[allow(clippy::cast_precision_loss)]
    let mut ts: Vec<f64> = (0..).map(|i| i as f64 * step).take_while(|t| *t < duration - 1e-9).collect();
    ts.push(duration);
    ts
}

/// A curve of a plot.
struct Curve {
    label: String,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
}

const C_BLUE: RGBColor = RGBColor(0, 114, 189);
const C_ORANGE: RGBColor = RGBColor(217, 83, 25);
const C_RED: RGBColor = RGBColor(200, 30, 30);
const C_MARK: RGBColor = RGBColor(150, 150, 215);

/// A nice upper end for an axis holding `x`.
fn axis_top(x: f64) -> f64 {
    if !x.is_finite() || x <= 0.0 {
        return 1.0;
    }
    let x = x * 1.08;
    let step = 10f64.powf(x.log10().floor()) / 2.0;
    (x / step).ceil() * step
}

/// A line (or point) chart with `plotters`' SVG backend: curves, dashed
/// horizontal limits, light vertical marks (keyframes).
#[allow(clippy::too_many_arguments)]
fn chart(
    caption: &str,
    axes: (&str, &str),
    x_range: (f64, f64),
    curves: &[Curve],
    levels: &[(f64, String)],
    marks: &[f64],
    points: bool,
) -> Result<String, String> {
    let ymax = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1))
        .chain(levels.iter().map(|l| l.0))
        .filter(|y| y.is_finite())
        .fold(0.0, f64::max);
    // Headroom for the legend in the upper right.
    let ytop = axis_top(ymax * 1.3);
    let (x0, x1) = if x_range.1 > x_range.0 { x_range } else { (x_range.0, x_range.0 + 1.0) };
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (PLOT_W, PLOT_H)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut ch = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(58)
            .build_cartesian_2d(x0..x1, 0.0..ytop)
            .map_err(|e| e.to_string())?;
        ch.configure_mesh()
            .x_desc(axes.0)
            .y_desc(axes.1)
            .bold_line_style(RGBColor(222, 222, 222))
            .light_line_style(RGBColor(246, 246, 246))
            .axis_desc_style(("sans-serif", 13))
            .x_label_formatter(&|x| num(*x, if (x1 - x0) < 10.0 { 1 } else { 0 }))
            .y_label_formatter(&|y| num(*y, if ytop < 2.0 { 2 } else { 1 }))
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| e.to_string())?;
        for &m in marks {
            ch.draw_series(LineSeries::new([(m, 0.0), (m, ytop)], C_MARK.stroke_width(1)))
                .map_err(|e| e.to_string())?;
        }
        for c in curves {
            let col = c.colour;
            let ann = if points {
                ch.draw_series(c.points.iter().map(|&p| Circle::new(p, 3, col.filled()))).map_err(|e| e.to_string())?
            } else {
                ch.draw_series(LineSeries::new(c.points.iter().copied(), col.stroke_width(2)))
                    .map_err(|e| e.to_string())?
            };
            ann.label(c.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3)));
        }
        for (y, label) in levels {
            ch.draw_series(DashedLineSeries::new([(x0, *y), (x1, *y)], 8, 5, C_RED.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(label.as_str())
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], C_RED.stroke_width(2)));
        }
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

fn figure(s: &mut String, svg: Result<String, String>, caption: &str) {
    match svg {
        Ok(svg) => {
            let _ = writeln!(s, "<figure>\n{}<figcaption>{}</figcaption></figure>", svg.trim_end(), esc(caption));
        }
        Err(e) => missing(s, &format!("This plot could not be drawn: {e}")),
    }
}

/// Every `step`-th of `n` items so that at most `max` remain.
fn stride(n: usize, max: usize) -> usize {
    n.div_ceil(max.max(1)).max(1)
}

fn plots(s: &mut String, c: &Compiled, passes: &Passes, r: &Report) {
    s.push_str("<section id=\"plots\"><h2>Plots</h2>\n");
    let (Some(ir), Some(plan)) = (c.ir.as_ref(), passes.plan.as_ref()) else {
        missing(
            s,
            if c.ir.is_none() {
                "No show: the input was not understood, so there is nothing to plot."
            } else {
                "No flight plan: the show failed at or before the assignment, so there is nothing to plot."
            },
        );
        s.push_str("</section>\n");
        return;
    };
    let start = plan.show_start();
    let marks: Vec<f64> = ir.timeline.keyframes.iter().map(|k| start + k.time).collect();
    if let Some(sp) = passes.splines.as_ref() {
        let vs = &sp.vehicles;
        let duration = vs.iter().map(|x| x.spline.period * x.spline.segments() as f64).fold(0.0, f64::max);
        let ts = sample_times(duration, sp.period);
        let env: Vec<(f64, f64)> = ts
            .par_iter()
            .map(|&t| {
                vs.iter().fold((0.0, 0.0), |(v, a), x| {
                    (
                        f64::max(v, x.spline.velocity(t).vec3().norm()),
                        f64::max(a, x.spline.acceleration(t).vec3().norm()),
                    )
                })
            })
            .collect();
        let veh = &ir.fleet.vehicle;
        #[allow(clippy::cast_precision_loss)]
        let step = duration / (ts.len().saturating_sub(1)).max(1) as f64;
        let x = (0.0, duration);
        let sampled = format!("sampled every {} s, on the knots", num(step, 3));
        figure(
            s,
            chart(
                "Fastest vehicle's speed",
                ("flight time (s)", "speed (m/s)"),
                x,
                &[Curve {
                    label: "max over vehicles of |v|".into(),
                    colour: C_BLUE,
                    points: ts.iter().zip(&env).map(|(t, e)| (*t, e.0)).collect(),
                }],
                &[(veh.max_speed, format!("max_speed {} m/s", num(veh.max_speed, 2)))],
                &marks,
                false,
            ),
            &format!(
                "The largest planned speed over the fleet at each instant ({sampled}; the table's certified maxima are exact); thin blue verticals: the keyframes."
            ),
        );
        figure(
            s,
            chart(
                "Hardest acceleration",
                ("flight time (s)", "acceleration (m/s²)"),
                x,
                &[Curve {
                    label: "max over vehicles of |a|".into(),
                    colour: C_ORANGE,
                    points: ts.iter().zip(&env).map(|(t, e)| (*t, e.1)).collect(),
                }],
                &[(veh.max_accel, format!("max_accel {} m/s²", num(veh.max_accel, 2)))],
                &marks,
                false,
            ),
            &format!(
                "The largest planned acceleration over the fleet at each instant ({sampled}); thin blue verticals: the keyframes."
            ),
        );
        let step = stride(vs.len(), NN_MAX_VEHICLES);
        let nn: Vec<f64> = ts
            .par_iter()
            .map(|&t| {
                let p: Vec<[f64; 3]> = vs.iter().step_by(step).map(|x| x.spline.position(t)).collect();
                closest_pair(&p).map_or(f64::INFINITY, |c| c.0)
            })
            .collect();
        let which = if step > 1 {
            format!(
                "every {step}th vehicle ({} of {}), so the curve is an upper bound",
                vs.len().div_ceil(step),
                vs.len()
            )
        } else {
            format!("all {} vehicles", vs.len())
        };
        figure(
            s,
            chart(
                "Nearest neighbours",
                ("flight time (s)", "distance (m)"),
                x,
                &[Curve {
                    label: "closest pair, centre to centre".into(),
                    colour: C_BLUE,
                    points: ts.iter().zip(&nn).filter(|(_, d)| d.is_finite()).map(|(t, d)| (*t, *d)).collect(),
                }],
                &[(veh.min_separation, format!("min_separation {} m", num(veh.min_separation, 2)))],
                &marks,
                false,
            ),
            &format!(
                "The smallest distance between two vehicles at each instant ({sampled}, among {which}), ground phases included (the verification exempts pairs both on the ground); the certified minimum is in the checks table; thin blue verticals: the keyframes."
            ),
        );
    } else {
        missing(
            s,
            "No trajectories: the spline stage did not run or did not solve every vehicle, so the speed, acceleration and distance envelopes are missing.",
        );
    }
    if let Some(sim) = &r.simulation {
        let per = |run: &RunReport| -> Vec<(f64, f64)> {
            let step = stride(run.vehicles.len(), MAX_POINTS);
            #[allow(clippy::cast_precision_loss)]
            run.vehicles
                .iter()
                .step_by(step)
                .filter_map(|x| Some((x.vehicle as f64, finite(x.tracking_max_m.value)?)))
                .collect()
        };
        let (nom, dis) = (per(&sim.nominal), per(&sim.disturbed));
        #[allow(clippy::cast_precision_loss)]
        let n = ir.fleet.count.max(1) as f64;
        let th = finite(sim.thresholds.tracking_p99_m).unwrap_or(f64::NAN);
        figure(
            s,
            chart(
                "Worst tracking error per vehicle",
                ("vehicle", "max |p_sim − p_plan| (m)"),
                (-0.5, n - 0.5),
                &[
                    Curve { label: "nominal".into(), colour: C_BLUE, points: nom },
                    Curve { label: "disturbed".into(), colour: C_ORANGE, points: dis },
                ],
                &[(th, format!("tracking p99 threshold {} m", num(th, 2)))],
                &[],
                true,
            ),
            "Each vehicle's largest distance from its plan in the simulation (the fleet's p99 is what the threshold bounds); the error over time is not stored per sample.",
        );
        if let Some(o) = passes.simulated.as_ref() {
            let fig5 = crate::sim::figures::positions_figure(&o.nominal, ir);
            let _ = writeln!(
                s,
                "<figure>\n{}<figcaption>Figure 5 of the paper for this show: the simulated fleet (nominal run) at each keyframe, seen from above, with the fleet's mean path.</figcaption></figure>",
                fig5.trim_end()
            );
            let fig6 = crate::sim::figures::velocity_figure(&o.nominal, start);
            let _ = writeln!(
                s,
                "<figure>\n{}<figcaption>Figure 6 of the paper for this show: vehicle {}'s simulated speed |v_sim|, the controller's preferred |v_pref| and the trajectory's |v_traj| over show time.</figcaption></figure>",
                fig6.trim_end(),
                o.nominal.trace.vehicle
            );
        }
    } else {
        missing(s, "Not simulated: no tracking errors and no figures 5 and 6.");
    }
    s.push_str("</section>\n");
}

// ---------------------------------------------------------------- audience

/// A pinhole camera at `eye` looking at `target`, up = +Z (+Y when looking
/// straight up or down).
struct Camera {
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
}

impl Camera {
    fn new(eye: [f64; 3], target: [f64; 3]) -> Self {
        let forward = unit_or(target.vec3() - eye.vec3(), Vec3::y());
        let right =
            try_unit(forward.cross(&Vec3::z())).or_else(|| try_unit(forward.cross(&Vec3::y()))).unwrap_or(Vec3::x());
        let up = right.cross(&forward);
        Camera { eye: eye.vec3(), forward, right, up }
    }

    /// Image-plane coordinates (x right, y up, focal length 1), none
    /// behind the camera.
    fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        let d = p.vec3() - self.eye;
        let z = d.dot(&self.forward);
        (z > 1e-6).then(|| [d.dot(&self.right) / z, d.dot(&self.up) / z])
    }

    /// The horizon's height in the image plane (none when looking straight
    /// up or down).
    fn horizon(&self) -> Option<f64> {
        let h = try_unit(Vec3::new(self.forward[0], self.forward[1], 0.0))?;
        let z = h.dot(&self.forward);
        (z > 1e-6).then(|| h.dot(&self.up) / z)
    }
}

/// One keyframe: its title and the drawn vehicles' positions and lights.
type Scene = (String, Vec<([f64; 3], [u8; 3])>);

/// One keyframe's view: its title, lit dots (image point, colour) and dark
/// ones.
struct View {
    title: String,
    lit: Vec<([f64; 2], [u8; 3])>,
    dark: Vec<[f64; 2]>,
}

/// The audience areas' seat figures (`report.json`'s `audience`): per
/// area and keyframe, the best, median and worst seat's 2-D cost beside
/// the 3-D cost. Nothing without an area.
fn areas(s: &mut String, r: &Report) {
    let Some(a) = r.audience.as_ref() else { return };
    s.push_str("<section id=\"areas\"><h2>Audience areas</h2>\n");
    for area in &a.areas {
        let _ = writeln!(
            s,
            "<h3>“{}”: {} seats{}</h3>\n<table><tr><th>keyframe</th><th>best seat 2-D, m²</th><th>median seat 2-D, m²</th><th>worst seat 2-D, m²</th><th>mean 2-D, m²</th><th>3-D, m²</th></tr>",
            esc(&area.viewpoint),
            area.seats,
            if area.optimised { ", the goals optimised for them" } else { "" }
        );
        for k in &area.keyframes {
            let name = k.name.as_ref().map(|n| format!(" “{}”", esc(n))).unwrap_or_default();
            let f = |x: f64| crate::text::fmt_num((x * 1000.0).round() / 1000.0);
            let _ = writeln!(
                s,
                "<tr><td>{} s{name}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                secs(k.show_time_s),
                f(k.cost_2d_best),
                f(k.cost_2d_median),
                f(k.cost_2d_worst),
                f(k.cost_2d_mean),
                f(k.cost_3d)
            );
        }
        s.push_str("</table>\n");
    }
    s.push_str("</section>\n");
}

fn audience(s: &mut String, c: &Compiled, passes: &Passes) {
    s.push_str("<section id=\"audience\"><h2>The audience's view</h2>\n");
    let (Some(ir), Some(plan)) = (c.ir.as_ref(), passes.plan.as_ref()) else {
        missing(s, "No flight plan: there are no planned positions to show.");
        s.push_str("</section>\n");
        return;
    };
    let n = plan.tracks.len();
    let step = stride(n, MAX_POINTS);
    let chosen: Vec<usize> = (0..n).step_by(step).collect();
    let last_frame = plan.frames.saturating_sub(1);
    let splines = passes.splines.as_ref().filter(|sp| sp.vehicles.len() == n);
    // Each keyframe: flight time, frame, the chosen vehicles' positions and colours.
    let scenes: Vec<Scene> = ir
        .timeline
        .keyframes
        .iter()
        .map(|kf| {
            let t = plan.show_start() + kf.time;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let frame = ((t / plan.frame_period).round().max(0.0) as usize).min(last_frame);
            let pts = chosen
                .iter()
                .map(|&i| {
                    let tr = &plan.tracks[i];
                    let p = splines.map_or_else(
                        || tr.positions.get(frame).or(tr.positions.last()).copied().unwrap_or([0.0; 3]),
                        |sp| sp.vehicles[i].spline.position(t),
                    );
                    let col = tr.colours.get(frame).or(tr.colours.last()).copied().unwrap_or([0; 3]);
                    (p, col)
                })
                .collect();
            let name = kf.name.as_ref().map(|n| format!(" “{n}”")).unwrap_or_default();
            (format!("{} s{name} (flight {} s)", secs(kf.time), secs(t)), pts)
        })
        .collect();
    let lit_points = scenes.iter().flat_map(|(_, p)| p.iter().filter(|q| q.1 != [0; 3]).map(|q| q.0));
    let (sum, count) =
        lit_points.fold(([0.0; 3], 0usize), |(a, k), p| ([a[0] + p[0], a[1] + p[1], a[2] + p[2]], k + 1));
    let all = scenes.iter().flat_map(|(_, p)| p.iter().map(|q| q.0));
    let (sum, count) = if count > 0 {
        (sum, count)
    } else {
        all.fold(([0.0; 3], 0usize), |(a, k), p| ([a[0] + p[0], a[1] + p[1], a[2] + p[2]], k + 1))
    };
    if count == 0 {
        missing(s, "The show has no keyframe with vehicles to show.");
        s.push_str("</section>\n");
        return;
    }
    #[allow(clippy::cast_precision_loss)]
    let target = sum.map(|x| x / count as f64);
    // The viewpoint's field of view, as the viewpoint optimisation and the
    // preview's audience camera see it (none: the default viewpoint, whose
    // panels are scaled to hold every vehicle).
    let fov = ir.viewpoints.first().map(|vp| vp.fov).filter(|f| *f > 1e-6 && *f < std::f64::consts::PI - 1e-6);
    let (eye, from) = match ir.viewpoints.first() {
        Some(vp) => (vp.position, format!("viewpoint “{}”", vp.name)),
        None => {
            let reach = scenes
                .iter()
                .flat_map(|(_, p)| p.iter().map(|q| (q.0.vec3() - target.vec3()).norm()))
                .fold(0.0, f64::max);
            (
                [target[0], target[1] - (3.0 * reach).max(30.0), 1.7],
                "a default viewpoint (the show names none) in front of the formations, along −Y".to_string(),
            )
        }
    };
    let cam = Camera::new(eye, target);
    let views: Vec<View> = scenes
        .into_iter()
        .map(|(title, pts)| {
            let mut view = View { title, lit: vec![], dark: vec![] };
            for (p, col) in pts {
                if let Some(q) = cam.project(p) {
                    if col == [0; 3] { view.dark.push(q) } else { view.lit.push((q, col)) }
                }
            }
            view
        })
        .collect();
    // One scale for every panel, so that the panels compare: the
    // viewpoint's field of view the panel's height (a central projection
    // with the audience's angle: a narrower one draws the formation
    // larger, and what it leaves out falls outside the panel), else every
    // vehicle in view.
    let reach = views
        .iter()
        .flat_map(|v| v.lit.iter().map(|q| q.0).chain(v.dark.iter().copied()))
        .fold([1e-9f64; 2], |m, q| [m[0].max(q[0].abs()), m[1].max(q[1].abs())]);
    let pad = 12.0;
    let scale = match fov {
        Some(f) => (VIEW_H / 2.0) / (f / 2.0).tan(),
        None => ((VIEW_W / 2.0 - pad) / reach[0]).min((VIEW_H / 2.0 - pad) / reach[1]),
    };
    let lens = match fov {
        Some(f) => format!(
            "a pinhole camera with the viewpoint's field of view ({}° from the panel's top to its bottom)",
            num(f.to_degrees(), 0)
        ),
        None => "a pinhole camera scaled to hold every vehicle".to_string(),
    };
    let radius = if chosen.len() <= 100 {
        3.5
    } else if chosen.len() <= 500 {
        2.5
    } else {
        1.6
    };
    let _ = writeln!(
        s,
        "<p>Seen from {} at ({}, {}, {}) m, looking at the formations' centroid ({}, {}, {}) m: {}, up = +Z, one scale for every keyframe, the planned positions at each keyframe's flight time and the lights of its frame{}. {}</p>",
        esc(&from),
        num(eye[0], 1),
        num(eye[1], 1),
        num(eye[2], 1),
        num(target[0], 1),
        num(target[1], 1),
        num(target[2], 1),
        esc(&lens),
        if splines.is_some() { "" } else { " (the plan's frames: there are no trajectories)" },
        if step > 1 {
            format!("Every {step}th vehicle is drawn ({} of {n}).", chosen.len())
        } else {
            format!("All {n} vehicles are drawn; dark ones as faint rings.")
        }
    );
    s.push_str("<div class=\"views\">\n");
    let bar = scale_bar((target.vec3() - eye.vec3()).norm(), scale);
    for v in &views {
        view_svg(s, v, &cam, scale, radius, bar.as_ref());
    }
    s.push_str("</div>\n</section>\n");
}

/// One keyframe's panel: a night sky, the ground below the horizon, each
/// lit vehicle a dot of its colour (one path per colour: zero-length
/// segments with round caps), dark ones as faint rings.
fn view_svg(s: &mut String, v: &View, cam: &Camera, scale: f64, r: f64, bar: Option<&(f64, String)>) {
    let (cx, cy) = (VIEW_W / 2.0, VIEW_H / 2.0 + 10.0);
    let map = |q: [f64; 2]| (cx + q[0] * scale, cy - q[1] * scale);
    let (w, h) = (VIEW_W, VIEW_H + 20.0);
    let _ = writeln!(
        s,
        "<figure><svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\" font-family=\"sans-serif\" font-size=\"12\">"
    );
    let _ = writeln!(s, "<rect x=\"0\" y=\"20\" width=\"{w:.0}\" height=\"{:.0}\" fill=\"#0b1024\"/>", VIEW_H);
    if let Some(hz) = cam.horizon() {
        let y = (cy - hz * scale).max(20.0);
        if y < h {
            let _ =
                writeln!(s, "<rect x=\"0\" y=\"{y:.1}\" width=\"{w:.0}\" height=\"{:.1}\" fill=\"#1b2a1b\"/>", h - y);
        }
    }
    let _ = writeln!(s, "<text x=\"{:.1}\" y=\"14\" text-anchor=\"middle\">{}</text>", w / 2.0, esc(&v.title));
    let path = |pts: &mut dyn Iterator<Item = [f64; 2]>| {
        let mut d = String::new();
        for q in pts {
            let (x, y) = map(q);
            let _ = write!(d, "M{}h0", pair(x, y));
        }
        d
    };
    if !v.dark.is_empty() {
        let d = path(&mut v.dark.iter().copied());
        let _ = writeln!(
            s,
            "<path d=\"{d}\" stroke=\"#8a90a0\" stroke-opacity=\"0.5\" stroke-width=\"{:.1}\" stroke-linecap=\"round\" fill=\"none\"/>",
            2.0 * r
        );
        let _ = writeln!(
            s,
            "<path d=\"{d}\" stroke=\"#0b1024\" stroke-width=\"{:.1}\" stroke-linecap=\"round\" fill=\"none\"/>",
            (2.0 * r - 1.4).max(0.5)
        );
    }
    let mut by_colour: BTreeMap<[u8; 3], Vec<[f64; 2]>> = BTreeMap::new();
    for (q, col) in &v.lit {
        by_colour.entry(*col).or_default().push(*q);
    }
    for (col, pts) in &by_colour {
        let d = path(&mut pts.iter().copied());
        let _ = writeln!(
            s,
            "<path d=\"{d}\" stroke=\"#{:02x}{:02x}{:02x}\" stroke-width=\"{:.1}\" stroke-linecap=\"round\" fill=\"none\"/>",
            col[0],
            col[1],
            col[2],
            2.0 * r
        );
    }
    if let Some(&(px, ref label)) = bar {
        let y = h - 10.0;
        let _ = writeln!(
            s,
            "<path d=\"M10 {:.1}v4h{px:.1}v-4\" stroke=\"#c8ccd8\" fill=\"none\"/><text x=\"{:.1}\" y=\"{:.1}\" fill=\"#c8ccd8\" font-size=\"11\">{}</text>",
            y - 4.0,
            16.0 + px,
            y,
            esc(label)
        );
    }
    s.push_str("</svg></figure>\n");
}

/// A scale bar for the panels: a round length at the target's distance
/// `distance` drawn about 60 px long, as (pixels, label).
fn scale_bar(distance: f64, scale: f64) -> Option<(f64, String)> {
    let per_m = scale / distance;
    if !per_m.is_finite() || per_m <= 0.0 {
        return None;
    }
    let raw = 60.0 / per_m;
    let p = 10f64.powf(raw.log10().floor());
    let m = [1.0, 2.0, 5.0, 10.0].into_iter().map(|k| k * p).filter(|m| *m <= raw).fold(p, f64::max);
    Some((m * per_m, format!("{} m at {} m", secs(m), num(distance, 0))))
}

/// "x y" or "x-y" with one decimal, as compact as SVG path data allows.
fn pair(x: f64, y: f64) -> String {
    let (a, b) = (num(x, 1), num(y, 1));
    if b.starts_with('-') { format!("{a}{b}") } else { format!("{a} {b}") }
}

/// `report.html` of `showc verify`: the imported show's verdict, the
/// limits it was checked against and where they came from, the
/// certified figures, every violation and the simulation, from the
/// report it sits beside (`r`).
#[must_use]
pub fn verify_html(r: &VerifyReport) -> String {
    let title = r.source.title.as_deref().unwrap_or("(untitled)");
    let ver = &r.verification;
    let mut s = String::with_capacity(1 << 14);
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{} — showc verify</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n",
        esc(title)
    );
    let passed = ver.passed && r.simulation.passed;
    let _ = writeln!(
        s,
        "<header class=\"verdict {}\"><h1>{}</h1><p>{} · {} drones from <code>{}</code>, checked as <code>{}</code>: {}</p></header>\n<main>",
        if passed { "ok" } else { "fail" },
        esc(title),
        if passed { "Verified and simulated" } else { "Not flyable as it is" },
        r.source.drones,
        esc(&r.source.file),
        esc(&r.vehicle_model),
        if passed {
            "every limit holds for every instant, and the simulation passed."
        } else {
            "see the violations and the simulation below."
        }
    );
    s.push_str("<section id=\"limits\"><h2>Limits</h2>\n<table>\n");
    for (k, v, from) in r.limits.entries() {
        let _ = writeln!(s, "<tr><td>{}</td><td>{}</td><td>{}</td></tr>", esc(k), num(v, 3), from.name());
    }
    s.push_str("</table></section>\n<section id=\"checks\"><h2>Checks</h2>\n<table>\n");
    for (k, f) in ver.figures.keyed() {
        let Some(f) = f else { continue };
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td>{}</td><td>limit {}</td><td>{}</td><td>t = {} s</td></tr>",
            esc(k),
            num(f.value, 3),
            onum(f.limit, 3),
            vehicles(&f.vehicles),
            num(f.t_s, 2)
        );
    }
    s.push_str("</table>\n");
    let violations = &ver.violations;
    if violations.is_empty() {
        s.push_str("<p>No violation.</p>\n");
    } else {
        let _ = writeln!(s, "<h3>{}</h3>\n<ul class=\"diags\">", plural(violations.len(), "violation", "violations"));
        for x in violations {
            let value = if x.unbounded { "unbounded".into() } else { onum(x.value, 3) };
            let _ = writeln!(
                s,
                "<li>{} of {}: {value} (limit {}) at t = {} s</li>",
                x.check.name(),
                vehicles(&x.vehicles),
                num(x.limit, 3),
                num(x.t_s, 2)
            );
        }
        s.push_str("</ul>\n");
    }
    s.push_str("</section>\n");
    simulation(&mut s, Some(&r.simulation));
    let _ = writeln!(
        s,
        "</main>\n<footer>showc {} · report schema {}</footer>\n</body>\n</html>",
        esc(env!("CARGO_PKG_VERSION")),
        r.schema_version
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_and_numbers() {
        assert_eq!(esc("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&apos;");
        assert_eq!(num(-0.0001, 2), "0.00");
        assert_eq!(num(1.23456, 3), "1.235");
        assert_eq!(num(f64::NAN, 3), "—");
        assert_eq!(pair(1.0, -2.0), "1.0-2.0");
    }

    #[test]
    fn camera_looks_at_its_target() {
        let cam = Camera::new([0.0, -40.0, 1.7], [0.0, 0.0, 10.0]);
        let q = cam.project([0.0, 0.0, 10.0]).unwrap();
        assert!(q[0].abs() < 1e-12 && q[1].abs() < 1e-12);
        // +X is to the right when looking along +Y.
        assert!(cam.project([1.0, 0.0, 10.0]).unwrap()[0] > 0.0);
        assert!(cam.project([0.0, 0.0, 11.0]).unwrap()[1] > 0.0);
        assert!(cam.project([0.0, -50.0, 10.0]).is_none());
        assert!(cam.horizon().unwrap() < 0.0);
    }
}
