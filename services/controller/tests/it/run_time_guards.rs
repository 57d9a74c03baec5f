//! The guards of issue 12 with the real `faulty` plugin, in process: a law that starts
//! to allocate or to block after its shadow run is taken out at exactly the tick it does
//! so, and that tick's command is the warm previous law's, flagged `LAW_FAULT`; the
//! shadow run stops at the first step that allocates, blocks or completes the overrun
//! rule, and its refusal names that step; and swapping to the same plugin file while an
//! instance of it runs — the manager creating, shadow-running and destroying instances
//! of the very library the loop steps — never charges their allocations to the loop.

use crate::common;

use common::{assert_fault_hand_over, input, reference, Rig};
use skyloop_controller::swap_channels::LawEvent;
use skyloop_law_abi::LawInput;
use skyloop_model::LawKind;
use skyloop_shared_types::messages::CommandStatus;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The number that follows `prefix` in `text`.
fn number_after(text: &str, prefix: &str) -> u64 {
    let rest = &text[text
        .find(prefix)
        .unwrap_or_else(|| panic!("no `{prefix}` in: {text}"))
        + prefix.len()..];
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().unwrap()
}

/// A rig running skyhook-linear without slew limiting, so that a command is exactly the
/// law's output.
fn rig_without_slew() -> Rig {
    Rig::with("skyhook-linear", |config| config.swap.slew_ticks = 0)
}

#[test]
fn allocating_or_blocking_after_the_shadow_run_is_taken_out_at_that_tick() {
    const SHADOW: u64 = 20;
    const AFTER_STEPS: u64 = 25;
    for (fault, kind) in [("Allocate", "allocation"), ("Block", "blocked")] {
        let mut rig = rig_without_slew();
        for k in 0..50 {
            rig.runner.step(&input(k));
        }
        let recent: Vec<LawInput> = (50 - SHADOW..50).map(input).collect();
        let params = format!("(fault: {fault}, after_steps: {AFTER_STEPS}, block_us: 500)");
        let faulty = rig.prepare_on("faulty", &params, &recent).unwrap();
        assert!(rig.manager.offer(faulty).is_none());
        // The shadow run made SHADOW steps; the loop's step AFTER_STEPS - SHADOW + 1 is
        // the first faulty one.
        let fault_tick = 50 + AFTER_STEPS - SHADOW;
        for k in 50..fault_tick + 20 {
            let s = rig.runner.step(&input(k));
            assert_fault_hand_over(&s, k, fault_tick, "skyhook-linear", fault);
            let expected = match k < fault_tick {
                true => [0.5; 4],
                false => reference(LawKind::SkyhookLinear, k),
            };
            assert_eq!(s.current_a, expected, "{fault} tick {k}");
        }
        let faults: Vec<_> = rig
            .events()
            .into_iter()
            .filter_map(|e| match e {
                LawEvent::Fault {
                    tick,
                    generation,
                    fault,
                } => Some((tick, generation, fault.kind(), fault.to_string())),
                _ => None,
            })
            .collect();
        assert_eq!(faults.len(), 1, "{fault}: {faults:?}");
        let (tick, generation, got_kind, detail) = &faults[0];
        assert_eq!(
            (*tick, *generation, *got_kind),
            (fault_tick, 2, kind),
            "{detail}"
        );
        match fault {
            "Allocate" => assert!(detail.contains("(1 allocation)"), "{detail}"),
            _ => assert!(detail.contains("voluntary context switch"), "{detail}"),
        }
    }
}

#[test]
fn a_law_that_overruns_in_its_shadow_run_is_refused_after_the_allowed_overruns() {
    let mut rig = rig_without_slew();
    let recent: Vec<LawInput> = (0..500).map(input).collect();
    let reason = rig
        .prepare_on("faulty", "(fault: Overrun, overrun_us: 1000)", &recent)
        .err()
        .expect("an overrunning law is refused");
    // The overrun rule of the loop: `step_budget_overruns` of the last 16 steps. Every
    // step of this law busy-waits 1 ms, so the run stops as soon as that many were over
    // the budget; a step cut short by preemption (CPU time) can only delay it within the
    // window, never let the run go on to 500.
    let allowed = u64::from(rig.config.step_budget_overruns);
    let overruns = number_after(&reason, "): ");
    assert_eq!(overruns, allowed, "{reason}");
    let stopped_at = number_after(&reason, "estimate ");
    assert!(
        (allowed..=16).contains(&stopped_at),
        "stopped at step {stopped_at}: {reason}"
    );
    assert!(reason.contains("of 500 (tick "), "{reason}");
    println!("refused at shadow step {stopped_at}: {reason}");
}

