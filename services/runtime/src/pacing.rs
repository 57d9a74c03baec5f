//! Paced input (loop.ron's `poll_window_us`, `poll_lead_us`): a receiver that knows when
//! its input is due polls its subscriber instead of sleeping on the event, so that the hop
//! costs a look into shared memory instead of the wake-up of an idle core.
//!
//! Every input of tick k carries the tick's release t_k and the time its producer
//! published it. The pacer keeps the offsets (publish − release) of the last
//! [`HISTORY`] inputs; the input of the tick released at t is due from t + the smallest of
//! them. The receiver sleeps (absolute `clock_nanosleep` on CLOCK_MONOTONIC) until
//! `poll_lead_us` before that, then looks for its input, yielding the CPU between looks
//! (so that a process sharing the core still runs), until it comes or `poll_window_us`
//! has passed; then it falls back to the event wait. In lockstep (release 0) the window
//! opens at once after the receiver's own output. Bounded (the window), allocation-free
//! and lock-free.

use crate::clock::{now_ns, sleep_until_ns};
use skyloop_shared_types::config::LoopConfig;

/// Offsets remembered: the earliest of the last this many inputs sets the window.
pub const HISTORY: usize = 32;

/// The loop file's pacing settings, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PollSettings {
    /// How long before the earliest recent arrival the window opens, ns.
    pub lead_ns: u64,
    /// How long the window stays open, ns (0: no polling).
    pub window_ns: u64,
}

impl PollSettings {
    /// From loop.ron's `poll_lead_us` and `poll_window_us`.
    pub fn from_us(lead_us: u32, window_us: u32) -> Self {
        Self {
            lead_ns: u64::from(lead_us) * 1000,
            window_ns: u64::from(window_us) * 1000,
        }
    }
}

/// The pacer loop.ron asks for, in a loop of tick `tick_period_s`; `None` when its
/// `poll_window_us` is 0.
pub fn pacer_for(loop_config: &LoopConfig, tick_period_s: f64) -> Option<InputPacer> {
    InputPacer::new(
        PollSettings::from_us(loop_config.poll_lead_us, loop_config.poll_window_us),
        (tick_period_s * 1e9).round() as u64,
    )
}

/// When to poll for one input: from `open_ns` to `close_ns` on CLOCK_MONOTONIC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PollWindow {
    /// The window opens, ns.
    pub open_ns: u64,
    /// The window closes, ns.
    pub close_ns: u64,
}

impl PollWindow {
    /// The window closed no later than `deadline_ns`.
    pub fn until(self, deadline_ns: u64) -> Self {
        Self {
            open_ns: self.open_ns.min(deadline_ns),
            close_ns: self.close_ns.min(deadline_ns),
        }
    }
}

/// The arrival history of one receiver's input and the window of its next input.
#[derive(Debug, Clone)]
pub struct InputPacer {
    settings: PollSettings,
    period_ns: u64,
    offsets_ns: [u64; HISTORY],
    filled: usize,
    next: usize,
    armed: Option<PollWindow>,
    caught: u64,
    missed: u64,
}

impl InputPacer {
    /// A pacer for a loop of tick `period_ns`; `None` when `settings` has no window (the
    /// receiver only waits on its event).
    pub fn new(settings: PollSettings, period_ns: u64) -> Option<Self> {
        (settings.window_ns > 0).then_some(Self {
            settings,
            period_ns,
            offsets_ns: [0; HISTORY],
            filled: 0,
            next: 0,
            armed: None,
            caught: 0,
            missed: 0,
        })
    }

    /// Remembers that the input of the tick released at `release_ns` was published at
    /// `publish_ns` (a lockstep input, release 0, has no schedule and is not remembered).
    pub fn record(&mut self, release_ns: u64, publish_ns: u64) {
        if release_ns == 0 {
            return;
        }
        self.offsets_ns[self.next] = publish_ns.saturating_sub(release_ns);
        self.next = (self.next + 1) % HISTORY;
        self.filled = (self.filled + 1).min(HISTORY);
    }

    /// The smallest offset remembered, ns (`None` before the first input).
    pub fn earliest_offset_ns(&self) -> Option<u64> {
        self.offsets_ns[..self.filled].iter().copied().min()
    }

    /// The window for the input of the tick released at `release_ns`; `None` before the
    /// first input.
    pub fn window_for(&self, release_ns: u64) -> Option<PollWindow> {
        let due = release_ns + self.earliest_offset_ns()?;
        let open_ns = due.saturating_sub(self.settings.lead_ns);
        Some(PollWindow {
            open_ns,
            close_ns: open_ns + self.settings.window_ns,
        })
    }

    /// The lockstep window: open from `now_ns` for the window's length.
    pub fn window_from(&self, now_ns: u64) -> PollWindow {
        PollWindow {
            open_ns: now_ns,
            close_ns: now_ns + self.settings.window_ns,
        }
    }

