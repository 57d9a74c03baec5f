//! The IPC floor: an iceoryx2 ping-pong between two processes, each pinned to a CPU, that
//! measures the one-way latency of exactly the mechanism one hop of the loop uses — a
//! publish-subscribe sample is sent, the paired event is notified, and the receiver,
//! blocked on the event's listener, wakes and takes the sample ([`skyloop_runtime::ports`]).
//!
//! The ping side publishes [`Measurement`]s on [`Topic::Measurement`] (header `tick` = the
//! sequence number, `publish_ns` = the send stamp) and waits for the replies on
//! [`Topic::Command`]; the pong side waits on [`Topic::Measurement`] and answers every
//! measurement at once with a [`Command`] of the same tick (header copied forward,
//! `input_arrival_ns` = its arrival stamp, `publish_ns` = its send stamp). Both use the
//! project's topics, message types and ports, under a dedicated instance name so that the
//! floor never collides with a running loop.
//!
//! Per round trip two one-way values are recorded (ping → pong:
//! `pong.input_arrival_ns − ping.publish_ns`; pong → ping: `arrival − pong.publish_ns`;
//! all stamps are CLOCK_MONOTONIC on one machine, so they compare across processes), and
//! the round trip `arrival − ping.publish_ns`. Pings are released on an absolute grid
//! (`t_0 + k·T`, like the loop's ticks); the first [`WARMUP_ROUND_TRIPS`] are discarded.
//!
//! The harness runs the pong as a second process ([`run_pong`]) and the ping in its own
//! ([`run_ping`]); [`measure_with_thread`] runs both in one process, for tests.

use hdrhistogram::Histogram;
use skyloop_runtime::clock::{now_ns, sleep_until_ns};
use skyloop_runtime::ports::{
    remove_instance_leftovers, Ipc, PortError, Receiver, Sender, TransferError, Wake,
};
use skyloop_runtime::realtime::{self, RealtimeSettings};
use skyloop_shared_types::messages::{
    Command, CommandStatus, Measurement, MessageHeader, ServiceNames, Topic, SENSOR_CHANNELS,
};
use skyloop_shared_types::VehicleState;
use std::time::Duration;

/// Round trips run and discarded before measuring.
pub const WARMUP_ROUND_TRIPS: u64 = 100;
/// The default ping period: the loop's 1 kHz tick, ns.
pub const DEFAULT_PERIOD_NS: u64 = 1_000_000;
/// The default number of measured round trips.
pub const DEFAULT_SAMPLES: u64 = 10_000;
/// How long the ping waits for the pong to connect.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);
/// How long the ping waits for one reply before counting it lost. Generous on purpose:
/// a listener's timed wait has a granularity of milliseconds, so a timeout is a lost
/// reply, never a measurement.
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(1);
/// A `stop_after` for [`run_pong`] that outlasts the ping's connect timeout and any gap
/// between two pings (a lost reply included).
pub const DEFAULT_PONG_STOP_AFTER: Duration = Duration::from_secs(15);

/// Node name of the ping side.
const PING_NODE: &str = "floor-ping";
/// Node name of the pong side.
const PONG_NODE: &str = "floor-pong";
/// Largest value the histograms hold (larger ones saturate), ns.
const HIGHEST_NS: u64 = 10_000_000_000;
/// Significant figures of the histograms.
const SIGNIFICANT_FIGURES: u8 = 3;
/// The pong's longest single wait, so that it notices a departed ping.
const PONG_WAIT_SLICE: Duration = Duration::from_millis(100);
/// How long the pong, done, keeps its ports open for the ping to take the last reply
/// (a subscriber drops what a departed publisher delivered).
const PONG_LINGER: Duration = Duration::from_secs(2);
/// How long the ping side retries the clean-up while the pong's node is still alive.
const CLEANUP_WAIT: Duration = Duration::from_secs(2);
/// Poll interval of the connect and clean-up waits (set-up only, not the measurement).
const POLL_NS: u64 = 1_000_000;

