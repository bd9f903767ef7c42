//! How far the passes are, for a progress bar: the stage running, and how
//! many of its units (frames, vehicles, control steps) are done. Stages
//! tick it from any thread; the command line polls it. Nothing an output
//! holds depends on it.
//!
//! Off a terminal (a CI log), the command line prints a [`Heartbeat`] line
//! instead of a bar; when it is due is decided from the clock it is given,
//! so that the tests can drive it with a clock of their own.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// The running stage and its count of units done, shared across threads.
#[derive(Debug, Default)]
pub struct Progress {
    stage: Mutex<String>,
    done: AtomicU64,
    total: AtomicU64,
    cancelled: AtomicBool,
    /// Every tick since the start, never reset by a new stage (what the
    /// tests count a pass's units of work by).
    ticks: AtomicU64,
    /// [`Progress::cancel_at`]'s tick (0: none).
    cancel_at: AtomicU64,
    /// Every stage and phase started, in order, once [`Progress::record`]
    /// asked for them (a heartbeat of period 0); drained by
    /// [`Progress::take_started`].
    started: Mutex<Option<Vec<String>>>,
}

impl Progress {
    /// A stage starts, with `total` units to do (0 when it has no count).
    pub fn stage(&self, name: &str, total: u64) {
        self.phase(name);
        self.recount(total);
    }

    /// Renames the running stage, keeping its count (a stage's phase).
    pub fn phase(&self, name: &str) {
        if let Ok(mut s) = self.stage.lock() {
            s.clear();
            s.push_str(name);
        }
        if let Ok(mut started) = self.started.lock()
            && let Some(list) = started.as_mut()
        {
            list.push(name.to_string());
        }
    }

    /// From now on, keeps the name of every stage and phase started, however
    /// short, for [`Progress::take_started`].
    pub fn record(&self) {
        if let Ok(mut started) = self.started.lock() {
            started.get_or_insert_with(Vec::new);
        }
    }

    /// The stages and phases started since the last call, in order (none
    /// unless [`Progress::record`] was called).
    pub fn take_started(&self) -> Vec<String> {
        self.started.lock().ok().and_then(|mut s| s.as_mut().map(std::mem::take)).unwrap_or_default()
    }

    /// The running stage (or phase) starts a new count of `total` units.
    pub fn recount(&self, total: u64) {
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    /// One unit done.
    pub fn tick(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
        let ticks = self.ticks.fetch_add(1, Ordering::Relaxed) + 1;
        let at = self.cancel_at.load(Ordering::Relaxed);
        if at > 0 && ticks >= at {
            self.cancel();
        }
    }

    /// Every tick so far, across stages (a new stage's count does not reset
    /// it): how many units of work the passes have done.
    #[must_use]
    pub fn ticks(&self) -> u64 {
        self.ticks.load(Ordering::Relaxed)
    }

    /// Cancels the run as the `n`-th tick (counted as [`Progress::ticks`]
    /// counts) is made, on whichever thread makes it (for tests: a newer
    /// edit arriving at a known point of a pass, without a clock). 0 never
    /// cancels.
    pub fn cancel_at(&self, n: u64) {
        self.cancel_at.store(n, Ordering::Relaxed);
        if n > 0 && self.ticks() >= n {
            self.cancel();
        }
    }

    /// Asks the running stage to stop (an interrupt, a newer edit): every
    /// pass looks at [`Progress::is_cancelled`] at each of its units of work
    /// (a frame, a vehicle, a time window, a control step) and, once it is
    /// set, stops there and gives no value and no diagnostic; the driver
    /// then runs no further pass.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    /// Whether [`Progress::cancel`] was called.
    #[must_use]
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// The stage's name, units done and its total (0: no count).
    #[must_use]
    pub fn snapshot(&self) -> (String, u64, u64) {
        let name = self.stage.lock().map(|s| s.clone()).unwrap_or_default();
        (name, self.done.load(Ordering::Relaxed), self.total.load(Ordering::Relaxed))
    }
}

/// The heartbeat's period off a terminal, unless `SHOWC_HEARTBEAT_SECONDS`
/// says otherwise.
pub const HEARTBEAT: Duration = Duration::from_secs(30);

/// When to print a line off a terminal: the first after one period, then
/// one every period, from the times it is polled at (time since the run
/// started, from whatever clock the caller keeps).
#[derive(Debug, Clone)]
pub struct Heartbeat {
    every: Duration,
    next: Duration,
}

impl Heartbeat {
    /// Lines every `every` (at least 10 ms).
    #[must_use]
    pub fn new(every: Duration) -> Heartbeat {
        let every = every.max(Duration::from_millis(10));
        Heartbeat { every, next: every }
    }

