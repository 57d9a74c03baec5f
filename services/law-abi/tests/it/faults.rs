//! Every fault of the `faulty` fixture through a real plugin boundary: bad numbers come
//! back as they are (judging them is the controller's job), an error and a panic become
//! [`StepFault`]s with the plugin's message (a panic's names its location), a panic does
//! not unwind into the host, an overrun returns late but normally, an allocation inside
//! the plugin shows in the plugin's own allocation count and in the observed step, a
//! blocking step shows as a voluntary context switch, and another thread's calls into
//! the same library are never charged to a loop step.

use crate::common;

use common::*;
use skyloop_law_abi::{PluginError, PluginLibrary, StepFault, StepSide};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn faulty(dir: &TempDir) -> Arc<PluginLibrary> {
    PluginLibrary::open("faulty", &dir.policy()).unwrap()
}

#[test]
fn nan_infinity_and_out_of_range_come_back_as_they_are() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let library = faulty(&dir);
    let v = vehicle_ron();
    let mut nan = library.instantiate(&v, "(fault: Nan)", "p").unwrap();
    let c = nan.step(&input(0)).unwrap();
    assert!(c[0].is_nan() && c[1..] == [0.5; 3], "{c:?}");
    let mut inf = library.instantiate(&v, "(fault: Infinity)", "p").unwrap();
    let c = inf.step(&input(0)).unwrap();
    assert!(c[0] == f64::INFINITY && c[1..] == [0.5; 3], "{c:?}");
    let mut big = library.instantiate(&v, "(fault: OutOfRange)", "p").unwrap();
    assert_eq!(big.step(&input(0)), Ok([5.0; 4]));
}

#[test]
fn an_error_is_a_step_fault_with_the_message() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let mut law = faulty(&dir)
        .instantiate(&vehicle_ron(), "(fault: Error)", "p")
        .unwrap();
    match law.step(&input(0)) {
        Err(StepFault::Error(m)) => assert_eq!(m.as_str(), "faulty: injected error"),
        other => panic!("expected an error, got {other:?}"),
    }
}

#[test]
fn a_panic_is_caught_in_the_plugin_and_the_host_goes_on() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let library = faulty(&dir);
    let mut law = library
        .instantiate(&vehicle_ron(), "(fault: Panic)", "p")
        .unwrap();
    for tick in 0..3 {
        match law.step(&input(tick)) {
            Err(StepFault::Panic(m)) => assert_faulty_panic_message(m.as_str()),
            other => panic!("expected a panic fault, got {other:?}"),
        }
    }
    drop(law);
    // Another instance of the same library still works.
    let mut healthy = library
        .instantiate(&vehicle_ron(), "(current_a: 0.75)", "p")
        .unwrap();
    assert_eq!(healthy.step(&input(3)), Ok([0.75; 4]));
}

#[test]
fn an_overrun_returns_late_with_the_normal_current() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let mut law = faulty(&dir)
        .instantiate(
            &vehicle_ron(),
            "(fault: Overrun, overrun_us: 2000, current_a: 0.4)",
            "p",
        )
        .unwrap();
    // The plugin busy-waits on the same monotonic clock, so this is a lower bound that
    // holds on any machine, however loaded; no upper bound is asserted.
    let start = Instant::now();
    let out = law.step(&input(0));
    let elapsed = start.elapsed();
    assert_eq!(out, Ok([0.4; 4]));
    assert!(elapsed >= Duration::from_micros(2000), "{elapsed:?}");
}

#[test]
fn an_allocation_in_the_plugin_shows_in_its_count() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let library = faulty(&dir);
    let v = vehicle_ron();
    let mut normal = library.instantiate(&v, "", "p").unwrap();
    let mut allocating = library.instantiate(&v, "(fault: Allocate)", "p").unwrap();
    let before = library.allocations();
    assert!(
        before > 0,
        "creating instances allocates (parsing), so the count runs"
    );
    for tick in 0..100 {
        assert_eq!(normal.step(&input(tick)), Ok([0.5; 4]));
    }
    assert_eq!(library.allocations(), before, "a normal step allocated");
    assert_eq!(allocating.step(&input(0)), Ok([0.5; 4]));
    let after = library.allocations();
    assert!(after > before, "the allocating step was not counted");
    assert_eq!(normal.step(&input(100)), Ok([0.5; 4]));
    assert_eq!(library.allocations(), after);
}

#[test]
fn the_fault_waits_for_after_steps() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let mut law = faulty(&dir)
        .instantiate(&vehicle_ron(), "(fault: OutOfRange, after_steps: 5)", "p")
        .unwrap();
    for tick in 0..5 {
        assert_eq!(law.step(&input(tick)), Ok([0.5; 4]), "tick {tick}");
    }
    for tick in 5..8 {
        assert_eq!(law.step(&input(tick)), Ok([5.0; 4]), "tick {tick}");
    }
}

