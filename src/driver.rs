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

use crate::cache::{Cache, ShowKey};
pub use crate::compiled::{Compiled, Passes};
use crate::diag::Diagnostics;
use crate::lower::{self, program};
use crate::source::SourceMap;
use crate::stage::{Pass, Record, Skip, Stage, StageOutput};
use crate::syntax::{self, ParseError};

/// Errors of the pipeline besides the stages' own: the input file. The
/// output folder's errors are [`crate::output::OutputError`], the command
/// line's `cli::UsageError`.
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
}

/// A stage that should have run and did not, or ran and did not pass,
/// without any other diagnostic saying why: never a silent exit 0.
#[derive(Debug, Error, Diagnostic)]
pub enum StageError {
    /// A stage the command runs did not run.
    #[error("the {stage} stage did not run: {reason}; the show is not verified")]
    #[diagnostic(
        code(showc::stage::not_run),
        help(
            "this is a fault of the compiler, not of the show: please report it with the show; nothing this run wrote is a proof that the show flies"
        )
    )]
    NotRun {
        /// The stage.
        stage: Stage,
        /// Why it did not run.
        reason: String,
    },
    /// A check ran, found the show failing, and reported nothing.
    #[error("the {stage} stage did not pass, yet reported no finding; the show is not verified")]
    #[diagnostic(
        code(showc::stage::not_passed),
        help("this is a fault of the compiler, not of the show: please report it with the show")
    )]
    NotPassed {
        /// The stage.
        stage: Stage,
    },
}

impl crate::diag::Suggest for StageError {
    fn suggestions(&self) -> Vec<crate::diag::Suggestion> {
        vec![]
    }
}

/// A stage that did not run or pass is a fault that stops the show flying.
impl crate::diag::Finding for StageError {}

/// Estimates the work of the passes (see [`crate::budget`]) and admits the
/// show or not, once: over the memory budget ([`Compiled::max_memory`],
/// else the machine's memory) it pushes `showc::budget::memory`, and no
/// pass runs; when the passes through `through` would run long it pushes
/// the warning `showc::budget::long`. [`run_passes`] calls it before the
/// first pass unless the caller has (the command line does, to say the
/// estimate and the warning before the passes start). `None` when there is
/// nothing to estimate: no IR, or errors already.
pub fn estimate_work(c: &mut Compiled, through: Stage) -> Option<&crate::budget::Estimate> {
    if c.estimate.is_none() {
        let ir = c.ir.as_ref()?;
        if c.diags.has_errors() {
            return None;
        }
        let est = crate::budget::estimate(ir);
        match crate::budget::check(ir, &est, c.max_memory) {
            Err(e) => c.diags.push(e),
            Ok(()) => {
                if let Some(w) = crate::budget::long(&est, through) {
                    c.diags.push(w);
                }
            }
        }
        c.estimate = Some(est);
    }
    c.estimate.as_ref()
}

/// Runs the passes on a lowered show, as far as `through`; their
/// diagnostics, timings and whether each ran go into `c`. The work
/// estimate comes first ([`estimate_work`]): a show over the memory budget
/// is refused there and no pass runs. Nothing runs when the front end
/// reported errors.
pub fn run_passes(c: &mut Compiled, through: Stage) -> Passes {
    run_passes_observed(c, through, &crate::progress::Progress::default())
}

/// The pass cache and the show's key in it, for one run of the passes.
struct Cached<'a> {
    cache: &'a Cache,
    /// `None`: the cache is off, or the IR could not be keyed.
    show: Option<ShowKey>,
}

/// Runs pass `P` on `input` and takes its output into `c`; the cache's
/// result instead when it has one for this show (`extra`: what the pass
/// reads besides the IR, as bytes), else keeps the result there.
fn run_pass<P: Pass>(
    c: &mut Compiled,
    input: &P::Input<'_>,
    progress: &crate::progress::Progress,
    cached: &Cached<'_>,
    extra: &[u8],
) -> Option<P::Output>
where
    P::Output: serde::Serialize + serde::de::DeserializeOwned,
{
    run_pass_lit::<P>(c, input, progress, cached, extra, |_| {})
}

