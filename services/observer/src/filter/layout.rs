//! The filter's state vector: the plant's 34 states (17 positions, then 17 velocities, in
//! the layout of [`VehicleState`]), the 14 road heights under the wheels and their 14
//! rates (the road is unknown to the filter), three body disturbance accelerations (what the model cannot
//! know: chiefly which way a stuck friction package pushes) and the three IMU biases.

use nalgebra::{SMatrix, SVector};
use skyloop_shared_types::messages::SENSOR_CHANNELS;
use skyloop_shared_types::stations::{NUM_DOF, NUM_STATIONS};
use skyloop_shared_types::VehicleState;

/// Filter states.
pub const N: usize = 2 * NUM_DOF + 2 * NUM_STATIONS + 6;
/// First velocity.
pub const V0: usize = NUM_DOF;
/// First road height; the road under station j is `ROAD0 + j`.
pub const ROAD0: usize = 2 * NUM_DOF;
/// First road rate (the road height's time derivative under a wheel, m/s).
pub const ROAD_RATE0: usize = ROAD0 + NUM_STATIONS;
/// First body disturbance acceleration: heave m/s², pitch rad/s², roll rad/s².
pub const DISTURBANCE0: usize = ROAD_RATE0 + NUM_STATIONS;
/// First IMU bias: accelerometer m/s², pitch gyro rad/s, roll gyro rad/s.
pub const BIAS0: usize = DISTURBANCE0 + 3;
/// Measurement channels.
pub const M: usize = SENSOR_CHANNELS;

/// A filter state.
pub type StateVector = SVector<f64, N>;
/// A covariance of the filter state.
pub type Covariance = SMatrix<f64, N, N>;

/// Size of the body block.
pub const NB: usize = 9;
/// The body block: heave, pitch, roll positions, their rates, their disturbances.
pub const BODY: [usize; NB] = [
    0,
    1,
    2,
    V0,
    V0 + 1,
    V0 + 2,
    DISTURBANCE0,
    DISTURBANCE0 + 1,
    DISTURBANCE0 + 2,
];

/// Size of a wheel block.
pub const NW: usize = 4;

/// The wheel block of station j: wheel position, wheel velocity, road height, road rate.
pub const fn wheel_block(j: usize) -> [usize; NW] {
    [3 + j, V0 + 3 + j, ROAD0 + j, ROAD_RATE0 + j]
}

/// The vehicle part of a filter state.
pub fn vehicle_state(x: &StateVector) -> VehicleState {
    let mut s = VehicleState::AT_REST;
    s.position.copy_from_slice(&x.as_slice()[..NUM_DOF]);
    s.velocity.copy_from_slice(&x.as_slice()[V0..ROAD0]);
    s
}

/// Writes the vehicle part of a filter state.
pub fn set_vehicle_state(x: &mut StateVector, s: &VehicleState) {
    x.as_mut_slice()[..NUM_DOF].copy_from_slice(&s.position);
    x.as_mut_slice()[V0..ROAD0].copy_from_slice(&s.velocity);
}

/// The diagonal of `p`'s vehicle part, in the layout of [`VehicleState`].
pub fn vehicle_variance(p: &Covariance) -> VehicleState {
    let mut s = VehicleState::AT_REST;
    for i in 0..NUM_DOF {
        s.position[i] = p[(i, i)];
        s.velocity[i] = p[(V0 + i, V0 + i)];
    }
    s
}
