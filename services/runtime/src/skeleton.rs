//! The skeleton the three service mains share, so that each `main` is glue (configuration
//! → ports → loop → summary): the binary's entry ([`main`]), the loop's live counters and
//! the supervision thread that turns them into the service's stats (published once a
//! second, and systemd's `STATUS=` line made from them), logs foreign samples and
//! publishes the service's start event ([`Supervised`]), serving an event-driven (optionally paced) loop until shutdown
//! ([`serve_until_shutdown`]) and the summary every service writes when it stops
//! ([`SummaryHeader`], [`write_summary`]).

use crate::clock::now_ns;
use crate::events::StartedEvents;
use crate::live::{ForeignWatch, LiveCounters};
use crate::notify::{Heartbeat, Supervision, WatchdogStats};
use crate::pacing::{poll_within, InputPacer};
use crate::ports::{TransferError, Wake};
use crate::results::{write_json, WriteError, SCHEMA_VERSION};
use crate::service::{exit_status, Role, ServiceContext};
use crate::shutdown::Shutdown;
use crate::stats::publisher::stats_source;
use crate::stats::{stats_feed, StatsCollector, StatsFeed, StatsPublisher, FEED_CAPACITY};
use skyloop_shared_types::messages::{StartedInfo, Stats, Topic};
use skyloop_shared_types::telemetry;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

/// Longest an event-driven loop blocks before it looks at the shutdown flag again (and
/// beats its heartbeat while idle).
pub const WAIT: Duration = Duration::from_millis(100);

/// A service binary's whole `main`: sets up logging under `role`'s name, parses its
/// arguments, runs `run` and maps the result to the exit status (0 success, 1 failure,
/// the error logged with its causes).
pub fn main<A: clap::Parser, E: std::fmt::Display>(
    role: Role,
    run: impl FnOnce(A) -> Result<(), E>,
) -> std::process::ExitCode {
    crate::logging::init(role.name());
    exit_status(run(A::parse()))
}

/// The topic whose foreign samples the supervision thread reports, and the index of its
/// counter among the service's live counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Watched {
    /// The topic the loop reads.
    pub topic: Topic,
    /// Index of its foreign-sample counter.
    pub counter: usize,
}

/// A loop's live counters and the supervision thread that reads them once a second:
/// `STATUS=` (and `WATCHDOG=1` on the loop's progress) under systemd, and a warning when
/// foreign samples appear on the watched topic. The same thread publishes the service's
/// start event on its event topic and hands it to late readers
/// ([`crate::events::StartedEvents`]): off the loop thread, on its own node.
pub struct Supervised {
    live: Arc<LiveCounters>,
    supervision: Supervision,
}

/// The supervision thread could not start.
#[derive(Debug, thiserror::Error)]
#[error("cannot start the supervision thread: {0}")]
pub struct SupervisionError(#[from] std::io::Error);

impl Supervised {
    /// Counters named `counters`; `fill` copies them into the service's [`Stats`] each
    /// second (the stats thread adds the stage percentiles from the samples the loop
    /// pushes into the returned [`StatsFeed`], and the process's resources), which is
    /// published on the service's stats topic and makes `STATUS=`
    /// ([`telemetry::status_line`]); `started` is published as the service's start
    /// event. Call from the loop's thread (its CPU time is reported).
    pub fn start(
        ctx: &ServiceContext,
        counters: &'static [&'static str],
        watched: Watched,
        fill: fn(&LiveCounters, &mut Stats),
        started: StartedInfo,
    ) -> Result<(Self, StatsFeed), SupervisionError> {
        let live = Arc::new(LiveCounters::new(counters));
        let (feed, drain) = stats_feed(FEED_CAPACITY);
        let loop_tid = nix::unistd::gettid().as_raw();
        let started_ns = now_ns();
        let supervision = {
            let live = Arc::clone(&live);
            let mut foreign = ForeignWatch::new(ctx.ipc.names().data(watched.topic));
            let (instance, role) = (ctx.loop_config.instance.clone(), ctx.role);
            Supervision::start_with(move || {
                let mut events = StartedEvents::start(&instance, role, &started);
                let mut publisher = StatsPublisher::open(&instance, role);
                let mut collector =
                    StatsCollector::new(stats_source(role), drain, loop_tid, started_ns);
                move || {
                    events.refresh();
                    foreign.check(live.load(watched.counter));
                    let stats = collector.collect(now_ns(), |s| fill(&live, s));
                    publisher.publish(&stats);
                    if role == Role::Plant && !live.running() {
                        return "waiting for the observer and the controller".into();
                    }
                    telemetry::status_line(&stats)
                }
            })?
        };
        Ok((Self { live, supervision }, feed))
    }

    /// The counters the loop stores into after each iteration.
    pub fn live(&self) -> &LiveCounters {
        &self.live
    }

    /// The heartbeat the loop beats once per iteration.
    pub fn heartbeat(&self) -> &Heartbeat {
        self.supervision.heartbeat()
    }

    /// Sends `READY=1`.
    pub fn ready(&self) {
        self.supervision.ready();
    }

    /// Stops the supervision thread, after `STOPPING=1` when the loop ended cleanly.
    pub fn finish(self, clean: bool) -> WatchdogStats {
        if clean {
            self.supervision.stopping();
        }
        self.supervision.stop()
    }
}

