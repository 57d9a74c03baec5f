//! The controller's keyframes: [`capture`] writes everything the law runner needs to
//! continue bit for bit from tick k+1 into a [`ControllerKeyframe`] (called by the loop
//! thread at keyframe ticks, after Command{k} was sent), and [`restore_into`] /
//! [`restore`] put a runner — built as the replay engine builds it, with a [`LawLoader`] —
//! in the state a keyframe recorded, or say why they cannot ([`KeyframeRestoreError`]).
//!
//! What is saved (`skyloop_shared_types::messages::ControllerKeyframe` explains each
//! field): the running and the warm previous law — identity (file, SHA-256, parameters),
//! generation, the overrun window of its step guard, its own state (`crate::law_state`)
//! — the slew limiter, and the swap and fault counters. The safe law after a fault is the
//! running slot's [`LawSlotKind::Safe`]; a faulted law is in no slot.
//!
//! The keyframe period is the loop configuration's `keyframe_every_s` in ticks
//! (`check_keyframe_period`, as the observer's).

use crate::active_law::ActiveLaw;
use crate::law_loader::LawLoader;
use crate::swap_channels::RealtimeEnd;
use crate::LawRunner;
use skyloop_shared_types::config::{LawFallback, SwapConfig};
use skyloop_shared_types::messages::{
    ControllerKeyframe, LawIdentityStatus, LawSlotKind, LawSnapshot, LawStateStatus,
    CONTROLLER_KEYFRAME_FORMAT,
};

/// Ticks between keyframes of the default `keyframe_every_s` (10 s) at 1 kHz.
pub const DEFAULT_KEYFRAME_EVERY_TICKS: u64 = 10_000;

/// True when `tick` is a keyframe tick (`tick % every_ticks == 0`, tick 0 included); never
/// when `every_ticks` is 0 (keyframes off).
pub fn is_keyframe_tick(tick: u64, every_ticks: u64) -> bool {
    every_ticks > 0 && tick.is_multiple_of(every_ticks)
}

/// Writes the keyframe of `tick` (whose command was just sent) into `out`. Allocates
/// nothing when the laws are plugins or the safe law (an FMU's serialisation allocates).
/// A law whose save fails is taken out at the next tick (`LawFault::StateSave`).
pub fn capture(runner: &mut LawRunner, tick: u64, out: &mut ControllerKeyframe) {
    out.format = CONTROLLER_KEYFRAME_FORMAT;
    out.tick = tick;
    out.swaps = runner.swaps;
    out.faults = runner.faults;
    let (current, previous, slew) = runner.parts_mut();
    out.slew = slew.snapshot();
    capture_slot(current, &mut out.current);
    match previous {
        Some(p) => capture_slot(p, &mut out.previous),
        None => clear_slot(&mut out.previous),
    }
}

fn capture_slot(law: &mut ActiveLaw, out: &mut LawSnapshot) {
    out.kind = law.slot_kind();
    out.generation = law.generation();
    out.overrun_bits = u32::from(law.guard.overrun_bits);
    let identity = law.identity();
    out.identity_status = identity.status;
    out.spec = identity.spec;
    out.sha256 = identity.sha256;
    out.params = identity.params;
    out.params_origin = identity.params_origin;
    law.save_state_into(out);
}

fn clear_slot(out: &mut LawSnapshot) {
    out.kind = LawSlotKind::Absent;
    out.generation = 0;
    out.overrun_bits = 0;
    out.identity_status = LawIdentityStatus::Complete;
    out.state_status = LawStateStatus::Stateless;
    out.state_len = 0;
    out.state_size_bytes = 0;
}

/// Which slot a restore error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// The running law.
    Current,
    /// The warm previous law.
    Previous,
}

impl std::fmt::Display for Slot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Slot::Current => "running",
            Slot::Previous => "warm previous",
        })
    }
}

