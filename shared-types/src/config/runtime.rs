//! Schema of the loop configuration (`configs/loop.ron`): the instance, the plant's
//! command-miss policy, the share of misses a run may have, the lockstep, start and
//! set-up timeouts, the keyframe period of the recordings and each service's real-time
//! settings.
//!
//! The safe current's real limit is the vehicle's i_max, a rule across two files: see
//! [`super::cross::check_safe_current`].

use super::cut::short_number as n;
use super::error::Validator;
use super::{ConfigError, LoadableConfig, Loaded, VehicleConfig};
use serde::{Deserialize, Serialize};

/// The three-process loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopConfig {
    /// Instance name: the namespace of every service and the iceoryx2 file prefix.
    pub instance: String,
    /// Consecutive ticks without a fresh command after which the plant drives the
    /// dampers at `safe_current_a`, in 1..=[`MAX_MISS_LIMIT_TICKS`] (10 s at 1 kHz: a
    /// longer limit leaves the dampers at a stale command for longer than any start-up
    /// or hot swap takes, which is the safe state switched off).
    pub miss_limit_ticks: u32,
    /// Current of the safe state, A (not 0 A: at 0 A the dampers give almost no damping),
    /// within [0, 100] on its own and within [0, i_max] of the vehicle
    /// (`control.max_current_a`) when the loop starts.
    pub safe_current_a: f64,
    /// Largest share of ticks whose command may be missing (missed or late) before a run
    /// that finished counts as failed, in [0, 1]; default 0.01.
    #[serde(default = "default_max_miss_ratio")]
    pub max_miss_ratio: f64,
    /// Longest a service's start-up (IPC root checks, the iceoryx2 node and its ports) may
    /// take before it exits with an error, s, in [0.1, 600]; default 5.
    #[serde(default = "default_setup_timeout_s")]
    pub setup_timeout_s: f64,
    /// Lockstep: how long the plant waits for Command{k} before ending the run with an
    /// error, s, in (0, 600].
    pub lockstep_timeout_s: f64,
    /// How long the plant waits for the observer and the controller to connect, s.
    pub start_timeout_s: f64,
    /// Hybrid release: the plant sleeps until this long before t_k and spins on the clock
    /// for the rest, µs, in [0, 500] (0: sleep to t_k).
    pub release_spin_us: u32,
    /// Paced input: each receiver (the observer for Measurement{k}, the controller for
    /// Estimate{k}, the plant for Command{k}) polls its subscriber for at most this long
    /// around the time its input is due, yielding the CPU between looks, before it falls
    /// back to the event wait, µs, in [0, [`MAX_POLL_WINDOW_US`]]; default 0 (no polling:
    /// event wait only). In lockstep the window opens as soon as the receiver has
    /// published its own output.
    #[serde(default)]
    pub poll_window_us: u32,
    /// Paced input: how long before its input's earliest recent arrival (the tick's
    /// release plus the smallest offset of the last ticks) a receiver wakes to poll, µs,
    /// in [0, `poll_window_us`]; default 0.
    #[serde(default)]
    pub poll_lead_us: u32,
    /// Period of the keyframes, s: at every tick k with k % (this / the vehicle's
    /// `tick_period_s`) == 0 (tick 0 included) the observer and the controller each
    /// publish a snapshot of everything they need to go on bit for bit from tick k+1, so
    /// that a recording replays from any keyframe. Within (0, [`MAX_KEYFRAME_EVERY_S`]] on
    /// its own and a whole number of ticks of the vehicle when the loop starts
    /// ([`check_keyframe_period`]); default [`DEFAULT_KEYFRAME_EVERY_S`] (10 s, 10 000
    /// ticks at 1 kHz).
    #[serde(default = "default_keyframe_every_s")]
    pub keyframe_every_s: f64,
    /// Plant process.
    pub plant: ServiceRealtime,
    /// Observer process.
    pub observer: ServiceRealtime,
    /// Controller process.
    pub controller: ServiceRealtime,
}

/// Most consecutive missing commands before the safe state that a loop file may ask for.
pub const MAX_MISS_LIMIT_TICKS: u32 = 10_000;

/// Longest poll window a loop file may ask for, µs (half a tick at the shortest real-time
/// tick, 0.5 ms: beyond it a receiver would poll through the tick).
pub const MAX_POLL_WINDOW_US: u32 = 500;

/// `max_miss_ratio` of a loop file that does not set it.
pub const DEFAULT_MAX_MISS_RATIO: f64 = 0.01;

/// `setup_timeout_s` of a loop file that does not set it, s.
pub const DEFAULT_SETUP_TIMEOUT_S: f64 = 5.0;

/// `keyframe_every_s` of a loop file that does not set it, s.
pub const DEFAULT_KEYFRAME_EVERY_S: f64 = 10.0;

/// Longest keyframe period a loop file may ask for, s (a day: a replay from a keyframe
/// runs at most that far, and the period in ticks stays far inside u64).
pub const MAX_KEYFRAME_EVERY_S: f64 = 86_400.0;

