//! The plant service's loop body, as a library so that tests can drive it: at each tick it
//! takes the command due now, publishes Measurement{k} and Truth{k}, and integrates the
//! tick with the held currents (docs/design.md §2).
//!
//! Command policy: Command{k−1} found at t_k is applied over `[t_k, t_(k+1))`; an older
//! command is late, discarded and counted; no fresh command is a miss (the last currents
//! are held); after `miss_limit` consecutive misses the dampers go to the safe current
//! until a fresh command arrives. [`PlantLoop::tick`] does not allocate.
//!
//! Around the tick: the command line ([`args`]), the checked configuration ([`setup`]),
//! the real-time and lockstep loops ([`runs`]), the live counters and `STATUS=` line
//! ([`status`]) and the summary ([`summary`]); the binary only wires them together.

pub mod args;
pub mod runs;
pub mod setup;
pub mod status;
pub mod summary;

pub use runs::{Ending, Progress, RunError};
pub use summary::RunSummary;

use skyloop_model::command_policy::{CommandPolicy, Decision};
use skyloop_model::digest::TrajectoryDigest;
use skyloop_model::metrics::{MetricsAccumulator, RunMetrics};
use skyloop_model::sensors::Sensors;
use skyloop_model::sim::measurement_at;
use skyloop_model::{Evaluation, Plant, TickSample};
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::pacing::{pacer_for, poll_within, InputPacer};
use skyloop_runtime::ports::{Receiver, Sender, TransferError, Wake};
use skyloop_runtime::stats::{LoopSample, StatsFeed};
use skyloop_shared_types::messages::{Command, Measurement, TickStatus, Truth};
use skyloop_shared_types::state::DamperCurrents;
use skyloop_shared_types::timing::StepTiming;
use std::time::Duration;

/// Counters of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LoopCounters {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks at which no fresh command was there (tick 0 excluded).
    pub misses: u64,
    /// Commands that arrived after their deadline (discarded).
    pub late: u64,
    /// Ticks run in the safe state.
    pub safe_state_ticks: u64,
    /// Times the safe state was entered.
    pub safe_state_entries: u64,
    /// Commands with a tick from the future (another run's), discarded.
    pub future: u64,
}

/// The plant's ports: Measurement and Truth out, Command in.
pub type Ports = (Sender<Measurement>, Sender<Truth>, Receiver<Command>);

/// The plant loop.
pub struct PlantLoop {
    plant: Plant,
    sensors: Sensors,
    measurements: Sender<Measurement>,
    truth: Sender<Truth>,
    commands: Receiver<Command>,
    tick_ns: u64,
    policy: CommandPolicy,
    stash: Option<Command>,
    /// When the stashed command arrived, ns.
    stash_arrival_ns: u64,
    previous_applied: DamperCurrents,
    counters: LoopCounters,
    digest: TrajectoryDigest,
    metrics: MetricsAccumulator,
    eval: Evaluation,
    /// Tick release → command received by the plant, ns, one per applied command
    /// (preallocated).
    end_to_end_ns: Vec<u64>,
    /// Actual wake − scheduled release, ns, one per tick (preallocated; real time only).
    release_lateness_ns: Vec<u64>,
    /// Ticks at which the due command was missing (preallocated).
    missed_ticks: Vec<u64>,
    /// Timing of every applied command's control step (preallocated; real time only).
    timings: Vec<StepTiming>,
    /// `[entered, left)` tick intervals of the safe state (preallocated; bounded).
    safe_intervals: Vec<(u64, Option<u64>)>,
    /// Most records each per-tick vector above keeps (its prefaulted capacity), so that
    /// a run without end keeps its memory flat and never reallocates in the loop.
    record_limit: usize,
    /// Where every applied command's step timing goes for the stats thread (none in
    /// tests and the simulator): the percentiles of every run, `--forever` included.
    stats: Option<StatsFeed>,
    /// Paced command input (loop.ron's `poll_window_us` > 0): when Command{k} is due.
    pacer: Option<InputPacer>,
}

/// An empty vector with room for `n` records whose memory is already touched, so that
/// filling it during the run neither page-faults in the loop nor grows the resident set
/// (measured before this: +51 MB RSS over a 10-minute run, all of it these records).
fn prefaulted<T: Default + Clone>(n: u64) -> Vec<T> {
    // `resize` writes every element (unlike `vec![0; n]`, which gets untouched zero pages
    // from the allocator).
    let mut v = Vec::with_capacity(n as usize);
    v.resize(n as usize, T::default());
    v.clear();
    v
}

