//! Inlay hints and code lenses, on the keyframes of the main file.
//!
//! A keyframe head gets its flight time from the last check (marked when
//! the text changed since), and a keyframe without `using` the number of
//! vehicles that draw it (the IR's). Above each keyframe a lens opens the
//! preview of the last build at its show time.

use std::path::{Path, PathBuf};

use lsp_types::{
    CodeLens, Command, InlayHint, InlayHintKind, InlayHintLabel, InlayHintTooltip, MarkupContent, MarkupKind, Range,
};

use super::hover::{STALE, ir_keyframe, keyframes, num, show_time};
use crate::lsp::Ctx;
use crate::lsp::analysis::{file_uri, uri_path};
use crate::syntax::ast;

/// The command a preview lens runs; its one argument is the preview page's
/// address.
pub const PREVIEW_COMMAND: &str = "showc.previewAt";

/// The hints in `range`.
#[must_use]
pub fn inlay_hints(c: &Ctx<'_>, range: Range) -> Vec<InlayHint> {
    let a = c.analysis;
    let (from, to) = c.doc.span(range, c.enc);
    let mut out = vec![];
    for (i, k) in keyframes(a) {
        let Some((_, end)) = a.local(k.head) else { continue };
        if end < from || end > to {
            continue;
        }
        let position = c.doc.position(end, c.enc);
        if let Some((r, x)) = c.checked.and_then(|r| r.keyframes.get(i).map(|x| (r, x)))
            && let Some(f) = x.flight_s
        {
            let (label, tip) = if r.stale {
                (
                    format!("⟶ flight {} s (before your latest edit)", num(f)),
                    format!("Flight time {} s, {STALE}.", num(f)),
                )
            } else {
                (
                    format!("⟶ flight {} s", num(f)),
                    format!("Flight time {} s (show time plus the takeoff), from the last check.", num(f)),
                )
            };
            out.push(hint(position, label, tip));
        }
        let using = k.options.iter().any(|o| matches!(o, ast::KeyframeOption::Using(..)));
        if !using && let Some(x) = ir_keyframe(a, k) {
            let n = x.vehicles;
            let of = a.compiled.ir.as_ref().map_or(0, |s| s.fleet.count);
            let label = format!("{n} vehicle{}", if n == 1 { "" } else { "s" });
            let tip = format!("{n} of the fleet's {of} vehicles draw this keyframe (write `using N` to choose).");
            out.push(hint(position, label, tip));
        }
    }
    out
}

fn hint(position: lsp_types::Position, label: String, tooltip: String) -> InlayHint {
    InlayHint {
        position,
        label: InlayHintLabel::String(label),
        kind: Some(InlayHintKind::TYPE),
        text_edits: None,
        tooltip: Some(InlayHintTooltip::MarkupContent(MarkupContent { kind: MarkupKind::Markdown, value: tooltip })),
        padding_left: Some(true),
        padding_right: None,
        data: None,
    }
}

/// The document's lenses: "▶ Preview at 12 s" above each keyframe whose
/// show time is known.
#[must_use]
pub fn code_lens(c: &Ctx<'_>) -> Vec<CodeLens> {
    let a = c.analysis;
    let Some(path) = uri_path(c.uri) else { return vec![] };
    let cwd = std::env::current_dir().ok();
    let (page, built) = preview_page(&path, cwd.as_deref());
    let Some(base) = file_uri(&page.to_string_lossy()) else { return vec![] };
    let mut out = vec![];
    for (i, k) in keyframes(a) {
        let Some(t) = show_time(c, i, k) else { continue };
        let Some((s, e)) = a.local(k.head) else { continue };
        let st = num(t);
        let title = if built {
            format!("▶ Preview at {st} s")
        } else {
            format!("▶ Preview at {st} s (run showc build first)")
        };
        let url = preview_url(base.as_str(), t);
        out.push(CodeLens {
            range: c.doc.range(s, e, c.enc),
            command: Some(Command { title, command: PREVIEW_COMMAND.into(), arguments: Some(vec![url.into()]) }),
            data: None,
        });
    }
    out
}

/// The preview's address at show time `t`, paused there (the page's
/// fragment: `st` is show time).
#[must_use]
pub fn preview_url(page: &str, t: f64) -> String {
    // Millisecond steps: the page's frame clock is finer than any
    // keyframe time written.
    let st = format!("{:.3}", (t * 1000.0).round() / 1000.0);
    let st = st.trim_end_matches('0').trim_end_matches('.');
    format!("{page}#st={st}&paused=1")
}

/// Where `showc build` writes the show's preview, and whether it is there:
/// `build/<file stem>/preview.html` under the folder it runs in (the
/// server's working folder, where the editor started it); failing that,
/// an existing one under the show's own folder (a build run there).
#[must_use]
pub fn preview_page(show: &Path, cwd: Option<&Path>) -> (PathBuf, bool) {
    let stem = show.file_stem().map_or_else(|| "show".into(), |s| s.to_string_lossy().into_owned());
    let rel = Path::new("build").join(stem).join("preview.html");
    let in_cwd = cwd.map(|d| d.join(&rel));
    if let Some(p) = &in_cwd
        && p.is_file()
    {
        return (p.clone(), true);
    }
    if let Some(dir) = show.parent() {
        let p = dir.join(&rel);
        if p.is_file() {
            return (p, true);
        }
    }
    (in_cwd.unwrap_or_else(|| show.parent().unwrap_or(Path::new(".")).join(&rel)), false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_carry_the_show_time_paused() {
        assert_eq!(
            preview_url("file:///x/build/a/preview.html", 12.0),
            "file:///x/build/a/preview.html#st=12&paused=1"
        );
        assert_eq!(preview_url("p", 12.5), "p#st=12.5&paused=1");
        assert_eq!(preview_url("p", 1.0 / 3.0), "p#st=0.333&paused=1");
    }

    #[test]
    fn the_page_is_where_showc_build_writes_it() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let work = dir.path().join("work");
        let shows = dir.path().join("shows");
        std::fs::create_dir_all(&work).unwrap_or_default();
        std::fs::create_dir_all(&shows).unwrap_or_default();
        let show = shows.join("fête.show");
        // Not built: the working folder's build/<stem>/.
        assert_eq!(preview_page(&show, Some(&work)), (work.join("build/fête/preview.html"), false));
        // Built next to the show: that one.
        std::fs::create_dir_all(shows.join("build/fête")).unwrap_or_default();
        std::fs::write(shows.join("build/fête/preview.html"), "").unwrap_or_default();
        assert_eq!(preview_page(&show, Some(&work)), (shows.join("build/fête/preview.html"), true));
        // Built in the working folder: that one first.
        std::fs::create_dir_all(work.join("build/fête")).unwrap_or_default();
        std::fs::write(work.join("build/fête/preview.html"), "").unwrap_or_default();
        assert_eq!(preview_page(&show, Some(&work)), (work.join("build/fête/preview.html"), true));
    }
}
