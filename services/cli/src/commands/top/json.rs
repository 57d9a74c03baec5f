//! `skyloop top --json` and `--once --json`: the same stats as the screen, for scripts.
//! The stream is NDJSON — one `skyloop.stats.v1` report per stats message, in the order
//! they arrive — until every instance it follows has stopped (all its claims gone; the
//! services' last stats, sent as they stop, are printed first) or SIGINT/SIGTERM. `--once`
//! waits at most [`ONCE_WAIT`] for the latest stats of every running service and prints
//! one `skyloop.top.v1` document; the services that sent nothing are named on stderr.

use super::source::LocalSource;
use crate::output::say_err;
use crate::reach::Reached;
use crate::telemetry_args::TopArgs;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use skyloop_latency::console::stdout_fmt;
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::messages::StatsSource;
use skyloop_shared_types::telemetry::StatsReport;
use std::time::Duration;

/// `schema` of the `--once --json` document.
pub const TOP_SCHEMA: &str = "skyloop.top.v1";
/// How long `--once` waits for every service's stats (they come once a second, the first
/// within a second of subscribing).
pub const ONCE_WAIT: Duration = Duration::from_secs(3);
/// Between two polls while `--once` waits.
const ONCE_POLL: Duration = Duration::from_millis(50);

/// The `--once --json` document.
#[derive(Debug, Serialize)]
struct TopDocument {
    schema: &'static str,
    instances: Vec<TopInstance>,
}

/// One instance of it: the latest report of each service that sent one, in loop order.
#[derive(Debug, Serialize)]
struct TopInstance {
    instance: String,
    services: Services,
}

#[derive(Debug, Serialize)]
struct Services {
    #[serde(skip_serializing_if = "Option::is_none")]
    plant: Option<StatsReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    observer: Option<StatsReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    controller: Option<StatsReport>,
}

/// `--once --json`.
pub fn once(mut source: LocalSource, reached: &Reached, instance: Option<&str>) -> Result<()> {
    source.rescan()?;
    if source.followed().next().is_none() {
        bail!("{}", reached.nothing_runs(instance));
    }
    let silent = source.gather(ONCE_WAIT, ONCE_POLL)?;
    let instances = source
        .followed()
        .map(|(name, _)| TopInstance {
            instance: name.to_string(),
            services: Services {
                plant: source.latest(name, StatsSource::Plant),
                observer: source.latest(name, StatsSource::Observer),
                controller: source.latest(name, StatsSource::Controller),
            },
        })
        .collect();
    let doc = TopDocument {
        schema: TOP_SCHEMA,
        instances,
    };
    let text = serde_json::to_string_pretty(&doc).context("cannot format the stats")?;
    stdout_fmt(format_args!("{text}\n"))?;
    super::report_problems(&source);
    for (instance, service) in silent {
        say_err!(
            "skyloop: top: no stats from the {} of instance `{instance}` within {} s",
            service.name(),
            ONCE_WAIT.as_secs()
        );
    }
    Ok(())
}

/// `--json`: one line per stats message until the instances stop or a signal.
pub fn stream(
    mut source: LocalSource,
    reached: &Reached,
    args: &TopArgs,
    shutdown: &Shutdown,
) -> Result<()> {
    use super::source::ReportSource;
    let pending = source.rescan()?;
    if source.all_stopped() {
        bail!("{}", reached.nothing_runs(args.instance.as_deref()));
    }
    let interval = Duration::from_millis(args.interval_ms);
    let mut reports = pending;
    loop {
        reports.extend(source.poll()?);
        for (_, report) in reports.drain(..) {
            let line = serde_json::to_string(&report).context("cannot format the stats")?;
            stdout_fmt(format_args!("{line}\n"))?;
        }
        if source.all_stopped() || shutdown.requested() {
            return Ok(());
        }
        std::thread::sleep(interval);
    }
}
