//! [`TickWindow`]: messages grouped by tick with a bounded look-ahead. The recorder's
//! reader threads each take their own topics, so in file order tick k's estimate may come
//! after tick k+3's measurement; a consumer that pairs the messages of one tick (a Truth
//! with its Command) holds them here until the window has moved past their tick, instead
//! of holding the whole file. A message whose tick is older than the window's start (its
//! tick was already given out) is handed back as [`TooLate`] for the consumer to report,
//! never dropped silently. Messages with no tick (events) do not belong here.

use std::collections::BTreeMap;

/// A message that came after its tick had left the window.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TooLate<T> {
    /// Its tick.
    pub tick: u64,
    /// The first tick the window still held when it came.
    pub window_start_tick: u64,
    /// The message, handed back.
    pub item: T,
}

/// Messages held by tick until the newest tick seen is `span_ticks` past theirs.
#[derive(Debug, Clone)]
pub struct TickWindow<T> {
    span_ticks: u64,
    held: BTreeMap<u64, Vec<T>>,
    /// Ticks below this were given out.
    start_tick: u64,
    newest_tick: Option<u64>,
}

impl<T> TickWindow<T> {
    /// The span the consumers of this crate use: ≈ 4 s of the loop at 1 kHz, far more
    /// than the recorder's reader threads drift apart.
    pub const DEFAULT_SPAN_TICKS: u64 = 4096;

    /// A window that gives a tick out once a tick `span_ticks` (at least 1) newer has come.
    pub fn new(span_ticks: u64) -> Self {
        Self {
            span_ticks: span_ticks.max(1),
            held: BTreeMap::new(),
            start_tick: 0,
            newest_tick: None,
        }
    }

    /// The window's span, ticks.
    pub fn span_ticks(&self) -> u64 {
        self.span_ticks
    }

    /// The first tick not yet given out.
    pub fn start_tick(&self) -> u64 {
        self.start_tick
    }

    /// How many ticks are held.
    pub fn held_ticks(&self) -> usize {
        self.held.len()
    }

    /// Holds `item` of `tick`; hands it back if its tick was already given out.
    pub fn push(&mut self, tick: u64, item: T) -> Result<(), TooLate<T>> {
        if tick < self.start_tick {
            return Err(TooLate {
                tick,
                window_start_tick: self.start_tick,
                item,
            });
        }
        self.newest_tick = Some(self.newest_tick.map_or(tick, |n| n.max(tick)));
        self.held.entry(tick).or_default().push(item);
        Ok(())
    }

    /// The oldest tick held and its messages (in the order they came), once the newest
    /// tick seen is at least `span_ticks` past it.
    pub fn pop_ready(&mut self) -> Option<(u64, Vec<T>)> {
        let newest = self.newest_tick?;
        let (&oldest, _) = self.held.first_key_value()?;
        if newest - oldest < self.span_ticks {
            return None;
        }
        self.pop_oldest()
    }

    /// The oldest tick held and its messages, whatever the window (at the end of the
    /// stream).
    pub fn pop_oldest(&mut self) -> Option<(u64, Vec<T>)> {
        let (tick, items) = self.held.pop_first()?;
        self.start_tick = tick + 1;
        Some((tick, items))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_out_of_order_come_out_grouped_by_tick_in_order() {
        let mut w = TickWindow::new(4);
        // File order: tick k's estimate after tick k+3's measurement.
        for (tick, what) in [(0, "m"), (1, "m"), (2, "m"), (0, "e"), (3, "m"), (1, "e")] {
            w.push(tick, what).unwrap();
        }
        assert_eq!(w.pop_ready(), None, "tick 0 may still get messages");
        w.push(4, "m").unwrap();
        assert_eq!(w.pop_ready(), Some((0, vec!["m", "e"])));
        assert_eq!(w.pop_ready(), None);
        w.push(2, "e").unwrap();
        w.push(6, "m").unwrap();
        assert_eq!(w.pop_ready(), Some((1, vec!["m", "e"])));
        assert_eq!(w.pop_ready(), Some((2, vec!["m", "e"])));
        assert_eq!(w.pop_ready(), None);
        assert_eq!(w.start_tick(), 3);
        let rest: Vec<_> = std::iter::from_fn(|| w.pop_oldest()).collect();
        assert_eq!(rest, [(3, vec!["m"]), (4, vec!["m"]), (6, vec!["m"])]);
    }

    #[test]
    fn a_message_older_than_the_window_is_handed_back() {
        let mut w = TickWindow::new(2);
        w.push(10, 'a').unwrap();
        w.push(12, 'b').unwrap();
        assert_eq!(w.pop_ready(), Some((10, vec!['a'])));
        let late = w.push(10, 'c').unwrap_err();
        assert_eq!(
            late,
            TooLate {
                tick: 10,
                window_start_tick: 11,
                item: 'c'
            }
        );
        // A tick inside the window is still taken.
        w.push(11, 'd').unwrap();
        assert_eq!(w.pop_oldest(), Some((11, vec!['d'])));
    }

    #[test]
    fn the_window_holds_no_more_than_its_span() {
        let mut w = TickWindow::new(16);
        let mut out = Vec::new();
        for tick in 0..1000u64 {
            // Each tick's two messages arrive up to 3 ticks apart.
            w.push(tick, tick).unwrap();
            if tick >= 3 {
                w.push(tick - 3, tick - 3).unwrap();
            }
            while let Some((k, items)) = w.pop_ready() {
                out.push((k, items.len()));
            }
            assert!(w.held_ticks() <= 17, "{} ticks held", w.held_ticks());
        }
        while let Some((k, items)) = w.pop_oldest() {
            out.push((k, items.len()));
        }
        assert_eq!(out.len(), 1000);
        assert!(out.iter().enumerate().all(|(i, &(k, _))| k == i as u64));
        assert!(out[..997].iter().all(|&(_, n)| n == 2));
    }
}
