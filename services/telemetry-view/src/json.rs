//! `skyloop top --json` and `--once --json`: the same stats as the screen, for scripts.
//! The stream is NDJSON — one `skyloop.stats.v1` report per stats message, in the order
//! they arrive — until every instance it follows has stopped (all its claims gone; the
//! services' last stats, sent as they stop, are printed first) or SIGINT/SIGTERM. `--once`
//! waits at most [`ONCE_WAIT`] for the latest stats of every running service and prints
//! one `skyloop.top.v1` document; the services that sent nothing are named on stderr.

use crate::remote::ZenohSource;
use crate::source::{LocalSource, ReportSource};
use crate::top::TopOptions;
use crate::{say_diagnostic, write_out, TelemetryError};
use serde::Serialize;
use skyloop_runtime::guard::reach::Reached;
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::messages::StatsSource;
use skyloop_shared_types::telemetry::StatsReport;
use std::collections::BTreeMap;
use std::io::Write;
use std::time::{Duration, Instant};

/// `schema` of the `--once --json` document.
pub const TOP_SCHEMA: &str = "skyloop.top.v1";
/// How long `--once` waits for every service's stats (they come once a second, the first
/// within a second of subscribing).
pub const ONCE_WAIT: Duration = Duration::from_secs(3);
/// Between two polls while `--once` waits.
const ONCE_POLL: Duration = Duration::from_millis(50);
/// How long `--once --zenoh` waits for a bridge's first report (connecting included).
pub const REMOTE_ONCE_WAIT: Duration = Duration::from_secs(6);
/// How long `--once --zenoh` keeps listening after the first report: one stats period and
/// a margin, so every service of every bridge reached has sent its latest.
const REMOTE_SETTLE: Duration = Duration::from_millis(1300);

/// The `--once --json` document.
#[derive(Debug, Serialize)]
struct TopDocument {
    schema: &'static str,
    instances: Vec<TopInstance>,
}

/// One instance of it: the latest report of each service that sent one, in loop order.
#[derive(Debug, Serialize)]
struct TopInstance {
    /// The host (with `--zenoh`; absent for this machine's instances).
    #[serde(skip_serializing_if = "Option::is_none")]
    host: Option<String>,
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

/// `--once --json`: the document on `out`, the services that sent nothing on
/// `diagnostics`.
pub fn once(
    mut source: LocalSource,
    reached: &Reached,
    instance: Option<&str>,
    out: &mut dyn Write,
    diagnostics: &mut dyn Write,
) -> Result<(), TelemetryError> {
    source.rescan()?;
    if source.followed().next().is_none() {
        return Err(TelemetryError::NothingRuns(reached.nothing_runs(instance)));
    }
    let silent = source.gather(ONCE_WAIT, ONCE_POLL)?;
    let instances = source
        .followed()
        .map(|(name, _)| TopInstance {
            host: None,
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
    write_document(&doc, out)?;
    source.say_problems(diagnostics);
    for (instance, service) in silent {
        say_diagnostic(
            diagnostics,
            format_args!(
                "skyloop: top: no stats from the {} of instance `{instance}` within {} s",
                service.name(),
                ONCE_WAIT.as_secs()
            ),
        );
    }
    Ok(())
}

/// The pretty document and a newline on `out`.
fn write_document(doc: &TopDocument, out: &mut dyn Write) -> Result<(), TelemetryError> {
    let text = serde_json::to_string_pretty(doc).map_err(|source| TelemetryError::Format {
        what: "stats",
        source,
    })?;
    write_out(out, format_args!("{text}\n"))
}

/// `--json`: one line per stats message on `out` until the instances stop or a signal.
pub fn stream(
    mut source: LocalSource,
    reached: &Reached,
    options: &TopOptions,
    shutdown: &Shutdown,
    out: &mut dyn Write,
) -> Result<(), TelemetryError> {
    let pending = source.rescan()?;
    if source.all_stopped() {
        return Err(TelemetryError::NothingRuns(
            reached.nothing_runs(options.instance.as_deref()),
        ));
    }
    let interval = options.interval;
    let mut reports = pending;
    loop {
        reports.extend(source.poll()?);
        print_lines(reports.drain(..), out)?;
        if source.all_stopped() || shutdown.requested() {
            return Ok(());
        }
        std::thread::sleep(interval);
    }
}

/// One JSON line per report; a remote one with its `host` first.
fn print_lines(
    reports: impl Iterator<Item = (Option<String>, StatsReport)>,
    out: &mut dyn Write,
) -> Result<(), TelemetryError> {
    for (host, report) in reports {
        let line = match host {
            None => serde_json::to_string(&report),
            Some(host) => serde_json::to_value(&report).and_then(|mut v| {
                if let serde_json::Value::Object(map) = &mut v {
                    let mut with_host = serde_json::Map::with_capacity(map.len() + 1);
                    with_host.insert("host".into(), host.into());
                    with_host.append(map);
                    v = serde_json::Value::Object(with_host);
                }
                serde_json::to_string(&v)
            }),
        }
        .map_err(|source| TelemetryError::Format {
            what: "stats",
            source,
        })?;
        write_out(out, format_args!("{line}\n"))?;
    }
    Ok(())
}

/// `--zenoh … --json`: one line per report on `out`, with its host, until a signal.
pub fn stream_remote(
    mut source: ZenohSource,
    options: &TopOptions,
    shutdown: &Shutdown,
    out: &mut dyn Write,
) -> Result<(), TelemetryError> {
    let interval = options.interval;
    while !shutdown.requested() {
        print_lines(source.poll()?.into_iter(), out)?;
        std::thread::sleep(interval);
    }
    Ok(())
}

/// `--zenoh … --once --json`: the latest report of every service the endpoints show, on
/// `out`; samples that were no stats report are counted on `diagnostics`.
pub fn once_remote(
    mut source: ZenohSource,
    out: &mut dyn Write,
    diagnostics: &mut dyn Write,
) -> Result<(), TelemetryError> {
    let start = Instant::now();
    let mut first: Option<Instant> = None;
    let mut latest: BTreeMap<(String, String), Services> = BTreeMap::new();
    loop {
        for (host, report) in source.poll()? {
            first.get_or_insert_with(Instant::now);
            let services = latest
                .entry((host.unwrap_or_default(), report.instance.clone()))
                .or_insert(Services {
                    plant: None,
                    observer: None,
                    controller: None,
                });
            match StatsSource::from_name(&report.service) {
                Some(StatsSource::Plant) => services.plant = Some(report),
                Some(StatsSource::Observer) => services.observer = Some(report),
                Some(StatsSource::Controller) => services.controller = Some(report),
                None => {}
            }
        }
        let settled = first.is_some_and(|t| t.elapsed() >= REMOTE_SETTLE);
        if settled || (first.is_none() && start.elapsed() >= REMOTE_ONCE_WAIT) {
            break;
        }
        std::thread::sleep(ONCE_POLL);
    }
    if latest.is_empty() {
        return Err(TelemetryError::NoBridge {
            label: source.label(),
            wait_s: REMOTE_ONCE_WAIT.as_secs(),
            peers: source.peers(),
        });
    }
    let doc = TopDocument {
        schema: TOP_SCHEMA,
        instances: latest
            .into_iter()
            .map(|((host, instance), services)| TopInstance {
                host: Some(host),
                instance,
                services,
            })
            .collect(),
    };
    write_document(&doc, out)?;
    if source.malformed() > 0 {
        say_diagnostic(
            diagnostics,
            format_args!(
                "skyloop: top: {} sample(s) under the stats keys were no stats report",
                source.malformed()
            ),
        );
    }
    Ok(())
}
