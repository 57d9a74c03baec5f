//! Bad sensor data, caught before it reaches the filter: a channel that reads NaN or
//! infinity, sits at the end of its range (saturated), or repeats exactly the same value
//! for too many samples (frozen) is left out of this tick's update and flagged. A live
//! quantised channel with this noise repeats a value for 25 samples with a probability
//! below 1e-16 (deflection: P(equal neighbours) ≈ 0.2).

use super::layout::M;
use skyloop_shared_types::messages::EstimateStatus;

/// Per-channel history for the checks.
#[derive(Debug, Clone)]
pub struct ChannelHealth {
    range: [(f64, f64); M],
    frozen_after: u32,
    last: [f64; M],
    repeats: [u32; M],
}

/// The verdict on one tick's readings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Verdict {
    /// Bit i: channel i is usable.
    pub accepted: u32,
    /// `EstimateStatus::REJECTED_*` flags of the rejected channels.
    pub flags: u32,
}

impl Verdict {
    /// True when channel `i` is usable.
    pub fn accepts(&self, i: usize) -> bool {
        self.accepted & (1 << i) != 0
    }
    /// Rejected channels' bits.
    pub fn rejected(&self) -> u32 {
        !self.accepted & ((1u32 << M) - 1)
    }
}

impl ChannelHealth {
    /// With the channels' ranges and the frozen limit in samples.
    pub fn new(range: [(f64, f64); M], frozen_after: u32) -> Self {
        Self {
            range,
            frozen_after,
            last: [f64::NAN; M],
            repeats: [0; M],
        }
    }

    /// Its memory, for a keyframe: each channel's last finite reading (NaN: none) and
    /// how many times in a row it repeated.
    pub(crate) fn save(&self, last: &mut [f64; M], repeats: &mut [u32; M]) {
        *last = self.last;
        *repeats = self.repeats;
    }

    /// Back to the memory [`ChannelHealth::save`] gave (the ranges and the frozen limit
    /// are the configuration's).
    pub(crate) fn restore(&mut self, last: &[f64; M], repeats: &[u32; M]) {
        self.last = *last;
        self.repeats = *repeats;
    }

    /// Checks one tick's readings.
    pub fn check(&mut self, y: &[f64; M]) -> Verdict {
        let mut v = Verdict::default();
        for (i, &value) in y.iter().enumerate() {
            if !value.is_finite() {
                self.repeats[i] = 0;
                self.last[i] = f64::NAN;
                v.flags |= EstimateStatus::REJECTED_NON_FINITE;
                continue;
            }
            if value == self.last[i] {
                self.repeats[i] = self.repeats[i].saturating_add(1);
            } else {
                self.repeats[i] = 0;
                self.last[i] = value;
            }
            let (lo, hi) = self.range[i];
            if value <= lo || value >= hi {
                v.flags |= EstimateStatus::REJECTED_SATURATED;
            } else if self.repeats[i] + 1 >= self.frozen_after {
                v.flags |= EstimateStatus::REJECTED_FROZEN;
            } else {
                v.accepted |= 1 << i;
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn health() -> ChannelHealth {
        ChannelHealth::new([(-1.0, 1.0); M], 5)
    }

    fn reading(k: usize) -> [f64; M] {
        let mut y = [0.0; M];
        for (i, v) in y.iter_mut().enumerate() {
            *v = 1e-3 * ((k * 7 + i * 3) % 11) as f64;
        }
        y
    }

    #[test]
    fn live_channels_are_accepted() {
        let mut h = health();
        for k in 0..100 {
            let v = h.check(&reading(k));
            assert_eq!(v.rejected(), 0, "k={k}");
            assert_eq!(v.flags, 0);
        }
    }

    #[test]
    fn nan_infinity_saturation_and_freezing_are_rejected_with_their_flag() {
        let mut h = health();
        for k in 0..20 {
            let mut y = reading(k);
            y[1] = f64::NAN;
            y[2] = f64::INFINITY;
            y[3] = 1.0; // top of the range
            y[4] = 0.5; // frozen
            let v = h.check(&y);
            assert!(!v.accepts(1) && !v.accepts(2) && !v.accepts(3));
            assert_eq!(v.accepts(4), k < 4, "k={k}: frozen after 5 equal samples");
            assert!(v.accepts(0) && v.accepts(5));
            assert_ne!(v.flags & EstimateStatus::REJECTED_NON_FINITE, 0);
            assert_ne!(v.flags & EstimateStatus::REJECTED_SATURATED, 0);
            assert_eq!(v.flags & EstimateStatus::REJECTED_FROZEN != 0, k >= 4);
        }
        // The frozen channel moves again: accepted at once.
        let mut y = reading(21);
        y[4] = 0.25;
        assert!(h.check(&y).accepts(4));
    }
}
