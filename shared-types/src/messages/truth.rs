//! Truth{k}: the full plant state, for evaluation, the harness and recorders only —
//! never an input of the observer or the controller.

use super::MessageHeader;
use crate::state::VehicleState;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Plant → any evaluator, at every tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::Truth::v1")]
pub struct Truth {
    /// Tick and stamps.
    pub header: MessageHeader,
    /// The true state x_k.
    pub state: VehicleState,
    /// Currents applied over `[t_k, t_(k+1))`, A.
    pub applied_current_a: [f64; 4],
    /// Body accelerations at x_k: heave m/s², pitch rad/s², roll rad/s².
    pub body_acceleration: [f64; 3],
}
