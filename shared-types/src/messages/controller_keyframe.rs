//! ControllerKeyframe{k}: everything the controller's law runner needs to continue bit
//! for bit from tick k+1, published at every keyframe tick (`k % keyframe_every_ticks ==
//! 0`) after Command{k} was sent, so that a recording can be replayed from the middle.
//!
//! It holds the running law and the warm previous law ([`LawSnapshot`]: which law —
//! its plugin or FMU file as the loader was given it, SHA-256, parameters — its install
//! generation, the overrun window of its step guard, and its own state as bytes, or why
//! there are none), and the hand-over slew limiter ([`SlewSnapshot`]). The compiled-in
//! safe law has no state: a slot says [`LawSlotKind::Safe`]. The fault latch is the
//! arrangement itself (a faulted law is gone from both slots; the safe law, once it took
//! over, stays until a swap). What the keyframe does not hold: a swap the law manager
//! offered that the loop takes at k+1 (a replay offers recorded swaps at their ticks), and
//! the manager's recent estimates a later swap is shadow-run on (recorded as Estimates).
//!
//! Fixed size (≈ 150 kB), `#[repr(C)]`, and all-zero bytes are a valid keyframe (no law,
//! empty texts), so that a publisher can zero a loaned sample and fill it in place.

use super::FixedText;
use super::{LAW_PARAMS_BYTES, LAW_PARAMS_ORIGIN_BYTES, LAW_SPEC_BYTES};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// The layout version of [`ControllerKeyframe`] (its `format` field).
pub const CONTROLLER_KEYFRAME_FORMAT: u32 = 1;
/// Capacity of a law's state in a keyframe, bytes; a larger state is flagged
/// [`LawStateStatus::TooLarge`].
pub const LAW_STATE_BYTES: usize = 64 * 1024;
/// Bytes of a SHA-256 as lowercase hex.
pub const LAW_SHA256_HEX_BYTES: usize = 64;
/// Bytes of a slot's note (why its state is not there).
pub const KEYFRAME_NOTE_BYTES: usize = 256;

/// What occupies a law slot.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::LawSlotKind::v1")]
pub enum LawSlotKind {
    /// No law (the previous slot without a warm law).
    #[default]
    Absent = 0,
    /// The compiled-in safe law (stateless, made from the loop configuration).
    Safe = 1,
    /// A plugin law (Rust or C).
    Plugin = 2,
    /// An FMU law.
    Fmu = 3,
}

/// Whether a slot's law can be created again from its identity.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::LawIdentityStatus::v1")]
pub enum LawIdentityStatus {
    /// The spec, SHA-256 and parameters are all there.
    #[default]
    Complete = 0,
    /// The law's file spec was longer than [`LAW_SPEC_BYTES`]: left empty.
    SpecTooLong = 1,
    /// The parameter text (or its origin) was larger than its buffer: left empty.
    ParamsTooLarge = 2,
}

/// What a slot says of its law's own state.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::LawStateStatus::v1")]
pub enum LawStateStatus {
    /// The law has no state (it says so, or it is the safe law): nothing to restore.
    #[default]
    Stateless = 0,
    /// The state is in `state[..state_len]`.
    Saved = 1,
    /// The law's state cannot be saved (a plugin without the state functions, an FMU
    /// without `canGetAndSetFMUstate` and `canSerializeFMUstate`); the note says which.
    NotSerialisable = 2,
    /// The state needs `state_size_bytes`, more than [`LAW_STATE_BYTES`].
    TooLarge = 3,
    /// The save failed (an error, a panic, an allocation); the note says how. The law
    /// is taken out at the next tick, as for a step fault.
    SaveFailed = 4,
}

impl LawStateStatus {
    /// A short stable name (records, messages).
    pub fn name(self) -> &'static str {
        match self {
            LawStateStatus::Stateless => "stateless",
            LawStateStatus::Saved => "saved",
            LawStateStatus::NotSerialisable => "not serialisable",
            LawStateStatus::TooLarge => "too large",
            LawStateStatus::SaveFailed => "save failed",
        }
    }
}

/// One law slot of the runner (the running law, or the warm previous one).
#[repr(C)]
#[derive(Clone, Copy, ZeroCopySend)]
#[type_name("skyloop::LawSnapshot::v1")]
pub struct LawSnapshot {
    /// What occupies the slot.
    pub kind: LawSlotKind,
    /// Whether the identity below is complete.
    pub identity_status: LawIdentityStatus,
    /// What `state` holds.
    pub state_status: LawStateStatus,
    /// The step guard's overrun window: bit i set, the step i steps ago was over budget.
    pub overrun_bits: u32,
    /// Install generation (0: the safe law).
    pub generation: u64,
    /// The law file as the loader was given it (a plugin name or path, an FMU path).
    pub spec: FixedText<LAW_SPEC_BYTES>,
    /// SHA-256 of the law file loaded, lowercase hex.
    pub sha256: FixedText<LAW_SHA256_HEX_BYTES>,
    /// The parameter text (RON) the law was created with (empty: its defaults).
    pub params: FixedText<LAW_PARAMS_BYTES>,
    /// Where the parameters came from (for messages; empty: defaults).
    pub params_origin: FixedText<LAW_PARAMS_ORIGIN_BYTES>,
    /// Why the state is not there (not serialisable, too large, save failed).
    pub note: FixedText<KEYFRAME_NOTE_BYTES>,
    /// Bytes of `state` used.
    pub state_len: u32,
    /// Bytes the law said its state needs (as `state_len` when saved; more than
    /// [`LAW_STATE_BYTES`] when too large).
    pub state_size_bytes: u64,
    /// The law's own state (its format is the law's), `state_len` bytes.
    pub state: [u8; LAW_STATE_BYTES],
}

