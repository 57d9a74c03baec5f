//! [`Bridge`]: one loop instance's telemetry on zenoh. It opens the session, declares a
//! publisher per key (congestion control `Drop`, low priority: telemetry yields to
//! anything else on the link), the law-status queryable and a liveliness token, starts
//! the reading thread ([`crate::forward`]) and the query thread ([`crate::law_status`]),
//! and publishes its [`BridgeInfo`] once a second from the caller's thread.

use crate::counters::{BridgeCounters, CountersSnapshot, Forwarded};
use crate::decimate::Decimation;
use crate::error::BridgeError;
use crate::forward::{Forwarder, Outlets, POLL_NS};
use crate::keys::InstanceKeys;
use crate::payload::{BridgeInfo, RatesReport, BRIDGE_SCHEMA};
use crate::session::Network;
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::messages::StatsSource;
use std::sync::mpsc;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

/// What a bridge forwards, and where.
#[derive(Debug, Clone)]
pub struct BridgeConfig {
    /// Host and instance: the keys.
    pub keys: InstanceKeys,
    /// Endpoints.
    pub network: Network,
    /// `--rate-hz` as asked, Hz.
    pub rate_hz: f64,
    /// The loop's tick, s (the vehicle configuration's `tick_period_s`).
    pub tick_period_s: f64,
}

impl BridgeConfig {
    /// The decimation of estimates and commands.
    pub fn decimation(&self) -> Decimation {
        Decimation::new(self.rate_hz, self.tick_period_s)
    }
}

/// A running bridge.
pub struct Bridge {
    config: BridgeConfig,
    counters: Arc<BridgeCounters>,
    stop: Shutdown,
    threads: Vec<(&'static str, JoinHandle<Result<(), BridgeError>>)>,
    info: Publisher<'static>,
    token: Option<LivelinessToken>,
    started: Instant,
    started_unix_s: f64,
    // Last: the session outlives everything declared on it.
    session: Session,
}

fn publisher(session: &Session, key: String) -> Result<Publisher<'static>, BridgeError> {
    session
        .declare_publisher(key)
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::DataLow)
        .wait()
        .map_err(|e| BridgeError::zenoh("declaring a publisher", e))
}

