//! `showc lsp`: the show language in any editor that speaks the Language
//! Server Protocol, over stdio.
//!
//! The server is the compiler's own front end ([`analysis`]: parse,
//! imports, lowering, through the driver), run at every edit on the
//! document's text as the editor holds it; the passes run after a save, in
//! a background [`check`] that a newer edit cancels. Each request is
//! answered from the latest analysis; a panic while answering is caught,
//! logged and answered with an error, and the server lives on.
//!
//! The protocol's plumbing (framing, the initialize handshake, message
//! types) is lsp-server's and lsp-types': the reader and writer threads of
//! rust-analyzer, small and synchronous, which suits a server whose work is
//! one compilation at a time.

pub mod analysis;
pub mod check;
pub mod features;
pub mod nav;
pub mod text;

use std::collections::BTreeMap;
use std::panic::AssertUnwindSafe;
use std::sync::Arc;
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender, select};
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types::notification::Notification as _;
use lsp_types::request::Request as _;
use lsp_types::{self as lt, Uri};

use analysis::Analysis;
use check::{CheckResult, Checks};
use text::{Doc, Encoding};

/// How often the files an open show reads (imports, meshes, drawings, the
/// soundtrack) are looked at for changes.
pub const POLL: Duration = Duration::from_millis(500);

/// The environment variable naming a request method that panics (for the
/// tests of the panic guard).
pub const PANIC_ON: &str = "SHOWC_LSP_PANIC_ON";

/// An open document and what is known of it.
pub struct Open {
    /// Its address.
    pub uri: Uri,
    /// Its text as the editor holds it.
    pub doc: Doc,
    /// The front end's view of the current text (none: an edit since).
    pub analysis: Option<Arc<Analysis>>,
}

/// What every feature reads: the document, its analysis, the position
/// encoding and the last background check of it.
pub struct Ctx<'a> {
    /// The document's address.
    pub uri: &'a Uri,
    /// Its text.
    pub doc: &'a Doc,
    /// The front end's view of it.
    pub analysis: &'a Analysis,
    /// How positions count characters.
    pub enc: Encoding,
    /// The last finished check of the document, if any (its figures may be
    /// of an older text: see [`CheckResult::stale`]).
    pub checked: Option<&'a CheckResult>,
}

/// The server's state.
pub struct Server {
    sender: Sender<Message>,
    enc: Encoding,
    docs: BTreeMap<Uri, Open>,
    kept: Arc<crate::lower::FileCache>,
    checks: Checks,
    watched: crate::watch::files::Watched,
    /// Whether the client shows `$/progress`.
    work_done: bool,
    next_id: i32,
    shutting_down: bool,
}

/// What the command line sets for the server's background checks.
#[derive(Clone, Copy, Debug, Default)]
pub struct Options {
    /// Run every pass, reading and keeping nothing in the pass cache.
    pub no_cache: bool,
    /// Refuse a show whose estimated memory is more than this (bytes).
    pub max_memory: Option<u64>,
}

/// Runs the server on stdin and stdout until the client says `exit`;
/// returns the process's exit code (0 after `shutdown`, 1 otherwise, as
/// the protocol says).
#[must_use]
pub fn run_stdio(options: Options) -> u8 {
    let (connection, io) = Connection::stdio();
    let code = serve_with(&connection, options);
    drop(connection);
    let _ = io.join();
    code
}

/// Serves one client over `connection` (stdio, or memory in the
/// benchmark) with the default options.
#[must_use]
pub fn serve(connection: &Connection) -> u8 {
    serve_with(connection, Options::default())
}

/// [`serve`] with `options`.
#[must_use]
pub fn serve_with(connection: &Connection, options: Options) -> u8 {
    let Ok((id, params)) = connection.initialize_start() else { return 1 };
    let params: lt::InitializeParams = serde_json::from_value(params).unwrap_or_default();
    let enc = negotiate(&params);
    let work_done = params.capabilities.window.as_ref().and_then(|w| w.work_done_progress).unwrap_or(false);
    let result = lt::InitializeResult {
        capabilities: capabilities(enc),
        server_info: Some(lt::ServerInfo { name: "showc".into(), version: Some(env!("CARGO_PKG_VERSION").into()) }),
    };
    let Ok(value) = serde_json::to_value(result) else { return 1 };
    if connection.initialize_finish(id, value).is_err() {
        return 1;
    }
    let (check_tx, check_rx) = crossbeam_channel::unbounded();
    let mut server = Server {
        sender: connection.sender.clone(),
        enc,
        docs: BTreeMap::new(),
        kept: Arc::new(crate::lower::FileCache::default()),
        checks: Checks::new(check_tx, options),
        watched: crate::watch::files::Watched::default(),
        work_done,
        next_id: 0,
        shutting_down: false,
    };
    server.main_loop(connection, &check_rx)
}

