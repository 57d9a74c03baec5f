//! The plant's summary, the core of `skyloop run`'s run.json: how the run ended, its
//! counters, the trajectory digest, the scenario's metrics and the latencies. Built from
//! the loop's [`LoopResults`] and what the service knows beside them; written through
//! [`skyloop_runtime::results`] like every other result file. Every physical field
//! carries its unit in its name.

use crate::runs::Ending;
use crate::{LoopResults, Percentiles};
use skyloop_model::metrics::RunMetrics;
use skyloop_runtime::realtime::RealtimeOutcome;
use skyloop_runtime::skeleton::SummaryHeader;
use skyloop_shared_types::config::LoopConfig;

/// What the OS granted the plant's loop thread.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RealtimeGranted {
    /// The CPU the loop is pinned to.
    pub cpu: Option<usize>,
    /// Its SCHED_FIFO priority.
    pub fifo_priority: Option<u8>,
    /// Whether memory is locked.
    pub memory_locked: bool,
    /// What the OS refused.
    pub warnings: Vec<String>,
}

impl From<&RealtimeOutcome> for RealtimeGranted {
    fn from(r: &RealtimeOutcome) -> Self {
        Self {
            cpu: r.pinned_cpu,
            fifo_priority: r.fifo_priority,
            memory_locked: r.memory_locked,
            warnings: r.warnings.clone(),
        }
    }
}

/// The plant's summary document.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// `schema_version`, service, instance and outcome (`completed` or `interrupted`).
    #[serde(flatten)]
    pub header: SummaryHeader,
    /// Why a completed run failed (its miss ratio above the limit).
    pub failure: Option<String>,
    /// The scenario's name.
    pub scenario: String,
    /// `real-time` or `lockstep`.
    pub clock: &'static str,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks without a fresh command.
    pub misses: u64,
    /// `misses / ticks`.
    pub miss_ratio: f64,
    /// The largest miss ratio allowed.
    pub max_miss_ratio: f64,
    /// Commands that came after their deadline.
    pub late: u64,
    /// Ticks run in the safe state.
    pub safe_state_ticks: u64,
    /// Times the safe state was entered.
    pub safe_state_entries: u64,
    /// Commands from a publisher other than the controller, dropped.
    pub foreign_commands: u64,
    /// Commands with a tick from the future, dropped.
    pub future_commands: u64,
    /// Times the command writer was replaced by a successor.
    pub command_writer_changes: u64,
    /// Ran until stopped (no per-tick records).
    pub forever: bool,
    /// Ticks whose command was missing (`None` for ever: nothing was recorded).
    pub missed_ticks: Option<Vec<u64>>,
    /// Safe-state intervals `[entered, left)`.
    pub safe_state_intervals: Vec<(u64, Option<u64>)>,
    /// Consecutive misses before the safe state.
    pub miss_limit_ticks: u32,
    /// The safe state's current, A.
    pub safe_current_a: f64,
    /// Trajectory digest (as `skyloop sim --digest`).
    pub trajectory_digest: String,
    /// The scenario's metrics.
    pub metrics: RunMetrics,
    /// Tick release → command at the plant (`None` for ever).
    pub end_to_end_us: Option<Percentiles>,
    /// Actual wake − scheduled release (`None` for ever).
    pub release_lateness_us: Option<Percentiles>,
    /// Wall-clock duration of the ticks, s.
    pub wall_s: f64,
    /// Ticks per wall-clock second.
    pub ticks_per_s: f64,
    /// What the OS granted.
    pub realtime: RealtimeGranted,
}

/// What the service knows beside the loop's results.
pub struct RunContext<'a> {
    /// The summary's header.
    pub header: SummaryHeader,
    /// The scenario's name.
    pub scenario: &'a str,
    /// `real-time` or `lockstep`.
    pub clock: &'static str,
    /// Ran until stopped.
    pub forever: bool,
    /// The largest miss ratio allowed.
    pub max_miss_ratio: f64,
    /// The loop configuration in force.
    pub loop_config: &'a LoopConfig,
    /// Wall-clock duration of the ticks, s.
    pub wall_s: f64,
    /// What the OS granted.
    pub realtime: &'a RealtimeOutcome,
}

impl RunSummary {
    /// The summary of `results`, which ended as `ending`. A completed run whose miss
    /// ratio exceeds the limit gets its `failure`.
    pub fn new(
        ctx: RunContext<'_>,
        ending: Ending,
        results: &LoopResults,
        foreign_commands: u64,
        command_writer_changes: u64,
    ) -> Self {
        let c = results.counters;
        let miss_ratio = c.misses as f64 / c.ticks.max(1) as f64;
        let failure = (ending == Ending::Completed && miss_ratio > ctx.max_miss_ratio).then(|| {
            format!(
                "{} of {} ticks missed their command ({:.3} %), more than max_miss_ratio {} \
                 ({:.3} %)",
                c.misses,
                c.ticks,
                100.0 * miss_ratio,
                ctx.max_miss_ratio,
                100.0 * ctx.max_miss_ratio
            )
        });
        // For ever, no per-tick records were kept: no list (a replay must not take an
        // empty one for "no misses") and no percentiles.
        let recorded = |p: Percentiles| (!ctx.forever).then_some(p);
        Self {
            header: ctx.header,
            failure,
            scenario: ctx.scenario.to_string(),
            clock: ctx.clock,
            ticks: c.ticks,
            misses: c.misses,
            miss_ratio,
            max_miss_ratio: ctx.max_miss_ratio,
            late: c.late,
            safe_state_ticks: c.safe_state_ticks,
            safe_state_entries: c.safe_state_entries,
            foreign_commands,
            future_commands: c.future,
            command_writer_changes,
            forever: ctx.forever,
            missed_ticks: (!ctx.forever).then(|| results.missed_ticks.clone()),
            safe_state_intervals: results.safe_intervals.clone(),
            miss_limit_ticks: ctx.loop_config.miss_limit_ticks,
            safe_current_a: ctx.loop_config.safe_current_a,
            trajectory_digest: results.digest_hex.clone(),
            metrics: results.metrics.clone(),
            end_to_end_us: recorded(results.end_to_end),
            release_lateness_us: recorded(results.release_lateness),
            wall_s: ctx.wall_s,
            ticks_per_s: c.ticks as f64 / ctx.wall_s.max(1e-9),
            realtime: RealtimeGranted::from(ctx.realtime),
        }
    }
}

/// The timing of every applied command's control step as CSV
/// ([`skyloop_shared_types::timing::CSV_HEADER`] and one line per step).
pub fn timing_csv(results: &LoopResults) -> String {
    let mut csv = String::with_capacity(100 * results.timings.len() + 200);
    csv.push_str(skyloop_shared_types::timing::CSV_HEADER);
    csv.push('\n');
    for t in &results.timings {
        csv.push_str(&t.to_csv());
        csv.push('\n');
    }
    csv
}
