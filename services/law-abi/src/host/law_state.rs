//! Saving and restoring a plugin law's state through the ABI's optional state functions
//! (`skyloop_law_state_size`, `_save_state`, `_restore_state`), for keyframes: the host's
//! calls, with the step's containment (a panic is caught at the plugin boundary and comes
//! back as a [`StepFault`], an unknown status is an error, a length beyond the buffer is
//! refused), and the four answers a save can give ([`SavedState`]).
//!
//! A save runs on the loop thread at keyframe ticks (after the tick's command was sent):
//! like a step it allocates nothing on the host's side and is not announced. A restore
//! runs on a fresh instance off the loop and is announced, like create.
// Calls through the resolved state functions trust their declared types.
#![allow(unsafe_code)]

use super::{FaultMessage, PluginError, PluginLaw, StepFault};
use crate::abi::{STATE_ERROR, STATE_OK, STATE_PANIC};
use std::fmt::Write;

/// What a save of a plugin law's state gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SavedState {
    /// The plugin exports no state functions: its state, if any, is unknown.
    Unsupported,
    /// The law says it is stateless (state size 0): nothing to save.
    Stateless,
    /// The state was written: `len_bytes` bytes at the start of the buffer.
    Saved {
        /// Bytes written.
        len_bytes: usize,
    },
    /// The state needs more than the buffer holds; nothing was written.
    TooLarge {
        /// Bytes the law says it needs.
        size_bytes: usize,
    },
}

impl PluginLaw {
    /// True when this law's plugin exports the state functions.
    pub fn supports_state(&self) -> bool {
        self.library.state.is_some()
    }

    /// Saves the law's state into `out`: what it saved, or the fault of the save (an
    /// error the law returned, a panic it made, a status or length outside the ABI).
    /// Allocates nothing on the host's side, takes no lock and does no I/O.
    #[allow(clippy::result_large_err)] // The fault inline, as `PluginLaw::step`.
    pub fn save_state(&mut self, out: &mut [u8]) -> Result<SavedState, StepFault> {
        let Some(state) = self.library.state else {
            return Ok(SavedState::Unsupported);
        };
        // SAFETY: `instance` is live (only `Drop` destroys it) and `&mut self` makes this
        // the only call using it, as `StateSizeFn` requires.
        let size_bytes = unsafe { (state.size)(self.instance) };
        if size_bytes == 0 {
            return Ok(SavedState::Stateless);
        }
        if size_bytes > out.len() {
            return Ok(SavedState::TooLarge { size_bytes });
        }
        let mut len_bytes = 0usize;
        self.message.clear();
        // SAFETY: as above; `out` is writable for `out.len()` bytes, `len_bytes` and the
        // message buffer are live for the call, as `SaveStateFn` requires.
        let status = unsafe {
            (state.save)(
                self.instance,
                out.as_mut_ptr(),
                out.len(),
                &mut len_bytes,
                &mut self.message,
            )
        };
        match status {
            STATE_OK if len_bytes <= out.len() => Ok(SavedState::Saved { len_bytes }),
            STATE_OK => {
                let mut m = FaultMessage::new();
                // Formatting into the inline message cannot fail and does not allocate.
                let _ = write!(
                    m,
                    "the plugin reported {len_bytes} state bytes in a buffer of {}",
                    out.len()
                );
                Err(StepFault::Error(m))
            }
            STATE_ERROR => Err(StepFault::Error(FaultMessage::from_buffer(&self.message))),
            STATE_PANIC => Err(StepFault::Panic(FaultMessage::from_buffer(&self.message))),
            other => {
                let mut m = FaultMessage::new();
                // Formatting into the inline message cannot fail and does not allocate.
                let _ = write!(m, "the plugin returned the unknown save status {other}");
                Err(StepFault::Error(m))
            }
        }
    }

    /// Sets the state of this (fresh) instance from `bytes` a save wrote: refused with the
    /// law's reason when it does not accept them, or when the plugin has no state
    /// functions. An announced call, like create.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Result<(), PluginError> {
        let law = || self.library.name().to_string();
        let Some(state) = self.library.state else {
            return Err(PluginError::StateUnsupported { law: law() });
        };
        self.message.clear();
        self.library.activity.enter();
        // SAFETY: `instance` is live and used by this call only (`&mut self`); `bytes` is
        // readable for its length and the message buffer live, as `RestoreStateFn` requires.
        let status = unsafe {
            (state.restore)(
                self.instance,
                bytes.as_ptr(),
                bytes.len(),
                &mut self.message,
            )
        };
        self.library.activity.leave();
        let refused = |kind: &str, message: &str| PluginError::StateRefused {
            law: law(),
            message: match message {
                "" => format!("{kind} (the plugin gave no reason)"),
                m => format!("{kind}: {m}"),
            },
        };
        match status {
            STATE_OK => Ok(()),
            STATE_ERROR => Err(refused("refused", self.message.as_str())),
            STATE_PANIC => Err(refused("panicked", self.message.as_str())),
            other => Err(refused(
                &format!("returned the unknown restore status {other}"),
                "",
            )),
        }
    }
}
