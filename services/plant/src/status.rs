//! What the plant shows while it runs: its live counters (stored after every tick with
//! relaxed atomics) and the `STATUS=` line the supervision thread makes of them.

use crate::runs::Progress;
use crate::PlantLoop;
use skyloop_runtime::live::LiveCounters;
use skyloop_runtime::skeleton::{Supervised, Watched};
use skyloop_shared_types::messages::Topic;

/// The counters of `STATUS=`, in order.
pub const COUNTERS: [&str; 6] = [
    "ticks",
    "misses",
    "late",
    "safe-state ticks",
    "foreign commands",
    "safe-state entries",
];
const TICKS: usize = 0;
const MISSES: usize = 1;
const LATE: usize = 2;
const SAFE_STATE_TICKS: usize = 3;
const FOREIGN: usize = 4;

/// The topic whose foreign samples the supervision thread reports: commands.
pub const WATCHED: Watched = Watched {
    topic: Topic::Command,
    counter: FOREIGN,
};

/// `ticks N, misses M (x %), late L, …`, or what the plant waits for.
pub fn status_line(live: &LiveCounters) -> String {
    if !live.running() {
        return "waiting for the observer and the controller".into();
    }
    let ticks = live.load(TICKS);
    let misses = live.load(MISSES);
    format!(
        "ticks {ticks}, misses {misses} ({:.2} %), late {}, safe-state ticks {}, foreign commands {}",
        100.0 * misses as f64 / ticks.max(1) as f64,
        live.load(LATE),
        live.load(SAFE_STATE_TICKS),
        live.load(FOREIGN),
    )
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
        ]);
        self.heartbeat().beat();
    }

    fn first_tick_done(&self) {
        self.ready();
    }
}
