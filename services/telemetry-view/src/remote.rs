//! `skyloop top --zenoh ENDPOINT`: the reports of other hosts' loops, as their bridges
//! (`skyloop bridge`) publish them under `skyloop/<host>/<instance>/stats/<service>`. A
//! [`ZenohSource`] is a [`ReportSource`] like the local one, so the screen, the model and
//! `--json` are the same; only the host of each report is set (the key's `<host>`), and
//! there is no claim to scan: an instance is known by its stats, and one whose bridge
//! stops is shown stale, as a local service that goes silent.

use crate::model::Known;
use crate::source::ReportSource;
use crate::TelemetryError;
use skyloop_bridge::{Endpoint, RemoteStats};
use skyloop_shared_types::telemetry::StatsReport;

/// The stats of every bridge the endpoints lead to.
pub struct ZenohSource {
    stats: RemoteStats,
    only: Option<String>,
    endpoints: String,
}

impl ZenohSource {
    /// Connects to `endpoints` (retried in the background until a bridge is there) and
    /// follows every instance they show (only `instance` when given).
    pub fn connect(
        endpoints: &[Endpoint],
        instance: Option<String>,
    ) -> Result<Self, TelemetryError> {
        let stats = RemoteStats::connect(endpoints)?;
        Ok(Self {
            stats,
            only: instance,
            endpoints: endpoints
                .iter()
                .map(Endpoint::as_str)
                .collect::<Vec<_>>()
                .join(", "),
        })
    }

    /// The endpoints, for the screen's footer and the messages (`zenoh tcp/…, tcp/…`).
    pub fn label(&self) -> String {
        format!("zenoh {}", self.endpoints)
    }

    /// zenoh peers connected now (0: no bridge reached yet).
    pub fn peers(&self) -> usize {
        self.stats.peers()
    }

    /// Samples under the stats keys that were no stats report (a foreign publisher).
    pub fn malformed(&self) -> u64 {
        self.stats.malformed()
    }
}

impl ReportSource for ZenohSource {
    fn poll(&mut self) -> Result<Vec<(Option<String>, StatsReport)>, TelemetryError> {
        Ok(self
            .stats
            .poll()
            .into_iter()
            .filter(|(_, r)| self.only.as_ref().is_none_or(|o| *o == r.instance))
            .map(|(host, r)| (Some(host), r))
            .collect())
    }

    fn known(&self) -> Vec<Known> {
        Vec::new()
    }
}