/// Longest a lockstep wait for a command blocks before it looks at the stop flag again, ns.
pub const STOP_CHECK_NS: u64 = 100_000_000;

/// Most safe-state intervals recorded (later ones are counted, not listed).
const MAX_SAFE_INTERVALS: usize = 256;

/// Appends `value` to a per-tick record while it is below `limit` (its prefaulted
/// capacity): beyond that the record is dropped, never grown.
fn record<T>(records: &mut Vec<T>, limit: usize, value: T) {
    if records.len() < limit {
        records.push(value);
    }
}

impl PlantLoop {
    /// A loop over `plant` read by `sensors` that keeps the per-tick records (timings,
    /// latencies, missed ticks) of up to `ticks` ticks, prefaulted here. Ticks beyond
    /// that still count in the counters, digest and metrics but are not recorded: a run
    /// without end passes 0 and its memory stays flat.
    pub fn new(
        plant: Plant,
        sensors: Sensors,
        ports: Ports,
        ticks: u64,
        miss_limit: u32,
        safe_current_a: f64,
    ) -> Self {
        let tick_s = plant.tick_s();
        let metrics = MetricsAccumulator::new(plant.model(), tick_s);
        let previous_applied = *plant.applied();
        let (measurements, truth, commands) = ports;
        Self {
            plant,
            sensors,
            measurements,
            truth,
            commands,
            tick_ns: (tick_s * 1e9).round() as u64,
            policy: CommandPolicy::new(miss_limit, safe_current_a),
            stash: None,
            stash_arrival_ns: 0,
            previous_applied,
            counters: LoopCounters::default(),
            digest: TrajectoryDigest::new(),
            metrics,
            eval: Evaluation::default(),
            end_to_end_ns: prefaulted(ticks),
            release_lateness_ns: prefaulted(ticks),
            missed_ticks: prefaulted(ticks),
            timings: prefaulted(ticks),
            safe_intervals: Vec::with_capacity(MAX_SAFE_INTERVALS),
            record_limit: ticks as usize,
            stats: None,
            pacer: None,
        }
    }

    /// Polls for each command, bounded, around the time it is due, before the event
    /// wait (loop.ron's `poll_window_us`, `poll_lead_us`; nothing when the window is 0).
    pub fn with_pacing(mut self, cfg: &skyloop_shared_types::config::LoopConfig) -> Self {
        self.pacer = pacer_for(cfg, self.plant.tick_s());
        self
    }

    /// Hands every applied command's step timing to `feed` (wait-free, no allocation).
    pub fn with_stats_feed(mut self, feed: StatsFeed) -> Self {
        self.stats = Some(feed);
        self
    }

    /// Tick period, ns.
    pub fn tick_ns(&self) -> u64 {
        self.tick_ns
    }

    /// Counters so far.
    pub fn counters(&self) -> LoopCounters {
        self.counters
    }

    /// True while the dampers are held at the safe current.
    pub fn in_safe_state(&self) -> bool {
        self.policy.in_safe_state()
    }

    /// Runs tick k: `release_ns` is its scheduled release (0 in lockstep), `wake_ns` the
    /// actual wake-up.
    pub fn tick(&mut self, release_ns: u64, wake_ns: u64) -> Result<(), TransferError> {
        let k = self.plant.tick();
        if release_ns > 0 {
            record(
                &mut self.release_lateness_ns,
                self.record_limit,
                wake_ns.saturating_sub(release_ns),
            );
        }
        let fresh = self.take_command(k)?;
        let mut flags = 0;
        if k > 0 && !fresh {
            flags |= TickStatus::MISSED;
        }
        if self.policy.in_safe_state() {
            self.counters.safe_state_ticks += 1;
            flags |= TickStatus::SAFE_STATE;
        }

        // Sample x_k and publish it before integrating, so that observer and controller
        // work while the plant integrates.
        let state = *self.plant.state();
        let applied = *self.plant.applied();
        let mut m = measurement_at(
            &self.plant,
            Some(&mut self.sensors),
            &self.previous_applied,
            &mut self.eval,
        );
        m.header.release_ns = release_ns;
        m.header.input_arrival_ns = wake_ns;
        m.header.publish_ns = now_ns();
        let header = m.header;
        self.measurements.send(m)?;
        let road = self.plant.road_now();
        let steps = self.plant.advance(&mut self.eval);
        self.truth.send(Truth {
            header,
            state,
            applied_current_a: applied.current_a,
            body_acceleration: [
                self.eval.acceleration[0],
                self.eval.acceleration[1],
                self.eval.acceleration[2],
            ],
            status: TickStatus {
                flags,
                misses: self.counters.misses,
                late: self.counters.late,
                safe_state_ticks: self.counters.safe_state_ticks,
            },
        })?;
        self.digest.push(k, &state, &applied);
        let time_s = k as f64 * self.plant.tick_s();
        self.metrics.push(&TickSample::from_evaluation(
            k, time_s, &state, &applied, &applied, &road, &self.eval, steps,
        ));
        self.previous_applied = applied;
        self.counters.ticks += 1;
        Ok(())
    }