/// What to measure, and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FloorConfig {
    /// iceoryx2 instance of the ping-pong (its file prefix); use a dedicated one, e.g.
    /// [`floor_instance`], never a running loop's.
    pub instance: String,
    /// CPU the ping side pins itself to.
    pub ping_cpu: Option<usize>,
    /// CPU the pong side pins itself to.
    pub pong_cpu: Option<usize>,
    /// Measured round trips (after the warm-up of [`WARMUP_ROUND_TRIPS`]).
    pub samples: u64,
    /// Period of the pings, ns.
    pub period_ns: u64,
    /// SCHED_FIFO priority of both sides; refused by the OS, it is a warning.
    pub fifo_priority: Option<u8>,
}

impl FloorConfig {
    /// The defaults in `instance`: [`DEFAULT_SAMPLES`] at [`DEFAULT_PERIOD_NS`], no
    /// pinning, the default scheduler.
    pub fn new(instance: impl Into<String>) -> Self {
        Self {
            instance: instance.into(),
            ping_cpu: None,
            pong_cpu: None,
            samples: DEFAULT_SAMPLES,
            period_ns: DEFAULT_PERIOD_NS,
            fifo_priority: None,
        }
    }

    /// Pings sent in all: the warm-up and the measured ones.
    pub fn total_pings(&self) -> u64 {
        WARMUP_ROUND_TRIPS + self.samples
    }

    fn validate(&self) -> Result<(), FloorError> {
        ServiceNames::new(&self.instance).map_err(FloorError::InvalidConfig)?;
        if self.samples == 0 {
            return Err(FloorError::InvalidConfig(
                "the number of samples must be at least 1".into(),
            ));
        }
        if self.period_ns == 0 {
            return Err(FloorError::InvalidConfig(
                "the ping period must be at least 1 ns".into(),
            ));
        }
        Ok(())
    }
}

/// The dedicated instance name of this process's floor, `skyloop-floor-<pid>`.
pub fn floor_instance() -> String {
    format!("skyloop-floor-{}", std::process::id())
}

/// Replies that may be lost (warm-up included) before the run fails: 1 % of the samples,
/// at least 1.
pub fn loss_limit(samples: u64) -> u64 {
    (samples / 100).max(1)
}

/// What a floor run measured.
#[derive(Debug, Clone)]
pub struct FloorResult {
    /// One-way latency of a hop, both directions, ns: two values per measured round trip
    /// that got its reply, `2 · (samples − lost)` in all.
    pub one_way_ns: Histogram<u64>,
    /// Round trip (ping publish → reply taken), ns, one value per measured round trip.
    pub round_trip_ns: Histogram<u64>,
    /// Measured pings that got no reply within [`REPLY_TIMEOUT`].
    pub lost: u64,
    /// Warm-up pings that got no reply (not part of any histogram).
    pub warmup_lost: u64,
    /// What the OS refused (pinning, SCHED_FIFO), one line each; the run went on.
    pub warnings: Vec<String>,
}

/// Relative resolution of the floor's histograms (three significant digits), with a
/// factor of two for comparing two of their values.
pub const HISTOGRAM_RESOLUTION: f64 = 2e-3;

/// p50, p99 and the extremes of one latency, µs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LatencyStats {
    /// Values.
    pub count: u64,
    /// Smallest, µs.
    pub min_us: f64,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

impl LatencyStats {
    /// The statistics of a histogram in ns (all zero when it is empty).
    pub fn of(histogram: &Histogram<u64>) -> Self {
        let us = |ns: u64| ns as f64 / 1000.0;
        if histogram.is_empty() {
            return Self {
                count: 0,
                min_us: 0.0,
                p50_us: 0.0,
                p99_us: 0.0,
                max_us: 0.0,
            };
        }
        Self {
            count: histogram.len(),
            min_us: us(histogram.min()),
            p50_us: us(histogram.value_at_quantile(0.5)),
            p99_us: us(histogram.value_at_quantile(0.99)),
            max_us: us(histogram.max()),
        }
    }
}

/// The report's view of a [`FloorResult`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FloorSummary {
    /// One-way hop latency, both directions.
    pub one_way: LatencyStats,
    /// Round trip.
    pub round_trip: LatencyStats,
    /// Measured pings without a reply.
    pub lost: u64,
    /// Warm-up pings without a reply.
    pub warmup_lost: u64,
}

