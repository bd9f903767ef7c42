//! The memory `preview.html` takes to make: a fleet's page is made one
//! vehicle at a time. This file holds one test, alone in its binary, since
//! it counts every allocation of the process ([`peak_alloc`]): no other
//! test may run beside it.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use base64::Engine as _;
use peak_alloc::PeakAlloc;

#[global_allocator]
static HEAP: PeakAlloc = PeakAlloc;

/// The pieces of a fleet (112 bytes each, 240,000 here: 100 vehicles
/// holding 20 minutes, a piece a half-second frame) are encoded as each
/// vehicle's are made, never all held at once: making the page takes less
/// than a tenth of what they weigh. The scene of record_16000 once held
/// 1.4 GB of them while its page was written.
#[test]
fn a_large_fleets_preview_never_holds_every_piece_at_once() {
    let text = "import std::vehicles::paper_quadrotor\nimport std::shapes::sphere\n\nshow \"Long hold\" {\n    fleet 100 × paper_quadrotor\n    at 0 s hold 1200 s { sphere(radius: 12 m) at (0 m, 0 m, 20 m) }\n}\n";
    let mut c = showc::driver::compile_bytes("hold.show", text.as_bytes(), None);
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Verify);
    assert!(!c.diags.has_errors(), "{:?}", c.diags.codes());
    let pieces: usize = passes.splines.as_ref().unwrap().vehicles.iter().map(|v| v.spline.segments()).sum();
    let all = pieces * std::mem::size_of::<showc::spline::bezier::Piece>();
    assert!(all > 20_000_000, "{pieces} pieces, {all} bytes: too few to tell");
    let before = HEAP.current_usage();
    HEAP.reset_peak_usage();
    let html = showc::preview::html(&showc::preview::of_build(c.ir.as_ref().unwrap(), &passes).unwrap());
    let extra = HEAP.peak_usage().saturating_sub(before);
    eprintln!("the page of {pieces} pieces ({all} bytes) took {extra} bytes at most; it is {} bytes", html.len());
    assert!(
        extra < all / 10,
        "making the page held {extra} bytes at once; a tenth of its pieces' {all} is {}",
        all / 10
    );
    // The page holds every vehicle.
    let i = html.find("id=\"showc-data\">").unwrap() + "id=\"showc-data\">".len();
    let j = html[i..].find("</script>").unwrap() + i;
    let bytes = base64::engine::general_purpose::STANDARD.decode(html[i..j].trim()).unwrap();
    assert_eq!(showc::preview::decode(&bytes).unwrap().len(), 100);
}
