//! The plant FMU's slave: the 2S1 on its road with its sensors, stepped tick by tick
//! exactly as `skyloop sim` steps it (`skyloop_model::sim::run_loop`): the same
//! [`Plant`], [`Sensors`], [`measurement_at`] and evaluation, so that the same currents
//! give the same bits. No physics here: every number comes from the model crate.
//!
//! **When what is evaluated.** At a communication point the plant is at tick k (state
//! x_k); the input currents as currently set are the currents of `[t_k, t_k+1)` and, for
//! a step of n ticks, of every tick of it (sample-and-hold), each tick's currents taken
//! from the last tick's by [`Plant::set_next_currents`] (clamped into the damper's range;
//! a non-finite input keeps the last tick's current). Every output is then `skyloop
//! sim`'s sample k: positions and rates x_k; accelerations, damper forces and velocities,
//! ground forces and spring deflections the equations of motion at x_k with those
//! currents (re-evaluated when an input changes); road heights at t_k. The sensors are
//! sampled once per tick, as Measurement{k} is: at the first read of a sensor output at
//! tick k, or at the start of the tick inside `doStep`, whichever comes first, with the
//! currents set at that moment — so the noise generator advances exactly as in `skyloop
//! sim`.
//!
//! An importer that reads the outputs after `doStep` and before setting the next inputs
//! (FMPy's `simulate_fmu`) sees the accelerations and damper forces of the previous
//! inputs: exact for constant inputs.
//!
//! **Parameters.** `scenario` (a built-in scenario's name), `speed_m_s` (its speed, for
//! the bump and iso8608 roads; checked always) and `seed` (the iso8608 road's). They are
//! checked when the plant is built: at the first read of an output in initialization mode
//! or at exit from it, and built again if they changed since.
//!
//! **FMU state.** A copy of everything (plant, sensors with their noise generator,
//! inputs); not serialisable, because the model crate keeps the integrator's and the
//! noise generator's internals private.

use crate::error::SlaveError;
use crate::fmi_version::FmiVersion;
use crate::kind::ExportKind;
use crate::layout::{PlantVar, PLANT};
use crate::slave::{same_length, CoSimulationSlave, FmuState};
use crate::state_machine::{check, Call, FmiState};
use crate::ticks::{check_communication_point, step_ticks};
use crate::variables::{DEFAULT_SCENARIO, DEFAULT_SEED, DEFAULT_SPEED_M_S};
use skyloop_model::checks::check_scenario;
use skyloop_model::sensors::{Sensors, NUM_CHANNELS};
use skyloop_model::sim::measurement_at;
use skyloop_model::{Evaluation, Plant, Road, VehicleModel};
use skyloop_shared_types::config::{embedded, RoadConfig, SensorConfig, VehicleConfig};
use skyloop_shared_types::signal_names as names;
use skyloop_shared_types::state::DamperCurrents;
use skyloop_shared_types::stations::NUM_DAMPERS;

/// The longest run a scenario allows, s (`ScenarioConfig::duration_s`).
const MAX_DURATION_S: f64 = 3600.0;

/// The plant FMU.
pub struct PlantSlave {
    fmi: FmiVersion,
    model: VehicleModel,
    /// The sensors at the start of a run (cloned into every run).
    sensors: Sensors,
    initial_current_a: f64,
    state: PlantState,
}

/// Everything that changes: the plant FMU's state.
#[derive(Debug, Clone)]
pub struct PlantState {
    fmi_state: FmiState,
    params: Params,
    /// The run's duration when the importer gave a stop time (`skyloop sim --duration`):
    /// the iso8608 road is laid out over it; the scenario's own otherwise.
    duration_s: Option<f64>,
    inputs: [f64; NUM_DAMPERS],
    run: Option<Run>,
}

/// The parameters' values.
#[derive(Debug, Clone, PartialEq)]
struct Params {
    scenario: String,
    speed_m_s: f64,
    seed: i32,
}