impl FloorResult {
    /// Where this result breaks the floor's composition, or `None` if it holds. Each round
    /// trip is the ping → pong hop, the pong's turnaround and the pong → ping hop, all
    /// stamped on one CLOCK_MONOTONIC, so per sample `round_trip ≥ one_way(there) +
    /// one_way(back)`, both one-way values positive. A stamp taken in the wrong place or
    /// subtracted the wrong way round breaks it. Over the histograms that gives three
    /// bounds that do not hold by construction: the smallest round trip is at least twice
    /// the smallest hop, the largest at least the largest hop plus the smallest, and the
    /// mean at least twice the mean hop (each within [`HISTOGRAM_RESOLUTION`]). The
    /// harness's tests check every floor they measure with it.
    pub fn composition_error(&self) -> Option<String> {
        let (one_way, round_trip) = (&self.one_way_ns, &self.round_trip_ns);
        if one_way.is_empty() || one_way.min() == 0 {
            return Some("a one-way value is not positive".into());
        }
        if round_trip.is_empty() || round_trip.min() == 0 {
            return Some("a round trip is not positive".into());
        }
        let bounds = [
            (
                round_trip.min() as f64,
                2.0 * one_way.min() as f64,
                "smallest round trip against two smallest hops",
            ),
            (
                round_trip.max() as f64,
                (one_way.max() + one_way.min()) as f64,
                "largest round trip against the largest hop and the smallest",
            ),
            (
                round_trip.mean(),
                2.0 * one_way.mean(),
                "mean round trip against two mean hops",
            ),
        ];
        bounds
            .into_iter()
            .find(|(value, bound, _)| *value < bound * (1.0 - HISTOGRAM_RESOLUTION))
            .map(|(value, bound, what)| format!("{what}: {value} ns < {bound} ns"))
    }

    /// Percentiles of both histograms, µs.
    pub fn summary(&self) -> FloorSummary {
        FloorSummary {
            one_way: LatencyStats::of(&self.one_way_ns),
            round_trip: LatencyStats::of(&self.round_trip_ns),
            lost: self.lost,
            warmup_lost: self.warmup_lost,
        }
    }
}

/// Why the floor could not be measured.
#[derive(Debug, thiserror::Error)]
pub enum FloorError {
    /// The configuration is unusable.
    #[error("invalid IPC-floor configuration: {0}")]
    InvalidConfig(String),
    /// Creating or using the iceoryx2 node and ports failed.
    #[error("IPC floor: {0}")]
    Ports(#[from] PortError),
    /// A ping or reply could not be sent or received.
    #[error("IPC floor: {0}")]
    Transfer(#[from] TransferError),
    /// The pong did not connect in time.
    #[error(
        "the IPC-floor pong of instance `{instance}` did not connect within {waited:?} \
         (Measurement subscribers: {subscribers}, Command publishers: {publishers}): \
         is it running, with the same instance name?"
    )]
    PeerNotConnected {
        /// Instance name.
        instance: String,
        /// How long the ping waited.
        waited: Duration,
        /// Subscribers of the pings seen at the end.
        subscribers: usize,
        /// Publishers of the replies seen at the end.
        publishers: usize,
    },
    /// The pong went away in the middle of the run.
    #[error("the IPC-floor pong of instance `{instance}` disconnected after {replies} replies")]
    PeerGone {
        /// Instance name.
        instance: String,
        /// Replies received before it went.
        replies: u64,
    },
    /// More replies were lost than [`loss_limit`] allows.
    #[error(
        "{lost} IPC-floor pings got no reply within {timeout:?}, more than the {limit} \
         allowed: the pong is stalled or the machine overloaded"
    )]
    TooManyLost {
        /// Pings without a reply so far, warm-up included.
        lost: u64,
        /// The limit.
        limit: u64,
        /// The reply timeout.
        timeout: Duration,
    },
    /// A thread of [`measure_with_thread`] could not be started or panicked.
    #[error("the IPC-floor {side} thread failed: {detail}")]
    Thread {
        /// `ping` or `pong`.
        side: &'static str,
        /// What happened.
        detail: String,
    },
}

