//! Truth{k}: the full plant state, for evaluation, the harness and recorders only —
//! never an input of the observer or the controller.

use super::MessageHeader;
use crate::state::VehicleState;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// What the plant did with the command due at a tick, and its counters so far: a
/// recording tells from these alone which ticks missed their command.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::TickStatus::v1")]
pub struct TickStatus {
    /// Bit set of `TickStatus::*` flags.
    pub flags: u32,
    /// Ticks that missed their command so far, this one included (the summary's
    /// `misses`).
    pub misses: u64,
    /// Commands discarded as late so far (the summary's `late`).
    pub late: u64,
    /// Ticks run in the safe state so far, this one included.
    pub safe_state_ticks: u64,
}

impl TickStatus {
    /// No fresh Command{k−1} was there at tick k (k > 0): the last currents were held, or
    /// the safe current applied.
    pub const MISSED: u32 = 1;
    /// The dampers are at the safe current from this tick.
    pub const SAFE_STATE: u32 = 2;
}

/// Plant → any evaluator, at every tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::Truth::v2")]
pub struct Truth {
    /// Tick and stamps.
    pub header: MessageHeader,
    /// The true state x_k.
    pub state: VehicleState,
    /// Currents applied over `[t_k, t_(k+1))`, A.
    pub applied_current_a: [f64; 4],
    /// Body accelerations at x_k: heave m/s², pitch rad/s², roll rad/s².
    pub body_acceleration: [f64; 3],
    /// The command taken at this tick and the loop's counters.
    pub status: TickStatus,
}
