//! Every fault of the `faulty` fixture through a real plugin boundary: bad numbers come
//! back as they are (judging them is the controller's job), an error and a panic become
//! [`StepFault`]s with the plugin's message (a panic's names its location), a panic does
//! not unwind into the host, an overrun returns late but normally, and an allocation
//! inside the plugin shows in the plugin's own allocation count.

mod common;

use common::*;
use skyloop_law_abi::{LawInput, PluginError, PluginLibrary, StepFault};
use skyloop_shared_types::state::VehicleState;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn faulty(dir: &TempDir) -> Arc<PluginLibrary> {
    PluginLibrary::open("faulty", &dir.policy()).unwrap()
}

fn input(tick: u64) -> LawInput {
    LawInput::new(tick, tick as f64 * 1e-3, &VehicleState::AT_REST)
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
