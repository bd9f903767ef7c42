//! Writes a show's `report.html` (see `book/src/report.md`): compiles the
//! show, runs every pass through the simulation and writes the page.
//!
//! `cargo run --release --example report_html -- SHOW.show OUT.html`; the
//! exit code is 0 whatever the verdict (the page says it), 2 on bad usage
//! or an unwritable output.

use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [show, out] = args.as_slice() else {
        eprintln!("usage: report_html SHOW.show OUT.html");
        return ExitCode::from(2);
    };
    let mut c = showc::driver::compile_file(Path::new(show));
    let passes = showc::driver::run_passes(&mut c, showc::stage::Stage::Simulate);
    let start = std::time::Instant::now();
    let html = showc::html::report_html(&c, &passes, &showc::report::report(&c, &passes));
    let took = start.elapsed().as_secs_f64();
    if let Err(e) = std::fs::write(out, &html) {
        eprintln!("{out}: {e}");
        return ExitCode::from(2);
    }
    println!("wrote {out} ({} bytes, {took:.2} s; {} errors)", html.len(), c.diags.error_count());
    ExitCode::SUCCESS
}
