//! CLOCK_MONOTONIC time and the absolute-time tick (docs/design.md §2): tick k is released at
//! `t_k = t_0 + k·T`, by `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`. A late wake-up
//! never shifts later ticks (no relative sleep, no drift).

use nix::sys::time::TimeSpec;
use nix::time::{clock_gettime, clock_nanosleep, ClockId, ClockNanosleepFlags};

/// Nanoseconds on CLOCK_MONOTONIC.
pub fn now_ns() -> u64 {
    match clock_gettime(ClockId::CLOCK_MONOTONIC) {
        Ok(t) => t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64,
        // CLOCK_MONOTONIC cannot fail on Linux; keep the loop alive rather than panic.
        Err(_) => 0,
    }
}

/// CPU time of the calling thread (CLOCK_THREAD_CPUTIME_ID), ns: what a computation cost
/// without the time it was preempted. A system call (no vDSO), ≈ 0.2–0.5 µs.
pub fn thread_cpu_ns() -> u64 {
    match clock_gettime(ClockId::CLOCK_THREAD_CPUTIME_ID) {
        Ok(t) => t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64,
        Err(_) => 0,
    }
}

/// What [`sleep_until_ns`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SleepOutcome {
    /// The deadline was ahead: the thread slept until it.
    Slept,
    /// The deadline had passed `late_ns` before the call: it returned without sleeping.
    AlreadyDue {
        /// How long before the call the deadline passed, ns.
        late_ns: u64,
    },
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns`; a deadline already passed returns
/// at once, without a system call beyond reading the clock ([`SleepOutcome::AlreadyDue`]).
/// Interrupted sleeps are resumed toward the same absolute deadline.
pub fn sleep_until_ns(deadline_ns: u64) -> SleepOutcome {
    let now = now_ns();
    if now >= deadline_ns {
        return SleepOutcome::AlreadyDue {
            late_ns: now - deadline_ns,
        };
    }
    let ts = TimeSpec::new(
        (deadline_ns / 1_000_000_000) as i64,
        (deadline_ns % 1_000_000_000) as i64,
    );
    loop {
        match clock_nanosleep(
            ClockId::CLOCK_MONOTONIC,
            ClockNanosleepFlags::TIMER_ABSTIME,
            &ts,
        ) {
            Err(nix::errno::Errno::EINTR) => {
                if now_ns() >= deadline_ns {
                    return SleepOutcome::Slept;
                }
            }
            _ => return SleepOutcome::Slept,
        }
    }
}

/// The release schedule of a periodic loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickSchedule {
    /// t_0, ns on CLOCK_MONOTONIC.
    pub start_ns: u64,
    /// T, ns.
    pub period_ns: u64,
}

impl TickSchedule {
    /// A schedule starting at `start_ns` with period `period_ns`.
    pub fn new(start_ns: u64, period_ns: u64) -> Self {
        Self {
            start_ns,
            period_ns,
        }
    }

    /// Scheduled release of tick k, ns.
    pub fn release_ns(&self, tick: u64) -> u64 {
        self.start_ns + tick * self.period_ns
    }

    /// Hybrid release of tick k: sleeps until `spin_ns` before it, then spins on the clock
    /// until the release (bounded: at most `spin_ns` after a punctual wake); returns the
    /// actual wake time, ns. With `spin_ns` = 0 it only sleeps until the release.
    pub fn wait_for_tick_spinning(&self, tick: u64, spin_ns: u64) -> u64 {
        let release = self.release_ns(tick);
        sleep_until_ns(release.saturating_sub(spin_ns));
        let mut now = now_ns();
        while now < release {
            std::hint::spin_loop();
            now = now_ns();
        }
        now
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn releases_are_absolute_multiples_of_the_period() {
        let s = TickSchedule::new(5_000, 1_000_000);
        assert_eq!(s.release_ns(0), 5_000);
        assert_eq!(s.release_ns(1000), 5_000 + 1_000_000_000);
    }

    #[test]
    fn waking_is_never_before_the_release() {
        let s = TickSchedule::new(now_ns() + 2_000_000, 1_000_000);
        for k in 0..5 {
            assert!(s.wait_for_tick_spinning(k, 0) >= s.release_ns(k));
        }
    }

    #[test]
    fn a_spinning_wake_is_never_before_the_release() {
        let s = TickSchedule::new(now_ns() + 2_000_000, 1_000_000);
        for k in 0..5 {
            assert!(s.wait_for_tick_spinning(k, 100_000) >= s.release_ns(k));
        }
    }

    #[test]
    fn a_past_deadline_returns_without_sleeping_and_says_how_late_it_was() {
        const TEN_S_NS: u64 = 10_000_000_000;
        let before = now_ns();
        let deadline = before
            .checked_sub(TEN_S_NS)
            .expect("CLOCK_MONOTONIC is more than 10 s past boot");
        match sleep_until_ns(deadline) {
            SleepOutcome::AlreadyDue { late_ns } => assert!(
                late_ns >= TEN_S_NS,
                "a deadline 10 s in the past reported {late_ns} ns late"
            ),
            SleepOutcome::Slept => panic!("slept for a deadline 10 s in the past"),
        }
    }

    #[test]
    fn a_future_deadline_is_slept_until() {
        let deadline = now_ns() + 1_000_000;
        assert_eq!(sleep_until_ns(deadline), SleepOutcome::Slept);
        assert!(now_ns() >= deadline, "woke before the deadline");
    }
}
