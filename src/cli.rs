//! The command line: `showc build | check | fmt | completions`, with the
//! global flags of the contract. Maps results to exit codes: 0 ok, 1 the
//! show fails a check, 2 the input is not understood or the usage is wrong,
//! 130 / 143 interrupted by SIGINT / SIGTERM.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, CommandFactory, Parser, Subcommand, ValueEnum};

use crate::diag::{self, Diagnostics, Format};
use crate::driver::{self, Compiled, DriverError};
use crate::output::OutputError;
use crate::output::{self, Outputs};
use crate::report;
use crate::stage::{Skip, Stage};

/// Exit code: the show is flyable and passes every check.
pub const EXIT_OK: u8 = 0;
/// Exit code: the show is understood but fails a check.
pub const EXIT_FAIL: u8 = 1;
/// Exit code: the input is not understood, or the usage is wrong.
pub const EXIT_INPUT: u8 = 2;
pub use crate::interrupt::{EXIT_SIGINT, EXIT_SIGTERM};

/// Errors of the command line's use: what clap cannot check by itself. The
/// command line joins them with the pipeline's ([`DriverError`]) and the
/// outputs' ([`OutputError`]).
#[derive(Debug, thiserror::Error, miette::Diagnostic)]
pub enum UsageError {
    /// What clap refused (an unknown flag, a missing or bad argument), as
    /// one JSON diagnostic.
    #[error("{message}")]
    #[diagnostic(code(showc::usage::args))]
    Args {
        /// Clap's first line.
        message: String,
        /// The rest: usage and tips.
        #[help]
        help: Option<String>,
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

/// showc: a compiler for drone light shows.
#[derive(Parser, Debug)]
#[command(name = "showc", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    #[command(flatten)]
    global: Global,
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Debug, Clone)]
struct Global {
    /// How diagnostics are printed on stderr.
    #[arg(long, value_enum, global = true, default_value_t = OutFormat::Human)]
    format: OutFormat,
    /// Worker threads (default: all cores).
    #[arg(long, global = true, value_parser = clap::value_parser!(u16).range(1..=1024))]
    threads: Option<u16>,
    /// Print only diagnostics.
    #[arg(long, short, global = true)]
    quiet: bool,
    /// Print per-stage timings.
    #[arg(long, short, global = true, conflicts_with = "quiet")]
    verbose: bool,
    /// Refuse a show whose estimated memory is more than SIZE (e.g. 4GB;
    /// default: the machine's memory).
    #[arg(long, global = true, value_name = "SIZE", value_parser = crate::budget::parse_size)]
    max_memory: Option<u64>,
    /// Run every pass, reading and keeping nothing in the pass cache (the
    /// user's cache folder; `SHOWC_CACHE=off` does the same).
    #[arg(long, global = true)]
    no_cache: bool,
    /// Whether a build's own lines (its diagnostics, progress and
    /// messages) are held back: `watch` prints its own, when they change.
    #[arg(skip)]
    hush: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum OutFormat {
    Human,
    Json,
}

/// What `build` and `watch` both take: the show, where its outputs go,
/// what they are, and the simulation's flags.
#[derive(Args, Debug)]
struct BuildArgs {
    /// The show file.
    file: PathBuf,
    /// Output folder (default: build/<file stem>/).
    #[arg(short, long)]
    out: Option<PathBuf>,
    /// What to write, comma-separated: ir, goals, assignment, splines, tables, skybrush-csv, skyc, report, preview (watch always writes preview).
    // The list is said here, not by clap (whose per-item help would
    // turn `--help` into its long layout); `Emit::DEFAULT` is this
    // default, which a test holds.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "skyc,report,preview", hide_possible_values = true)]
    emit: Vec<Emit>,
    /// Also write the samples into trajectories.json (with `--emit tables`).
    #[arg(long)]
    table_samples: bool,
    /// Write show.skyc (and skybrush-csv.zip) even when the show fails a check.
    #[arg(long)]
    allow_unsafe: bool,
    #[command(flatten)]
    sim: SimArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compile a show and write its outputs.
    Build {
        #[command(flatten)]
        args: BuildArgs,
    },
    /// Build a show, rebuild it on every change, and serve its preview with live reload.
    Watch {
        #[command(flatten)]
        args: BuildArgs,
        /// The port to serve on (0: a free one).
        #[arg(long, default_value_t = crate::watch::DEFAULT_PORT)]
        port: u16,
        /// The address to serve on (default: 127.0.0.1, this machine only).
        #[arg(long, value_name = "ADDR")]
        bind: Option<String>,
    },
    /// Compile and check a show without writing its outputs (what a show's CI runs).
    Check {
        /// The show file (or a library file).
        file: PathBuf,
        /// Write the report (JSON) here; `-` for stdout.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Write a JUnit XML file with one test case per check.
        #[arg(long)]
        junit: Option<PathBuf>,
        /// Write the diagnostics as SARIF 2.1.0.
        #[arg(long)]
        sarif: Option<PathBuf>,
        #[command(flatten)]
        sim: SimArgs,
    },
    /// Verify a Skybrush show (.skyc) designed anywhere: every limit for every instant.
    Verify {
        /// The .skyc file.
        file: PathBuf,
        /// Output folder for report.json, report.html and preview.html (default: build/<file stem>/).
        #[arg(short, long)]
        out: Option<PathBuf>,
        /// Also write the report (JSON) here; `-` for stdout.
        #[arg(long)]
        report: Option<PathBuf>,
        /// The vehicle model (from std::vehicles) for its volume and any limit the file does not give.
        #[arg(long, default_value = "show_drone")]
        vehicle: String,
        /// Smallest centre distance, e.g. `2m` (replaces the file's minDistance).
        #[arg(long, value_parser = length_arg, help_heading = "Limits")]
        min_distance: Option<f64>,
        /// Largest horizontal speed, e.g. `8m/s` (replaces maxVelocityXY).
        #[arg(long, value_parser = speed_arg, help_heading = "Limits")]
        max_speed: Option<f64>,
        /// Largest climb rate (replaces maxVelocityZUp).
        #[arg(long, value_parser = speed_arg, help_heading = "Limits")]
        max_climb: Option<f64>,
        /// Largest descent rate (replaces maxVelocityZ).
        #[arg(long, value_parser = speed_arg, help_heading = "Limits")]
        max_descent: Option<f64>,
        /// Largest acceleration, e.g. `4m/s²` (replaces maxAccelerationXY and Z).
        #[arg(long, value_parser = accel_arg, help_heading = "Limits")]
        max_accel: Option<f64>,
        /// Highest altitude, e.g. `120m` (replaces maxAltitude).
        #[arg(long, value_parser = altitude_arg, help_heading = "Limits")]
        max_altitude: Option<f64>,
    },
    /// Format a show file canonically, keeping every comment.
    Fmt {
        /// The file.
        file: PathBuf,
        /// Do not write; exit 1 if the file is not formatted.
        #[arg(long)]
        check: bool,
    },
    /// Estimate a track's tempo and first downbeat; print the `tempo` line a show pastes.
    Beats {
        /// The audio file (MP3, WAV, FLAC or Ogg Vorbis).
        file: PathBuf,
    },
    /// Serve the show language to an editor (the Language Server Protocol, over stdio).
    Lsp {
        /// Accepted for the clients that pass it: stdio is the only transport.
        #[arg(long)]
        stdio: bool,
    },
    /// Print a shell completion script.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

/// The disturbances of the disturbed simulation run, from the command line
/// (each replaces the show's own setting).
#[derive(Args, Debug, Clone, Default)]
struct SimArgs {
    /// Steady wind, e.g. `5m/s` or `18km/h`.
    #[arg(long, value_parser = speed_arg, help_heading = "Simulation")]
    wind: Option<f64>,
    /// Where the wind blows from, e.g. `90deg` (counter-clockwise from +X).
    #[arg(long, value_parser = angle_arg, help_heading = "Simulation")]
    wind_from: Option<f64>,
    /// Turbulence (Dryden, MIL-F-8785C).
    #[arg(long, value_enum, help_heading = "Simulation")]
    turbulence: Option<TurbulenceArg>,
    /// Position-sensing noise (standard deviation per axis), e.g. `5cm`.
    #[arg(long, value_parser = length_arg, help_heading = "Simulation")]
    noise: Option<f64>,
    /// A vehicle that fails: VEHICLE@TIME[:hover|drop] in flight time, e.g. `3@20s:drop`; repeatable.
    #[arg(long, value_parser = failure_arg, help_heading = "Simulation")]
    fail: Vec<crate::ir::Failure>,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum TurbulenceArg {
    None,
    Light,
    Moderate,
    Severe,
}

/// A number with a unit of dimension `dim`, in SI.
fn quantity(text: &str, dim: crate::units::Dim, example: &str) -> Result<f64, String> {
    let t = text.trim();
    let split =
        t.find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+' || c == 'e')).unwrap_or(t.len());
    // `e` only inside a number (5e-1m), not as a unit's first letter.
    let (num, unit) = t.split_at(split);
    let value: f64 = num.parse().map_err(|_| format!("`{text}` is not a number with a unit, such as `{example}`"))?;
    let (scale, d) = crate::units::parse_unit(unit.trim()).map_err(|e| match e {
        crate::units::UnitError::Unknown { name, suggestion: Some(s), .. } => {
            format!("`{text}`: unknown unit `{name}` (did you mean `{s}`?)")
        }
        crate::units::UnitError::Unknown { name, .. } => format!("`{text}`: unknown unit `{name}`"),
        crate::units::UnitError::BadPower { term } => format!("`{text}`: bad exponent in `{term}`"),
    })?;
    if d != dim {
        return Err(format!("`{text}` is {}, not {} (for example `{example}`)", d.describe(), dim.describe()));
    }
    let v = value * scale;
    if !v.is_finite() || v < 0.0 && dim != crate::units::Dim::ANGLE {
        return Err(format!("`{text}` must be a non-negative finite value"));
    }
    Ok(v)
}

fn speed_arg(text: &str) -> Result<f64, String> {
    quantity(text, crate::units::Dim::SPEED, "5m/s").and_then(|v| {
        if v <= 40.0 { Ok(v) } else { Err(format!("`{text}`: at most 40 m/s (a storm; no show flies in it)")) }
    })
}

fn accel_arg(text: &str) -> Result<f64, String> {
    quantity(text, crate::units::Dim::SPEED.per(crate::units::Dim::TIME), "4m/s²")
        .and_then(|v| if v > 0.0 && v <= 100.0 { Ok(v) } else { Err(format!("`{text}`: between 0 and 100 m/s²")) })
}

fn altitude_arg(text: &str) -> Result<f64, String> {
    quantity(text, crate::units::Dim::LENGTH, "120m")
        .and_then(|v| if v > 0.0 && v <= 10_000.0 { Ok(v) } else { Err(format!("`{text}`: between 0 and 10 km")) })
}

fn angle_arg(text: &str) -> Result<f64, String> {
    quantity(text, crate::units::Dim::ANGLE, "90deg")
}

fn length_arg(text: &str) -> Result<f64, String> {
    quantity(text, crate::units::Dim::LENGTH, "5cm")
        .and_then(|v| if v <= 10.0 { Ok(v) } else { Err(format!("`{text}`: at most 10 m")) })
}

fn failure_arg(text: &str) -> Result<crate::ir::Failure, String> {
    let bad = || format!("`{text}` is not VEHICLE@TIME[:hover|drop], such as `3@20s:drop`");
    let (vehicle, rest) = text.split_once('@').ok_or_else(bad)?;
    let (time, mode) = match rest.split_once(':') {
        Some((t, m)) => (t, m),
        None => (rest, "hover"),
    };
    let vehicle: usize = vehicle.trim().parse().map_err(|_| bad())?;
    let at = quantity(time, crate::units::Dim::TIME, "20s")?;
    let mode = match mode.trim() {
        "hover" => crate::ir::FailureMode::Hover,
        "drop" => crate::ir::FailureMode::Drop,
        _ => return Err(bad()),
    };
    Ok(crate::ir::Failure { vehicle, at, mode })
}

/// Puts the command line's disturbances into the show; a failing vehicle
/// the fleet does not have is a usage error.
fn apply_sim_args(c: &mut Compiled, a: &SimArgs) -> Result<(), UsageError> {
    let Some(ir) = c.ir.as_mut() else { return Ok(()) };
    let d = &mut ir.simulation.disturbances;
    if let Some(w) = a.wind {
        d.wind_speed = w;
    }
    if let Some(f) = a.wind_from {
        d.wind_from = f;
    }
    if let Some(t) = a.turbulence {
        d.turbulence = match t {
            TurbulenceArg::None => crate::ir::Turbulence::None,
            TurbulenceArg::Light => crate::ir::Turbulence::Light,
            TurbulenceArg::Moderate => crate::ir::Turbulence::Moderate,
            TurbulenceArg::Severe => crate::ir::Turbulence::Severe,
        };
    }
    if let Some(n) = a.noise {
        d.position_noise = n;
    }
    if !a.fail.is_empty() {
        let count = ir.fleet.count;
        if let Some(f) = a.fail.iter().find(|f| f.vehicle >= count) {
            return Err(UsageError::NoSuchVehicle { vehicle: f.vehicle, count });
        }
        d.failures.clone_from(&a.fail);
    }
    Ok(())
}

/// An `--emit` item: what a build writes. Written in this order, whatever
/// the order asked for; an item asked for twice is written once.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Emit {
    /// ir.ron: the lowered show.
    Ir,
    /// goals.json: the goal positions of every frame.
    Goals,
    /// assignment.json: the vehicles' tracks.
    Assignment,
    /// splines.json: the solved splines.
    Splines,
    /// trajectories.csv (samples), trajectories.json (exact segments) and skybrush-csv.zip.
    Tables,
    /// skybrush-csv.zip: one CSV per drone, Skybrush's CSV layout.
    SkybrushCsv,
    /// show.skyc: Skybrush's compiled show.
    Skyc,
    /// report.json and report.html.
    Report,
    /// preview.html: the show played in 3-D in a browser (written for a
    /// show that fails too: it is not flown).
    Preview,
}

impl Emit {
    /// What a build writes when `--emit` is not given.
    pub const DEFAULT: &'static [Emit] = &[Emit::Skyc, Emit::Report, Emit::Preview];