/// UTF-8 when the client offers it (LSP 3.17), else the protocol's UTF-16.
fn negotiate(params: &lt::InitializeParams) -> Encoding {
    let offered = params.capabilities.general.as_ref().and_then(|g| g.position_encodings.as_ref());
    if offered.is_some_and(|v| v.contains(&lt::PositionEncodingKind::UTF8)) { Encoding::Utf8 } else { Encoding::Utf16 }
}

fn capabilities(enc: Encoding) -> lt::ServerCapabilities {
    use lt::{OneOf, TextDocumentSyncCapability as Sync, TextDocumentSyncKind, TextDocumentSyncOptions};
    lt::ServerCapabilities {
        position_encoding: Some(match enc {
            Encoding::Utf8 => lt::PositionEncodingKind::UTF8,
            Encoding::Utf16 => lt::PositionEncodingKind::UTF16,
        }),
        text_document_sync: Some(Sync::Options(TextDocumentSyncOptions {
            open_close: Some(true),
            change: Some(TextDocumentSyncKind::INCREMENTAL),
            save: Some(lt::TextDocumentSyncSaveOptions::SaveOptions(lt::SaveOptions { include_text: Some(false) })),
            ..TextDocumentSyncOptions::default()
        })),
        hover_provider: Some(lt::HoverProviderCapability::Simple(true)),
        completion_provider: Some(lt::CompletionOptions {
            trigger_characters: Some(vec![":".into(), " ".into(), "(".into(), ".".into()]),
            ..lt::CompletionOptions::default()
        }),
        definition_provider: Some(OneOf::Left(true)),
        references_provider: Some(OneOf::Left(true)),
        rename_provider: Some(OneOf::Right(lt::RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: lt::WorkDoneProgressOptions::default(),
        })),
        document_formatting_provider: Some(OneOf::Left(true)),
        code_action_provider: Some(lt::CodeActionProviderCapability::Options(lt::CodeActionOptions {
            code_action_kinds: Some(vec![lt::CodeActionKind::QUICKFIX]),
            ..lt::CodeActionOptions::default()
        })),
        document_symbol_provider: Some(OneOf::Left(true)),
        semantic_tokens_provider: Some(lt::SemanticTokensServerCapabilities::SemanticTokensOptions(
            lt::SemanticTokensOptions {
                legend: features::legend(),
                full: Some(lt::SemanticTokensFullOptions::Bool(true)),
                range: None,
                work_done_progress_options: lt::WorkDoneProgressOptions::default(),
            },
        )),
        inlay_hint_provider: Some(OneOf::Left(true)),
        code_lens_provider: Some(lt::CodeLensOptions { resolve_provider: Some(false) }),
        ..lt::ServerCapabilities::default()
    }
}

/// A request's failure: the protocol's code and a message.
pub type Failure = (ErrorCode, String);

impl Server {
    fn main_loop(&mut self, connection: &Connection, check_rx: &Receiver<CheckResult>) -> u8 {
        let ticker = crossbeam_channel::tick(POLL);
        loop {
            select! {
                recv(connection.receiver) -> msg => {
                    let Ok(msg) = msg else { return 1 };
                    match msg {
                        Message::Request(req) => {
                            if self.shutting_down && req.method != lt::request::Shutdown::METHOD {
                                self.respond(Response::new_err(req.id, ErrorCode::InvalidRequest as i32, "the server is shutting down".into()));
                                continue;
                            }
                            if req.method == lt::request::Shutdown::METHOD {
                                self.shutting_down = true;
                                self.checks.cancel_all();
                                self.respond(Response::new_ok(req.id, ()));
                                continue;
                            }
                            let resp = self.request(req);
                            self.respond(resp);
                        }
                        Message::Notification(n) => {
                            if n.method == lt::notification::Exit::METHOD {
                                return if self.shutting_down { 0 } else { 1 };
                            }
                            self.guarded_notification(n);
                        }
                        Message::Response(_) => {}
                    }
                    // Edits that arrived together are analysed once, after
                    // the last of them.
                    if connection.receiver.is_empty() {
                        self.publish_dirty();
                    }
                }
                recv(check_rx) -> r => {
                    if let Ok(r) = r {
                        self.check_done(r);
                    }
                }
                recv(ticker) -> _ => self.poll_files(),
            }
        }
    }