/// The pong process's body: pins itself to `config.pong_cpu` (and SCHED_FIFO if asked;
/// what the OS refuses is a warning on stderr), then answers every ping until it has seen
/// [`FloorConfig::total_pings`], the ping disconnects, or `stop_after` passes without a
/// ping (see [`DEFAULT_PONG_STOP_AFTER`]). Returns how many pings it answered, warm-up
/// included. Its node is dropped before it returns; it then removes the instance's
/// leftovers if no other process of the instance is alive (otherwise the ping does).
pub fn run_pong(config: &FloorConfig, stop_after: Duration) -> Result<u64, FloorError> {
    let outcome = serve_pongs(config, stop_after)?;
    for warning in &outcome.warnings {
        eprintln!("skyloop-latency ipc-floor pong: warning: {warning}");
    }
    remove_instance_leftovers(&config.instance)?;
    Ok(outcome.answered)
}

/// The ping process's body: pins itself to `config.ping_cpu` (and SCHED_FIFO if asked),
/// waits up to [`CONNECT_TIMEOUT`] for the pong, runs the warm-up and `config.samples`
/// round trips and returns the histograms. After its node is dropped it removes the
/// instance's leftovers, waiting up to 2 s for the pong to drop its own node; a harness
/// that reaps the pong process later should call
/// [`remove_instance_leftovers`] once more.
pub fn run_ping(config: &FloorConfig) -> Result<FloorResult, FloorError> {
    let result = ping_body(config, CONNECT_TIMEOUT);
    let cleaned = clean_up(&config.instance);
    let result = result?;
    cleaned?;
    Ok(result)
}

/// Runs the pong on a second thread of this process and the ping on a third (the
/// caller's thread keeps its affinity and scheduler). For tests only: the harness
/// measures the floor between two processes ([`run_ping`], [`run_pong`]), which is what
/// a hop crosses — pinned threads of one process measured far slower than pinned
/// processes on the 2-core VM. Removes the instance's leftovers once both nodes are
/// dropped.
pub fn measure_with_thread(config: &FloorConfig) -> Result<FloorResult, FloorError> {
    config.validate()?;
    let stop_after = CONNECT_TIMEOUT + REPLY_TIMEOUT;
    let joined = std::thread::scope(|scope| {
        let pong = std::thread::Builder::new()
            .name("floor-pong".into())
            .spawn_scoped(scope, || serve_pongs(config, stop_after))
            .map_err(|e| FloorError::Thread {
                side: "pong",
                detail: format!("cannot start: {e}"),
            })?;
        let ping = std::thread::Builder::new()
            .name("floor-ping".into())
            .spawn_scoped(scope, || ping_body(config, CONNECT_TIMEOUT))
            .map_err(|e| FloorError::Thread {
                side: "ping",
                detail: format!("cannot start: {e}"),
            });
        let panicked = |side| FloorError::Thread {
            side,
            detail: "panicked".into(),
        };
        let ping = ping.and_then(|p| p.join().map_err(|_| panicked("ping")));
        let pong = pong.join().map_err(|_| panicked("pong"));
        Ok::<_, FloorError>((ping.and_then(|r| r), pong.and_then(|r| r)))
    });
    let cleaned = clean_up(&config.instance);
    let (ping, pong) = joined?;
    let result = match (ping, pong) {
        (Ok(mut result), Ok(pong)) => {
            result.warnings.extend(pong.warnings);
            result
        }
        // When both fail, the pong's failure is the cause of the ping's.
        (_, Err(e)) => return Err(e),
        (Err(e), Ok(_)) => return Err(e),
    };
    cleaned?;
    Ok(result)
}

/// What the pong did.
struct PongOutcome {
    answered: u64,
    warnings: Vec<String>,
}

