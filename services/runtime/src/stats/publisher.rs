//! The writer of a service's stats topic (`<instance>/stats/<service>`), on the
//! supervision thread's own node (ports are not `Send`, so they are made on the thread
//! that uses them). Telemetry never stops a service: a failure to open or publish is
//! logged once and the service carries on.

use crate::ports::{Ipc, Sender};
use crate::service::Role;
use skyloop_shared_types::messages::{Stats, StatsSource, Topic};

/// The stats source of `role`.
pub fn stats_source(role: Role) -> StatsSource {
    match role {
        Role::Plant => StatsSource::Plant,
        Role::Observer => StatsSource::Observer,
        Role::Controller => StatsSource::Controller,
    }
}

/// Publishes one service's [`Stats`].
pub struct StatsPublisher {
    // The sender before the node: ports go before their node.
    sender: Option<Sender<Stats>>,
    _ipc: Option<Ipc>,
    warned: bool,
}

impl StatsPublisher {
    /// Opens `role`'s stats topic in `instance` (node `<role>-stats`).
    pub fn open(instance: &str, role: Role) -> Self {
        let node = format!("{}-stats", role.name());
        let opened = Ipc::new(instance, &node).and_then(|ipc| {
            let sender = ipc.sender(Topic::Stats(stats_source(role)))?;
            Ok((ipc, sender))
        });
        match opened {
            Ok((ipc, sender)) => Self {
                sender: Some(sender),
                _ipc: Some(ipc),
                warned: false,
            },
            Err(e) => {
                tracing::warn!("no stats topic: {e}");
                Self {
                    sender: None,
                    _ipc: None,
                    warned: true,
                }
            }
        }
    }

    /// Publishes `stats` (a failure is logged once).
    pub fn publish(&mut self, stats: &Stats) {
        if let Some(sender) = &self.sender {
            if let Err(e) = sender.send(*stats) {
                if !self.warned {
                    tracing::warn!("stats not published: {e}");
                    self.warned = true;
                }
            }
        }
    }
}
