//! What one plugin step cost the thread that ran it: CPU time, wall time and voluntary
//! context switches, read just before and just after the call ([`StepProbe`]).
//!
//! - **CPU time** (`CLOCK_THREAD_CPUTIME_ID`) judges overruns: being preempted, or the
//!   VM stalling, during a 2 µs step is not the law's. `getrusage` also reports CPU
//!   time, but for the calling thread it is only as fresh as the scheduler's last
//!   accounting update (up to a tick, 4 ms at HZ=250; measured: a 400 µs busy step read
//!   as 0 µs in 1744 of 2000 steps on the loaded VM and in 70 of 2000 on a quieter one,
//!   and as up to 4 ms), so it cannot judge a 300 µs budget.
//! - **Voluntary context switches** (`getrusage(RUSAGE_THREAD).ru_nvcsw`) judge
//!   blocking: a well-behaved step makes no system call at all, so any voluntary switch
//!   during it means the law slept, waited for a lock or did I/O (a major page fault
//!   counts too). Preemption and VM stalls are involuntary switches or none.
//! - **Wall time** (`CLOCK_MONOTONIC`, vDSO) only describes a blocked step.
//!
//! Measured on the 2-core VM (`cargo test -p skyloop-law-abi --test it --
//! --ignored step_probes:: --nocapture`): the CPU clock and `getrusage` are system calls of ≈ 1.1 µs
//! and ≈ 0.7–1.0 µs, the wall clock ≈ 40 ns; a probe (both ends) ≈ 3.4–4.6 µs. Each end is one
//! `getrusage`, one CPU clock read and one wall clock read; nothing allocates.

use nix::sys::resource::{getrusage, UsageWho};
use nix::time::{clock_gettime, ClockId};

/// One end of a probe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Reading {
    cpu_ns: u64,
    wall_ns: u64,
    voluntary_switches: u64,
}

/// The costs of one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepUsage {
    /// CPU time of the calling thread during the step, ns.
    pub cpu_ns: u64,
    /// Wall time of the step, ns.
    pub wall_ns: u64,
    /// Voluntary context switches of the calling thread during the step.
    pub voluntary_switches: u64,
}

/// A probe started before a step; [`StepProbe::finish`] after it gives its [`StepUsage`].
#[derive(Debug, Clone, Copy)]
pub struct StepProbe {
    start: Reading,
}

impl StepProbe {
    /// Reads the counters (switches first, so that the clocks sit closest to the step).
    pub fn start() -> Self {
        let voluntary_switches = voluntary_switches();
        let cpu_ns = clock_ns(ClockId::CLOCK_THREAD_CPUTIME_ID);
        let wall_ns = clock_ns(ClockId::CLOCK_MONOTONIC);
        Self {
            start: Reading {
                cpu_ns,
                wall_ns,
                voluntary_switches,
            },
        }
    }

    /// Reads them again (in the opposite order) and returns the differences.
    pub fn finish(self) -> StepUsage {
        let wall_ns = clock_ns(ClockId::CLOCK_MONOTONIC);
        let cpu_ns = clock_ns(ClockId::CLOCK_THREAD_CPUTIME_ID);
        let voluntary_switches = voluntary_switches();
        StepUsage {
            cpu_ns: cpu_ns.saturating_sub(self.start.cpu_ns),
            wall_ns: wall_ns.saturating_sub(self.start.wall_ns),
            voluntary_switches: voluntary_switches.saturating_sub(self.start.voluntary_switches),
        }
    }
}

/// `clock`, ns (0 if the clock cannot be read, which Linux does not do for these two).
pub fn clock_ns(clock: ClockId) -> u64 {
    match clock_gettime(clock) {
        Ok(t) => t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64,
        Err(_) => 0,
    }
}

/// Voluntary context switches of the calling thread so far (0 if `getrusage` fails,
/// which it does not for `RUSAGE_THREAD`).
pub fn voluntary_switches() -> u64 {
    getrusage(UsageWho::RUSAGE_THREAD).map_or(0, |u| u.voluntary_context_switches() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sleep_is_a_voluntary_switch_and_a_busy_loop_is_cpu_time() {
        let probe = StepProbe::start();
        std::thread::sleep(std::time::Duration::from_millis(2));
        let slept = probe.finish();
        assert!(slept.voluntary_switches >= 1, "{slept:?}");
        assert!(slept.wall_ns >= 2_000_000, "{slept:?}");

        let probe = StepProbe::start();
        let mut x = 0u64;
        for i in 0..2_000_000u64 {
            x = std::hint::black_box(x.wrapping_add(i));
        }
        let busy = probe.finish();
        assert!(busy.cpu_ns > 0, "{busy:?}");
    }
}