fn serve_pongs(config: &FloorConfig, stop_after: Duration) -> Result<PongOutcome, FloorError> {
    config.validate()?;
    let warnings = realtime::apply(&RealtimeSettings {
        cpu: config.pong_cpu,
        fifo_priority: config.fifo_priority,
        lock_memory: false,
    })
    .warnings;
    let expected = config.total_pings();
    let stop_after_ns = duration_ns(stop_after);
    let slice = stop_after.min(PONG_WAIT_SLICE);
    let template = reply_template();
    let ipc = Ipc::new(&config.instance, PONG_NODE)?;
    let pings: Receiver<Measurement> = ipc.receiver(Topic::Measurement)?;
    let replies: Sender<Command> = ipc.sender(Topic::Command)?;
    let mut answered = 0u64;
    let mut last_ping_ns = now_ns();
    'serve: loop {
        while let Some(ping) = pings.try_receive()? {
            let arrival_ns = now_ns();
            let mut header = MessageHeader::following(&ping.header, arrival_ns);
            header.publish_ns = now_ns();
            replies.send(Command { header, ..template })?;
            answered += 1;
            last_ping_ns = arrival_ns;
            if answered >= expected {
                break 'serve;
            }
        }
        let idle_end = last_ping_ns.saturating_add(stop_after_ns);
        let now = now_ns();
        if now >= idle_end {
            break;
        }
        let wait = slice.min(Duration::from_nanos(idle_end - now));
        if pings.wait(wait)? == Wake::TimedOut && answered > 0 && pings.publishers() == 0 {
            break; // the ping is gone
        }
    }
    if answered >= expected {
        // A subscriber drops the samples of a publisher that left: keep the last reply
        // alive until the ping has taken it and gone.
        let linger_end = now_ns().saturating_add(duration_ns(stop_after.min(PONG_LINGER)));
        while pings.publishers() > 0 && now_ns() < linger_end {
            sleep_until_ns(now_ns() + POLL_NS);
        }
    }
    Ok(PongOutcome { answered, warnings })
}

fn ping_body(config: &FloorConfig, connect_timeout: Duration) -> Result<FloorResult, FloorError> {
    config.validate()?;
    let warnings = realtime::apply(&RealtimeSettings {
        cpu: config.ping_cpu,
        fifo_priority: config.fifo_priority,
        lock_memory: false,
    })
    .warnings;
    // Allocated up front: recording does not allocate.
    let mut one_way_ns = new_histogram();
    let mut round_trip_ns = new_histogram();
    let mut lost = 0u64;
    let mut warmup_lost = 0u64;
    let limit = loss_limit(config.samples);
    let period = config.period_ns;
    {
        let ipc = Ipc::new(&config.instance, PING_NODE)?;
        let pings: Sender<Measurement> = ipc.sender(Topic::Measurement)?;
        let replies: Receiver<Command> = ipc.receiver(Topic::Command)?;
        wait_for_pong(config, &pings, &replies, connect_timeout)?;
        let mut ping = ping_template();
        let start_ns = now_ns() + period;
        let mut slot = 0u64;
        let mut received = 0u64;
        for seq in 0..config.total_pings() {
            if seq > 0 {
                slot = next_slot(start_ns, period, slot, now_ns());
            }
            let release_ns = start_ns + slot * period;
            sleep_until_ns(release_ns);
            ping.header.tick = seq;
            ping.header.sim_time_ns = slot * period;
            ping.header.release_ns = release_ns;
            let publish_ns = now_ns();
            ping.header.publish_ns = publish_ns;
            pings.send(ping)?;
            match await_reply(&replies, seq, REPLY_TIMEOUT)? {
                Some((reply, arrival_ns)) => {
                    received += 1;
                    if seq >= WARMUP_ROUND_TRIPS {
                        let h = &reply.header;
                        one_way_ns.saturating_record(h.input_arrival_ns.saturating_sub(publish_ns));
                        one_way_ns.saturating_record(arrival_ns.saturating_sub(h.publish_ns));
                        round_trip_ns.saturating_record(arrival_ns.saturating_sub(publish_ns));
                    }
                }
                None => {
                    if replies.publishers() == 0 {
                        return Err(FloorError::PeerGone {
                            instance: config.instance.clone(),
                            replies: received,
                        });
                    }
                    if seq >= WARMUP_ROUND_TRIPS {
                        lost += 1;
                    } else {
                        warmup_lost += 1;
                    }
                    if lost + warmup_lost > limit {
                        return Err(FloorError::TooManyLost {
                            lost: lost + warmup_lost,
                            limit,
                            timeout: REPLY_TIMEOUT,
                        });
                    }
                }
            }
        }
    }
    Ok(FloorResult {
        one_way_ns,
        round_trip_ns,
        lost,
        warmup_lost,
        warnings,
    })
}

