//! `skyloop-observer`: turns Measurement{k} into Estimate{k} ([`skyloop_observer`]).
//! Event-driven: it blocks on the measurement event and never polls. Under systemd it
//! notifies `READY=1` once its ports are up, `STATUS=` every second and `WATCHDOG=1` while
//! its loop turns ([`skyloop_runtime::notify`]).
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up or transfer error.

use anyhow::{Context, Result};
use clap::Parser;
use skyloop_model::VehicleModel;
use skyloop_observer::{Estimator, ObserverLoop};
use skyloop_runtime::notify::Supervision;
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::Topic;
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};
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
    // systemd: the loop beats the heartbeat (at least every WAIT, also when idle) and
    // stores its counters; the watchdog thread sends WATCHDOG=1 (on progress) and STATUS=.
    let live = Arc::new(LiveCounters::default());
    let supervision = {
        let live = Arc::clone(&live);
        Supervision::start(move || live.status()).context("cannot start the watchdog thread")?
    };
    let heartbeat = supervision.heartbeat().clone();
    supervision.ready();
    while !ctx.shutdown.requested() {
        lp.input().wait(WAIT)?;
        lp.serve_pending()?;
        live.store(&lp);
        heartbeat.beat();
    }
    supervision.stopping();
    drop(supervision);
    tracing::info!(
        estimates = lp.handled,
        bad_measurements = lp.bad_inputs,
        covariance_resets = lp.resets,
        "stopped"
    );
    Ok(())
}

/// The loop's counters for the watchdog thread's `STATUS=` line: the loop stores them
/// with relaxed atomics after every wake, the thread reads them.
#[derive(Debug, Default)]
struct LiveCounters {
    estimates: AtomicU64,
    bad_measurements: AtomicU64,
    covariance_resets: AtomicU64,
}

impl LiveCounters {
    fn store(&self, lp: &ObserverLoop) {
        self.estimates.store(lp.handled, Ordering::Relaxed);
        self.bad_measurements
            .store(lp.bad_inputs, Ordering::Relaxed);
        self.covariance_resets.store(lp.resets, Ordering::Relaxed);
    }

    fn status(&self) -> String {
        format!(
            "estimates {}, bad measurements {}, covariance resets {}",
            self.estimates.load(Ordering::Relaxed),
            self.bad_measurements.load(Ordering::Relaxed),
            self.covariance_resets.load(Ordering::Relaxed),
        )
    }
}
