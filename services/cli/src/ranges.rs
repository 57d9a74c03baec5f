//! The ranges of the command line's numeric options, as clap value parsers, so that a
//! value out of range (`--speed 0`, `--duration NaN`, `--fifo 100`) is refused by clap
//! itself: its message names the option, and the exit status is 2 like every other
//! invalid command line. Where a configuration enforces the same quantity the range is
//! the configuration's (see the tests), so both say the same thing.

use std::fmt;

/// A range of a floating-point option: finite, above `lo` (or from it, if `lo_inclusive`),
/// at most `hi`, in `unit`.
#[derive(Debug, Clone, Copy)]
pub struct FloatRange {
    lo: f64,
    lo_inclusive: bool,
    hi: f64,
    unit: &'static str,
}

impl FloatRange {
    /// (lo, hi] in `unit`.
    pub const fn above(lo: f64, hi: f64, unit: &'static str) -> Self {
        Self {
            lo,
            lo_inclusive: false,
            hi,
            unit,
        }
    }

    /// [lo, hi] in `unit`.
    pub const fn from(lo: f64, hi: f64, unit: &'static str) -> Self {
        Self {
            lo,
            lo_inclusive: true,
            hi,
            unit,
        }
    }

    /// Whether `v` is in the range (NaN and infinities never are).
    pub fn contains(&self, v: f64) -> bool {
        let above_lo = if self.lo_inclusive {
            v >= self.lo
        } else {
            v > self.lo
        };
        v.is_finite() && above_lo && v <= self.hi
    }

    /// `text` as a number in the range, or why not (clap shows the value and the option).
    pub fn parse(&self, text: &str) -> Result<f64, String> {
        match text.trim().parse::<f64>() {
            Ok(v) if self.contains(v) => Ok(v),
            _ => Err(format!("must be a number within {self}")),
        }
    }

    /// The clap value parser of the range.
    pub fn parser(self) -> impl clap::builder::TypedValueParser<Value = f64> {
        move |text: &str| self.parse(text)
    }
}

impl fmt::Display for FloatRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = if self.lo_inclusive { '[' } else { '(' };
        write!(f, "{open}{}, {}] {}", self.lo, self.hi, self.unit)
    }
}

/// A range of an integer option, [lo, hi] (no upper bound: `hi` is `None`).
#[derive(Debug, Clone, Copy)]
pub struct IntRange {
    lo: u64,
    hi: Option<u64>,
}

impl IntRange {
    /// [lo, hi].
    pub const fn within(lo: u64, hi: u64) -> Self {
        Self { lo, hi: Some(hi) }
    }

    /// lo or more.
    pub const fn at_least(lo: u64) -> Self {
        Self { lo, hi: None }
    }

    /// `text` as an integer of type `T` in the range, or why not.
    pub fn parse<T: TryFrom<u64>>(&self, text: &str) -> Result<T, String> {
        let v = text
            .trim()
            .parse::<i128>()
            .ok()
            .filter(|v| *v >= i128::from(self.lo) && self.hi.is_none_or(|hi| *v <= i128::from(hi)))
            .and_then(|v| u64::try_from(v).ok())
            .and_then(|v| T::try_from(v).ok());
        v.ok_or_else(|| format!("must be an integer {self}"))
    }

    /// The clap value parser of the range, for values of type `T`.
    pub fn parser<T>(self) -> impl clap::builder::TypedValueParser<Value = T>
    where
        T: TryFrom<u64> + Clone + Send + Sync + 'static,
    {
        move |text: &str| self.parse::<T>(text)
    }
}

impl fmt::Display for IntRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.hi {
            Some(hi) => write!(f, "within [{}, {hi}]", self.lo),
            None => write!(f, "of at least {}", self.lo),
        }
    }
}

/// Vehicle speed, m/s (as `ScenarioConfig::set_speed_m_s`).
pub const SPEED_M_S: FloatRange = FloatRange::above(0.0, 50.0, "m/s");
/// Simulated duration of a scenario, s (as `ScenarioConfig::apply_overrides`).
pub const DURATION_S: FloatRange = FloatRange::above(0.0, 3600.0, "s");
/// Sine excitation frequency, Hz (the sine scenario's `frequency_hz` upper bound).
pub const FREQUENCY_HZ: FloatRange = FloatRange::above(0.0, 100.0, "Hz");
/// Seconds of one `bench sim` run.
pub const BENCH_SIM_S: FloatRange = FloatRange::above(0.0, 3600.0, "s");
/// Seconds of recorded measurements per scenario of `bench observer`.
pub const BENCH_OBSERVER_S: FloatRange = FloatRange::from(1.0, 600.0, "s");
/// Seconds of the latency harness's loop run and cyclictest baseline.
pub const LATENCY_DURATION_S: FloatRange = FloatRange::from(1.0, 3600.0, "s");