    /// The line to print at `now`, if one is due: the time so far, the
    /// stage and how far it is.
    pub fn poll(&mut self, now: Duration, progress: &Progress) -> Option<String> {
        if now < self.next {
            return None;
        }
        // A late poll (a starved thread) does not make a burst of lines.
        while self.next <= now {
            self.next += self.every;
        }
        let (stage, done, total) = progress.snapshot();
        Some(line(now, &stage, done, total))
    }
}

/// `showc: 1 min 30 s, spline (vehicles) 412/1000`.
#[must_use]
pub fn line(elapsed: Duration, stage: &str, done: u64, total: u64) -> String {
    let secs = elapsed.as_secs();
    let time = if secs >= 60 { format!("{} min {} s", secs / 60, secs % 60) } else { format!("{secs} s") };
    let stage = if stage.is_empty() { "starting" } else { stage };
    if total > 0 {
        format!("showc: {time}, {stage} {}/{total}", done.min(total))
    } else {
        format!("showc: {time}, {stage}")
    }
}

#[cfg(test)]
mod tests {
    use super::{Heartbeat, Progress};
    use std::time::Duration;

    #[test]
    fn the_heartbeat_is_never_silent_longer_than_its_period() {
        // Ten minutes of a run on a clock of the test's own, polled every
        // 100 ms as the command line does: a line at least every 30 s, and
        // each names the stage running then.
        let p = Progress::default();
        let mut beat = Heartbeat::new(Duration::from_secs(30));
        let mut printed = vec![];
        for tick in 0..6000u64 {
            let now = Duration::from_millis(tick * 100);
            match tick {
                0 => p.stage("goals and viewpoint (frames)", 40),
                1200 => p.stage("spline (vehicles)", 1000),
                3000 => p.phase("verify: repair round 3 (12 pairs too close)"),
                5000 => p.stage("emit (files)", 3),
                _ => {}
            }
            if tick % 7 == 0 {
                p.tick();
            }
            if let Some(l) = beat.poll(now, &p) {
                printed.push((now, l));
            }
        }
        assert_eq!(printed.len(), 19, "{printed:?}");
        let mut last = Duration::ZERO;
        for (t, _) in &printed {
            assert!(*t - last <= Duration::from_secs(30));
            last = *t;
        }
        assert_eq!(printed[0].1, "showc: 30 s, goals and viewpoint (frames) 40/40");
        assert!(printed[4].1.starts_with("showc: 2 min 30 s, spline (vehicles) "), "{}", printed[4].1);
        assert!(printed[10].1.starts_with("showc: 5 min 30 s, verify: repair round 3 (12 pairs too close) "));
        assert!(printed[17].1.starts_with("showc: 9 min 0 s, emit (files)"), "{}", printed[17].1);
    }

    #[test]
    fn a_late_poll_gives_one_line_not_a_burst() {
        let p = Progress::default();
        let mut beat = Heartbeat::new(Duration::from_secs(30));
        assert!(beat.poll(Duration::from_secs(29), &p).is_none());
        assert!(beat.poll(Duration::from_secs(200), &p).is_some());
        assert!(beat.poll(Duration::from_secs(201), &p).is_none());
        assert!(beat.poll(Duration::from_secs(210), &p).is_some());
    }

    #[test]
    fn counts_ticks_from_threads_and_resets_per_stage() {
        let p = Progress::default();
        p.stage("spline", 1000);
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| (0..250).for_each(|_| p.tick()));
            }
        });
        assert_eq!(p.snapshot(), ("spline".to_string(), 1000, 1000));
        p.phase("spline: round 2");
        assert_eq!(p.snapshot(), ("spline: round 2".to_string(), 1000, 1000));
        p.stage("verify", 0);
        assert_eq!(p.snapshot(), ("verify".to_string(), 0, 0));
    }

    #[test]
    fn recording_keeps_every_stage_however_short_and_only_once_asked() {
        let p = Progress::default();
        p.stage("parse", 0);
        assert!(p.take_started().is_empty());
        p.record();
        p.stage("goals", 4);
        p.phase("goals: viewpoint");
        p.stage("assign", 0);
        assert_eq!(p.take_started(), ["goals", "goals: viewpoint", "assign"]);
        assert!(p.take_started().is_empty());
        p.stage("emit", 2);
        assert_eq!(p.take_started(), ["emit"]);
    }

    #[test]
    fn cancel_at_cancels_on_the_nth_tick_across_stages_and_threads() {
        let p = Progress::default();
        p.cancel_at(5);
        p.stage("goals", 3);
        (0..3).for_each(|_| p.tick());
        assert!(!p.is_cancelled());
        p.stage("spline", 10);
        p.tick();
        assert!(!p.is_cancelled());
        std::thread::scope(|s| {
            s.spawn(|| p.tick());
        });
        assert!(p.is_cancelled() && p.ticks() == 5);
        // Asked for at a tick already made: at once.
        let q = Progress::default();
        q.tick();
        q.cancel_at(1);
        assert!(q.is_cancelled());
        let r = Progress::default();
        r.cancel_at(0);
        (0..10).for_each(|_| r.tick());
        assert!(!r.is_cancelled());
    }
}
