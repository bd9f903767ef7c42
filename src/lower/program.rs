//! Loading a program: the main file and everything it imports (stdlib
//! modules and relative files), parsed, with each module's scope built.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::error::LowerError;
use crate::diag::Diagnostics;
use crate::source::{FileId, SourceMap, Span};
use crate::stdlib;
use crate::syntax::{self, ast};

/// Where a name in a module's scope comes from: an item of some module.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Global {
    /// The module that defines it.
    pub module: usize,
    /// The item's index in that module.
    pub item: usize,
    /// Where the name is bound in this module (definition or import).
    pub span: Span,
}

/// One parsed file.
#[derive(Debug)]
pub struct Module {
    /// `std::shapes`, or the file's path as given.
    pub name: String,
    /// Its source file.
    pub file: FileId,
    /// Its tree.
    pub ast: ast::File,
    /// The folder relative paths in it start from (`None` for the stdlib
    /// and for text given without a file).
    pub dir: Option<PathBuf>,
    /// Every name it can use: its own items and its imports.
    pub scope: BTreeMap<String, Global>,
    /// Its own items by name.
    pub own: BTreeMap<String, usize>,
}

/// The main module and all it imports.
#[derive(Debug)]
pub struct Program {
    /// Every source file.
    pub sources: SourceMap,
    /// Every module; `main` is the one compiled.
    pub modules: Vec<Module>,
    /// Index of the main module.
    pub main: usize,
}

impl Program {
    /// The module whose file holds `span`.
    #[must_use]
    pub fn module_of_span(&self, span: Span) -> Option<usize> {
        let file = self.sources.file_of(span.start)?;
        self.modules.iter().position(|m| m.file == file)
    }
}

/// The most bytes read from one imported or SVG file (meshes: `MAX_MESH_BYTES`).
pub const MAX_IMPORT_BYTES: u64 = syntax::MAX_FILE_BYTES as u64;

struct Loader {
    sources: SourceMap,
    modules: Vec<Module>,
    by_key: BTreeMap<String, usize>,
    stack: Vec<String>,
    diags: Diagnostics,
    /// Modules whose text has syntax errors: their items are incomplete, so
    /// a name missing from them is not reported again at the import.
    broken: std::collections::BTreeSet<usize>,
}

/// Loads `text` as the main file named `name`, with relative imports from
/// `dir`. Syntax and import errors go to the returned diagnostics.
#[must_use]
pub fn load(name: &str, text: String, dir: Option<PathBuf>) -> (Program, Diagnostics) {
    let mut l = Loader {
        sources: SourceMap::new(),
        modules: vec![],
        by_key: BTreeMap::new(),
        stack: vec![],
        diags: Diagnostics::default(),
        broken: std::collections::BTreeSet::new(),
    };
    // The same key as an import of this file gets (its canonical path), so
    // that a file importing itself, or a cycle through it, is found at once.
    let key = dir.as_ref().map_or_else(
        || name.to_string(),
        |d| {
            let path = Path::new(name).file_name().map_or_else(|| d.join(name), |f| d.join(f));
            std::fs::canonicalize(&path).unwrap_or(path).to_string_lossy().into_owned()
        },
    );
    let main = l.add_module(key, name.to_string(), text, dir);
    let program = Program { sources: l.sources, modules: l.modules, main };
    (program, l.diags)
}

/// Reads a file for the compiler: size-limited, UTF-8 checked.
///
/// # Errors
/// A message saying why it cannot be used.
pub fn read_text(path: &Path) -> Result<String, String> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes)
        .map_err(|e| format!("not UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to()))
}

/// Reads a file's bytes, refusing folders, anything but a regular file (a
/// device such as `/dev/zero`, a pipe, a socket: none has a size to check,
/// and a device may never end) and files over the size limit. The read
/// itself stops one byte past the limit, so a file that grows while it is
/// read is refused too, never loaded whole.
///
/// # Errors
/// A message saying why it cannot be read.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, String> {
    read_bytes_limited(path, MAX_IMPORT_BYTES).map_err(|e| match e {
        ReadError::TooLarge(m) | ReadError::Other(m) => m,
    })
}

/// Why [`read_bytes_limited`] read nothing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReadError {
    /// The file has (or grew to) more bytes than the limit.
    TooLarge(String),
    /// Any other reason: missing, a folder, a device, an I/O error.
    Other(String),
}