#[test]
fn fail_create_is_refused_with_the_reason() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    match faulty(&dir).instantiate(&vehicle_ron(), "(fail_create: true)", "faulty.ron") {
        Err(PluginError::Create { law, message }) => {
            assert_eq!(law, "faulty");
            assert_eq!(message, "faulty.ron: fail_create is set");
        }
        other => panic!("expected a create error, got {other:?}"),
    }
}

#[test]
fn an_observed_step_counts_the_allocations_of_its_own_step() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let library = faulty(&dir);
    let v = vehicle_ron();
    let mut normal = library.instantiate(&v, "", "p").unwrap();
    let mut allocating = library
        .instantiate(&v, "(fault: Allocate, after_steps: 2)", "p")
        .unwrap();
    for side in [StepSide::Loop, StepSide::Announced] {
        let observed = normal.step_observed(&input(0), side);
        assert_eq!(observed.result, Ok([0.5; 4]));
        assert_eq!(observed.allocations, Some(0), "{side:?}");
    }
    let counts: Vec<_> = (0..4)
        .map(|tick| {
            allocating
                .step_observed(&input(tick), StepSide::Loop)
                .allocations
        })
        .collect();
    assert_eq!(counts, [Some(0), Some(0), Some(1), Some(1)]);
}

#[test]
fn a_blocking_step_is_a_voluntary_context_switch_and_a_normal_one_is_not() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let library = faulty(&dir);
    let mut law = library
        .instantiate(
            &vehicle_ron(),
            "(fault: Block, after_steps: 100, block_us: 500)",
            "p",
        )
        .unwrap();
    for tick in 0..100 {
        let observed = law.step_observed(&input(tick), StepSide::Loop);
        assert_eq!(observed.result, Ok([0.5; 4]));
        assert_eq!(
            observed.usage.voluntary_switches, 0,
            "tick {tick}: {observed:?}"
        );
    }
    let blocked = law.step_observed(&input(100), StepSide::Loop);
    assert_eq!(blocked.result, Ok([0.5; 4]));
    assert!(blocked.usage.voluntary_switches >= 1, "{blocked:?}");
    // A sleep's lower bound holds on any machine; no upper bound is asserted.
    assert!(blocked.usage.wall_ns >= 500_000, "{blocked:?}");
    assert_eq!(blocked.allocations, Some(0));
}

#[test]
fn another_threads_creates_and_destroys_are_never_charged_to_a_loop_step() {
    /// Loop steps to make while the other thread works (2000 × 50 µs of busy step).
    const LOOP_STEPS: u64 = 2000;
    let dir = TempDir::with_plugins(&[FAULTY]);
    let library = faulty(&dir);
    // A second handle of the same file: the same loaded library and counter.
    let same_file = faulty(&dir);
    let shared_before = library.allocations();
    drop(same_file.instantiate(&vehicle_ron(), "", "p").unwrap());
    assert!(
        library.allocations() > shared_before,
        "one counter for both handles"
    );
    // Each loop step busy-waits 50 µs (the window in which the other thread's
    // allocations could be charged to it), allocating nothing.
    let mut law = library
        .instantiate(&vehicle_ron(), "(fault: Overrun, overrun_us: 50)", "p")
        .unwrap();
    let enough = Arc::new(AtomicBool::new(false));
    let manager = {
        let enough = Arc::clone(&enough);
        std::thread::spawn(move || {
            let v = vehicle_ron();
            let (before, mut cycles) = (same_file.allocations(), 0u64);
            // Creating allocates, and so does every step of this law: 21 allocations a
            // cycle, interleaved with the loop's steps, until the loop has made its steps.
            while !enough.load(Ordering::SeqCst) {
                let mut shadow = same_file.instantiate(&v, "(fault: Allocate)", "p").unwrap();
                for tick in 0..20 {
                    let observed = shadow.step_observed(&input(tick), StepSide::Announced);
                    assert_eq!(observed.allocations, Some(1));
                }
                cycles += 1;
            }
            (cycles, same_file.allocations() - before)
        })
    };
    let (mut judged, mut unknown) = (0u64, 0u64);
    while judged + unknown < LOOP_STEPS {
        let observed = law.step_observed(&input(judged + unknown), StepSide::Loop);
        assert_eq!(observed.result, Ok([0.5; 4]));
        match observed.allocations {
            Some(0) => judged += 1,
            None => unknown += 1,
            Some(n) => panic!("a loop step was charged {n} allocations of the other thread"),
        }
    }
    enough.store(true, Ordering::SeqCst);
    let (cycles, manager_allocations) = manager.join().unwrap();
    assert!(manager_allocations >= 21 * cycles, "{manager_allocations}");
    println!(
        "loop steps judged {judged}, not judged (overlapping) {unknown}; the other thread's \
         cycles {cycles}, allocations {manager_allocations}"
    );
}
