//! The controller as a service: its loop body served until shutdown
//! ([`skyloop_runtime::input_loop!`]), the live counters its stats (and `STATUS=`) are made of
//! and the summary it writes when it stops, with the run's law history.

use crate::law_history::{law_name, LawHistory};
use crate::law_loader::LawDescription;
use crate::manager::LawManager;
use crate::ControllerLoop;
use skyloop_runtime::input_loop::{fill_input_stats, watching};
use skyloop_runtime::live::LiveCounters;
use skyloop_runtime::skeleton::{SummaryHeader, Watched};
use skyloop_shared_types::messages::{Stats, Topic};

/// The live counters, in order.
pub const COUNTERS: [&str; 5] = [
    "commands",
    "law swaps",
    "law faults",
    "foreign estimates",
    "ticks up to",
];

/// Copies the controller's live counters into its stats (the law's name and generation
/// come with the loop's samples).
pub fn fill_stats(live: &LiveCounters, stats: &mut Stats) {
    fill_input_stats(live, stats);
    stats.law.swaps = live.load(1);
    stats.law.faults = live.load(2);
}

/// The topic whose foreign samples the supervision thread reports: estimates.
pub const WATCHED: Watched = watching(Topic::Estimate);

skyloop_runtime::input_loop!(ControllerLoop, |lp| [lp.laws().swaps, lp.laws().faults]);

/// The controller's summary document.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ControllerSummary {
    /// `schema_version`, service, instance and outcome (`stopped` or `failed`).
    #[serde(flatten)]
    pub header: SummaryHeader,
    /// Commands published.
    pub commands: u64,
    /// Laws installed by swaps.
    pub law_swaps: u64,
    /// Faults of the running or the warm law.
    pub law_faults: u64,
    /// Generation of the law running at the end (0: the safe law).
    pub law_generation: u64,
    /// Estimates from a publisher other than the observer, dropped.
    pub foreign_estimates: u64,
    /// Keyframes published.
    pub keyframes_published: u64,
    /// Keyframes that could not be published.
    pub keyframes_lost: u64,
    /// Times the estimate writer was replaced by a successor (a restarted observer).
    pub estimate_writer_changes: u64,
    /// The law the controller started with.
    pub law_at_start: LawDescription,
    /// The name of the law running at the end (`safe` for the safe law; `unknown` if the
    /// law manager died).
    pub final_law: String,
    /// The law running at the end (`None` for the safe law).
    pub final_law_detail: Option<LawDescription>,
    /// Every take-over, refused swap and fault, oldest first (bounded).
    pub law_history: LawHistory,
    /// Events the loop could not report (event ring full): the history misses them.
    pub events_lost: u64,
    /// Law history entries not published on the `events/laws` topic (telemetry: the
    /// history above has them).
    pub events_unpublished: u64,
}

impl ControllerSummary {
    /// The summary of `lp` and `manager` (after its last pump), under `header`;
    /// `initial` is the law the controller started with.
    pub fn of(
        header: SummaryHeader,
        lp: &ControllerLoop,
        manager: Option<&LawManager>,
        initial: LawDescription,
    ) -> Self {
        let status = manager.map(LawManager::status);
        let final_law_detail = status.and_then(|s| s.law.clone());
        Self {
            header,
            commands: lp.handled,
            law_swaps: lp.laws().swaps,
            law_faults: lp.laws().faults,
            law_generation: lp.laws().current_generation(),
            foreign_estimates: lp.input().foreign(),
            keyframes_published: lp.keyframes_published,
            keyframes_lost: lp.keyframes_lost,
            estimate_writer_changes: lp.input().writer_changes(),
            law_at_start: initial,
            // Without the manager (it panicked) the running law's name is not known here.
            final_law: match manager {
                Some(_) => law_name(final_law_detail.as_ref()),
                None => "unknown".to_string(),
            },
            final_law_detail,
            law_history: manager.map(|m| m.history().clone()).unwrap_or_default(),
            events_lost: status.map_or(0, |s| s.events_lost),
            events_unpublished: manager.map_or(0, LawManager::events_unpublished),
        }
    }
}