/// How far `keyframe_every_s / tick_period_s` may be from a whole number and still count
/// as one, relative (the decimal periods of a file are not exact in binary: 0.1 s / 1 ms
/// is 100.00000000000001).
const WHOLE_TICKS_TOLERANCE: f64 = 1e-9;

fn default_keyframe_every_s() -> f64 {
    DEFAULT_KEYFRAME_EVERY_S
}

fn default_max_miss_ratio() -> f64 {
    DEFAULT_MAX_MISS_RATIO
}

fn default_setup_timeout_s() -> f64 {
    DEFAULT_SETUP_TIMEOUT_S
}

/// Real-time settings of one service; each is optional and degrades to a warning when
/// the OS refuses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceRealtime {
    /// Pin the service's loop thread to this CPU.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority 1–99.
    pub fifo_priority: Option<u8>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE).
    pub lock_memory: bool,
}

impl LoopConfig {
    /// The keyframe period in ticks of `tick_period_s`: `keyframe_every_s / tick_period_s`
    /// rounded to the nearest whole tick, at least 1. A loaded loop's period is a whole
    /// number of its vehicle's ticks ([`check_keyframe_period`]), so the rounding only
    /// takes off the binary representation's error.
    pub fn keyframe_every_ticks(&self, tick_period_s: f64) -> u64 {
        let ticks = (self.keyframe_every_s / tick_period_s).round();
        if ticks.is_finite() && ticks >= 1.0 {
            ticks as u64
        } else {
            1
        }
    }
}

/// The loop's `keyframe_every_s` a whole number of the vehicle's ticks
/// (`tick_period_s`), within [`WHOLE_TICKS_TOLERANCE`] (relative), so that the keyframe
/// ticks are exactly every `keyframe_every_s`; returns the period in ticks. The error
/// names the loop file's line and field, the tick and the nearest periods that are whole.
pub fn check_keyframe_period(
    loop_config: &Loaded<LoopConfig>,
    vehicle: &Loaded<VehicleConfig>,
) -> Result<u64, ConfigError> {
    let every_s = loop_config.keyframe_every_s;
    let tick_s = vehicle.tick_period_s;
    let ticks = every_s / tick_s;
    let whole = ticks.round();
    if whole >= 1.0 && (ticks - whole).abs() <= WHOLE_TICKS_TOLERANCE * ticks {
        return Ok(loop_config.keyframe_every_ticks(tick_s));
    }
    let below = ticks.floor();
    // To the ns, so that 10001 × 0.001 reads 10.001.
    let period = |ticks: f64| n((ticks * tick_s * 1e9).round() / 1e9);
    let nearest = if below >= 1.0 {
        format!("{} s or {} s", period(below), period(below + 1.0))
    } else {
        format!("{} s", period(1.0))
    };
    Err(loop_config.invalid(
        "keyframe_every_s",
        format!(
            "{} s is {} ticks of the vehicle's tick_period_s = {} s ({}), not a whole \
             number of ticks: a keyframe is taken at a tick; use e.g. {nearest}",
            n(every_s),
            n(ticks),
            n(tick_s),
            super::cross::field_at(vehicle, "tick_period_s"),
        ),
    ))
}

