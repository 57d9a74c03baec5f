//! `skyloop-observer`: turns Measurement{k} into Estimate{k}. For now a full-state
//! pass-through (the paper's assumption) on the real topics; a non-finite measurement is
//! flagged and the last good estimate is held. Event-driven: it blocks on the measurement
//! event and never polls.
//!
//! Exit status: 0 on SIGINT/SIGTERM; 1 a start-up or transfer error.

use anyhow::Result;
use clap::Parser;
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_shared_types::messages::{Estimate, EstimateStatus, Measurement, MessageHeader, Topic};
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
    let measurements = ctx.ipc.receiver::<Measurement>(Topic::Measurement)?;
    let estimates = ctx.ipc.sender::<Estimate>(Topic::Estimate)?;
    let mut observer = PassThrough::default();
    let mut handled = 0u64;
    let mut bad = 0u64;
    while !ctx.shutdown.requested() {
        measurements.wait(WAIT)?;
        while let Some(m) = measurements.try_receive()? {
            let mut estimate = observer.estimate(&m, now_ns());
            if estimate.status.flags & EstimateStatus::BAD_INPUT != 0 {
                bad += 1;
            }
            estimate.header.publish_ns = now_ns();
            estimates.send(estimate)?;
            handled += 1;
        }
    }
    tracing::info!(estimates = handled, bad_measurements = bad, "stopped");
    Ok(())
}

/// The pass-through observer: x̂_k = measured x_k, holding the last finite one.
#[derive(Debug, Default)]
struct PassThrough {
    last_good: Option<skyloop_shared_types::VehicleState>,
}

impl PassThrough {
    fn estimate(&mut self, m: &Measurement, arrival_ns: u64) -> Estimate {
        let mut flags = EstimateStatus::PASS_THROUGH;
        let state = if m.state.is_finite() {
            self.last_good = Some(m.state);
            m.state
        } else {
            flags |= EstimateStatus::BAD_INPUT;
            self.last_good.unwrap_or_default()
        };
        Estimate {
            header: MessageHeader::following(&m.header, arrival_ns),
            state,
            status: EstimateStatus { flags },
        }
    }
}