/// [`run_pass`], with `relight` given a result read back: the cache keys
/// passes without the show's colours, so a result holding lights has them
/// lit again from this show's.
fn run_pass_lit<P: Pass>(
    c: &mut Compiled,
    input: &P::Input<'_>,
    progress: &crate::progress::Progress,
    cached: &Cached<'_>,
    extra: &[u8],
    relight: impl FnOnce(&mut P::Output),
) -> Option<P::Output>
where
    P::Output: serde::Serialize + serde::de::DeserializeOwned,
{
    // A run told to stop runs no further pass.
    if progress.is_cancelled() {
        return None;
    }
    if let Some(show) = &cached.show {
        if let Some(mut o) = cached.cache.load::<P::Output>(show, P::STAGE, extra) {
            if let Some(v) = o.value.as_mut() {
                relight(v);
            }
            return absorb(c, P::STAGE, o);
        }
    }
    let o = P::run(input, progress);
    // A run told to stop may have stopped short: never kept, nor taken
    // (the stage did not run to its end).
    if progress.is_cancelled() {
        return None;
    }
    note_peak(c, &o);
    if let Some(show) = &cached.show {
        cached.cache.store(show, P::STAGE, extra, &o);
    }
    absorb(c, P::STAGE, o)
}

/// The goals pass through the cache: its whole result when kept (lit
/// again for this show), else the pass run from the longest prefix of the
/// frame loop kept for a show whose frames before it read the same
/// ([`crate::goals::prefix_reads`]), keeping the result and, when the run
/// was not cancelled, the loop's state at every boundary it passed.
fn run_goals(
    c: &mut Compiled,
    ir: &crate::ir::Show,
    progress: &crate::progress::Progress,
    cached: &Cached<'_>,
) -> Option<crate::goals::Goals> {
    use crate::goals::{GoalsPass, Snapshot};
    let Some(show) = &cached.show else {
        return run_pass_lit::<GoalsPass>(c, ir, progress, cached, &[], |_| {});
    };
    if progress.is_cancelled() {
        return None;
    }
    if let Some(mut o) = cached.cache.load::<crate::goals::Goals>(show, Stage::Goals, &[]) {
        if let Some(g) = o.value.as_mut() {
            crate::goals::recolour(ir, g);
        }
        return absorb(c, Stage::Goals, o);
    }
    let (head, frames) = crate::goals::prefix_reads(ir);
    let keys = crate::cache::PrefixKey::all(Stage::Goals, &head, &frames, &crate::goals::prefix_boundaries(ir));
    let resume = keys
        .iter()
        .rev()
        .find_map(|k| cached.cache.load_prefix::<Snapshot>(k, |s| s.at() == k.at()).map(|s| (k.at(), s)));
    let from = resume.as_ref().map_or(0, |r| r.0);
    // The states the run passes, to keep once it has run to its end.
    let mut kept: Vec<Snapshot> = vec![];
    let outcome = crate::goals::generate_resumed(ir, progress, resume.map(|r| r.1), &mut |s| {
        if s.at() > from {
            kept.push(s.clone());
        }
    });
    let o = StageOutput::from(outcome).unless_cancelled(Stage::Goals, progress);
    if progress.is_cancelled() {
        return None;
    }
    note_peak(c, &o);
    for s in &kept {
        if let Some(k) = keys.iter().find(|k| k.at() == s.at()) {
            cached.cache.store_prefix(k, s);
        }
    }
    cached.cache.store(show, Stage::Goals, &[], &o);
    absorb(c, Stage::Goals, o)
}

/// Notes the peak memory as the pass that gave `o` ended, by the name of
/// its last timing.
fn note_peak<T>(c: &mut Compiled, o: &StageOutput<T>) {
    if let (Some(b), Some(last)) = (crate::budget::peak_memory(), o.timings.last()) {
        c.peaks.push((last.0, b));
    }
}

/// Takes a pass's output into `c`: its diagnostics and timings, and the
/// stage as run (and as the one that found the show not flyable, when its
/// output holds a flight error).
fn absorb<T>(c: &mut Compiled, stage: Stage, o: StageOutput<T>) -> Option<T> {
    c.stages.ran(stage);
    if o.diagnostics.has_flight_errors() {
        c.stages.found_unflyable(stage);
    }
    for (name, secs) in o.timings {
        c.timings.push((name, secs));
    }
    c.diags.extend(o.diagnostics);
    o.value
}

