//! The real-time side of hot swap with real plugins, in process: a law offered through the
//! slot computes the very next command; the slew limit holds over the hand-over; every
//! fault kind of the `faulty` fixture (allocation and blocking included) is replaced
//! within the same tick by the warm previous law (or by the safe law); and none of it
//! allocates on the loop's thread.

use crate::common;

use common::{assert_fault_hand_over, input, name, reference, Rig};
use skyloop_controller::swap_channels::{LawEvent, TakeOverCause};
use skyloop_model::LawKind;
use skyloop_shared_types::config::LawFallback;
use skyloop_shared_types::messages::CommandStatus;
use skyloop_test_support::alloc_count::allocations_in;

#[test]
fn a_swap_takes_over_at_the_next_tick_and_the_slew_limit_holds() {
    let mut rig = Rig::new("skyhook-nonlinear", LawFallback::Previous);
    let slew = rig.config.swap.slew_limit_a_per_tick;
    let slew_ticks = rig.config.swap.slew_ticks as u64;
    let mut last = [0.0; 4];
    for k in 0..200 {
        let s = rig.runner.step(&input(k));
        assert_eq!(name(&s), "skyhook-nonlinear");
        assert_eq!(
            s.current_a,
            reference(LawKind::SkyhookNonlinear, k),
            "tick {k}"
        );
        last = s.current_a;
    }
    assert!(
        last.iter().any(|&c| c > 2.0 * slew),
        "a current worth slewing: {last:?}"
    );
    let passive = rig.prepare("passive", "(current_a: 0.0)");
    assert!(rig.manager.offer(passive).is_none());
    for k in 200..200 + slew_ticks + 20 {
        let s = rig.runner.step(&input(k));
        assert_eq!(name(&s), "passive", "tick {k}");
        assert_eq!(
            s.flags & CommandStatus::LAW_SWAPPED != 0,
            k == 200,
            "tick {k}"
        );
        for (d, (now, before)) in s.current_a.iter().zip(last).enumerate() {
            let step = (now - before).abs();
            assert!(
                step <= slew + 1e-12,
                "tick {k} damper {d}: {step} A in one tick"
            );
        }
        if k >= 200 + slew_ticks {
            assert_eq!(s.current_a, [0.0; 4], "the law's own output after the slew");
        }
        last = s.current_a;
    }
    let events = rig.events();
    assert!(
        events.contains(&LawEvent::Arrangement {
            tick: 200,
            current: 2,
            previous: Some(1),
            cause: TakeOverCause::Swap
        }),
        "{events:?}"
    );
    assert_eq!(rig.runner.swaps, 1);
}

#[test]
fn every_fault_kind_hands_the_same_tick_to_the_warm_previous_law() {
    let faults = [
        "Nan",
        "Infinity",
        "OutOfRange",
        "Error",
        "Panic",
        "Allocate",
        "Block",
        "Overrun",
    ];
    for fault in faults {
        let mut rig = Rig::new("skyhook-linear", LawFallback::Previous);
        for k in 0..50 {
            rig.runner.step(&input(k));
        }
        let faulty = rig.prepare("faulty", &format!("(fault: {fault}, after_steps: 30)"));
        rig.manager.offer(faulty);
        // The shadow run stepped the instance twice; it faults from its 31st step, the
        // 29th in the loop: tick 50 + 28; an overrun counts once `step_budget_overruns`
        // steps were over budget.
        let fault_tick = match fault {
            "Overrun" => 78 + u64::from(rig.config.step_budget_overruns) - 1,
            _ => 78,
        };
        for k in 50..200 {
            let s = rig.runner.step(&input(k));
            assert_fault_hand_over(&s, k, fault_tick, "skyhook-linear", fault);
            if k >= fault_tick {
                assert!(s
                    .current_a
                    .iter()
                    .all(|c| c.is_finite() && (0.0..=2.0).contains(c)));
            }
            if k >= fault_tick + rig.config.swap.slew_ticks as u64 {
                assert_eq!(s.current_a, reference(LawKind::SkyhookLinear, k), "{fault}");
            }
        }
        let events = rig.events();
        let faults: Vec<_> = events
            .iter()
            .filter_map(|e| match e {
                LawEvent::Fault {
                    tick,
                    generation,
                    fault,
                } => Some((*tick, *generation, fault.kind())),
                _ => None,
            })
            .collect();
        let kind = match fault {
            "Nan" | "Infinity" => "non-finite",
            "OutOfRange" => "out-of-range",
            "Error" => "error",
            "Panic" => "panic",
            "Allocate" => "allocation",
            "Block" => "blocked",
            _ => "overrun",
        };
        assert_eq!(faults, vec![(fault_tick, 2, kind)], "{fault}: {events:?}");
        assert!(events.contains(&LawEvent::Arrangement {
            tick: fault_tick,
            current: 1,
            previous: None,
            cause: TakeOverCause::Fallback
        }));
        let retired = rig
            .manager
            .next_retired()
            .expect("the faulty instance, to destroy");
        assert_eq!(retired.generation(), 2);
    }
}

#[test]
fn without_a_previous_law_the_safe_law_takes_over() {
    let mut rig = Rig::new("skyhook-linear", LawFallback::Safe);
    let faulty = rig.prepare("faulty", "(fault: Nan, after_steps: 12)");
    rig.manager.offer(faulty);
    let mut seen_safe = false;
    for k in 0..300 {
        let s = rig.runner.step(&input(k));
        if k >= 10 {
            assert_eq!(name(&s), "safe", "tick {k}");
            assert!(s.flags & CommandStatus::SAFE_LAW != 0);
            seen_safe = true;
        }
        if k >= 10 + rig.config.swap.slew_ticks as u64 {
            assert_eq!(s.current_a, [1.0; 4], "the safe current after the slew");
        }
    }
    assert!(seen_safe);
    // The skyhook-linear instance was retired at the swap (policy Safe keeps no previous).
    let generations: Vec<u64> = std::iter::from_fn(|| rig.manager.next_retired())
        .map(|l| l.generation())
        .collect();
    assert_eq!(generations, vec![1, 2]);
}

#[test]
fn swaps_and_faults_do_not_allocate_on_the_loop_thread() {
    let mut rig = Rig::new("skyhook-nonlinear", LawFallback::Previous);
    let mut laws = Vec::new();
    for i in 0..6 {
        let spec = ["skyhook-linear", "passive", "skyhook-nonlinear"][i % 3];
        laws.push(rig.prepare(spec, ""));
    }
    for fault in ["Panic", "Allocate", "Block"] {
        laws.push(rig.prepare("faulty", &format!("(fault: {fault}, after_steps: 40)")));
    }
    let mut total = 0;
    let mut k = 0;
    for law in laws {
        rig.manager.offer(law);
        for _ in 0..100 {
            let (_, n) = allocations_in(|| rig.runner.step(&input(k)));
            total += n;
            k += 1;
        }
        // Drain on this (the manager's) side, outside the counted region.
        rig.events();
        while rig.manager.next_retired().is_some() {}
        while rig.manager.next_estimate().is_some() {}
    }
    assert_eq!(rig.runner.swaps, 9);
    assert_eq!(rig.runner.faults, 3);
    assert_eq!(total, 0, "allocations on the loop thread over {k} steps");
}