    /// The input of the tick released at `release_ns`, published at `publish_ns`, was
    /// served at `now_ns`: remembers it and arms the window of the next tick's input
    /// (released one period later; in lockstep, from now).
    pub fn served(&mut self, release_ns: u64, publish_ns: u64, now_ns: u64) {
        self.record(release_ns, publish_ns);
        self.armed = if release_ns == 0 {
            Some(self.window_from(now_ns))
        } else {
            self.window_for(release_ns + self.period_ns)
        };
    }

    /// Counts one window: its input came within it (`caught`) or not.
    pub fn note(&mut self, caught: bool) {
        if caught {
            self.caught += 1;
        } else {
            self.missed += 1;
        }
    }

    /// Windows whose input came within them, and windows that closed without it.
    pub fn windows(&self) -> (u64, u64) {
        (self.caught, self.missed)
    }

    /// The armed window, once: a window that passed without its input is not polled
    /// again until the next input is served.
    pub fn take_window(&mut self) -> Option<PollWindow> {
        self.armed.take()
    }
}

/// Sleeps until `window` opens, then calls `ready` until it is true or the window has
/// closed, yielding the CPU between calls; true when `ready` was. A window already closed
/// looks once. Bounded by the window; allocates nothing.
pub fn poll_within<E>(
    window: PollWindow,
    mut ready: impl FnMut() -> Result<bool, E>,
) -> Result<bool, E> {
    let _ = sleep_until_ns(window.open_ns);
    loop {
        if ready()? {
            return Ok(true);
        }
        if now_ns() >= window.close_ns {
            return Ok(false);
        }
        std::thread::yield_now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn pacer(lead_us: u32, window_us: u32) -> InputPacer {
        InputPacer::new(PollSettings::from_us(lead_us, window_us), MS).unwrap()
    }

    #[test]
    fn no_window_no_pacer() {
        assert!(InputPacer::new(PollSettings::from_us(0, 0), MS).is_none());
    }

    #[test]
    fn the_window_opens_lead_before_the_earliest_recent_offset() {
        let mut p = pacer(20, 200);
        assert_eq!(p.window_for(10 * MS), None, "no history yet");
        p.served(5 * MS, 5 * MS + 90_000, 5 * MS + 91_000);
        p.served(6 * MS, 6 * MS + 70_000, 6 * MS + 71_000);
        p.served(7 * MS, 7 * MS + 80_000, 7 * MS + 81_000);
        assert_eq!(p.earliest_offset_ns(), Some(70_000));
        let w = p.take_window().expect("armed after an input");
        assert_eq!(w.open_ns, 8 * MS + 50_000);
        assert_eq!(w.close_ns, 8 * MS + 250_000);
        assert_eq!(p.take_window(), None, "a window is polled once");
    }

    #[test]
    fn old_offsets_fall_out_of_the_history() {
        let mut p = pacer(0, 100);
        p.record(MS, MS + 10_000);
        for k in 2..2 + HISTORY as u64 {
            p.record(k * MS, k * MS + 50_000);
        }
        assert_eq!(p.earliest_offset_ns(), Some(50_000));
    }

    #[test]
    fn a_lockstep_input_opens_the_window_at_once_and_is_not_remembered() {
        let mut p = pacer(10, 300);
        p.served(0, 123, 1_000);
        assert_eq!(
            p.take_window(),
            Some(PollWindow {
                open_ns: 1_000,
                close_ns: 301_000
            })
        );
        assert_eq!(p.earliest_offset_ns(), None);
    }

    #[test]
    fn a_window_is_cut_at_a_deadline() {
        let w = PollWindow {
            open_ns: 100,
            close_ns: 500,
        };
        assert_eq!(
            w.until(300),
            PollWindow {
                open_ns: 100,
                close_ns: 300
            }
        );
        assert_eq!(w.until(50).open_ns, 50);
    }

    #[test]
    fn polling_stops_when_ready_or_when_the_window_closes() {
        let now = now_ns();
        let closed = PollWindow {
            open_ns: now,
            close_ns: now,
        };
        let mut looks = 0;
        assert_eq!(
            poll_within::<()>(closed, || {
                looks += 1;
                Ok(false)
            }),
            Ok(false)
        );
        assert_eq!(looks, 1, "a closed window looks once");
        let open = PollWindow {
            open_ns: now,
            close_ns: now + 1000 * MS,
        };
        let mut looks = 0;
        assert_eq!(
            poll_within::<()>(open, || {
                looks += 1;
                Ok(looks == 3)
            }),
            Ok(true)
        );
        assert_eq!(looks, 3);
        assert_eq!(
            poll_within(open, || Err::<bool, _>("broken")),
            Err("broken")
        );
    }
}
