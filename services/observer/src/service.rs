//! The observer as a service: its loop body served until shutdown
//! ([`skyloop_runtime::skeleton::EventDriven`]), the live counters its stats (and `STATUS=`) are made of
//! and the summary it writes when it stops (its keyframes among the counts).

use crate::ObserverLoop;
use skyloop_runtime::live::LiveCounters;
use skyloop_runtime::ports::{TransferError, Wake};
use skyloop_runtime::skeleton::{EventDriven, InputStamps, SummaryHeader, Watched};
use skyloop_shared_types::messages::{Stats, Topic, NO_TICK};
use std::time::Duration;

/// The live counters, in order.
pub const COUNTERS: [&str; 5] = [
    "estimates",
    "bad measurements",
    "covariance resets",
    "foreign measurements",
    "ticks up to",
];

/// The topic whose foreign samples the supervision thread reports: measurements.
pub const WATCHED: Watched = Watched {
    topic: Topic::Measurement,
    counter: 3,
};

/// Copies the observer's live counters into its stats.
pub fn fill_stats(live: &LiveCounters, stats: &mut Stats) {
    stats.counters.handled = live.load(0);
    stats.observer.bad_measurements = live.load(1);
    stats.observer.covariance_resets = live.load(2);
    stats.counters.foreign_samples = live.load(3);
    stats.counters.tick = live.load(4).checked_sub(1).unwrap_or(NO_TICK);
}

impl EventDriven for ObserverLoop {
    fn wait(&self, timeout: Duration) -> Result<Wake, TransferError> {
        self.input().wait(timeout)
    }

    fn serve_pending(&mut self) -> Result<usize, TransferError> {
        ObserverLoop::serve_pending(self)
    }

    fn input_pending(&self) -> Result<bool, TransferError> {
        self.input().has_pending()
    }

    fn discard_wakes(&self) -> Result<(), TransferError> {
        self.input().discard_wakes()
    }

    fn last_input(&self) -> Option<InputStamps> {
        self.last_input
    }

    fn store_counters(&self, live: &LiveCounters) {
        live.store_all(&[
            self.handled,
            self.bad_inputs,
            self.resets,
            self.input().foreign(),
            self.last_tick.map_or(0, |k| k + 1),
        ]);
    }
}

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
