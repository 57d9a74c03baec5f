//! What the two services that serve one input topic share — the observer (Measurement{k}
//! → Estimate{k}) and the controller (Estimate{k} → Command{k}) — beyond
//! [`crate::skeleton`], so that each says only what is its own: the layout of their live
//! counters (inputs served, two of the service's own, foreign samples of the input, ticks
//! up to) and the stats made of it ([`watching`], [`fill_input_stats`]), their loop's
//! [`EventDriven`](crate::skeleton::EventDriven) side over its input receiver
//! ([`input_loop!`](crate::input_loop!)), and the run from `READY=1` to the supervision
//! thread's end ([`serve_supervised`]).

use crate::live::LiveCounters;
use crate::pacing::pacer_for;
use crate::ports::TransferError;
use crate::service::ServiceContext;
use crate::skeleton::{serve_until_shutdown, EventDriven, Supervised, Watched};
use skyloop_shared_types::messages::{Stats, Topic, NO_TICK};

/// Index of the inputs-served counter among an input loop's live counters.
pub const SERVED_COUNTER: usize = 0;
/// Index of the counter of the input's foreign samples (dropped: another publisher's).
pub const FOREIGN_COUNTER: usize = 3;
/// Index of the counter of ticks up to the latest served (its tick + 1; 0: none yet).
pub const TICKS_COUNTER: usize = 4;

/// The supervision thread's watch over `input`, the topic the loop reads: its foreign
/// samples are the counter at [`FOREIGN_COUNTER`].
pub const fn watching(input: Topic) -> Watched {
    Watched {
        topic: input,
        counter: FOREIGN_COUNTER,
    }
}

/// Copies the counters every input loop has into `stats`: inputs served, foreign
/// samples and the latest tick ([`NO_TICK`] before the first). The service copies its
/// own two (counters 1 and 2).
pub fn fill_input_stats(live: &LiveCounters, stats: &mut Stats) {
    stats.counters.handled = live.load(SERVED_COUNTER);
    stats.counters.foreign_samples = live.load(FOREIGN_COUNTER);
    stats.counters.tick = live.load(TICKS_COUNTER).checked_sub(1).unwrap_or(NO_TICK);
}

/// Serves `lp` until shutdown under `supervised`: `READY=1`, the loop
/// ([`serve_until_shutdown`], paced when loop.ron's `poll_window_us` > 0, for ticks of
/// `tick_period_s`), then the supervision thread's end (after `STOPPING=1` when the loop
/// ended cleanly). Returns how the loop ended.
pub fn serve_supervised(
    lp: &mut impl EventDriven,
    ctx: &ServiceContext,
    supervised: Supervised,
    tick_period_s: f64,
) -> Result<(), TransferError> {
    supervised.ready();
    let pacer = pacer_for(&ctx.loop_config, tick_period_s);
    let result = serve_until_shutdown(lp, &ctx.shutdown, &supervised, pacer);
    supervised.finish(result.is_ok());
    result
}

/// Implements [`EventDriven`](crate::skeleton::EventDriven) for an input loop `$loop`:
/// one whose `input()` is the [`Receiver`](crate::ports::Receiver) it blocks on, whose
/// inherent `serve_pending()` serves every pending input, and whose public fields
/// `handled`, `last_tick` and `last_input` are what it served. Its live counters are
/// stored in the layout of this module, the service's own two (1 and 2) from
/// `|lp| [first, second]`.
#[macro_export]
macro_rules! input_loop {
    ($loop:ty, |$lp:ident| [$first:expr, $second:expr $(,)?]) => {
        impl $crate::skeleton::EventDriven for $loop {
            fn wait(
                &self,
                timeout: ::std::time::Duration,
            ) -> ::std::result::Result<$crate::ports::Wake, $crate::ports::TransferError> {
                self.input().wait(timeout)
            }

            fn serve_pending(
                &mut self,
            ) -> ::std::result::Result<usize, $crate::ports::TransferError> {
                <$loop>::serve_pending(self)
            }

            fn input_pending(&self) -> ::std::result::Result<bool, $crate::ports::TransferError> {
                self.input().has_pending()
            }

            fn discard_wakes(&self) -> ::std::result::Result<(), $crate::ports::TransferError> {
                self.input().discard_wakes()
            }

            fn last_input(&self) -> ::std::option::Option<$crate::skeleton::InputStamps> {
                self.last_input
            }

            fn store_counters(&self, live: &$crate::live::LiveCounters) {
                let $lp = self;
                // In the order of SERVED_COUNTER, the own two, FOREIGN_COUNTER, TICKS_COUNTER.
                live.store_all(&[
                    $lp.handled,
                    $first,
                    $second,
                    $lp.input().foreign(),
                    $lp.last_tick.map_or(0, |k| k + 1),
                ]);
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::messages::StatsSource;

    static NAMES: [&str; 5] = ["served", "own a", "own b", "foreign", "ticks up to"];

    #[test]
    fn the_common_counters_reach_the_stats_and_no_tick_before_the_first() {
        let live = LiveCounters::new(&NAMES);
        let mut stats = Stats::new(StatsSource::Observer);
        live.store_all(&[0, 1, 2, 0, 0]);
        fill_input_stats(&live, &mut stats);
        assert_eq!(stats.counters.tick, NO_TICK);
        live.store_all(&[41, 1, 2, 3, 41]);
        fill_input_stats(&live, &mut stats);
        assert_eq!(
            (
                stats.counters.handled,
                stats.counters.foreign_samples,
                stats.counters.tick
            ),
            (41, 3, 40)
        );
        assert_eq!(watching(Topic::Estimate).counter, FOREIGN_COUNTER);
    }
}