/// Waits until the pong subscribes to the pings and publishes the replies.
fn wait_for_pong(
    config: &FloorConfig,
    pings: &Sender<Measurement>,
    replies: &Receiver<Command>,
    timeout: Duration,
) -> Result<(), FloorError> {
    let deadline = now_ns().saturating_add(duration_ns(timeout));
    loop {
        let (subscribers, publishers) = (pings.subscribers(), replies.publishers());
        if subscribers >= 1 && publishers >= 1 {
            return Ok(());
        }
        if now_ns() >= deadline {
            return Err(FloorError::PeerNotConnected {
                instance: config.instance.clone(),
                waited: timeout,
                subscribers,
                publishers,
            });
        }
        sleep_until_ns(now_ns() + POLL_NS);
    }
}

/// Blocks (on the listener, never spinning) until the reply to ping `seq` is taken;
/// returns it with its arrival stamp, or `None` after `timeout`. Late replies to earlier
/// pings, already counted lost, are discarded.
fn await_reply(
    replies: &Receiver<Command>,
    seq: u64,
    timeout: Duration,
) -> Result<Option<(Command, u64)>, FloorError> {
    let deadline = now_ns().saturating_add(duration_ns(timeout));
    loop {
        while let Some(reply) = replies.try_receive()? {
            let arrival_ns = now_ns();
            if reply.header.tick == seq {
                return Ok(Some((reply, arrival_ns)));
            }
        }
        let now = now_ns();
        if now >= deadline {
            return Ok(None);
        }
        // Any wake (notification, stale notification, timeout, signal) re-checks.
        let _: Wake = replies.wait(Duration::from_nanos(deadline - now))?;
    }
}

/// The release slot after `previous` on the grid `start_ns + k·period_ns`; a round trip
/// that overran skips the releases already passed at `now_ns` (no back-to-back catch-up
/// pings, and no drift of the grid).
fn next_slot(start_ns: u64, period_ns: u64, previous: u64, now_ns: u64) -> u64 {
    let next = previous + 1;
    if now_ns <= start_ns + next * period_ns {
        next
    } else {
        (now_ns - start_ns) / period_ns + 1
    }
}

/// Removes the instance's leftovers, retrying while another node of it (the pong
/// process) is still alive, for up to [`CLEANUP_WAIT`].
fn clean_up(instance: &str) -> Result<(), FloorError> {
    let prefix = ServiceNames::new(instance)
        .map_err(FloorError::InvalidConfig)?
        .iceoryx_prefix();
    let deadline = now_ns().saturating_add(duration_ns(CLEANUP_WAIT));
    loop {
        remove_instance_leftovers(instance)?;
        if !shm_files_with_prefix(&prefix) || now_ns() >= deadline {
            return Ok(());
        }
        sleep_until_ns(now_ns() + 10 * POLL_NS);
    }
}

fn shm_files_with_prefix(prefix: &str) -> bool {
    std::fs::read_dir("/dev/shm")
        .map(|entries| {
            entries
                .flatten()
                .any(|e| e.file_name().to_string_lossy().starts_with(prefix))
        })
        .unwrap_or(false)
}

fn new_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, HIGHEST_NS, SIGNIFICANT_FIGURES)
        .expect("constant histogram bounds are valid")
}

fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

fn ping_template() -> Measurement {
    Measurement {
        header: MessageHeader::default(),
        sensors: [0.0; SENSOR_CHANNELS],
        state: VehicleState::AT_REST,
        applied_current_a: [0.0; 4],
        current_a: [0.0; 4],
    }
}