    fn respond(&self, r: Response) {
        let _ = self.sender.send(r.into());
    }

    fn notify<N: lt::notification::Notification>(&self, params: N::Params) {
        let _ = self.sender.send(Notification::new(N::METHOD.to_string(), params).into());
    }

    /// Says something in the client's log (`window/logMessage`).
    pub fn log(&self, typ: lt::MessageType, message: String) {
        self.notify::<lt::notification::LogMessage>(lt::LogMessageParams { typ, message });
    }

    /// Answers a request, catching a panic of its handler.
    fn request(&mut self, req: Request) -> Response {
        let id = req.id.clone();
        let method = req.method.clone();
        match std::panic::catch_unwind(AssertUnwindSafe(|| {
            // The tests' way to make a request fail inside (nothing else
            // sets it): the guard below must keep the server alive.
            if std::env::var(PANIC_ON).is_ok_and(|m| m == req.method) {
                panic!("{PANIC_ON} asked this request to panic");
            }
            self.dispatch(req)
        })) {
            Ok(Ok(value)) => Response::new_ok(id, value),
            Ok(Err((code, message))) => Response::new_err(id, code as i32, message),
            Err(panic) => {
                let what = panic_text(&panic);
                self.log(lt::MessageType::ERROR, format!("showc lsp: {method} failed: {what} (the server goes on)"));
                Response::new_err(id, ErrorCode::InternalError as i32, format!("{method} failed: {what}"))
            }
        }
    }

    fn guarded_notification(&mut self, n: Notification) {
        let method = n.method.clone();
        if let Err(panic) = std::panic::catch_unwind(AssertUnwindSafe(|| self.notification(n))) {
            let what = panic_text(&panic);
            self.log(lt::MessageType::ERROR, format!("showc lsp: {method} failed: {what} (the server goes on)"));
        }
    }

