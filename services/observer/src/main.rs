//! `skyloop-observer`: turns Measurement{k} into Estimate{k} ([`skyloop_observer`]).
//! Event-driven: it blocks on the measurement event and never polls. Under systemd it
//! notifies `READY=1` once its ports are up, `STATUS=` every second and `WATCHDOG=1` while
//! its loop turns ([`skyloop_runtime::notify`]). A measurement from a publisher other than
//! the plant is dropped, counted and logged once; `--summary FILE` keeps the counters.
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up or transfer error.

use anyhow::{Context, Result};
use clap::Parser;
use skyloop_model::checks::{check_loop_setup, LoopSetup};
use skyloop_model::VehicleModel;
use skyloop_observer::{Estimator, ObserverLoop};
use skyloop_runtime::live::{ForeignWatch, LiveCounters};
use skyloop_runtime::notify::Supervision;
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::Topic;
use std::process::ExitCode;
use std::sync::Arc;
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
    let vehicle = embedded::vehicle_loaded(args.service.config.as_deref())?;
    let sensors = embedded::sensors_loaded(args.service.sensors.as_deref())?;
    let mut config = embedded::observer_loaded(args.service.observer_config.as_deref())?;
    if let Some(kind) = args.service.observer {
        config.kind = kind;
    }
    check_loop_setup(&LoopSetup {
        vehicle: &vehicle,
        loop_config: Some(&embedded::loop_loaded(args.service.loop_config.as_deref())?),
        scenario: None,
        sensors: Some(&sensors),
        observer: Some(&config),
        road: None,
        real_time: false,
    })?;
    let model = VehicleModel::from_loaded(&vehicle)?;
    // Before the real-time settings: the fixed gain's Riccati iteration runs here.
    let estimator = Estimator::new(&model, &sensors, &config)?;
    let mut ctx = ServiceContext::start(Role::Observer, &args.service)?;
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
    ctx.startup_finished();
    // The loop beats the heartbeat (at least every WAIT, also when idle) and stores its
    // counters; the supervision thread sends WATCHDOG=1 (on progress) and STATUS= under
    // systemd, and logs foreign measurements once.
    let live = Arc::new(LiveCounters::new(&COUNTERS));
    let supervision = {
        let live = Arc::clone(&live);
        let mut foreign = ForeignWatch::new(ctx.ipc.names().data(Topic::Measurement));
        Supervision::start(move || {
            foreign.check(live.load(FOREIGN));
            live.line()
        })
        .context("cannot start the supervision thread")?
    };
    let heartbeat = supervision.heartbeat().clone();
    supervision.ready();
    while !ctx.shutdown.requested() {
        lp.input().wait(WAIT)?;
        lp.serve_pending()?;
        store(&live, &lp);
        heartbeat.beat();
    }
    supervision.stopping();
    drop(supervision);
    let foreign = lp.input().foreign();
    tracing::info!(
        estimates = lp.handled,
        bad_measurements = lp.bad_inputs,
        covariance_resets = lp.resets,
        foreign_measurements = foreign,
        "stopped"
    );
    if let Some(path) = &args.service.summary {
        let summary = serde_json::json!({
            "service": Role::Observer.name(),
            "instance": ctx.loop_config.instance,
            "outcome": "stopped",
            "observer": kind.name(),
            "estimates": lp.handled,
            "bad_measurements": lp.bad_inputs,
            "covariance_resets": lp.resets,
            "foreign_measurements": foreign,
            "measurement_writer_changes": lp.input().writer_changes(),
        });
        skyloop_runtime::results::write_json(path, &summary)?;
    }
    Ok(())
}

/// The counters of `STATUS=`, in order.
const COUNTERS: [&str; 4] = [
    "estimates",
    "bad measurements",
    "covariance resets",
    "foreign measurements",
];
/// Index of the foreign-measurement counter in [`COUNTERS`].
const FOREIGN: usize = 3;

/// Stores the loop's counters for the supervision thread (relaxed atomics).
fn store(live: &LiveCounters, lp: &ObserverLoop) {
    live.store_all(&[lp.handled, lp.bad_inputs, lp.resets, lp.input().foreign()]);
}
