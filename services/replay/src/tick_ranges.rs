//! [`TickRanges`]: a set of ticks kept as sorted, disjoint, inclusive ranges. A recording
//! of an hour has 3.6 million ticks per topic but, unless it is full of holes, a handful
//! of ranges: the replay's first pass keeps which ticks each topic has in this form, so
//! its memory grows with the holes, not with the length.

/// Sorted, disjoint, non-adjacent inclusive ranges of ticks.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TickRanges {
    ranges: Vec<(u64, u64)>,
}

impl TickRanges {
    /// No ticks.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `tick`; cheap when ticks come nearly in order.
    pub fn insert(&mut self, tick: u64) {
        if let Some(last) = self.ranges.last_mut() {
            if tick >= last.0 && tick <= last.1 {
                return;
            }
            if tick == last.1 + 1 {
                last.1 = tick;
                return;
            }
            if tick > last.1 {
                self.ranges.push((tick, tick));
                return;
            }
        } else {
            self.ranges.push((tick, tick));
            return;
        }
        // Out of order: find the first range ending at or after tick - 1.
        let i = self
            .ranges
            .partition_point(|&(_, b)| b.saturating_add(1) < tick);
        if i < self.ranges.len() && self.ranges[i].0 <= tick && tick <= self.ranges[i].1 {
            return;
        }
        if i < self.ranges.len() && self.ranges[i].1 + 1 == tick {
            self.ranges[i].1 = tick;
            if i + 1 < self.ranges.len() && self.ranges[i + 1].0 == tick + 1 {
                self.ranges[i].1 = self.ranges[i + 1].1;
                self.ranges.remove(i + 1);
            }
            return;
        }
        if i < self.ranges.len() && self.ranges[i].0 == tick + 1 {
            self.ranges[i].0 = tick;
            return;
        }
        self.ranges.insert(i, (tick, tick));
    }

    /// Takes the smallest tick out of the set.
    pub fn remove_first(&mut self) {
        if let Some(first) = self.ranges.first_mut() {
            if first.0 == first.1 {
                self.ranges.remove(0);
            } else {
                first.0 += 1;
            }
        }
    }

    /// Whether `tick` is in the set.
    pub fn contains(&self, tick: u64) -> bool {
        let i = self.ranges.partition_point(|&(_, b)| b < tick);
        i < self.ranges.len() && self.ranges[i].0 <= tick
    }

    /// The ranges, in order.
    pub fn ranges(&self) -> &[(u64, u64)] {
        &self.ranges
    }

    /// The smallest tick.
    pub fn first(&self) -> Option<u64> {
        self.ranges.first().map(|r| r.0)
    }

    /// The largest tick.
    pub fn last(&self) -> Option<u64> {
        self.ranges.last().map(|r| r.1)
    }

    /// How many ticks of `a..=b` are in the set.
    pub fn count_within(&self, a: u64, b: u64) -> u64 {
        self.ranges
            .iter()
            .filter(|&&(x, y)| y >= a && x <= b)
            .map(|&(x, y)| y.min(b) - x.max(a) + 1)
            .sum()
    }

    /// The ranges of `a..=b` that are not in the set, in order.
    pub fn holes_within(&self, a: u64, b: u64) -> Vec<(u64, u64)> {
        let mut out = Vec::new();
        let mut next = a;
        for &(x, y) in &self.ranges {
            if y < next {
                continue;
            }
            if x > b {
                break;
            }
            if x > next {
                out.push((next, x - 1));
            }
            next = y.saturating_add(1);
            if next > b {
                return out;
            }
        }
        if next <= b {
            out.push((next, b));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_in_order_make_one_range_and_holes_are_found() {
        let mut r = TickRanges::new();
        for t in (0..100).chain(150..200) {
            r.insert(t);
        }
        assert_eq!(r.ranges(), &[(0, 99), (150, 199)]);
        assert!(r.contains(99) && !r.contains(100) && r.contains(150));
        assert_eq!(r.holes_within(0, 210), vec![(100, 149), (200, 210)]);
        assert_eq!(r.holes_within(10, 20), vec![]);
        assert_eq!(r.count_within(90, 160), 10 + 11);
    }

    #[test]
    fn out_of_order_ticks_merge_with_their_neighbours() {
        let mut r = TickRanges::new();
        for t in [5, 7, 3, 6, 4, 10, 8, 9, 0, 2, 1, 7] {
            r.insert(t);
        }
        assert_eq!(r.ranges(), &[(0, 10)]);
        let mut r = TickRanges::new();
        for t in [10, 20, 15, 11, 19] {
            r.insert(t);
        }
        assert_eq!(r.ranges(), &[(10, 11), (15, 15), (19, 20)]);
    }
}