/// A plant built from the parameters, at tick k.
#[derive(Debug, Clone)]
struct Run {
    params: Params,
    duration_s: Option<f64>,
    plant: Plant,
    sensors: Sensors,
    /// The currents applied over the last tick, which non-finite inputs keep.
    carried: DamperCurrents,
    /// The currents of the tick before the last (Measurement's `applied_current_a`).
    previous_applied: DamperCurrents,
    /// The equations of motion at x_k with the present currents, when `evaluated`.
    eval: Evaluation,
    evaluated: bool,
    /// Measurement{k}'s sensor values, once sampled at this tick.
    reading: Option<[f64; NUM_CHANNELS]>,
}

impl Run {
    /// The present tick's currents from the last tick's and the inputs, as `skyloop
    /// sim` takes a command ([`Plant::set_next_currents`]).
    fn apply(&mut self, inputs: &[f64; NUM_DAMPERS]) {
        self.plant.set_next_currents(&self.carried);
        self.plant
            .set_next_currents(&DamperCurrents { current_a: *inputs });
        self.evaluated = false;
    }

    fn evaluation(&mut self) -> &Evaluation {
        if !self.evaluated {
            self.plant.evaluate_now(&mut self.eval);
            self.evaluated = true;
        }
        &self.eval
    }

    /// Measurement{k}'s sensor values, sampled now if not yet at this tick.
    fn reading(&mut self) -> &[f64; NUM_CHANNELS] {
        if self.reading.is_none() {
            let m = measurement_at(
                &self.plant,
                Some(&mut self.sensors),
                &self.previous_applied,
                &mut self.eval,
            );
            // measurement_at evaluated the plant at x_k with the present currents.
            self.evaluated = true;
            self.reading = Some(m.sensors);
        }
        self.reading.as_ref().expect("sampled above")
    }

    /// One tick, as `run_loop`'s: Measurement{k} (if not read yet), then
    /// `[t_k, t_k+1)` with the present currents; the inputs stay for the next tick.
    fn tick(&mut self, inputs: &[f64; NUM_DAMPERS]) {
        self.reading();
        let applied = *self.plant.applied();
        self.plant.advance(&mut self.eval);
        self.previous_applied = applied;
        self.carried = applied;
        self.reading = None;
        self.apply(inputs);
    }

    fn output(&mut self, kind: PlantVar, i: usize) -> f64 {
        match kind {
            PlantVar::Position => self.plant.state().position[i],
            PlantVar::Rate => self.plant.state().velocity[i],
            PlantVar::RoadHeight => self.plant.road_now().height_m[i],
            PlantVar::Sensor => self.reading()[i],
            PlantVar::BodyAcceleration => self.evaluation().acceleration[i],
            PlantVar::DamperVelocity => self.evaluation().damper_velocity_m_s[i],
            PlantVar::DamperForce => self.evaluation().damper_force_n[i],
            PlantVar::GroundForce => self.evaluation().ground_force_n[i],
            PlantVar::SpringDeflection => self.evaluation().spring_deflection_m[i],
            PlantVar::Time
            | PlantVar::Current
            | PlantVar::Scenario
            | PlantVar::Speed
            | PlantVar::Seed => unreachable!("not an output: {kind:?}"),
        }
    }
}

impl PlantState {
    fn start(initial_current_a: f64) -> Self {
        Self {
            fmi_state: FmiState::Instantiated,
            params: Params {
                scenario: DEFAULT_SCENARIO.to_string(),
                speed_m_s: DEFAULT_SPEED_M_S,
                seed: DEFAULT_SEED,
            },
            duration_s: None,
            inputs: [initial_current_a; NUM_DAMPERS],
            run: None,
        }
    }
}

fn is_output(kind: PlantVar) -> bool {
    !matches!(
        kind,
        PlantVar::Time | PlantVar::Current | PlantVar::Scenario | PlantVar::Speed | PlantVar::Seed
    )
}

