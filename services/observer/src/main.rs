//! `skyloop-observer`: turns Measurement{k} into Estimate{k} ([`skyloop_observer`]).
//! Event-driven: it blocks on the measurement event and never polls.
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up or transfer error.

use anyhow::Result;
use clap::Parser;
use skyloop_model::VehicleModel;
use skyloop_observer::{Estimator, ObserverLoop};
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::Topic;
use std::process::ExitCode;
use std::time::Duration;

/// Longest a wait blocks before the shutdown flag is checked again.
const WAIT: Duration = Duration::from_millis(100);

#[derive(Debug, Parser)]
#[command(
    name = "skyloop-observer",
    version,
    about = "skyloop state observer (extended or fixed-gain Kalman filter, or the true state)"
)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
}

fn main() -> ExitCode {
    skyloop_runtime::logging::init("skyloop-observer");
    exit_status(run(&Args::parse()))
}

fn run(args: &Args) -> Result<()> {
    let model = VehicleModel::load(args.service.config.as_deref())?;
    let sensors = embedded::sensors_or_file(args.service.sensors.as_deref())?;
    let mut config = embedded::observer_or_file(args.service.observer_config.as_deref())?;
    if let Some(kind) = args.service.observer {
        config.kind = kind;
    }
    // Before the real-time settings: the fixed gain's Riccati iteration runs here.
    let estimator = Estimator::new(&model, &sensors, &config)?;
    let ctx = ServiceContext::start(Role::Observer, &args.service)?;
    let (kind, riccati_iterations) = estimator.describe();
    tracing::info!(
        observer = kind.name(),
        ?riccati_iterations,
        "estimator ready"
    );
    let mut lp = ObserverLoop::new(
        ctx.ipc.receiver(Topic::Measurement)?,
        ctx.ipc.sender(Topic::Estimate)?,
        estimator,
    );
    while !ctx.shutdown.requested() {
        lp.input().wait(WAIT)?;
        lp.serve_pending()?;
    }
    tracing::info!(
        estimates = lp.handled,
        bad_measurements = lp.bad_inputs,
        covariance_resets = lp.resets,
        "stopped"
    );
    Ok(())
}
