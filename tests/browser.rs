//! The pages showc writes, loaded in headless Chromium (tests/common/
//! browser.rs): report.html asks for nothing and says nothing, and every
//! plot it carries is drawn.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::browser::{Browser, file_url};

/// fig5's report.html, built by the binary.
fn fig5_report(dir: &std::path::Path) -> std::path::PathBuf {
    let show = common::root().join("shows/paper/fig5_sphere_square.show");
    let out = dir.join("out");
    let o = common::showc(&["build", "-q", show.to_str().unwrap(), "-o", out.to_str().unwrap()], dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out.join("report.html")
}

#[test]
fn report_html_loads_without_a_request_or_a_console_message_and_draws_every_plot() {
    let Some(mut b) = Browser::or_skip("report_html_loads_without_a_request_or_a_console_message") else { return };
    let dir = tempfile::tempdir().unwrap();
    let html = fig5_report(dir.path());
    let text = std::fs::read_to_string(&html).unwrap();
    let page = b.open(&file_url(&html), 1280, 900).unwrap();
    let faults = b.faults(&page);
    assert!(faults.is_empty(), "report.html: {faults:#?}");
    // Every inline SVG of the file is in the document Chromium built, with
    // a size: a plot the parser dropped or drew empty fails.
    let want = text.matches("<svg").count();
    assert!(want > 0);
    let drawn = b
        .eval(&page, "[...document.querySelectorAll('svg')].filter(s => { const r = s.getBoundingClientRect(); return r.width > 0 && r.height > 0; }).length")
        .unwrap();
    assert_eq!(drawn.as_u64(), Some(want as u64), "plots drawn with a size");
    // The verdict comes first on the page.
    let verdict = b.eval(&page, "document.body.innerText.slice(0, 400)").unwrap();
    assert!(verdict.as_str().unwrap().contains("pass") || verdict.as_str().unwrap().contains("Pass"), "{verdict}");
}

#[test]
fn a_page_that_fetches_or_logs_is_caught() {
    // The harness itself: a page that logs and asks for a URL must show
    // both, or the tests above prove nothing.
    let Some(mut b) = Browser::or_skip("a_page_that_fetches_or_logs_is_caught") else { return };
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("bad.html");
    std::fs::write(
        &html,
        "<!doctype html><html><body><img src='http://example.invalid/x.png'><script>console.log('hello'); \
         const c = document.createElement('canvas'); window.gl = !!c.getContext('webgl2');</script></body></html>",
    )
    .unwrap();
    let page = b.open(&file_url(&html), 400, 300).unwrap();
    let faults = b.faults(&page);
    assert!(faults.iter().any(|f| f.contains("console.log") && f.contains("hello")), "{faults:#?}");
    assert!(faults.iter().any(|f| f.contains("request: http://example.invalid/x.png")), "{faults:#?}");
    // WebGL 2 is there (SwiftShader), which the preview needs.
    assert_eq!(b.eval(&page, "window.gl").unwrap(), serde_json::json!(true));
}

// ---------------------------------------------------------------------------
// preview.html

/// A show built twice: by the library (for the positions the tests expect)
/// and by the binary (the page under test).
struct Built {
    _dir: tempfile::TempDir,
    preview: std::path::PathBuf,
    /// Every vehicle's trajectory (the final splines).
    splines: Vec<showc::spline::Spline>,
    /// The first viewpoint's position.
    viewpoint: [f64; 3],
    /// Its camera's vertical field of view, degrees, as the page reads it
    /// (the scene's `fovDeg`).
    fov_deg: f64,
    /// The flight time of show time 0.
    show_start: f64,
    /// The verification's findings: (flight time, from, to, the vehicles).
    violations: Vec<(f64, f64, f64, Vec<usize>)>,
}

fn built(rel: &str) -> Built {
    let show = common::root().join(rel);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let _ = common::showc(&["build", "-q", show.to_str().unwrap(), "-o", out.to_str().unwrap()], dir.path());
    let preview = out.join("preview.html");
    assert!(preview.is_file(), "{rel}: no preview.html");
    let mut c = showc::driver::compile_file(&show);
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Verify);
    let ir = c.ir.as_ref().unwrap();
    let splines = passes.splines.as_ref().unwrap().vehicles.iter().map(|v| v.spline.clone()).collect();
    let violations = passes
        .verified
        .as_ref()
        .map(|v| v.verification.violations.iter().map(|x| (x.t_s, x.from_s, x.to_s, x.vehicles.clone())).collect())
        .unwrap_or_default();
    Built {
        _dir: dir,
        preview,
        splines,
        viewpoint: ir.viewpoints[0].position,
        fov_deg: showc::preview::of_build(ir, &passes).unwrap().viewpoints[0].fov_deg,
        show_start: passes.plan.as_ref().unwrap().show_start(),
        violations,
    }
}

/// The perspective camera of the preview chapter (book/src/preview.md),
/// computed here from the show, not read from the page.
struct Camera {
    eye: nalgebra::Vector3<f64>,
    r: nalgebra::Vector3<f64>,
    u: nalgebra::Vector3<f64>,
    d: nalgebra::Vector3<f64>,
    f: f64,
    w: f64,
    h: f64,
}

