//! The pipeline driver: runs the stages in order on a show file and keeps
//! their results, diagnostics and timings. The CLI and the tests both go
//! through here.
//!
//! The order is the data's: parse and lower give the IR; the passes (goals,
//! viewpoint, assign, spline, verify, simulate) each take the previous
//! stage's output. A stage runs only when everything before it succeeded.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use miette::Diagnostic;
use thiserror::Error;

use crate::diag::Diagnostics;
use crate::ir;
use crate::lower::{self, program};
use crate::source::SourceMap;
use crate::syntax::{self, ParseError};

/// Errors of the driver itself (files and folders, not the show's text).
#[derive(Debug, Error, Diagnostic)]
pub enum DriverError {
    /// The input file cannot be read.
    #[error("cannot read `{path}`: {reason}")]
    #[diagnostic(code(showc::io::unreadable), help("check the path"))]
    Unreadable {
        /// The path.
        path: String,
        /// Why.
        reason: String,
    },
    /// Writing an output failed.
    #[error("cannot write `{path}`: {reason}")]
    #[diagnostic(code(showc::output::write), help("check that the folder is writable and the disk not full"))]
    Write {
        /// The path.
        path: String,
        /// Why.
        reason: String,
    },
    /// A `--fail` vehicle the fleet does not have.
    #[error("--fail names vehicle {vehicle}, but the fleet has {count} (numbered from 0)")]
    #[diagnostic(code(showc::usage::fail), help("vehicles are numbered 0 to count − 1, as in every output file"))]
    NoSuchVehicle {
        /// The vehicle named.
        vehicle: usize,
        /// The fleet's size.
        count: usize,
    },
    /// A `--vehicle` the standard library does not have.
    #[error("no vehicle `{name}` in std::vehicles")]
    #[diagnostic(
        code(showc::usage::vehicle),
        help(
            "the vehicles are paper_quadrotor, show_drone, heavy_show_drone and indoor_micro (see the book's standard library chapter)"
        )
    )]
    UnknownVehicle {
        /// The name given.
        name: String,
    },
    /// An `--emit` item that does not exist.
    #[error("unknown --emit item `{item}`")]
    #[diagnostic(code(showc::usage::emit))]
    UnknownEmit {
        /// The item.
        item: String,
        /// The items.
        #[help]
        help: Option<String>,
    },
}

/// The pipeline's stages, in order.
pub const STAGES: &[&str] = &["parse", "lower", "goals", "viewpoint", "assign", "spline", "verify", "simulate"];

/// The stages this version of the compiler has.
pub const IMPLEMENTED: &[&str] = &["parse", "lower", "goals", "viewpoint", "assign", "spline", "verify", "simulate"];

/// The results of the compiler passes (after lowering).
#[derive(Debug, Default)]
pub struct Passes {
    /// Goal positions per frame (goals and viewpoint stages).
    pub goals: Option<crate::goals::Goals>,
    /// Every vehicle's goals and timing through the flight (assign stage).
    pub plan: Option<crate::assign::Plan>,
    /// Every vehicle's trajectory (spline stage; repaired by the verify
    /// stage where two vehicles came too close).
    pub splines: Option<crate::spline::Splines>,
    /// What verification found (verify stage).
    pub verified: Option<crate::verify::Verified>,
    /// The nominal and disturbed simulations (simulate stage).
    pub simulated: Option<crate::sim::Outcome>,
}

/// Where `stage` is in [`STAGES`] (past the end if unknown).
fn stage_index(stage: &str) -> usize {
    STAGES.iter().position(|s| *s == stage).unwrap_or(STAGES.len())
}

/// Runs the implemented passes on a lowered show, as far as `through` (a
/// stage of [`STAGES`]); their diagnostics and timings go into `c`. Nothing
/// runs when the front end reported errors.
pub fn run_passes(c: &mut Compiled, through: &str) -> Passes {
    run_passes_observed(c, through, &crate::progress::Progress::default())
}

