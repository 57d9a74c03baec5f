//! The bridge's reading side: one thread with its own iceoryx2 nodes and listener-less
//! subscribers ([`StatsReader`], [`Ipc::polling_receiver`]) on the instance's stats,
//! estimate and command topics, polled on its own absolute clock every [`POLL_NS`]. The
//! loop's writers never notify it, so it adds nothing to the loop's path; it copies each
//! message out of shared memory, keeps every stats message and every Nth estimate and
//! command ([`Decimation`]), turns them into JSON and hands them to zenoh, whose
//! congestion control `Drop` throws a sample away rather than wait for a slow network.
//!
//! The subscribers follow their topic's writer across restarts (a [`Receiver`] follows
//! the next publisher once the one it followed has gone), so the same bridge forwards the
//! services of a loop that was stopped and started again.
//!
//! [`Receiver`]: skyloop_runtime::ports::Receiver

use crate::counters::{BridgeCounters, Forwarded};
use crate::decimate::Decimation;
use crate::error::BridgeError;
use crate::payload::{CommandSample, EstimateSample};
use serde::Serialize;
use skyloop_runtime::clock::{now_ns, sleep_until_ns};
use skyloop_runtime::ports::{Ipc, Receiver, TransferError};
use skyloop_runtime::shutdown::Shutdown;
use skyloop_runtime::stats::StatsReader;
use skyloop_shared_types::messages::{Command, Estimate, StatsSource, Topic};
use skyloop_shared_types::telemetry::StatsReport;
use std::sync::mpsc::Sender;
use std::sync::Arc;
use zenoh::pubsub::Publisher;
use zenoh::Wait;

/// The polling period, ns: 100 Hz, twice the default forwarded rate, and ≈ 25 times less
/// than a subscriber buffer holds at 1 kHz (256 samples), so nothing overflows between
/// two polls even when the reader is late by a scheduler's time slice or two.
pub const POLL_NS: u64 = 10_000_000;
/// The iceoryx2 node name of the bridge's reader.
pub const NODE_NAME: &str = "skyloop-bridge";

/// Where the forwarded messages go.
pub struct Outlets {
    /// Per stats source, in [`StatsSource::ALL`] order.
    pub stats: [Publisher<'static>; 3],
    /// Decimated estimates.
    pub estimate: Publisher<'static>,
    /// Decimated commands.
    pub command: Publisher<'static>,
}

/// What the thread needs.
pub struct Forwarder {
    /// The loop instance.
    pub instance: String,
    /// Which ticks to forward.
    pub decimation: Decimation,
    /// The publishers.
    pub outlets: Outlets,
    /// Shared counters.
    pub counters: Arc<BridgeCounters>,
    /// Set to stop.
    pub stop: Shutdown,
}

struct Taps {
    estimate: Receiver<Estimate>,
    command: Receiver<Command>,
    stats: StatsReader,
    // The node after its ports.
    _ipc: Ipc,
}

impl Forwarder {
    /// Opens the subscribers, reports on `ready`, then forwards until the stop flag.
    pub fn run(self, ready: Sender<Result<(), String>>) -> Result<(), BridgeError> {
        let mut taps = match self.open() {
            Ok(t) => {
                let _ = ready.send(Ok(()));
                t
            }
            Err(e) => {
                let _ = ready.send(Err(e.to_string()));
                return Err(e);
            }
        };
        let mut next_ns = now_ns();
        while !self.stop.requested() {
            self.forward_stats(&mut taps.stats);
            self.forward(&taps.estimate, Forwarded::Estimate, |e, t| {
                self.decimation
                    .keeps(e.header.tick)
                    .then(|| serde_json::to_vec(&EstimateSample::new(&self.instance, e, t)))
            });
            self.forward(&taps.command, Forwarded::Command, |c, t| {
                self.decimation
                    .keeps(c.header.tick)
                    .then(|| serde_json::to_vec(&CommandSample::new(&self.instance, c, t)))
            });
            // Absolute periods; after a stall, the next period from now (no burst).
            next_ns = (next_ns + POLL_NS).max(now_ns());
            let _ = sleep_until_ns(next_ns);
        }
        Ok(())
    }

    fn open(&self) -> Result<Taps, BridgeError> {
        let ipc = Ipc::new(&self.instance, NODE_NAME)?;
        let estimate = ipc.polling_receiver(Topic::Estimate)?;
        let command = ipc.polling_receiver(Topic::Command)?;
        let stats = StatsReader::open(&self.instance, NODE_NAME)?;
        Ok(Taps {
            estimate,
            command,
            stats,
            _ipc: ipc,
        })
    }

    fn forward_stats(&self, reader: &mut StatsReader) {
        let polled = reader.poll_each(|stats| {
            let report = StatsReport::new(&self.instance, stats);
            let slot = StatsSource::ALL
                .iter()
                .position(|s| *s == stats.source)
                .expect("every source is in ALL");
            self.put(&self.outlets.stats[slot], Forwarded::Stats, &report);
        });
        if let Err(e) = polled {
            self.receive_failed(e);
        }
    }

    /// Takes every waiting message of `rx`; those `encode` keeps go to the outlet.
    fn forward<T: skyloop_runtime::ports::Message>(
        &self,
        rx: &Receiver<T>,
        kind: Forwarded,
        encode: impl Fn(&T, u64) -> Option<serde_json::Result<Vec<u8>>>,
    ) {
        let outlet = match kind {
            Forwarded::Estimate => &self.outlets.estimate,
            _ => &self.outlets.command,
        };
        loop {
            match rx.try_receive() {
                Ok(Some(message)) => {
                    if let Some(Ok(bytes)) = encode(&message, now_ns()) {
                        self.put_bytes(outlet, kind, bytes);
                    }
                }
                Ok(None) => return,
                Err(e) => {
                    self.receive_failed(e);
                    return;
                }
            }
        }
    }

    fn put(&self, outlet: &Publisher<'static>, kind: Forwarded, value: &impl Serialize) {
        if let Ok(bytes) = serde_json::to_vec(value) {
            self.put_bytes(outlet, kind, bytes);
        }
    }

    fn put_bytes(&self, outlet: &Publisher<'static>, kind: Forwarded, bytes: Vec<u8>) {
        let len = bytes.len();
        match outlet.put(bytes).wait() {
            Ok(()) => self.counters.forwarded(kind, len),
            Err(e) => {
                self.counters.publish_failed();
                tracing::debug!("zenoh refused a publication on {}: {e}", outlet.key_expr());
            }
        }
    }

    fn receive_failed(&self, e: TransferError) {
        self.counters.receive_failed();
        let n = self.counters.snapshot().receive_errors;
        // The first, then one in a thousand: an error that repeats every poll is not
        // logged a hundred times a second.
        if n == 1 || n.is_multiple_of(1000) {
            tracing::warn!(
                "reading instance `{}` failed ({n} so far): {e}",
                self.instance
            );
        }
    }
}