/// Why the stage after one that gave `value` cannot run, if it cannot:
/// the stage failed the show (its errors say so) or gave nothing without a
/// word (then `showc::stage::not_run` says so).
fn gate<T>(c: &mut Compiled, stage: Stage, value: Option<&T>) -> Option<Skip> {
    if value.is_some() {
        return None;
    }
    Some(c.stages.failed().map_or(Skip::NoResult { stage }, |failed| Skip::Failed { stage: failed }))
}

/// [`run_passes`], telling `progress` each stage as it starts and how far
/// it is (for a progress bar).
pub fn run_passes_observed(c: &mut Compiled, through: Stage, progress: &crate::progress::Progress) -> Passes {
    run_passes_cached(c, through, progress, &Cache::off())
}

/// [`run_passes_observed`] with a pass cache: a pass whose result `cache`
/// holds for this show is not run again ([`crate::cache`] says when).
pub fn run_passes_cached(
    c: &mut Compiled,
    through: Stage,
    progress: &crate::progress::Progress,
    cache: &Cache,
) -> Passes {
    let show = if cache.is_on() { c.ir.as_ref().and_then(ShowKey::of) } else { None };
    run_passes_keyed(c, through, progress, cache, show)
}

/// [`run_passes_cached`] with the show's key already made (`None`: the
/// cache is not used).
pub fn run_passes_keyed(
    c: &mut Compiled,
    through: Stage,
    progress: &crate::progress::Progress,
    cache: &Cache,
    show: Option<ShowKey>,
) -> Passes {
    let mut out = Passes::default();
    // No pass allocates before the estimate has admitted the show.
    let _ = estimate_work(c, through);
    // The first reason a stage cannot run: every stage after it shares it.
    let mut stop: Option<Skip> = if c.diags.has_errors() || c.ir.is_none() && !c.library {
        Some(Skip::InputErrors)
    } else if c.ir.is_none() {
        Some(Skip::Library)
    } else {
        None
    };
    let Some(ir) = c.ir.take() else {
        settle_skipped(c, through, stop.as_ref());
        return out;
    };
    let wanted = |s: Stage| s <= through;
    let cached = Cached { cache, show };
    // The close hand-overs' warnings: their place in `c.diags` and pair.
    let mut close: Vec<(usize, [usize; 2])> = vec![];
    if stop.is_none() && wanted(Stage::Goals) {
        progress.stage("goals and viewpoint (frames)", ir.timeline.frames.len() as u64);
        out.goals = run_goals(c, &ir, progress, &cached);
        if c.stages.has_run(Stage::Goals) {
            c.stages.ran(Stage::Viewpoint);
        }
        stop = gate(c, Stage::Goals, out.goals.as_ref());
        // Goals outside the site end the run here, before the trajectories
        // are planned: the verification would find them only after.
        if let (None, true, Some(goals)) = (&stop, wanted(Stage::Assign), out.goals.as_ref()) {
            let off = crate::verify::goals_on_site(&ir, goals);
            if !off.is_empty() {
                for e in off {
                    c.diags.push_finding(e);
                }
                c.stages.found_unflyable(Stage::Viewpoint);
                stop = Some(Skip::Failed { stage: Stage::Viewpoint });
            }
        }
    }
    if let (None, true, Some(goals)) = (&stop, wanted(Stage::Assign), out.goals.as_ref()) {
        progress.stage("assign", 0);
        // Goals that already break the separation (an error of the
        // goals pass) make every hand-over near them close: say it once.
        let input = crate::assign::Input { ir: &ir, goals, quiet_close: c.diags.has_flight_errors() };
        // Where each close hand-over's warning will sit, to say later
        // whether the verification resolved it.
        let first = c.diags.len();
        let quiet = [u8::from(input.quiet_close)];
        let relight = |a: &mut crate::assign::Assigned| crate::assign::recolour(&ir, goals, &mut a.plan);
        if let Some(a) = run_pass_lit::<crate::assign::AssignPass>(c, &input, progress, &cached, &quiet, relight) {
            close = a.close.iter().map(|&(k, pair)| (first + k, pair)).collect();
            out.plan = Some(a.plan);
        }
        stop = gate(c, Stage::Assign, out.plan.as_ref());
    }
    if let (None, true, Some(plan)) = (&stop, wanted(Stage::Spline), out.plan.as_ref()) {
        progress.stage("spline (vehicles)", plan.tracks.len() as u64);
        let input = crate::spline::Input { ir: &ir, plan };
        out.splines = run_pass::<crate::spline::SplinePass>(c, &input, progress, &cached, &[]);
        stop = gate(c, Stage::Spline, out.splines.as_ref());
    }
    // Verification proves what the trajectories do; a spline that failed
    // its limits is already reported, and its moves are not verified again.
    // Goals that break the separation (an error of the goals pass) are
    // reported where they are made, not again at every instant.
    if stop.is_none() && wanted(Stage::Verify) {
        if let Some(failed) = c.stages.failed() {
            stop = Some(Skip::Failed { stage: failed });
        } else if out
            .splines
            .as_ref()
            .is_some_and(|sp| sp.vehicles.iter().any(|v| v.status == crate::spline::Status::Failed))
        {
            stop = Some(Skip::Failed { stage: Stage::Spline });
        }
    }
    if let (None, true, Some(plan), Some(splines)) =
        (&stop, wanted(Stage::Verify), out.plan.as_ref(), out.splines.as_ref())
    {
        progress.stage("verify", 0);
        let input = crate::verify::Input { ir: &ir, plan, splines };
        let v = run_pass::<crate::verify::VerifyPass>(c, &input, progress, &cached, &[]);
        stop = gate(c, Stage::Verify, v.as_ref());
        if let Some(v) = v {
            if let Some(r) = v.repaired {
                out.splines = Some(r);
            }
            resolve_close(c, &close, &v.verified);
            out.verified = Some(v.verified);
        }
    }
    // The simulation flies only trajectories the verification passed.
    if stop.is_none() && wanted(Stage::Simulate) {
        if let Some(failed) = c.stages.failed() {
            stop = Some(Skip::Failed { stage: failed });
        }
    }
    if let (None, true, Some(plan), Some(splines)) =
        (&stop, wanted(Stage::Simulate), out.plan.as_ref(), out.splines.as_ref())
    {
        progress.stage("simulate (control steps)", 0);
        let input = crate::verify::Input { ir: &ir, plan, splines };
        out.simulated = run_pass::<crate::sim::SimulatePass>(c, &input, progress, &cached, &[]);
    }
    // The energy is a check of the plan: it runs wherever the simulation
    // did (whatever the simulation found), in its disturbed run's wind.
    if let (None, true, Some(plan), Some(splines)) =
        (&stop, wanted(Stage::Energy), out.plan.as_ref(), out.splines.as_ref())
    {
        if out.simulated.is_some() {
            progress.stage("energy (vehicles)", 0);
            let wind = Some(crate::sim::disturbed_conditions(&ir.simulation.disturbances).0);
            let input = crate::energy::Input { ir: &ir, plan, splines, wind };
            out.energy = run_pass::<crate::energy::EnergyPass>(c, &input, progress, &cached, &[1]);
        } else {
            stop = gate(c, Stage::Simulate, out.simulated.as_ref());
        }
    }
    c.ir = Some(ir);
    // Cancelled: the stage running then and every one after it.
    if progress.is_cancelled() && stop != Some(Skip::InputErrors) {
        stop = Some(Skip::Cancelled);
    }
    settle_skipped(c, through, stop.as_ref());
    settle_passed(c, &out);
    out
}