impl PlantSlave {
    /// The plant of `vehicle` with `sensors`, instantiated, every variable at its start.
    pub fn new(
        fmi: FmiVersion,
        vehicle: &VehicleConfig,
        sensors: &SensorConfig,
    ) -> Result<Self, crate::slave::InstantiateError> {
        let model = VehicleModel::new(vehicle)?;
        let sensors =
            Sensors::new(sensors, &model).map_err(crate::slave::InstantiateError::Sensors)?;
        let initial_current_a = vehicle.control.initial_current_a;
        Ok(Self {
            fmi,
            model,
            sensors,
            initial_current_a,
            state: PlantState::start(initial_current_a),
        })
    }

    fn decode(&self, vr: u32) -> Result<(PlantVar, usize), SlaveError> {
        match PLANT.decode(vr) {
            Some((PlantVar::Time, _)) if self.fmi == FmiVersion::V2 => {
                Err(SlaveError::UnknownValueReference { vr })
            }
            Some(v) => Ok(v),
            None => Err(SlaveError::UnknownValueReference { vr }),
        }
    }

    /// The plant of the present parameters, built now if there is none or the parameters
    /// changed since (initialization mode only).
    fn run(&mut self) -> Result<&mut Run, SlaveError> {
        let stale = match &self.state.run {
            Some(run) => run.params != self.state.params || run.duration_s != self.state.duration_s,
            None => true,
        };
        if stale {
            let run = self.build_run()?;
            self.state.run = Some(run);
        }
        Ok(self.state.run.as_mut().expect("built above"))
    }

    /// A plant at tick 0 on the road the parameters name, or the parameter that is wrong.
    fn build_run(&self) -> Result<Run, SlaveError> {
        let p = &self.state.params;
        let bad = |name: &'static str, reason: String| SlaveError::Parameter { name, reason };
        let builtin: Vec<&str> = embedded::SCENARIOS.iter().map(|(n, _)| *n).collect();
        if !builtin.contains(&p.scenario.as_str()) {
            return Err(bad(
                names::SCENARIO_PARAMETER,
                format!(
                    "`{}` is not a built-in scenario; the built-in ones: {}",
                    p.scenario,
                    builtin.join(", ")
                ),
            ));
        }
        let mut scenario = embedded::scenario_loaded(&p.scenario)
            .map_err(|e| bad(names::SCENARIO_PARAMETER, e.to_string()))?;
        if !(p.speed_m_s.is_finite() && p.speed_m_s > 0.0 && p.speed_m_s <= 50.0) {
            return Err(bad(
                names::SPEED_PARAMETER,
                format!("must be within (0, 50] m/s, got {}", p.speed_m_s),
            ));
        }
        if scenario.speed_m_s().is_some() {
            scenario
                .set_speed_m_s(p.speed_m_s)
                .map_err(|e| bad(names::SPEED_PARAMETER, e))?;
        }
        if p.seed < 0 {
            return Err(bad(
                names::SEED_PARAMETER,
                format!("must be >= 0, got {}", p.seed),
            ));
        }
        if let RoadConfig::Iso8608(r) = &mut scenario.road {
            r.seed = p.seed as u64;
        }
        if let Some(d) = self.state.duration_s {
            scenario.duration_s = d;
        }
        check_scenario(&self.model, &scenario, None)
            .map_err(|e| bad(names::SCENARIO_PARAMETER, e.to_string()))?;
        let plant = Plant::new(self.model.clone(), Road::new(&scenario, &self.model));
        let carried = *plant.applied();
        let mut run = Run {
            params: p.clone(),
            duration_s: self.state.duration_s,
            plant,
            sensors: self.sensors.clone(),
            carried,
            previous_applied: carried,
            eval: Evaluation::default(),
            evaluated: false,
            reading: None,
        };
        run.apply(&self.state.inputs);
        Ok(run)
    }

