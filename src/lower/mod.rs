//! The lowering stage: AST to IR. Resolves imports and names, checks units
//! and types, evaluates shapes (including those defined in the language),
//! fills defaults and lays the timeline out into goal frames. Every problem
//! found is reported, not only the first.

mod area;
mod error;
pub mod eval;
mod files;
pub(crate) mod interp;
mod intrinsics;
mod music;
pub mod program;
mod props;
mod show;
mod suggest;
mod timeline;
pub mod types;
pub mod value;
mod vehicle;

use std::collections::BTreeSet;

pub use crate::text::sha256_hex;
pub use error::LowerError;
pub use files::FileCache;
pub use program::{Program, load};
pub use show::grid_positions;
pub use vehicle::{DEFAULT_MARGIN, VEHICLE_PROPS};

use crate::diag::Diagnostics;
use crate::ir;
use crate::syntax::ast;

/// Lowers the main module's show. Returns the IR when there is no error;
/// the diagnostics (warnings included) either way.
#[must_use]
pub fn lower(prog: &Program) -> (Option<ir::Show>, Diagnostics) {
    let (ir, diags, _) = lower_reading(prog);
    (ir, diags)
}

/// [`lower`], with every mesh and drawing file the show names, whether it
/// could be read or not (a show that names a missing mesh has no IR, yet
/// the mesh is what a rebuild waits for).
#[must_use]
pub fn lower_reading(prog: &Program) -> (Option<ir::Show>, Diagnostics, Vec<std::path::PathBuf>) {
    lower_keeping(prog, None)
}

/// [`lower_reading`], reading files through `kept` when given (see
/// [`FileCache`]).
#[must_use]
pub fn lower_keeping(
    prog: &Program,
    kept: Option<std::sync::Arc<FileCache>>,
) -> (Option<ir::Show>, Diagnostics, Vec<std::path::PathBuf>) {
    let mut diags = Diagnostics::default();
    let main = &prog.modules[prog.main];
    let shows: Vec<&ast::ShowDef> =
        main.ast.items.iter().filter_map(|i| if let ast::Item::Show(s) = i { Some(s) } else { None }).collect();
    let Some(show) = shows.first() else {
        let f = prog.sources.file(main.file);
        diags.push(LowerError::NoShow { span: f.span(0, 0) });
        return (None, diags, vec![]);
    };
    for extra in &shows[1..] {
        diags.push(LowerError::MultipleShows { span: extra.title.span, first: show.title.span });
    }
    let mut ev = match kept {
        Some(k) => eval::Eval::keeping(prog, k),
        None => eval::Eval::new(prog),
    };
    let out = show::lower_show(&mut ev, show);
    lint_unused_items(prog, &ev.used, &mut ev.errors);
    let failed = ev.errors.iter().any(|e| !is_warning(e)) || shows.len() > 1;
    for e in ev.errors {
        let fixes = e.suggestions();
        diags.push_with_suggestions(e, fixes);
    }
    diags.sort();
    (if failed { None } else { out }, diags, ev.files.named())
}

/// Checks every item of a library file (no show needed): each shape is
/// evaluated with its defaults where it has them, each vehicle lowered.
#[must_use]
pub fn check_library(prog: &Program) -> Diagnostics {
    let mut ev = eval::Eval::new(prog);
    let main = &prog.modules[prog.main];
    for (i, item) in main.ast.items.iter().enumerate() {
        let id = value::DefId { module: prog.main, item: i };
        match item {
            ast::Item::Vehicle(_) => {
                let _ = vehicle::lower_vehicle(&mut ev, id, 0);
            }
            ast::Item::Shape(s) if s.params.iter().all(|p| p.default.is_some()) => {
                let _ = ev.call(
                    value::Value::ShapeDef(id),
                    &ast::Expr { kind: ast::ExprKind::Error, span: s.name.span },
                    &[],
                    s.name.span,
                );
            }
            ast::Item::Let(l) => {
                let g = program::Global { module: prog.main, item: i, span: l.name.span };
                let _ = ev.global(g, l.name.span);
            }
            _ => {}
        }
    }
    let mut diags = Diagnostics::default();
    for e in ev.errors {
        diags.push(e);
    }
    diags.sort();
    diags
}

fn is_warning(e: &LowerError) -> bool {
    matches!(
        e,
        LowerError::OffGrid { .. }
            | LowerError::Unused { .. }
            | LowerError::Unchanged { .. }
            | LowerError::PastEnd { .. }
            | LowerError::NotInSkyc { .. }
            | LowerError::BalanceUnused { .. }
    )
}

/// Warns about shapes and constants of the main file that nothing uses.
fn lint_unused_items(prog: &Program, used: &BTreeSet<(usize, usize)>, out: &mut Vec<LowerError>) {
    let main = &prog.modules[prog.main];
    for (i, item) in main.ast.items.iter().enumerate() {
        let name = match item {
            ast::Item::Shape(s) => &s.name,
            ast::Item::Let(l) => &l.name,
            _ => continue,
        };
        if !used.contains(&(prog.main, i)) && !name.name.starts_with('_') && !name.name.is_empty() {
            out.push(LowerError::Unused { name: name.name.clone(), span: name.span });
        }
    }
}
