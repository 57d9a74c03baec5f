//! `skyloop bench observer`: the cost of one observer step (prediction, update, checks)
//! for each estimator, on the measurements of a real closed-loop run (ISO 8608 class C
//! and the bump, recorded once in process). Reports p50, p99, p99.9 and max per variant
//! and the ratio of p99 to the aims (EKF ≤ 40 µs, issue 16; fixed gain ≤ 10 µs). Asserts
//! nothing: these machines are shared and noisy.

use skyloop_model::VehicleModel;
use skyloop_observer::filter::ObserverError;
use skyloop_observer::recorded::{closed_loop_measurements, percentile_us};
use skyloop_observer::Estimator;
use skyloop_runtime::clock::now_ns;
use skyloop_shared_types::config::{
    embedded, ConfigError, ObserverConfig, ObserverKind, SensorConfig,
};
use skyloop_shared_types::messages::Measurement;

/// The scenarios recorded, in order.
pub const OBSERVER_COST_SCENARIOS: [&str; 2] = ["iso8608", "bump"];
/// The estimators measured on each, with their aim for p99 in µs (NaN: none).
pub const OBSERVER_COST_KINDS: [(ObserverKind, f64); 3] = [
    (ObserverKind::Ekf, 40.0),
    (ObserverKind::Fixed, 10.0),
    (ObserverKind::Truth, f64::NAN),
];

/// Why a scenario's measurements could not be recorded, or an estimator set up.
#[derive(Debug, thiserror::Error)]
pub enum ObserverCostError {
    /// The scenario could not be loaded or does not suit the vehicle.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The sensors could not be set up.
    #[error("{0}")]
    Sensors(String),
    /// An estimator could not be set up.
    #[error(transparent)]
    Observer(#[from] ObserverError),
    /// The measurements of a scenario could not be recorded.
    #[error("cannot record the {scenario} measurements")]
    Record {
        /// The scenario.
        scenario: String,
        /// Why.
        #[source]
        source: Box<ObserverCostError>,
    },
}

/// One estimator's step cost on one scenario's measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverCostRow {
    /// The scenario.
    pub scenario: String,
    /// The estimator.
    pub kind: ObserverKind,
    /// Steps timed.
    pub steps: usize,
    /// Median step, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Slowest step, µs.
    pub max_us: f64,
    /// The aim for p99, µs (NaN: none).
    pub aim_us: f64,
}

/// The lines above the rows: what is measured and the column names.
pub fn observer_cost_header(seconds: f64) -> String {
    format!(
        "observer step cost on recorded closed-loop measurements ({seconds} s per scenario)\n{:<10} {:<6} {:>8} {:>9} {:>9} {:>10} {:>9} {:>8} {:>12}",
        "scenario",
        "kind",
        "steps",
        "p50 µs",
        "p99 µs",
        "p99.9 µs",
        "max µs",
        "aim µs",
        "p99 / aim"
    )
}

/// The measurements of `scenario` (`seconds` long) run under skyhook-nonlinear fed by
/// the EKF of `observer` (whatever its kind).
pub fn record_measurements(
    model: &VehicleModel,
    sensors: &SensorConfig,
    observer: &ObserverConfig,
    scenario: &str,
    seconds: f64,
) -> Result<Vec<Measurement>, ObserverCostError> {
    let record = || -> Result<Vec<Measurement>, ObserverCostError> {
        let mut s = embedded::scenario_loaded(scenario)?;
        s.duration_s = seconds;
        skyloop_model::checks::check_scenario(model, &s, None)?;
        let mut noisy = skyloop_model::sensors::Sensors::new(sensors, model)
            .map_err(ObserverCostError::Sensors)?;
        let ekf = ObserverConfig {
            kind: ObserverKind::Ekf,
            ..observer.clone()
        };
        let estimator = Estimator::new(model, sensors, &ekf)?;
        Ok(closed_loop_measurements(model, &s, &mut noisy, estimator))
    };
    record().map_err(|source| ObserverCostError::Record {
        scenario: scenario.to_string(),
        source: Box::new(source),
    })
}

/// Times every step of an estimator of `kind` (otherwise `observer`) over `stream`.
pub fn measure_observer_cost(
    model: &VehicleModel,
    sensors: &SensorConfig,
    observer: &ObserverConfig,
    (kind, aim_us): (ObserverKind, f64),
    scenario: &str,
    stream: &[Measurement],
) -> Result<ObserverCostRow, ObserverCostError> {
    let config = ObserverConfig {
        kind,
        ..observer.clone()
    };
    let mut estimator = Estimator::new(model, sensors, &config)?;
    let mut ns = Vec::with_capacity(stream.len());
    let mut sink = 0.0;
    for m in stream {
        let t0 = now_ns();
        let out = estimator.step(m);
        let t1 = now_ns();
        sink += out.state.velocity[0];
        ns.push(t1 - t0);
    }
    std::hint::black_box(sink);
    ns.sort_unstable();
    Ok(ObserverCostRow {
        scenario: scenario.to_string(),
        kind,
        steps: ns.len(),
        p50_us: percentile_us(&ns, 0.5),
        p99_us: percentile_us(&ns, 0.99),
        p999_us: percentile_us(&ns, 0.999),
        max_us: *ns.last().unwrap_or(&0) as f64 / 1e3,
        aim_us,
    })
}

impl ObserverCostRow {
    /// The row as `skyloop bench observer` prints it, under [`observer_cost_header`].
    pub fn text(&self) -> String {
        let (aim, ratio) = if self.aim_us.is_nan() {
            ("-".to_string(), "-".to_string())
        } else {
            (
                format!("{:.0}", self.aim_us),
                format!("{:.2}", self.p99_us / self.aim_us),
            )
        };
        format!(
            "{:<10} {:<6} {:>8} {:>9.2} {:>9.2} {:>10.2} {:>9.1} {:>8} {:>12}",
            self.scenario,
            self.kind.name(),
            self.steps,
            self.p50_us,
            self.p99_us,
            self.p999_us,
            self.max_us,
            aim,
            ratio,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(aim_us: f64) -> ObserverCostRow {
        ObserverCostRow {
            scenario: "bump".to_string(),
            kind: ObserverKind::Ekf,
            steps: 1000,
            p50_us: 10.0,
            p99_us: 30.0,
            p999_us: 35.0,
            max_us: 50.0,
            aim_us,
        }
    }

    #[test]
    fn a_row_gives_the_ratio_to_its_aim_or_dashes_without_one() {
        assert!(
            row(40.0).text().ends_with("       40         0.75"),
            "{}",
            row(40.0).text()
        );
        let none = row(f64::NAN).text();
        assert!(none.ends_with("        -            -"), "{none}");
        assert!(none.starts_with("bump       ekf        1000"), "{none}");
    }
}