impl Camera {
    /// `cam=audience`: eye the first viewpoint, target the centre of the
    /// box of every trajectory piece's end points, the viewpoint's field of
    /// view, up +z.
    fn audience(b: &Built, w: f64, h: f64) -> Camera {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for s in &b.splines {
            for k in 0..s.segments() {
                let p = s.piece(k);
                for q in [p.ctrl[0], p.ctrl[3]] {
                    for a in 0..3 {
                        lo[a] = lo[a].min(q[a]);
                        hi[a] = hi[a].max(q[a]);
                    }
                }
            }
        }
        let target = nalgebra::Vector3::from_fn(|a, _| (lo[a] + hi[a]) / 2.0);
        let eye = nalgebra::Vector3::from(b.viewpoint);
        let d = (target - eye).normalize();
        let r = d.cross(&nalgebra::Vector3::z()).normalize();
        let u = r.cross(&d);
        Camera { eye, r, u, d, f: 1.0 / (b.fov_deg / 2.0).to_radians().tan(), w, h }
    }

    /// Where `p` is drawn, CSS pixels from the top left; `None` behind.
    fn pixel(&self, p: [f64; 3]) -> Option<(f64, f64, f64)> {
        let q = nalgebra::Vector3::from(p) - self.eye;
        let z = q.dot(&self.d);
        if z <= 0.0 {
            return None;
        }
        let x = self.f * self.h / self.w * q.dot(&self.r) / z;
        let y = self.f * q.dot(&self.u) / z;
        Some(((x + 1.0) / 2.0 * self.w, (1.0 - y) / 2.0 * self.h, z))
    }

    /// A drone's disc diameter at depth `z`, CSS pixels.
    fn disc(&self, z: f64) -> f64 {
        (0.25 * self.f * self.h / (2.0 * z)).max(4.0)
    }
}

const W: u32 = 800;
const H: u32 = 600;

/// Opens the preview at `fragment` and waits until it is drawn.
fn open_preview(b: &mut Browser, built: &Built, fragment: &str) -> common::browser::Page {
    let url = format!("{}#{fragment}", file_url(&built.preview));
    let page = b.open(&url, W, H).unwrap();
    b.eval(&page, "window.showcPreview.ready.then(() => true)").unwrap();
    page
}

/// How much brighter than the background a pixel is (its brightest channel).
fn lift(img: &common::browser::Image, bg: [u8; 4], x: i64, y: i64) -> i32 {
    img.at(x, y).map_or(0, |p| (0..3).map(|c| i32::from(p[c]) - i32::from(bg[c])).max().unwrap_or(0))
}

#[test]
fn the_preview_draws_every_drone_where_the_show_puts_it_and_nothing_elsewhere() {
    let Some(mut b) = Browser::or_skip("the_preview_draws_every_drone_where_the_show_puts_it") else { return };
    let built = built("shows/paper/fig5_sphere_square.show");
    // Half way between the first two keyframes: every drone moving at
    // about 2 m/s, so a second off would move it by tens of pixels.
    let t = built.show_start + 2.5;
    let page = open_preview(&mut b, &built, &format!("t={t}&cam=audience&ui=0"));
    let faults = b.faults(&page);
    assert!(faults.is_empty(), "{faults:#?}");
    let img = b.screenshot(&page).unwrap();
    assert_eq!((img.width, img.height), (W, H));
    let cam = Camera::audience(&built, f64::from(W), f64::from(H));
    // The page's own account agrees with ours (a mismatch here says which
    // of time, position or camera is wrong before the pixels do).
    let api_t = b.eval(&page, "showcPreview.time()").unwrap().as_f64().unwrap();
    assert!((api_t - t).abs() < 1e-3, "time {api_t} vs {t}");
    let expected: Vec<[f64; 3]> = built.splines.iter().map(|s| s.position(t)).collect();
    let drawn = b.eval(&page, "showcPreview.positions()").unwrap();
    assert_eq!(drawn.as_array().map(Vec::len), Some(expected.len()), "a position for every vehicle");
    for (i, (e, d)) in expected.iter().zip(drawn.as_array().unwrap()).enumerate() {
        for a in 0..3 {
            let got = d[a].as_f64().unwrap();
            assert!((got - e[a]).abs() < 2e-3, "vehicle {i} axis {a}: drawn at {got}, the show has {}", e[a]);
        }
    }
    let bg = img.at(2, 2).unwrap();
    let spots: Vec<(f64, f64, f64)> = expected.iter().filter_map(|p| cam.pixel(*p)).collect();
    assert_eq!(spots.len(), expected.len(), "every drone in front of the camera");
    let evidence = std::env::temp_dir().join("showc-preview-fig5.png");
    // Every drone is drawn at its projection.
    for (i, &(x, y, _)) in spots.iter().enumerate() {
        assert!(x > 3.0 && y > 3.0 && x < f64::from(W) - 3.0 && y < f64::from(H) - 3.0, "drone {i} off screen");
        #[allow(clippy::cast_possible_truncation)]
        let best = (-1..=1)
            .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
            .map(|(dx, dy)| lift(&img, bg, x.round() as i64 + dx, y.round() as i64 + dy))
            .max()
            .unwrap();
        if best < 60 {
            img.save(&evidence).unwrap();
        }
        assert!(best >= 60, "drone {i}: nothing lit at ({x:.1}, {y:.1}); screenshot {}", evidence.display());
    }
    // And nothing is lit away from them: a wrong camera or time would light
    // pixels where no drone is.
    let mut lit = 0;
    let mut stray = vec![];
    for y in 0..i64::from(H) {
        for x in 0..i64::from(W) {
            if lift(&img, bg, x, y) < 60 {
                continue;
            }
            lit += 1;
            #[allow(clippy::cast_precision_loss)]
            let near = spots.iter().any(|&(sx, sy, z)| {
                let r = cam.disc(z) / 2.0 + 2.0;
                (sx - x as f64).hypot(sy - y as f64) <= r
            });
            if !near {
                stray.push((x, y));
            }
        }
    }
    if !stray.is_empty() {
        img.save(&evidence).unwrap();
    }
    assert!(lit >= spots.len(), "{lit} lit pixels for {} drones", spots.len());
    assert!(
        stray.is_empty(),
        "{} lit pixels away from every drone, e.g. {:?}; screenshot {}",
        stray.len(),
        &stray[..stray.len().min(5)],
        evidence.display()
    );
    let late = b.faults(&page);
    assert!(late.is_empty(), "after the screenshot: {late:#?}");
}