/// An event-driven loop body: it blocks on its input's event and serves what is pending.
pub trait EventDriven {
    /// Blocks until input is signalled or `timeout` passes.
    fn wait(&self, timeout: Duration) -> Result<Wake, TransferError>;
    /// Serves every pending input; returns how many.
    fn serve_pending(&mut self) -> Result<usize, TransferError>;
    /// Stores the loop's counters for the supervision thread (relaxed stores; allocates
    /// nothing).
    fn store_counters(&self, live: &LiveCounters);
    /// True when input waits, without taking it (what a paced loop polls).
    fn input_pending(&self) -> Result<bool, TransferError>;
    /// Consumes the input's pending notifications (after polling found the input).
    fn discard_wakes(&self) -> Result<(), TransferError>;
    /// The latest input served: its tick's release (0 in lockstep) and the time its
    /// producer published it, ns.
    fn last_input(&self) -> Option<InputStamps>;
}

/// When the input of a tick was released and published, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputStamps {
    /// The tick's release t_k (0 in lockstep).
    pub release_ns: u64,
    /// The producer published the input.
    pub publish_ns: u64,
}

/// Serves `body` until a stop is requested: [`serve_once`] (waiting at most [`WAIT`]),
/// store the counters, beat the heartbeat. With a `pacer` (loop.ron's `poll_window_us` >
/// 0) each input is polled for in the window the pacer predicts ([`crate::pacing`]), and
/// how many windows caught their input is logged at the end. Returns the first transfer
/// error.
pub fn serve_until_shutdown(
    body: &mut impl EventDriven,
    shutdown: &Shutdown,
    supervised: &Supervised,
    mut pacer: Option<InputPacer>,
) -> Result<(), TransferError> {
    let mut result = Ok(());
    while !shutdown.requested() {
        if let Err(e) = serve_once(body, &mut pacer, WAIT) {
            result = Err(e);
            break;
        }
        body.store_counters(supervised.live());
        supervised.heartbeat().beat();
    }
    // Off the loop, once: how well the pacer's windows matched the input.
    if let Some(p) = &pacer {
        let (caught, missed) = p.windows();
        tracing::info!(
            caught,
            missed,
            "paced input: windows that caught their input, and that closed without it"
        );
    }
    result
}

/// One turn of a service loop: when the pacer has a window armed, polls for the input in
/// it; when it has none, or the input did not come by the window's end, waits on the
/// input's event (at most `timeout`); then serves what is pending and arms the pacer's
/// window for the next input. Returns how many inputs it served. Bounded (the window and
/// `timeout`); allocates nothing of its own.
pub fn serve_once(
    body: &mut impl EventDriven,
    pacer: &mut Option<InputPacer>,
    timeout: Duration,
) -> Result<usize, TransferError> {
    let mut polled = false;
    if let Some(p) = pacer.as_mut() {
        if let Some(w) = p.take_window() {
            polled = poll_within(w, || body.input_pending())?;
            p.note(polled);
        }
    }
    if !polled {
        body.wait(timeout)?;
    }
    let mut served = body.serve_pending()?;
    if polled {
        // Off the hop: the input is served and its notification is stale. Whatever came
        // between the serve and the discard is served now, its wake being gone.
        body.discard_wakes()?;
        served += body.serve_pending()?;
    }
    if let (true, Some(p), Some(input)) = (served > 0, pacer.as_mut(), body.last_input()) {
        p.served(input.release_ns, input.publish_ns, now_ns());
    }
    Ok(served)
}

/// The fields every service summary starts with.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SummaryHeader {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The binary (`skyloop-plant`, …).
    pub service: String,
    /// The loop instance.
    pub instance: String,
    /// How the service ended (`completed`, `interrupted`, `stopped`, `failed`).
    pub outcome: String,
}

impl SummaryHeader {
    /// The header of `role`'s summary in `ctx`'s instance.
    pub fn new(role: Role, ctx: &ServiceContext, outcome: &str) -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            service: role.name().to_string(),
            instance: ctx.loop_config.instance.clone(),
            outcome: outcome.to_string(),
        }
    }
}

/// Why a summary could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SummaryError {
    /// The file could not be written.
    #[error(transparent)]
    File(#[from] WriteError),
    /// Standard output refused it (closed or full).
    #[error("cannot write the summary to standard output: {0}")]
    Stdout(std::io::Error),
}

/// Writes a service's summary to `path` (atomically, indented JSON) or, when there is no
/// path and `stdout_otherwise`, to standard output.
pub fn write_summary(
    path: Option<&Path>,
    summary: &impl serde::Serialize,
    stdout_otherwise: bool,
) -> Result<(), SummaryError> {
    match path {
        Some(path) => Ok(write_json(path, summary)?),
        None if stdout_otherwise => {
            use std::io::Write;
            let mut text = serde_json::to_string_pretty(summary)
                .map_err(|e| SummaryError::Stdout(std::io::Error::other(e)))?;
            text.push('\n');
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())
                .and_then(|()| out.flush())
                .map_err(SummaryError::Stdout)
        }
        None => Ok(()),
    }
}
