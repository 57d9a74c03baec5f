//! A small window that puts the loop's messages back in tick order before they are
//! written. The reader drains topic after topic, so the messages of one tick arrive from
//! several topics in any order and a few hundred ticks apart at worst (one subscriber
//! buffer, [`skyloop_runtime::ports::SUBSCRIBER_BUFFER`], per topic and drain). A segment
//! must hold exactly the messages of ticks [a, b), so the writer holds each tick until
//! a message [`WINDOW_TICKS`] ticks newer has arrived (or the loop went quiet), then
//! releases ticks oldest first, each tick's messages in their arrival order.
//!
//! The window is bounded: in ticks, and in messages ([`WINDOW_MESSAGES`]: the oldest tick
//! goes out early when more are held). A message older than what was released already is
//! *late*: released at once (the writer puts it into the segment being written and
//! counts it). A message far older than that (more than a window) means the ticks went
//! back: its writer restarted (a restarted plant counts from 0 again); everything held
//! is released first, and the window starts again from the new run.

use std::collections::{BTreeMap, VecDeque};

/// Ticks the window holds: twice a subscriber buffer (256 samples) per topic and drain.
pub const WINDOW_TICKS: u64 = 512;

/// Messages the window holds at most (≈ [`WINDOW_TICKS`] of every topic, with room).
pub const WINDOW_MESSAGES: usize = 8 * WINDOW_TICKS as usize;

/// A message the window lets out, in order.
#[derive(Debug, PartialEq)]
pub struct Released<T> {
    /// Its tick.
    pub tick: u64,
    /// The message.
    pub item: T,
    /// True when it came after its tick had been released (it is out of order).
    pub late: bool,
}

/// What happened to a message pushed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pushed {
    /// Held in the window (in order).
    Held,
    /// Late: released at once, out of order.
    Late,
    /// Its tick went back by more than the window: what was held was released first (the
    /// old run), the window starts again with it.
    WentBack,
}

/// The reorder window.
#[derive(Debug)]
pub struct ReorderWindow<T> {
    window_ticks: u64,
    max_messages: usize,
    held: BTreeMap<u64, VecDeque<T>>,
    count: usize,
    newest: Option<u64>,
    /// Every tick below this has been released.
    released_below: u64,
}

impl<T> Default for ReorderWindow<T> {
    fn default() -> Self {
        Self::new(WINDOW_TICKS, WINDOW_MESSAGES)
    }
}

impl<T> ReorderWindow<T> {
    /// A window of `window_ticks` ticks and at most `max_messages` messages.
    pub fn new(window_ticks: u64, max_messages: usize) -> Self {
        Self {
            window_ticks: window_ticks.max(1),
            max_messages: max_messages.max(1),
            held: BTreeMap::new(),
            count: 0,
            newest: None,
            released_below: 0,
        }
    }

    /// Messages held.
    pub fn len(&self) -> usize {
        self.count
    }

    /// True when nothing is held.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Takes `item` of `tick`; appends to `out` whatever that lets out, in order.
    pub fn push(&mut self, tick: u64, item: T, out: &mut Vec<Released<T>>) -> Pushed {
        let mut pushed = Pushed::Held;
        if tick < self.released_below {
            if tick.saturating_add(self.window_ticks) >= self.released_below {
                out.push(Released {
                    tick,
                    item,
                    late: true,
                });
                return Pushed::Late;
            }
            self.release_all(out);
            self.released_below = tick;
            self.newest = None;
            pushed = Pushed::WentBack;
        }
        self.held.entry(tick).or_default().push_back(item);
        self.count += 1;
        self.newest = Some(self.newest.map_or(tick, |n| n.max(tick)));
        let newest = self.newest.unwrap_or(tick);
        // Ticks a whole window older than the newest are complete.
        while let Some((&oldest, _)) = self.held.first_key_value() {
            let complete = oldest.saturating_add(self.window_ticks) <= newest;
            if !complete && self.count <= self.max_messages {
                break;
            }
            self.release_first(out);
        }
        pushed
    }

    /// Lets everything out (the loop went quiet, or the recording ends).
    pub fn release_all(&mut self, out: &mut Vec<Released<T>>) {
        while !self.held.is_empty() {
            self.release_first(out);
        }
    }

    fn release_first(&mut self, out: &mut Vec<Released<T>>) {
        if let Some((tick, items)) = self.held.pop_first() {
            self.count -= items.len();
            self.released_below = self.released_below.max(tick + 1);
            out.extend(items.into_iter().map(|item| Released {
                tick,
                item,
                late: false,
            }));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ticks(out: &[Released<&'static str>]) -> Vec<(u64, &'static str)> {
        out.iter().map(|r| (r.tick, r.item)).collect()
    }

    #[test]
    fn ticks_from_several_topics_in_any_order_come_out_in_tick_order() {
        let mut w = ReorderWindow::new(8, 100);
        let mut out = Vec::new();
        // One drain: measurements 0..=5, then estimates 0..=5: nothing is complete yet.
        for t in 0..=5 {
            assert_eq!(w.push(t, "m", &mut out), Pushed::Held);
        }
        for t in 0..=5 {
            w.push(t, "e", &mut out);
        }
        assert!(out.is_empty());
        // The next drain reaches tick 9: 0 and 1 are a window older, out, each tick's
        // messages in arrival order.
        for t in 6..=9 {
            w.push(t, "m", &mut out);
        }
        assert_eq!(ticks(&out), vec![(0, "m"), (0, "e"), (1, "m"), (1, "e")]);
        out.clear();
        w.release_all(&mut out);
        assert_eq!(out.len(), 12);
        assert!(out.windows(2).all(|p| p[0].tick <= p[1].tick));
        assert!(w.is_empty());
    }

    #[test]
    fn a_late_message_is_let_out_at_once_and_marked() {
        let mut w = ReorderWindow::new(2, 100);
        let mut out = Vec::new();
        for t in 0..10 {
            w.push(t, "m", &mut out);
        }
        let released = out.len();
        assert_eq!(w.push(7, "late", &mut out), Pushed::Late);
        assert_eq!(out.len(), released + 1);
        assert!(out.last().unwrap().late);
    }

    #[test]
    fn ticks_that_go_back_release_the_old_run_first_and_start_again() {
        let mut w = ReorderWindow::new(4, 100);
        let mut out = Vec::new();
        for t in 1000..1010 {
            w.push(t, "old", &mut out);
        }
        out.clear();
        assert_eq!(w.push(0, "new", &mut out), Pushed::WentBack);
        assert!(out.iter().all(|r| r.item == "old" && !r.late));
        assert_eq!(out.len(), 4, "1006..=1009 were still held");
        out.clear();
        for t in 1..10 {
            w.push(t, "new", &mut out);
        }
        assert_eq!(out.first().map(|r| r.tick), Some(0));
        assert!(out.iter().all(|r| !r.late));
    }

    #[test]
    fn the_window_never_holds_more_than_its_messages() {
        let mut w = ReorderWindow::new(1000, 10);
        let mut out = Vec::new();
        for i in 0..100 {
            w.push(i / 5, "m", &mut out);
            assert!(w.len() <= 10, "{} held", w.len());
        }
        assert!(out.windows(2).all(|p| p[0].tick <= p[1].tick));
    }
}
