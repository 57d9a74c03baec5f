//! What the per-step probes cost on this machine, and why CPU time is not taken from
//! `getrusage` (a benchmark: prints numbers, asserts nothing about time):
//! `cargo test -p skyloop-law-abi --test it -- --ignored step_probes:: --nocapture`.
//!
//! Prints the cost of one `CLOCK_THREAD_CPUTIME_ID` read, one `CLOCK_MONOTONIC` read, one
//! `getrusage(RUSAGE_THREAD)`, a whole [`StepProbe`] (both ends), and a plugin step plain,
//! between two CPU clock reads (the controller's guard before issue 12) and observed (its
//! guard now); then how often `getrusage`'s own CPU time sees a 400 µs busy step at all.

use crate::common;

use common::*;
use nix::sys::resource::{getrusage, UsageWho};
use nix::time::ClockId;
use skyloop_law_abi::host::{clock_ns, voluntary_switches, StepProbe};
use skyloop_law_abi::{LawInput, PluginLibrary, StepSide};
use std::hint::black_box;

/// Calls of each probe per measurement.
const CALLS: u32 = 100_000;

/// Mean wall time of `f` over [`CALLS`] calls, best of three, ns.
fn mean_ns(mut f: impl FnMut()) -> f64 {
    (0..3)
        .map(|_| {
            let start = clock_ns(ClockId::CLOCK_MONOTONIC);
            for _ in 0..CALLS {
                f();
            }
            (clock_ns(ClockId::CLOCK_MONOTONIC) - start) as f64 / f64::from(CALLS)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The calling thread's CPU time as `getrusage` reports it, ns.
fn rusage_cpu_ns() -> u64 {
    let usage = getrusage(UsageWho::RUSAGE_THREAD).unwrap();
    let (user, system) = (usage.user_time(), usage.system_time());
    (user.tv_sec() + system.tv_sec()) as u64 * 1_000_000_000
        + (user.tv_usec() + system.tv_usec()) as u64 * 1_000
}

#[test]
#[ignore = "a benchmark: prints numbers, asserts nothing about time"]
fn bench_step_probes() {
    println!("probe                                   ns per call (best of 3 × {CALLS})");
    let rows: [(&str, f64); 4] = [
        (
            "clock_gettime(CLOCK_THREAD_CPUTIME_ID)",
            mean_ns(|| {
                black_box(clock_ns(ClockId::CLOCK_THREAD_CPUTIME_ID));
            }),
        ),
        (
            "clock_gettime(CLOCK_MONOTONIC)",
            mean_ns(|| {
                black_box(clock_ns(ClockId::CLOCK_MONOTONIC));
            }),
        ),
        (
            "getrusage(RUSAGE_THREAD)",
            mean_ns(|| {
                black_box(voluntary_switches());
            }),
        ),
        (
            "StepProbe::start + finish",
            mean_ns(|| {
                black_box(StepProbe::start().finish());
            }),
        ),
    ];
    for (name, ns) in rows {
        println!("{name:<40} {ns:>8.0}");
    }

    let dir = TempDir::with_plugins(&[SKYHOOK_NONLINEAR]);
    let library = PluginLibrary::open("skyhook-nonlinear", &dir.policy()).unwrap();
    let mut law = library.instantiate(&vehicle_ron(), "", "p").unwrap();
    let inputs: Vec<LawInput> = states(64)
        .iter()
        .enumerate()
        .map(|(tick, s)| LawInput::new(tick as u64, tick as f64 * 1e-3, s))
        .collect();
    let mut k = 0;
    let plain = mean_ns(|| {
        k = (k + 1) % inputs.len();
        black_box(law.step(&inputs[k]).ok());
    });
    let cpu_clocked = mean_ns(|| {
        k = (k + 1) % inputs.len();
        let start = clock_ns(ClockId::CLOCK_THREAD_CPUTIME_ID);
        black_box(law.step(&inputs[k]).ok());
        black_box(clock_ns(ClockId::CLOCK_THREAD_CPUTIME_ID) - start);
    });
    let observed = mean_ns(|| {
        k = (k + 1) % inputs.len();
        black_box(law.step_observed(&inputs[k], StepSide::Loop));
    });
    println!("{:<40} {plain:>8.0}", "skyhook-nonlinear PluginLaw::step");
    println!(
        "{:<40} {cpu_clocked:>8.0}",
        "  between two CPU clock reads (before)"
    );
    println!("{:<40} {observed:>8.0}", "  step_observed(Loop) (now)");

    // getrusage's CPU time of the calling thread is as fresh as the scheduler's last
    // accounting update: a 400 µs busy step often reads as nothing.
    let (steps, mut unseen, mut max_us) = (2000, 0, 0u64);
    for _ in 0..steps {
        let before = rusage_cpu_ns();
        let start = clock_ns(ClockId::CLOCK_MONOTONIC);
        while clock_ns(ClockId::CLOCK_MONOTONIC) - start < 400_000 {
            std::hint::spin_loop();
        }
        let took_us = (rusage_cpu_ns() - before) / 1000;
        unseen += u32::from(took_us == 0);
        max_us = max_us.max(took_us);
    }
    println!(
        "a 400 µs busy step by getrusage's CPU time: 0 µs in {unseen} of {steps} steps, \
         at most {max_us} µs"
    );
}