/// A close hand-over is resolved when the verification, after the repair,
/// finds no pair too close at any instant: its warning says so, with the
/// pair's distance after the repair where the repair worked on it, else
/// the fleet's closest approach (a bound for every pair).
fn resolve_close(c: &mut Compiled, close: &[(usize, [usize; 2])], v: &crate::verify::Verified) {
    let separated =
        !v.verification.violations.iter().any(|x| {
            matches!(x.check, crate::verify::fleet::Check::Separation | crate::verify::fleet::Check::Clearance)
        });
    let Some(closest) = v.verification.figures.get(crate::verify::Check::Separation) else { return };
    if !separated {
        return;
    }
    let num = |x: f64| crate::text::fmt_num((x * 1000.0).round() / 1000.0);
    for &(index, [a, b]) in close {
        let pair = v.repair.pairs.iter().find(|p| p.vehicles == [a.min(b), a.max(b)] && p.repaired);
        let note = match pair {
            Some(p) => format!(
                "resolved: repaired and verified: vehicles {a} and {b} now keep at least {} m apart (the fleet at least {} m, at every instant)",
                num(p.after_m),
                num(closest.value)
            ),
            None => format!(
                "resolved: verified: every pair keeps at least {} m apart at every instant, these two included",
                num(closest.value)
            ),
        };
        c.diags.resolve(index, note);
    }
}

