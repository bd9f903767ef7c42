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

/// Runs `cmd`, reads what `stream` takes of it to its end, and prints the
/// largest gap.
fn measure(what: &str, cmd: &mut Command, stream: impl Fn(&mut std::process::Child) -> Option<Box<dyn Read>>) {
    let start = Instant::now();
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => {
            println!("{what}: cannot run it: {e}");
            return;
        }
    };
    let Some(r) = stream(&mut child) else {
        println!("{what}: no pipe");
        return;
    };
    let (worst, all, bytes) = gaps(r, start);
    let _ = child.wait();
    println!(
        "{what}: largest gap {:.3} s over {:.1} s ({bytes} bytes written)",
        worst.as_secs_f64(),
        all.as_secs_f64()
    );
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
        let mut c = Command::new("/usr/bin/script");
        c.env("SHOWC_CACHE", "off");
        c.args(["-qfec", &cmd, "/dev/null"]).stdout(Stdio::piped()).stderr(Stdio::null());
        measure("terminal", &mut c, |child| child.stdout.take().map(|r| Box::new(r) as Box<dyn Read>));
    } else {
        println!("terminal: skipped (no /usr/bin/script)");
    }
    // Off a terminal: stderr is a pipe; the heartbeat's lines.
    let mut c = Command::new(&bin);
    c.env("SHOWC_CACHE", "off");
    c.args(["build", &show_s, "-o", &out("pipe"), "--threads", &threads]).stdout(Stdio::null()).stderr(Stdio::piped());
    measure("off a terminal", &mut c, |child| child.stderr.take().map(|r| Box::new(r) as Box<dyn Read>));
    let _ = std::fs::remove_dir_all(&dir);
}