fn reply_template() -> Command {
    Command {
        header: MessageHeader::default(),
        current_a: [0.0; 4],
        law_name: Command::encode_law_name("ipc-floor"),
        status: CommandStatus::default(),
        stamps: Default::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use skyloop_runtime::ports::instance_files as leftovers;

    fn config(test: &str, samples: u64, period_ns: u64) -> FloorConfig {
        FloorConfig {
            samples,
            period_ns,
            ..FloorConfig::new(format!("floor{}-{test}", std::process::id()))
        }
    }

    #[test]
    fn ipc_floor_thread_ping_pong_records_two_one_way_values_per_round_trip() {
        let config = config("thread", 300, 200_000);
        let result = measure_with_thread(&config).unwrap();
        assert_eq!(result.lost, 0);
        assert_eq!(result.warmup_lost, 0);
        assert_eq!(result.one_way_ns.len(), 2 * config.samples);
        assert_eq!(result.round_trip_ns.len(), config.samples);
        if let Some(broken) = result.composition_error() {
            panic!("{broken}\n{:#?}", result.summary());
        }
        let summary = result.summary();
        assert_eq!(summary.one_way.count, 2 * config.samples);
        assert!(summary.one_way.p50_us <= summary.one_way.p99_us);
        assert!(
            leftovers(&config.instance).is_empty(),
            "stale shared memory: {:?}",
            leftovers(&config.instance)
        );
    }

    #[test]
    fn ipc_floor_pong_gives_up_without_pings() {
        let config = config("lonelypong", 10, 1_000_000);
        assert_eq!(run_pong(&config, Duration::from_millis(50)).unwrap(), 0);
        assert!(leftovers(&config.instance).is_empty());
    }

    #[test]
    fn ipc_floor_ping_without_pong_reports_it_did_not_connect() {
        let config = config("lonelyping", 10, 1_000_000);
        let err = ping_body(&config, Duration::from_millis(50)).unwrap_err();
        clean_up(&config.instance).unwrap();
        assert!(
            matches!(
                err,
                FloorError::PeerNotConnected {
                    subscribers: 0,
                    publishers: 0,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("did not connect"), "{err}");
        assert!(leftovers(&config.instance).is_empty());
    }

    #[test]
    fn ipc_floor_invalid_configurations_are_refused() {
        let bad_name = FloorConfig::new("not/valid");
        assert!(matches!(
            measure_with_thread(&bad_name),
            Err(FloorError::InvalidConfig(_))
        ));
        let no_samples = config("nosamples", 0, 1_000_000);
        assert!(matches!(
            run_ping(&no_samples),
            Err(FloorError::InvalidConfig(_))
        ));
        let no_period = config("noperiod", 10, 0);
        assert!(matches!(
            run_pong(&no_period, Duration::from_millis(10)),
            Err(FloorError::InvalidConfig(_))
        ));
    }

    #[test]
    fn ipc_floor_overrun_releases_are_skipped_on_an_absolute_grid() {
        // On time: the next slot.
        assert_eq!(next_slot(1_000, 100, 0, 1_050), 1);
        assert_eq!(next_slot(1_000, 100, 0, 1_100), 1);
        // Overran slots 1 and 2: the next release is slot 3, still on the grid.
        assert_eq!(next_slot(1_000, 100, 0, 1_250), 3);
        assert_eq!(next_slot(1_000, 100, 4, 1_501), 6);
    }

    #[test]
    fn ipc_floor_loss_limit_is_one_percent_at_least_one() {
        assert_eq!(loss_limit(1), 1);
        assert_eq!(loss_limit(300), 3);
        assert_eq!(loss_limit(10_000), 100);
    }

    /// `cargo test -p skyloop-latency --lib ipc_floor_print -- --ignored --nocapture`.
    /// On the 2-core KVM guest, two threads of one process pinned to CPUs 0 and 1 saw
    /// a ~50 µs one-way median against ~8 µs unpinned or as two pinned processes: the
    /// in-process floor is a test of the logic, not the baseline.
    #[test]
    #[ignore = "prints the in-process floor at 1 ms, unpinned and on CPUs 0 and 1; a measurement, not a check"]
    fn ipc_floor_print_thread_floor() {
        for cpus in [None, Some((0, 1))] {
            let config = FloorConfig {
                ping_cpu: cpus.map(|c: (usize, usize)| c.0),
                pong_cpu: cpus.map(|c| c.1),
                ..config("print", 5_000, 1_000_000)
            };
            let result = measure_with_thread(&config).unwrap();
            println!("cpus {cpus:?}: {:#?}", result.summary());
            println!("warnings: {:?}", result.warnings);
        }
    }
}
