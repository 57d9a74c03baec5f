//! The in-process simulator: plant, sensors, observer and law in one loop, with the timing
//! discipline of the real loop (docs/design.md §2). At tick k the sensors read x_k, the
//! observer turns Measurement{k} into x̂_k, the law reads x̂_k and returns u_k; the plant
//! integrates `[t_k, t_{k+1})` with u_{k−1} and applies u_k from t_{k+1}. The three-process
//! loop reproduces this bit for bit when no deadline is missed.

use crate::command_policy::{CommandPolicy, Decision};
use crate::digest::TrajectoryDigest;
use crate::laws::{ControlLaw, LawKind, LawParams};
use crate::metrics::{MetricsAccumulator, RunMetrics};
use crate::plant::Plant;
use crate::road::Road;
use crate::sensors::Sensors;
pub use crate::tick_sample::{tick_count, TickSample};
use crate::vehicle::{Evaluation, VehicleModel};
use skyloop_shared_types::config::ScenarioConfig;
use skyloop_shared_types::messages::{
    Estimate, EstimateStatus, Measurement, MessageHeader, StepStamps, SENSOR_CHANNELS,
};
use skyloop_shared_types::state::{DamperCurrents, VehicleState};

/// What turns Measurement{k} into the estimate the law reads (the observer; its
/// implementations live in `skyloop-observer`).
pub trait Observe {
    /// Estimate{k} of Measurement{k}.
    fn observe(&mut self, m: &Measurement) -> Estimate;
}

/// The paper's assumption: the law reads the true state.
#[derive(Debug, Default, Clone, Copy)]
pub struct TrueState;

impl Observe for TrueState {
    fn observe(&mut self, m: &Measurement) -> Estimate {
        Estimate {
            header: m.header,
            state: m.state,
            variance: VehicleState::AT_REST,
            nis: 0.0,
            nis_dof: 0,
            status: EstimateStatus {
                flags: EstimateStatus::PASS_THROUGH,
                rejected_channels: 0,
            },
            stamps: StepStamps::of_measurement(&m.header),
        }
    }
}

/// Measurement{k} of the plant at tick k: the sensors' reading (NaN when there are no
/// sensors), the true state, the currents of the last interval and those applied from
/// t_k. The plant service sends exactly this; the stamps are the caller's.
pub fn measurement_at(
    plant: &Plant,
    sensors: Option<&mut Sensors>,
    previous_applied: &DamperCurrents,
    eval: &mut Evaluation,
) -> Measurement {
    let tick = plant.tick();
    let readings = match sensors {
        Some(s) => {
            plant.evaluate_now(eval);
            s.sample(plant.time_s(), plant.state(), eval).values
        }
        None => [f64::NAN; SENSOR_CHANNELS],
    };
    Measurement {
        header: MessageHeader {
            tick,
            sim_time_ns: (plant.time_s() * 1e9).round() as u64,
            ..MessageHeader::default()
        },
        sensors: readings,
        state: *plant.state(),
        applied_current_a: previous_applied.current_a,
        current_a: plant.applied().current_a,
    }
}

/// Runs `ticks` ticks of `plant` under `law` reading the true state, handing every sample
/// to `on_sample`. The loop body allocates nothing.
pub fn run_ticks(
    plant: &mut Plant,
    law: &mut dyn ControlLaw,
    ticks: u64,
    mut on_sample: impl FnMut(&TickSample),
) {
    run_loop(plant, None, &mut TrueState, law, ticks, None, |s, _| {
        on_sample(s)
    });
}

/// Ticks whose command did not arrive in time, and the policy that handles them.
pub struct Misses<'a> {
    /// Ticks k at which Command{k−1} was missing, ascending.
    pub ticks: &'a [u64],
    /// The plant's miss policy.
    pub policy: CommandPolicy,
}

