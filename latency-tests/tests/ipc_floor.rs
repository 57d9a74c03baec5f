//! The IPC floor between two processes, as the harness runs it: this test binary
//! re-executes itself as the pong (the ignored test below, selected by an environment
//! variable) and runs the ping here. What it checks is the floor's composition (two hops
//! per round trip), never a wall-clock bound.

use skyloop_latency::ipc_floor::{
    run_ping, run_pong, FloorConfig, FloorResult, DEFAULT_PONG_STOP_AFTER, WARMUP_ROUND_TRIPS,
};
use skyloop_runtime::ports::remove_instance_leftovers;
use std::process::{Command, Stdio};

/// Set in the child: `instance,samples,period_ns,pong_cpu` (`-` for no pinning).
const CHILD_ENV: &str = "SKYLOOP_IPC_FLOOR_CHILD";

use skyloop_runtime::ports::instance_files as leftovers;

fn config(instance: &str, samples: u64, period_ns: u64) -> FloorConfig {
    FloorConfig {
        samples,
        period_ns,
        ..FloorConfig::new(instance)
    }
}

/// The pong process's body; does nothing unless started by the test below.
#[test]
#[ignore = "the pong half of ipc_floor_two_processes; started by it"]
fn ipc_floor_child_pong() {
    let Ok(spec) = std::env::var(CHILD_ENV) else {
        return;
    };
    let mut fields = spec.split(',');
    let instance = fields.next().unwrap();
    let samples: u64 = fields.next().unwrap().parse().unwrap();
    let period_ns: u64 = fields.next().unwrap().parse().unwrap();
    let answered = run_pong(
        &config(instance, samples, period_ns),
        DEFAULT_PONG_STOP_AFTER,
    )
    .expect("the pong failed");
    println!("answered {answered}");
}

/// The floor's contract ([`FloorResult::composition_error`]): each round trip contains
/// its two hops.
fn assert_composed_of_two_hops(result: &FloorResult) {
    if let Some(broken) = result.composition_error() {
        panic!("{broken}\n{:#?}", result.summary());
    }
}

fn two_processes(test: &str, samples: u64, period_ns: u64, cpus: Option<(usize, usize)>) {
    let instance = format!("floor{}-{test}", std::process::id());
    let config = FloorConfig {
        ping_cpu: cpus.map(|c| c.0),
        pong_cpu: cpus.map(|c| c.1),
        ..config(&instance, samples, period_ns)
    };
    let pong_cpu = config.pong_cpu.map_or("-".to_string(), |c| c.to_string());
    let child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "ipc_floor_child_pong",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(
            CHILD_ENV,
            format!("{instance},{samples},{period_ns},{pong_cpu}"),
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the pong process");
    let result = run_ping(&config);
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "pong process failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let result = result.unwrap();
    // The pong is reaped: whatever it still held is removable now.
    remove_instance_leftovers(&instance).unwrap();
    assert!(
        stdout.contains(&format!("answered {}", WARMUP_ROUND_TRIPS + samples)),
        "{stdout}"
    );
    assert_eq!(result.lost, 0);
    assert_eq!(result.warmup_lost, 0);
    assert_eq!(result.one_way_ns.len(), 2 * samples);
    assert_eq!(result.round_trip_ns.len(), samples);
    assert_composed_of_two_hops(&result);
    assert!(
        leftovers(&instance).is_empty(),
        "stale shared memory: {:?}",
        leftovers(&instance)
    );
    println!("{:#?}\nwarnings: {:?}", result.summary(), result.warnings);
}

#[test]
fn ipc_floor_two_processes() {
    two_processes("twoproc", 300, 200_000, None);
}

/// `cargo test -p skyloop-latency --test ipc_floor -- --ignored --nocapture print`
#[test]
#[ignore = "prints the two-process floor at 1 ms; a measurement, not a check"]
fn ipc_floor_print_two_process_floor() {
    two_processes("print", 5_000, 1_000_000, None);
}

/// As above, the ping pinned to CPU 0 and the pong to CPU 1.
#[test]
#[ignore = "prints the pinned two-process floor at 1 ms; a measurement, not a check"]
fn ipc_floor_print_pinned_two_process_floor() {
    two_processes("printpinned", 5_000, 1_000_000, Some((0, 1)));
}