/// Something counted: repetitions, samples, every N-th command.
pub const COUNT: IntRange = IntRange::at_least(1);
/// A period or a timeout, in its option's unit (µs, ms).
pub const PERIOD: IntRange = IntRange::at_least(1);
/// Worker threads of `paper` (each a thread; more than this is a typo).
pub const JOBS: IntRange = IntRange::within(1, 1024);
/// Frequencies per transmissibility curve (as the sine scenario's `sweep.count`).
pub const SWEEP_COUNT: IntRange = IntRange::within(2, 1000);
/// Fixed sub-steps per tick of `bench accuracy`'s reference solution.
pub const REFERENCE_SUBSTEPS: IntRange = IntRange::within(1, 4096);
/// SCHED_FIFO priority, 0 for none (otherwise as the loop configuration's
/// `fifo_priority`, 1–99).
pub const FIFO_OR_NONE: IntRange = IntRange::within(0, 99);
/// Hybrid release spin, µs (as the loop configuration's `release_spin_us`).
pub const RELEASE_SPIN_US: IntRange = IntRange::within(0, 500);
/// Paced input's window and lead, µs (as the loop configuration's `poll_window_us`).
pub const POLL_WINDOW_US: IntRange = IntRange::within(0, 500);
/// CPU hogs of the latency harness.
pub const LOAD_HOGS: IntRange = IntRange::within(0, 8);
/// The controller's injected delay, µs (a test hook; up to a second).
pub const INJECT_DELAY_US: IntRange = IntRange::within(1, 1_000_000);
/// Period of the harness's law swaps, ms (up to the longest run, an hour).
pub const SWAP_EVERY_MS: IntRange = IntRange::within(1, 3_600_000);
/// `skyloop top`'s poll interval, ms (the services publish once a second).
pub const TOP_INTERVAL_MS: IntRange = IntRange::within(20, 10_000);
/// The stall witness's trigger, µs (a wake-up later than it is a stall; up to a second).
pub const STALL_TRIGGER_US: IntRange = IntRange::within(1, 1_000_000);
/// Seconds of a recording, or of one of its segments (up to a week).
pub const RECORD_S: FloatRange = FloatRange::above(0.0, 604_800.0, "s");
/// Megabytes of a recording segment or of a recording's disk budget (up to 1 TB).
pub const RECORD_MB: FloatRange = FloatRange::above(0.0, 1_000_000.0, "MB");

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::config::{embedded, from_ron_str, LoopConfig};

    /// Values around every bound, and the ones that are never numbers in range.
    const PROBES: [&str; 16] = [
        "-1",
        "0",
        "1e-9",
        "0.001",
        "0.5",
        "1",
        "2",
        "12",
        "50",
        "50.000001",
        "99",
        "100",
        "100.5",
        "NaN",
        "inf",
        "-inf",
    ];

    #[test]
    fn speed_and_duration_agree_with_the_scenario_overrides() {
        for text in PROBES.iter().chain(&["500", "3600", "3600.001", "x", ""]) {
            let v: f64 = text.parse().unwrap_or(f64::NAN);
            let mut bump = embedded::scenario("bump").unwrap();
            assert_eq!(
                SPEED_M_S.parse(text).is_ok(),
                bump.apply_overrides(Some(v), None).is_ok(),
                "--speed {text}"
            );
            assert_eq!(
                DURATION_S.parse(text).is_ok(),
                bump.apply_overrides(None, Some(v)).is_ok(),
                "--duration {text}"
            );
        }
    }

    #[test]
    fn fifo_release_spin_and_poll_window_agree_with_the_loop_configuration() {
        let base = embedded::loop_or_file(None).unwrap();
        let accepts = |config: &LoopConfig| {
            let text = ron::ser::to_string(config).unwrap();
            from_ron_str::<LoopConfig>(&text, "test").is_ok()
        };
        for v in [0u64, 1, 2, 98, 99, 100, 255] {
            let mut c = base.clone();
            c.plant.fifo_priority = Some(v as u8);
            // 0 is the harness's "none": the configuration says it with no priority.
            assert_eq!(
                FIFO_OR_NONE.parse::<u8>(&v.to_string()).is_ok(),
                v == 0 || accepts(&c),
                "--fifo {v}"
            );
        }
        for v in [0u32, 1, 499, 500, 501, 10_000] {
            let mut c = base.clone();
            c.release_spin_us = v;
            assert_eq!(
                RELEASE_SPIN_US.parse::<u32>(&v.to_string()).is_ok(),
                accepts(&c),
                "--release-spin-us {v}"
            );
            let mut c = base.clone();
            c.poll_window_us = v;
            assert_eq!(
                POLL_WINDOW_US.parse::<u32>(&v.to_string()).is_ok(),
                accepts(&c),
                "--poll-window-us {v}"
            );
        }
    }

    #[test]
    fn float_ranges_refuse_what_is_not_a_finite_number_within_them() {
        assert_eq!(FREQUENCY_HZ.parse("100"), Ok(100.0));
        assert_eq!(FREQUENCY_HZ.parse(" 2.5 "), Ok(2.5));
        for bad in ["0", "-3", "100.01", "NaN", "inf", "five", ""] {
            let e = FREQUENCY_HZ.parse(bad).unwrap_err();
            assert_eq!(e, "must be a number within (0, 100] Hz", "{bad}");
        }
        assert_eq!(LATENCY_DURATION_S.parse("1"), Ok(1.0));
        assert!(LATENCY_DURATION_S.parse("0.5").is_err());
        assert_eq!(LATENCY_DURATION_S.to_string(), "[1, 3600] s");
    }

    #[test]
    fn int_ranges_refuse_negatives_fractions_and_what_does_not_fit_the_type() {
        assert_eq!(COUNT.parse::<u32>("1"), Ok(1));
        assert_eq!(COUNT.parse::<u64>("18446744073709551615"), Ok(u64::MAX));
        for bad in ["0", "-1", "1.5", "", "many", "4294967296"] {
            assert_eq!(
                COUNT.parse::<u32>(bad),
                Err("must be an integer of at least 1".to_string()),
                "{bad}"
            );
        }
        assert_eq!(LOAD_HOGS.parse::<u32>("8"), Ok(8));
        assert_eq!(
            LOAD_HOGS.parse::<u32>("9"),
            Err("must be an integer within [0, 8]".to_string())
        );
        assert_eq!(
            JOBS.parse::<usize>("0").unwrap_err(),
            "must be an integer within [1, 1024]"
        );
    }
}
