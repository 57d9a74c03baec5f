//! The plant's release loops, driven in process over real iceoryx2 ports by a fake
//! controller thread that answers every Measurement{k} with Command{k} (until a tick it
//! is told to fall silent at): no service process, no systemd. The lockstep loop runs a
//! few hundred ticks with every command applied and gives the same digest twice; a
//! controller that falls silent makes the lockstep loop fail naming that very tick; the
//! real-time loop accounts for every tick after the first as either an applied command
//! (with its latency recorded) or a miss.

use crate::common;

use common::{bump_plant_loop, test_command};
use skyloop_plant::{Ending, LoopResults, RunError};
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::messages::{Command, Measurement, Topic};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

const TICKS: u64 = 300;

/// Answers every measurement with a command of the same tick, until tick `silent_from`
/// (exclusive) or until `stop` is set.
fn fake_controller(
    instance: String,
    silent_from: u64,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let ipc = Ipc::new(&instance, "test-controller").unwrap();
        let measurements = ipc.receiver::<Measurement>(Topic::Measurement).unwrap();
        let commands = ipc.sender::<Command>(Topic::Command).unwrap();
        while !stop.load(Ordering::Relaxed) {
            let _ = measurements.wait(Duration::from_millis(5)).unwrap();
            while let Some(m) = measurements.try_receive().unwrap() {
                if m.header.tick >= silent_from {
                    continue;
                }
                let current = 0.1 + 0.001 * (m.header.tick % 100) as f64;
                commands.send(test_command(&m, current)).unwrap();
            }
        }
    })
}

/// Runs the plant loop on the bump against the fake controller; `lockstep` or real time.
fn run(test: &str, lockstep: bool, silent_from: u64) -> (Result<Ending, RunError>, LoopResults) {
    let instance = format!("plantloop{test}{}", std::process::id());
    let out = {
        let ipc = Ipc::new(&instance, "test-plant").unwrap();
        let mut lp = bump_plant_loop(&ipc, TICKS);
        let stop = Arc::new(AtomicBool::new(false));
        let controller = fake_controller(instance.clone(), silent_from, Arc::clone(&stop));
        let shutdown = Shutdown::never();
        assert!(lp.wait_for_peers(1, &shutdown, 30.0, &()).unwrap());
        let ending = if lockstep {
            lp.run_lockstep(TICKS, Duration::from_millis(500), &shutdown, &())
        } else {
            lp.run_realtime(TICKS, 0, &shutdown, &())
        };
        stop.store(true, Ordering::Relaxed);
        controller.join().unwrap();
        (ending, lp.finish())
    };
    remove_instance_leftovers(&instance).unwrap();
    out
}

#[test]
fn lockstep_applies_every_command_and_repeats_its_digest() {
    let (ending, first) = run("lock1", true, u64::MAX);
    assert_eq!(ending.unwrap(), Ending::Completed);
    let c = first.counters;
    assert_eq!(c.ticks, TICKS);
    assert_eq!((c.misses, c.late, c.future), (0, 0, 0), "{c:?}");
    assert_eq!(c.safe_state_ticks, 0);
    let (_, second) = run("lock2", true, u64::MAX);
    assert_eq!(
        first.digest_hex, second.digest_hex,
        "lockstep is deterministic"
    );
    assert_eq!(first.metrics, second.metrics);
}

#[test]
fn lockstep_fails_at_the_tick_whose_command_never_comes() {
    let (ending, results) = run("silent", true, 150);
    match ending {
        Err(RunError::LockstepTimeout { tick, .. }) => assert_eq!(tick, 150),
        other => panic!("expected a lockstep timeout at tick 150, got {other:?}"),
    }
    assert_eq!(results.counters.ticks, 151, "ticks 0..=150 ran");
    assert_eq!(results.counters.misses, 0);
}

#[test]
fn real_time_accounts_for_every_tick_as_applied_or_missed() {
    let (ending, results) = run("rt", false, u64::MAX);
    assert_eq!(ending.unwrap(), Ending::Completed);
    let c = results.counters;
    assert_eq!(c.ticks, TICKS);
    assert_eq!(
        results.release_lateness.count as u64, TICKS,
        "one wake per tick"
    );
    // Tick 0 has no command due; each later tick applied Command{k−1} or missed it.
    assert_eq!(
        results.end_to_end.count as u64 + c.misses,
        TICKS - 1,
        "{c:?}, {} applied",
        results.end_to_end.count
    );
    assert_eq!(results.missed_ticks.len() as u64, c.misses);
}
