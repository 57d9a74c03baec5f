//! The plant's steady-state tick allocates nothing of its own: a counting global
//! allocator watches `PlantLoop::tick` over real iceoryx2 ports. iceoryx2 0.10 itself
//! allocates one small reference count per loaned sample (`Publisher::loan_uninit`, an
//! `Rc` freed on send); the plant sends two messages per tick (Measurement, Truth), so the
//! count must be exactly two per tick — anything more is ours.

use crate::common;

use common::{bump_plant_loop, test_command};
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_runtime::stats::stats_feed;
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::{Command, Measurement, Topic};
use skyloop_test_support::alloc_count::allocations_in;

#[test]
fn plant_tick_allocates_only_the_iceoryx2_loans() {
    let instance = format!("noalloc{}", std::process::id());
    {
        let ipc = Ipc::new(&instance, "test-plant").unwrap();
        let peer = Ipc::new(&instance, "test-peer").unwrap();
        let measurements = peer.receiver::<Measurement>(Topic::Measurement).unwrap();
        let commands = peer.sender::<Command>(Topic::Command).unwrap();
        let (feed, mut drain) = stats_feed(4096);
        // The stats path is part of the tick: its pushes must not allocate either.
        let mut lp = bump_plant_loop(&ipc, 3000).with_stats_feed(feed);
        let answer = |k: u64| {
            let m = measurements
                .try_receive()
                .unwrap()
                .expect("the measurement of this tick");
            assert_eq!(m.header.tick, k);
            commands.send(test_command(&m, 0.2)).unwrap();
        };
        // Warm-up: the first sends set up the connections (iceoryx2 allocates then).
        for k in 0..100 {
            lp.tick(0, now_ns()).unwrap();
            answer(k);
        }
        let mut total = 0;
        for k in 100..2100 {
            let (result, n) = allocations_in(|| lp.tick(0, now_ns()));
            result.unwrap();
            total += n;
            answer(k);
        }
        assert_eq!(lp.counters().misses, 0, "every command was taken");
        assert_eq!(
            drain.drain(|_| {}),
            2099,
            "a stats sample per applied command"
        );
        assert_eq!(
            total,
            2 * 2000,
            "allocations in 2000 ticks: {total} (2 iceoryx2 loans per tick expected)"
        );
    }
    remove_instance_leftovers(&instance).unwrap();
}

/// The paced command input (loop.ron's `poll_window_us`): polling for the command in its
/// window and taking it allocates nothing, and every command after the first is caught
/// by its window.
#[test]
fn paced_command_input_allocates_nothing() {
    let instance = format!("noallocpaced{}", std::process::id());
    {
        let ipc = Ipc::new(&instance, "test-plant").unwrap();
        let peer = Ipc::new(&instance, "test-peer").unwrap();
        let measurements = peer.receiver::<Measurement>(Topic::Measurement).unwrap();
        let commands = peer.sender::<Command>(Topic::Command).unwrap();
        let mut cfg = embedded::loop_or_file(None).unwrap();
        cfg.poll_window_us = 500;
        let mut lp = bump_plant_loop(&ipc, 3000).with_pacing(&cfg);
        let mut total = 0;
        for k in 0..1100u64 {
            let release = now_ns();
            lp.tick(release, release).unwrap();
            let m = measurements.try_receive().unwrap().expect("Measurement{k}");
            commands.send(test_command(&m, 0.2)).unwrap();
            let deadline = now_ns() + 1_000_000_000;
            let (came, n) = allocations_in(|| {
                lp.poll_for_command(release, deadline)?;
                lp.await_command(deadline)
            });
            assert!(came.unwrap(), "Command{{{k}}} taken");
            if k >= 100 {
                total += n;
            }
        }
        assert_eq!(total, 0, "allocations while polling for commands");
        assert_eq!(
            lp.poll_windows(),
            (1099, 0),
            "every command after the first"
        );
        assert_eq!(lp.counters().misses, 0);
    }
    remove_instance_leftovers(&instance).unwrap();
}