#[test]
fn a_failing_shows_preview_draws_its_violation_at_its_instant_and_only_then() {
    let Some(mut b) = Browser::or_skip("a_failing_shows_preview_draws_its_violation") else { return };
    let built = built("tests/ui/verify/packed_launch.show");
    // The last finding (in the landing), drawn while the time is in its
    // stretch beyond the limit.
    let (t, _, _, pair) = built.violations.last().cloned().expect("the show fails its clearance check");
    let cam = Camera::audience(&built, f64::from(W), f64::from(H));
    let mid: [f64; 3] = {
        let (a, c) = (built.splines[pair[0]].position(t), built.splines[pair[1]].position(t));
        std::array::from_fn(|k| (a[k] + c[k]) / 2.0)
    };
    let (mx, my, _) = cam.pixel(mid).expect("the pair in front of the audience");
    // Red: the marks of a finding (the drones of this show are blue, and
    // dim grey while their lights are off).
    let red_near = |img: &common::browser::Image| {
        let mut n = 0;
        for dy in -40..=40 {
            for dx in -40..=40 {
                #[allow(clippy::cast_possible_truncation)]
                if let Some(p) = img.at(mx.round() as i64 + dx, my.round() as i64 + dy) {
                    if p[0] > 170 && p[1] < 110 && p[2] < 110 {
                        n += 1;
                    }
                }
            }
        }
        n
    };
    let page = open_preview(&mut b, &built, &format!("t={t}&cam=audience"));
    let faults = b.faults(&page);
    assert!(faults.is_empty(), "{faults:#?}");
    assert_eq!(b.eval(&page, "showcPreview.verified").unwrap(), serde_json::json!(false));
    let found = b.eval(&page, "showcPreview.findings()").unwrap();
    let list = found.as_array().unwrap();
    assert_eq!(list.len(), built.violations.len(), "every finding listed");
    assert!(
        list.iter().any(|f| (f["t"].as_f64().unwrap() - t).abs() < 1e-3
            && f["vehicles"] == serde_json::json!(pair)
            && f["kind"] == "clearance"),
        "{found}"
    );
    let at = b.screenshot(&page).unwrap();
    let evidence = std::env::temp_dir().join("showc-preview-violation.png");
    let n_at = red_near(&at);
    if n_at < 10 {
        at.save(&evidence).unwrap();
    }
    assert!(n_at >= 10, "no red mark near the pair at ({mx:.0}, {my:.0}) at {t} s; screenshot {}", evidence.display());
    // During the takeoff, outside every finding's stretch, no mark there.
    let early = 1.0;
    assert!(built.violations.iter().all(|v| early < v.1 - 0.25 || early > v.2 + 0.25));
    b.eval(&page, &format!("showcPreview.setTime({early}).then(() => true)")).unwrap();
    let before = b.screenshot(&page).unwrap();
    let n_before = red_near(&before);
    if n_before > 0 {
        before.save(&evidence).unwrap();
    }
    assert_eq!(
        n_before,
        0,
        "a red mark near the pair at {early} s, long before the violation; screenshot {}",
        evidence.display()
    );
    let late = b.faults(&page);
    assert!(late.is_empty(), "after seeking: {late:#?}");
}

