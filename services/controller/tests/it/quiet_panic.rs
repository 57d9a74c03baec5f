//! A law that panics after its shadow run, under `RUST_BACKTRACE=full`, in process: it is
//! taken out at the tick it panics, that tick's command is the warm previous law's with
//! `LAW_FAULT`, the panic made at most a few allocations in the plugin (its payload and
//! the unwinder's exception, not a backtrace's 10⁵), its message names its location, and
//! nothing was written to stderr. The scenario runs in a child process — this test
//! binary again, with `RUST_BACKTRACE=full` in its environment and its stderr captured —
//! so that the variable is there before any plugin is loaded and stderr is the plugin's.

use crate::common;

use common::{assert_fault_hand_over, input, reference, Rig};
use skyloop_controller::swap_channels::LawEvent;
use skyloop_law_abi::LawInput;
use skyloop_model::LawKind;
use std::process::Command;
use std::sync::Arc;

/// Set in the child's environment: the child test runs only when it is present.
const CHILD: &str = "SKYLOOP_CONTROLLER_QUIET_PANIC_CHILD";
/// What the child prints once every check passed.
const CHECKED: &str = "child: every check passed";

#[test]
fn a_panicking_law_under_rust_backtrace_full_is_taken_out_quietly_at_that_tick() {
    let output = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "quiet_panic::child_panicking_law",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD, "1")
        .env("RUST_BACKTRACE", "full")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "child failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains(CHECKED), "the child did not run:\n{stdout}");
    assert_eq!(stderr, "", "written to stderr while the law panicked");
}

#[test]
#[ignore = "the child of the test above"]
fn child_panicking_law() {
    if std::env::var_os(CHILD).is_none() {
        return;
    }
    assert_eq!(std::env::var("RUST_BACKTRACE").as_deref(), Ok("full"));
    let mut rig = Rig::with("skyhook-linear", |config| config.swap.slew_ticks = 0);
    for k in 0..50 {
        rig.runner.step(&input(k));
    }
    // Shadow-run on 20 estimates; the 26th step panics: the loop's 6th, tick 55.
    let recent: Vec<LawInput> = (30..50).map(input).collect();
    let faulty = rig
        .prepare_on("faulty", "(fault: Panic, after_steps: 25)", &recent)
        .unwrap();
    let library = Arc::clone(faulty.as_plugin().unwrap().library());
    assert!(rig.manager.offer(faulty).is_none());
    let fault_tick = 55;
    for k in 50..fault_tick {
        let s = rig.runner.step(&input(k));
        assert_fault_hand_over(&s, k, fault_tick, "skyhook-linear", "panic");
    }
    let before = library.allocations();
    let s = rig.runner.step(&input(fault_tick));
    let panic_allocations = library.allocations() - before;
    assert_fault_hand_over(&s, fault_tick, fault_tick, "skyhook-linear", "panic");
    assert_eq!(s.current_a, reference(LawKind::SkyhookLinear, fault_tick));
    assert!(
        panic_allocations <= 4,
        "{panic_allocations} allocations in the plugin for one panic"
    );
    let fault = rig
        .events()
        .into_iter()
        .find_map(|e| match e {
            LawEvent::Fault { tick, fault, .. } => Some((tick, fault)),
            _ => None,
        })
        .expect("the fault event");
    assert_eq!((fault.0, fault.1.kind()), (fault_tick, "panic"));
    let detail = fault.1.to_string();
    assert!(
        detail.starts_with("the law panicked: panicked at ")
            && detail.contains("faulty/src/lib.rs:")
            && detail.ends_with(": faulty: injected panic"),
        "{detail}"
    );
    println!("\n{CHECKED}: {panic_allocations} plugin allocations; {detail}");
}