    /// Applies the command due at tick k (Command{k−1}) or counts a miss; true when it
    /// was there.
    fn take_command(&mut self, k: u64) -> Result<bool, TransferError> {
        let mut fresh: Option<Command> = None;
        let mut arrival_ns = 0;
        let mut consider = |c: Command, counters: &mut LoopCounters| {
            if k > 0 && c.header.tick == k - 1 {
                fresh = Some(c);
            } else if c.header.tick < k {
                counters.late += 1;
            } else {
                counters.future += 1;
            }
        };
        if let Some(c) = self.stash.take() {
            consider(c, &mut self.counters);
            arrival_ns = self.stash_arrival_ns;
        }
        while let Some(c) = self.commands.try_receive()? {
            consider(c, &mut self.counters);
            if arrival_ns == 0 {
                arrival_ns = now_ns();
            }
        }
        if k == 0 {
            return Ok(false);
        }
        let was_fresh = fresh.is_some();
        if let (Some(c), Some(feed)) = (&fresh, &mut self.stats) {
            feed.push(LoopSample::timing(StepTiming {
                tick: c.header.tick,
                stamps: c.stamps,
                command_arrival_ns: arrival_ns,
            }));
        }
        if let Some(c) = &fresh {
            if c.header.release_ns > 0 && arrival_ns >= c.header.release_ns {
                let limit = self.record_limit;
                record(
                    &mut self.end_to_end_ns,
                    limit,
                    arrival_ns - c.header.release_ns,
                );
                record(
                    &mut self.timings,
                    limit,
                    StepTiming {
                        tick: c.header.tick,
                        stamps: c.stamps,
                        command_arrival_ns: arrival_ns,
                    },
                );
            }
        } else {
            self.counters.misses += 1;
            record(&mut self.missed_ticks, self.record_limit, k);
        }
        let was_safe = self.policy.in_safe_state();
        match self.policy.on_tick(fresh.map(|c| DamperCurrents {
            current_a: c.current_a,
        })) {
            Decision::Apply(c) => {
                if was_safe {
                    if let Some(last) = self.safe_intervals.last_mut() {
                        last.1 = Some(k);
                    }
                }
                self.plant.set_next_currents(&c);
            }
            Decision::Safe(c) => {
                if !was_safe {
                    self.counters.safe_state_entries += 1;
                    if self.safe_intervals.len() < MAX_SAFE_INTERVALS {
                        self.safe_intervals.push((k, None));
                    }
                }
                self.plant.set_next_currents(&c);
            }
            Decision::Hold => {}
        }
        Ok(was_fresh)
    }

    /// Waits, event-driven, for Command{k} (k = the tick just run) until the absolute
    /// CLOCK_MONOTONIC time `deadline_ns`, and keeps it for the next tick with the time it
    /// arrived (the end of the control step: t_k → the plant has the command). True when it
    /// came; false at the deadline (the next tick counts the miss) or on a signal. Bounded
    /// by the deadline; older commands on the way are counted late.
    pub fn await_command(&mut self, deadline_ns: u64) -> Result<bool, TransferError> {
        let k = self.plant.tick().saturating_sub(1);
        loop {
            while let Some(c) = self.commands.try_receive()? {
                if c.header.tick == k {
                    self.stash = Some(c);
                    self.stash_arrival_ns = now_ns();
                    if let Some(p) = &mut self.pacer {
                        p.record(c.header.release_ns, c.header.publish_ns);
                    }
                    return Ok(true);
                }
                if c.header.tick < k {
                    self.counters.late += 1;
                } else {
                    self.counters.future += 1;
                }
            }
            match self.commands.wait_until_ns(deadline_ns)? {
                Wake::Notified => {}
                Wake::TimedOut | Wake::Interrupted => return Ok(false),
            }
        }
    }

