//! The observer as a service: its loop body served until shutdown
//! ([`skyloop_runtime::input_loop!`]), the live counters its stats (and `STATUS=`) are made of
//! and the summary it writes when it stops (its keyframes among the counts).

use crate::ObserverLoop;
use skyloop_runtime::input_loop::{fill_input_stats, watching};
use skyloop_runtime::live::LiveCounters;
use skyloop_runtime::skeleton::{SummaryHeader, Watched};
use skyloop_shared_types::messages::{Stats, Topic};

/// The live counters, in order.
pub const COUNTERS: [&str; 5] = [
    "estimates",
    "bad measurements",
    "covariance resets",
    "foreign measurements",
    "ticks up to",
];

/// The topic whose foreign samples the supervision thread reports: measurements.
pub const WATCHED: Watched = watching(Topic::Measurement);

/// Copies the observer's live counters into its stats.
pub fn fill_stats(live: &LiveCounters, stats: &mut Stats) {
    fill_input_stats(live, stats);
    stats.observer.bad_measurements = live.load(1);
    stats.observer.covariance_resets = live.load(2);
}

skyloop_runtime::input_loop!(ObserverLoop, |lp| [lp.bad_inputs, lp.resets]);

/// The observer's summary document.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ObserverSummary {
    /// `schema_version`, service, instance and outcome (`stopped` or `failed`).
    #[serde(flatten)]
    pub header: SummaryHeader,
    /// The estimator (`ekf`, `fixed`, `truth`).
    pub observer: &'static str,
    /// Estimates published.
    pub estimates: u64,
    /// Measurements with unusable input.
    pub bad_measurements: u64,
    /// Covariance resets.
    pub covariance_resets: u64,
    /// Measurements from a publisher other than the plant, dropped.
    pub foreign_measurements: u64,
    /// Times the measurement writer was replaced by a successor (a restarted plant).
    pub measurement_writer_changes: u64,
    /// Keyframes published.
    pub keyframes: u64,
    /// Keyframes that could not be published.
    pub keyframes_lost: u64,
}

impl ObserverSummary {
    /// The summary of `lp`, running `observer`, under `header`.
    pub fn of(header: SummaryHeader, observer: &'static str, lp: &ObserverLoop) -> Self {
        Self {
            header,
            observer,
            estimates: lp.handled,
            bad_measurements: lp.bad_inputs,
            covariance_resets: lp.resets,
            foreign_measurements: lp.input().foreign(),
            measurement_writer_changes: lp.input().writer_changes(),
            keyframes: lp.keyframes().map_or(0, |k| k.published),
            keyframes_lost: lp.keyframes().map_or(0, |k| k.lost),
        }
    }
}
