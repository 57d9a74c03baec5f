//! `skyloop-controller`: runs the configured control law on Estimate{k} and publishes
//! Command{k} ([`skyloop_controller`]). Event-driven: it blocks on the estimate event and
//! never polls.
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up or transfer error.

use anyhow::Result;
use clap::Parser;
use skyloop_controller::{ControllerLoop, InjectedDelay};
use skyloop_model::{LawKind, LawParams, VehicleModel};
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_shared_types::messages::Topic;
use std::process::ExitCode;
use std::time::Duration;

/// Longest a wait blocks before the shutdown flag is checked again.
const WAIT: Duration = Duration::from_millis(100);

#[derive(Debug, Parser)]
#[command(
    name = "skyloop-controller",
    version,
    about = "skyloop controller (control law + inverse damper model)"
)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
    /// Control law.
    #[arg(long, default_value = "skyhook-nonlinear")]
    law: LawKind,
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
    let model = VehicleModel::load(args.service.config.as_deref())?;
    let ctx = ServiceContext::start(Role::Controller, &args.service)?;
    let inject = args.inject_delay_us.map(|delay_us| InjectedDelay {
        delay_us,
        every: args.inject_every,
    });
    let mut lp = ControllerLoop::new(
        ctx.ipc.receiver(Topic::Estimate)?,
        ctx.ipc.sender(Topic::Command)?,
        args.law.instantiate(&LawParams::from_model(&model)),
        ctx.loop_config.safe_current_a,
        inject,
    );
    tracing::info!(law = lp.law_name(), "law loaded");
    while !ctx.shutdown.requested() {
        lp.input().wait(WAIT)?;
        lp.serve_pending()?;
    }
    tracing::info!(commands = lp.handled, law_faults = lp.law_faults, "stopped");
    Ok(())
}