/// Why a keyframe cannot be restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyframeRestoreError {
    /// The keyframe is of another layout version.
    #[error("keyframe of tick {tick}: format {found}, this controller reads format {expected}")]
    Format {
        /// The keyframe's tick.
        tick: u64,
        /// Its format.
        found: u32,
        /// [`CONTROLLER_KEYFRAME_FORMAT`].
        expected: u32,
    },
    /// The running slot is empty (a corrupt keyframe).
    #[error("keyframe of tick {tick}: no running law")]
    NoRunningLaw {
        /// The keyframe's tick.
        tick: u64,
    },
    /// The law's identity did not fit in the keyframe.
    #[error("keyframe of tick {tick}: the {slot} law cannot be created again: {reason}")]
    Identity {
        /// The keyframe's tick.
        tick: u64,
        /// Which slot.
        slot: Slot,
        /// What was too large, or unreadable.
        reason: &'static str,
    },
    /// The law file could not be found, loaded or created (the loader's reason).
    #[error("keyframe of tick {tick}: the {slot} law `{spec}` cannot be created again: {reason}")]
    LawUnavailable {
        /// The keyframe's tick.
        tick: u64,
        /// Which slot.
        slot: Slot,
        /// The law file as recorded.
        spec: String,
        /// The loader's refusal.
        reason: String,
    },
    /// The law file found is not the one recorded.
    #[error(
        "keyframe of tick {tick}: the {slot} law `{spec}` is another build: SHA-256 {found}, \
         the keyframe's {recorded}"
    )]
    OtherSha {
        /// The keyframe's tick.
        tick: u64,
        /// Which slot.
        slot: Slot,
        /// The law file as recorded.
        spec: String,
        /// The recorded SHA-256.
        recorded: String,
        /// The SHA-256 of the file found.
        found: String,
    },
    /// The law's state was not saved in this keyframe.
    #[error(
        "keyframe of tick {tick}: the state of the {slot} law `{spec}` is not in it \
         ({status}: {note})"
    )]
    NotSerialisable {
        /// The keyframe's tick.
        tick: u64,
        /// Which slot.
        slot: Slot,
        /// The law file as recorded.
        spec: String,
        /// `not serialisable`, `too large` or `save failed`.
        status: &'static str,
        /// The keyframe's note.
        note: String,
    },
    /// The law refused its state.
    #[error("keyframe of tick {tick}: the {slot} law `{spec}` refused its state: {reason}")]
    StateRefused {
        /// The keyframe's tick.
        tick: u64,
        /// Which slot.
        slot: Slot,
        /// The law file as recorded.
        spec: String,
        /// The law's reason.
        reason: String,
    },
}

/// Puts `runner` in the state `keyframe` recorded: its laws are created again with
/// `loader` (fresh instances, after the loader's checks and a shadow run at rest), their
/// state and step guards set, the slew limiter and counters taken over. Off the loop.
/// On an error the runner is unchanged.
pub fn restore_into(
    runner: &mut LawRunner,
    loader: &LawLoader,
    keyframe: &ControllerKeyframe,
) -> Result<(), KeyframeRestoreError> {
    let tick = keyframe.tick;
    if keyframe.format != CONTROLLER_KEYFRAME_FORMAT {
        return Err(KeyframeRestoreError::Format {
            tick,
            found: keyframe.format,
            expected: CONTROLLER_KEYFRAME_FORMAT,
        });
    }
    let safe_current_a = runner.safe_current_a();
    if keyframe.current.kind == LawSlotKind::Absent {
        return Err(KeyframeRestoreError::NoRunningLaw { tick });
    }
    let current = restore_slot(
        loader,
        &keyframe.current,
        tick,
        Slot::Current,
        safe_current_a,
    )?;
    let previous = match keyframe.previous.kind {
        LawSlotKind::Absent => None,
        _ => Some(restore_slot(
            loader,
            &keyframe.previous,
            tick,
            Slot::Previous,
            safe_current_a,
        )?),
    };
    runner.replace_parts(
        current,
        previous,
        &keyframe.slew,
        keyframe.swaps,
        keyframe.faults,
    );
    Ok(())
}