/// The book's picture of the preview (book/src/figures/preview.png): fig5
/// from its audience at show time 7.5 s, with the controls. Written where
/// `SHOWC_SCREENSHOT_OUT` says (`scripts/screenshot_preview.sh` sets it);
/// always checked for the drones drawn in their colour.
#[test]
fn the_books_screenshot_of_the_preview_shows_the_fleet_lit() {
    let Some(mut b) = Browser::or_skip("the_books_screenshot_of_the_preview") else { return };
    let built = built("shows/paper/fig5_sphere_square.show");
    let page = open_preview(&mut b, &built, "st=7.5&cam=audience");
    let faults = b.faults(&page);
    assert!(faults.is_empty(), "{faults:#?}");
    let img = b.screenshot(&page).unwrap();
    // The sphere is orange (#ff8800): its discs' pixels are there.
    let orange = img.rgba.chunks(4).filter(|p| p[0] > 200 && p[1] > 90 && p[1] < 170 && p[2] < 60).count();
    assert!(orange >= 15 * 8, "{orange} orange pixels for 15 drones");
    if let Some(out) = std::env::var_os("SHOWC_SCREENSHOT_OUT") {
        img.save(std::path::Path::new(&out)).unwrap();
    }
    let late = b.faults(&page);
    assert!(late.is_empty(), "after the screenshot: {late:#?}");
}

/// A fragment the page cannot read (a broken escape, an empty or hex time)
/// is left out: the page still opens, plays from the start, and says
/// nothing in the console.
#[test]
fn a_malformed_fragment_is_ignored_not_an_error() {
    let Some(mut b) = Browser::or_skip("a_malformed_fragment_is_ignored_not_an_error") else { return };
    let built = built("shows/paper/fig5_sphere_square.show");
    for fragment in ["t=%E0&cam=%", "t=&st=0x10", "t=12.5.3&paused=1"] {
        let page = open_preview(&mut b, &built, fragment);
        let faults = b.faults(&page);
        assert!(faults.is_empty(), "#{fragment}: {faults:#?}");
        // A time misread from these would be 12.5 s or more (12.5 from
        // `12.5.3`, 16 from `0x10`); the page plays in real time from 0,
        // so below 10 s however slowly the machine lets it start.
        let t = b.eval(&page, "showcPreview.time()").unwrap().as_f64().unwrap();
        assert!(t < 10.0, "#{fragment}: no time was given, yet the page is at {t} s");
        b.close(&page).unwrap();
    }
}

