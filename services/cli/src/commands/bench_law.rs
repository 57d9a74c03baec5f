//! `skyloop bench law`: glue over [`skyloop_benchmarks::LawCostBench`] — the step cost of
//! laws as the controller pays it, side by side and in turns, on the estimates of a
//! closed-loop iso8608 run; without `--law`, skyhook-nonlinear as its plugin and as FMI
//! 2.0 and 3.0 FMUs, and the passive law as an FMU. Asserts nothing.

use super::bench::pin_benchmark;
use crate::args::BenchLawArgs;
use crate::output::say;
use anyhow::{Context, Result};
use skyloop_benchmarks::{law_cost_report, LawCostBench, LawCostOptions};
use skyloop_model::VehicleModel;

/// Runs `skyloop bench law`.
pub fn run(model: &VehicleModel, args: &BenchLawArgs) -> Result<()> {
    pin_benchmark(args.cpu)?;
    let exe = std::env::current_exe().context("cannot locate the skyloop executable")?;
    let exe_dir = exe.parent().context("the executable has no directory")?;
    let bench = LawCostBench::new(
        model,
        &LawCostOptions {
            laws: args.laws.clone(),
            seconds: args.seconds,
            rounds: args.rounds,
            exe_dir: exe_dir.to_path_buf(),
        },
    )?;
    say!("{}", bench.header())?;
    let costs = bench.measure()?;
    for line in law_cost_report(&costs) {
        say!("{line}")?;
    }
    Ok(())
}