/// Records every stage not run, with why; a stage that gave no result
/// without a word is `showc::stage::not_run`.
fn settle_skipped(c: &mut Compiled, through: Stage, stop: Option<&Skip>) {
    let mut said = false;
    for s in Stage::passes() {
        if c.stages.has_run(s) {
            continue;
        }
        let why = if s > through { Skip::NotRequested } else { stop.cloned().unwrap_or(Skip::NoResult { stage: s }) };
        if let Skip::NoResult { .. } = why {
            if !said {
                c.diags.push_finding(StageError::NotRun { stage: s, reason: why.reason() });
                said = true;
            }
        }
        c.stages.skipped(s, why);
    }
}

/// A check that ran and found the show failing has said so in an error;
/// where it did not (a fault), `showc::stage::not_passed` says it.
fn settle_passed(c: &mut Compiled, out: &Passes) {
    if c.diags.has_errors() {
        return;
    }
    if out.verified.as_ref().is_some_and(|v| !v.verification.passed()) {
        c.diags.push_finding(StageError::NotPassed { stage: Stage::Verify });
    }
    if let Some(o) = out.simulated.as_ref() {
        if !crate::sim::passes(&o.nominal, &o.thresholds) || !crate::sim::passes(&o.disturbed, &o.thresholds) {
            c.diags.push_finding(StageError::NotPassed { stage: Stage::Simulate });
        }
    }
    if out.energy.as_ref().is_some_and(|e| !e.passed()) {
        c.diags.push_finding(StageError::NotPassed { stage: Stage::Energy });
    }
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
            let mut stages = Record::default();
            stages.skipped(Stage::Parse, Skip::InputErrors);
            stages.skipped(Stage::Lower, Skip::InputErrors);
            return Compiled::stopped(SourceMap::new(), diags, stages);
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

/// The parsed modules of a compilation (see [`compile_keeping`]).
#[derive(Debug, Default)]
pub struct Modules {
    /// Every module: the main file and all it imports.
    pub list: Vec<lower::program::Module>,
    /// The main file's place in `list`.
    pub main: usize,
}

/// Lowers a show given as bytes (`dir`: where relative imports start).
#[must_use]
pub fn compile_bytes(name: &str, bytes: &[u8], dir: Option<PathBuf>) -> Compiled {
    compile_keeping(name, bytes, dir, None).0
}

/// [`compile_bytes`], reading mesh, drawing and audio files through `kept`
/// (see [`lower::FileCache`]), and giving the parsed modules too (the
/// language server answers from their trees; `Compiled::sources` holds
/// their text).
#[must_use]
pub fn compile_keeping(
    name: &str,
    bytes: &[u8],
    dir: Option<PathBuf>,
    kept: Option<Arc<lower::FileCache>>,
) -> (Compiled, Modules) {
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
            let mut stages = Record::default();
            stages.ran(Stage::Parse);
            stages.skipped(Stage::Lower, Skip::InputErrors);
            return (Compiled::stopped(map, diags, stages), Modules::default());
        }
    };
    let (mut prog, mut diags) = lower::load(name, text, dir);
    let parse_time = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let has_show = prog.modules[prog.main].ast.items.iter().any(|i| matches!(i, syntax::ast::Item::Show(_)));
    let mut ir = None;
    let mut shape_files = vec![];
    let mut stages = Record::default();
    stages.ran(Stage::Parse);
    stages.skipped(Stage::Lower, Skip::InputErrors);
    if !diags.has_errors() {
        stages.ran(Stage::Lower);
        if has_show {
            let (out, d, named) = lower::lower_keeping(&prog, kept);
            ir = out;
            shape_files = named;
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
    let modules = Modules { list: std::mem::take(&mut prog.modules), main: prog.main };
    let compiled = Compiled {
        sources: Arc::new(prog.sources),
        ir,
        shape_files,
        library: !has_show,
        diags,
        timings: vec![("parse", parse_time), ("lower", lower_time)],
        peaks: vec![],
        stages,
        max_memory: None,
        estimate: None,
    };
    (compiled, modules)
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
    let fail = |diags: Diagnostics, sources: SourceMap| Box::new(Compiled::stopped(sources, diags, Record::default()));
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

#[cfg(test)]
mod tests {
    use super::{Compiled, settle_passed, settle_skipped};
    use crate::stage::{Skip, Stage};

    fn lowered() -> Compiled {
        let text = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\nshow \"s\" {\n    fleet 2 × paper_quadrotor\n    at 0 s {\n        sphere(radius: 2 m) at (0 m, 0 m, 10 m)\n    }\n}\n";
        let c = super::compile_bytes("s.show", text.as_bytes(), None);
        assert!(c.ir.is_some() && !c.diags.has_errors(), "{:?}", c.diags);
        c
    }

    #[test]
    fn a_pass_that_gives_nothing_without_a_word_is_an_error_never_a_pass() {
        // The goals ran and gave nothing, and nothing said why: every stage
        // after it is skipped and the run fails with showc::stage::not_run.
        let mut c = lowered();
        c.stages.ran(Stage::Goals);
        c.stages.ran(Stage::Viewpoint);
        settle_skipped(&mut c, Stage::LAST, Some(&Skip::NoResult { stage: Stage::Goals }));
        assert_eq!(c.diags.codes(), ["showc::stage::not_run"]);
        assert!(c.diags.has_flight_errors());
        assert_eq!(c.stages.skipped_list().len(), 5);
        assert!(!c.stages.complete());
    }

    #[test]
    fn stages_after_the_requested_one_are_not_requested_and_not_an_error() {
        let mut c = lowered();
        settle_skipped(&mut c, Stage::Lower, None);
        assert!(c.diags.is_empty());
        assert!(c.stages.skipped_list().iter().all(|(_, why)| *why == Skip::NotRequested));
        assert_eq!(c.stages.run(), [Stage::Parse, Stage::Lower]);
    }

    #[test]
    fn run_passes_itself_refuses_a_show_over_the_memory_budget() {
        // A library caller that only calls run_passes gets the guard: with
        // the knob at 1 kB, the refusal and no pass run.
        let mut c = lowered();
        c.max_memory = Some(1000);
        let passes = super::run_passes(&mut c, Stage::LAST);
        assert_eq!(c.diags.codes(), ["showc::budget::memory"]);
        assert!(c.diags.has_input_errors());
        assert!(passes.goals.is_none());
        assert_eq!(c.stages.run(), [Stage::Parse, Stage::Lower]);
        assert!(c.estimate.as_ref().is_some_and(|e| e.memory_bytes > 1000.0));
        // Without the knob, the machine's memory: a show that needs far
        // more than any machine has is refused all the same.
        let text = "import std::vehicles::show_drone\nimport std::shapes::sphere\nshow \"s\" {\n    fleet 100000 × show_drone\n    at 0 s hold 24 h {\n        sphere(radius: 300 m) at (0 m, 0 m, 400 m)\n    }\n}\n";
        let mut c = super::compile_bytes("s.show", text.as_bytes(), None);
        assert!(c.ir.is_some() && !c.diags.has_errors(), "{:?}", c.diags);
        let passes = super::run_passes(&mut c, Stage::LAST);
        assert_eq!(c.diags.codes(), ["showc::budget::memory"]);
        assert!(passes.goals.is_none() && !c.stages.has_run(Stage::Goals));
    }

    #[test]
    fn the_estimate_is_made_once_and_a_short_show_is_not_warned() {
        let mut c = lowered();
        let first = super::estimate_work(&mut c, Stage::LAST).cloned();
        assert!(first.is_some());
        let _ = super::run_passes(&mut c, Stage::LAST);
        assert_eq!(c.estimate, first, "run_passes kept the estimate it was given");
        assert!(!c.diags.codes().iter().any(|d| d.starts_with("showc::budget::")), "{:?}", c.diags);
    }

    #[test]
    fn a_complete_run_that_passed_adds_nothing() {
        let mut c = lowered();
        let passes = super::run_passes(&mut c, Stage::LAST);
        assert!(c.stages.complete(), "{:?}", c.stages);
        assert!(!c.diags.has_errors(), "{:?}", c.diags);
        settle_passed(&mut c, &passes);
        assert!(!c.diags.has_errors());
    }
}