/// The whole loop in process: at each tick the plant's `sensors` (if any) are read, the
/// `observer` estimates, the `law` commands. At each tick listed in `misses` the law's
/// command is not delivered and the miss policy decides (the in-process replay of a
/// real-time run). `on_tick` receives every sample and its estimate. Allocates nothing
/// of its own.
pub fn run_loop(
    plant: &mut Plant,
    mut sensors: Option<&mut Sensors>,
    observer: &mut dyn Observe,
    law: &mut dyn ControlLaw,
    ticks: u64,
    mut misses: Option<Misses<'_>>,
    mut on_tick: impl FnMut(&TickSample, &Estimate),
) {
    let mut eval = Evaluation::default();
    let mut next_miss = 0usize;
    let mut previous_applied = *plant.applied();
    for _ in 0..ticks {
        let state = *plant.state();
        let tick = plant.tick();
        let time_s = plant.time_s();
        let applied = *plant.applied();
        let road = plant.road_now();
        // Sensors and observer at t_k, then the controller: u_k from x̂_k.
        let m = measurement_at(plant, sensors.as_deref_mut(), &previous_applied, &mut eval);
        let estimate = observer.observe(&m);
        // The law's clock is the controller's: the estimate's stamp (ns) in seconds.
        let law_time_s = estimate.header.sim_time_ns as f64 * 1e-9;
        let command = law.step_at(estimate.header.tick, law_time_s, &estimate.state);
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
        previous_applied = applied;
        on_tick(
            &TickSample::from_evaluation(
                tick,
                time_s,
                &state,
                &applied,
                &commanded,
                &road,
                &eval,
                integrator_steps,
            ),
            &estimate,
        );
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

/// Simulates `scenario` with `law` on `model` from rest at static equilibrium, the law
/// reading the true state.
pub fn simulate(model: &VehicleModel, scenario: &ScenarioConfig, law: LawKind) -> RunOutput {
    simulate_observed(model, scenario, law, None, &mut TrueState, None, |_, _| {})
}

/// [`simulate`] with sensors and an observer, and the commands of some ticks missing (see
/// [`run_loop`]); `on_tick` also sees every sample with its estimate.
pub fn simulate_observed(
    model: &VehicleModel,
    scenario: &ScenarioConfig,
    law: LawKind,
    sensors: Option<&mut Sensors>,
    observer: &mut dyn Observe,
    misses: Option<Misses<'_>>,
    on_tick: impl FnMut(&TickSample, &Estimate),
) -> RunOutput {
    let mut law = law.instantiate(&LawParams::from_model(model));
    simulate_with_law(
        model,
        scenario,
        law.as_mut(),
        sensors,
        observer,
        misses,
        on_tick,
    )
}

/// [`simulate_observed`] with any law instance (a plugin's or an FMU's, behind
/// [`ControlLaw`]), stepped from tick 0 as created.
pub fn simulate_with_law(
    model: &VehicleModel,
    scenario: &ScenarioConfig,
    law: &mut dyn ControlLaw,
    sensors: Option<&mut Sensors>,
    observer: &mut dyn Observe,
    misses: Option<Misses<'_>>,
    mut on_tick: impl FnMut(&TickSample, &Estimate),
) -> RunOutput {
    let tick_s = model.config.tick_period_s;
    let ticks = tick_count(scenario.duration_s, tick_s);
    let mut plant = Plant::new(model.clone(), Road::new(scenario, model));
    let mut samples = Vec::with_capacity(ticks as usize);
    let mut metrics = MetricsAccumulator::new(model, tick_s);
    let mut digest = TrajectoryDigest::new();
    run_loop(&mut plant, sensors, observer, law, ticks, misses, |s, e| {
        metrics.push(s);
        digest.push(
            s.tick,
            &s.state,
            &DamperCurrents {
                current_a: s.applied_current_a,
            },
        );
        samples.push(*s);
        on_tick(s, e);
    });
    RunOutput {
        samples,
        metrics: metrics.finish(),
        digest_hex: digest.finish_hex(),
    }
}