/// `showc watch`'s page: opened at a time, paused, from an orbit camera
/// the user then zooms; an edit of the show reloads the page with the new
/// build, at the same time, from the same camera, still paused; a broken
/// edit lists its diagnostics over the page, which keeps its preview.
#[test]
fn a_live_reload_keeps_the_time_the_camera_and_the_pause() {
    let Some(mut b) = Browser::or_skip("a_live_reload_keeps_the_time_the_camera_and_the_pause") else { return };
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("small.show");
    let show = |colour: &str| {
        format!(
            "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nshow \"Small\" {{\n    fleet 6 × paper_quadrotor\n    launch grid(spacing: 2 m) at (0 m, 0 m, 0 m)\n    frames 2 Hz\n\n    at 0 s {{ sphere(radius: 2 m) at (0 m, 0 m, 10 m) color {colour} }}\n    at 5 s {{ sphere(radius: 3 m) at (0 m, 5 m, 10 m) color #0088ff }}\n    land\n}}\n"
        )
    };
    std::fs::write(&file, show("#ff8800")).unwrap();
    let mut w = common::watch::Watch::start(dir.path(), &["small.show"], &[]);
    w.build(1);
    let page = b.open(&format!("{}#t=3.25&cam=orbit&orbit=30,20,40,1,2,8&paused=1", w.url), W, H).unwrap();
    b.eval(&page, "window.showcPreview.ready.then(() => true)").unwrap();
    // The pose of the fragment: target (1, 2, 8), 40 m away at 30° azimuth, 20° up.
    let cam = b.eval(&page, "showcPreview.camera()").unwrap();
    let v = |x: &serde_json::Value| -> Vec<f64> { x.as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect() };
    let (a, e) = (30f64.to_radians(), 20f64.to_radians());
    let want = [1.0 + 40.0 * e.cos() * a.cos(), 2.0 + 40.0 * e.cos() * a.sin(), 8.0 + 40.0 * e.sin()];
    for (got, want) in v(&cam["eye"]).iter().zip(want) {
        assert!((got - want).abs() < 1e-3, "eye {cam}");
    }
    // The user zooms: the reload must keep what the camera is now.
    b.eval(&page, "document.getElementById('view').dispatchEvent(new WheelEvent('wheel', { deltaY: 300, bubbles: true, cancelable: true })); true").unwrap();
    let before = b
        .eval(&page, "({ t: showcPreview.time(), cam: showcPreview.camera(), build: window.showcWatchPreview })")
        .unwrap();
    assert_eq!(before["build"].as_u64(), Some(1));
    assert!((before["t"].as_f64().unwrap() - 3.25).abs() < 1e-9, "{before}");
    let dist = |c: &serde_json::Value| {
        v(&c["eye"]).iter().zip(v(&c["target"])).map(|(e, t)| (e - t).powi(2)).sum::<f64>().sqrt()
    };
    assert!((dist(&before["cam"]) - 40.0 * 0.3f64.exp()).abs() < 1e-6, "{before}");

    // An edit: the page reloads itself with build 2.
    std::fs::write(&file, show("#ff0000")).unwrap();
    w.build(2);
    let until = std::time::Instant::now() + common::watch::DEADLINE;
    loop {
        // While the page reloads an evaluation may fail: asked again.
        if b.eval(&page, "window.showcWatchPreview").ok().and_then(|x| x.as_u64()) == Some(2) {
            break;
        }
        assert!(std::time::Instant::now() < until, "the page did not reload");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    b.eval(&page, "window.showcPreview.ready.then(() => true)").unwrap();
    let after = b.eval(&page, "({ t: showcPreview.time(), cam: showcPreview.camera(), hash: location.hash })").unwrap();
    assert!((after["t"].as_f64().unwrap() - 3.25).abs() < 1e-3, "{after}");
    for key in ["eye", "target", "up"] {
        for (g, w0) in v(&after["cam"][key]).iter().zip(v(&before["cam"][key])) {
            assert!((g - w0).abs() < 1e-2, "{key}: before {before}, after {after}");
        }
    }
    assert!(after["hash"].as_str().unwrap().contains("paused=1"), "{after}");
    std::thread::sleep(std::time::Duration::from_millis(300));
    let later = b.eval(&page, "showcPreview.time()").unwrap().as_f64().unwrap();
    assert!((later - after["t"].as_f64().unwrap()).abs() < 1e-9, "paused, yet the time moved");

    // A broken edit: its diagnostics over the page, the preview kept.
    std::fs::write(&file, show("#zz0000")).unwrap();
    w.build(3);
    let until = std::time::Instant::now() + common::watch::DEADLINE;
    let text = loop {
        let t = b.eval(&page, "document.getElementById('showc-watch').innerText").unwrap();
        let t = t.as_str().unwrap_or_default().to_string();
        if t.contains("showc::value::colour") {
            break t;
        }
        assert!(std::time::Instant::now() < until, "no diagnostics on the page: {t:?}");
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    assert!(text.contains("error showc::value::colour: `#zz0000` is not a colour (small.show:9:"), "{text}");
    assert!(text.contains("showing the preview of build 2"), "{text}");
    let kept = b.eval(&page, "({ build: window.showcWatchPreview, t: showcPreview.time() })").unwrap();
    assert_eq!(kept["build"].as_u64(), Some(2), "{kept}");
    assert!((kept["t"].as_f64().unwrap() - 3.25).abs() < 1e-3, "{kept}");
    // Nothing said in the console; no request but to the server (the
    // event stream, the browser's own favicon).
    let own = format!("request: {}", w.url);
    let faults: Vec<String> = b.faults(&page).into_iter().filter(|f| !f.starts_with(&own)).collect();
    assert!(faults.is_empty(), "{faults:#?}");
}

// ---------------------------------------------------------------------------
// The soundtrack: the preview's <audio> follows the player.

/// The drift past which `audio.js` moves the track back into step, s.
const SYNC: f64 = 0.15;

/// How far the show's clock and the track's may be apart at `speed`: the
/// drift `audio.js` lets be, plus what a drift may grow by before it looks
/// again (a frame, 1/60 s at 60 Hz, times the speed), plus the grain of
/// the element's clock: it moves on once an audio buffer, about 20 ms of
/// real time, which at `speed` is `speed` times that of the track (a CI
/// run saw 0.2105 s at 2×, above the 0.203 s this allowed with the grain
/// taken at 1×).
fn drift_limit(speed: f64) -> f64 {
    SYNC + speed / 60.0 + 0.02 * speed
}

/// The state of the page's soundtrack, as JavaScript (a promise): the
/// show's clock, the track's start, and the element's clock, state and
/// rate, read in a frame after the player has moved its clock to the
/// frame's start, and that clock carried on to the instant the track's is
/// read (on a busy machine the frame may have taken a tenth of a second to
/// draw).
const SOUND: &str = "new Promise(function (done) { requestAnimationFrame(function (frame) {
  var el = document.getElementById('showc-audio');
  var meta = JSON.parse(document.getElementById('showc-audio-meta').textContent);
  var playing = document.getElementById('play').textContent === 'pause';
  var speed = +document.getElementById('speed').value;
  var now = performance.now();
  done({ t: window.showcPreview.time() + (playing ? speed * (now - frame) / 1000 : 0), start: meta.start, mime: meta.mime, name: meta.name, cur: el.currentTime,
    paused: el.paused, rate: el.playbackRate, button: document.getElementById('play').textContent,
    seeks: window.showcTestSeeks || 0, duration: isFinite(el.duration) ? el.duration : null,
    error: el.error ? el.error.code : null, ready: el.readyState, src: el.src.slice(0, 40) });
}); })";

/// A preview with a soundtrack, open in the browser.
struct Sound<'a> {
    b: &'a mut Browser,
    page: common::browser::Page,
}

