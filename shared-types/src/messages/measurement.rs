//! Measurement{k}: what the plant's sensors report at tick k. For now the sensors are the
//! full state (the paper's assumption); the observer issue adds realistic sensors.

use super::MessageHeader;
use crate::state::VehicleState;
use iceoryx2::prelude::ZeroCopySend;

/// Plant → observer, at every tick release.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::Measurement::v1")]
pub struct Measurement {
    /// Tick and stamps.
    pub header: MessageHeader,
    /// Sensor values: here the full state x_k (positions m/rad, rates m/s, rad/s).
    pub state: VehicleState,
    /// Currents actually applied over the last interval `[t_(k−1), t_k)`, A.
    pub applied_current_a: [f64; 4],
}
