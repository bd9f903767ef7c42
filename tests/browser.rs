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
