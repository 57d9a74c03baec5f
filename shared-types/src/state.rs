//! The 34-element state of the 17-degree-of-freedom vehicle and the four damper currents.
//!
//! Positions are measured from the static equilibrium under gravity (so the rest state is
//! all zeros), z up, pitch positive when the rear (axle 7, `x > 0`) rises, roll positive
//! when the right side (`y > 0`) rises; see docs/design.md §3. The layout is `#[repr(C)]` and
//! fixed-size so that it can later cross a process boundary or a plugin ABI unchanged.

use crate::stations::{NUM_DAMPERS, NUM_DOF, NUM_STATIONS};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Index of body heave in [`VehicleState::position`].
pub const HEAVE: usize = 0;
/// Index of body pitch φ (about the lateral axis, inertia J_x).
pub const PITCH: usize = 1;
/// Index of body roll θ (about the longitudinal axis, inertia J_y).
pub const ROLL: usize = 2;
/// Index of the first road wheel; wheel of station `j` is at `WHEEL0 + j`.
pub const WHEEL0: usize = 3;

/// The full vehicle state: generalised positions and their rates.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::VehicleState::v1")]
pub struct VehicleState {
    /// `[heave_m, pitch_rad, roll_rad, wheel_heave_m × 14]`, from static equilibrium.
    pub position: [f64; NUM_DOF],
    /// `[heave_rate_m_s, pitch_rate_rad_s, roll_rate_rad_s, wheel_heave_rate_m_s × 14]`.
    pub velocity: [f64; NUM_DOF],
}

impl Default for VehicleState {
    fn default() -> Self {
        Self::AT_REST
    }
}

impl VehicleState {
    /// Static equilibrium, at rest.
    pub const AT_REST: Self = Self {
        position: [0.0; NUM_DOF],
        velocity: [0.0; NUM_DOF],
    };

    /// Body heave of the centre of gravity, m.
    pub fn heave_m(&self) -> f64 {
        self.position[HEAVE]
    }
    /// Body pitch φ, rad.
    pub fn pitch_rad(&self) -> f64 {
        self.position[PITCH]
    }
    /// Body roll θ, rad.
    pub fn roll_rad(&self) -> f64 {
        self.position[ROLL]
    }
    /// Body heave velocity ż, m/s.
    pub fn heave_rate_m_s(&self) -> f64 {
        self.velocity[HEAVE]
    }
    /// Body pitch rate φ̇, rad/s.
    pub fn pitch_rate_rad_s(&self) -> f64 {
        self.velocity[PITCH]
    }
    /// Body roll rate θ̇, rad/s.
    pub fn roll_rate_rad_s(&self) -> f64 {
        self.velocity[ROLL]
    }
    /// Vertical position of the road wheel at `station`, m.
    pub fn wheel_heave_m(&self, station: usize) -> f64 {
        self.position[WHEEL0 + station]
    }
    /// Vertical velocity of the road wheel at `station`, m/s.
    pub fn wheel_heave_rate_m_s(&self, station: usize) -> f64 {
        self.velocity[WHEEL0 + station]
    }
    /// True when every element is finite.
    pub fn is_finite(&self) -> bool {
        self.position
            .iter()
            .chain(&self.velocity)
            .all(|v| v.is_finite())
    }
}

/// Wheel count, re-exported for array sizes next to the state.
pub const WHEELS: usize = NUM_STATIONS;

/// Coil currents of the four MR dampers, A, in the order of
/// [`DAMPER_STATIONS`](crate::stations::DAMPER_STATIONS).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DamperCurrents {
    /// Currents right-1, right-7, left-1, left-7, A.
    pub current_a: [f64; NUM_DAMPERS],
}

impl DamperCurrents {
    /// All four dampers at the same current.
    pub const fn uniform(current_a: f64) -> Self {
        Self {
            current_a: [current_a; NUM_DAMPERS],
        }
    }
}