impl LoadableConfig for LoopConfig {
    fn validate(&self, v: &mut Validator<'_>) {
        if let Err(e) = crate::messages::ServiceNames::new(&self.instance) {
            v.fail("instance", e);
        }
        if !(1..=MAX_MISS_LIMIT_TICKS).contains(&self.miss_limit_ticks) {
            v.fail(
                "miss_limit_ticks",
                format!(
                    "must be within 1..={MAX_MISS_LIMIT_TICKS} ticks, got {} (0 would fall \
                     into the safe state at the first miss; more than {MAX_MISS_LIMIT_TICKS} \
                     switches the safe state off in practice)",
                    self.miss_limit_ticks
                ),
            );
        }
        v.within("safe_current_a", self.safe_current_a, 0.0, 100.0);
        v.within("max_miss_ratio", self.max_miss_ratio, 0.0, 1.0);
        v.within("setup_timeout_s", self.setup_timeout_s, 0.1, 600.0);
        v.within("lockstep_timeout_s", self.lockstep_timeout_s, 1e-3, 600.0);
        v.within("start_timeout_s", self.start_timeout_s, 1e-3, 600.0);
        if !(self.keyframe_every_s > 0.0 && self.keyframe_every_s <= MAX_KEYFRAME_EVERY_S) {
            v.fail(
                "keyframe_every_s",
                format!(
                    "must be within (0, {MAX_KEYFRAME_EVERY_S}] s (a keyframe every that \
                     many seconds of the run), got {}",
                    n(self.keyframe_every_s)
                ),
            );
        }
        if self.release_spin_us > 500 {
            v.fail(
                "release_spin_us",
                format!("must be within [0, 500], got {}", self.release_spin_us),
            );
        }
        if self.poll_window_us > MAX_POLL_WINDOW_US {
            v.fail(
                "poll_window_us",
                format!(
                    "must be within [0, {MAX_POLL_WINDOW_US}] µs, got {}",
                    self.poll_window_us
                ),
            );
        }
        if self.poll_lead_us > self.poll_window_us.min(MAX_POLL_WINDOW_US) {
            v.fail(
                "poll_lead_us",
                format!(
                    "must be within [0, poll_window_us = {}] µs (a receiver that wakes \
                     earlier than its window is long stops polling before its input is \
                     due), got {}",
                    self.poll_window_us, self.poll_lead_us
                ),
            );
        }
        for (name, s) in [
            ("plant", &self.plant),
            ("observer", &self.observer),
            ("controller", &self.controller),
        ] {
            if let Some(p) = s.fifo_priority {
                if !(1..=99).contains(&p) {
                    v.fail(
                        &format!("{name}.fifo_priority"),
                        format!("must be within [1, 99], got {p}"),
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{embedded, from_ron_str, load_str};

    /// The embedded loop file with `keyframe_every_s: value`, and the line it is on.
    fn with_period(value: &str) -> (String, usize) {
        let needle = "keyframe_every_s: 10.0,";
        assert!(
            embedded::LOOP.contains(needle),
            "loop.ron states its period"
        );
        let source = embedded::LOOP.replacen(needle, &format!("keyframe_every_s: {value},"), 1);
        let line = source
            .lines()
            .position(|l| l.contains("keyframe_every_s"))
            .expect("there")
            + 1;
        (source, line)
    }

    #[test]
    fn a_loop_file_without_the_period_keyframes_every_10_s_10000_ticks_at_1_khz() {
        let older: String = embedded::LOOP
            .lines()
            .filter(|l| !l.contains("keyframe_every_s"))
            .collect::<Vec<_>>()
            .join("\n");
        let c: LoopConfig = from_ron_str(&older, "loop.ron").unwrap();
        assert_eq!(c.keyframe_every_s, DEFAULT_KEYFRAME_EVERY_S);
        assert_eq!(c.keyframe_every_ticks(1e-3), 10_000);
        let loaded = embedded::loop_loaded(None).unwrap();
        let vehicle = embedded::vehicle_loaded(None).unwrap();
        assert_eq!(
            check_keyframe_period(&loaded, &vehicle).unwrap(),
            (10.0 / vehicle.tick_period_s).round() as u64
        );
    }

    #[test]
    fn a_period_not_positive_finite_or_beyond_a_day_is_refused_with_its_line() {
        for bad in ["0.0", "-1.0", "NaN", "inf", "86401.0"] {
            let (source, line) = with_period(bad);
            let err = from_ron_str::<LoopConfig>(&source, "edited.ron").unwrap_err();
            let text = err.to_string();
            assert!(
                text.starts_with(&format!("edited.ron:{line}: field `keyframe_every_s`")),
                "{bad}: {text}"
            );
            assert_eq!(err.field(), Some("keyframe_every_s"), "{text}");
        }
        let (source, _) = with_period("86400.0");
        from_ron_str::<LoopConfig>(&source, "edited.ron").unwrap();
    }

    #[test]
    fn a_period_that_is_not_a_whole_number_of_ticks_is_refused_naming_both_files() {
        let vehicle = embedded::vehicle_loaded(None).unwrap();
        let tick_s = vehicle.tick_period_s;
        // Half a tick past a whole number, and half a tick alone.
        for bad in [
            format!("{}", 10.0 + 0.5 * tick_s),
            format!("{}", 0.5 * tick_s),
        ] {
            let (source, line) = with_period(&bad);
            let loop_config = load_str::<LoopConfig>(&source, "loop.ron").unwrap();
            let err = check_keyframe_period(&loop_config, &vehicle).unwrap_err();
            let text = err.to_string();
            assert!(
                text.starts_with(&format!("loop.ron:{line}: field `keyframe_every_s`")),
                "{text}"
            );
            assert!(text.contains("not a whole number of ticks"), "{text}");
            assert!(text.contains("tick_period_s"), "{text}");
            assert!(text.contains("embedded:configs/vehicle-2s1.ron:"), "{text}");
            assert!(
                text.ends_with("use e.g. 10 s or 10.001 s") || text.ends_with("use e.g. 0.001 s"),
                "{text}"
            );
        }
        // Decimal periods that are whole in ticks, though not exactly in binary.
        for (good, ticks) in [("0.1", 100.0), ("0.003", 3.0), ("10.0", 10_000.0)] {
            let (source, _) = with_period(good);
            let loop_config = load_str::<LoopConfig>(&source, "loop.ron").unwrap();
            let expected = (ticks * 1e-3 / tick_s).round() as u64;
            assert_eq!(
                check_keyframe_period(&loop_config, &vehicle).unwrap(),
                expected,
                "{good}"
            );
        }
    }
}
