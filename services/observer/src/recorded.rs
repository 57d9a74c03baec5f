//! Closed-loop measurements recorded in process, so that the observer's step can be
//! timed on a real stream rather than on synthetic input: a scenario run under
//! skyhook-nonlinear fed by the given estimator, every measurement kept. `skyloop bench
//! observer` and this crate's `ekf_step` bench both record through here.

use crate::Estimator;
use skyloop_model::sensors::Sensors;
use skyloop_model::sim::{simulate_observed, Observe};
use skyloop_model::{LawKind, VehicleModel};
use skyloop_shared_types::config::ScenarioConfig;
use skyloop_shared_types::messages::{Estimate, Measurement};

/// Keeps every measurement it is shown and passes it on to the estimator.
struct Recorder<'a> {
    inner: Estimator,
    measurements: &'a mut Vec<Measurement>,
}

impl Observe for Recorder<'_> {
    fn observe(&mut self, m: &Measurement) -> Estimate {
        self.measurements.push(*m);
        self.inner.estimate(m, 0)
    }
}

/// The measurements of `scenario` (as configured, its duration included) run under
/// skyhook-nonlinear, the law reading `estimator`'s estimates of `sensors`' readings.
pub fn closed_loop_measurements(
    model: &VehicleModel,
    scenario: &ScenarioConfig,
    sensors: &mut Sensors,
    estimator: Estimator,
) -> Vec<Measurement> {
    let mut recorded = Vec::new();
    let mut recorder = Recorder {
        inner: estimator,
        measurements: &mut recorded,
    };
    simulate_observed(
        model,
        scenario,
        LawKind::SkyhookNonlinear,
        Some(sensors),
        &mut recorder,
        None,
        |_, _| {},
    );
    recorded
}

/// The `q` quantile (0–1, nearest rank) of durations in ns sorted ascending, in µs.
pub fn percentile_us(sorted_ns: &[u64], q: f64) -> f64 {
    sorted_ns[((sorted_ns.len() - 1) as f64 * q).round() as usize] as f64 / 1e3
}

#[cfg(test)]
mod tests {
    use super::percentile_us;

    #[test]
    fn percentiles_are_nearest_ranks_in_microseconds() {
        let ns: Vec<u64> = (1..=100).map(|i| i * 1000).collect();
        assert_eq!(percentile_us(&ns, 0.0), 1.0);
        assert_eq!(percentile_us(&ns, 0.5), 51.0);
        assert_eq!(percentile_us(&ns, 0.99), 99.0);
        assert_eq!(percentile_us(&ns, 1.0), 100.0);
    }
}
