//! Where `skyloop top` gets its reports: a [`ReportSource`] yields `(host, StatsReport)`
//! pairs whenever it is polled, so that the model and the views never know whether they
//! come from this machine's iceoryx2 ([`LocalSource`]) or from a remote host (a zenoh
//! source yields the same pairs with the host's name). The local source follows the
//! instances whose claims are held under the IPC root — rescanned every
//! [`RESCAN_EVERY`] — with one listener-less [`StatsReader`] each, polled on the caller's
//! clock: the services' stats threads are never asked to notify it.

use crate::model::Known;
use crate::TelemetryError;
use skyloop_runtime::guard::claim::{running_instances, RunningInstance};
use skyloop_runtime::stats::StatsReader;
use skyloop_shared_types::messages::StatsSource;
use skyloop_shared_types::telemetry::StatsReport;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How often the local source looks for instances that started or stopped.
pub const RESCAN_EVERY: Duration = Duration::from_secs(2);
/// The iceoryx2 node name of `top` and `list` in a loop's instance.
pub const NODE_NAME: &str = "skyloop-top";

/// Something that yields the reports of running loops.
pub trait ReportSource {
    /// Every report that arrived since the last call, oldest first per service, with the
    /// host it came from (`None`: this machine). A source yields a service's reports in
    /// the order they were published and never one twice.
    fn poll(&mut self) -> Result<Vec<(Option<String>, StatsReport)>, TelemetryError>;

    /// The instances the source knows run now, with why one cannot be read (shown until
    /// its stats come). Default: none beyond those that report.
    fn known(&self) -> Vec<Known> {
        Vec::new()
    }
}

/// One instance followed by the local source.
struct Followed {
    reader: Option<StatsReader>,
    /// The services whose claims are held (`plant`, `observer`, `controller`).
    services: Vec<StatsSource>,
    problem: Option<String>,
}

/// The instances of this machine's iceoryx2 root.
pub struct LocalSource {
    root: PathBuf,
    only: Option<String>,
    followed: BTreeMap<String, Followed>,
    last_scan: Option<Instant>,
    /// Set once a scan found none of the followed instances running any more.
    all_stopped: bool,
}

impl LocalSource {
    /// Follows the instances running under `root` (only `instance` when given).
    pub fn new(root: PathBuf, instance: Option<String>) -> Self {
        Self {
            root,
            only: instance,
            followed: BTreeMap::new(),
            last_scan: None,
            all_stopped: false,
        }
    }

    /// Looks at the claims now: opens a reader for each instance that started, and closes
    /// those of instances whose claims are all gone (after taking what they still hold).
    /// Returns those final reports.
    pub fn rescan(&mut self) -> Result<Vec<(Option<String>, StatsReport)>, TelemetryError> {
        self.last_scan = Some(Instant::now());
        let running: Vec<RunningInstance> = running_instances(&self.root)?
            .into_iter()
            .filter(|r| self.only.as_ref().is_none_or(|o| *o == r.instance))
            .collect();
        let mut out = Vec::new();
        let gone: Vec<String> = self
            .followed
            .keys()
            .filter(|name| !running.iter().any(|r| &r.instance == *name))
            .cloned()
            .collect();
        for name in gone {
            if let Some(mut f) = self.followed.remove(&name) {
                // A stopped service's last stats were sent before its claim went.
                poll_reader(&name, &mut f, &mut out);
            }
        }
        for r in &running {
            let services = r
                .roles
                .iter()
                .filter_map(|(role, _)| StatsSource::from_name(role))
                .collect();
            let f = self
                .followed
                .entry(r.instance.clone())
                .or_insert_with(|| Followed {
                    reader: None,
                    services: Vec::new(),
                    problem: None,
                });
            f.services = services;
            if f.reader.is_none() {
                match StatsReader::open(&r.instance, NODE_NAME) {
                    Ok(reader) => {
                        f.reader = Some(reader);
                        f.problem = None;
                    }
                    Err(e) => f.problem = Some(e.to_string()),
                }
            }
        }
        self.all_stopped = self.followed.is_empty();
        Ok(out)
    }

    /// True once a scan found nothing to follow (all stopped, or none ran).
    pub fn all_stopped(&self) -> bool {
        self.all_stopped
    }

    /// The instances followed now, with the services whose claims are held.
    pub fn followed(&self) -> impl Iterator<Item = (&str, &[StatsSource])> {
        self.followed
            .iter()
            .map(|(name, f)| (name.as_str(), f.services.as_slice()))
    }

    /// Polls every `every` until each followed service (a held claim) has sent stats, or
    /// `within` has passed; returns the `(instance, service)` pairs that sent nothing.
    pub fn gather(
        &mut self,
        within: Duration,
        every: Duration,
    ) -> Result<Vec<(String, StatsSource)>, TelemetryError> {
        let start = Instant::now();
        loop {
            self.poll()?;
            let silent: Vec<(String, StatsSource)> = self
                .followed()
                .flat_map(|(name, services)| {
                    services
                        .iter()
                        .filter(|&&s| self.latest(name, s).is_none())
                        .map(|&s| (name.to_string(), s))
                        .collect::<Vec<_>>()
                })
                .collect();
            if silent.is_empty() || start.elapsed() >= within {
                return Ok(silent);
            }
            std::thread::sleep(every.min(within.saturating_sub(start.elapsed())));
        }
    }

    /// The followed instances whose stats cannot be read, with why.
    pub fn problems(&self) -> impl Iterator<Item = (&str, &str)> {
        self.followed
            .iter()
            .filter_map(|(name, f)| Some((name.as_str(), f.problem.as_deref()?)))
    }

    /// Says on `diagnostics` why an instance's stats cannot be read (`--once`, `list`).
    pub fn say_problems(&self, diagnostics: &mut dyn Write) {
        for (instance, problem) in self.problems() {
            crate::say_diagnostic(
                diagnostics,
                format_args!("skyloop: cannot read the stats of instance `{instance}`: {problem}"),
            );
        }
    }

    /// The latest stats of `source` in `instance` received so far.
    pub fn latest(&self, instance: &str, source: StatsSource) -> Option<StatsReport> {
        let reader = self.followed.get(instance)?.reader.as_ref()?;
        reader
            .latest(source)
            .map(|stats| StatsReport::new(instance, stats))
    }
}

fn poll_reader(name: &str, f: &mut Followed, out: &mut Vec<(Option<String>, StatsReport)>) {
    let Some(reader) = &mut f.reader else {
        return;
    };
    if let Err(e) = reader.poll_each(|stats| out.push((None, StatsReport::new(name, stats)))) {
        f.problem = Some(e.to_string());
    }
}

impl ReportSource for LocalSource {
    fn poll(&mut self) -> Result<Vec<(Option<String>, StatsReport)>, TelemetryError> {
        let mut out = if self.last_scan.is_none_or(|t| t.elapsed() >= RESCAN_EVERY) {
            self.rescan()?
        } else {
            Vec::new()
        };
        for (name, f) in &mut self.followed {
            poll_reader(name, f, &mut out);
        }
        Ok(out)
    }

    fn known(&self) -> Vec<Known> {
        self.followed
            .iter()
            .map(|(name, f)| Known {
                host: None,
                instance: name.clone(),
                problem: f.problem.clone(),
            })
            .collect()
    }
}