impl Sound<'_> {
    /// Opens `preview` paused at flight time `t`, and counts the element's
    /// seeks from then on.
    fn open<'a>(b: &'a mut Browser, preview: &std::path::Path, t: f64) -> Sound<'a> {
        let page = b.open(&format!("{}#t={t}&paused=1", file_url(preview)), W, H).unwrap();
        b.eval(&page, "window.showcPreview.ready.then(() => true)").unwrap();
        b.eval(
            &page,
            "window.showcTestSeeks = 0; document.getElementById('showc-audio').addEventListener('seeking', function () { window.showcTestSeeks++; }); true",
        )
        .unwrap();
        Sound { b, page }
    }

    fn state(&mut self) -> serde_json::Value {
        self.b.eval(&self.page, SOUND).unwrap()
    }

    /// The state once `cond` (JavaScript over the state `s`) holds; a
    /// failure after 30 s, with the last state.
    fn until(&mut self, cond: &str, what: &str) -> serde_json::Value {
        let expr = format!("{SOUND}.then(function (s) {{ return {{ ok: !!({cond}), s: s }}; }})");
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        loop {
            let v = self.b.eval(&self.page, &expr).unwrap();
            if v["ok"] == true {
                return v["s"].clone();
            }
            assert!(std::time::Instant::now() < deadline, "{what}: not within 30 s; last {}", v["s"]);
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }

    fn run(&mut self, js: &str) {
        self.b.eval(&self.page, &format!("{js}; true")).unwrap();
    }

    /// Presses the play / pause button.
    fn press_play(&mut self) {
        self.run("document.getElementById('play').click()");
    }

    /// Clicks the timeline at flight time `t` (a seek that keeps playing).
    fn click_track(&mut self, t: f64) {
        self.run(&format!(
            "(function () {{
              var r = document.getElementById('track').getBoundingClientRect();
              var m = JSON.parse(document.getElementById('showc-meta').textContent);
              var x = r.left + ({t} - m.span[0]) / (m.span[1] - m.span[0]) * r.width;
              document.getElementById('track').dispatchEvent(new MouseEvent('mousedown', {{ clientX: x, clientY: r.top + 2, bubbles: true }}));
              window.dispatchEvent(new MouseEvent('mouseup', {{ clientX: x, bubbles: true }}));
            }})()"
        ));
    }

    /// Chooses `speed` in the speed list.
    fn choose_speed(&mut self, speed: &str) {
        self.run(&format!(
            "var s = document.getElementById('speed'); s.value = '{speed}'; s.dispatchEvent(new Event('change', {{ bubbles: true }}))"
        ));
    }

    /// The state once the track has made its corrections after a play, a
    /// seek or a speed change: no seek for half a second (each waits 0.3 s
    /// for the track to settle, and `audio.js` learns a seek's delay from
    /// the first).
    fn settled(&mut self, what: &str) -> serde_json::Value {
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        let mut since = (self.state(), std::time::Instant::now());
        loop {
            std::thread::sleep(std::time::Duration::from_millis(50));
            let s = self.state();
            if s["seeks"] != since.0["seeks"] {
                since = (s, std::time::Instant::now());
            } else if since.1.elapsed() >= std::time::Duration::from_millis(500) {
                return s;
            }
            assert!(
                std::time::Instant::now() < deadline,
                "{what}: the track was still being sought after 30 s: {}",
                since.0
            );
        }
    }

    /// While playing for `secs` s at `speed`: the track plays, never more
    /// than [`drift_limit`] from the show's clock less its start, and on its
    /// own clock (at most one seek was needed to keep it there). The samples, for
    /// the failure message and the figures.
    fn follows(&mut self, secs: f64, speed: f64, what: &str) -> Vec<f64> {
        let first = self.settled(what);
        let t0 = std::time::Instant::now();
        let mut drifts = vec![];
        let mut last = first.clone();
        while t0.elapsed().as_secs_f64() < secs {
            let s = self.state();
            let drift = s["t"].as_f64().unwrap() - s["start"].as_f64().unwrap() - s["cur"].as_f64().unwrap();
            assert!(s["paused"] == false, "{what}: the track paused while the show played: {s}");
            assert!(drift.abs() <= drift_limit(speed), "{what}: the track is {drift} s off the show: {s}");
            drifts.push(drift);
            last = s;
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        // A track whose seeks did not aim ahead by their delay would be
        // sought again every few tenths of a second (a stutter); one
        // correction is a hiccup of a busy machine's sound, which the page
        // is there to mend.
        let seeks = last["seeks"].as_u64().unwrap() - first["seeks"].as_u64().unwrap();
        assert!(seeks <= 1, "{what}: the track had to be moved back into step {seeks} times: {first} … {last}");
        let moved = last["cur"].as_f64().unwrap() - first["cur"].as_f64().unwrap();
        assert!(
            moved > 0.5 * speed * secs,
            "{what}: the track moved {moved} s in {secs} s at {speed}×: {first} … {last}"
        );
        assert_eq!(last["rate"].as_f64(), Some(speed), "{what}: {last}");
        drifts
    }
}

/// Whether the state `s` is the track paused at `want` s (its clock set
/// within a millisecond: `audio.js` moves a paused track to the show's time
/// when it is more than 1 ms off).
fn paused_at(want: f64) -> String {
    format!("s.paused && Math.abs(s.cur - {want}) < 0.002")
}

