//! The observer and the controller in process, fed recorded Measurements: the same
//! estimator the observer service runs ([`Estimator::estimate`]) and the same law runner
//! and command the controller service computes ([`skyloop_controller::command_for`]),
//! built from the configurations the services published when they started. Recorded
//! swaps are offered at their recorded ticks, as the law manager offered them; recorded
//! faults that depended on timing (an overrun, a blocked step) are re-enacted, because a
//! replay computes and cannot reproduce the machine's timing. Budgets are off in a replay
//! for the same reason: a slower machine must not fault a law the recording did not.

use crate::ReplayError;
use skyloop_controller::active_law::{ActiveLaw, LawFault, StepLimits};
use skyloop_controller::law_loader::{LawLoader, PreparedLaw};
use skyloop_controller::swap_channels::{self, ManagerEnd};
use skyloop_controller::{command_for, ForcedFault, LawRunner};
use skyloop_law_abi::LawInput;
use skyloop_model::VehicleModel;
use skyloop_observer::Estimator;
use skyloop_shared_types::config::{
    load_str, ControllerConfig, Loaded, LoopConfig, ObserverConfig, ObserverKind, SensorConfig,
    VehicleConfig,
};
use skyloop_shared_types::messages::{Command, Estimate, Measurement};
use std::collections::VecDeque;
use std::path::Path;

/// A law as a take-over event recorded it: enough to create it again.
#[derive(Debug, Clone, PartialEq)]
pub struct LawSpec {
    /// Plugin name.
    pub name: String,
    /// SHA-256 of the recorded plugin file (`None`: not known).
    pub sha256: Option<String>,
    /// Its parameters (RON; empty: its defaults).
    pub params_ron: String,
    /// Where the parameters came from.
    pub params_origin: String,
}

/// What the services ran, from their start events.
pub struct ReplaySetup {
    /// The observer's vehicle.
    pub vehicle: Loaded<VehicleConfig>,
    /// The observer's sensor configuration.
    pub sensors: SensorConfig,
    /// The observer's configuration (after its `--observer`).
    pub observer: ObserverConfig,
    /// The controller's vehicle (the plugins are created from it).
    pub controller_vehicle: VehicleConfig,
    /// The controller's configuration.
    pub controller: ControllerConfig,
    /// The controller's loop configuration (its safe current).
    pub controller_loop: LoopConfig,
    /// The law the controller started with.
    pub initial_law: LawSpec,
}

/// One configuration from a start event's RON text, validated like a file.
pub fn parse_config<T: skyloop_shared_types::config::LoadableConfig>(
    text: &str,
    origin: &str,
) -> Result<Loaded<T>, ReplayError> {
    load_str(text, origin).map_err(|e| ReplayError::Config {
        origin: origin.to_string(),
        detail: e.to_string(),
    })
}

/// The in-process observer and controller.
pub struct Replayer {
    estimator: Estimator,
    runner: LawRunner,
    manager: ManagerEnd,
    loader: LawLoader,
    recent: VecDeque<LawInput>,
    recent_capacity: usize,
    /// Plugins whose file differs from the recorded one (name, recorded, found).
    pub other_builds: Vec<(String, String, String)>,
}

impl Replayer {
    /// Builds both from `setup`; plugins are looked up as the controller looks them up,
    /// with `@exe` the directory of this executable (`exe_dir`). `observer` and `law`
    /// replace the recorded ones (a what-if replay).
    pub fn new(
        setup: &ReplaySetup,
        exe_dir: &Path,
        observer: Option<ObserverKind>,
        law: Option<&LawSpec>,
    ) -> Result<Self, ReplayError> {
        let model = VehicleModel::from_loaded(&setup.vehicle)
            .map_err(|e| ReplayError::Setup(format!("the recorded vehicle: {e}")))?;
        let mut observer_config = setup.observer.clone();
        if let Some(kind) = observer {
            observer_config.kind = kind;
        }
        let estimator = Estimator::new(&model, &setup.sensors, &observer_config)
            .map_err(|e| ReplayError::Setup(format!("the recorded observer: {e}")))?;
        let limits = StepLimits {
            max_current_a: setup.controller_vehicle.control.max_current_a,
            budget_ns: u64::MAX,
            overruns: setup.controller.step_budget_overruns,
        };
        let vehicle_ron = ron::to_string(&setup.controller_vehicle).map_err(|e| {
            ReplayError::Setup(format!("cannot encode the vehicle for the law: {e}"))
        })?;
        let law_params = skyloop_model::LawParams::from_model(&model);
        let loader = LawLoader::new(&setup.controller, exe_dir, vehicle_ron, law_params, limits);
        let recent_capacity = setup.controller.swap.shadow_estimates as usize;
        let (manager, realtime) = swap_channels::open(recent_capacity);
        let mut other_builds = Vec::new();
        let initial = law.unwrap_or(&setup.initial_law);
        // Made as the controller made it (`LawLoader::prepare_initial`: a fresh instance
        // takes tick 0).
        let prepared =
            loader.prepare_initial(&initial.name, &initial.params_ron, &initial.params_origin);
        let prepared = law_instance(initial, prepared, &mut other_builds)?;
        let runner = LawRunner::new(
            realtime,
            prepared,
            setup.controller_loop.safe_current_a,
            setup.controller.fallback,
            limits,
            &setup.controller.swap,
        );
        Ok(Self {
            estimator,
            runner,
            manager,
            loader,
            recent: VecDeque::with_capacity(recent_capacity),
            recent_capacity,
            other_builds,
        })
    }