impl LawSnapshot {
    /// An absent slot.
    pub const ABSENT: Self = Self {
        kind: LawSlotKind::Absent,
        identity_status: LawIdentityStatus::Complete,
        state_status: LawStateStatus::Stateless,
        overrun_bits: 0,
        generation: 0,
        spec: FixedText::EMPTY,
        sha256: FixedText::EMPTY,
        params: FixedText::EMPTY,
        params_origin: FixedText::EMPTY,
        note: FixedText::EMPTY,
        state_len: 0,
        state_size_bytes: 0,
        state: [0; LAW_STATE_BYTES],
    };

    /// The saved state (empty unless [`LawStateStatus::Saved`]); a corrupt length reads
    /// as empty.
    pub fn state_bytes(&self) -> &[u8] {
        match self.state_status {
            LawStateStatus::Saved => self.state.get(..self.state_len as usize).unwrap_or(&[]),
            _ => &[],
        }
    }
}

impl std::fmt::Debug for LawSnapshot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LawSnapshot")
            .field("kind", &self.kind)
            .field("generation", &self.generation)
            .field("spec", &self.spec)
            .field("sha256", &self.sha256)
            .field("identity_status", &self.identity_status)
            .field("state_status", &self.state_status)
            .field("state_len", &self.state_len)
            .field("note", &self.note)
            .finish_non_exhaustive()
    }
}

/// The hand-over slew limiter.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("skyloop::SlewSnapshot::v1")]
pub struct SlewSnapshot {
    /// Ticks still limited.
    pub remaining_ticks: u32,
    /// 1 when `last_a` holds the last command's currents (0 before the first command).
    pub has_last: u32,
    /// The last command's currents, A.
    pub last_a: [f64; 4],
}

/// Controller → recorder, at keyframe ticks.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("skyloop::ControllerKeyframe::v1")]
pub struct ControllerKeyframe {
    /// [`CONTROLLER_KEYFRAME_FORMAT`].
    pub format: u32,
    /// The tick whose command was the last one before the keyframe: a replay continues
    /// with Estimate{tick+1}.
    pub tick: u64,
    /// The running law.
    pub current: LawSnapshot,
    /// The warm previous law (absent under `fallback: safe`, or when none is warm).
    pub previous: LawSnapshot,
    /// The slew limiter.
    pub slew: SlewSnapshot,
    /// Laws installed by swaps so far (a counter; not what the law computes).
    pub swaps: u64,
    /// Faults so far (a counter; not what the law computes).
    pub faults: u64,
}

impl ControllerKeyframe {
    /// An empty keyframe (both slots absent) of the current format.
    pub const EMPTY: Self = Self {
        format: CONTROLLER_KEYFRAME_FORMAT,
        tick: 0,
        current: LawSnapshot::ABSENT,
        previous: LawSnapshot::ABSENT,
        slew: SlewSnapshot {
            remaining_ticks: 0,
            has_last: 0,
            last_a: [0.0; 4],
        },
        swaps: 0,
        faults: 0,
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_zero_bytes_are_an_empty_keyframe_of_no_format() {
        let zero = [0u8; std::mem::size_of::<ControllerKeyframe>()];
        // Every field is an integer, a float, a byte array, a FixedText (length 0 is
        // empty) or an enum with a 0 discriminant, so the zero bytes are a valid value.
        // SAFETY: see above; the array has the struct's size.
        #[allow(unsafe_code)]
        let k: ControllerKeyframe = unsafe {
            std::mem::transmute::<[u8; std::mem::size_of::<ControllerKeyframe>()], _>(zero)
        };
        assert_eq!(k.format, 0);
        assert_eq!(k.current.kind, LawSlotKind::Absent);
        assert_eq!(k.previous.state_status, LawStateStatus::Stateless);
        assert_eq!(k.current.spec.as_str(), Ok(""));
        assert!(k.current.state_bytes().is_empty());
    }

    #[test]
    fn only_a_saved_state_has_bytes_and_a_corrupt_length_reads_empty() {
        let mut s = LawSnapshot::ABSENT;
        s.state[..3].copy_from_slice(&[1, 2, 3]);
        s.state_len = 3;
        assert!(s.state_bytes().is_empty());
        s.state_status = LawStateStatus::Saved;
        assert_eq!(s.state_bytes(), &[1, 2, 3]);
        s.state_len = u32::MAX;
        assert!(s.state_bytes().is_empty());
    }
}