/// A show with 4 drones set to `file` (`bytes` written beside it) from
/// `offset` s, long enough to play past the track's end: built by the
/// binary (`args` added), its folder and the flight time of the track's 0.
fn show_with_music(file: &str, bytes: &[u8], offset: f64, args: &[&str]) -> (tempfile::TempDir, f64, String) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join(file), bytes).unwrap();
    let text = format!(
        "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nshow \"Soundtrack\" {{\n    fleet 4 × paper_quadrotor\n    music \"{file}\" offset {offset} s\n    at 0 s {{ sphere(radius: 3 m) at (0 m, 0 m, 10 m) }}\n    at 30 s {{ sphere(radius: 3 m) at (4 m, 0 m, 10 m) }}\n}}\n"
    );
    std::fs::write(dir.path().join("show.show"), text).unwrap();
    let mut all = vec!["build", "show.show", "-o", "out"];
    all.extend_from_slice(args);
    let o = common::showc(&all, dir.path());
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("out/report.json")).unwrap()).unwrap();
    let start = report["show_start_s"].as_f64().unwrap() + offset;
    (dir, start, stderr)
}

/// The length of an audio file as showc decodes it, s.
fn decoded_length(bytes: &[u8], ext: &str) -> f64 {
    showc::music::decode(bytes, Some(ext), false).unwrap().duration_s()
}

/// The element decoded the embedded file: no error, its length the file's
/// (`tolerance` s: an MP3's length is the browser's estimate).
fn decodes(s: &mut Sound<'_>, mime: &str, length: f64, tolerance: f64) -> serde_json::Value {
    let st = s.until("s.ready >= 1 || s.error !== null", "the track's metadata");
    assert!(st["error"].is_null(), "the browser could not decode the track: {st}");
    assert_eq!(st["mime"], mime, "{st}");
    assert!(st["src"].as_str().unwrap().starts_with(&format!("data:{mime};base64,")), "{st}");
    let d = st["duration"].as_f64().unwrap_or_else(|| panic!("no finite duration: {st}"));
    assert!((d - length).abs() <= tolerance, "the browser's length {d} s, the file's {length} s: {st}");
    // Enough of it to play (a data: URL is there whole).
    s.until("s.ready >= 3", "the track's data")
}

/// An MP3's length as a browser and symphonia see it may differ by a frame
/// or two (the encoder's delay and padding, the browser's estimate from
/// the bit rate): 576 samples a frame at 8 kHz, 0.072 s.
const MP3_LENGTH: f64 = 2.0 * 0.072;

/// The preview's `<audio>` follows the player through every control: it is
/// silent before the music's offset, sought while paused and while
/// playing, played and paused with the button, at each speed of the list,
/// and silent after the track's end.
#[test]
fn the_previews_soundtrack_follows_the_player() {
    let Some(mut b) = Browser::alone_or_skip("the_previews_soundtrack_follows_the_player") else { return };
    let mp3 = std::fs::read(common::root().join("shows/assets/pulse120.mp3")).unwrap();
    let (dir, start, _) = show_with_music("pulse.mp3", &mp3, 2.0, &["-q"]);
    let length = decoded_length(&mp3, "mp3");
    let preview = dir.path().join("out/preview.html");
    let mut s = Sound::open(&mut b, &preview, 0.0);
    let st = decodes(&mut s, "audio/mpeg", length, MP3_LENGTH);
    assert_eq!(st["name"], "pulse.mp3");
    assert!((st["start"].as_f64().unwrap() - start).abs() < 1e-9, "the track's start {st}, the show's {start}");
    let length = st["duration"].as_f64().unwrap();

    // Before the offset, paused: silent, at the track's 0.
    s.until(&paused_at(0.0), "paused before the offset");
    // Sought while paused: the track's clock is the show's less the start.
    s.run(&format!("window.showcPreview.setTime({})", start + 1.0));
    s.until(&paused_at(1.0), "sought while paused");
    // Played: the track plays, in step.
    s.press_play();
    s.until("!s.paused && s.button === 'pause' && s.cur > 1.1", "played");
    let mut drifts = s.follows(1.5, 1.0, "playing");
    // Sought while playing: the track jumps with the show and plays on.
    s.click_track(start + 4.0);
    let st = s.until(
        &format!("!s.paused && Math.abs(s.t - s.start - s.cur) <= {} && s.cur > 3.8", drift_limit(1.0)),
        "sought while playing",
    );
    assert!((st["t"].as_f64().unwrap() - start - 4.0).abs() < 0.5, "{st}");
    drifts.extend(s.follows(1.0, 1.0, "playing after the seek"));
    // Faster: the track's rate is the speed, and it keeps in step.
    s.choose_speed("2");
    s.until("s.rate === 2", "the speed 2×");
    drifts.extend(s.follows(1.0, 2.0, "playing at 2×"));
    s.choose_speed("4");
    s.until("s.rate === 4", "the speed 4×");
    s.click_track(start + 6.0);
    drifts.extend(s.follows(1.0, 4.0, "playing at 4×"));
    s.choose_speed("1");
    s.until("s.rate === 1", "the speed 1×");
    // Past the track's end while the show plays on: silent.
    s.click_track(start + length + 1.0);
    let st = s.until(&format!("s.button === 'pause' && {}", paused_at(length)), "after the track's end");
    assert!(st["t"].as_f64().unwrap() > start + length, "{st}");
    // Before the offset while playing: silent, and the track starts by
    // itself when the show reaches it.
    s.click_track(start - 1.0);
    s.until(&format!("s.button === 'pause' && s.t < s.start && {}", paused_at(0.0)), "before the offset, playing");
    s.until("!s.paused && s.t > s.start + 0.3", "the track starting at the offset");
    drifts.extend(s.follows(1.0, 1.0, "playing from the offset"));
    // Paused with the button: the track pauses at the show's time.
    s.press_play();
    let st = s.until("s.paused && s.button === 'play' && Math.abs(s.t - s.start - s.cur) < 0.002", "paused");
    std::thread::sleep(std::time::Duration::from_millis(300));
    let later = s.state();
    assert_eq!(later["cur"], st["cur"], "paused, yet the track moved: {st} … {later}");
    // Every speed of the list is the track's rate.
    for speed in ["0.25", "0.5", "1", "2", "4", "8"] {
        s.choose_speed(speed);
        s.until(&format!("s.rate === {speed} && s.paused"), &format!("the speed {speed}×"));
    }
    let worst = drifts.iter().fold(0f64, |m, d| m.max(d.abs()));
    let mean = drifts.iter().sum::<f64>() / drifts.len() as f64;
    eprintln!(
        "soundtrack: {} samples while playing, drift (show less track) mean {mean:+.3} s, worst {worst:.3} s; {} seeks in all",
        drifts.len(),
        s.state()["seeks"]
    );
    let page = s.page;
    let faults = b.faults(&page);
    assert!(faults.is_empty(), "{faults:#?}");
}

