//! `skyloop-observer`: turns Measurement{k} into Estimate{k} ([`skyloop_observer`]).
//! Event-driven: it blocks on the measurement event; with loop.ron's `poll_window_us` it
//! polls, bounded, around the time each measurement is due ([`skyloop_runtime::pacing`]). Under systemd it
//! notifies `READY=1` once its ports are up, `STATUS=` every second and `WATCHDOG=1` while
//! its loop turns ([`skyloop_runtime::skeleton`]); that thread also publishes its start
//! event (the effective configurations) on `events/observer`. A measurement from a
//! publisher other than the plant is dropped, counted and logged once; `--summary FILE`
//! keeps the counters ([`skyloop_observer::service::ObserverSummary`]). At every keyframe
//! tick (loop.ron's `keyframe_every_s`) it publishes the estimator's keyframe on
//! `keyframe/observer` after the estimate ([`skyloop_observer::keyframes`]).
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up or transfer error.

use anyhow::Result;
use skyloop_model::checks::{check_loop_setup, LoopSetup};
use skyloop_model::VehicleModel;
use skyloop_observer::keyframes::{KeyframeOutput, OBSERVER_KEYFRAMES};
use skyloop_observer::service::{fill_stats, ObserverSummary, COUNTERS, WATCHED};
use skyloop_observer::{Estimator, ObserverLoop};
use skyloop_runtime::events::StartedBuilder;
use skyloop_runtime::input_loop::serve_supervised;
use skyloop_runtime::keyframes::open_keyframe_publisher;
use skyloop_runtime::service::{Role, ServiceArgs, ServiceContext};
use skyloop_runtime::skeleton::{self, write_summary};
use skyloop_runtime::skeleton::{SummaryHeader, Supervised};
use skyloop_shared_types::config::{check_keyframe_period, embedded};
use skyloop_shared_types::messages::Topic;
use std::process::ExitCode;

/// skyloop state observer (extended or fixed-gain Kalman filter, or the true state).
#[derive(Debug, clap::Parser)]
#[command(name = "skyloop-observer", version)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
}

fn main() -> ExitCode {
    skeleton::main(Role::Observer, |args: Args| run(&args.service))
}

fn run(args: &ServiceArgs) -> Result<()> {
    let vehicle = embedded::vehicle_loaded(args.config.as_deref())?;
    let sensors = embedded::sensors_loaded(args.sensors.as_deref())?;
    let mut config = embedded::observer_loaded(args.observer_config.as_deref())?;
    if let Some(kind) = args.observer {
        config.kind = kind;
    }
    let loop_config = embedded::loop_loaded(args.loop_config.as_deref())?;
    check_loop_setup(&LoopSetup {
        vehicle: &vehicle,
        loop_config: Some(&loop_config),
        scenario: None,
        sensors: Some(&sensors),
        observer: Some(&config),
        road: None,
        real_time: false,
    })?;
    let model = VehicleModel::from_loaded(&vehicle)?;
    // Before the real-time settings: the fixed gain's Riccati iteration runs here.
    let estimator = Estimator::new(&model, &sensors, &config)?;
    let mut ctx = ServiceContext::start(Role::Observer, args)?;
    let (kind, riccati_iterations) = estimator.describe();
    tracing::info!(
        observer = kind.name(),
        ?riccati_iterations,
        "estimator ready"
    );
    let keyframe_every_ticks = check_keyframe_period(&loop_config, &vehicle)?;
    let keyframes = KeyframeOutput::new(
        open_keyframe_publisher(&ctx.ipc, OBSERVER_KEYFRAMES)?,
        keyframe_every_ticks,
    );
    let lp = ObserverLoop::new(
        ctx.ipc.receiver(Topic::Measurement)?,
        ctx.ipc.sender(Topic::Estimate)?,
        estimator,
    )
    .with_keyframes(keyframes);
    ctx.startup_finished();
    let started = StartedBuilder::new(Role::Observer, env!("CARGO_PKG_VERSION"))
        .config("vehicle", &*vehicle)?
        .config("loop", &ctx.loop_config)?
        .config("sensors", &*sensors)?
        .config("observer", &*config)?
        .build();
    let (supervised, stats_feed) =
        Supervised::start(&ctx, &COUNTERS, WATCHED, fill_stats, started)?;
    let mut lp = lp.with_stats_feed(stats_feed);
    let result = serve_supervised(&mut lp, &ctx, supervised, vehicle.tick_period_s);
    let outcome = if result.is_ok() { "stopped" } else { "failed" };
    let summary = ObserverSummary::of(
        SummaryHeader::new(Role::Observer, &ctx, outcome),
        kind.name(),
        &lp,
    );
    tracing::info!(
        estimates = summary.estimates,
        bad_measurements = summary.bad_measurements,
        covariance_resets = summary.covariance_resets,
        foreign_measurements = summary.foreign_measurements,
        keyframes = summary.keyframes,
        keyframes_lost = summary.keyframes_lost,
        "stopped"
    );
    if let Some(e) = lp.keyframes().and_then(|k| k.last_error) {
        tracing::warn!(error = %e, "keyframes were lost");
    }
    write_summary(args.summary.as_deref(), &summary, false)?;
    Ok(result?)
}
