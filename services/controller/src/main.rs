//! `skyloop-controller`: runs the configured control law on Estimate{k} and publishes
//! Command{k}, carrying the tick and stamps forward. Event-driven: it blocks on the
//! estimate event and never polls. A non-finite law output is replaced by the safe
//! current and flagged.
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up or transfer error.

use anyhow::{Context, Result};
use clap::Parser;
use skyloop_model::{LawKind, LawParams, VehicleModel};
use skyloop_runtime::clock::{now_ns, sleep_until_ns};
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::{
    Command, CommandStatus, Estimate, EstimateStatus, MessageHeader, Topic,
};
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
    let vehicle = embedded::vehicle_or_file(args.service.config.as_deref())?;
    let model = VehicleModel::new(&vehicle).context("cannot build the vehicle model")?;
    let ctx = ServiceContext::start(Role::Controller, &args.service)?;
    let estimates = ctx.ipc.receiver::<Estimate>(Topic::Estimate)?;
    let commands = ctx.ipc.sender::<Command>(Topic::Command)?;
    let mut law = args.law.instantiate(&LawParams::from_model(&model));
    let law_name = Command::encode_law_name(law.name());
    let safe_current_a = ctx.loop_config.safe_current_a;
    let mut handled = 0u64;
    let mut faults = 0u64;
    tracing::info!(law = law.name(), "law loaded");
    while !ctx.shutdown.requested() {
        estimates.wait(WAIT)?;
        while let Some(estimate) = estimates.try_receive()? {
            let arrival_ns = now_ns();
            let mut flags = 0;
            if estimate.status.flags & EstimateStatus::BAD_INPUT != 0 {
                flags |= CommandStatus::BAD_ESTIMATE;
            }
            let mut currents = law.step(&estimate.state);
            if !currents.current_a.iter().all(|c| c.is_finite()) {
                currents.current_a = [safe_current_a; 4];
                flags |= CommandStatus::LAW_FAULT;
                faults += 1;
            }
            if let Some(delay_us) = args.inject_delay_us {
                if estimate.header.tick % args.inject_every.max(1) == 0 {
                    sleep_until_ns(now_ns() + delay_us * 1000);
                }
            }
            let mut header = MessageHeader::following(&estimate.header, arrival_ns);
            header.publish_ns = now_ns();
            commands.send(Command {
                header,
                current_a: currents.current_a,
                law_name,
                status: CommandStatus { flags },
            })?;
            handled += 1;
        }
    }
    tracing::info!(commands = handled, law_faults = faults, "stopped");
    Ok(())
}