    fn notification(&mut self, n: Notification) {
        use lt::notification as N;
        match n.method.as_str() {
            N::DidOpenTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lt::DidOpenTextDocumentParams>(n.params) {
                    let d = p.text_document;
                    self.docs
                        .insert(d.uri.clone(), Open { uri: d.uri, doc: Doc::new(d.text, d.version), analysis: None });
                }
            }
            N::DidChangeTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lt::DidChangeTextDocumentParams>(n.params) {
                    let enc = self.enc;
                    if let Some(open) = self.docs.get_mut(&p.text_document.uri) {
                        for c in p.content_changes {
                            match c.range {
                                Some(r) => {
                                    let (s, e) = open.doc.span(r, enc);
                                    open.doc.edit(s, e, &c.text);
                                }
                                None => open.doc.set(c.text),
                            }
                        }
                        open.doc.version = p.text_document.version;
                        open.analysis = None;
                        // A newer edit cancels the check of the older text.
                        self.checks.edited(&p.text_document.uri);
                    }
                }
            }
            N::DidSaveTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lt::DidSaveTextDocumentParams>(n.params) {
                    self.start_check(&p.text_document.uri);
                }
            }
            N::DidCloseTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lt::DidCloseTextDocumentParams>(n.params) {
                    self.docs.remove(&p.text_document.uri);
                    self.checks.closed(&p.text_document.uri);
                    self.notify::<N::PublishDiagnostics>(lt::PublishDiagnosticsParams {
                        uri: p.text_document.uri,
                        diagnostics: vec![],
                        version: None,
                    });
                    self.rewatch();
                }
            }
            N::DidChangeWatchedFiles::METHOD => self.files_changed(),
            _ => {}
        }
    }

    /// Analyses every document edited since its last analysis and
    /// publishes its diagnostics.
    fn publish_dirty(&mut self) {
        let dirty: Vec<Uri> = self.docs.values().filter(|o| o.analysis.is_none()).map(|o| o.uri.clone()).collect();
        if dirty.is_empty() {
            return;
        }
        for uri in &dirty {
            self.analysed(uri);
            self.publish(uri);
        }
        self.rewatch();
    }

    /// The analysis of the document's current text, made if need be.
    fn analysed(&mut self, uri: &Uri) -> Option<Arc<Analysis>> {
        let kept = Arc::clone(&self.kept);
        let open = self.docs.get_mut(uri)?;
        if let Some(a) = &open.analysis {
            return Some(Arc::clone(a));
        }
        let a = Arc::new(analysis::analyse(uri, &open.doc, &kept));
        open.analysis = Some(Arc::clone(&a));
        Some(a)
    }

    /// Publishes the document's diagnostics: the front end's, and the last
    /// check's when they are of this very text.
    fn publish(&mut self, uri: &Uri) {
        let Some(a) = self.analysed(uri) else { return };
        let Some(open) = self.docs.get(uri) else { return };
        let mut diagnostics = analysis::to_protocol(&a.diags, &a.name, &open.doc, self.enc, "showc");
        diagnostics.extend(self.checks.diagnostics(uri, &open.doc, self.enc));
        self.notify::<lt::notification::PublishDiagnostics>(lt::PublishDiagnosticsParams {
            uri: uri.clone(),
            diagnostics,
            version: Some(open.doc.version),
        });
    }

    /// Starts the passes on the document's text as saved.
    fn start_check(&mut self, uri: &Uri) {
        let Some(open) = self.docs.get(uri) else { return };
        let token = self.work_done.then(|| {
            self.next_id += 1;
            let token = lt::NumberOrString::String(format!("showc-check-{}", self.next_id));
            let req = Request::new(
                RequestId::from(format!("showc-progress-{}", self.next_id)),
                lt::request::WorkDoneProgressCreate::METHOD.to_string(),
                lt::WorkDoneProgressCreateParams { token: token.clone() },
            );
            let _ = self.sender.send(req.into());
            token
        });
        self.checks.start(uri, &open.doc, Arc::clone(&self.kept), token, self.sender.clone());
        self.publish(uri);
    }

    fn check_done(&mut self, r: CheckResult) {
        let uri = r.uri.clone();
        if self.checks.finished(r) {
            self.publish(&uri);
        }
    }

    /// Watches the files the open documents read.
    fn rewatch(&mut self) {
        let mut paths = vec![];
        for o in self.docs.values() {
            if let Some(a) = &o.analysis {
                let own = analysis::uri_path(&o.uri);
                paths.extend(a.compiled.inputs().into_iter().filter(|p| Some(p) != own.as_ref()));
            }
        }
        paths.sort();
        paths.dedup();
        self.watched.set(&paths);
    }

    fn poll_files(&mut self) {
        if !self.watched.changed().is_empty() {
            self.files_changed();
        }
    }

    /// A file an open show reads changed: every open document is analysed
    /// again (the file cache sees which files to read).
    fn files_changed(&mut self) {
        for o in self.docs.values_mut() {
            o.analysis = None;
        }
        self.publish_dirty();
    }

    fn dispatch(&mut self, req: Request) -> Result<serde_json::Value, Failure> {
        use lt::request as R;
        let method = req.method.clone();
        macro_rules! on {
            ($ty:ty, $f:expr) => {
                if method == <$ty>::METHOD {
                    let params: <$ty as lt::request::Request>::Params = serde_json::from_value(req.params)
                        .map_err(|e| (ErrorCode::InvalidParams, format!("{method}: {e}")))?;
                    let result: <$ty as lt::request::Request>::Result = $f(self, params)?;
                    return serde_json::to_value(result).map_err(|e| (ErrorCode::InternalError, e.to_string()));
                }
            };
        }
        on!(R::HoverRequest, |s: &mut Self, p: lt::HoverParams| {
            let tp = p.text_document_position_params;
            s.with_doc(&tp.text_document.uri, |c| features::hover(c, c.doc.offset(tp.position, c.enc)))
        });
        on!(R::Completion, |s: &mut Self, p: lt::CompletionParams| {
            let tp = p.text_document_position;
            s.with_doc(&tp.text_document.uri, |c| {
                features::completion(c, c.doc.offset(tp.position, c.enc)).map(lt::CompletionResponse::Array)
            })
        });
        on!(R::GotoDefinition, |s: &mut Self, p: lt::GotoDefinitionParams| {
            let tp = p.text_document_position_params;
            s.with_doc(&tp.text_document.uri, |c| {
                nav::definition(c, c.doc.offset(tp.position, c.enc)).map(lt::GotoDefinitionResponse::Scalar)
            })
        });
        on!(R::References, |s: &mut Self, p: lt::ReferenceParams| {
            let tp = p.text_document_position;
            let decl = p.context.include_declaration;
            s.with_doc(&tp.text_document.uri, |c| nav::references(c, c.doc.offset(tp.position, c.enc), decl))
        });
        on!(R::PrepareRenameRequest, |s: &mut Self, p: lt::TextDocumentPositionParams| {
            s.with_doc_result(&p.text_document.uri, |c| nav::prepare_rename(c, c.doc.offset(p.position, c.enc)))
        });
        on!(R::Rename, |s: &mut Self, p: lt::RenameParams| {
            let tp = p.text_document_position;
            let name = p.new_name;
            s.with_doc_result(&tp.text_document.uri, |c| nav::rename(c, c.doc.offset(tp.position, c.enc), &name))
        });
        on!(R::Formatting, |s: &mut Self, p: lt::DocumentFormattingParams| {
            s.with_doc(&p.text_document.uri, features::formatting)
        });
        on!(R::CodeActionRequest, |s: &mut Self, p: lt::CodeActionParams| {
            let range = p.range;
            let only = p.context.diagnostics;
            s.with_doc(&p.text_document.uri, |c| Some(features::code_actions(c, range, &only)))
        });
        on!(R::DocumentSymbolRequest, |s: &mut Self, p: lt::DocumentSymbolParams| {
            s.with_doc(&p.text_document.uri, |c| Some(lt::DocumentSymbolResponse::Nested(features::symbols(c))))
        });
        on!(R::SemanticTokensFullRequest, |s: &mut Self, p: lt::SemanticTokensParams| {
            s.with_doc(&p.text_document.uri, |c| Some(lt::SemanticTokensResult::Tokens(features::semantic_tokens(c))))
        });
        on!(R::InlayHintRequest, |s: &mut Self, p: lt::InlayHintParams| {
            let range = p.range;
            s.with_doc(&p.text_document.uri, |c| Some(features::inlay_hints(c, range)))
        });
        on!(R::CodeLensRequest, |s: &mut Self, p: lt::CodeLensParams| {
            s.with_doc(&p.text_document.uri, |c| Some(features::code_lens(c)))
        });
        Err((ErrorCode::MethodNotFound, format!("showc lsp does not answer {method}")))
    }

    /// Runs `f` on the document at `uri` with its current analysis; `None`
    /// (a null result) for a document the client did not open.
    fn with_doc<T>(&mut self, uri: &Uri, f: impl FnOnce(&Ctx<'_>) -> Option<T>) -> Result<Option<T>, Failure> {
        self.with_doc_result(uri, |c| Ok(f(c)))
    }

    fn with_doc_result<T>(
        &mut self,
        uri: &Uri,
        f: impl FnOnce(&Ctx<'_>) -> Result<Option<T>, Failure>,
    ) -> Result<Option<T>, Failure> {
        let Some(a) = self.analysed(uri) else { return Ok(None) };
        let Some(open) = self.docs.get(uri) else { return Ok(None) };
        let ctx = Ctx { uri, doc: &open.doc, analysis: &a, enc: self.enc, checked: self.checks.last(uri) };
        f(&ctx)
    }
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into())
}

