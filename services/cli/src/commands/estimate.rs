//! `skyloop estimate`: the loop with realistic sensors and the chosen observer, in process
//! (the same code as the services, bit for bit the lockstep run), scored against the
//! truth ([`skyloop_benchmarks::EstimateScore`]): RMSE of the law's inputs, NIS,
//! closed-loop metrics → `DIR/estimate.json`, and `DIR/estimate.csv` and
//! `DIR/estimate.svg` with the estimated and true signals over each other.

use crate::args::EstimateArgs;
use crate::observing::{fail_on_fault, law_of, ObserverSetup};
use crate::output::{ensure_dir, print_document, say, write_atomically, write_json};
use anyhow::Result;
use skyloop_benchmarks::{EstimateRun, EstimateScore};
use skyloop_model::checks::check_simulation;
use skyloop_model::laws::ControlLaw;
use skyloop_model::VehicleModel;
use skyloop_shared_types::config::embedded;

/// Runs `skyloop estimate`; returns the written estimate.json value (printed as well
/// with `--json`).
pub fn run(model: &VehicleModel, args: &EstimateArgs) -> Result<serde_json::Value> {
    let mut scenario = embedded::scenario_loaded(&args.run.scenario)?;
    scenario
        .apply_overrides(args.run.speed, args.run.duration)
        .map_err(anyhow::Error::msg)?;
    let mut law = law_of(&args.run, model)?;
    let sensors = embedded::sensors_loaded(args.run.observer.sensors.as_deref())?;
    check_simulation(model, &scenario, Some(&sensors))?;
    let mut setup = ObserverSetup::from_args(&args.run.observer)?;
    if let Some(seed) = args.sensor_seed {
        setup.sensors.seed = seed;
    }
    let mut score = EstimateScore::new(model, args.out.is_some());
    let out = setup.simulate(model, &scenario, &mut law, None, |s, e| score.push(s, e))?;
    let scored = score.finish();
    let kind = setup.observer.kind.name();
    let value = scored.json(&EstimateRun {
        scenario: &scenario.name,
        law: law.name(),
        observer: kind,
        speed_m_s: args.run.speed,
        duration_s: scenario.duration_s,
        sensor_seed: setup.sensors.seed,
        out: &out,
    })?;
    say!("{}", scored.summary_text(&scenario.name, law.name(), kind))?;
    if args.json {
        print_document(&value)?;
    }
    if let Some(dir) = &args.out {
        ensure_dir(dir)?;
        write_json(&dir.join("estimate.json"), &value)?;
        write_atomically(&dir.join("estimate.csv"), scored.csv.as_bytes())?;
        scored.write_figure(
            &dir.join("estimate.svg"),
            &format!("{} — {} fed by {kind}", scenario.name, law.name()),
            kind,
        )?;
        say!(
            "wrote {}/estimate.json, estimate.csv and estimate.svg",
            dir.display()
        )?;
    }
    fail_on_fault(&law)?;
    Ok(value)
}