    /// The item's name on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Emit::Ir => "ir",
            Emit::Goals => "goals",
            Emit::Assignment => "assignment",
            Emit::Splines => "splines",
            Emit::Tables => "tables",
            Emit::SkybrushCsv => "skybrush-csv",
            Emit::Skyc => "skyc",
            Emit::Report => "report",
            Emit::Preview => "preview",
        }
    }

    /// The files it writes (`skyc`: one, or above 5,000 vehicles the
    /// parts `show.partKofN.skyc` instead).
    #[must_use]
    pub fn files(self) -> &'static [&'static str] {
        match self {
            Emit::Ir => &["ir.ron"],
            Emit::Goals => &["goals.json"],
            Emit::Assignment => &["assignment.json"],
            Emit::Splines => &["splines.json"],
            Emit::Tables => &["trajectories.csv", "trajectories.json", crate::skyc::csv::FILE],
            Emit::SkybrushCsv => &[crate::skyc::csv::FILE],
            Emit::Skyc => &["show.skyc"],
            Emit::Report => &["report.json", "report.html"],
            Emit::Preview => &["preview.html"],
        }
    }

    /// The last stage it needs: the pipeline runs as far as the last item
    /// asked for needs, and no further.
    #[must_use]
    pub fn stage(self) -> Stage {
        match self {
            Emit::Ir => Stage::Lower,
            Emit::Goals => Stage::Viewpoint,
            Emit::Assignment => Stage::Assign,
            Emit::Splines => Stage::Spline,
            // The tables, the .skyc file, the report and the preview are
            // of a checked show: they need every stage.
            Emit::Tables | Emit::SkybrushCsv | Emit::Skyc | Emit::Report | Emit::Preview => Stage::LAST,
        }
    }
}

/// clap's refusal of an `--emit` value, as the diagnostic
/// `showc::usage::emit` naming the item and listing the items; `None` for
/// any other usage error.
fn unknown_emit(e: &clap::Error) -> Option<UsageError> {
    use clap::error::{ContextKind, ContextValue};
    if e.kind() != clap::error::ErrorKind::InvalidValue {
        return None;
    }
    match e.get(ContextKind::InvalidArg) {
        Some(ContextValue::String(arg)) if arg.starts_with("--emit") => {}
        _ => return None,
    }
    let item = match e.get(ContextKind::InvalidValue) {
        Some(ContextValue::String(v)) => v.clone(),
        _ => String::new(),
    };
    let names: Vec<&str> = Emit::value_variants().iter().map(|i| i.name()).collect();
    Some(UsageError::UnknownEmit { item, help: Some(format!("the items are {}", names.join(", "))) })
}

