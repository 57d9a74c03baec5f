//! One law's own state in and out of a keyframe slot ([`LawSnapshot`]): a plugin's
//! through the ABI's optional state functions, an FMU's through FMI state serialisation,
//! the safe law's (none) trivially.
//!
//! A save runs on the loop thread at keyframe ticks, after the tick's command was sent,
//! and is guarded like a step: a plugin's save that returns an error, panics (caught at
//! the plugin boundary) or allocates is a fault of the law ([`LawFault::StateSave`]),
//! which its next step reports, so that it is taken out at the next tick. For a plugin it
//! allocates nothing; for an FMU it cannot avoid it: `fmi2SerializeFMUstate` allocates
//! inside the FMU (and `FmuLaw::serialize_state` hands the bytes over in a `Vec`), which
//! is why an FMU's save is not judged by the allocation count (docs/fmi.md, "Law state").
//! A restore runs off the loop on a fresh instance.

use crate::active_law::{ActiveLaw, LawBody, LawFault};
use skyloop_law_abi::host::thread_allocations;
use skyloop_law_abi::{FaultMessage, PluginLaw, SavedState, StepFault};
use skyloop_shared_types::messages::{FixedText, LawSnapshot, LawStateStatus, LAW_STATE_BYTES};
use std::fmt::Write;

impl ActiveLaw {
    /// Saves this law's state into `out` (`state_status`, `state`, `state_len`,
    /// `state_size_bytes`, `note`); a failed save also marks the law faulty for its next
    /// step. Allocates nothing for the safe law and for a plugin.
    pub fn save_state_into(&mut self, out: &mut LawSnapshot) {
        out.state_len = 0;
        out.state_size_bytes = 0;
        out.note = FixedText::EMPTY;
        let failure = match &mut self.body {
            LawBody::Safe { .. } => {
                out.state_status = LawStateStatus::Stateless;
                None
            }
            LawBody::Plugin(law) => save_plugin(law, out),
            LawBody::Fmu(law) => save_fmu(law, out),
        };
        if let Some(message) = failure {
            out.state_status = LawStateStatus::SaveFailed;
            out.note = FixedText::truncated(message.as_str());
            self.pending_fault = Some(LawFault::StateSave(message));
        }
    }

    /// Sets the state of this (fresh) instance from `bytes` a save wrote; the error is
    /// the law's reason for refusing them.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        match &mut self.body {
            LawBody::Safe { .. } if bytes.is_empty() => Ok(()),
            LawBody::Safe { .. } => Err("the safe law has no state".to_string()),
            LawBody::Plugin(law) => law.restore_state(bytes).map_err(|e| e.to_string()),
            LawBody::Fmu(law) => law.deserialize_state(bytes).map_err(|e| e.to_string()),
        }
    }
}

/// A plugin's save into `out`; the fault message when it failed.
fn save_plugin(law: &mut PluginLaw, out: &mut LawSnapshot) -> Option<FaultMessage> {
    let thread_before = thread_allocations::count();
    let plugin_before = law.library().allocations();
    let saved = law.save_state(&mut out.state);
    let allocations = match (thread_before, thread_allocations::count()) {
        (Some(before), Some(after)) => after.saturating_sub(before),
        _ => law.library().allocations().saturating_sub(plugin_before),
    };
    match saved {
        Err(StepFault::Error(m)) | Err(StepFault::Panic(m)) => Some(m),
        Ok(_) if allocations > 0 => {
            let mut m = FaultMessage::new();
            // Formatting into the inline message cannot fail and does not allocate.
            let _ = write!(
                m,
                "it allocated {allocations} time(s) while saving its state"
            );
            Some(m)
        }
        Ok(SavedState::Unsupported) => {
            out.state_status = LawStateStatus::NotSerialisable;
            out.note = FixedText::truncated(
                "its plugin exports no skyloop_law_state_size (built before the state functions)",
            );
            None
        }
        Ok(SavedState::Stateless) => {
            out.state_status = LawStateStatus::Stateless;
            None
        }
        Ok(SavedState::Saved { len_bytes }) => {
            out.state_status = LawStateStatus::Saved;
            // At most LAW_STATE_BYTES (the host checks the length), which fits in u32.
            out.state_len = len_bytes as u32;
            out.state_size_bytes = len_bytes as u64;
            None
        }
        Ok(SavedState::TooLarge { size_bytes }) => {
            too_large(out, size_bytes);
            None
        }
    }
}

/// An FMU's save into `out` (serialisation, which allocates in the FMU and here); the
/// fault message when it failed.
fn save_fmu(law: &mut skyloop_fmi::FmuLaw, out: &mut LawSnapshot) -> Option<FaultMessage> {
    let caps = law.library().capabilities();
    if !(caps.can_get_and_set_fmu_state && caps.can_serialize_fmu_state) {
        out.state_status = LawStateStatus::NotSerialisable;
        out.note = FixedText::truncated(
            "the FMU does not declare both canGetAndSetFMUstate and canSerializeFMUstate",
        );
        return None;
    }
    match law.serialize_state() {
        Ok(bytes) if bytes.len() <= LAW_STATE_BYTES => {
            out.state[..bytes.len()].copy_from_slice(&bytes);
            out.state_status = LawStateStatus::Saved;
            out.state_len = bytes.len() as u32;
            out.state_size_bytes = bytes.len() as u64;
            None
        }
        Ok(bytes) => {
            too_large(out, bytes.len());
            None
        }
        Err(e) => Some(FaultMessage::from_text(&e.to_string())),
    }
}

fn too_large(out: &mut LawSnapshot, size_bytes: usize) {
    out.state_status = LawStateStatus::TooLarge;
    out.state_size_bytes = size_bytes as u64;
    let mut note = FaultMessage::new();
    // Formatting into the inline message cannot fail and does not allocate.
    let _ = write!(
        note,
        "its state is {size_bytes} bytes; a keyframe holds at most {LAW_STATE_BYTES}"
    );
    out.note = FixedText::truncated(note.as_str());
}
