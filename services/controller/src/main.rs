//! `skyloop-controller`: runs the control-law plugin on Estimate{k} and publishes
//! Command{k} ([`skyloop_controller`]). Event-driven: the loop blocks on the estimate event
//! and never polls. A second, ordinary thread (the law manager) serves `skyloop law
//! swap|status` and prepares new laws; it shares only wait-free channels with the loop.
//! Under systemd the service notifies `READY=1` once its ports are up, `STATUS=` every
//! second and `WATCHDOG=1` while the loop (not the law manager) turns, from a third,
//! ordinary thread ([`skyloop_runtime::notify`]).
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up error (configuration, a law that does
//! not load or fails its validation, ports) or a transfer error.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use skyloop_controller::active_law::StepLimits;
use skyloop_controller::hand_over::hand_over;
use skyloop_controller::law_loader::LawLoader;
use skyloop_controller::manager::{LawManager, POLL};
use skyloop_controller::{ControllerLoop, InjectedDelay, LawRunner};
use skyloop_model::checks::{check_loop_setup, LoopSetup};
use skyloop_runtime::law_control::LawControlServer;
use skyloop_runtime::live::{ForeignWatch, LiveCounters};
use skyloop_runtime::notify::{Heartbeat, Supervision};
use skyloop_runtime::ports::Ipc;
use skyloop_runtime::realtime::demote_to_default_scheduler;
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::config::{embedded, ControllerConfig};
use skyloop_shared_types::messages::Topic;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{mpsc, Arc};
use std::time::Duration;

/// Longest a wait blocks before the shutdown flag is checked again.
const WAIT: Duration = Duration::from_millis(100);

#[derive(Debug, Parser)]
#[command(
    name = "skyloop-controller",
    version,
    about = "skyloop controller (control-law plugin + inverse damper model, hot-swappable)"
)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
    /// Controller configuration (RON): law, plugin directories, pins, swap rules.
    /// Default: the embedded configs/controller.ron.
    #[arg(long, value_name = "FILE")]
    controller_config: Option<PathBuf>,
    /// Control law to start with: a plugin name (passive, skyhook-linear,
    /// skyhook-nonlinear, hybrid, …) or a plugin path; overrides the configuration's.
    #[arg(long, value_name = "NAME|PATH")]
    law: Option<String>,
    /// Parameter file (RON) of that law; overrides the configuration's `params`.
    #[arg(long, value_name = "FILE")]
    law_params: Option<PathBuf>,
    /// Test hook (off by default): delay every `--inject-every`-th command by this many
    /// µs, to prove that late commands are detected and counted.
    #[arg(long, value_name = "MICROSECONDS", hide = true)]
    inject_delay_us: Option<u64>,
    /// Test hook: which commands `--inject-delay-us` delays (every N-th).
    #[arg(long, default_value_t = 1, hide = true)]
    inject_every: u64,
}

fn main() -> ExitCode {
    skyloop_runtime::logging::init("skyloop-controller");
    exit_status(run(&Args::parse()))
}

