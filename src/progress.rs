//! How far the passes are, for a progress bar: the stage running, and how
//! many of its units (frames, vehicles, control steps) are done. Stages
//! tick it from any thread; the command line polls it. Nothing an output
//! holds depends on it.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// The running stage and its count of units done, shared across threads.
#[derive(Debug, Default)]
pub struct Progress {
    stage: Mutex<String>,
    done: AtomicU64,
    total: AtomicU64,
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
    }

    /// The running stage (or phase) starts a new count of `total` units.
    pub fn recount(&self, total: u64) {
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    /// One unit done.
    pub fn tick(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }

    /// The stage's name, units done and its total (0: no count).
    #[must_use]
    pub fn snapshot(&self) -> (String, u64, u64) {
        let name = self.stage.lock().map(|s| s.clone()).unwrap_or_default();
        (name, self.done.load(Ordering::Relaxed), self.total.load(Ordering::Relaxed))
    }
}

#[cfg(test)]
mod tests {
    use super::Progress;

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
}
