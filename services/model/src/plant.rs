//! The plant: the vehicle model driven by a road, advanced one tick at a time with the
//! damper currents held over each tick (docs/design.md §2). This is what the in-process
//! simulator runs and what the plant service will run; both apply Command{k} from tick k+1.
//!
//! [`Plant::advance`] does not allocate: it is the real-time body of the plant.

use crate::integrator::{RoadSource, RoadStartKnown, Rosenbrock2, StepControl};
use crate::road::Road;
use crate::vehicle::{Evaluation, RoadInput, VehicleModel};
use skyloop_shared_types::state::{DamperCurrents, VehicleState};

/// The plant at tick k: state x_k and the currents applied over `[t_k, t_{k+1})`.
#[derive(Debug, Clone)]
pub struct Plant {
    model: VehicleModel,
    road: Road,
    integrator: Rosenbrock2,
    state: VehicleState,
    applied: DamperCurrents,
    /// The road under the wheels at t_k (what the tick samples and where its first
    /// integrator step starts).
    road_now: RoadInput,
    tick: u64,
    tick_s: f64,
    current_range_a: (f64, f64),
}

impl Plant {
    /// At rest at static equilibrium, tick 0, with the configured initial current.
    pub fn new(model: VehicleModel, road: Road) -> Self {
        let c = &model.config;
        let i = &c.integrator;
        let integrator = Rosenbrock2::new(StepControl {
            min_substeps: i.min_substeps,
            max_substeps: i.max_substeps,
            position_tolerance_m: i.position_tolerance_m,
            velocity_tolerance_m_s: i.velocity_tolerance_m_s,
            relative_tolerance: i.relative_tolerance,
        });
        let tick_s = c.tick_period_s;
        let current_range_a = c.damper.current_range_a;
        let applied = DamperCurrents::uniform(c.control.initial_current_a);
        let mut road_now = RoadInput::default();
        road.road_at(0.0, &mut road_now);
        Self {
            model,
            road,
            integrator,
            state: VehicleState::AT_REST,
            applied,
            road_now,
            tick: 0,
            tick_s,
            current_range_a,
        }
    }

    /// Starts from `state` instead of rest (tests, and resuming a run).
    pub fn with_state(mut self, state: VehicleState) -> Self {
        self.state = state;
        self
    }

    /// The model.
    pub fn model(&self) -> &VehicleModel {
        &self.model
    }
    /// The road.
    pub fn road(&self) -> &Road {
        &self.road
    }
    /// State x_k.
    pub fn state(&self) -> &VehicleState {
        &self.state
    }
    /// Tick number k.
    pub fn tick(&self) -> u64 {
        self.tick
    }
    /// Simulated time t_k = k·T, s.
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.tick_s
    }
    /// Tick period T, s.
    pub fn tick_s(&self) -> f64 {
        self.tick_s
    }
    /// Currents applied over the present tick, A.
    pub fn applied(&self) -> &DamperCurrents {
        &self.applied
    }

    /// Sets the currents for the next tick (Command{k} is applied from t_{k+1}). Each
    /// current is clamped into the damper's range; a non-finite one keeps its previous
    /// value. Returns the currents as they will be applied.
    pub fn set_next_currents(&mut self, command: &DamperCurrents) -> DamperCurrents {
        let (lo, hi) = self.current_range_a;
        for (applied, &c) in self.applied.current_a.iter_mut().zip(&command.current_a) {
            if c.is_finite() {
                *applied = c.clamp(lo, hi);
            }
        }
        self.applied
    }

    /// Integrates `[t_k, t_{k+1})` with the applied currents and moves to tick k+1.
    /// `at_sample` receives the equations of motion at x_k with those currents. Returns
    /// the number of integrator steps the tick took.
    pub fn advance(&mut self, at_sample: &mut Evaluation) -> u32 {
        let t0 = self.time_s();
        let road = RoadStartKnown {
            road: &self.road,
            at_start: &self.road_now,
        };
        let steps = self.integrator.advance(
            &self.model,
            road,
            &self.applied,
            t0,
            self.tick_s,
            &mut self.state,
            at_sample,
        );
        self.tick += 1;
        self.road.road_at(self.time_s(), &mut self.road_now);
        steps
    }

    /// The equations of motion at x_k with the currents applied from t_k (what the
    /// sensors read at t_k).
    pub fn evaluate_now(&self, out: &mut Evaluation) {
        self.model
            .evaluate(&self.state, &self.road_now, &self.applied, out);
    }

    /// Road under the wheels at the present tick.
    pub fn road_now(&self) -> RoadInput {
        self.road_now
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::config::embedded;

    /// The plant's cached road is the road at t_k, and a tick advanced from it is bit for
    /// bit the integrator's own tick (which evaluates the road at t_k itself).
    #[test]
    fn cached_road_gives_the_integrators_own_tick() {
        let model = VehicleModel::new(&embedded::vehicle()).unwrap();
        for name in ["bump", "iso8608"] {
            let road = Road::new(&embedded::scenario(name).unwrap(), &model);
            let mut plant = Plant::new(model.clone(), road.clone());
            let mut state = *plant.state();
            let (mut a, mut b) = (Evaluation::default(), Evaluation::default());
            for _ in 0..1500 {
                let t0 = plant.time_s();
                let mut expected = RoadInput::default();
                road.road_at(t0, &mut expected);
                assert_eq!(plant.road_now(), expected, "{name} at {t0}");
                let steps = plant.integrator.advance(
                    &model,
                    &road,
                    plant.applied(),
                    t0,
                    plant.tick_s(),
                    &mut state,
                    &mut b,
                );
                assert_eq!(plant.advance(&mut a), steps);
                assert_eq!((plant.state(), &a), (&state, &b), "{name} at {t0}");
            }
        }
    }
}
