//! Save/restore of a Rust plugin law's state through `export_law!`: the built-in laws say
//! they are stateless (nothing to save, an empty state restores, any other is refused);
//! the stateful fixture's state comes back bit for bit in a fresh instance; a panic or an
//! error in a save is a fault with its message, a state that does not fit is "too large",
//! and a restore the law refuses comes back with its reason.

use crate::common;

use common::*;
use skyloop_law_abi::{PluginError, SavedState, StepFault};

#[test]
fn the_built_in_laws_say_they_are_stateless() {
    let dir = TempDir::with_plugins(&[PASSIVE, SKYHOOK_LINEAR, SKYHOOK_NONLINEAR, HYBRID]);
    for name in ["passive", "skyhook-linear", "skyhook-nonlinear", "hybrid"] {
        let mut law = instantiate(&dir, name, "");
        assert!(law.supports_state(), "{name}");
        law.step(&input(0)).unwrap();
        let mut buf = [0x55u8; 16];
        assert_eq!(
            law.save_state(&mut buf),
            Ok(SavedState::Stateless),
            "{name}"
        );
        assert_eq!(buf, [0x55; 16], "{name}: a stateless save writes nothing");
        law.restore_state(&[]).unwrap();
        match law.restore_state(&[0; 4]) {
            Err(PluginError::StateRefused { law, message }) => {
                assert_eq!(law, name);
                assert_eq!(
                    message,
                    "refused: the law is stateless; it was given 4 bytes of state"
                );
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn a_stateful_laws_state_continues_in_a_fresh_instance() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    // From its 500th step on the law returns an error: the step count is its state.
    let params = "(fault: Error, after_steps: 500)";
    let mut law = instantiate(&dir, "faulty", params);
    for k in 0..300 {
        law.step(&input(k)).unwrap();
    }
    let mut buf = [0u8; 64];
    assert_eq!(
        law.save_state(&mut buf),
        Ok(SavedState::Saved { len_bytes: 8 })
    );
    assert_eq!(buf[..8], 300u64.to_le_bytes());
    let mut restored = instantiate(&dir, "faulty", params);
    restored.restore_state(&buf[..8]).unwrap();
    for k in 300..700 {
        assert_eq!(law.step(&input(k)), restored.step(&input(k)), "tick {k}");
    }
    assert!(
        restored.step(&input(700)).is_err(),
        "the fault came at step 500"
    );
    // Without the restore, a fresh instance would not fault until its own 500th step.
    let mut fresh = instantiate(&dir, "faulty", params);
    assert!(fresh.step(&input(300)).is_ok());
}

#[test]
fn faults_in_a_save_come_back_with_their_message() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let mut buf = [0u8; 64];
    match instantiate(&dir, "faulty", "(state_fault: SavePanic)").save_state(&mut buf) {
        Err(StepFault::Panic(m)) => {
            assert!(
                m.as_str().ends_with("faulty: injected panic in save"),
                "{m}"
            )
        }
        other => panic!("{other:?}"),
    }
    match instantiate(&dir, "faulty", "(state_fault: SaveError)").save_state(&mut buf) {
        Err(StepFault::Error(m)) => assert_eq!(m.as_str(), "faulty: injected error in save"),
        other => panic!("{other:?}"),
    }
    // Too large: the size is asked first and nothing is written.
    let mut large = instantiate(&dir, "faulty", "(state_bytes: 100)");
    assert_eq!(
        large.save_state(&mut buf),
        Ok(SavedState::TooLarge { size_bytes: 100 })
    );
    assert_eq!(buf, [0; 64]);
    // The law steps on after a failed save (the controller decides what a fault means).
    let mut panicky = instantiate(&dir, "faulty", "(state_fault: SavePanic)");
    let _ = panicky.save_state(&mut buf);
    assert_eq!(panicky.step(&input(1)), Ok([0.5; 4]));
}

#[test]
fn a_refused_restore_names_the_law_and_its_reason() {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let mut law = instantiate(&dir, "faulty", "(state_fault: RestoreError)");
    match law.restore_state(&7u64.to_le_bytes()) {
        Err(e @ PluginError::StateRefused { .. }) => assert_eq!(
            e.to_string(),
            "law `faulty` refused the state: refused: faulty: injected refusal of the state"
        ),
        other => panic!("{other:?}"),
    }
    let mut law = instantiate(&dir, "faulty", "");
    match law.restore_state(&[1, 2, 3]) {
        Err(PluginError::StateRefused { message, .. }) => {
            assert_eq!(message, "refused: a state of 3 bytes, 8 expected")
        }
        other => panic!("{other:?}"),
    }
}
