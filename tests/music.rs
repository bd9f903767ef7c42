//! The soundtrack: `showc beats` on click tracks of known tempo (WAV,
//! made here) and on the MP3 fixture, its errors; a show's `music`, bars
//! and beats lowered to seconds; the music file an input (its bytes in the
//! IR's hash); the `.skyc`'s `media.audio` and the preview's `<audio>`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::Read as _;
use std::path::Path;

use common::{root, showc, wav};
use serde_json::Value;
use showc::driver;

fn beats_json(file: &Path, cwd: &Path) -> Value {
    let out = showc(&["beats", file.to_str().unwrap(), "--format", "json"], cwd);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn click_tracks_of_known_tempo_give_it_and_their_beats() {
    let dir = tempfile::tempdir().unwrap();
    let rate = 22_050;
    for (i, &(bpm, first, noise)) in
        [(70.0, 0.35, 0.02f32), (96.0, 1.1, 0.05), (120.0, 0.48, 0.0), (145.0, 0.9, 0.1), (180.0, 0.2, 0.05)]
            .iter()
            .enumerate()
    {
        let samples = showc::music::beats::click_track(bpm, first, 16.0, noise, rate, i as u64 + 7);
        let path = dir.path().join(format!("click{i}.wav"));
        std::fs::write(&path, wav(&samples, rate)).unwrap();
        let v = beats_json(&path, dir.path());
        let tempo = v["tempo_bpm"].as_f64().unwrap();
        assert!((tempo - bpm).abs() < 0.1, "{bpm} bpm: {tempo}");
        let down = v["downbeat_s"].as_f64().unwrap();
        assert!((down - first).abs() < 0.005, "{bpm} bpm: first beat {down} s, not {first} s");
        let period = 60.0 / bpm;
        for b in v["beats_s"].as_array().unwrap() {
            let b = b.as_f64().unwrap();
            let k = ((b - first) / period).round();
            assert!((b - (first + k * period)).abs() < 0.005, "{bpm} bpm: a beat at {b} s");
        }
        // The line a show pastes says the same.
        let line = v["line"].as_str().unwrap();
        assert!(line.starts_with("tempo ") && line.contains(" bpm downbeat ") && line.ends_with(" s"), "{line}");
    }
}

#[test]
fn the_mp3_fixture_decodes_and_prints_its_tempo_line() {
    let r = root();
    let out = showc(&["beats", "tests/fixtures/music/click120.mp3"], &r);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    // The clicks are every 0.5 s from 0.5 s, 0.129 s late by LAME's delay
    // (tests/fixtures/music/README.md).
    let line = String::from_utf8_lossy(&out.stdout).to_string();
    let rest = line.strip_prefix("tempo 120 bpm downbeat ").unwrap_or_else(|| panic!("{line}"));
    let down: f64 = rest.trim_end().strip_suffix(" s").unwrap().parse().unwrap();
    assert!((down - 0.629).abs() < 0.015, "{line}");
}

#[test]
fn unreadable_and_undecodable_files_are_exit_2_with_their_codes() {
    let r = root();
    for (file, code) in
        [("no/such/track.mp3", "showc::beats::unreadable"), ("tests/ui/music/broken.mp3", "showc::beats::undecodable")]
    {
        let out = showc(&["beats", file, "--format", "json"], &r);
        assert_eq!(out.status.code(), Some(2), "{file}");
        let err: Value = serde_json::from_slice(out.stderr.split(|&b| b == b'\n').next().unwrap()).unwrap();
        assert_eq!(err["code"], code);
        assert!(err["help"].as_str().is_some());
        assert!(out.stdout.is_empty());
    }
    let dir = tempfile::tempdir().unwrap();
    let silent = dir.path().join("silence.wav");
    std::fs::write(&silent, wav(&vec![0.0; 22_050 * 6], 22_050)).unwrap();
    let out = showc(&["beats", silent.to_str().unwrap(), "--format", "json"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("showc::beats::none"));
}

const SHOW: &str = r#"import std::vehicles::paper_quadrotor
import std::shapes::sphere

show "Bars" {
    fleet 4 × paper_quadrotor
    music "track.mp3" offset 1.5 s
    tempo 120 bpm meter 3/4 downbeat 0.25 s
    at bar 1 { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }
    at bar 3 { sphere(radius: 3 m) at (4 m, 0 m, 10 m) }
    at beat 13 { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }
}
"#;

fn show_dir(show: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(root().join("shows/assets/pulse120.mp3"), dir.path().join("track.mp3")).unwrap();
    std::fs::write(dir.path().join("show.show"), show).unwrap();
    dir
}

#[test]
fn bars_and_beats_are_lowered_to_show_seconds() {
    let dir = show_dir(SHOW);
    let c = driver::compile_file(&dir.path().join("show.show"));
    let ir = c.ir.as_ref().unwrap_or_else(|| panic!("{:?}", c.diags));
    let times: Vec<f64> = ir.timeline.keyframes.iter().map(|k| k.time).collect();
    // offset 1.5 s + downbeat 0.25 s; 3 beats a bar at 0.5 s a beat.
    assert_eq!(times, vec![1.75, 1.75 + 6.0 * 0.5, 1.75 + 12.0 * 0.5]);
    let m = ir.music.as_ref().unwrap();
    assert_eq!(m.offset_s, 1.5);
    let f = m.file.as_ref().unwrap();
    assert_eq!(f.format, showc::music::AudioFormat::Mp3);
    assert!((f.duration_s - 24.192).abs() < 0.01, "{}", f.duration_s);
    // The keyframe's diagnostics point at its `at bar 3`.
    let head = ir.timeline.keyframes[1].span;
    let text = &SHOW[head.start as usize..head.end as usize];
    assert_eq!(text, "at bar 3");
    // The music file is an input, and its bytes are in the IR.
    assert!(c.inputs().iter().any(|p| p.ends_with("track.mp3")), "{:?}", c.inputs());
    let before = ron::to_string(ir).unwrap();
    let mut bytes = std::fs::read(dir.path().join("track.mp3")).unwrap();
    let n = bytes.len();
    bytes[n - 10] ^= 0x55;
    std::fs::write(dir.path().join("track.mp3"), &bytes).unwrap();
    let again = driver::compile_file(&dir.path().join("show.show"));
    let after = ron::to_string(again.ir.as_ref().unwrap()).unwrap();
    assert_ne!(before, after, "a changed track changes the IR (and so the cache keys)");
}

#[test]
fn the_music_syntax_formats_canonically_and_round_trips() {
    let messy = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nshow \"M\" {\n    fleet 4 × paper_quadrotor\n    music   \"track.mp3\"   offset   2 s\n    tempo 96 bpm   downbeat 0.5 s   meter 6 / 8\n    at  bar  2 { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }\n    at beat 9.5 { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }\n}\n";
    let want = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nshow \"M\" {\n    fleet 4 × paper_quadrotor\n    music \"track.mp3\" offset 2 s\n    tempo 96 bpm downbeat 0.5 s meter 6/8\n    at bar 2 {\n        sphere(radius: 3 m) at (0 m, 0 m, 10 m)\n    }\n    at beat 9.5 {\n        sphere(radius: 3 m) at (0 m, 0 m, 10 m)\n    }\n}\n";
    let dir = show_dir(messy);
    let path = dir.path().join("show.show");
    let out = showc(&["fmt", path.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(&path).unwrap(), want);
    let out = showc(&["fmt", "--check", path.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(0));
    let list = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nshow \"M\" {\n    fleet 4 × paper_quadrotor\n    beats [0.5 s, 1 s, 1.5 s] meter 3/4\n    at beat 2 {\n        sphere(radius: 3 m) at (0 m, 0 m, 10 m)\n    }\n}\n";
    std::fs::write(&path, list).unwrap();
    let out = showc(&["fmt", "--check", path.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    // A name spelt like the new words still works as a name.
    let names = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nshow \"M\" {\n    fleet 4 × paper_quadrotor\n    let bar = 2 s\n    let tempo = (0 m, 0 m, 10 m)\n    at 0 s { sphere(radius: 3 m) at tempo }\n    at bar { sphere(radius: 2 m) at tempo }\n}\n";
    std::fs::write(&path, names).unwrap();
    let c = driver::compile_file(&path);
    assert!(c.ir.is_some(), "{:?}", c.diags);
}

#[test]
fn the_skyc_carries_the_mp3_and_the_preview_plays_it() {
    let dir = show_dir(SHOW);
    let out_dir = dir.path().join("out");
    let out = showc(&["build", "show.show", "-o", out_dir.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let f = std::fs::File::open(out_dir.join("show.skyc")).unwrap();
    let mut z = zip::ZipArchive::new(f).unwrap();
    let mut main = String::new();
    z.by_name("show.json").unwrap().read_to_string(&mut main).unwrap();
    let v: Value = serde_json::from_str(&main).unwrap();
    let audio = &v["media"]["audio"];
    assert_eq!(audio["mediaType"], "audio/mpeg");
    assert_eq!(audio["filename"], "track.mp3");
    let entry = audio["data"]["$ref"].as_str().unwrap().trim_start_matches("./").to_string();
    let mut mp3 = vec![];
    z.by_name(&entry).unwrap().read_to_end(&mut mp3).unwrap();
    assert_eq!(mp3, std::fs::read(dir.path().join("track.mp3")).unwrap());
    // The start on the file's clock: the first keyframe's cue time less its
    // show time, plus the offset.
    let report: Value = serde_json::from_slice(&std::fs::read(out_dir.join("report.json")).unwrap()).unwrap();
    let start = report["show_start_s"].as_f64().unwrap();
    assert!((audio["startTime"].as_f64().unwrap() - (start + 1.5)).abs() < 1e-6, "{audio} vs {start}");
    // showc verify reads the file with its audio.
    let out = showc(
        &["verify", out_dir.join("show.skyc").to_str().unwrap(), "-o", dir.path().join("v").to_str().unwrap()],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    // It says the preview plays the track, and from when.
    let said = String::from_utf8_lossy(&out.stderr);
    let line = format!(
        "the preview plays track.mp3 (MP3, 24.2 s) from {} s, the file's startTime",
        showc::text::fmt_num(audio["startTime"].as_f64().unwrap())
    );
    assert!(said.contains(&line), "{said}");
    // The preview embeds the track with its start.
    let page = std::fs::read_to_string(out_dir.join("preview.html")).unwrap();
    assert!(page.contains("<audio id=\"showc-audio\" preload=\"auto\" src=\"data:audio/mpeg;base64,"));
    let built = embedded_audio(&page).unwrap();
    assert_eq!(built.1, mp3);
    assert!((built.0["start"].as_f64().unwrap() - (start + 1.5)).abs() < 1e-6, "{}", built.0);
    // So does showc verify's, from the .skyc's media.audio: the same bytes,
    // name, length and start (the file's clock is the flight time).
    let page = std::fs::read_to_string(dir.path().join("v/preview.html")).unwrap();
    let (meta, bytes) = embedded_audio(&page).expect("showc verify's preview has no soundtrack");
    assert_eq!(bytes, mp3);
    assert_eq!(meta["name"], "track.mp3");
    assert_eq!(meta["mime"], "audio/mpeg");
    assert_eq!(meta["start"].as_f64(), audio["startTime"].as_f64(), "{meta}");
    assert!((meta["duration"].as_f64().unwrap() - built.0["duration"].as_f64().unwrap()).abs() < 1e-9, "{meta}");
}

/// The soundtrack a preview page embeds: its meta (name, MIME, start,
/// duration) and the bytes of its data: URL.
fn embedded_audio(page: &str) -> Option<(Value, Vec<u8>)> {
    use base64::Engine as _;
    let src = page.split("<audio id=\"showc-audio\" preload=\"auto\" src=\"data:").nth(1)?;
    let b64 = src.split_once(";base64,")?.1.split('"').next()?;
    let bytes = base64::engine::general_purpose::STANDARD.decode(b64).ok()?;
    let meta =
        page.split("<script type=\"application/json\" id=\"showc-audio-meta\">").nth(1)?.split("</script>").next()?;
    Some((serde_json::from_str(meta).ok()?, bytes))
}

#[test]
fn a_wav_soundtrack_stays_out_of_the_skyc_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let samples = showc::music::beats::click_track(120.0, 0.5, 30.0, 0.02, 8000, 3);
    std::fs::write(dir.path().join("track.wav"), wav(&samples, 8000)).unwrap();
    std::fs::write(dir.path().join("show.show"), SHOW.replace("track.mp3", "track.wav")).unwrap();
    let out_dir = dir.path().join("out");
    let out = showc(&["build", "show.show", "-o", out_dir.to_str().unwrap(), "--format", "json"], dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("showc::music::not_in_skyc"));
    let f = std::fs::File::open(out_dir.join("show.skyc")).unwrap();
    let mut z = zip::ZipArchive::new(f).unwrap();
    let mut main = String::new();
    z.by_name("show.json").unwrap().read_to_string(&mut main).unwrap();
    assert!(!main.contains("\"media\""));
    assert!((0..z.len()).all(|i| !z.by_index(i).unwrap().name().starts_with("media/")));
    let page = std::fs::read_to_string(out_dir.join("preview.html")).unwrap();
    assert!(page.contains("src=\"data:audio/wav;base64,"));
}

#[test]
fn a_show_without_music_has_no_audio_in_its_outputs() {
    let plain = SHOW.replace("    music \"track.mp3\" offset 1.5 s\n", "");
    assert!(!plain.contains("music"));
    let dir = show_dir(&plain);
    let out_dir = dir.path().join("out");
    let out = showc(&["build", "show.show", "-o", out_dir.to_str().unwrap()], dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let page = std::fs::read_to_string(out_dir.join("preview.html")).unwrap();
    assert!(!page.contains("showc-audio"));
}
