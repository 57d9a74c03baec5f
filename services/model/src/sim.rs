//! The in-process simulator: plant and law in one loop, with the timing discipline of the
//! real loop (DESIGN.md §2). At tick k the law reads x_k and returns u_k; the plant
//! integrates `[t_k, t_{k+1})` with u_{k−1} and applies u_k from t_{k+1}. The three-process
//! loop reproduces this bit for bit when no deadline is missed.

use crate::command_policy::{CommandPolicy, Decision};
use crate::digest::TrajectoryDigest;
use crate::laws::{ControlLaw, LawKind, LawParams};
use crate::metrics::{MetricsAccumulator, RunMetrics};
use crate::plant::Plant;
use crate::road::Road;
use crate::vehicle::{Evaluation, RoadInput, VehicleModel};
use skyloop_shared_types::config::ScenarioConfig;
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

/// Runs `ticks` ticks of `plant` under `law`, handing every sample to `on_sample`. The loop
/// body allocates nothing.
pub fn run_ticks(
    plant: &mut Plant,
    law: &mut dyn ControlLaw,
    ticks: u64,
    on_sample: impl FnMut(&TickSample),
) {
    run_ticks_with_misses(plant, law, ticks, None, on_sample);
}

/// Ticks whose command did not arrive in time, and the policy that handles them.
pub struct Misses<'a> {
    /// Ticks k at which Command{k−1} was missing, ascending.
    pub ticks: &'a [u64],
    /// The plant's miss policy.
    pub policy: CommandPolicy,
}

/// [`run_ticks`], except that at each tick listed in `misses` the law's command is not
/// delivered and the miss policy decides: the in-process replay of a real-time run.
pub fn run_ticks_with_misses(
    plant: &mut Plant,
    law: &mut dyn ControlLaw,
    ticks: u64,
    mut misses: Option<Misses<'_>>,
    mut on_sample: impl FnMut(&TickSample),
) {
    let mut eval = Evaluation::default();
    let mut next_miss = 0usize;
    for _ in 0..ticks {
        let state = *plant.state();
        let tick = plant.tick();
        let time_s = plant.time_s();
        let applied = *plant.applied();
        let road = plant.road_now();
        // Controller: u_k from the estimate (here the true state) at tick k.
        let command = law.step(&state);
        // Plant: integrate [t_k, t_{k+1}) with u_{k−1}, then take u_k for the next tick.
        let integrator_steps = plant.advance(&mut eval);
        let commanded = match misses.as_mut() {
            None => plant.set_next_currents(&command),
            Some(m) => {
                let next = tick + 1;
                while next_miss < m.ticks.len() && m.ticks[next_miss] < next {
                    next_miss += 1;
                }
                let missed = next_miss < m.ticks.len() && m.ticks[next_miss] == next;
                match m.policy.on_tick(if missed { None } else { Some(command) }) {
                    Decision::Apply(c) | Decision::Safe(c) => plant.set_next_currents(&c),
                    Decision::Hold => *plant.applied(),
                }
            }
        };
        on_sample(&TickSample::from_evaluation(
            tick,
            time_s,
            &state,
            &applied,
            &commanded,
            &road,
            &eval,
            integrator_steps,
        ));
    }
}

/// The result of one simulated scenario.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Every tick sample.
    pub samples: Vec<TickSample>,
    /// The indicators.
    pub metrics: RunMetrics,
    /// Trajectory digest ([`crate::digest`]).
    pub digest_hex: String,
}

/// Simulates `scenario` with `law` on `model` from rest at static equilibrium.
pub fn simulate(model: &VehicleModel, scenario: &ScenarioConfig, law: LawKind) -> RunOutput {
    simulate_with_misses(model, scenario, law, None)
}

/// [`simulate`] with the commands of some ticks missing (see [`run_ticks_with_misses`]).
pub fn simulate_with_misses(
    model: &VehicleModel,
    scenario: &ScenarioConfig,
    law: LawKind,
    misses: Option<Misses<'_>>,
) -> RunOutput {
    let tick_s = model.config.tick_period_s;
    let ticks = tick_count(scenario.duration_s, tick_s);
    let mut plant = Plant::new(model.clone(), Road::new(scenario, model));
    let mut law = law.instantiate(&LawParams::from_model(model));
    let mut samples = Vec::with_capacity(ticks as usize);
    let mut metrics = MetricsAccumulator::new(model, tick_s);
    let mut digest = TrajectoryDigest::new();
    run_ticks_with_misses(&mut plant, law.as_mut(), ticks, misses, |s| {
        metrics.push(s);
        digest.push(
            s.tick,
            &s.state,
            &skyloop_shared_types::state::DamperCurrents {
                current_a: s.applied_current_a,
            },
        );
        samples.push(*s);
    });
    RunOutput {
        samples,
        metrics: metrics.finish(),
        digest_hex: digest.finish_hex(),
    }
}
