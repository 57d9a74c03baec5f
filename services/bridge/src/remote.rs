//! The reading side on another host: [`RemoteStats`] (every bridge's stats by host, what
//! `skyloop top --zenoh` shows) and [`RemoteListener`] (any key expression's samples, a
//! query's replies and the bridges alive: `skyloop bridge-listen`, scripts and tests).
//! Both are zenoh peers that connect to the given endpoints (retrying in the background
//! until a bridge is there) and listen on nothing.

use crate::endpoint::Endpoint;
use crate::error::BridgeError;
use crate::keys::{parse_stats_key, BRIDGES_ALL, STATS_ALL};
use crate::session::Network;
use skyloop_shared_types::telemetry::StatsReport;
use std::time::Duration;
use zenoh::handlers::{FifoChannel, FifoChannelHandler, RingChannel, RingChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// Stats messages a [`RemoteStats`] keeps between two polls; older ones are dropped (a
/// slow reader never holds up zenoh's receiving thread). 3 services × 64 hosts.
pub const REMOTE_STATS_BUFFER: usize = 192;
/// Samples a [`RemoteListener`] buffers.
pub const LISTENER_BUFFER: usize = 4096;

/// Every bridge's stats (`skyloop/*/*/stats/*`).
pub struct RemoteStats {
    subscriber: Subscriber<RingChannelHandler<Sample>>,
    malformed: u64,
    session: Session,
}

impl RemoteStats {
    /// Connects to `endpoints` and subscribes to every host's stats.
    pub fn connect(endpoints: &[Endpoint]) -> Result<Self, BridgeError> {
        let session = Network {
            connect: endpoints.to_vec(),
            listen: Vec::new(),
        }
        .open()?;
        let subscriber = session
            .declare_subscriber(STATS_ALL)
            .with(RingChannel::new(REMOTE_STATS_BUFFER))
            .wait()
            .map_err(|e| BridgeError::zenoh("subscribing to the stats", e))?;
        Ok(Self {
            subscriber,
            malformed: 0,
            session,
        })
    }

    /// Every stats message received since the last poll, oldest first, with the host of
    /// its key. A sample whose key or JSON is not a stats report is skipped and counted
    /// ([`RemoteStats::malformed`]).
    pub fn poll(&mut self) -> Vec<(String, StatsReport)> {
        let mut out = Vec::new();
        while let Ok(Some(sample)) = self.subscriber.try_recv() {
            match stats_of(&sample) {
                Some(pair) => out.push(pair),
                None => self.malformed += 1,
            }
        }
        out
    }

    /// Samples skipped because they were not stats reports.
    pub fn malformed(&self) -> u64 {
        self.malformed
    }

    /// zenoh peers connected now (0: no bridge reached yet).
    pub fn peers(&self) -> usize {
        self.session.info().peers_zid().wait().count()
    }
}

fn stats_of(sample: &Sample) -> Option<(String, StatsReport)> {
    let (host, _, _) = parse_stats_key(sample.key_expr().as_str())?;
    let report = serde_json::from_slice(&sample.payload().to_bytes()).ok()?;
    Some((host.to_string(), report))
}

/// One sample received.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RemoteSample {
    /// Its key.
    pub key: String,
    /// Its payload (JSON, from a bridge).
    pub payload: Vec<u8>,
}

/// One reply to a query.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RemoteReply {
    /// An answer.
    Sample(RemoteSample),
    /// An error reply, its payload.
    Error(Vec<u8>),
}

/// A subscriber on any key expression, a querier and a lister of bridges.
pub struct RemoteListener {
    subscriber: Option<Subscriber<FifoChannelHandler<Sample>>>,
    session: Session,
}

impl RemoteListener {
    /// Opens a session on `network`.
    pub fn connect(network: &Network) -> Result<Self, BridgeError> {
        Ok(Self {
            subscriber: None,
            session: network.open()?,
        })
    }

    /// Subscribes to `key_expr` (replacing an earlier subscription).
    pub fn subscribe(&mut self, key_expr: &str) -> Result<(), BridgeError> {
        let key = key(key_expr)?;
        self.subscriber = Some(
            self.session
                .declare_subscriber(key)
                .with(FifoChannel::new(LISTENER_BUFFER))
                .wait()
                .map_err(|e| BridgeError::zenoh("subscribing", e))?,
        );
        Ok(())
    }

    /// The next sample of the subscription, waiting up to `timeout`; `None` when none came
    /// (or there is no subscription).
    pub fn recv_timeout(&self, timeout: Duration) -> Option<RemoteSample> {
        let Some(subscriber) = &self.subscriber else {
            std::thread::sleep(timeout);
            return None;
        };
        match subscriber.recv_timeout(timeout) {
            Ok(Some(sample)) => Some(RemoteSample {
                key: sample.key_expr().as_str().to_string(),
                payload: sample.payload().to_bytes().into_owned(),
            }),
            _ => None,
        }
    }

    /// Queries `key_expr` and collects the replies that come within `timeout`.
    pub fn query(
        &self,
        key_expr: &str,
        timeout: Duration,
    ) -> Result<Vec<RemoteReply>, BridgeError> {
        let key = key(key_expr)?;
        let replies = self
            .session
            .get(key)
            .timeout(timeout)
            .wait()
            .map_err(|e| BridgeError::zenoh("querying", e))?;
        let mut out = Vec::new();
        while let Ok(reply) = replies.recv() {
            out.push(match reply.result() {
                Ok(sample) => RemoteReply::Sample(RemoteSample {
                    key: sample.key_expr().as_str().to_string(),
                    payload: sample.payload().to_bytes().into_owned(),
                }),
                Err(error) => RemoteReply::Error(error.payload().to_bytes().into_owned()),
            });
        }
        Ok(out)
    }

    /// The keys of the bridges alive now (their liveliness tokens, `skyloop/*/*/bridge`).
    pub fn bridges(&self, timeout: Duration) -> Result<Vec<String>, BridgeError> {
        let replies = self
            .session
            .liveliness()
            .get(BRIDGES_ALL)
            .timeout(timeout)
            .wait()
            .map_err(|e| BridgeError::zenoh("listing the bridges", e))?;
        let mut out = Vec::new();
        while let Ok(reply) = replies.recv() {
            if let Ok(sample) = reply.result() {
                out.push(sample.key_expr().as_str().to_string());
            }
        }
        out.sort();
        Ok(out)
    }

    /// zenoh peers connected now (0: no bridge reached yet).
    pub fn peers(&self) -> usize {
        self.session.info().peers_zid().wait().count()
    }

    /// Closes the session.
    pub fn close(self) -> Result<(), BridgeError> {
        drop(self.subscriber);
        self.session
            .close()
            .wait()
            .map_err(|e| BridgeError::zenoh("closing the session", e))
    }
}

fn key(key_expr: &str) -> Result<zenoh::key_expr::KeyExpr<'static>, BridgeError> {
    zenoh::key_expr::KeyExpr::try_from(key_expr.to_string()).map_err(|e| BridgeError::Key {
        key: crate::endpoint::cut(key_expr),
        reason: crate::error::zenoh_message(e),
    })
}
