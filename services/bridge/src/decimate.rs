//! Which ticks' estimates and commands the bridge forwards: every Nth by tick number, so
//! that two bridges (or two runs) forward the same ticks and a subscriber can tell a
//! dropped sample from a decimated one. N is the loop's rate over the requested rate,
//! rounded, at least 1 (50 Hz of a 1 kHz loop: every 20th tick, 0, 20, 40, …).

/// Every Nth tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decimation {
    every_ticks: u64,
}

impl Decimation {
    /// Forward `rate_hz` of a loop that ticks every `tick_period_s`. Both must be finite
    /// and positive (the CLI checks the range).
    pub fn new(rate_hz: f64, tick_period_s: f64) -> Self {
        let ratio = 1.0 / (rate_hz * tick_period_s);
        let every_ticks = if ratio.is_finite() && ratio >= 1.0 {
            ratio.round() as u64
        } else {
            1
        };
        Self { every_ticks }
    }

    /// Every tick.
    pub fn every_tick() -> Self {
        Self { every_ticks: 1 }
    }

    /// N.
    pub fn every_ticks(&self) -> u64 {
        self.every_ticks
    }

    /// The rate actually forwarded, Hz, for a loop ticking every `tick_period_s`.
    pub fn rate_hz(&self, tick_period_s: f64) -> f64 {
        1.0 / (self.every_ticks as f64 * tick_period_s)
    }

    /// True when tick `tick` is forwarded.
    pub fn keeps(&self, tick: u64) -> bool {
        tick.is_multiple_of(self.every_ticks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifty_hertz_of_a_kilohertz_loop_is_every_twentieth_tick() {
        let d = Decimation::new(50.0, 0.001);
        assert_eq!(d.every_ticks(), 20);
        assert!(d.keeps(0) && d.keeps(20) && d.keeps(40));
        assert!(!d.keeps(1) && !d.keeps(19) && !d.keeps(21));
        assert!((d.rate_hz(0.001) - 50.0).abs() < 1e-9);
    }

    #[test]
    fn rates_round_to_a_whole_number_of_ticks_and_never_below_one() {
        assert_eq!(Decimation::new(300.0, 0.001).every_ticks(), 3);
        assert_eq!(Decimation::new(1000.0, 0.001).every_ticks(), 1);
        assert_eq!(Decimation::new(5000.0, 0.001).every_ticks(), 1);
        assert_eq!(Decimation::new(1.0, 0.001).every_ticks(), 1000);
        assert_eq!(Decimation::new(50.0, 0.0005).every_ticks(), 40);
        assert_eq!(Decimation::every_tick().every_ticks(), 1);
    }
}
