//! The counters a service's loop publishes to the rest of its process while it runs: the
//! loop stores each value with a relaxed atomic store after an iteration (no allocation,
//! no lock, no system call), and the once-a-second supervision thread reads them for
//! systemd's `STATUS=` line and for warnings that must be logged off the loop thread
//! ([`ForeignWatch`]). One shape serves the three services.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Named counters shared between a loop and its supervision thread.
#[derive(Debug)]
pub struct LiveCounters {
    names: &'static [&'static str],
    values: Box<[AtomicU64]>,
    running: AtomicBool,
}

impl LiveCounters {
    /// Counters named `names` (in `STATUS=` order), all 0, not yet running.
    pub fn new(names: &'static [&'static str]) -> Self {
        Self {
            names,
            values: names.iter().map(|_| AtomicU64::new(0)).collect(),
            running: AtomicBool::new(false),
        }
    }

    /// Stores every counter, in declaration order (relaxed stores: for the loop thread;
    /// values beyond the counters are ignored). Allocates nothing.
    #[inline]
    pub fn store_all(&self, values: &[u64]) {
        for (counter, value) in self.values.iter().zip(values) {
            counter.store(*value, Ordering::Relaxed);
        }
    }

    /// Counter `index` (0 for an index out of range).
    pub fn load(&self, index: usize) -> u64 {
        self.values
            .get(index)
            .map_or(0, |v| v.load(Ordering::Relaxed))
    }

    /// Marks the loop as running (its start-up, e.g. waiting for peers, is over).
    pub fn set_running(&self) {
        self.running.store(true, Ordering::Relaxed);
    }

    /// True once [`LiveCounters::set_running`] was called.
    pub fn running(&self) -> bool {
        self.running.load(Ordering::Relaxed)
    }

    /// `name value, name value, …` in declaration order.
    pub fn line(&self) -> String {
        self.names
            .iter()
            .enumerate()
            .map(|(i, name)| format!("{name} {}", self.load(i)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Logs, off the loop thread, when a receiver starts dropping samples from a publisher
/// other than its topic's writer: once when the first ones are seen, then only when the
/// count has grown tenfold (so that a persistent second writer does not flood the log).
#[derive(Debug)]
pub struct ForeignWatch {
    topic: String,
    reported: u64,
}

impl ForeignWatch {
    /// Watches the foreign-sample count of `topic` (a service name such as `I/command`).
    pub fn new(topic: impl Into<String>) -> Self {
        Self {
            topic: topic.into(),
            reported: 0,
        }
    }

    /// Looks at the current count; logs a warning and returns true when it reports.
    pub fn check(&mut self, foreign: u64) -> bool {
        let due = if self.reported == 0 {
            foreign > 0
        } else {
            foreign >= self.reported.saturating_mul(10)
        };
        if due {
            tracing::warn!(
                topic = %self.topic,
                foreign,
                "dropped samples on `{}` from a publisher other than its writer: another \
                 process publishes this topic",
                self.topic
            );
            self.reported = foreign;
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counters_are_stored_and_printed_in_order() {
        static NAMES: [&str; 3] = ["estimates", "bad measurements", "foreign measurements"];
        let c = LiveCounters::new(&NAMES);
        assert!(!c.running());
        c.store_all(&[12, 7, 3]);
        c.store_all(&[12, 0, 3, 99]);
        c.set_running();
        assert!(c.running());
        assert_eq!(c.load(0), 12);
        assert_eq!(c.load(7), 0, "no such counter");
        assert_eq!(
            c.line(),
            "estimates 12, bad measurements 0, foreign measurements 3"
        );
    }

    #[test]
    fn foreign_samples_are_reported_once_then_tenfold() {
        let mut w = ForeignWatch::new("i/command");
        assert!(!w.check(0));
        assert!(w.check(2));
        assert!(!w.check(2));
        assert!(!w.check(19));
        assert!(w.check(20));
        assert!(!w.check(150));
        assert!(w.check(200));
    }
}
