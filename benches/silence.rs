//! How long a build goes without a word: the largest gap between two
//! writes to the terminal (the progress bar, on a pseudo-terminal made by
//! util-linux `script`) and between two lines off a terminal (the
//! heartbeat, stderr a pipe), over a whole `showc build` of a show —
//! record_1000 by default. The contract is at most 2 s on a terminal and
//! 30 s (the heartbeat's period) off one.
//!
//! ```text
//! cargo bench --bench silence                                  # record_1000, 2 threads
//! cargo bench --bench silence -- --show shows/paper/fig7_walking_human.show --threads 1
//! ```

#![allow(clippy::expect_used)]

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

/// Reads `r` to its end; the largest gap between two reads (the first
/// counted from `start`), the whole time, and the bytes.
fn gaps(mut r: impl Read, start: Instant) -> (Duration, Duration, usize) {
    let mut buf = [0u8; 4096];
    let (mut last, mut worst, mut bytes) = (start, Duration::ZERO, 0);
    loop {
        match r.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => {
                let now = Instant::now();
                worst = worst.max(now - last);
                last = now;
                bytes += n;
            }
        }
    }
    (worst, start.elapsed(), bytes)
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let show = root.join(arg("--show").unwrap_or_else(|| "shows/scale/record_1000.show".into()));
    let threads = arg("--threads").unwrap_or_else(|| "2".into());
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_showc"));
    let dir = std::env::temp_dir().join(format!("showc-silence-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::create_dir_all(&dir);
    let out = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let show_s = show.to_string_lossy().into_owned();

    // On a terminal: script(1) gives the build a pseudo-terminal and
    // copies what it writes to our pipe as it comes.
    if std::path::Path::new("/usr/bin/script").exists() {
        let cmd = format!("{} build {show_s} -o {} --threads {threads}", bin.display(), out("tty"));
        let start = Instant::now();
        let child = Command::new("/usr/bin/script")
            .args(["-qfec", &cmd, "/dev/null"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn();
        match child {
            Ok(mut c) => {
                let (worst, all, bytes) = gaps(c.stdout.take().expect("piped"), start);
                let _ = c.wait();
                println!(
                    "terminal: largest gap {:.3} s over {:.1} s ({bytes} bytes written)",
                    worst.as_secs_f64(),
                    all.as_secs_f64()
                );
            }
            Err(e) => println!("terminal: cannot run script(1): {e}"),
        }
    } else {
        println!("terminal: skipped (no /usr/bin/script)");
    }

    // Off a terminal: stderr is a pipe; the heartbeat's lines.
    let start = Instant::now();
    let child = Command::new(&bin)
        .args(["build", &show_s, "-o", &out("pipe"), "--threads", &threads])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn();
    match child {
        Ok(mut c) => {
            let (worst, all, bytes) = gaps(c.stderr.take().expect("piped"), start);
            let _ = c.wait();
            println!(
                "off a terminal: largest gap {:.3} s over {:.1} s ({bytes} bytes written)",
                worst.as_secs_f64(),
                all.as_secs_f64()
            );
        }
        Err(e) => println!("off a terminal: cannot run showc: {e}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}
