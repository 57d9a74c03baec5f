//! `skyloop-observer`: turns Measurement{k} into Estimate{k} ([`skyloop_observer`]).
//! Event-driven: it blocks on the measurement event and never polls.
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up or transfer error.

use anyhow::Result;
use clap::Parser;
use skyloop_observer::ObserverLoop;
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_shared_types::messages::Topic;
use std::process::ExitCode;
use std::time::Duration;

/// Longest a wait blocks before the shutdown flag is checked again.
const WAIT: Duration = Duration::from_millis(100);

#[derive(Debug, Parser)]
#[command(
    name = "skyloop-observer",
    version,
    about = "skyloop state observer (full-state pass-through)"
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
    let ctx = ServiceContext::start(Role::Observer, &args.service)?;
    let mut lp = ObserverLoop::new(
        ctx.ipc.receiver(Topic::Measurement)?,
        ctx.ipc.sender(Topic::Estimate)?,
    );
    while !ctx.shutdown.requested() {
        lp.input().wait(WAIT)?;
        lp.serve_pending()?;
    }
    tracing::info!(
        estimates = lp.handled,
        bad_measurements = lp.bad_inputs,
        "stopped"
    );
    Ok(())
}
