//! Shared set-up of the observer's accuracy tests: one closed-loop run in process with
//! the plant's sensors, an estimator and a law, scored against the truth.

use skyloop_model::metrics::RunMetrics;
use skyloop_model::sensors::Sensors;
use skyloop_model::sim::simulate_observed;
use skyloop_model::{LawKind, VehicleModel};
use skyloop_observer::accuracy::{AccuracyAccumulator, AccuracyReport};
use skyloop_observer::Estimator;
use skyloop_shared_types::config::{embedded, ObserverConfig, ObserverKind, SensorConfig};
use skyloop_shared_types::messages::Estimate;

/// What one run gives.
pub struct Scored {
    pub accuracy: AccuracyReport,
    pub metrics: RunMetrics,
    pub estimates: Vec<Estimate>,
}

/// The embedded configurations with `kind` as the estimator.
pub fn configs(kind: ObserverKind) -> (SensorConfig, ObserverConfig) {
    let sensors = embedded::sensors_or_file(None).unwrap();
    let mut observer = embedded::observer_or_file(None).unwrap();
    observer.kind = kind;
    (sensors, observer)
}

/// `scenario` at `speed_m_s` (None: the scenario's), for `duration_s` (None: the
/// scenario's), under `law` fed by the estimator of `observer`.
pub fn run(
    scenario: &str,
    speed_m_s: Option<f64>,
    duration_s: Option<f64>,
    law: LawKind,
    sensors: &SensorConfig,
    observer: &ObserverConfig,
) -> Scored {
    run_believing(
        scenario, speed_m_s, duration_s, law, sensors, sensors, observer,
    )
}

/// [`run`] with the observer told `believed` about the sensors instead of the truth.
pub fn run_believing(
    scenario: &str,
    speed_m_s: Option<f64>,
    duration_s: Option<f64>,
    law: LawKind,
    sensors: &SensorConfig,
    believed: &SensorConfig,
    observer: &ObserverConfig,
) -> Scored {
    let model = VehicleModel::new(&embedded::vehicle()).unwrap();
    let mut scenario = embedded::scenario(scenario).unwrap();
    scenario.apply_overrides(speed_m_s, duration_s).unwrap();
    let mut plant_sensors = Sensors::new(sensors, &model).unwrap();
    let mut estimator = Estimator::new(&model, believed, observer).unwrap();
    let mut accuracy = AccuracyAccumulator::new(model.geometry, model.config.tick_period_s);
    let mut estimates = Vec::new();
    let out = simulate_observed(
        &model,
        &scenario,
        law,
        Some(&mut plant_sensors),
        &mut estimator,
        None,
        |s, e| {
            accuracy.push(&s.state, e);
            estimates.push(*e);
        },
    );
    Scored {
        accuracy: accuracy.finish(),
        metrics: out.metrics,
        estimates,
    }
}