    /// Puts the observer in the state of `keyframe` (the state after its tick).
    pub fn restore_observer(
        &mut self,
        keyframe: &skyloop_shared_types::messages::ObserverKeyframe,
    ) -> Result<(), ReplayError> {
        self.estimator
            .restore(keyframe)
            .map_err(|e| ReplayError::Setup(format!("the observer's keyframe: {e}")))
    }

    /// Puts the controller's laws in the state of `keyframe` (the state after its tick).
    pub fn restore_controller(
        &mut self,
        keyframe: &skyloop_shared_types::messages::ControllerKeyframe,
    ) -> Result<(), ReplayError> {
        skyloop_controller::keyframe::restore_into(&mut self.runner, &self.loader, keyframe)
            .map_err(|e| ReplayError::Setup(format!("the controller's keyframe: {e}")))
    }

    /// Offers `law` (generation `generation`) for the next step, shadow-run on the
    /// estimates the law manager would have held, as the manager does before a swap.
    pub fn offer_swap(&mut self, law: &LawSpec, generation: u64) -> Result<(), ReplayError> {
        self.pump();
        let recent: Vec<LawInput> = self.recent.iter().copied().collect();
        let prepared = self.loader.prepare(
            &law.name,
            &law.params_ron,
            &law.params_origin,
            generation,
            &recent,
        );
        let prepared = law_instance(law, prepared, &mut self.other_builds)?;
        drop(self.manager.offer(prepared));
        Ok(())
    }

    /// Estimate{k} and Command{k} for Measurement{k}, with `forced` re-enacting a
    /// recorded timing fault at this tick. The stamps are 0: they are the machine's, not
    /// the computation's.
    pub fn step(&mut self, m: &Measurement, forced: Option<ForcedFault>) -> (Estimate, Command) {
        let estimate = self.estimator.estimate(m, 0);
        let command = command_for(&mut self.runner, &estimate, 0, forced);
        self.pump();
        (estimate, command)
    }

    /// What the manager thread does between ticks: keep recent estimates, destroy
    /// retired laws, read the events.
    fn pump(&mut self) {
        while let Some(input) = self.manager.next_estimate() {
            if self.recent.len() == self.recent_capacity {
                self.recent.pop_front();
            }
            if self.recent_capacity > 0 {
                self.recent.push_back(input);
            }
        }
        while self.manager.next_retired().is_some() {}
        while self.manager.next_event().is_some() {}
    }
}

/// A recorded timing fault of kind `kind` (an event's text), to re-enact; `None` for a
/// fault the replay computes itself (non-finite, out of range, error, panic, allocation).
pub fn timing_fault(kind: &str, generation: u64) -> Option<ForcedFault> {
    let fault = match kind {
        "overrun" => LawFault::Overrun {
            took_ns: 0,
            budget_ns: 0,
            overruns: 0,
        },
        "blocked" => LawFault::Blocked {
            voluntary_switches: 0,
            wall_ns: 0,
        },
        _ => return None,
    };
    Some(ForcedFault { generation, fault })
}

/// The instance `prepared` holds of `law` (a refusal names the law); a law whose file
/// differs from the one recorded (another build) is noted in `other_builds`.
fn law_instance(
    law: &LawSpec,
    prepared: Result<PreparedLaw, String>,
    other_builds: &mut Vec<(String, String, String)>,
) -> Result<Box<ActiveLaw>, ReplayError> {
    let prepared = prepared.map_err(|reason| ReplayError::Law {
        name: law.name.clone(),
        reason,
    })?;
    if let Some(recorded) = &law.sha256 {
        if *recorded != prepared.description.sha256 {
            other_builds.push((
                law.name.clone(),
                recorded.clone(),
                prepared.description.sha256.clone(),
            ));
        }
    }
    Ok(prepared.law)
}