/// Runs the command line; returns the exit code.
#[must_use]
pub fn run(args: Vec<std::ffi::OsString>) -> u8 {
    let json = wants_json(&args);
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            return match e.kind() {
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion => {
                    let _ = e.print();
                    EXIT_OK
                }
                _ if unknown_emit(&e).is_some() => {
                    if let Some(d) = unknown_emit(&e) {
                        print_with(if json { Format::Json } else { human() }, d);
                    }
                    EXIT_INPUT
                }
                _ if json => {
                    print_usage_json(&e);
                    EXIT_INPUT
                }
                _ => {
                    let _ = e.print();
                    EXIT_INPUT
                }
            };
        }
    };
    if let Some(n) = cli.global.threads {
        // Fails only if a pool exists already (a second call in one process).
        let _ = rayon::ThreadPoolBuilder::new().num_threads(usize::from(n)).build_global();
    }
    let g = cli.global.clone();
    match cli.command {
        Command::Build { args: BuildArgs { file, out, emit, table_samples, allow_unsafe, sim } } => {
            let mut emit = emit;
            emit.sort_unstable();
            emit.dedup();
            build(&g, &file, out, &emit, Writes { allow_unsafe, table_samples }, &sim)
        }
        Command::Check { file, report, junit, sarif, sim } => {
            check(&g, &file, report.as_deref(), junit.as_deref(), sarif.as_deref(), &sim)
        }
        Command::Verify {
            file,
            out,
            report,
            vehicle,
            min_distance,
            max_speed,
            max_climb,
            max_descent,
            max_accel,
            max_altitude,
        } => {
            let o = crate::skyc::check::Overrides {
                min_distance,
                max_speed,
                max_climb,
                max_descent,
                max_accel,
                max_altitude,
            };
            verify_skyc(&g, &file, out, report.as_deref(), &vehicle, &o)
        }
        Command::Watch { args: BuildArgs { file, out, emit, table_samples, allow_unsafe, sim }, port, bind } => {
            let mut emit = emit;
            // The preview is what is served.
            emit.push(Emit::Preview);
            emit.sort_unstable();
            emit.dedup();
            let how = Writes { allow_unsafe, table_samples };
            watch(&g, &file, out, &emit, how, &sim, (bind.as_deref(), port))
        }
        Command::Fmt { file, check } => fmt(&g, &file, check),
        Command::Beats { file } => beats(&g, &file),
        Command::Lsp { stdio: _ } => {
            crate::lsp::run_stdio(crate::lsp::Options { no_cache: g.no_cache, max_memory: g.max_memory })
        }
        Command::Completions { shell } => {
            // Into a buffer first: the generator panics on a failed write
            // (a closed pipe), and a panic is never an answer.
            let mut cmd = Cli::command();
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut cmd, "showc", &mut script);
            if std::io::stdout().write_all(&script).is_ok() { EXIT_OK } else { EXIT_INPUT }
        }
    }
}

/// Whether the arguments ask for JSON diagnostics, read before they are
/// parsed so that a usage error is reported in the format asked for.
fn wants_json(args: &[std::ffi::OsString]) -> bool {
    let mut json = false;
    let mut it = args.iter().skip(1).map(|a| a.to_string_lossy());
    while let Some(a) = it.next() {
        if a == "--" {
            break;
        }
        if a == "--format" {
            json = it.next().is_some_and(|v| v == "json");
        } else if let Some(v) = a.strip_prefix("--format=") {
            json = v == "json";
        }
    }
    json
}

/// Prints clap's error as one JSON diagnostic: the first line is the
/// message, the rest (usage, tips) the help.
fn print_usage_json(e: &clap::Error) {
    let text = e.render().to_string();
    let mut lines = text.lines();
    let first = lines.next().unwrap_or_default();
    let message = first.strip_prefix("error: ").unwrap_or(first).trim().to_string();
    let rest: Vec<&str> = lines.map(str::trim).filter(|l| !l.is_empty()).collect();
    let help = (!rest.is_empty()).then(|| rest.join("\n"));
    let line = diag::render_json(&UsageError::Args { message, help }, &crate::source::SourceMap::new());
    let _ = writeln!(std::io::stderr(), "{line}");
}

fn format_of(g: &Global) -> Format {
    match g.format {
        OutFormat::Json => Format::Json,
        OutFormat::Human => human(),
    }
}

/// The human format, in colour on a terminal unless `NO_COLOR` is set.
fn human() -> Format {
    let colour = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    Format::Human { colour }
}

fn print_diags(g: &Global, c: &Compiled) {
    print_diags_from(g, c, 0);
}

/// The work estimate, made before the passes start (the driver's, with
/// `--max-memory`): said with `--verbose`, and a warning it gives (a long
/// run) printed at once, with the diagnostics before it, rather than after
/// the passes. Returns how many diagnostics are printed already.
fn admit(g: &Global, c: &mut Compiled, through: Stage) -> usize {
    c.max_memory = g.max_memory;
    let before = c.diags.len();
    say_estimate(g, driver::estimate_work(c, through), through);
    if c.diags.len() > before && !c.diags.has_errors() && !g.hush {
        let text = diag::render_from(&c.diags, &c.sources, format_of(g), 0);
        let _ = std::io::stderr().write_all(text.as_bytes());
        return c.diags.len();
    }
    0
}

/// Prints the diagnostics from the `from`-th on (those before it were
/// printed already), then the count of errors and warnings.
fn print_diags_from(g: &Global, c: &Compiled, from: usize) {
    if g.hush {
        return;
    }
    let text = diag::render_from(&c.diags, &c.sources, format_of(g), from);
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes());
    if g.format == OutFormat::Human && !g.quiet {
        let errors = c.diags.error_count();
        let warnings = c.diags.len() - errors;
        if errors > 0 {
            let _ = writeln!(
                err,
                "error: {errors} error{}{}",
                if errors == 1 { "" } else { "s" },
                if warnings > 0 {
                    format!(", {warnings} warning{}", if warnings == 1 { "" } else { "s" })
                } else {
                    String::new()
                }
            );
        }
    }
}

/// Prints diagnostics that have no compiled sources (usage, output folder).
fn print_plain(g: &Global, d: impl miette::Diagnostic + Send + Sync + 'static) {
    print_with(format_of(g), d);
}

/// [`print_plain`] in the format `f`.
fn print_with(f: Format, d: impl miette::Diagnostic + Send + Sync + 'static) {
    let mut diags = Diagnostics::default();
    diags.push(d);
    let sources = std::sync::Arc::new(crate::source::SourceMap::new());
    let _ = std::io::stderr().write_all(diag::render(&diags, &sources, f).as_bytes());
}

/// A line for people on stderr. Not with `--format json`, where stderr
/// holds only diagnostics, one JSON object a line; a failed write (a
/// closed stderr) is ignored, not a panic.
fn say(g: &Global, msg: &str) {
    if !g.quiet && !g.hush && g.format == OutFormat::Human {
        let _ = writeln!(std::io::stderr(), "{msg}");
    }
}

fn timings(g: &Global, c: &Compiled) {
    if g.verbose {
        for (stage, t) in &c.timings {
            // A pass's line ends with the peak memory as it ended.
            let peak = c.peaks.iter().find(|p| p.0 == *stage);
            #[allow(clippy::cast_precision_loss)]
            let peak = peak.map_or(String::new(), |p| format!("   peak {:>9.1} MB", p.1 as f64 / 1e6));
            say(g, &format!("  {stage:<10} {:>9.3} ms{peak}", t * 1000.0));
        }
        say_peak(g);
    }
}

/// Says which passes the cache gave and which ran (`--verbose`).
fn say_cache(g: &Global, cache: &crate::cache::Cache) {
    if g.verbose && cache.is_on() {
        let st = cache.stats();
        let names = |v: &[Stage]| {
            if v.is_empty() { "none".to_string() } else { v.iter().map(|s| s.name()).collect::<Vec<_>>().join(", ") }
        };
        if st.build {
            say(g, &format!("  cache      reused: {} and the files (the same build)", names(&st.hits)));
        } else {
            say(g, &format!("  cache      reused: {}; ran and kept: {}", names(&st.hits), names(&st.misses)));
        }
        if let Some(j) = st.resumed_at {
            say(g, &format!("  cache      goals resumed at frame {j}: the frames before it read back"));
        }
    }
}

