//! Where each station's body point is and how the suspension elements are deflected, from
//! the state vector (docs/design.md §3). The plant and every control law read the suspension
//! through these functions, so the two can never disagree on a sign.
//!
//! Body point above station j: `z_b = z + x_j·φ + y_j·θ`. Spring deflection (compression
//! positive) `z_w = z_0,j + (z_u − z_b)`. Damper relative velocity (extension positive)
//! `ż_wz = ż_b − ż_u = −ż_w`.

use skyloop_shared_types::config::VehicleConfig;
use skyloop_shared_types::state::{VehicleState, HEAVE, PITCH, ROLL, WHEEL0};
use skyloop_shared_types::stations::{
    station_axle, station_side, Side, DAMPER_STATIONS, NUM_DAMPERS, NUM_STATIONS,
};

/// Longitudinal and lateral coordinates of the 14 stations relative to the centre of
/// gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationGeometry {
    /// x of each station, m, positive toward axle 7.
    pub x_m: [f64; NUM_STATIONS],
    /// y of each station, m: `+d_r` right, `−d_l` left.
    pub y_m: [f64; NUM_STATIONS],
}

impl StationGeometry {
    /// From the validated vehicle configuration.
    pub fn new(config: &VehicleConfig) -> Self {
        let g = &config.geometry;
        let mut x_m = [0.0; NUM_STATIONS];
        let mut y_m = [0.0; NUM_STATIONS];
        for j in 0..NUM_STATIONS {
            x_m[j] = g.axle_x_m[station_axle(j)];
            y_m[j] = match station_side(j) {
                Side::Right => g.half_track_right_m,
                Side::Left => -g.half_track_left_m,
            };
        }
        Self { x_m, y_m }
    }

    /// `(1, x_j, y_j)`: maps body (heave, pitch, roll) to the vertical at station j.
    pub fn lever(&self, station: usize) -> [f64; 3] {
        [1.0, self.x_m[station], self.y_m[station]]
    }

    /// Vertical position of the body point above `station`, m.
    pub fn body_point_m(&self, state: &VehicleState, station: usize) -> f64 {
        let p = &state.position;
        p[HEAVE] + self.x_m[station] * p[PITCH] + self.y_m[station] * p[ROLL]
    }

    /// Vertical velocity of the body point above `station`, m/s.
    pub fn body_point_rate_m_s(&self, state: &VehicleState, station: usize) -> f64 {
        let v = &state.velocity;
        v[HEAVE] + self.x_m[station] * v[PITCH] + self.y_m[station] * v[ROLL]
    }

    /// Spring deflection `z_w` at `station` (compression positive), m, given the static
    /// deflection of that station.
    pub fn deflection_m(
        &self,
        state: &VehicleState,
        station: usize,
        static_deflection_m: f64,
    ) -> f64 {
        static_deflection_m + state.position[WHEEL0 + station] - self.body_point_m(state, station)
    }

    /// Spring deflection rate `ż_w` at `station`, m/s.
    pub fn deflection_rate_m_s(&self, state: &VehicleState, station: usize) -> f64 {
        state.velocity[WHEEL0 + station] - self.body_point_rate_m_s(state, station)
    }

    /// Relative velocity `ż_wz = ż_b − ż_u` of each damper (extension positive), m/s.
    pub fn damper_velocities_m_s(&self, state: &VehicleState) -> [f64; NUM_DAMPERS] {
        DAMPER_STATIONS.map(|j| -self.deflection_rate_m_s(state, j))
    }
}
