//! `skyloop demo`: the drives and laws of [`skyloop_instance::demo`], each run for real in
//! the three-process loop at 1 kHz ([`super::run::run_instance`]), replayed in process with
//! the loop's own missed commands ([`ObserverSetup::simulate`]; the digests are checked,
//! so the plot is the loop's trajectory, bit for bit), one SVG per drive
//! ([`figures::time_response`]), and `report.md`, also printed.

use super::run::run_instance;
use crate::args::DemoArgs;
use crate::observing::ObserverSetup;
use crate::output::{ensure_dir, say, say_raw, write_atomically};
use anyhow::{bail, Result};
use serde_json::Value;
use skyloop_instance::demo::{self, DemoOptions, DemoRun};
use skyloop_instance::misses_of;
use skyloop_model::command_policy::CommandPolicy;
use skyloop_model::sim::Misses;
use skyloop_model::{LawParams, RunOutput, VehicleModel};
use skyloop_plots::figures;
use std::path::Path;

/// Runs `skyloop demo`.
pub fn run(vehicle_config: Option<&Path>, args: &DemoArgs) -> Result<()> {
    let model = VehicleModel::load(vehicle_config)?;
    ensure_dir(&args.out)?;
    let options = DemoOptions {
        vehicle_config: vehicle_config.map(Path::to_path_buf),
        out: args.out.clone(),
        loop_config: args.loop_config.clone(),
        instance: args.instance.clone(),
        max_miss_ratio: args.max_miss_ratio,
    };
    // Runs that missed more ticks than loop.ron's `max_miss_ratio`: the report is still
    // written (its trajectories replay the loop's misses exactly), then the demo fails.
    let mut failures: Vec<String> = Vec::new();
    let mut report = String::new();
    let mut all_runs: Vec<(String, Value)> = Vec::new();
    let mut figures_written = Vec::new();
    for drive in &demo::drives(args.speed) {
        let scenario = drive.scenario_config()?;
        let mut runs: Vec<DemoRun> = Vec::new();
        for law in demo::LAWS {
            say!(
                "demo: {}, {law}, three-process loop at 1 kHz …",
                drive.title
            )?;
            let run_options = drive.run_options(law, &options);
            let run = run_instance(&run_options)?;
            if let Some(reason) = &run.failure {
                failures.push(format!("{}, {law}: {reason}", drive.title));
            }
            let run = run.json;
            let (ticks, limit, safe) = misses_of(&run, &run_options.run_json_path())?;
            let mut replayed_law = law.instantiate(&LawParams::from_model(&model));
            let replay = ObserverSetup::from_args(&Default::default())?.simulate(
                &model,
                &scenario,
                replayed_law.as_mut(),
                Some(Misses {
                    ticks: &ticks,
                    policy: CommandPolicy::new(limit, safe),
                }),
                |_, _| {},
            )?;
            drive.check_replay(law, &run, &replay)?;
            all_runs.push((drive.run_name(law), run.clone()));
            runs.push(DemoRun { law, run, replay });
        }
        let svg = drive.figure_name();
        let plotted: Vec<(&str, &RunOutput)> =
            runs.iter().map(|r| (r.law.name(), &r.replay)).collect();
        figures::time_response(&args.out.join(&svg), &scenario, &plotted)?;
        report.push_str(&demo::drive_markdown(&drive.title, &svg, &runs));
        figures_written.push(svg);
    }
    let report = demo::report_markdown(&report, &all_runs);
    write_atomically(&args.out.join("report.md"), report.as_bytes())?;
    say_raw!("{report}")?;
    say!(
        "wrote {}/report.md and {}",
        args.out.display(),
        figures_written.join(", ")
    )?;
    if !failures.is_empty() {
        bail!("{}", failures.join("; "));
    }
    Ok(())
}
