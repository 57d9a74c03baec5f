//! `skyloop bench observer`: the cost of one observer step (prediction, update, checks)
//! for each estimator, on the measurements of a real closed-loop run (ISO 8608 class C
//! and the bump, recorded once in process). Prints p50, p99, p99.9 and max per variant
//! and the ratio of p99 to the aims (EKF ≤ 40 µs, issue 16; fixed gain ≤ 10 µs). Asserts
//! nothing: these machines are shared and noisy.

use crate::args::BenchObserverArgs;
use crate::observing::ObserverSetup;
use crate::output::say;
use anyhow::{Context, Result};
use skyloop_model::VehicleModel;
use skyloop_observer::recorded::{closed_loop_measurements, percentile_us};
use skyloop_observer::Estimator;
use skyloop_runtime::clock::now_ns;
use skyloop_shared_types::config::{embedded, ObserverKind};
use skyloop_shared_types::messages::Measurement;

/// The measurements of `scenario` run under skyhook-nonlinear fed by the EKF.
fn record(
    model: &VehicleModel,
    setup: &ObserverSetup,
    scenario: &str,
    seconds: f64,
) -> Result<Vec<Measurement>> {
    let mut s = embedded::scenario_loaded(scenario)?;
    s.duration_s = seconds;
    skyloop_model::checks::check_scenario(model, &s, None)?;
    let mut sensors =
        skyloop_model::sensors::Sensors::new(&setup.sensors, model).map_err(anyhow::Error::msg)?;
    let estimator = Estimator::new(model, &setup.sensors, &setup.observer)?;
    Ok(closed_loop_measurements(model, &s, &mut sensors, estimator))
}

/// Runs `skyloop bench observer`.
pub fn run(model: &VehicleModel, args: &BenchObserverArgs) -> Result<()> {
    super::bench::pin_benchmark(args.cpu)?;
    let mut setup = ObserverSetup::from_args(&args.observer)?;
    setup.observer.kind = ObserverKind::Ekf;
    say!(
        "observer step cost on recorded closed-loop measurements ({} s per scenario)",
        args.seconds
    )?;
    say!(
        "{:<10} {:<6} {:>8} {:>9} {:>9} {:>10} {:>9} {:>8} {:>12}",
        "scenario",
        "kind",
        "steps",
        "p50 µs",
        "p99 µs",
        "p99.9 µs",
        "max µs",
        "aim µs",
        "p99 / aim"
    )?;
    for scenario in ["iso8608", "bump"] {
        let stream = record(model, &setup, scenario, args.seconds)
            .with_context(|| format!("cannot record the {scenario} measurements"))?;
        for (kind, aim_us) in [
            (ObserverKind::Ekf, 40.0),
            (ObserverKind::Fixed, 10.0),
            (ObserverKind::Truth, f64::NAN),
        ] {
            let mut config = setup.observer.clone();
            config.kind = kind;
            let mut estimator = Estimator::new(model, &setup.sensors, &config)?;
            let mut ns = Vec::with_capacity(stream.len());
            let mut sink = 0.0;
            for m in &stream {
                let t0 = now_ns();
                let out = estimator.step(m);
                let t1 = now_ns();
                sink += out.state.velocity[0];
                ns.push(t1 - t0);
            }
            std::hint::black_box(sink);
            ns.sort_unstable();
            let p99 = percentile_us(&ns, 0.99);
            say!(
                "{:<10} {:<6} {:>8} {:>9.2} {:>9.2} {:>10.2} {:>9.1} {:>8} {:>12}",
                scenario,
                kind.name(),
                ns.len(),
                percentile_us(&ns, 0.5),
                p99,
                percentile_us(&ns, 0.999),
                *ns.last().unwrap_or(&0) as f64 / 1e3,
                if aim_us.is_nan() {
                    "-".to_string()
                } else {
                    format!("{aim_us:.0}")
                },
                if aim_us.is_nan() {
                    "-".to_string()
                } else {
                    format!("{:.2}", p99 / aim_us)
                },
            )?;
        }
    }
    Ok(())
}
