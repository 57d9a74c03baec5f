//! Estimate{k}: the observer's state estimate at tick k.

use super::MessageHeader;
use crate::state::VehicleState;
use iceoryx2::prelude::ZeroCopySend;

/// Flags of an estimate.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::EstimateStatus::v1")]
pub struct EstimateStatus {
    /// Bit set of `EstimateStatus::*` flags.
    pub flags: u32,
}

impl EstimateStatus {
    /// The estimate is the measured full state passed through.
    pub const PASS_THROUGH: u32 = 1;
    /// The measurement contained non-finite values; the estimate holds the last good one.
    pub const BAD_INPUT: u32 = 2;
}

/// Observer → controller, once per Measurement.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::Estimate::v1")]
pub struct Estimate {
    /// Tick and stamps.
    pub header: MessageHeader,
    /// Estimated state x̂_k.
    pub state: VehicleState,
    /// Flags.
    pub status: EstimateStatus,
}