    /// Paced command input: polls (bounded, yielding between looks) for the command of
    /// the tick released at `release_ns` (0 in lockstep: from now) in the pacer's window,
    /// cut at `deadline_ns`; the next [`Self::await_command`] takes what it found. Does
    /// nothing without a pacer or, in real time, before the first command.
    pub fn poll_for_command(
        &mut self,
        release_ns: u64,
        deadline_ns: u64,
    ) -> Result<bool, TransferError> {
        let Some(p) = &mut self.pacer else {
            return Ok(false);
        };
        let window = if release_ns == 0 {
            p.window_from(now_ns())
        } else {
            match p.window_for(release_ns) {
                Some(w) => w,
                None => return Ok(false),
            }
        };
        let commands = &self.commands;
        let caught = poll_within(window.until(deadline_ns), || commands.has_pending())?;
        p.note(caught);
        Ok(caught)
    }

    /// Paced command input: windows whose command came within them, and windows that
    /// closed without it (`(0, 0)` unpaced).
    pub fn poll_windows(&self) -> (u64, u64) {
        self.pacer.as_ref().map_or((0, 0), InputPacer::windows)
    }

    /// Lockstep: blocks until Command{k} (k = the tick just run) arrives; false after
    /// `timeout` without it, or within [`STOP_CHECK_NS`] of a stop being requested (the
    /// controller may be stopping too: its command would never come).
    pub fn wait_for_command(
        &mut self,
        timeout: Duration,
        shutdown: &skyloop_runtime::shutdown::Shutdown,
    ) -> Result<bool, TransferError> {
        let deadline = now_ns() + timeout.as_nanos() as u64;
        self.poll_for_command(0, deadline)?;
        while now_ns() < deadline && !shutdown.requested() {
            if self.await_command(deadline.min(now_ns() + STOP_CHECK_NS))? {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Commands dropped because a publisher other than the controller sent them.
    pub fn foreign_commands(&self) -> u64 {
        self.commands.foreign()
    }

    /// Times the command writer was replaced by a successor (a restarted controller).
    pub fn command_writer_changes(&self) -> u64 {
        self.commands.writer_changes()
    }

    /// Subscribers of Measurement and publishers of Command connected now.
    pub fn peers(&self) -> (usize, usize) {
        (self.measurements.subscribers(), self.commands.publishers())
    }

    /// The run's results.
    pub fn finish(mut self) -> LoopResults {
        self.end_to_end_ns.sort_unstable();
        self.release_lateness_ns.sort_unstable();
        LoopResults {
            counters: self.counters,
            digest_hex: self.digest.finish_hex(),
            metrics: self.metrics.finish(),
            end_to_end: Percentiles::of_sorted(&self.end_to_end_ns),
            release_lateness: Percentiles::of_sorted(&self.release_lateness_ns),
            missed_ticks: self.missed_ticks,
            safe_intervals: self.safe_intervals,
            timings: self.timings,
        }
    }
}

/// p50, p99 and max of a latency, µs.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Percentiles {
    /// Samples.
    pub count: usize,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

impl Percentiles {
    /// Of ascending samples in ns.
    pub fn of_sorted(ns: &[u64]) -> Self {
        if ns.is_empty() {
            return Self::default();
        }
        let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
        Self {
            count: ns.len(),
            p50_us: at(0.5),
            p99_us: at(0.99),
            max_us: ns[ns.len() - 1] as f64 / 1e3,
        }
    }
}

/// What the loop measured over a run (the summary's raw material, [`RunSummary`]).
#[derive(Debug, Clone)]
pub struct LoopResults {
    /// Counters.
    pub counters: LoopCounters,
    /// Trajectory digest (same definition as `skyloop sim --digest`).
    pub digest_hex: String,
    /// Scenario metrics.
    pub metrics: RunMetrics,
    /// Tick release → command received by the plant.
    pub end_to_end: Percentiles,
    /// Actual wake − scheduled release of each tick.
    pub release_lateness: Percentiles,
    /// Ticks at which the due command was missing.
    pub missed_ticks: Vec<u64>,
    /// Safe-state intervals `[entered, left)`; `None`: still safe at the end.
    pub safe_intervals: Vec<(u64, Option<u64>)>,
    /// Timing of every applied command's control step (real time only).
    pub timings: Vec<StepTiming>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_known_data() {
        let ns: Vec<u64> = (1..=100).map(|i| i * 1000).collect();
        let p = Percentiles::of_sorted(&ns);
        assert_eq!(p.count, 100);
        assert_eq!(p.max_us, 100.0);
        assert_eq!(p.p99_us, 99.0);
        assert!((p.p50_us - 50.0).abs() <= 1.0);
        assert_eq!(Percentiles::of_sorted(&[]), Percentiles::default());
    }
}