    /// The call a set of this variable is.
    fn set_call(&self, vr: u32, kind: PlantVar) -> Result<Call, SlaveError> {
        match kind {
            PlantVar::Current => Ok(Call::SetInput),
            PlantVar::Scenario | PlantVar::Speed | PlantVar::Seed => Ok(Call::SetParameter),
            PlantVar::Time => Err(SlaveError::NotSettable {
                vr,
                why: "it is the independent variable",
            }),
            _ => Err(SlaveError::NotSettable {
                vr,
                why: "it is an output",
            }),
        }
    }

    /// Checks that every variable of a set batch exists, has type `wanted` (one of
    /// `kinds`) and can be set now.
    fn check_set(
        &self,
        vrs: &[u32],
        wanted: &'static str,
        of_type: fn(PlantVar) -> bool,
    ) -> Result<(), SlaveError> {
        for &vr in vrs {
            let (kind, _) = self.decode(vr)?;
            let call = self.set_call(vr, kind)?;
            if !of_type(kind) {
                return Err(SlaveError::WrongType { vr, wanted });
            }
            check(call, self.state.fmi_state)?;
        }
        Ok(())
    }
}

fn is_real(kind: PlantVar) -> bool {
    !matches!(kind, PlantVar::Scenario | PlantVar::Seed)
}

impl CoSimulationSlave for PlantSlave {
    fn kind(&self) -> ExportKind {
        ExportKind::Plant
    }

    fn fmi_state(&self) -> FmiState {
        self.state.fmi_state
    }

    fn fmi_state_mut(&mut self) -> &mut FmiState {
        &mut self.state.fmi_state
    }

    fn time_s(&self) -> f64 {
        self.state.run.as_ref().map_or(0.0, |r| r.plant.time_s())
    }

    fn take_experiment(
        &mut self,
        start_time_s: f64,
        stop_time_s: Option<f64>,
    ) -> Result<(), SlaveError> {
        if !(start_time_s.is_finite() && start_time_s.abs() <= 1e-9) {
            return Err(SlaveError::Experiment {
                what: "startTime",
                time_s: start_time_s,
                why: "the plant starts at rest at t = 0, where its scenario starts",
            });
        }
        if let Some(stop) = stop_time_s {
            if !(stop.is_finite() && stop > 0.0 && stop <= MAX_DURATION_S) {
                return Err(SlaveError::Experiment {
                    what: "stopTime",
                    time_s: stop,
                    why: "the run's duration (skyloop sim --duration) must be within (0, 3600] s",
                });
            }
        }
        self.state.duration_s = stop_time_s;
        Ok(())
    }

    fn prepare_step_mode(&mut self) -> Result<(), SlaveError> {
        self.run()?;
        Ok(())
    }

