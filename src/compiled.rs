//! What a compilation is: the sources read, the IR, every diagnostic, the
//! timings and the record of the stages ([`Compiled`]), and the passes'
//! results ([`Passes`]). The driver makes them; the outputs (the report,
//! its page, the output folder) and the command line read them, so none of
//! those needs the driver.

use std::path::PathBuf;
use std::sync::Arc;

use crate::diag::Diagnostics;
use crate::ir;
use crate::source::SourceMap;
use crate::stage::Record;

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
    /// Each vehicle's battery along its trajectory (energy stage).
    pub energy: Option<crate::energy::Energy>,
}

/// What running the front end gave.
pub struct Compiled {
    /// Every source file read.
    pub sources: Arc<SourceMap>,
    /// The IR, if the show was understood.
    pub ir: Option<ir::Show>,
    /// Every mesh and drawing file lowering named, read or not (one that
    /// is missing leaves no IR, yet a rebuild waits for it).
    pub shape_files: Vec<PathBuf>,
    /// Whether the main file holds no show (a library).
    pub library: bool,
    /// All diagnostics.
    pub diags: Diagnostics,
    /// Seconds per stage, in order.
    pub timings: Vec<(&'static str, f64)>,
    /// The process's peak resident memory as each pass that ran ended,
    /// bytes, by the name of the pass's last line in [`Compiled::timings`],
    /// in order (Linux; none elsewhere, and none for a result read from the
    /// cache). The peak never falls, so the pass whose figure rises is the
    /// one that raised it.
    pub peaks: Vec<(&'static str, u64)>,
    /// Which stages ran, and why the others did not.
    pub stages: Record,
    /// The memory the passes may use, bytes (`--max-memory`); `None`: the
    /// machine's memory. [`crate::driver::run_passes`] refuses a show whose estimate is
    /// over it before the first pass.
    pub max_memory: Option<u64>,
    /// The work estimate the passes were admitted on ([`crate::driver::estimate_work`]),
    /// once made.
    pub estimate: Option<crate::budget::Estimate>,
}

impl Compiled {
    /// A compilation that stopped before it had an IR: what was read, what
    /// was said, and which stages ran.
    pub(crate) fn stopped(sources: SourceMap, diags: Diagnostics, stages: Record) -> Self {
        Compiled {
            sources: Arc::new(sources),
            ir: None,
            shape_files: vec![],
            library: false,
            diags,
            timings: vec![],
            peaks: vec![],
            stages,
            max_memory: None,
            estimate: None,
        }
    }
}

impl Compiled {
    /// The files the show reads: its source files (the standard library's
    /// are in the binary), its soundtrack, and the meshes and drawings its shapes name
    /// (those lowering named too, missing or not, even when it gave no
    /// IR). A folder holding one of them is never used for outputs, and
    /// `showc watch` rebuilds when one changes (or appears).
    #[must_use]
    pub fn inputs(&self) -> Vec<PathBuf> {
        fn assets(shape: &ir::Shape, out: &mut Vec<PathBuf>) {
            use crate::ir::Shape as S;
            match shape {
                S::Svg { path, .. } | S::Mesh { path, .. } => out.push(PathBuf::from(path)),
                S::Union(v) => v.iter().for_each(|s| assets(s, out)),
                S::Translate { shape, .. }
                | S::Rotate { shape, .. }
                | S::Scale { shape, .. }
                | S::Colour { shape, .. } => {
                    assets(shape, out);
                }
                S::Dark(shape) => assets(shape, out),
                _ => {}
            }
        }
        let mut out: Vec<PathBuf> =
            self.sources.files().map(|(_, f)| PathBuf::from(&f.name)).filter(|p| p.is_file()).collect();
        if let Some(ir) = &self.ir {
            for k in &ir.timeline.keyframes {
                k.actors.iter().for_each(|a| assets(&a.shape, &mut out));
            }
            if let Some(f) = ir.music.as_ref().and_then(|m| m.file.as_ref()) {
                out.push(PathBuf::from(&f.path));
            }
        }
        out.extend(self.shape_files.iter().cloned());
        out.sort();
        out.dedup();
        out
    }
}
