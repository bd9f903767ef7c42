//! The goals pass resumed from a kept state of its frame loop: after an
//! edit of the last keyframe, the frames before the move toward it are
//! read back, not computed again, and the goals and diagnostics are those
//! of a run without the cache, byte for byte; an edit of the first
//! keyframe resumes nothing, and a damaged state is a miss.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};

use showc::cache::Cache;
use showc::diag::{self, Format};
use showc::driver;
use showc::progress::Progress;
use showc::stage::Stage;

/// The goals pass's run of a show: `goals.json`, the diagnostics in both
/// formats, and the first frame of the move toward the last keyframe (or
/// of its hold, when it has no move).
fn goals(name: &str, text: &str, dir: &Path, cache: &Cache) -> (String, Option<usize>) {
    let mut c = driver::compile_bytes(name, text.as_bytes(), Some(dir.to_path_buf()));
    driver::require_show(&mut c);
    let passes = driver::run_passes_cached(&mut c, Stage::Viewpoint, &Progress::default(), cache);
    c.diags.sort();
    let human = diag::render(&c.diags, &c.sources, Format::Human { colour: false });
    let json = diag::render(&c.diags, &c.sources, Format::Json);
    let file = passes.goals.as_ref().map(|g| showc::goals::to_json(g).unwrap()).unwrap_or_default();
    let last_move = c.ir.as_ref().and_then(|ir| {
        let k = ir.timeline.keyframes.len().checked_sub(1)?;
        ir.timeline.frames.iter().position(|f| f.toward == Some(k) || f.keyframe == k)
    });
    (format!("{file}\n{human}\n{json}\nstages: {:?}", c.stages), last_move)
}

/// The show with the position of the last placement (the last keyframe's)
/// raised by a metre.
fn raise_last(text: &str) -> Option<String> {
    let at = text.rfind(" at (")?;
    let close = at + text[at..].find(')')?;
    let inside = &text[at + 5..close];
    let (head, z) = inside.rsplit_once(", ")?;
    let value: f64 = z.strip_suffix(" m")?.parse().ok()?;
    Some(format!("{}{head}, {} m{}", &text[..at + 5], value + 1.0, &text[close..]))
}

fn shows() -> Vec<PathBuf> {
    in_folders(&["shows/paper", "shows/examples"])
}

