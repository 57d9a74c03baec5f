//! A reader of one instance's stats topics for the tools beside the loop (`skyloop top`,
//! the zenoh bridge): listener-less subscribers ([`Ipc::polling_receiver`]), so that the
//! services' stats threads are never asked to notify it, polled on the reader's own clock.
//! The topics keep a short history, so a reader that opens late has the latest stats of
//! each running service at its first poll.

use crate::ports::{Ipc, PortError, Receiver, TransferError};
use skyloop_shared_types::messages::{Stats, StatsSource, Topic};

/// The latest [`Stats`] of each service of one instance.
pub struct StatsReader {
    // Receivers before the node: ports go before their node.
    receivers: Vec<(StatsSource, Receiver<Stats>)>,
    latest: [Option<Stats>; 3],
    received: u64,
    ipc: Ipc,
}

impl StatsReader {
    /// Opens `instance`'s three stats topics on a node named `node` (in the IPC root of
    /// the environment, like the services).
    pub fn open(instance: &str, node: &str) -> Result<Self, PortError> {
        let ipc = Ipc::new(instance, node)?;
        let receivers = StatsSource::ALL
            .iter()
            .map(|&s| Ok((s, ipc.polling_receiver::<Stats>(Topic::Stats(s))?)))
            .collect::<Result<_, PortError>>()?;
        Ok(Self {
            receivers,
            latest: [None; 3],
            received: 0,
            ipc,
        })
    }

    /// The instance read.
    pub fn instance(&self) -> &str {
        self.ipc.names().instance()
    }

    /// Takes every stats message waiting, calling `each` with every one in order (a
    /// sparkline wants them all), and keeps the latest per service; returns how many.
    pub fn poll_each(&mut self, mut each: impl FnMut(&Stats)) -> Result<usize, TransferError> {
        let mut n = 0;
        for (source, rx) in &self.receivers {
            while let Some(stats) = rx.try_receive()? {
                each(&stats);
                self.latest[slot(*source)] = Some(stats);
                n += 1;
            }
        }
        self.received += n as u64;
        Ok(n)
    }

    /// [`StatsReader::poll_each`] keeping only the latest.
    pub fn poll(&mut self) -> Result<usize, TransferError> {
        self.poll_each(|_| {})
    }

    /// The latest stats of `source` received so far.
    pub fn latest(&self, source: StatsSource) -> Option<&Stats> {
        self.latest[slot(source)].as_ref()
    }

    /// Stats messages received so far.
    pub fn received(&self) -> u64 {
        self.received
    }
}

fn slot(source: StatsSource) -> usize {
    match source {
        StatsSource::Plant => 0,
        StatsSource::Observer => 1,
        StatsSource::Controller => 2,
    }
}