#[test]
fn a_law_that_blocks_or_allocates_in_its_shadow_run_is_refused_at_that_step() {
    let mut rig = rig_without_slew();
    let recent: Vec<LawInput> = (0..500).map(input).collect();
    for (fault, what) in [("Block", "blocked"), ("Allocate", "allocated")] {
        let reason = rig
            .prepare_on(
                "faulty",
                &format!("(fault: {fault}, after_steps: 7, block_us: 200)"),
                &recent,
            )
            .err()
            .unwrap_or_else(|| panic!("{fault} is refused"));
        assert!(
            reason.starts_with("shadow run, estimate 8 of 500 (tick 7): the law "),
            "{reason}"
        );
        assert!(reason.contains(what), "{reason}");
    }
}

#[test]
fn a_swap_to_the_same_plugin_while_it_runs_is_not_charged_its_allocations() {
    const SWAPS: u64 = 30;
    // Every law here is the same file: each step busy-waits 50 µs (under the budget, so
    // no fault) and allocates nothing; creating one of the swapped-in instances
    // allocates 2000 times. The loop thread steps the running and the warm instance back
    // to back, without pause, while this thread (the manager) creates, shadow-runs and
    // destroys instances of the very library the loop steps.
    let law = "(fault: Overrun, overrun_us: 50)";
    let building = "(fault: Overrun, overrun_us: 50, create_allocations: 2000)";
    let mut rig = Rig::with("faulty", |config| config.swap.slew_ticks = 0);
    let first = rig.prepare_on("faulty", law, &[input(0)]).unwrap();
    assert!(rig.manager.offer(first).is_none());
    let loader = common::loader(&rig.config);
    let mut runner = rig.runner;
    let stop = Arc::new(AtomicBool::new(false));
    let looping = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            let mut tick = 0;
            while !stop.load(Ordering::SeqCst) {
                let s = runner.step(&input(tick));
                assert_eq!(s.flags & CommandStatus::LAW_FAULT, 0, "tick {tick}");
                tick += 1;
            }
            (runner, tick)
        })
    };
    let recent: Vec<LawInput> = (0..20).map(input).collect();
    let mut events = Vec::new();
    'swaps: for generation in 3..3 + SWAPS {
        let prepared = loader
            .prepare("faulty", building, "test.ron", generation, &recent)
            .unwrap();
        assert!(rig.manager.offer(prepared.law).is_none());
        // Until the loop has installed it; the retired instances are destroyed here.
        loop {
            while let Some(retired) = rig.manager.next_retired() {
                drop(retired);
            }
            while rig.manager.next_estimate().is_some() {}
            let before = events.len();
            events.extend(std::iter::from_fn(|| rig.manager.next_event()));
            let installed = events[before..].iter().any(
                |e| matches!(e, LawEvent::Arrangement { current, .. } if *current == generation),
            );
            if installed {
                break;
            }
            if looping.is_finished() {
                break 'swaps; // It failed: its join below says why.
            }
            std::thread::sleep(std::time::Duration::from_micros(100));
        }
    }
    stop.store(true, Ordering::SeqCst);
    let (runner, ticks) = looping.join().unwrap();
    let faults: Vec<_> = events
        .iter()
        .filter(|e| matches!(e, LawEvent::Fault { .. }))
        .collect();
    assert!(faults.is_empty(), "false faults: {faults:?}");
    assert_eq!(runner.faults, 0);
    assert_eq!(runner.swaps, SWAPS + 1);
    println!("{ticks} ticks, {} swaps, no fault", runner.swaps);
}
