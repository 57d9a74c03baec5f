//! `skyloop bench latency` (also the `skyloop-latency` binary): the command line mapped
//! into [`HarnessOptions`], the harness run ([`skyloop_latency::harness::measure`], which
//! says what it does on standard output), then latency.json, latency.svg (drawn here with
//! [`skyloop_plots`]) and the summary table. `bench hog` and `bench ipc-pong` are its helper
//! processes.
//!
//! Exit status: 0 every budget passed; 1 a budget failed; 2 the run itself failed.

use crate::args::LatencyArgs;
use crate::output::{say, write_json};
use anyhow::{Context, Result};
use skyloop_latency::harness::{self, figure, HarnessOptions, PercentilePanel};
use skyloop_plots::{write_svg, Panel, Scale, Series};
use std::path::Path;

/// How the harness ended, for the exit status.
#[derive(Debug, thiserror::Error)]
pub enum LatencyOutcome {
    /// A budget failed (exit 1).
    #[error("{0} budget(s) failed")]
    BudgetFailed(usize),
    /// The run itself failed (exit 2).
    #[error("the latency run failed: {0:#}")]
    RunFailed(anyhow::Error),
}

/// `skyloop bench hog`: spins on one CPU until killed (the harness's `--load`).
pub fn hog() -> Result<()> {
    harness::hog()
}

/// `skyloop bench ipc-pong`: the partner process of the IPC floor.
pub fn ipc_pong(instance: &str, cpu: Option<usize>, samples: u64, period_us: u64) -> Result<()> {
    Ok(harness::ipc_pong(instance, cpu, samples, period_us)?)
}

/// Runs `skyloop bench latency`.
pub fn run(vehicle_config: Option<&Path>, args: &LatencyArgs) -> Result<(), LatencyOutcome> {
    let failed = measure(vehicle_config, args).map_err(LatencyOutcome::RunFailed)?;
    if failed > 0 {
        return Err(LatencyOutcome::BudgetFailed(failed));
    }
    Ok(())
}

/// The harness's options from the command line.
fn options(vehicle_config: Option<&Path>, args: &LatencyArgs) -> Result<HarnessOptions> {
    Ok(HarnessOptions {
        vehicle_config: vehicle_config.map(Path::to_path_buf),
        helper_exe: std::env::current_exe().context("cannot locate the skyloop executable")?,
        duration_s: args.duration,
        out: args.out.clone(),
        loop_config: args.loop_config.clone(),
        budgets: args.budgets.clone(),
        instance: args.instance.clone(),
        scenario: args.scenario.clone(),
        plant_cpu: args.plant_cpu,
        observer_cpu: args.observer_cpu,
        controller_cpu: args.controller_cpu,
        fifo: args.fifo,
        no_mlock: args.no_mlock,
        release_spin_us: args.release_spin_us,
        poll_window_us: args.poll_window_us,
        poll_lead_us: args.poll_lead_us,
        load: args.load,
        floor_samples: args.floor_samples,
        floor_period_us: args.floor_period_us,
        inject_delay_us: args.inject_delay_us,
        inject_every: args.inject_every,
        swap_every_ms: args.swap_every_ms,
        swap_laws: args.swap_laws.clone(),
        record: args.record.clone(),
        record_encoding: args.record_encoding.encoding,
        no_stall_witness: args.no_stall_witness,
        stall_trigger_us: args.stall_trigger_us,
    })
}

/// The harness run and its outputs; how many budgets failed.
fn measure(vehicle_config: Option<&Path>, args: &LatencyArgs) -> Result<usize> {
    let options = options(vehicle_config, args)?;
    let mut stdout = std::io::stdout();
    let measured = harness::measure(&options, &mut stdout)?;
    write_json(&args.out.join("latency.json"), &measured.report)?;
    plot(&args.out.join("latency.svg"), &measured.figure())?;
    measured.write_summary(&mut stdout)?;
    say!(
        "wrote {}/latency.json, latency.svg and one .hgrm per stage",
        args.out.display()
    )?;
    Ok(measured.failed_budgets())
}

/// latency.svg from the harness's percentile panels (none: no figure).
fn plot(path: &Path, panels: &[PercentilePanel]) -> Result<()> {
    if panels.is_empty() {
        return Ok(());
    }
    let panels: Vec<Panel> = panels
        .iter()
        .map(|p| Panel {
            title: p.title.clone(),
            x_label: figure::X_LABEL.into(),
            y_label: figure::Y_LABEL.into(),
            x_scale: Scale::Log,
            series: p
                .curves
                .iter()
                .map(|c| Series {
                    label: c.label.clone(),
                    x: c.inverse_tail.clone(),
                    y: c.latency_us.clone(),
                })
                .collect(),
        })
        .collect();
    Ok(write_svg(path, figure::FIGURE_TITLE, &panels, 1)?)
}
