//! What one tick of a run leaves behind: [`TickSample`], the record the simulator, the
//! plant service and the indicators ([`crate::metrics`]) all read, and [`tick_count`],
//! how many of them a duration holds. It sits below both the loop ([`crate::sim`]) and
//! the indicators, so neither has to import the other.

use crate::vehicle::{Evaluation, RoadInput};
use skyloop_shared_types::state::{DamperCurrents, VehicleState};
use skyloop_shared_types::stations::{NUM_DAMPERS, NUM_STATIONS};

/// Everything recorded at one tick k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickSample {
    /// k.
    pub tick: u64,
    /// t_k, s.
    pub time_s: f64,
    /// x_k.
    pub state: VehicleState,
    /// Body accelerations at x_k from the equations of motion: heave m/s², pitch rad/s²,
    /// roll rad/s².
    pub body_acceleration: [f64; 3],
    /// Currents applied over `[t_k, t_{k+1})` (u_{k−1}), A.
    pub applied_current_a: [f64; NUM_DAMPERS],
    /// Currents the law commanded at tick k (u_k, applied from t_{k+1}), A.
    pub commanded_current_a: [f64; NUM_DAMPERS],
    /// Road height under each wheel at t_k, m.
    pub road_height_m: [f64; NUM_STATIONS],
    /// Spring deflection of each package at x_k, m.
    pub spring_deflection_m: [f64; NUM_STATIONS],
    /// Wheel-to-ground force of each wheel at x_k, N.
    pub ground_force_n: [f64; NUM_STATIONS],
    /// Damper forces at x_k, N.
    pub damper_force_n: [f64; NUM_DAMPERS],
    /// Damper relative velocities at x_k, m/s.
    pub damper_velocity_m_s: [f64; NUM_DAMPERS],
    /// Integrator steps taken over `[t_k, t_{k+1})`.
    pub integrator_steps: u32,
}

impl TickSample {
    /// The sample of tick `tick` from the plant's evaluation at x_k.
    #[allow(clippy::too_many_arguments)]
    pub fn from_evaluation(
        tick: u64,
        time_s: f64,
        state: &VehicleState,
        applied: &DamperCurrents,
        commanded: &DamperCurrents,
        road: &RoadInput,
        eval: &Evaluation,
        integrator_steps: u32,
    ) -> Self {
        Self {
            tick,
            time_s,
            state: *state,
            body_acceleration: [
                eval.acceleration[0],
                eval.acceleration[1],
                eval.acceleration[2],
            ],
            applied_current_a: applied.current_a,
            commanded_current_a: commanded.current_a,
            road_height_m: road.height_m,
            spring_deflection_m: eval.spring_deflection_m,
            ground_force_n: eval.ground_force_n,
            damper_force_n: eval.damper_force_n,
            damper_velocity_m_s: eval.damper_velocity_m_s,
            integrator_steps,
        }
    }
}

/// Number of tick samples in `duration_s`.
pub fn tick_count(duration_s: f64, tick_s: f64) -> u64 {
    (duration_s / tick_s).round() as u64
}
