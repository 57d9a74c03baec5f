//! Estimate{k}: the observer's state estimate at tick k, its uncertainty and the
//! consistency statistics of the measurement update.

use super::MessageHeader;
use crate::state::VehicleState;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Flags of an estimate.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::EstimateStatus::v2")]
pub struct EstimateStatus {
    /// Bit set of `EstimateStatus::*` flags.
    pub flags: u32,
    /// Bit i set: sensor channel i was rejected at this tick (see `rejected_*` flags).
    pub rejected_channels: u32,
}

impl EstimateStatus {
    /// The estimate is the true state passed through (`observer = truth`).
    pub const PASS_THROUGH: u32 = 1;
    /// Some input was unusable (a non-finite state or a rejected sensor channel); the
    /// estimate is built from the rest.
    pub const BAD_INPUT: u32 = 2;
    /// Extended Kalman filter.
    pub const EKF: u32 = 4;
    /// Fixed-gain Kalman filter.
    pub const FIXED_GAIN: u32 = 8;
    /// A channel read NaN or infinity.
    pub const REJECTED_NON_FINITE: u32 = 16;
    /// A channel read the end of its range.
    pub const REJECTED_SATURATED: u32 = 32;
    /// A channel repeated its value for too long.
    pub const REJECTED_FROZEN: u32 = 64;
    /// The covariance failed its symmetric-positive-definite check and was reset.
    pub const COVARIANCE_RESET: u32 = 128;
    /// No channel was usable: the estimate is the prediction alone.
    pub const PREDICTION_ONLY: u32 = 256;
    /// A road event (a deflection far outside its expected range) widened the
    /// uncertainty of a wheel and its road at this tick.
    pub const ROAD_EVENT: u32 = 512;

    /// True when `flag` is set.
    pub fn has(&self, flag: u32) -> bool {
        self.flags & flag != 0
    }
}

/// Observer → controller, once per Measurement.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::Estimate::v3")]
pub struct Estimate {
    /// Tick and stamps.
    pub header: MessageHeader,
    /// Estimated state x̂_k.
    pub state: VehicleState,
    /// Diagonal of the estimate's covariance in the layout of `state` (m², rad², (m/s)²,
    /// (rad/s)²); zero for the pass-through.
    pub variance: VehicleState,
    /// Normalised innovation squared of this tick's update, νᵀS⁻¹ν (0 for the
    /// pass-through).
    pub nis: f64,
    /// Channels in that update: NIS is χ² with this many degrees of freedom when the
    /// filter is consistent.
    pub nis_dof: u32,
    /// Flags.
    pub status: EstimateStatus,
    /// Timing of this control step so far (plant and observer stamps).
    pub stamps: super::StepStamps,
}
