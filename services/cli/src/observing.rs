//! The sensors and observer of an in-process run, from the command line's
//! [`ObserverArgs`], and the in-process simulation with them: the same code the plant
//! and observer services run, so that an in-process run and a lockstep run agree bit for
//! bit. Every in-process run of `sim`, `estimate` and `demo` goes through
//! [`ObserverSetup::simulate`], which shows its progress on a terminal
//! ([`crate::progress`]).

use crate::args::{ObserverArgs, ScenarioArgs};
use crate::progress::RunProgress;
use anyhow::{Context, Result};
use skyloop_controller::in_process::{InProcessFault, InProcessLaw};
use skyloop_model::laws::ControlLaw;
use skyloop_model::sensors::Sensors;
use skyloop_model::sim::{simulate_with_law, Misses};
use skyloop_model::{RunOutput, TickSample, VehicleModel};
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

    /// Simulates `scenario` under `law` (as created: it is stepped from tick 0) with these
    /// sensors and this observer.
    pub fn simulate(
        &self,
        model: &VehicleModel,
        scenario: &ScenarioConfig,
        law: &mut dyn ControlLaw,
        misses: Option<Misses<'_>>,
        mut on_tick: impl FnMut(&TickSample, &Estimate),
    ) -> Result<RunOutput> {
        let ticks = skyloop_model::sim::tick_count(scenario.duration_s, model.config.tick_period_s);
        let mut progress = RunProgress::new(ticks, &scenario.name);
        let mut sensors = Sensors::new(&self.sensors, model).map_err(anyhow::Error::msg)?;
        let mut estimator = Estimator::new(model, &self.sensors, &self.observer)
            .context("cannot set up the observer")?;
        Ok(simulate_with_law(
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

/// The law of an in-process run: `--law` (default skyhook-nonlinear) with `--law-params`;
/// after a fault of a file law the run goes on at loop.ron's safe current.
pub fn law_of(args: &ScenarioArgs, model: &VehicleModel) -> Result<InProcessLaw> {
    let spec = args.law_or_default();
    let (params, origin) = match &args.law_params {
        None => (String::new(), String::new()),
        Some(path) => (
            std::fs::read_to_string(path).with_context(|| {
                format!("cannot read the law's parameter file {}", path.display())
            })?,
            path.display().to_string(),
        ),
    };
    let safe_current_a = embedded::loop_or_file(None)?.safe_current_a;
    InProcessLaw::open(
        &spec,
        &model.config,
        model,
        &params,
        &origin,
        safe_current_a,
    )
    .with_context(|| format!("control law `{spec}` refused"))
}

/// A run whose file law faulted is not that law's run: the error says when and why (the
/// outputs are written before it).
pub fn fail_on_fault(law: &InProcessLaw) -> Result<()> {
    match law.fault() {
        None => Ok(()),
        Some(InProcessFault { tick, fault }) => anyhow::bail!(
            "the law `{}` faulted at tick {tick} ({}: {fault}); from that tick on the run \
             went on at the safe current, so it is not the law's run",
            law.name(),
            fault.kind()
        ),
    }
}