/// [`run_passes`], telling `progress` each stage as it starts and how far
/// it is (for a progress bar).
pub fn run_passes_observed(c: &mut Compiled, through: &str, progress: &crate::progress::Progress) -> Passes {
    let mut out = Passes::default();
    let Some(ir) = c.ir.as_ref() else { return out };
    if c.diags.has_errors() {
        return out;
    }
    let last = stage_index(through);
    if last >= stage_index("goals") {
        progress.stage("goals and viewpoint (frames)", ir.timeline.frames.len() as u64);
        let o = crate::goals::generate(ir, progress);
        c.timings.push(("sample", o.sample_seconds));
        c.timings.push(("goals", o.goals_seconds));
        c.timings.push(("viewpoint", o.viewpoint_seconds));
        for e in o.errors {
            c.diags.push(e);
        }
        out.goals = o.goals;
    }
    if last >= stage_index("assign") {
        if let Some(goals) = out.goals.as_ref() {
            progress.stage("assign", 0);
            let o = crate::assign::plan(ir, goals);
            c.timings.push(("assign", o.seconds));
            // Goals that already break the separation (an error of the
            // goals pass) make every hand-over near them close: say it once.
            let quiet = c.diags.has_flight_errors();
            for w in o.warnings {
                if !(quiet && matches!(w, crate::assign::AssignError::Close { .. })) {
                    c.diags.push(w);
                }
            }
            out.plan = o.plan;
        }
    }
    if last >= stage_index("spline") {
        if let Some(plan) = out.plan.as_ref() {
            progress.stage("spline (vehicles)", plan.tracks.len() as u64);
            let o = crate::spline::solve(ir, plan, progress);
            c.timings.push(("spline", o.seconds));
            for d in o.diagnostics {
                c.diags.push(d);
            }
            out.splines = o.splines;
        }
    }
    if last >= stage_index("verify")
        && let (Some(plan), Some(splines)) = (out.plan.as_ref(), out.splines.as_ref())
    {
        // Verification proves what the trajectories do; a spline that
        // failed its limits is already reported, and its moves are not
        // verified again.
        // Goals that break the separation (an error of the goals pass) are
        // reported where they are made, not again at every instant.
        let failed = splines.vehicles.iter().any(|v| v.status == crate::spline::Status::Failed);
        if !failed && !c.diags.has_flight_errors() {
            progress.stage("verify", 0);
            let o = crate::verify::run(ir, plan, splines, progress);
            c.timings.push(("verify", o.seconds));
            for d in o.diagnostics {
                c.diags.push(d);
            }
            if let Some(r) = o.repaired {
                out.splines = Some(r);
            }
            out.verified = o.verified;
        }
    }
    // The simulation flies only trajectories the verification passed.
    if last >= stage_index("simulate")
        && !c.diags.has_flight_errors()
        && out.verified.is_some()
        && let (Some(plan), Some(splines)) = (out.plan.as_ref(), out.splines.as_ref())
    {
        progress.stage("simulate (control steps)", 0);
        let o = crate::sim::run(ir, plan, splines, progress);
        c.timings.push(("simulate", o.seconds));
        for d in &o.diagnostics {
            c.diags.push(d.clone());
        }
        out.simulated = Some(o);
    }
    out
}

