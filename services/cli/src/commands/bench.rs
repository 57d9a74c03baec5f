//! `skyloop bench sim` and `skyloop bench accuracy` (glue over
//! [`skyloop_benchmarks`]): how fast the plant and a law simulate on one core, and how
//! close the integrator settings come to a much finer solution of the same model. Each
//! row is printed as soon as it is measured; nothing is asserted.

use crate::args::{BenchAccuracyArgs, BenchSimArgs};
use crate::output::say;
use anyhow::Result;
use skyloop_benchmarks::{
    measure_sim_speed, pin_to_cpu, sim_speed_header, AccuracyBench, AccuracyOptions,
    SimSpeedOptions, ACCURACY_LAWS, SIM_SPEED_SCENARIOS,
};
use skyloop_model::VehicleModel;
use skyloop_shared_types::config::VehicleConfig;

/// Pins the benchmark's thread to `cpu`, if given, saying so (or that it could not).
pub fn pin_benchmark(cpu: Option<usize>) -> Result<()> {
    if let Some(cpu) = cpu {
        if pin_to_cpu(cpu) {
            say!("pinned to CPU {cpu}")?;
        } else {
            say!("warning: could not pin to CPU {cpu}; running unpinned")?;
        }
    }
    Ok(())
}

/// Runs `skyloop bench sim`.
pub fn run_sim(model: &VehicleModel, args: &BenchSimArgs) -> Result<()> {
    pin_benchmark(args.cpu)?;
    let options = SimSpeedOptions {
        law: args.law,
        seconds: args.seconds,
        repeats: args.repeats,
    };
    say!("{}", sim_speed_header(model, &options))?;
    for scenario in SIM_SPEED_SCENARIOS {
        say!("{}", measure_sim_speed(model, &options, scenario)?.text())?;
    }
    Ok(())
}

/// Runs `skyloop bench accuracy`.
pub fn run_accuracy(config: &VehicleConfig, args: &BenchAccuracyArgs) -> Result<()> {
    let bench = AccuracyBench::new(
        config,
        &AccuracyOptions {
            scenario: args.scenario.clone(),
            speed_m_s: args.speed,
            reference_substeps: args.reference_substeps,
        },
    )?;
    say!("{}", bench.header())?;
    for law in ACCURACY_LAWS {
        let reference = bench.reference(law);
        say!("{}", AccuracyBench::law_header(law, &reference))?;
        for setting in 0..bench.settings() {
            say!("{}", bench.measure(setting, law, &reference)?.text())?;
        }
    }
    Ok(())
}