fn in_folders(folders: &[&str]) -> Vec<PathBuf> {
    let mut out = vec![];
    for folder in folders {
        for e in std::fs::read_dir(common::root().join(folder)).unwrap().flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "show") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn an_edit_of_the_last_keyframe_resumes_before_its_move_and_gives_the_goals_of_a_run_without_the_cache() {
    assert!(resumes(&shows()) >= 4, "shows of several keyframes resumed");
}

/// The goals pass's own diagnostics of the frames before the edit (a
/// shape too small, with the counts and scales its fix queries checked on
/// the whole edited show) are those of a run without the cache.
#[test]
fn the_diagnostics_of_the_frames_read_back_are_a_run_without_the_cache() {
    assert!(resumes(&in_folders(&["tests/ui/goals"])) >= 2, "UI cases of several keyframes resumed");
}

/// Runs each show, then its last keyframe raised with the same cache and
/// without one; how many resumed.
fn resumes(shows: &[PathBuf]) -> usize {
    let mut resumed = 0;
    for path in shows {
        let text = std::fs::read_to_string(path).unwrap();
        let name = path.to_string_lossy().into_owned();
        let dir = path.parent().unwrap();
        let cache = Cache::memory();
        let (_, before) = goals(&name, &text, dir, &cache);
        let kept = cache.take_stats();
        let Some(edited) = raise_last(&text) else { continue };
        let (fresh, last_move) = goals(&name, &edited, dir, &Cache::off());
        let (again, _) = goals(&name, &edited, dir, &cache);
        let stats = cache.take_stats();
        assert_eq!(again, fresh, "{name}: the resumed goals are a run's without the cache");
        assert_eq!(before, last_move, "{name}: the edit keeps the timeline");
        let Some(last_move) = last_move else { continue };
        if last_move == 0 {
            // One keyframe: nothing before it to keep.
            assert_eq!(kept.prefixes_kept, 0, "{name}");
            assert_eq!(stats.resumed_at, None, "{name}");
            continue;
        }
        assert!(kept.prefixes_kept > 0, "{name}: the first run keeps its states");
        assert_eq!(stats.resumed_at, Some(last_move), "{name}: resumed at the move toward the last keyframe");
        assert!(stats.misses.contains(&Stage::Goals), "{name}: the edited show's goals are computed");
        // The same edit with the text moved before every keyframe: the
        // states' spans are read back at the new offsets.
        let cache = Cache::memory();
        let _ = goals(&name, &text, dir, &cache);
        let _ = cache.take_stats();
        let moved = format!("// text moved by a line\n{edited}");
        let (fresh, _) = goals(&name, &moved, dir, &Cache::off());
        let (again, _) = goals(&name, &moved, dir, &cache);
        assert_eq!(again, fresh, "{name}: moved text, resumed");
        assert_eq!(cache.take_stats().resumed_at, Some(last_move), "{name}: moved text keeps the states' keys");
        resumed += 1;
    }
    resumed
}

#[test]
fn an_edit_of_the_first_keyframe_resumes_nothing() {
    let path = common::root().join("shows/paper/fig5_sphere_square.show");
    let text = std::fs::read_to_string(&path).unwrap();
    let name = path.to_string_lossy().into_owned();
    let dir = path.parent().unwrap();
    let cache = Cache::memory();
    let _ = goals(&name, &text, dir, &cache);
    assert!(cache.take_stats().prefixes_kept > 0);
    let first = "ball at (0 m, 0 m, 10 m)";
    assert!(text.contains(first));
    let edited = text.replacen(first, "ball at (0 m, 0 m, 11 m)", 1);
    let (again, _) = goals(&name, &edited, dir, &cache);
    let stats = cache.take_stats();
    assert_eq!(stats.resumed_at, None, "no frame before the first keyframe's is the same");
    assert!(stats.misses.contains(&Stage::Goals));
    assert_eq!(again, goals(&name, &edited, dir, &Cache::off()).0);
}

#[test]
fn a_damaged_state_is_a_miss() {
    let path = common::root().join("shows/paper/fig5_sphere_square.show");
    let text = std::fs::read_to_string(&path).unwrap();
    let name = path.to_string_lossy().into_owned();
    let dir = path.parent().unwrap();
    let edited = raise_last(&text).unwrap();
    let fresh = goals(&name, &edited, dir, &Cache::off()).0;
    // On disk only, so that what is read is what the file holds.
    let folder = tempfile::tempdir().unwrap();
    let cache = Cache::with_dir(folder.path().to_path_buf(), 1 << 30, false);
    let _ = goals(&name, &text, dir, &cache);
    let kept = cache.take_stats().prefixes_kept;
    assert!(kept > 0);
    let mut entries = vec![];
    let mut stack = vec![folder.path().to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() { stack.push(p) } else { entries.push(p) }
        }
    }
    assert!(entries.len() > kept, "the states and the passes' results are files: {}", entries.len());
    // One byte flipped in the middle of every entry: a state that still
    // decodes would resume the run wrongly.
    for p in &entries {
        let mut bytes = std::fs::read(p).unwrap();
        let mid = bytes.len() / 2;
        bytes[mid] ^= 0x10;
        std::fs::write(p, bytes).unwrap();
    }
    let (again, _) = goals(&name, &edited, dir, &cache);
    assert_eq!(cache.take_stats().resumed_at, None, "a damaged state is not read");
    assert_eq!(again, fresh);
    // Cut short: the same.
    let _ = goals(&name, &text, dir, &Cache::off());
    for p in &entries {
        let bytes = std::fs::read(p).unwrap();
        std::fs::write(p, &bytes[..bytes.len() * 2 / 3]).unwrap();
    }
    let (again, _) = goals(&name, &edited, dir, &cache);
    assert_eq!(cache.take_stats().resumed_at, None);
    assert_eq!(again, fresh);
}

/// The states are kept without the colours (as every pass's result is):
/// an edit of the colours of the earlier keyframes and of the last one's
/// shape resumes too, its frames lit again for the edited show.
#[test]
fn an_edit_of_earlier_colours_resumes_and_lights_the_frames_read_back_anew() {
    let path = common::root().join("shows/paper/fig5_sphere_square.show");
    let text = std::fs::read_to_string(&path).unwrap();
    let name = path.to_string_lossy().into_owned();
    let dir = path.parent().unwrap();
    let cache = Cache::memory();
    let (_, last_move) = goals(&name, &text, dir, &cache);
    let _ = cache.take_stats();
    let colour = "color #ff8800";
    assert!(text.contains(colour));
    let edited = raise_last(&text).unwrap().replacen(colour, "color #0088ff", 1);
    let (fresh, _) = goals(&name, &edited, dir, &Cache::off());
    assert!(fresh.contains("0.5333333333333333"), "the new colour is in goals.json");
    let (again, _) = goals(&name, &edited, dir, &cache);
    assert_eq!(cache.take_stats().resumed_at, last_move);
    assert_eq!(again, fresh);
}
