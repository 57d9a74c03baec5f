//! A plant that runs for ever (`skyloop-plant --forever`, the systemd service of issue 7)
//! must keep its memory flat: the per-tick records (latencies, step timings, missed
//! ticks) are prefaulted for a finite run's ticks and never grown. Over real iceoryx2
//! ports with a counting allocator, a loop that keeps no records still allocates exactly
//! the two iceoryx2 loans per tick while it misses and takes commands in real-time mode
//! (every record would be pushed), and its counters still count; a loop that keeps
//! records has them all, as before.

use crate::common;

use common::{bump_plant_loop, test_command};
use skyloop_plant::{LoopResults, PlantLoop};
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_shared_types::messages::{Command, Measurement, Topic};
use skyloop_test_support::alloc_count::allocations_in;

/// Ticks measured after the warm-up.
const TICKS: u64 = 2000;
/// Warm-up ticks (iceoryx2 sets up its connections with the first sends).
const WARM_UP: u64 = 100;

/// Runs `WARM_UP + TICKS` real-time-stamped ticks keeping records of `records` ticks,
/// answering every tick but each third; returns the summary and the allocations of the
/// measured ticks.
fn run(instance: &str, records: u64) -> (LoopResults, usize) {
    let ipc = Ipc::new(instance, "test-plant").unwrap();
    let peer = Ipc::new(instance, "test-peer").unwrap();
    let measurements = peer.receiver::<Measurement>(Topic::Measurement).unwrap();
    let commands = peer.sender::<Command>(Topic::Command).unwrap();
    let mut lp = bump_plant_loop(&ipc, records);
    let answer = |k: u64| {
        let m = measurements
            .try_receive()
            .unwrap()
            .expect("the measurement of this tick");
        assert_eq!(m.header.tick, k);
        if k % 3 != 2 {
            commands.send(test_command(&m, 0.2)).unwrap();
        }
    };
    // A release in the past of the wake: real-time stamps, so that every record is due.
    let tick = |lp: &mut PlantLoop| {
        let wake = now_ns();
        lp.tick(wake - 1_000, wake)
    };
    for k in 0..WARM_UP {
        tick(&mut lp).unwrap();
        answer(k);
    }
    let mut total = 0;
    for k in WARM_UP..WARM_UP + TICKS {
        let (result, n) = allocations_in(|| tick(&mut lp));
        result.unwrap();
        total += n;
        answer(k);
    }
    (lp.finish(), total)
}

#[test]
fn a_loop_without_records_keeps_its_memory_flat() {
    let instance = format!("forever{}", std::process::id());
    let expected_misses = (1..WARM_UP + TICKS).filter(|k| (k - 1) % 3 == 2).count() as u64;
    {
        let (summary, allocations) = run(&instance, 0);
        assert_eq!(
            allocations,
            2 * TICKS as usize,
            "allocations in {TICKS} ticks without records: {allocations} (2 iceoryx2 loans per tick expected)"
        );
        assert_eq!(summary.counters.ticks, WARM_UP + TICKS);
        assert_eq!(summary.counters.misses, expected_misses);
        assert!(summary.missed_ticks.is_empty());
        assert!(summary.timings.is_empty());
        assert_eq!(summary.end_to_end.count, 0);
        assert_eq!(summary.release_lateness.count, 0);
    }
    {
        let (summary, allocations) = run(&instance, WARM_UP + TICKS);
        assert_eq!(allocations, 2 * TICKS as usize);
        assert_eq!(summary.counters.misses, expected_misses);
        assert_eq!(summary.missed_ticks.len() as u64, expected_misses);
        assert_eq!(
            summary.timings.len() as u64,
            WARM_UP + TICKS - 1 - expected_misses
        );
        assert_eq!(summary.release_lateness.count as u64, WARM_UP + TICKS);
    }
    remove_instance_leftovers(&instance).unwrap();
}
