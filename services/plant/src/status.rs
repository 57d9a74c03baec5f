//! What the plant shows while it runs: its live counters (stored after every tick with
//! relaxed atomics) and how the supervision thread copies them into the plant's stats
//! (from which `STATUS=` is made: [`skyloop_shared_types::telemetry::status_line`]).

use crate::runs::Progress;
use crate::PlantLoop;
use skyloop_runtime::live::LiveCounters;
use skyloop_runtime::skeleton::{Supervised, Watched};
use skyloop_shared_types::messages::{Stats, Topic, NO_TICK};

/// The live counters, in order.
pub const COUNTERS: [&str; 7] = [
    "ticks",
    "misses",
    "late",
    "safe-state ticks",
    "foreign commands",
    "safe-state entries",
    "in safe state",
];
const TICKS: usize = 0;
const MISSES: usize = 1;
const LATE: usize = 2;
const SAFE_STATE_TICKS: usize = 3;
const FOREIGN: usize = 4;
const SAFE_STATE_ENTRIES: usize = 5;
const IN_SAFE_STATE: usize = 6;

/// The topic whose foreign samples the supervision thread reports: commands.
pub const WATCHED: Watched = Watched {
    topic: Topic::Command,
    counter: FOREIGN,
};

/// Copies the plant's live counters into its stats.
pub fn fill_stats(live: &LiveCounters, stats: &mut Stats) {
    let c = &mut stats.counters;
    c.handled = live.load(TICKS);
    c.tick = c.handled.checked_sub(1).unwrap_or(NO_TICK);
    c.misses = live.load(MISSES);
    c.late = live.load(LATE);
    c.safe_state_ticks = live.load(SAFE_STATE_TICKS);
    c.safe_state_entries = live.load(SAFE_STATE_ENTRIES);
    c.in_safe_state = live.load(IN_SAFE_STATE);
    c.foreign_samples = live.load(FOREIGN);
}

impl Progress for Supervised {
    fn ticked(&self, lp: &PlantLoop) {
        let c = lp.counters();
        self.live().store_all(&[
            c.ticks,
            c.misses,
            c.late,
            c.safe_state_ticks,
            lp.foreign_commands(),
            c.safe_state_entries,
            u64::from(lp.in_safe_state()),
        ]);
        self.heartbeat().beat();
    }

    fn first_tick_done(&self) {
        self.ready();
    }
}
