//! `skyloop sim`: one scenario, one law, in process. Prints a summary; with `--out` writes
//! the time series (CSV), the summary (JSON) and a plot (SVG); with `--digest` prints the
//! trajectory digest that process-level runs are compared against; with `--json` prints
//! the summary's JSON document on standard output (and the human text on stderr).

use crate::args::SimArgs;
use crate::observing::{fail_on_fault, law_of, ObserverSetup};
use crate::output::{ensure_dir, print_document, say, write_atomically, write_json};
use anyhow::{bail, Context, Result};
use skyloop_benchmarks::{sim_summary_json, sim_summary_text, sim_timeseries_csv};
use skyloop_model::checks::check_simulation;
use skyloop_model::command_policy::CommandPolicy;
use skyloop_model::laws::ControlLaw;
use skyloop_model::sim::Misses;
use skyloop_model::VehicleModel;
use skyloop_plots::figures;
use skyloop_shared_types::config::{embedded, Loaded, RoadConfig, ScenarioConfig};

/// Runs `skyloop sim`.
pub fn run(model: &VehicleModel, args: &SimArgs) -> Result<()> {
    let scenario = scenario_from_args(args)?;
    let mut law = law_of(&args.run, model)?;
    let sensors = embedded::sensors_loaded(args.run.observer.sensors.as_deref())?;
    check_simulation(model, &scenario, Some(&sensors))?;
    let mut observer_args = args.run.observer.clone();
    if let (Some(path), None) = (&args.misses_from, observer_args.observer) {
        // Replay with the observer the run had.
        observer_args.observer = skyloop_instance::observer_of(&read_run_json(path)?)?;
    }
    let setup = ObserverSetup::from_args(&observer_args)?;
    let out = match &args.misses_from {
        None => setup.simulate(model, &scenario, &mut law, None, |_, _| {})?,
        Some(path) => {
            let (ticks, limit, safe) = read_misses(path)?;
            let misses = Misses {
                ticks: &ticks,
                policy: CommandPolicy::new(limit, safe),
            };
            say!(
                "replaying {} missed commands from {}",
                ticks.len(),
                path.display()
            )?;
            setup.simulate(model, &scenario, &mut law, Some(misses), |_, _| {})?
        }
    };
    let law_name = law.name().to_string();
    let summary = sim_summary_json(model, &scenario, &law_name, &out);
    say!("{}", sim_summary_text(model, &scenario, &law_name, &out))?;
    if args.digest {
        say!("digest {}", out.digest_hex)?;
    }
    if let Some(dir) = &args.out {
        ensure_dir(dir)?;
        write_atomically(
            &dir.join("timeseries.csv"),
            sim_timeseries_csv(&out).as_bytes(),
        )?;
        write_json(&dir.join("summary.json"), &summary)?;
        figures::time_response(&dir.join("plot.svg"), &scenario, &[(&law_name, &out)])?;
        say!(
            "wrote {}/timeseries.csv, summary.json, plot.svg",
            dir.display()
        )?;
    }
    if args.json {
        print_document(&summary)?;
    }
    fail_on_fault(&law)
}

/// A loop run's run.json.
fn read_run_json(path: &std::path::Path) -> Result<serde_json::Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
}

/// The missed ticks, miss limit and safe current recorded in a loop run's run.json.
fn read_misses(path: &std::path::Path) -> Result<(Vec<u64>, u32, f64)> {
    Ok(skyloop_instance::misses_of(&read_run_json(path)?, path)?)
}

/// The scenario with the command line's overrides applied and checked on its own. The
/// command line has been checked already: the values' ranges by clap, and that the
/// scenario has a speed, a frequency or a seed where one is given by `crate::usage`.
fn scenario_from_args(args: &SimArgs) -> Result<Loaded<ScenarioConfig>> {
    let mut scenario = embedded::scenario_loaded(&args.run.scenario)?;
    scenario
        .apply_overrides(args.run.speed, args.run.duration)
        .map_err(anyhow::Error::msg)?;
    match (&mut scenario.road, args.frequency, args.seed) {
        (RoadConfig::Sine(s), Some(f), None) => s.frequency_hz = f,
        (RoadConfig::Iso8608(r), None, Some(seed)) => r.seed = seed,
        (_, None, None) => {}
        _ => bail!("--frequency needs a sine scenario and --seed an iso8608 one"),
    }
    Ok(scenario)
}