/// Says the work estimate (`--verbose`): the memory, and the run time of
/// the passes through `through`, each pass's beside it.
fn say_estimate(g: &Global, e: Option<&crate::budget::Estimate>, through: Stage) {
    if let (true, Some(e)) = (g.verbose, e) {
        say(
            g,
            &format!(
                "  estimate   {} for {} vehicles × {:.0} flight frames; {:.3e} points sampled, {:.3e} control steps",
                crate::budget::fmt_bytes(e.memory_bytes),
                e.vehicles,
                e.flight_frames,
                e.points_sampled,
                e.sim_steps
            ),
        );
        let passes: Vec<String> = e
            .seconds
            .iter()
            .filter(|(s, _)| *s <= through)
            .map(|(s, t)| format!("{} {}", s.name(), crate::budget::fmt_duration(*t)))
            .collect();
        if !passes.is_empty() {
            say(
                g,
                &format!(
                    "  estimate   {} of passes on two cores ({})",
                    crate::budget::fmt_duration(e.seconds_through(through)),
                    passes.join(", ")
                ),
            );
        }
    }
}

/// Says the peak memory so far (`--verbose`).
fn say_peak(g: &Global) {
    if let Some(b) = crate::budget::peak_memory() {
        #[allow(clippy::cast_precision_loss)]
        say(g, &format!("  {:<10} {:>9.1} MB", "peak mem", b as f64 / 1e6));
    }
}

/// Says which stages ran; when the command stopped early on request, that
/// the show is not verified; and which stages did not run for another
/// reason, with the reason.
fn stages_note(g: &Global, c: &Compiled) {
    let run: Vec<&str> = c.stages.run().iter().map(|s| s.name()).collect();
    say(g, &format!("stages run: {}", run.join(", ")));
    for (why, stages) in c.stages.skipped_by_reason() {
        let names: Vec<&str> = stages.iter().map(|s| s.name()).collect();
        match why {
            Skip::Library => {}
            Skip::NotRequested => say(g, &format!("not verified: {} not requested", names.join(", "))),
            _ => say(g, &format!("not run: {} ({})", names.join(", "), why.reason())),
        }
    }
}

fn default_out(file: &Path) -> PathBuf {
    let stem = file.file_stem().map_or_else(|| "show".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("build").join(stem)
}

/// `verify`'s default folder: `build/<file stem>/`, except for a `.skyc`
/// inside a showc output folder (one holding `manifest.json`, as
/// `build/fig5/show.skyc` does), whose stem names no show: there
/// `build/<that folder's name>-verify/`, so that verifying each build's
/// `show.skyc` neither shares one `build/show/` nor replaces the build of a
/// show named `show`.
fn default_verify_out(file: &Path) -> PathBuf {
    let parent = file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if parent.join("manifest.json").is_file() {
        let folder =
            std::fs::canonicalize(parent).ok().and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()));
        if let Some(folder) = folder {
            return PathBuf::from("build").join(format!("{folder}-verify"));
        }
    }
    default_out(file)
}

/// How `build` writes what it writes: the flags beside `--emit`.
#[derive(Clone, Copy, Debug, Default)]
struct Writes {
    /// Write show.skyc and skybrush-csv.zip even when the show fails a check.
    allow_unsafe: bool,
    /// Put the samples into trajectories.json.
    table_samples: bool,
}

fn build(g: &Global, file: &Path, out: Option<PathBuf>, emit: &[Emit], how: Writes, sim: &SimArgs) -> u8 {
    let dir = out.unwrap_or_else(|| default_out(file));
    crate::interrupt::install(Some(&dir), g.format == OutFormat::Json);
    let progress = std::sync::Arc::new(crate::progress::Progress::default());
    let cache = pass_cache(g, Some(&dir), false);
    build_once(g, &Job { file, dir: &dir, emit, how, sim, cache: &cache, early: None }, &progress).code
}

/// What one build is asked to do: `build`'s arguments, and each of
/// `watch`'s rebuilds.
struct Job<'a> {
    file: &'a Path,
    dir: &'a Path,
    emit: &'a [Emit],
    how: Writes,
    sim: &'a SimArgs,
    /// The pass cache (one for all of `watch`'s rebuilds).
    cache: &'a crate::cache::Cache,
    /// Given `preview.html` as soon as it is made, before the other files
    /// (`watch` serves it at once).
    early: Option<&'a (dyn Fn(String) + Sync)>,
}

/// What one build gave.
struct Built {
    /// The compilation (its diagnostics, sources and inputs).
    compiled: Compiled,
    /// The diagnostics said outside the compilation (the output folder's,
    /// the command line's), in the order said.
    plain: Diagnostics,
    /// The exit code.
    code: u8,
    /// The files written, when the folder was committed.
    wrote: Option<Vec<String>>,
}

