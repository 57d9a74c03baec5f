//! `skyloop bench observer`: glue over `skyloop_benchmarks`' observer step cost — each
//! estimator on the recorded measurements of a closed-loop run (iso8608, the bump), p50,
//! p99, p99.9 and max against the aims. Asserts nothing.

use crate::args::BenchObserverArgs;
use crate::observing::ObserverSetup;
use crate::output::say;
use anyhow::Result;
use skyloop_benchmarks::{
    measure_observer_cost, observer_cost_header, record_measurements, OBSERVER_COST_KINDS,
    OBSERVER_COST_SCENARIOS,
};
use skyloop_model::VehicleModel;

/// Runs `skyloop bench observer`.
pub fn run(model: &VehicleModel, args: &BenchObserverArgs) -> Result<()> {
    super::bench::pin_benchmark(args.cpu)?;
    let setup = ObserverSetup::from_args(&args.observer)?;
    // Every scenario's recording and every estimator's cost on it: the same configurations.
    let (sensors, observer) = (&setup.sensors, &setup.observer);
    say!("{}", observer_cost_header(args.seconds))?;
    for scenario in OBSERVER_COST_SCENARIOS {
        let stream = record_measurements(model, sensors, observer, scenario, args.seconds)?;
        for kind in OBSERVER_COST_KINDS {
            let row = measure_observer_cost(model, sensors, observer, kind, scenario, &stream)?;
            say!("{}", row.text())?;
        }
    }
    Ok(())
}