/// [`read_bytes`] with the size limit given.
///
/// # Errors
/// Why it cannot be read, telling a file over the limit apart.
pub fn read_bytes_limited(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let other = |e: &std::io::Error| ReadError::Other(io_reason(e));
    let meta = std::fs::metadata(path).map_err(|e| other(&e))?;
    if meta.is_dir() {
        return Err(ReadError::Other("it is a folder, not a file".into()));
    }
    if !meta.is_file() {
        return Err(ReadError::Other(
            "it is not a regular file (a device, a pipe or a socket); only files are read".into(),
        ));
    }
    if meta.len() > limit {
        return Err(ReadError::TooLarge(format!("it is {} bytes; the limit is {limit}", meta.len())));
    }
    let f = std::fs::File::open(path).map_err(|e| other(&e))?;
    // The size is known: one allocation of the right size (capped, in case
    // the file is replaced by a larger one as it is read).
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len().min(limit)).unwrap_or(0));
    std::io::Read::read_to_end(&mut std::io::Read::take(f, limit + 1), &mut bytes).map_err(|e| other(&e))?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge(format!("it grew past the limit of {limit} bytes while it was read")));
    }
    Ok(bytes)
}

/// A short reason for an I/O error.
#[must_use]
pub fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

impl Loader {
    fn add_module(&mut self, key: String, name: String, text: String, dir: Option<PathBuf>) -> usize {
        let file = self.sources.add(name.clone(), text);
        let (ast, errors) = syntax::parse(self.sources.file(file));
        let idx = self.modules.len();
        if !errors.is_empty() {
            self.broken.insert(idx);
        }
        for e in errors {
            self.diags.push(e);
        }
        let mut own = BTreeMap::new();
        let mut scope = BTreeMap::new();
        for (i, item) in ast.items.iter().enumerate() {
            let name = match item {
                ast::Item::Vehicle(v) => &v.name,
                ast::Item::Shape(s) => &s.name,
                ast::Item::Let(l) => &l.name,
                _ => continue,
            };
            if name.name.is_empty() {
                continue;
            }
            if let Some(&prev) = own.get(&name.name) {
                let first = item_name_span(&ast.items[prev]);
                let help = Some("rename one of them".into());
                self.diags.push(LowerError::Duplicate { name: name.name.clone(), span: name.span, first, help });
                continue;
            }
            own.insert(name.name.clone(), i);
            scope.insert(name.name.clone(), Global { module: idx, item: i, span: name.span });
        }
        let imports: Vec<ast::Import> = ast
            .items
            .iter()
            .filter_map(|i| if let ast::Item::Import(im) = i { Some(im.clone()) } else { None })
            .collect();
        self.modules.push(Module { name, file, ast, dir, scope, own });
        self.by_key.insert(key.clone(), idx);
        self.stack.push(key);
        for im in imports {
            self.import(idx, &im);
        }
        self.stack.pop();
        idx
    }

    fn import(&mut self, into: usize, im: &ast::Import) {
        let (target, what) = match &im.from {
            ast::ImportFrom::Path(segs) => {
                let Some((target, rest)) = self.std_module(segs, &im.what, im.span) else {
                    return;
                };
                // `import std::shapes::sphere` names one item by its path.
                let what = match (&im.what, rest) {
                    (ast::ImportWhat::Single, Some(id)) => {
                        ast::ImportWhat::List(vec![ast::ImportName { name: id.clone(), alias: None }])
                    }
                    (w, _) => w.clone(),
                };
                (target, what)
            }
            ast::ImportFrom::File(s) => {
                let Some(target) = self.file_module(into, s) else {
                    return;
                };
                let what = match &im.what {
                    ast::ImportWhat::Single => ast::ImportWhat::Glob(s.span),
                    w => w.clone(),
                };
                (target, what)
            }
        };
        let module_name = self.modules[target].name.clone();
        let bind = |l: &mut Loader, local: &ast::Ident, g: Global| {
            let m = &mut l.modules[into];
            if let Some(prev) = m.scope.get(&local.name) {
                if prev.module == g.module && prev.item == g.item {
                    return;
                }
                let first = prev.span;
                let help = Some(format!(
                    "rename one of them, or import this one under another name: `{{{} as other_name}}`",
                    local.name
                ));
                l.diags.push(LowerError::Duplicate { name: local.name.clone(), span: local.span, first, help });
                return;
            }
            m.scope.insert(local.name.clone(), Global { span: local.span, ..g });
        };
        match what {
            ast::ImportWhat::Glob(span) => {
                let own: Vec<(String, usize)> = self.modules[target].own.iter().map(|(k, v)| (k.clone(), *v)).collect();
                for (name, item) in own {
                    let id = ast::Ident { name, span };
                    bind(self, &id, Global { module: target, item, span });
                }
            }
            ast::ImportWhat::List(names) => {
                for n in names {
                    let found = self.modules[target].scope.get(&n.name.name).copied();
                    match found {
                        Some(g) => bind(self, n.alias.as_ref().unwrap_or(&n.name), g),
                        None if self.broken.contains(&target) => {}
                        None => {
                            let module = &self.modules[target];
                            let names: Vec<&str> = module.own.keys().map(String::as_str).collect();
                            let help = super::suggest::did_you_mean(&n.name.name, names.iter().copied())
                                .map(|s| format!("did you mean `{s}`?"))
                                .or_else(|| {
                                    (!names.is_empty()).then(|| format!("`{module_name}` has: {}", names.join(", ")))
                                });
                            self.diags.push(LowerError::UnknownImport {
                                module: module_name.clone(),
                                name: n.name.name.clone(),
                                span: n.name.span,
                                label: format!("not in `{module_name}`"),
                                help,
                            });
                        }
                    }
                }
            }
            ast::ImportWhat::Single => {}
        }
    }