/// One build: compile, run the passes as far as `job.emit` needs, write the
/// folder; what `build` runs once and `watch` at each change. Prints as
/// `build` does (unless `g.hush`). When `progress` is cancelled (a newer
/// edit) before the folder is committed, nothing is written.
fn build_once(g: &Global, job: &Job<'_>, progress: &std::sync::Arc<crate::progress::Progress>) -> Built {
    let &Job { file, dir, emit, how, sim, cache, early } = job;
    let Writes { allow_unsafe, table_samples } = how;
    let dir = dir.to_path_buf();
    let t = Instant::now();
    let mut plain = Diagnostics::default();
    let mut c = driver::compile_file(file);
    driver::require_show(&mut c);
    // Before the passes: a folder that cannot be used fails at once.
    if let Err(e) = output::prepare(&dir, &c.inputs()) {
        fail(g, &mut plain, e);
        return Built { compiled: c, plain, code: EXIT_INPUT, wrote: None };
    }
    if let Err(e) = apply_sim_args(&mut c, sim) {
        fail(g, &mut plain, e);
        return Built { compiled: c, plain, code: EXIT_INPUT, wrote: None };
    }
    // As far as the last item needs (and no further).
    let through = emit.iter().map(|i| i.stage()).max().unwrap_or(Stage::Lower);
    let said = admit(g, &mut c, through);
    // The reporter runs through the passes and the writes, to the commit.
    let mut reporter = Reporter::with(g, progress.clone());
    // The one run of the passes (the cache counts this run's reads), or
    // none: the same build kept whole, whose files are copied below.
    let _ = cache.take_stats();
    let (first_diag, first_timing) = (c.diags.len(), c.timings.len());
    let show_key = if cache.is_on() { c.ir.as_ref().and_then(crate::cache::ShowKey::of) } else { None };
    let build_key = show_key
        .as_ref()
        .filter(|_| !c.diags.has_errors())
        .map(|k| crate::cache::build::BuildKey::of(k, &c.sources, &build_options(emit, how, through, c.max_memory)));
    let mut replay = build_key.as_ref().and_then(|k| cache.load_build(k));
    let reused = replay.is_some();
    let passes = if let Some(r) = replay.as_mut() {
        c.stages = std::mem::take(&mut r.stages);
        c.timings.extend(r.timings.iter().map(|&t| (t, 0.0)));
        c.diags.extend(std::mem::take(&mut r.diags));
        driver::Passes::default()
    } else {
        driver::run_passes_keyed(&mut c, through, reporter.progress(), cache, show_key)
    };
    reporter.suspend(|| {
        print_diags_from(g, &c, said);
        timings(g, &c);
        say_cache(g, cache);
    });
    if c.ir.is_none() || c.diags.has_input_errors() || progress.is_cancelled() {
        drop(reporter);
        return Built { compiled: c, plain, code: EXIT_INPUT, wrote: None };
    }
    let Some(ir) = c.ir.as_ref() else {
        return Built { compiled: c, plain, code: EXIT_INPUT, wrote: None };
    };
    let emitting = std::time::Instant::now();
    reporter.progress().stage("emit (files)", emit.len() as u64);
    // A write that fails: said, and the build stops with nothing replaced.
    macro_rules! stopped {
        ($e:expr) => {{
            reporter.stop();
            fail(g, &mut plain, $e);
            return Built { compiled: c, plain, code: EXIT_INPUT, wrote: None };
        }};
    }
    let mut outputs = match Outputs::new(&dir, &c.inputs()) {
        Ok(o) => o,
        Err(e) => stopped!(e),
    };
    macro_rules! written {
        ($e:expr) => {
            if let Err(e) = $e {
                stopped!(e);
            }
        };
    }
    // The files a flight controller could fly (show.skyc, skybrush-csv.zip)
    // withheld: the show fails a check and --allow-unsafe is not given.
    let unsafe_show = c.diags.has_flight_errors() && !allow_unsafe;
    let mut withheld: Vec<&str> = vec![];
    if let Some(r) = replay {
        withheld = r.withheld.iter().map(|w| crate::text::intern(w)).collect();
        written!(r.copy_each(|name, len, from| {
            outputs.add_with(name, |to| {
                let n = std::io::copy(from, to)?;
                if n == len { Ok(()) } else { Err(std::io::Error::other("the cache's copy of it ends early")) }
            })
        }));
    }
    // The preview first (where it is asked for): the page can show it while
    // the rest is written.
    let order = emit.iter().filter(|&&e| e == Emit::Preview).chain(emit.iter().filter(|&&e| e != Emit::Preview));
    for item in order.filter(|_| !reused) {
        reporter.progress().tick();
        // Each item's file and its text (none: not computed, and the
        // diagnostics say why).
        let (name, text): (&str, Option<Result<String, String>>) = match *item {
            Emit::Ir => ("ir.ron", Some(report::ir_ron(ir))),
            Emit::Goals => ("goals.json", passes.goals.as_ref().map(crate::goals::to_json)),
            Emit::Assignment => ("assignment.json", passes.plan.as_ref().map(|p| crate::assign::to_json(ir, p))),
            Emit::Splines => ("splines.json", passes.splines.as_ref().map(crate::spline::to_json)),
            Emit::Report => {
                let r = report::report(&c, &passes);
                written!(outputs.add("report.html", crate::html::report_html(&c, &passes, &r).as_bytes()));
                ("report.json", Some(Ok(report::to_json(&r))))
            }
            // Never withheld (it flies nothing); none without a plan.
            Emit::Preview => {
                let page = crate::preview::of_build(ir, &passes).map(|s| crate::preview::html(&s));
                if let (Some(show), Some(page)) = (early, &page) {
                    show(page.clone());
                }
                ("preview.html", page.map(Ok))
            }
            Emit::Tables | Emit::SkybrushCsv => {
                if let (Some(plan), Some(sp)) = (passes.plan.as_ref(), passes.splines.as_ref()) {
                    let rate = ir.output.table_rate;
                    if *item == Emit::Tables {
                        written!(outputs.add_with("trajectories.csv", |w| crate::tables::write_csv(w, plan, sp, rate)));
                        written!(outputs.add_with("trajectories.json", |w| crate::tables::write_json(
                            w,
                            plan,
                            sp,
                            rate,
                            table_samples
                        )));
                    }
                    // `tables,skybrush-csv`: the archive once.
                    let once = *item == Emit::SkybrushCsv || !emit.contains(&Emit::SkybrushCsv);
                    if once && unsafe_show {
                        withheld.push(crate::skyc::csv::FILE);
                    } else if once {
                        written!(
                            outputs
                                .add_with(crate::skyc::csv::FILE, |w| crate::skyc::csv::write_zip(w, plan, sp, rate))
                        );
                    }
                }
                continue;
            }
            Emit::Skyc => {
                match (passes.plan.as_ref(), passes.splines.as_ref()) {
                    (Some(plan), Some(sp)) if !unsafe_show => {
                        let count = sp.vehicles.len();
                        if count > crate::skyc::MAX_DRONES {
                            let parts = count.div_ceil(crate::skyc::MAX_DRONES);
                            reporter.suspend(|| {
                                fail(g, &mut plain, crate::skyc::Split { count, parts, max: crate::skyc::MAX_DRONES });
                            });
                        }
                        // Each part written as soon as it is made; a write
                        // that fails stops the build as any other.
                        let mut failed = None;
                        let made = crate::skyc::export_each(ir, plan, sp, &mut |name, bytes| {
                            outputs.add(name, &bytes).map_err(|e| {
                                let reason = e.to_string();
                                failed = Some(e);
                                reason
                            })
                        });
                        if let Some(e) = failed {
                            stopped!(e);
                        }
                        if let Err(reason) = made {
                            stopped!(OutputError::Write {
                                path: dir.join("show.skyc").to_string_lossy().into_owned(),
                                reason,
                            });
                        }
                    }
                    (Some(_), Some(_)) => withheld.insert(0, "show.skyc"),
                    _ => {}
                }
                continue;
            }
        };
        match text {
            Some(Ok(text)) => written!(outputs.add(name, text.as_bytes())),
            Some(Err(reason)) => {
                stopped!(OutputError::Write { path: dir.join(name).to_string_lossy().into_owned(), reason })
            }
            None => {}
        }
    }
    for (stage, secs) in &c.timings {
        outputs.timing(stage, *secs);
    }
    // Serialising every output; the writes that follow are not in it.
    let emit_seconds = emitting.elapsed().as_secs_f64();
    outputs.timing("emit", emit_seconds);
    outputs.timing("total", t.elapsed().as_secs_f64());
    if let Some(bytes) = crate::budget::peak_memory() {
        #[allow(clippy::cast_precision_loss)]
        outputs.timing("peak_memory_bytes", bytes as f64);
    }
    let names: Vec<String> = outputs.names().map(str::to_string).collect();
    // A newer edit: this build is not shown (its folder is dropped whole).
    if progress.is_cancelled() {
        drop(outputs);
        drop(reporter);
        return Built { compiled: c, plain, code: EXIT_INPUT, wrote: None };
    }
    reporter.progress().phase("emit: moving the folder into place");
    let committed = outputs.commit();
    reporter.stop();
    if g.verbose {
        say(g, &format!("  {:<10} {:>9.3} ms", "emit", emit_seconds * 1000.0));
        say_peak(g);
    }
    if let Err(e) = committed {
        fail(g, &mut plain, e);
        return Built { compiled: c, plain, code: EXIT_INPUT, wrote: None };
    }
    // The whole build kept, for the next of the same text; not one that
    // said more than its compilation holds (that would not be said again).
    if let (Some(key), false, true) = (&build_key, reused, plain.is_empty()) {
        let withheld: Vec<String> = withheld.iter().map(|w| (*w).to_string()).collect();
        let said = crate::cache::build::Said {
            diags: &c.diags,
            from: first_diag,
            stages: &c.stages,
            timings: c.timings[first_timing..].iter().map(|t| t.0).collect(),
            withheld: &withheld,
        };
        cache.store_build(key, &said, &dir, &names);
    }
    stages_note(g, &c);
    if !withheld.is_empty() {
        say(
            g,
            &format!(
                "{} not written: the show fails a check (write {} anyway with --allow-unsafe)",
                withheld.join(", "),
                if withheld.len() == 1 { "it" } else { "them" }
            ),
        );
    }
    let mut written = names;
    written.push("manifest.json".into());
    written.push("timings.json".into());
    say(g, &format!("wrote {} to {}", written.join(", "), dir.display()));
    let code = exit_code(&c);
    Built { compiled: c, plain, code, wrote: Some(written) }
}

/// The options that shape a build's files, as bytes for its key in the
/// cache (the sources and the IR are the rest of it).
fn build_options(emit: &[Emit], how: Writes, through: Stage, max_memory: Option<u64>) -> Vec<u8> {
    let items: Vec<String> = emit.iter().map(|e| format!("{e:?}")).collect();
    format!(
        "emit={};allow_unsafe={};table_samples={};through={};max_memory={max_memory:?}",
        items.join(","),
        how.allow_unsafe,
        how.table_samples,
        through.name()
    )
    .into_bytes()
}

