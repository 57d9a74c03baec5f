//! What the bridge has forwarded, counted with relaxed atomics by the threads that do it,
//! read once a second for the info message and systemd's `STATUS=` line (and by the
//! benchmark: bytes per second on the wire).

use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};

/// The bridge's counters, shared by its threads.
#[derive(Debug, Default)]
pub struct BridgeCounters {
    stats: AtomicU64,
    estimates: AtomicU64,
    commands: AtomicU64,
    payload_bytes: AtomicU64,
    publish_errors: AtomicU64,
    receive_errors: AtomicU64,
    queries: AtomicU64,
    query_errors: AtomicU64,
}

/// One reading of [`BridgeCounters`] (also the `counters` of the info message).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CountersSnapshot {
    /// Stats messages forwarded.
    pub stats: u64,
    /// Estimates forwarded.
    pub estimates: u64,
    /// Commands forwarded.
    pub commands: u64,
    /// JSON bytes handed to zenoh (payloads only, every key), bytes.
    pub payload_bytes: u64,
    /// Publications zenoh refused (a sample dropped for congestion is not one: zenoh
    /// drops those silently).
    pub publish_errors: u64,
    /// iceoryx2 receive errors (the sample is lost; the reader goes on).
    pub receive_errors: u64,
    /// Law-status queries answered (with the status or an error reply).
    pub queries: u64,
    /// Of those, answered with an error reply (no controller, timeout, …).
    pub query_errors: u64,
}

/// Which counter a forwarded message adds to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Forwarded {
    /// A stats message.
    Stats,
    /// An estimate.
    Estimate,
    /// A command.
    Command,
    /// The info message (bytes only).
    Info,
}

impl BridgeCounters {
    /// Counts one message of `kind`, `bytes` long, handed to zenoh.
    pub fn forwarded(&self, kind: Forwarded, bytes: usize) {
        let counter = match kind {
            Forwarded::Stats => Some(&self.stats),
            Forwarded::Estimate => Some(&self.estimates),
            Forwarded::Command => Some(&self.commands),
            Forwarded::Info => None,
        };
        if let Some(c) = counter {
            c.fetch_add(1, Ordering::Relaxed);
        }
        self.payload_bytes
            .fetch_add(bytes as u64, Ordering::Relaxed);
    }

    /// Counts a publication zenoh refused.
    pub fn publish_failed(&self) {
        self.publish_errors.fetch_add(1, Ordering::Relaxed);
    }

    /// Counts an iceoryx2 receive error.
    pub fn receive_failed(&self) {
        self.receive_errors.fetch_add(1, Ordering::Relaxed);
    }

    /// Counts a query answered; `ok` false for an error reply.
    pub fn answered(&self, ok: bool) {
        self.queries.fetch_add(1, Ordering::Relaxed);
        if !ok {
            self.query_errors.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The counters now.
    pub fn snapshot(&self) -> CountersSnapshot {
        let r = |c: &AtomicU64| c.load(Ordering::Relaxed);
        CountersSnapshot {
            stats: r(&self.stats),
            estimates: r(&self.estimates),
            commands: r(&self.commands),
            payload_bytes: r(&self.payload_bytes),
            publish_errors: r(&self.publish_errors),
            receive_errors: r(&self.receive_errors),
            queries: r(&self.queries),
            query_errors: r(&self.query_errors),
        }
    }
}
