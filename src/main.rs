//! The `showc` command.

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    // The front end recurses over the tree; its depth is bounded by the
    // parser's limits, and a large stack keeps those limits generous.
    let worker = std::thread::Builder::new().stack_size(256 * 1024 * 1024).spawn(move || showc::cli::run(args));
    match worker.map(std::thread::JoinHandle::join) {
        Ok(Ok(code)) => ExitCode::from(code),
        // A panic is a bug in the compiler (its message is already printed).
        _ => ExitCode::from(101),
    }
}