impl Bridge {
    /// Opens the session and starts forwarding; returns once the reader has subscribed to
    /// the instance's topics (an instance that cannot be opened is an error here).
    pub fn start(config: BridgeConfig) -> Result<Self, BridgeError> {
        let session = config.network.open()?;
        let keys = &config.keys;
        let outlets = Outlets {
            stats: [
                publisher(&session, keys.stats(StatsSource::Plant))?,
                publisher(&session, keys.stats(StatsSource::Observer))?,
                publisher(&session, keys.stats(StatsSource::Controller))?,
            ],
            estimate: publisher(&session, keys.estimate())?,
            command: publisher(&session, keys.command())?,
        };
        let info = publisher(&session, keys.bridge())?;
        let queryable = session
            .declare_queryable(keys.law_status())
            .wait()
            .map_err(|e| BridgeError::zenoh("declaring the law-status queryable", e))?;
        let counters = Arc::new(BridgeCounters::default());
        let stop = Shutdown::never();
        let instance = keys.instance().to_string();

        let (ready_tx, ready_rx) = mpsc::channel();
        let forwarder = Forwarder {
            instance: instance.clone(),
            decimation: config.decimation(),
            outlets,
            counters: Arc::clone(&counters),
            stop: stop.clone(),
        };
        let spawn_err = |thread, e: std::io::Error| BridgeError::Thread {
            thread,
            detail: e.to_string(),
        };
        let reader = std::thread::Builder::new()
            .name("bridge-read".into())
            .spawn(move || forwarder.run(ready_tx))
            .map_err(|e| spawn_err("reader", e))?;
        let mut threads = vec![("reader", reader)];
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(_)) | Err(_) => {
                stop.request();
                let (_, reader) = threads.pop().expect("the reader");
                return Err(match reader.join() {
                    Ok(Err(e)) => e,
                    _ => BridgeError::Thread {
                        thread: "reader",
                        detail: "died while subscribing".into(),
                    },
                });
            }
        }
        let law = {
            let (counters, stop) = (Arc::clone(&counters), stop.clone());
            std::thread::Builder::new()
                .name("bridge-law".into())
                .spawn(move || crate::law_status::serve(instance, queryable, counters, stop))
                .map_err(|e| spawn_err("law-status", e))?
        };
        threads.push(("law-status", law));
        let token = session
            .liveliness()
            .declare_token(keys.bridge())
            .wait()
            .map_err(|e| BridgeError::zenoh("declaring the liveliness token", e))?;
        let started_unix_s = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0);
        Ok(Self {
            config,
            counters,
            stop,
            threads,
            info,
            token: Some(token),
            started: Instant::now(),
            started_unix_s,
            session,
        })
    }

    /// The counters now.
    pub fn counters(&self) -> CountersSnapshot {
        self.counters.snapshot()
    }

    /// The info message now.
    pub fn info(&self) -> BridgeInfo {
        let d = self.config.decimation();
        let list = |e: &[crate::Endpoint]| e.iter().map(|e| e.to_string()).collect();
        BridgeInfo {
            schema: BRIDGE_SCHEMA.to_string(),
            host: self.config.keys.host().to_string(),
            instance: self.config.keys.instance().to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            pid: std::process::id(),
            started_unix_s: self.started_unix_s,
            uptime_s: self.started.elapsed().as_secs_f64(),
            rates: RatesReport {
                requested_hz: self.config.rate_hz,
                every_ticks: d.every_ticks(),
                estimate_command_hz: d.rate_hz(self.config.tick_period_s),
                stats_hz: 1.0,
                poll_hz: 1e9 / POLL_NS as f64,
            },
            listen: list(&self.config.network.listen),
            connect: list(&self.config.network.connect),
            counters: self.counters(),
        }
    }

    /// Publishes the info message (dropped, like everything, on a congested link).
    pub fn publish_info(&self) -> Result<(), BridgeError> {
        let bytes = serde_json::to_vec(&self.info()).expect("the info message is JSON");
        let len = bytes.len();
        self.info
            .put(bytes)
            .wait()
            .map_err(|e| BridgeError::zenoh("publishing the info message", e))?;
        self.counters.forwarded(Forwarded::Info, len);
        Ok(())
    }

    /// Forwards until `shutdown` (a signal), publishing the info message and calling
    /// `each_second` once a second; a thread that ends by itself is an error. Then stops.
    pub fn run(
        mut self,
        shutdown: &Shutdown,
        mut each_turn: impl FnMut(&CountersSnapshot),
    ) -> Result<(), BridgeError> {
        const TURN: Duration = Duration::from_millis(100);
        let mut next_info = Instant::now();
        let mut failure = None;
        while !shutdown.requested() {
            if Instant::now() >= next_info {
                if let Err(e) = self.publish_info() {
                    tracing::warn!("{e}");
                }
                next_info += Duration::from_secs(1);
            }
            each_turn(&self.counters());
            if let Some(i) = self.threads.iter().position(|(_, t)| t.is_finished()) {
                let (name, thread) = self.threads.remove(i);
                failure = Some(match thread.join() {
                    Ok(Err(e)) => e,
                    Ok(Ok(())) => BridgeError::Thread {
                        thread: name,
                        detail: "ended by itself".into(),
                    },
                    Err(_) => BridgeError::Thread {
                        thread: name,
                        detail: "panicked".into(),
                    },
                });
                break;
            }
            std::thread::sleep(TURN);
        }
        let stopped = self.stop();
        match failure {
            Some(e) => Err(e),
            None => stopped,
        }
    }

    /// Stops the threads, withdraws the liveliness token and closes the session.
    pub fn stop(&mut self) -> Result<(), BridgeError> {
        self.stop.request();
        let mut result = Ok(());
        for (name, thread) in self.threads.drain(..) {
            match thread.join() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => result = Err(e),
                Err(_) => {
                    result = Err(BridgeError::Thread {
                        thread: name,
                        detail: "panicked".into(),
                    })
                }
            }
        }
        if let Some(token) = self.token.take() {
            let _ = token.undeclare().wait();
        }
        self.session
            .close()
            .wait()
            .map_err(|e| BridgeError::zenoh("closing the session", e))?;
        result
    }
}

impl Drop for Bridge {
    /// A bridge dropped without [`Bridge::stop`] still ends its threads (at their next
    /// turn).
    fn drop(&mut self) {
        self.stop.request();
    }
}