/// `showc watch`: checks that the show can be read and the address served,
/// serves the output folder (see [`crate::watch`]), prints the URL on
/// stdout, and builds as `build` does at once and after every change,
/// printing the diagnostics when they change and a line a build. Runs
/// until SIGINT or SIGTERM ([`crate::interrupt`]: 130 / 143, the folder
/// whole).
fn watch(
    g: &Global,
    file: &Path,
    out: Option<PathBuf>,
    emit: &[Emit],
    how: Writes,
    sim: &SimArgs,
    (bind, port): (Option<&str>, u16),
) -> u8 {
    let dir = out.unwrap_or_else(|| default_out(file));
    crate::interrupt::install(Some(&dir), g.format == OutFormat::Json);
    crate::interrupt::watching();
    // The show is there to begin with (a later build may find it gone).
    if let Err(e) = std::fs::read(file) {
        print_plain(g, DriverError::Unreadable { path: file.to_string_lossy().into_owned(), reason: e.to_string() });
        return EXIT_INPUT;
    }
    let listener = match crate::watch::bind_address(bind).and_then(|ip| crate::watch::listen(ip, port)) {
        Ok(l) => l,
        Err(e) => {
            print_plain(g, e);
            return EXIT_INPUT;
        }
    };
    let addr = match listener.local_addr() {
        Ok(a) => a,
        Err(e) => {
            print_plain(g, crate::watch::WatchError::Listen { addr: format!("port {port}"), reason: e.to_string() });
            return EXIT_INPUT;
        }
    };
    if !addr.ip().is_loopback() {
        print_plain(g, crate::watch::WatchError::Exposed { addr: addr.to_string() });
    }
    let state = crate::watch::State::new(&dir);
    crate::watch::http::serve(listener, crate::watch::handler(&state));
    // The URL, on stdout whatever the format, for a person or a script.
    {
        let mut o = std::io::stdout().lock();
        let _ = writeln!(o, "showc watch: serving {} at {} (Ctrl-C stops)", dir.display(), crate::watch::url(addr));
        let _ = o.flush();
    }
    let mut hushed = g.clone();
    hushed.hush = true;
    let cache = pass_cache(g, Some(&dir), true);
    let early = |page: String| state.show_early(page);
    let job = Job { file, dir: &dir, emit, how, sim, cache: &cache, early: Some(&early) };
    let stop = std::sync::atomic::AtomicBool::new(false);
    crate::watch::run(
        &state,
        file,
        crate::watch::Timing::default(),
        &stop,
        |progress| watch_outcome(g, file, build_once(&hushed, &job, progress), &cache),
        |p| watch_report(g, &dir, p),
    );
    EXIT_OK
}

/// A build as the watch loop keeps it: its diagnostics (the compilation's,
/// then those said outside it) as JSON and as the terminal shows them.
fn watch_outcome(g: &Global, file: &Path, b: Built, cache: &crate::cache::Cache) -> crate::watch::Outcome {
    let c = &b.compiled;
    let none = std::sync::Arc::new(crate::source::SourceMap::new());
    let mut diagnostics: Vec<diag::JsonDiag> =
        c.diags.iter_with_suggestions().map(|(d, f)| diag::json_diag(d.as_ref(), f, &c.sources)).collect();
    diagnostics.extend(b.plain.iter_with_suggestions().map(|(d, f)| diag::json_diag(d.as_ref(), f, &none)));
    let mut rendered = diag::render(&c.diags, &c.sources, format_of(g));
    rendered.push_str(&diag::render(&b.plain, &none, format_of(g)));
    let mut inputs = c.inputs();
    if !inputs.iter().any(|p| p == file) {
        inputs.push(file.to_path_buf());
    }
    let used = cache.stats();
    crate::watch::Outcome {
        exit_code: b.code,
        diagnostics,
        rendered,
        preview: b.wrote.as_ref().is_some_and(|w| w.iter().any(|n| n == "preview.html")),
        inputs,
        reused: used.hits.iter().map(|s| s.name().to_string()).collect(),
        ran: used.misses.iter().map(|s| s.name().to_string()).collect(),
        copied: used.build,
    }
}

/// Says a published build: its diagnostics when they changed, then one line
/// (what changed, the build, how long, and what it gave).
fn watch_report(g: &Global, dir: &Path, p: &crate::watch::Published<'_>) {
    let o = p.outcome;
    // Diagnostics are printed with --quiet too, as by every command.
    if p.diagnostics_changed {
        let _ = std::io::stderr().write_all(o.rendered.as_bytes());
    }
    let errors = o.diagnostics.iter().filter(|d| d.severity == diag::Level::Error).count();
    let warnings = o.diagnostics.len() - errors;
    let count = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
    let said = match (errors, warnings) {
        (0, 0) => String::new(),
        (0, w) => format!(", {}", count(w, "warning")),
        (e, 0) => format!(", {}", count(e, "error")),
        (e, w) => format!(", {}, {}", count(e, "error"), count(w, "warning")),
    };
    let verdict = match o.exit_code {
        EXIT_OK => format!("ok{said}; wrote {}", dir.display()),
        EXIT_FAIL => format!("the show cannot be flown{said}; the preview shows why"),
        _ if p.preview > 0 => format!("not built{said}; the page keeps the preview of build {}", p.preview),
        _ => format!("not built{said}; no preview yet"),
    };
    let changed: Vec<String> = p.changed.iter().map(|f| f.display().to_string()).collect();
    let what = if changed.is_empty() { String::new() } else { format!("{} changed: ", changed.join(", ")) };
    say(g, &format!("{what}build {} in {:.2} s: {verdict}", p.build, p.seconds));
}

/// Says `e` (as [`print_plain`], unless `g.hush`) and keeps it in `plain`.
fn fail(g: &Global, plain: &mut Diagnostics, e: impl miette::Diagnostic + Send + Sync + 'static) {
    let from = plain.len();
    plain.push(e);
    if !g.hush {
        let sources = std::sync::Arc::new(crate::source::SourceMap::new());
        let text = diag::render_from(plain, &sources, format_of(g), from);
        let _ = std::io::stderr().write_all(text.as_bytes());
    }
}

/// The pass cache of a command ([`crate::cache`]): in the user's cache
/// folder unless `--no-cache` or `SHOWC_CACHE=off` says otherwise, or the
/// folder is unknown or would be inside the output folder `out` (never: an
/// output folder holds outputs only); in memory too when `memory` (`watch`,
/// which builds again and again in one process), and then only there when
/// the folder cannot be used.
fn pass_cache(g: &Global, out: Option<&Path>, memory: bool) -> crate::cache::Cache {
    use crate::cache::Cache;
    if g.no_cache || std::env::var("SHOWC_CACHE").is_ok_and(|v| v == "off" || v == "0") {
        return Cache::off();
    }
    let in_memory = || if memory { Cache::memory() } else { Cache::off() };
    let Some(dir) = Cache::default_dir() else { return in_memory() };
    let inside = |o: &Path| {
        let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        abs(&dir).starts_with(abs(o))
    };
    if out.is_some_and(inside) {
        return in_memory();
    }
    Cache::with_dir(dir, Cache::default_max(), memory)
}

/// Says how far a run is, on stderr, from a thread of its own, until it is
/// dropped: on a terminal (human format, no `--quiet`) a progress bar
/// redrawn every 100 ms — the stage, and for the stages that count (frames,
/// vehicles, control steps, files) how far it is; off a terminal (a CI
/// log) a [`crate::progress::Heartbeat`] line every 30 s
/// (`SHOWC_HEARTBEAT_SECONDS` sets another period), so that no run is
/// silent for long. Nothing with `--quiet` or `--format json`.
struct Reporter {
    progress: std::sync::Arc<crate::progress::Progress>,
    done: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// How it reports: `None` prints nothing.
    mode: Option<Mode>,
    /// When the run started, and the heartbeat's state: kept across a
    /// [`Reporter::suspend`], so that a pause does not restart the period.
    start: Instant,
    beat: std::sync::Arc<std::sync::Mutex<crate::progress::Heartbeat>>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Bar,
    Heartbeat,
}

impl Reporter {
    fn start(g: &Global) -> Reporter {
        Reporter::with(g, std::sync::Arc::new(crate::progress::Progress::default()))
    }