    /// Resolves `std::NAME(::ITEM)?`; returns the module and, when the path
    /// is one longer than the module, the item segment.
    fn std_module<'a>(
        &mut self,
        segs: &'a [ast::Ident],
        what: &ast::ImportWhat,
        span: Span,
    ) -> Option<(usize, Option<&'a ast::Ident>)> {
        let full: Vec<&str> = segs.iter().map(|s| s.name.as_str()).collect();
        let path_span = segs.first().map_or(span, |f| f.span.to(segs.last().map_or(f.span, |l| l.span)));
        let unknown = |l: &mut Loader, module: String| {
            let help = Some(format!("the standard library has {}", stdlib::module_names().join(", ")));
            l.diags.push(LowerError::UnknownModule { module, span: path_span, help });
        };
        if full.first() != Some(&"std") {
            let help = Some(format!(
                "modules are `std::...` ({}) or a file in quotes: `import \"parts.show\"::{{name}}`",
                stdlib::module_names().join(", ")
            ));
            self.diags.push(LowerError::UnknownModule { module: full.join("::"), span: path_span, help });
            return None;
        }
        let (module_segs, item) = match what {
            ast::ImportWhat::Single if segs.len() >= 3 => (&full[..full.len() - 1], segs.last()),
            ast::ImportWhat::Single => {
                let module = full.join("::");
                let help = Some(format!("say which names: `import {module}::{{...}}` or `import {module}::*`"));
                self.diags.push(LowerError::UnknownImport {
                    module: module.clone(),
                    name: String::new(),
                    span: path_span,
                    label: "a module, not a name in it".into(),
                    help,
                });
                return None;
            }
            _ => (&full[..], None),
        };
        let module = module_segs.join("::");
        let Some(text) = stdlib::source(&module) else {
            unknown(self, module);
            return None;
        };
        if let Some(&idx) = self.by_key.get(&module) {
            return Some((idx, item));
        }
        let idx = self.add_module(module.clone(), module, text.to_string(), None);
        Some((idx, item))
    }

    fn file_module(&mut self, from: usize, s: &ast::StringLit) -> Option<usize> {
        let Some(dir) = self.modules[from].dir.clone() else {
            self.diags.push(LowerError::Unreadable {
                path: s.value.clone(),
                reason: "relative imports need the show to be read from a file".into(),
                span: s.span,
            });
            return None;
        };
        let path = dir.join(&s.value);
        let canon = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        let key = canon.to_string_lossy().into_owned();
        if self.stack.contains(&key) {
            let mut chain: Vec<String> = self.stack.iter().map(|k| short_name(k)).collect();
            chain.push(short_name(&key));
            self.diags.push(LowerError::ImportCycle { chain: chain.join(" → "), span: s.span });
            return None;
        }
        if let Some(&idx) = self.by_key.get(&key) {
            return Some(idx);
        }
        let text = match read_text(&path) {
            Ok(t) => t,
            Err(reason) => {
                self.diags.push(LowerError::Unreadable { path: s.value.clone(), reason, span: s.span });
                return None;
            }
        };
        // Named and resolved as written (relative stays relative), so that
        // diagnostics show the path the user knows, not this machine's.
        let name = path.to_string_lossy().into_owned();
        let sub_dir = path.parent().map(Path::to_path_buf);
        Some(self.add_module(key, name, text, sub_dir))
    }
}

fn short_name(key: &str) -> String {
    Path::new(key).file_name().map_or_else(|| key.to_string(), |f| f.to_string_lossy().into_owned())
}

/// The span of an item's name.
#[must_use]
pub fn item_name_span(item: &ast::Item) -> Span {
    match item {
        ast::Item::Vehicle(v) => v.name.span,
        ast::Item::Shape(s) => s.name.span,
        ast::Item::Let(l) => l.name.span,
        other => other.span(),
    }
}
