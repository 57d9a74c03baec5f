//! The sensors and observer of an in-process run, from the command line's
//! [`ObserverArgs`], and the in-process simulation with them: the same code the plant
//! and observer services run, so that an in-process run and a lockstep run agree bit for
//! bit. Every in-process run of `sim`, `estimate` and `demo` goes through
//! [`ObserverSetup::simulate`], which shows its progress on a terminal
//! ([`crate::progress`]).

use crate::args::ObserverArgs;
use crate::progress::RunProgress;
use anyhow::{Context, Result};
use skyloop_model::sensors::Sensors;
use skyloop_model::sim::{simulate_observed, Misses};
use skyloop_model::{LawKind, RunOutput, TickSample, VehicleModel};
use skyloop_observer::Estimator;
use skyloop_shared_types::config::{embedded, ObserverConfig, ScenarioConfig, SensorConfig};
use skyloop_shared_types::messages::Estimate;

/// The configurations an observed run uses.
#[derive(Debug, Clone)]
pub struct ObserverSetup {
    /// Sensors.
    pub sensors: SensorConfig,
    /// Observer (kind already overridden by `--observer`).
    pub observer: ObserverConfig,
}

impl ObserverSetup {
    /// From the command line.
    pub fn from_args(args: &ObserverArgs) -> Result<Self> {
        let sensors = embedded::sensors_or_file(args.sensors.as_deref())?;
        let mut observer = embedded::observer_or_file(args.observer_config.as_deref())?;
        if let Some(kind) = args.observer {
            observer.kind = kind;
        }
        Ok(Self { sensors, observer })
    }

    /// Simulates `scenario` under `law` with these sensors and this observer.
    pub fn simulate(
        &self,
        model: &VehicleModel,
        scenario: &ScenarioConfig,
        law: LawKind,
        misses: Option<Misses<'_>>,
        mut on_tick: impl FnMut(&TickSample, &Estimate),
    ) -> Result<RunOutput> {
        let ticks = skyloop_model::sim::tick_count(scenario.duration_s, model.config.tick_period_s);
        let mut progress = RunProgress::new(ticks, &scenario.name);
        let mut sensors = Sensors::new(&self.sensors, model).map_err(anyhow::Error::msg)?;
        let mut estimator = Estimator::new(model, &self.sensors, &self.observer)
            .context("cannot set up the observer")?;
        Ok(simulate_observed(
            model,
            scenario,
            law,
            Some(&mut sensors),
            &mut estimator,
            misses,
            |s, e| {
                progress.tick(s.tick + 1);
                on_tick(s, e);
            },
        ))
    }
}