/// A [`LawRunner`] over `end` in the state `keyframe` recorded, with the runner's rules
/// (`safe_current_a`, `fallback`, the loader's step limits, `swap`), as
/// [`LawRunner::new`] takes them.
pub fn restore(
    loader: &LawLoader,
    keyframe: &ControllerKeyframe,
    end: RealtimeEnd,
    safe_current_a: f64,
    fallback: LawFallback,
    swap: &SwapConfig,
) -> Result<LawRunner, KeyframeRestoreError> {
    let mut runner = LawRunner::new(
        end,
        Box::new(ActiveLaw::safe(safe_current_a)),
        safe_current_a,
        fallback,
        loader.limits(),
        swap,
    );
    restore_into(&mut runner, loader, keyframe)?;
    Ok(runner)
}

fn restore_slot(
    loader: &LawLoader,
    slot: &LawSnapshot,
    tick: u64,
    which: Slot,
    safe_current_a: f64,
) -> Result<Box<ActiveLaw>, KeyframeRestoreError> {
    if slot.kind == LawSlotKind::Safe {
        return Ok(Box::new(ActiveLaw::safe(safe_current_a)));
    }
    let identity = |reason| KeyframeRestoreError::Identity {
        tick,
        slot: which,
        reason,
    };
    match slot.identity_status {
        LawIdentityStatus::Complete => {}
        LawIdentityStatus::SpecTooLong => {
            return Err(identity("its file's path was too long for the keyframe"))
        }
        LawIdentityStatus::ParamsTooLarge => {
            return Err(identity("its parameters were too large for the keyframe"))
        }
    }
    let text = |t: Result<&str, &'static str>| t.map(str::to_string).map_err(identity);
    let spec = text(slot.spec.as_str())?;
    if spec.is_empty() {
        return Err(identity("the keyframe names no law file"));
    }
    let recorded_sha = text(slot.sha256.as_str())?;
    let params = text(slot.params.as_str())?;
    let origin = text(slot.params_origin.as_str())?;
    match slot.state_status {
        LawStateStatus::Stateless | LawStateStatus::Saved => {}
        status @ (LawStateStatus::NotSerialisable
        | LawStateStatus::TooLarge
        | LawStateStatus::SaveFailed) => {
            return Err(KeyframeRestoreError::NotSerialisable {
                tick,
                slot: which,
                spec,
                status: status.name(),
                note: slot.note.as_str().unwrap_or("").to_string(),
            })
        }
    }
    let prepared = loader
        .prepare_fresh(&spec, &params, &origin, slot.generation)
        .map_err(|reason| KeyframeRestoreError::LawUnavailable {
            tick,
            slot: which,
            spec: spec.clone(),
            reason,
        })?;
    if !recorded_sha.is_empty() && prepared.description.sha256 != recorded_sha {
        return Err(KeyframeRestoreError::OtherSha {
            tick,
            slot: which,
            spec,
            recorded: recorded_sha,
            found: prepared.description.sha256,
        });
    }
    let mut law = prepared.law;
    if slot.state_status == LawStateStatus::Saved {
        law.restore_state(slot.state_bytes()).map_err(|reason| {
            KeyframeRestoreError::StateRefused {
                tick,
                slot: which,
                spec,
                reason,
            }
        })?;
    }
    // The window holds 16 steps; the keyframe's u32 carries the guard's u16.
    law.guard.overrun_bits = slot.overrun_bits as u16;
    Ok(law)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keyframe_ticks_include_zero_and_none_when_off() {
        assert!(is_keyframe_tick(0, DEFAULT_KEYFRAME_EVERY_TICKS));
        assert!(!is_keyframe_tick(9_999, DEFAULT_KEYFRAME_EVERY_TICKS));
        assert!(is_keyframe_tick(20_000, DEFAULT_KEYFRAME_EVERY_TICKS));
        assert!(!is_keyframe_tick(0, 0));
    }
}