    fn reset(&mut self) {
        self.state = PlantState::start(self.initial_current_a);
    }

    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        self.check_set(vrs, "Real", is_real)?;
        let mut inputs_changed = false;
        for (&vr, &v) in vrs.iter().zip(values) {
            match self.decode(vr)? {
                (PlantVar::Current, d) => {
                    self.state.inputs[d] = v;
                    inputs_changed = true;
                }
                (PlantVar::Speed, _) => self.state.params.speed_m_s = v,
                _ => unreachable!("checked: a settable Real"),
            }
        }
        if inputs_changed {
            let inputs = self.state.inputs;
            if let Some(run) = self.state.run.as_mut() {
                run.apply(&inputs);
            }
        }
        Ok(())
    }

    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        check(Call::Get, self.state.fmi_state)?;
        for &vr in vrs {
            let (kind, _) = self.decode(vr)?;
            if !is_real(kind) {
                return Err(SlaveError::WrongType { vr, wanted: "Real" });
            }
        }
        for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
            let (kind, i) = self.decode(vr)?;
            *value = match kind {
                PlantVar::Time => self.time_s(),
                PlantVar::Current => self.state.inputs[i],
                PlantVar::Speed => self.state.params.speed_m_s,
                k if is_output(k) => self.run()?.output(k, i),
                _ => unreachable!("checked: a Real"),
            };
        }
        Ok(())
    }

    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        self.check_set(vrs, "Integer", |k| k == PlantVar::Seed)?;
        if let Some(&seed) = values.last() {
            self.state.params.seed = seed;
        }
        Ok(())
    }

    fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        check(Call::Get, self.state.fmi_state)?;
        for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
            match self.decode(vr)? {
                (PlantVar::Seed, _) => *value = self.state.params.seed,
                _ => {
                    return Err(SlaveError::WrongType {
                        vr,
                        wanted: "Integer",
                    })
                }
            }
        }
        Ok(())
    }

    fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        self.check_set(vrs, "String", |k| k == PlantVar::Scenario)?;
        if let Some(&scenario) = values.last() {
            self.state.params.scenario = scenario.to_string();
        }
        Ok(())
    }

    fn get_string(&mut self, vr: u32) -> Result<&str, SlaveError> {
        check(Call::Get, self.state.fmi_state)?;
        match self.decode(vr)? {
            (PlantVar::Scenario, _) => Ok(&self.state.params.scenario),
            _ => Err(SlaveError::WrongType {
                vr,
                wanted: "String",
            }),
        }
    }

    fn has_variable(&self, vr: u32) -> bool {
        self.decode(vr).is_ok()
    }

    fn do_step(&mut self, current_s: f64, step_s: f64) -> Result<(), SlaveError> {
        check(Call::DoStep, self.state.fmi_state)?;
        let inputs = self.state.inputs;
        // Step mode always has a plant (exit from initialization builds it); a state
        // without one cannot get here, but is refused rather than trusted.
        let Some(run) = self.state.run.as_mut() else {
            return Err(SlaveError::NotAllowed {
                call: Call::DoStep.name(),
                state: self.state.fmi_state,
            });
        };
        let tick_s = run.plant.tick_s();
        let n = step_ticks(step_s, tick_s)?;
        check_communication_point(current_s, run.plant.time_s(), run.plant.tick(), tick_s)?;
        for _ in 0..n {
            run.tick(&inputs);
        }
        Ok(())
    }

    fn get_state(&self) -> FmuState {
        FmuState::Plant(Box::new(self.state.clone()))
    }

    fn set_state(&mut self, state: &FmuState) -> Result<(), SlaveError> {
        match state {
            FmuState::Plant(s) => {
                self.state = (**s).clone();
                Ok(())
            }
            FmuState::Law(_) => Err(SlaveError::State("it is a law FMU's state")),
        }
    }

    fn serialize_state(&self, _state: &FmuState) -> Result<Vec<u8>, SlaveError> {
        Err(SlaveError::NotSupported(
            "serialising the plant's state (canSerializeFMUstate is false: the model crate \
             keeps the integrator's and the noise generator's internals private)",
        ))
    }

    fn deserialize_state(&self, _bytes: &[u8]) -> Result<FmuState, SlaveError> {
        Err(SlaveError::NotSupported(
            "deserialising a plant state (canSerializeFMUstate is false)",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::PLANT;

    fn slave() -> PlantSlave {
        PlantSlave::new(
            FmiVersion::V3,
            &embedded::vehicle(),
            &embedded::sensors_or_file(None).unwrap(),
        )
        .unwrap()
    }

    fn vr(kind: PlantVar, i: usize) -> u32 {
        PLANT.value_reference(kind, i)
    }

    fn initialized() -> PlantSlave {
        let mut s = slave();
        s.setup_experiment(0.0, None).unwrap();
        s.enter_initialization_mode().unwrap();
        s.exit_initialization_mode().unwrap();
        s
    }

    fn all_outputs(s: &mut PlantSlave) -> Vec<f64> {
        let vrs: Vec<u32> = PLANT
            .iter()
            .filter(|(k, _, _)| is_output(*k))
            .map(|(_, _, vr)| vr)
            .collect();
        let mut values = vec![0.0; vrs.len()];
        s.get_real(&vrs, &mut values).unwrap();
        values
    }

    #[test]
    fn a_step_of_a_fraction_of_a_tick_is_refused_and_changes_nothing() {
        let mut s = initialized();
        let e = s.do_step(0.0, 1.5e-3).unwrap_err();
        assert!(matches!(e, SlaveError::StepSize { .. }), "{e}");
        assert_eq!(s.time_s(), 0.0);
        s.do_step(0.0, 2e-3).unwrap();
        assert_eq!(s.time_s(), 2.0 * 1e-3);
    }

    #[test]
    fn a_step_from_another_time_is_refused() {
        let mut s = initialized();
        s.do_step(0.0, 1e-3).unwrap();
        let e = s.do_step(0.0, 1e-3).unwrap_err();
        assert!(matches!(e, SlaveError::CommunicationPoint { .. }), "{e}");
        let e = s.do_step(0.002, 1e-3).unwrap_err();
        assert!(matches!(e, SlaveError::CommunicationPoint { .. }), "{e}");
        s.do_step(0.001, 1e-3).unwrap();
    }

    #[test]
    fn a_start_time_other_than_zero_and_a_stop_time_beyond_an_hour_are_refused() {
        let mut s = slave();
        assert!(matches!(
            s.setup_experiment(1.0, None),
            Err(SlaveError::Experiment {
                what: "startTime",
                ..
            })
        ));
        assert!(matches!(
            s.setup_experiment(0.0, Some(7200.0)),
            Err(SlaveError::Experiment {
                what: "stopTime",
                ..
            })
        ));
        s.setup_experiment(0.0, Some(3.0)).unwrap();
    }

    #[test]
    fn bad_parameters_are_refused_at_exit_naming_the_parameter() {
        for (set, name) in [
            (
                Box::new(|s: &mut PlantSlave| {
                    s.set_string(&[vr(PlantVar::Scenario, 0)], &["/etc/passwd"])
                }) as Box<dyn Fn(&mut PlantSlave) -> Result<(), SlaveError>>,
                "scenario",
            ),
            (
                Box::new(|s: &mut PlantSlave| s.set_real(&[vr(PlantVar::Speed, 0)], &[0.0])),
                "speed_m_s",
            ),
            (
                Box::new(|s: &mut PlantSlave| s.set_real(&[vr(PlantVar::Speed, 0)], &[f64::NAN])),
                "speed_m_s",
            ),
            (
                Box::new(|s: &mut PlantSlave| s.set_integer(&[vr(PlantVar::Seed, 0)], &[-1])),
                "seed",
            ),
        ] {
            let mut s = slave();
            s.enter_initialization_mode().unwrap();
            set(&mut s).unwrap();
            match s.exit_initialization_mode() {
                Err(SlaveError::Parameter { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name}: {other:?}"),
            }
            assert_eq!(s.fmi_state(), FmiState::InitializationMode);
        }
    }

    #[test]
    fn parameters_cannot_change_after_initialization_and_outputs_never() {
        let mut s = initialized();
        assert!(matches!(
            s.set_real(&[vr(PlantVar::Speed, 0)], &[10.0]),
            Err(SlaveError::NotAllowed { .. })
        ));
        assert!(matches!(
            s.set_real(&[vr(PlantVar::BodyAcceleration, 0)], &[1.0]),
            Err(SlaveError::NotSettable { .. })
        ));
        assert!(matches!(
            s.set_real(&[vr(PlantVar::Seed, 0)], &[1.0]),
            Err(SlaveError::WrongType { .. })
        ));
        // A refused batch sets nothing, not even its valid part.
        let c = vr(PlantVar::Current, 0);
        assert!(s
            .set_real(&[c, vr(PlantVar::RoadHeight, 0)], &[1.0, 1.0])
            .is_err());
        let mut v = [9.0];
        s.get_real(&[c], &mut v).unwrap();
        assert_eq!(v[0], 0.0);
    }

    #[test]
    fn time_is_a_variable_in_fmi3_only() {
        let mut three = initialized();
        let mut t = [1.0];
        three.get_real(&[0], &mut t).unwrap();
        assert_eq!(t[0], 0.0);
        let mut two = PlantSlave::new(
            FmiVersion::V2,
            &embedded::vehicle(),
            &embedded::sensors_or_file(None).unwrap(),
        )
        .unwrap();
        two.enter_initialization_mode().unwrap();
        assert!(matches!(
            two.get_real(&[0], &mut t),
            Err(SlaveError::UnknownValueReference { vr: 0 })
        ));
    }

    #[test]
    fn saved_state_continues_identically() {
        let mut s = initialized();
        let c: Vec<u32> = (0..4).map(|d| vr(PlantVar::Current, d)).collect();
        for k in 0..600 {
            s.set_real(&c, &[0.3, 0.6, 0.9, 1.2]).unwrap();
            s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        }
        let saved = s.get_state();
        let run = |s: &mut PlantSlave| {
            let mut trace = Vec::new();
            for k in 600..700 {
                s.set_real(&c, &[(k % 7) as f64 * 0.25; 4]).unwrap();
                trace.push(all_outputs(s));
                s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
            }
            trace.push(all_outputs(s));
            trace
        };
        let first = run(&mut s);
        s.set_state(&saved).unwrap();
        let again = run(&mut s);
        assert_eq!(first, again);
        // And a fresh instance is not disturbed by the other's history.
        assert!(s.serialize_state(&saved).is_err());
    }

    #[test]
    fn reset_returns_to_the_start_values() {
        let mut s = initialized();
        s.do_step(0.0, 5e-3).unwrap();
        s.reset();
        assert_eq!(s.fmi_state(), FmiState::Instantiated);
        s.enter_initialization_mode().unwrap();
        s.exit_initialization_mode().unwrap();
        assert_eq!(s.time_s(), 0.0);
        let mut fresh = initialized();
        assert_eq!(all_outputs(&mut s), all_outputs(&mut fresh));
    }

    /// The outputs that ModelStructure declares independent of the inputs do not move when
    /// the inputs do; those it declares dependent do.
    #[test]
    fn declared_dependencies_are_the_real_ones() {
        let table = crate::variables::VariableTable::plant(&embedded::vehicle());
        let mut s = initialized();
        let c: Vec<u32> = (0..4).map(|d| vr(PlantVar::Current, d)).collect();
        for k in 0..700 {
            s.do_step(k as f64 * 1e-3, 1e-3).unwrap(); // over the bump: everything moves
        }
        let outputs: Vec<_> = table
            .variables
            .iter()
            .filter(|v| v.causality == crate::variables::Causality::Output)
            .collect();
        let read = |s: &mut PlantSlave| -> Vec<f64> {
            let vrs: Vec<u32> = outputs.iter().map(|v| v.value_reference).collect();
            let mut values = vec![0.0; vrs.len()];
            s.get_real(&vrs, &mut values).unwrap();
            values
        };
        for (d, &current) in c.iter().enumerate() {
            let before_state = s.get_state();
            let before = read(&mut s);
            s.set_real(&[current], &[1.7]).unwrap();
            let after = read(&mut s);
            for (v, (b, a)) in outputs.iter().zip(before.iter().zip(&after)) {
                let declared = v.direct_inputs.contains(&current);
                // Sensors were sampled by the first read: they keep their values.
                let sampled = v.name.starts_with("imu_") || v.name.starts_with("deflection_sensor");
                if declared && !sampled {
                    assert_ne!(a, b, "{} should depend on damper {d}", v.name);
                } else {
                    assert_eq!(a, b, "{} should not depend on damper {d}", v.name);
                }
            }
            s.set_state(&before_state).unwrap();
        }
    }
}