/// The folder the standard library's sources are written to, so that an
/// editor can open them (go to definition into `std::shapes`): the cache
/// folder's `stdlib/<version>/`. Written once, read-only by convention.
#[must_use]
pub fn stdlib_dir() -> Option<std::path::PathBuf> {
    let root = crate::cache::Cache::default_dir().or_else(|| Some(std::env::temp_dir().join("showc")))?;
    Some(root.join("stdlib").join(env!("CARGO_PKG_VERSION")))
}

/// The file holding a standard library module's source (`std::shapes` →
/// `…/std/shapes.show`), written there when it is missing or differs.
#[must_use]
pub fn stdlib_file(module: &str) -> Option<std::path::PathBuf> {
    let text = crate::stdlib::source(module)?;
    let rel = module.replace("::", "/");
    let path = stdlib_dir()?.join(format!("{rel}.show"));
    if std::fs::read_to_string(&path).ok().as_deref() != Some(text) {
        let dir = path.parent()?;
        std::fs::create_dir_all(dir).ok()?;
        // Whole or not at all: a temporary file renamed over.
        let tmp = dir.join(format!(".{}.{}.tmp", path.file_name()?.to_string_lossy(), std::process::id()));
        std::fs::write(&tmp, text).ok()?;
        std::fs::rename(&tmp, &path).ok()?;
    }
    Some(path)
}