/// A WAV soundtrack is left out of the `.skyc` (a warning) but plays in the
/// preview: the browser decodes its data: URL and the track follows the
/// player.
#[test]
fn a_wav_soundtrack_plays_in_the_preview() {
    let Some(mut b) = Browser::alone_or_skip("a_wav_soundtrack_plays_in_the_preview") else { return };
    let samples = showc::music::beats::click_track(120.0, 0.5, 4.0, 0.02, 8000, 3);
    let wav = common::wav(&samples, 8000);
    let (dir, start, stderr) = show_with_music("click.wav", &wav, 1.0, &["--format", "json"]);
    assert!(stderr.contains("showc::music::not_in_skyc"), "{stderr}");
    let skyc = std::fs::read(dir.path().join("out/show.skyc")).unwrap();
    let z = zip::ZipArchive::new(std::io::Cursor::new(skyc)).unwrap();
    assert!(z.file_names().all(|n| !n.starts_with("media/")), "a WAV in the .skyc");
    let length = decoded_length(&wav, "wav");
    assert!((length - 4.0).abs() < 1e-3, "{length}");
    let mut s = Sound::open(&mut b, &dir.path().join("out/preview.html"), start + 0.5);
    // A WAV's length is in its header: exact to a sample.
    decodes(&mut s, "audio/wav", length, 1e-3);
    s.until(&paused_at(0.5), "paused at 0.5 s of the track");
    s.press_play();
    s.until("!s.paused && s.cur > 0.6", "played");
    s.follows(1.5, 1.0, "the WAV playing");
    s.press_play();
    s.until("s.paused && Math.abs(s.t - s.start - s.cur) < 0.002", "paused");
    let page = s.page;
    let faults = b.faults(&page);
    assert!(faults.is_empty(), "{faults:#?}");
}

/// `showc verify`'s preview of a `.skyc` built from a show with an MP3
/// soundtrack plays it from the file's `media.audio.startTime`, in step.
#[test]
fn the_verify_preview_of_a_skyc_plays_its_soundtrack() {
    let Some(mut b) = Browser::alone_or_skip("the_verify_preview_of_a_skyc_plays_its_soundtrack") else { return };
    let mp3 = std::fs::read(common::root().join("tests/fixtures/music/click120.mp3")).unwrap();
    let (dir, start, _) = show_with_music("click.mp3", &mp3, 2.0, &["-q"]);
    let o = common::showc(&["verify", "-q", "out/show.skyc", "-o", "v"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let length = decoded_length(&mp3, "mp3");
    let mut s = Sound::open(&mut b, &dir.path().join("v/preview.html"), start + 1.0);
    let st = decodes(&mut s, "audio/mpeg", length, MP3_LENGTH);
    assert_eq!(st["name"], "click.mp3");
    // The .skyc's clock is the flight time: the same start as the build's.
    assert!((st["start"].as_f64().unwrap() - start).abs() < 1e-6, "{st} vs {start}");
    s.until(&paused_at(1.0), "paused at 1 s of the track");
    s.press_play();
    s.until("!s.paused && s.cur > 1.1", "played");
    s.follows(1.5, 1.0, "the verify preview playing");
    s.press_play();
    s.until("s.paused && Math.abs(s.t - s.start - s.cur) < 0.002", "paused");
    let page = s.page;
    let faults = b.faults(&page);
    assert!(faults.is_empty(), "{faults:#?}");
}
