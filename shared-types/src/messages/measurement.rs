//! Measurement{k}: what the plant's sensors report at tick k, and the currents the
//! observer's model needs.

use super::MessageHeader;
use crate::state::VehicleState;
use crate::stations::NUM_STATIONS;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Sensor channels: heave acceleration, pitch rate, roll rate, then 14 deflections.
pub const SENSOR_CHANNELS: usize = 3 + NUM_STATIONS;
/// Channel of the IMU's vertical acceleration (gravity removed), m/s².
pub const HEAVE_ACCELERATION: usize = 0;
/// Channel of the IMU's pitch rate, rad/s.
pub const PITCH_RATE: usize = 1;
/// Channel of the IMU's roll rate, rad/s.
pub const ROLL_RATE: usize = 2;
/// Channel of station 0's spring deflection (compression positive, static part included),
/// m; station j is at `DEFLECTION0 + j`.
pub const DEFLECTION0: usize = 3;

/// Plant → observer, at every tick release.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::Measurement::v2")]
pub struct Measurement {
    /// Tick and stamps.
    pub header: MessageHeader,
    /// Sensor readings at t_k in channel order (see the channel constants), SI units.
    pub sensors: [f64; SENSOR_CHANNELS],
    /// The true state x_k. Only the `truth` observer reads it (the paper's full-state
    /// assumption, kept for comparison); the filters use `sensors`.
    pub state: VehicleState,
    /// Currents applied over the last interval `[t_(k−1), t_k)`, A.
    pub applied_current_a: [f64; 4],
    /// Currents applied from t_k over `[t_k, t_(k+1))` (Command{k−1}, or the held or
    /// safe currents), A: the dampers' part of the acceleration the IMU reads at t_k.
    pub current_a: [f64; 4],
}
