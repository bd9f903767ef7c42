//! The passes after a save: `showc check` of the saved text in a thread of
//! its own, with the pass cache (so that a save that changed one keyframe
//! runs only what it touched), cancelled by a newer edit. While it runs
//! the client shows its progress (`$/progress`, when it supports it) and
//! the document carries a hint that the passes' diagnostics are coming;
//! when it ends, its diagnostics join the front end's, as long as the text
//! is the one it checked.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::Sender;
use lsp_server::{Message, Notification};
use lsp_types::notification::Notification as _;
use lsp_types::{self as lt, Uri};

use super::analysis;
use super::text::{Doc, Encoding};
use crate::diag::JsonDiag;
use crate::progress::Progress;
use crate::stage::Stage;

/// How often a running check's progress is sent to the client.
const REPORT_EVERY: Duration = Duration::from_millis(250);

/// A keyframe as the last check saw it.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyframeTime {
    /// Show time, s.
    pub show_s: f64,
    /// Flight time (show time plus the takeoff), s; none when the
    /// assignment did not run.
    pub flight_s: Option<f64>,
    /// How many vehicles draw it.
    pub vehicles: usize,
}

/// A finished check.
#[derive(Clone, Debug)]
pub struct CheckResult {
    /// The document checked.
    pub uri: Uri,
    /// Its version when saved.
    pub version: i32,
    /// The name it was compiled under.
    pub name: String,
    /// The passes' diagnostics (the front end's are the analysis').
    pub diags: Vec<JsonDiag>,
    /// Each keyframe, in order.
    pub keyframes: Vec<KeyframeTime>,
    /// Whether every stage ran and passed (what exit 0 means).
    pub passed: bool,
    /// Whether an edit made since makes its figures those of an older text.
    pub stale: bool,
    /// How long it took, s.
    pub seconds: f64,
    /// Whether a newer edit cancelled it (its figures are not kept).
    pub cancelled: bool,
}

struct Running {
    version: i32,
    progress: Arc<Progress>,
}

/// The checks of the open documents: the running one and the last
/// finished one of each.
pub struct Checks {
    tx: Sender<CheckResult>,
    running: BTreeMap<Uri, Running>,
    last: BTreeMap<Uri, CheckResult>,
    cache: Arc<crate::cache::Cache>,
    max_memory: Option<u64>,
}

impl Checks {
    /// No check yet; finished checks are sent on `tx`.
    #[must_use]
    pub fn new(tx: Sender<CheckResult>, options: super::Options) -> Checks {
        let off = options.no_cache || std::env::var("SHOWC_CACHE").is_ok_and(|v| v == "off" || v == "0");
        let cache = match crate::cache::Cache::default_dir() {
            Some(dir) if !off => crate::cache::Cache::with_dir(dir, crate::cache::Cache::default_max(), true),
            _ if !off => crate::cache::Cache::memory(),
            _ => crate::cache::Cache::off(),
        };
        Checks {
            tx,
            running: BTreeMap::new(),
            last: BTreeMap::new(),
            cache: Arc::new(cache),
            max_memory: options.max_memory,
        }
    }

    /// Checks the document's text in the background (cancelling a check of
    /// it still running); `token`: the client's progress token.
    pub fn start(
        &mut self,
        uri: &Uri,
        doc: &Doc,
        kept: Arc<crate::lower::FileCache>,
        token: Option<lt::NumberOrString>,
        sender: Sender<Message>,
    ) {
        if let Some(r) = self.running.remove(uri) {
            r.progress.cancel();
        }
        let progress = Arc::new(Progress::default());
        self.running.insert(uri.clone(), Running { version: doc.version, progress: Arc::clone(&progress) });
        let key = uri.clone();
        let (uri, version, text, tx, cache, max_memory) = (
            uri.clone(),
            doc.version,
            doc.text().to_string(),
            self.tx.clone(),
            Arc::clone(&self.cache),
            self.max_memory,
        );
        let spawned = std::thread::Builder::new().name("showc-check".into()).spawn(move || {
            let done = Arc::new(AtomicBool::new(false));
            let reporter = token.map(|t| report_progress(t, Arc::clone(&progress), Arc::clone(&done), sender));
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run(&uri, version, &text, &kept, &progress, &cache, max_memory)
            }));
            done.store(true, Ordering::SeqCst);
            if let Some(r) = reporter {
                let _ = r.join();
            }
            let result = result.unwrap_or_else(|_| CheckResult {
                uri: uri.clone(),
                version,
                name: String::new(),
                diags: vec![],
                keyframes: vec![],
                passed: false,
                stale: false,
                seconds: 0.0,
                cancelled: true,
            });
            let _ = tx.send(result);
        });
        if spawned.is_err() {
            self.running.remove(&key);
        }
    }

    /// The document was edited: its running check is cancelled, and the
    /// last one's figures become stale.
    pub fn edited(&mut self, uri: &Uri) {
        if let Some(r) = self.running.remove(uri) {
            r.progress.cancel();
        }
        if let Some(l) = self.last.get_mut(uri) {
            l.stale = true;
        }
    }

    /// The document was closed.
    pub fn closed(&mut self, uri: &Uri) {
        self.edited(uri);
        self.last.remove(uri);
    }

    /// Cancels every running check (shutdown).
    pub fn cancel_all(&mut self) {
        for r in std::mem::take(&mut self.running).into_values() {
            r.progress.cancel();
        }
    }

    /// Takes a finished check in; whether it is the document's newest (a
    /// cancelled or superseded one is dropped).
    pub fn finished(&mut self, r: CheckResult) -> bool {
        let current = self.running.get(&r.uri).is_some_and(|run| run.version == r.version);
        if !current || r.cancelled {
            return false;
        }
        self.running.remove(&r.uri);
        self.last.insert(r.uri.clone(), r);
        true
    }

    /// The last finished check of the document.
    #[must_use]
    pub fn last(&self, uri: &Uri) -> Option<&CheckResult> {
        self.last.get(uri)
    }

    /// The protocol diagnostics the checks add to the document: the last
    /// check's, when it checked this very text, and a hint while one runs.
    #[must_use]
    pub fn diagnostics(&self, uri: &Uri, doc: &Doc, enc: Encoding) -> Vec<lt::Diagnostic> {
        let mut out = vec![];
        let running = self.running.get(uri).is_some_and(|r| r.version == doc.version);
        if let Some(l) = self.last.get(uri).filter(|l| !l.stale && l.version == doc.version) {
            let source = if running { "showc check (running again)" } else { "showc check" };
            out.extend(analysis::to_protocol(&l.diags, &l.name, doc, enc, source));
        }
        if running {
            out.push(lt::Diagnostic {
                range: lt::Range::default(),
                severity: Some(lt::DiagnosticSeverity::HINT),
                code: Some(lt::NumberOrString::String("showc::lsp::checking".into())),
                source: Some("showc check".into()),
                message: "checking the saved show: the passes' diagnostics (goals, assignment, trajectories, \
                          verification, simulation) come when it ends"
                    .into(),
                ..lt::Diagnostic::default()
            });
        }
        out
    }
}