    /// [`Reporter::start`], saying how far `progress` is.
    fn with(g: &Global, progress: std::sync::Arc<crate::progress::Progress>) -> Reporter {
        let mode = if g.quiet || g.hush || g.format != OutFormat::Human {
            None
        } else if std::io::stderr().is_terminal() {
            Some(Mode::Bar)
        } else {
            Some(Mode::Heartbeat)
        };
        let asked = std::env::var("SHOWC_HEARTBEAT_SECONDS")
            .ok()
            .and_then(|s| s.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0 && *s < 1e6);
        // 0: a line as each stage starts, however short, beside the
        // default period's lines.
        let every_stage = asked == Some(0.0);
        let every = asked.filter(|s| *s > 0.0).map_or(crate::progress::HEARTBEAT, std::time::Duration::from_secs_f64);
        if every_stage && mode == Some(Mode::Heartbeat) {
            progress.record();
        }
        let mut r = Reporter {
            progress,
            done: std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
            thread: None,
            mode,
            start: Instant::now(),
            beat: std::sync::Arc::new(std::sync::Mutex::new(crate::progress::Heartbeat::new(every))),
        };
        r.resume();
        r
    }

    fn resume(&mut self) {
        self.done.store(false, std::sync::atomic::Ordering::Relaxed);
        let (progress, done, beat, start) = (self.progress.clone(), self.done.clone(), self.beat.clone(), self.start);
        self.thread = match self.mode {
            None => None,
            Some(Mode::Bar) => {
                std::thread::Builder::new().name("progress".into()).spawn(move || bar(&progress, &done)).ok()
            }
            Some(Mode::Heartbeat) => std::thread::Builder::new()
                .name("heartbeat".into())
                .spawn(move || heartbeat(&progress, &done, &beat, start))
                .ok(),
        };
    }

    fn stop(&mut self) {
        self.done.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }

    /// Runs `f` (which prints) with the bar cleared, then goes on.
    fn suspend<T>(&mut self, f: impl FnOnce() -> T) -> T {
        self.stop();
        let out = f();
        self.resume();
        out
    }

    fn progress(&self) -> &crate::progress::Progress {
        &self.progress
    }
}