fn run(args: &Args) -> Result<()> {
    let vehicle = embedded::vehicle_loaded(args.service.config.as_deref())?;
    // The safe law runs at loop.ron's `safe_current_a`: within the damper's i_max.
    check_loop_setup(&LoopSetup {
        vehicle: &vehicle,
        loop_config: Some(&embedded::loop_loaded(args.service.loop_config.as_deref())?),
        scenario: None,
        sensors: None,
        observer: None,
        road: None,
        real_time: false,
    })?;
    let vehicle = vehicle.into_inner();
    let config = embedded::controller_or_file(args.controller_config.as_deref())?;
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
    let loader = LawLoader::new(&config, exe_dir, vehicle_ron, limits);
    let spec = args.law.clone().unwrap_or_else(|| config.law.clone());
    let (params, origin) = initial_params(args, &config)?;
    let initial = loader
        .prepare(&spec, &params, &origin, 1, &[])
        .map_err(|reason| anyhow!("control law `{spec}` refused: {reason}"))?;
    tracing::info!(law = %initial.description, "law loaded");

    let (manager_end, realtime_end) = hand_over(config.swap.shadow_estimates as usize);
    let runner = LawRunner::new(
        realtime_end,
        initial.law,
        ctx.loop_config.safe_current_a,
        config.fallback,
        limits,
        &config.swap,
    );
    let manager = LawManager::new(
        &ctx.loop_config.instance,
        manager_end,
        loader,
        initial.description,
        config.fallback,
        ctx.loop_config.safe_current_a,
        config.swap.clone(),
    );
    let manager_thread = spawn_manager(
        manager,
        ctx.loop_config.instance.clone(),
        ctx.shutdown.clone(),
    )?;

    let inject = args.inject_delay_us.map(|delay_us| InjectedDelay {
        delay_us,
        every: args.inject_every,
    });
    let mut lp = ControllerLoop::new(
        ctx.ipc.receiver(Topic::Estimate)?,
        ctx.ipc.sender(Topic::Command)?,
        runner,
        inject,
    );
    ctx.startup_finished();
    // The loop beats the heartbeat (at least every WAIT, also when idle) and stores its
    // counters; the supervision thread sends WATCHDOG=1 (on the loop's progress only,
    // never the law manager's) and STATUS= under systemd, and logs foreign estimates once.
    let live = Arc::new(LiveCounters::new(&COUNTERS));
    let supervision = {
        let live = Arc::clone(&live);
        let mut foreign = ForeignWatch::new(ctx.ipc.names().data(Topic::Estimate));
        Supervision::start(move || {
            foreign.check(live.load(FOREIGN));
            live.line()
        })
        .context("cannot start the supervision thread")?
    };
    let heartbeat = supervision.heartbeat().clone();
    supervision.ready();
    let result = serve(&mut lp, &ctx.shutdown, &heartbeat, &live);
    if result.is_ok() {
        supervision.stopping();
    }
    drop(supervision);
    // Whatever ended the loop, the manager stops with it.
    ctx.shutdown.request();
    if manager_thread.join().is_err() {
        tracing::error!("the law manager panicked");
    }
    let foreign = lp.input().foreign();
    tracing::info!(
        commands = lp.handled,
        swaps = lp.laws().swaps,
        law_faults = lp.laws().faults,
        foreign_estimates = foreign,
        "stopped"
    );
    if let Some(path) = &args.service.summary {
        let summary = serde_json::json!({
            "service": Role::Controller.name(),
            "instance": ctx.loop_config.instance,
            "outcome": if result.is_ok() { "stopped" } else { "failed" },
            "commands": lp.handled,
            "law_swaps": lp.laws().swaps,
            "law_faults": lp.laws().faults,
            "law_generation": lp.laws().current_generation(),
            "foreign_estimates": foreign,
            "estimate_writer_changes": lp.input().writer_changes(),
        });
        skyloop_runtime::results::write_json(path, &summary)?;
    }
    result
}

fn serve(
    lp: &mut ControllerLoop,
    shutdown: &Shutdown,
    heartbeat: &Heartbeat,
    live: &LiveCounters,
) -> Result<()> {
    while !shutdown.requested() {
        lp.input().wait(WAIT)?;
        lp.serve_pending()?;
        live.store_all(&[
            lp.handled,
            lp.laws().swaps,
            lp.laws().faults,
            lp.input().foreign(),
        ]);
        heartbeat.beat();
    }
    Ok(())
}

/// The counters of `STATUS=`, in order.
const COUNTERS: [&str; 4] = ["commands", "law swaps", "law faults", "foreign estimates"];
/// Index of the foreign-estimate counter in [`COUNTERS`].
const FOREIGN: usize = 3;

/// The initial law's parameters: `--law-params`, else the configuration's `params`
/// (relative to the configuration file), else the law's defaults (empty text).
fn initial_params(args: &Args, config: &ControllerConfig) -> Result<(String, String)> {
    let path = match (&args.law_params, &config.params) {
        (Some(p), _) => p.clone(),
        (None, Some(p)) => relative_to_config(args.controller_config.as_deref(), p),
        (None, None) => return Ok((String::new(), String::new())),
    };
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: cannot read the law's parameter file", path.display()))?;
    Ok((text, path.display().to_string()))
}

fn relative_to_config(config_file: Option<&Path>, params: &Path) -> PathBuf {
    match config_file.and_then(Path::parent) {
        Some(dir) if params.is_relative() => dir.join(params),
        _ => params.to_path_buf(),
    }
}

/// Starts the law manager on its own thread under the default scheduler, with its own
/// node and the law-control service; returns once the service is up (or failed).
fn spawn_manager(
    mut manager: LawManager,
    instance: String,
    shutdown: Shutdown,
) -> Result<std::thread::JoinHandle<()>> {
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
    let handle = std::thread::Builder::new()
        .name("law-manager".into())
        .spawn(move || {
            if let Err(e) = demote_to_default_scheduler() {
                tracing::warn!("law manager: {e}");
            }
            let server = Ipc::new(&instance, "skyloop-controller-laws")
                .map_err(|e| e.to_string())
                .and_then(|ipc| {
                    LawControlServer::new(&ipc)
                        .map(|server| (ipc, server))
                        .map_err(|e| e.to_string())
                });
            let (_ipc, server) = match server {
                Ok(s) => {
                    let _ = ready_tx.send(Ok(()));
                    s
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return;
                }
            };
            while !shutdown.requested() {
                manager.pump();
                if let Err(e) = server.serve_pending(|request| manager.handle(request)) {
                    tracing::warn!("law-control service: {e}");
                }
                std::thread::sleep(POLL);
            }
        })
        .context("cannot start the law manager thread")?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(handle),
        Ok(Err(e)) => Err(anyhow!("the law-control service could not start: {e}")),
        Err(_) => Err(anyhow!("the law manager thread died at start-up")),
    }
}