/// What running the front end gave.
pub struct Compiled {
    /// Every source file read.
    pub sources: Arc<SourceMap>,
    /// The IR, if the show was understood.
    pub ir: Option<ir::Show>,
    /// Whether the main file holds no show (a library).
    pub library: bool,
    /// All diagnostics.
    pub diags: Diagnostics,
    /// Seconds per stage, in order.
    pub timings: Vec<(&'static str, f64)>,
}

/// Reads and lowers the show at `path`.
#[must_use]
pub fn compile_file(path: &Path) -> Compiled {
    let name = path.to_string_lossy().into_owned();
    let bytes = match read_input(path) {
        Ok(b) => b,
        Err(e) => {
            let mut diags = Diagnostics::default();
            diags.push(e);
            return Compiled { sources: Arc::new(SourceMap::new()), ir: None, library: false, diags, timings: vec![] };
        }
    };
    let dir = path.parent().map(|p| if p.as_os_str().is_empty() { PathBuf::from(".") } else { p.to_path_buf() });
    compile_bytes(&name, &bytes, dir)
}

fn read_input(path: &Path) -> Result<Vec<u8>, DriverError> {
    let unreadable = |reason: String| DriverError::Unreadable { path: path.to_string_lossy().into_owned(), reason };
    let meta = std::fs::metadata(path).map_err(|e| unreadable(program::io_reason(&e)))?;
    if meta.is_dir() {
        return Err(unreadable("it is a folder, not a file".into()));
    }
    // Larger files are refused by the parser with a diagnostic; read at most
    // one byte past the limit to say so without loading a huge file.
    let limit = syntax::MAX_FILE_BYTES as u64 + 1;
    let mut buf = Vec::new();
    let f = std::fs::File::open(path).map_err(|e| unreadable(program::io_reason(&e)))?;
    std::io::Read::read_to_end(&mut std::io::Read::take(f, limit), &mut buf)
        .map_err(|e| unreadable(program::io_reason(&e)))?;
    if meta.len() > limit {
        #[allow(clippy::cast_possible_truncation)]
        buf.resize(syntax::MAX_FILE_BYTES + 1, b' ');
    }
    Ok(buf)
}

/// Lowers a show given as bytes (`dir`: where relative imports start).
#[must_use]
pub fn compile_bytes(name: &str, bytes: &[u8], dir: Option<PathBuf>) -> Compiled {
    let t = Instant::now();
    let text = match std::str::from_utf8(bytes) {
        Ok(s) => s.to_string(),
        Err(e) => {
            let bad = e.valid_up_to();
            let mut map = SourceMap::new();
            let id = map.add(name.to_string(), String::from_utf8_lossy(bytes).into_owned());
            let span = map.file(id).span(bad, bad + 1);
            let mut diags = Diagnostics::default();
            diags.push(ParseError::Encoding { span });
            return Compiled { sources: Arc::new(map), ir: None, library: false, diags, timings: vec![] };
        }
    };
    let (prog, mut diags) = lower::load(name, text, dir);
    let parse_time = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let has_show = prog.modules[prog.main].ast.items.iter().any(|i| matches!(i, syntax::ast::Item::Show(_)));
    let mut ir = None;
    if !diags.has_errors() {
        if has_show {
            let (out, d) = lower::lower(&prog);
            ir = out;
            diags.extend(d);
        } else if prog.modules[prog.main].ast.items.is_empty() {
            // Nothing at all (an empty or truncated file, or only comments):
            // neither a show nor a library anything could import.
            let f = prog.sources.file(prog.modules[prog.main].file);
            diags.push(lower::LowerError::NoShow { span: f.span(0, 0) });
        } else {
            diags.extend(lower::check_library(&prog));
        }
    }
    let lower_time = t.elapsed().as_secs_f64();
    Compiled {
        sources: Arc::new(prog.sources),
        ir,
        library: !has_show,
        diags,
        timings: vec![("parse", parse_time), ("lower", lower_time)],
    }
}

/// For `showc build`, which needs a show: a library file (no `show`
/// block, otherwise fine) gets the `showc::show::missing` error that
/// `check` does not give it.
pub fn require_show(c: &mut Compiled) {
    if c.library && !c.diags.has_errors() {
        if let Some((_, f)) = c.sources.files().next() {
            let span = f.span(0, 0);
            c.diags.push(lower::LowerError::NoShow { span });
        }
    }
}

/// Parses the file at `path` for `showc fmt`: the formatted text and the
/// original, or the compilation with its syntax errors.
///
/// # Errors
/// The file cannot be read or does not parse.
pub fn compile_file_syntax(path: &Path) -> Result<(String, String), Box<Compiled>> {
    let name = path.to_string_lossy().into_owned();
    let fail = |diags: Diagnostics, sources: SourceMap| {
        Box::new(Compiled { sources: Arc::new(sources), ir: None, library: false, diags, timings: vec![] })
    };
    let bytes = match read_input(path) {
        Ok(b) => b,
        Err(e) => {
            let mut d = Diagnostics::default();
            d.push(e);
            return Err(fail(d, SourceMap::new()));
        }
    };
    let mut map = SourceMap::new();
    let text = match String::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let bad = e.utf8_error().valid_up_to();
            let id = map.add(name, String::from_utf8_lossy(e.as_bytes()).into_owned());
            let mut d = Diagnostics::default();
            d.push(ParseError::Encoding { span: map.file(id).span(bad, bad + 1) });
            return Err(fail(d, map));
        }
    };
    let id = map.add(name, text.clone());
    let (ast, errors) = syntax::parse(map.file(id));
    if !errors.is_empty() {
        let mut d = Diagnostics::default();
        for e in errors {
            d.push(e);
        }
        return Err(fail(d, map));
    }
    Ok((syntax::fmt::format(map.file(id), &ast), text))
}