impl Drop for Reporter {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The terminal's progress bar, until `done`.
fn bar(progress: &crate::progress::Progress, done: &std::sync::atomic::AtomicBool) {
    let bar = indicatif::ProgressBar::new_spinner();
    let counted =
        indicatif::ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} {elapsed} (eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> ");
    let uncounted = indicatif::ProgressStyle::with_template("{spinner} {msg} {elapsed}")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner());
    bar.set_style(uncounted.clone());
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    let mut was_counted = false;
    let mut last = (String::new(), 0);
    while !done.load(std::sync::atomic::Ordering::Relaxed) {
        let (stage, n, total) = progress.snapshot();
        let counts = total > 0;
        // A new count (a stage, or a run of one): its own clock.
        if (stage.as_str(), total) != (last.0.as_str(), last.1) {
            bar.reset();
            last = (stage.clone(), total);
        }
        if counts != was_counted {
            bar.set_style(if counts { counted.clone() } else { uncounted.clone() });
            was_counted = counts;
        }
        if counts {
            bar.set_length(total);
            bar.set_position(n.min(total));
        }
        bar.set_message(stage);
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    bar.finish_and_clear();
}

/// The heartbeat lines off a terminal, until `done`.
fn heartbeat(
    progress: &crate::progress::Progress,
    done: &std::sync::atomic::AtomicBool,
    beat: &std::sync::Mutex<crate::progress::Heartbeat>,
    start: Instant,
) {
    let started = || {
        for name in progress.take_started() {
            let _ = writeln!(std::io::stderr(), "{}", crate::progress::line(start.elapsed(), &name, 0, 0));
        }
    };
    while !done.load(std::sync::atomic::Ordering::Relaxed) {
        started();
        let line = beat.lock().ok().and_then(|mut b| b.poll(start.elapsed(), progress));
        if let Some(line) = line {
            let _ = writeln!(std::io::stderr(), "{line}");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    started();
}

/// 2 when the input is not understood, 1 when the show cannot be flown.
fn exit_code(c: &Compiled) -> u8 {
    if c.diags.has_input_errors() {
        EXIT_INPUT
    } else if c.diags.has_flight_errors() {
        EXIT_FAIL
    } else {
        EXIT_OK
    }
}

/// The vehicle model `name` of the standard library.
fn stdlib_vehicle(name: &str) -> Option<crate::ir::Vehicle> {
    if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') || name.is_empty() {
        return None;
    }
    let text = format!(
        "import std::vehicles::{name}\nimport std::shapes::sphere\nshow \"model\" {{\n    fleet 1 × {name}\n    at 0 s {{\n        sphere(radius: 1 m) at (0 m, 0 m, 10 m)\n    }}\n}}\n"
    );
    let c = driver::compile_bytes("model.show", text.as_bytes(), None);
    c.ir.map(|ir| ir.fleet.vehicle)
}

/// `showc verify`: checks and flies a .skyc file and writes report.json
/// and report.html into `out` (by default [`default_verify_out`]) by the
/// folder rule of [`output`], as `build` does; `--report` also writes the
/// JSON elsewhere (`-`: stdout).
fn verify_skyc(
    g: &Global,
    file: &Path,
    out: Option<PathBuf>,
    report_path: Option<&Path>,
    vehicle: &str,
    o: &crate::skyc::check::Overrides,
) -> u8 {
    let dir = out.unwrap_or_else(|| default_verify_out(file));
    crate::interrupt::install(Some(&dir), g.format == OutFormat::Json);
    let t = Instant::now();
    let name = file.to_string_lossy().into_owned();
    let bytes = match std::fs::read(file) {
        Ok(b) => b,
        Err(e) => {
            print_plain(g, DriverError::Unreadable { path: name, reason: e.to_string() });
            return EXIT_INPUT;
        }
    };
    // The file read is an input: a folder holding it is never used.
    let inputs = vec![file.to_path_buf()];
    if let Err(e) = output::prepare(&dir, &inputs) {
        print_plain(g, e);
        return EXIT_INPUT;
    }
    if let Some(p) = report_path.filter(|p| *p != Path::new("-")) {
        if let Err(e) = output::refuse_input(p, &inputs) {
            print_plain(g, e);
            return EXIT_INPUT;
        }
    }
    let Some(model) = stdlib_vehicle(vehicle) else {
        print_plain(g, UsageError::UnknownVehicle { name: vehicle.to_string() });
        return EXIT_INPUT;
    };
    let show = match crate::skyc::import::read(&name, &bytes) {
        Ok(s) => s,
        Err(e) => {
            print_plain(g, e);
            return EXIT_INPUT;
        }
    };
    for w in crate::skyc::import::warnings(&name, &show) {
        print_plain(g, w);
    }
    let checking = Instant::now();
    let checked = crate::skyc::check::check(&show, &model, o);
    let simulated = crate::skyc::check::simulate(&show, &model, &checked);
    let verify_seconds = checking.elapsed().as_secs_f64();
    let mut faults = crate::skyc::check::faults(&show, &checked);
    faults.extend(crate::skyc::check::sim_faults(&show, &simulated));
    let failed = !faults.is_empty();
    for f in faults {
        print_plain(g, f);
    }
    let th = &simulated.thresholds;
    let simulation = crate::sim::SimulationReport {
        disturbed: crate::sim::RunReport::of(&simulated.disturbed, th),
        nominal: crate::sim::RunReport::of(&simulated.nominal, th),
        passed: crate::sim::passes(&simulated.nominal, th),
        settings: None,
        thresholds: crate::sim::ThresholdsReport::of(th),
    };
    let r = crate::skyc::check::report(&name, &show, vehicle, &checked, simulation);
    let mut text = serde_json::to_string_pretty(&r).unwrap_or_default();
    text.push('\n');
    // The folder, whole or not at all; then the extra copy.
    let mut outputs = match Outputs::new(&dir, &inputs) {
        Ok(o) => o,
        Err(e) => {
            print_plain(g, e);
            return EXIT_INPUT;
        }
    };
    let preview = crate::preview::html(&crate::preview::of_skyc(&show, &checked.verification.violations, failed));
    for (file_name, bytes) in [
        ("report.json", text.as_bytes()),
        ("report.html", crate::html::verify_html(&r).as_bytes()),
        ("preview.html", preview.as_bytes()),
    ] {
        if let Err(e) = outputs.add(file_name, bytes) {
            print_plain(g, e);
            return EXIT_INPUT;
        }
    }
    outputs.timing("verify", verify_seconds);
    outputs.timing("total", t.elapsed().as_secs_f64());
    if let Err(e) = outputs.commit() {
        print_plain(g, e);
        return EXIT_INPUT;
    }
    if let Some(p) = report_path {
        if !write_out(g, p, text.as_bytes()) {
            return EXIT_INPUT;
        }
    }
    let closest = checked.closest.as_ref().map_or_else(|| "—".to_string(), |f| format!("{:.3} m", f.value));
    say(
        g,
        &format!(
            "{}: {} drones, {} violations, closest approach {closest} (limit {} m); simulated, tracking error p99 {:.3} m",
            name,
            show.drones.len(),
            checked.verification.violations.len(),
            checked.limits.separation,
            simulated.nominal.tracking.p99
        ),
    );
    if let Some(a) = &show.audio {
        say(
            g,
            &format!(
                "the preview plays {} ({}, {} s) from {} s, the file's startTime",
                a.name,
                a.format.name(),
                crate::text::fmt_num((a.duration * 10.0).round() / 10.0),
                crate::text::fmt_num(a.start)
            ),
        );
    }
    if g.verbose {
        say(g, &format!("  verify     {:>9.3} ms", verify_seconds * 1000.0));
    }
    say(g, &format!("wrote report.json, report.html, preview.html, manifest.json, timings.json to {}", dir.display()));
    if failed { EXIT_FAIL } else { EXIT_OK }
}

fn check(
    g: &Global,
    file: &Path,
    report_path: Option<&Path>,
    junit: Option<&Path>,
    sarif: Option<&Path>,
    sim: &SimArgs,
) -> u8 {
    crate::interrupt::install(None, g.format == OutFormat::Json);
    let mut c = driver::compile_file(file);
    if let Err(e) = apply_sim_args(&mut c, sim) {
        print_plain(g, e);
        return EXIT_INPUT;
    }
    let said = admit(g, &mut c, Stage::LAST);
    let reporter = Reporter::start(g);
    let cache = pass_cache(g, None, false);
    let passes = driver::run_passes_cached(&mut c, Stage::LAST, reporter.progress(), &cache);
    drop(reporter);
    print_diags_from(g, &c, said);
    timings(g, &c);
    say_cache(g, &cache);
    let code = exit_code(&c);
    // A file this run read (the show, an import, a mesh) is never
    // written over.
    let inputs = c.inputs();
    let write = |path: &Path, text: String| -> bool {
        if path != Path::new("-") {
            if let Err(e) = output::refuse_input(path, &inputs) {
                print_plain(g, e);
                return false;
            }
        }
        write_out(g, path, text.as_bytes())
    };
    if let Some(p) = report_path {
        if !write(p, report::report_json(&c, &passes)) {
            return EXIT_INPUT;
        }
    }
    if let Some(p) = junit {
        if !write(p, report::junit(&c, &passes, file)) {
            return EXIT_INPUT;
        }
    }
    if let Some(p) = sarif {
        if !write(p, report::sarif(&c)) {
            return EXIT_INPUT;
        }
    }
    if code != EXIT_OK && c.ir.is_some() {
        stages_note(g, &c);
    } else if code == EXIT_OK {
        if c.library {
            say(g, &format!("{}: library checked", file.display()));
        } else if let Some(ir) = &c.ir {
            say(
                g,
                &format!(
                    "{}: \"{}\" understood: {} vehicles, {} keyframes, {} goal frames",
                    file.display(),
                    ir.title,
                    ir.fleet.count,
                    ir.timeline.keyframes.len(),
                    ir.timeline.frames.len()
                ),
            );
            stages_note(g, &c);
        }
    }
    code
}

/// Writes one file a command was asked for, whole or not at all (see
/// [`output::write_file`]); `-` is stdout. A failure is said; returns
/// whether it was written.
fn write_out(g: &Global, path: &Path, bytes: &[u8]) -> bool {
    if path == Path::new("-") {
        let _ = std::io::stdout().write_all(bytes);
        return true;
    }
    match output::write_file(path, None, |w| w.write_all(bytes)) {
        Ok(()) => true,
        Err(e) => {
            print_plain(g, e);
            false
        }
    }
}

/// `showc beats FILE`: the tempo line on stdout (with `--format json`, one
/// object: the line, the tempo, the first downbeat, every beat found and
/// the track's length).
fn beats(g: &Global, file: &Path) -> u8 {
    let e = match crate::music::estimate_file(file) {
        Ok(e) => e,
        Err(err) => {
            print_plain(g, err);
            return EXIT_INPUT;
        }
    };
    let line = crate::music::tempo_line(&e);
    let text = if g.format == OutFormat::Json {
        let r4 = |x: f64| (x * 10_000.0).round() / 10_000.0;
        let v = serde_json::json!({
            "file": file.display().to_string(),
            "line": line,
            "tempo_bpm": r4(e.tempo_bpm),
            "downbeat_s": r4(e.first_beat_s.max(0.0)),
            "beats_s": e.beats_s.iter().map(|&b| r4(b)).collect::<Vec<_>>(),
            "duration_s": r4(e.duration_s),
        });
        format!("{v}\n")
    } else {
        say(
            g,
            &format!(
                "{} beats found in {} s; the meter is not estimated (4/4 unless the show says `meter`)",
                e.beats_s.len(),
                crate::text::fmt_num((e.duration_s * 10.0).round() / 10.0)
            ),
        );
        format!("{line}\n")
    };
    if std::io::stdout().write_all(text.as_bytes()).is_ok() { EXIT_OK } else { EXIT_INPUT }
}

fn fmt(g: &Global, file: &Path, check_only: bool) -> u8 {
    if !check_only {
        crate::interrupt::install(Some(file), g.format == OutFormat::Json);
    }
    let c = driver::compile_file_syntax(file);
    let (formatted, original) = match c {
        Ok(pair) => pair,
        Err(c) => {
            print_diags(g, &c);
            return EXIT_INPUT;
        }
    };
    if formatted == original {
        return EXIT_OK;
    }
    if check_only {
        say(g, &format!("{} is not formatted; run `showc fmt {}`", file.display(), file.display()));
        return EXIT_FAIL;
    }
    // Only the show given is rewritten, whole, and only if it still holds
    // what was formatted.
    match output::write_file(file, Some(original.as_bytes()), |w| w.write_all(formatted.as_bytes())) {
        Ok(()) => EXIT_OK,
        Err(e) => {
            print_plain(g, e);
            EXIT_INPUT
        }
    }
}

#[cfg(test)]
#[cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used))]
mod tests {
    use super::{Cli, Command, Emit};
    use clap::{CommandFactory, Parser, ValueEnum};

    fn emit_of(args: &[&str]) -> Vec<Emit> {
        match Cli::try_parse_from(args).unwrap().command {
            Command::Build { args } => args.emit,
            _ => unreachable!(),
        }
    }

    #[test]
    fn the_default_is_skyc_and_report() {
        assert_eq!(emit_of(&["showc", "build", "a.show"]), Emit::DEFAULT);
        assert_eq!(Emit::DEFAULT, [Emit::Skyc, Emit::Report, Emit::Preview]);
        assert_eq!(
            emit_of(&["showc", "build", "a.show", "--emit", "tables,skybrush-csv"]),
            [Emit::Tables, Emit::SkybrushCsv]
        );
    }

    #[test]
    fn the_help_lists_every_item_by_its_name() {
        let mut cmd = Cli::command();
        let build = cmd.find_subcommand_mut("build").unwrap();
        let emit = build.get_arguments().find(|a| a.get_id() == "emit").unwrap();
        let help = emit.get_help().unwrap().to_string();
        let names: Vec<&str> = Emit::value_variants().iter().map(|e| e.name()).collect();
        assert!(help.contains(&format!(": {} (", names.join(", "))), "{help}");
        for e in Emit::value_variants() {
            // The name clap parses is the name said.
            assert_eq!(e.to_possible_value().unwrap().get_name(), e.name());
            assert!(!e.files().is_empty());
        }
    }

    #[test]
    fn an_unknown_item_is_the_emit_usage_error() {
        let e = Cli::try_parse_from(["showc", "build", "a.show", "--emit", "ir,pictures"]).unwrap_err();
        let d = super::unknown_emit(&e).unwrap();
        assert!(d.to_string().contains("`pictures`"), "{d}");
        let other = Cli::try_parse_from(["showc", "build", "a.show", "--bogus"]).unwrap_err();
        assert!(super::unknown_emit(&other).is_none());
    }
}