/// The check itself: compile, every pass, the figures kept.
fn run(
    uri: &Uri,
    version: i32,
    text: &str,
    kept: &Arc<crate::lower::FileCache>,
    progress: &Progress,
    cache: &crate::cache::Cache,
    max_memory: Option<u64>,
) -> CheckResult {
    let t = Instant::now();
    let path = analysis::uri_path(uri);
    let name = path.as_ref().map_or_else(|| uri.as_str().to_string(), |p| p.to_string_lossy().into_owned());
    let dir = path.as_ref().and_then(|p| p.parent()).map(std::path::Path::to_path_buf);
    let (mut c, _) = crate::driver::compile_keeping(&name, text.as_bytes(), dir, Some(Arc::clone(kept)));
    c.max_memory = max_memory;
    let front = c.diags.len();
    let passes = crate::driver::run_passes_cached(&mut c, Stage::LAST, progress, cache);
    let diags = c
        .diags
        .iter_with_suggestions()
        .skip(front)
        .map(|(d, fixes)| crate::diag::json_diag(d.as_ref(), fixes, &c.sources))
        .collect();
    let start = passes.plan.as_ref().map(crate::assign::Plan::show_start);
    let keyframes = c.ir.as_ref().map_or_else(Vec::new, |ir| {
        ir.timeline
            .keyframes
            .iter()
            .map(|k| KeyframeTime { show_s: k.time, flight_s: start.map(|s| s + k.time), vehicles: k.vehicles })
            .collect()
    });
    CheckResult {
        uri: uri.clone(),
        version,
        name,
        diags,
        keyframes,
        passed: !c.diags.has_errors() && c.stages.complete(),
        stale: false,
        seconds: t.elapsed().as_secs_f64(),
        cancelled: progress.is_cancelled(),
    }
}

/// Sends the check's progress to the client until `done`.
fn report_progress(
    token: lt::NumberOrString,
    progress: Arc<Progress>,
    done: Arc<AtomicBool>,
    sender: Sender<Message>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let send = |value: lt::WorkDoneProgress| {
            let p = lt::ProgressParams { token: token.clone(), value: lt::ProgressParamsValue::WorkDone(value) };
            let _ = sender.send(Notification::new(lt::notification::Progress::METHOD.to_string(), p).into());
        };
        send(lt::WorkDoneProgress::Begin(lt::WorkDoneProgressBegin {
            title: "showc check".into(),
            cancellable: Some(false),
            message: Some("the passes".into()),
            percentage: None,
        }));
        let mut said = String::new();
        while !done.load(Ordering::SeqCst) {
            std::thread::sleep(REPORT_EVERY);
            let (stage, n, total) = progress.snapshot();
            let line = if total > 0 { format!("{stage}: {n}/{total}") } else { stage };
            if line != said {
                send(lt::WorkDoneProgress::Report(lt::WorkDoneProgressReport {
                    cancellable: Some(false),
                    message: Some(line.clone()),
                    percentage: None,
                }));
                said = line;
            }
        }
        let end = if progress.is_cancelled() { "cancelled by an edit" } else { "done" };
        send(lt::WorkDoneProgress::End(lt::WorkDoneProgressEnd { message: Some(end.into()) }));
    })
}
