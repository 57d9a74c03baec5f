//! `skyloop-controller`: runs the control-law plugin on Estimate{k} and publishes
//! Command{k} ([`skyloop_controller`]). Event-driven: the loop blocks on the estimate event;
//! with loop.ron's `poll_window_us` it polls, bounded, around the time each estimate is
//! due ([`skyloop_runtime::pacing`]). A second, ordinary thread (the law manager) serves `skyloop law
//! swap|status`, prepares new laws and records the law history; it shares only wait-free
//! channels with the loop. Under systemd the service notifies `READY=1` once its ports are
//! up, `STATUS=` every second and `WATCHDOG=1` while the loop (not the law manager) turns,
//! from a third, ordinary thread ([`skyloop_runtime::skeleton`]), which also publishes the
//! start event (the effective configurations) on `events/controller`; the law manager
//! publishes the law history on `events/laws`. At every keyframe tick (every 10 s), after
//! the tick's command, the loop publishes the law runner's state on `keyframe/controller`
//! ([`skyloop_controller::keyframe`]). `--summary FILE` keeps the counters and the
//! law history ([`skyloop_controller::service::ControllerSummary`]).
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up error (configuration, a law that does
//! not load or fails its validation, ports) or a transfer error.

use anyhow::{anyhow, Context, Result};
use skyloop_controller::active_law::StepLimits;
use skyloop_controller::args::ControllerArgs;
use skyloop_controller::law_loader::LawLoader;
use skyloop_controller::manager::LawManager;
use skyloop_controller::service::{fill_stats, ControllerSummary, COUNTERS, WATCHED};
use skyloop_controller::swap_channels;
use skyloop_controller::{ControllerLoop, LawRunner};
use skyloop_model::checks::{check_loop_setup, LoopSetup};
use skyloop_model::{LawParams, VehicleModel};
use skyloop_runtime::controller_keyframes::ControllerKeyframePublisher;
use skyloop_runtime::events::StartedBuilder;
use skyloop_runtime::input_loop::serve_supervised;
use skyloop_runtime::service::{Role, ServiceContext};
use skyloop_runtime::skeleton::{self, write_summary};
use skyloop_runtime::skeleton::{SummaryHeader, Supervised};
use skyloop_shared_types::config::{embedded, ControllerConfig, LoopConfig, VehicleConfig};
use skyloop_shared_types::messages::StartedInfo;
use skyloop_shared_types::messages::Topic;
use std::process::ExitCode;

// Every allocation call of every thread is counted (C laws and FMUs call libc's malloc,
// which no Rust allocator sees), so a law that allocates in its step is caught whatever
// language it is written in (skyloop_law_abi::host::thread_allocations).
skyloop_law_abi::count_thread_allocations!();

fn main() -> ExitCode {
    skeleton::main(Role::Controller, |args: ControllerArgs| run(&args))
}

fn run(args: &ControllerArgs) -> Result<()> {
    let vehicle = embedded::vehicle_loaded(args.service.config.as_deref())?;
    // The safe law runs at loop.ron's `safe_current_a`: within the damper's i_max.
    let loop_config = embedded::loop_loaded(args.service.loop_config.as_deref())?;
    check_loop_setup(&LoopSetup {
        vehicle: &vehicle,
        loop_config: Some(&loop_config),
        scenario: None,
        sensors: None,
        observer: None,
        road: None,
        real_time: false,
    })?;
    // loop.ron's `keyframe_every_s` in ticks of this vehicle (checked whole above).
    let keyframe_every_ticks =
        skyloop_shared_types::config::check_keyframe_period(&loop_config, &vehicle)?;
    let vehicle = vehicle.into_inner();
    let mut config = embedded::controller_or_file(args.controller_config.as_deref())?;
    for dir in &args.plugin_dirs {
        if !dir.is_absolute() {
            return Err(anyhow!(
                "--plugin-dir {}: the directory must be an absolute path",
                dir.display()
            ));
        }
        config.plugin_dirs.push(dir.display().to_string());
    }
    let mut ctx = ServiceContext::start(Role::Controller, &args.service)?;
    let exe = std::env::current_exe().context("cannot find the controller's executable")?;
    let exe_dir = exe
        .parent()
        .ok_or_else(|| anyhow!("{}: no parent directory", exe.display()))?;
    let limits = StepLimits {
        max_current_a: vehicle.control.max_current_a,
        budget_ns: u64::from(config.step_budget_us) * 1000,
        overruns: config.step_budget_overruns,
    };
    let vehicle_ron = ron::to_string(&vehicle).context("cannot encode the vehicle for the law")?;
    let law_params = LawParams::from_model(&VehicleModel::new(&vehicle)?);
    let loader = LawLoader::new(&config, exe_dir, vehicle_ron, law_params, limits);
    let spec = args.law.clone().unwrap_or_else(|| config.law.clone());
    let (params, origin) = args.initial_params(&config)?;
    let started = started_info(args, &vehicle, &ctx.loop_config, &config, &spec)?;
    let initial = loader
        .prepare_initial(&spec, &params, &origin)
        .map_err(|reason| anyhow!("control law `{spec}` refused: {reason}"))?;
    tracing::info!(law = %initial.description, "law loaded");

    let (manager_end, realtime_end) = swap_channels::open(config.swap.shadow_estimates as usize);
    let safe_current_a = ctx.loop_config.safe_current_a;
    let runner = LawRunner::new(
        realtime_end,
        initial.law,
        safe_current_a,
        config.fallback,
        limits,
        &config.swap,
    );
    let (instance, law_at_start) = (
        ctx.loop_config.instance.clone(),
        initial.description.clone(),
    );
    let manager = LawManager::new(
        &instance,
        manager_end,
        loader,
        initial.description,
        config.fallback,
        safe_current_a,
        config.swap.clone(),
    );
    let manager_thread = manager.spawn(instance, ctx.shutdown.clone())?;
    let lp = ControllerLoop::new(
        ctx.ipc.receiver(Topic::Estimate)?,
        ctx.ipc.sender(Topic::Command)?,
        runner,
        args.injected_delay(),
    )
    // After Command{k} at every keyframe tick: the runner's state, for replays.
    .with_keyframes(
        ControllerKeyframePublisher::open(&ctx.ipc)?,
        keyframe_every_ticks,
    );
    ctx.startup_finished();
    // WATCHDOG=1 follows the loop's progress only, never the law manager's.
    let (supervised, stats_feed) =
        Supervised::start(&ctx, &COUNTERS, WATCHED, fill_stats, started)?;
    let mut lp = lp.with_stats_feed(stats_feed);
    let result = serve_supervised(&mut lp, &ctx, supervised, vehicle.tick_period_s);
    // Whatever ended the loop, the manager stops with it, and reads the loop's last events.
    ctx.shutdown.request();
    let manager = manager_thread
        .join()
        .map_err(|_| tracing::error!("the law manager panicked"));
    let manager = manager.ok().map(|mut m| {
        m.pump();
        m
    });
    let outcome = if result.is_ok() { "stopped" } else { "failed" };
    let header = SummaryHeader::new(Role::Controller, &ctx, outcome);
    let summary = ControllerSummary::of(header, &lp, manager.as_ref(), law_at_start);
    tracing::info!(commands = summary.commands, swaps = summary.law_swaps, law_faults = summary.law_faults, final_law = %summary.final_law, "stopped");
    write_summary(args.service.summary.as_deref(), &summary, false)?;
    Ok(result?)
}

/// The start event: the effective vehicle, loop and controller configurations (the
/// latter with the law it starts with, after `--law`) and the options that change what
/// the controller computes or when.
fn started_info(
    args: &ControllerArgs,
    vehicle: &VehicleConfig,
    loop_config: &LoopConfig,
    config: &ControllerConfig,
    spec: &str,
) -> Result<StartedInfo> {
    let controller = ControllerConfig {
        law: spec.to_string(),
        ..config.clone()
    };
    let law_params = args.law_params.as_ref().map(|p| p.display().to_string());
    let delay = args.injected_delay();
    Ok(
        StartedBuilder::new(Role::Controller, env!("CARGO_PKG_VERSION"))
            .config("vehicle", vehicle)?
            .config("loop", loop_config)?
            .config("controller", &controller)?
            .option_if("law_params", law_params)
            .option_if("inject_delay_us", delay.map(|d| d.delay_us))
            .option_if("inject_every", delay.map(|d| d.every))
            .build(),
    )
}
