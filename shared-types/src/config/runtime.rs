//! Schema of the loop configuration (`configs/loop.ron`): the instance, the plant's
//! command-miss policy, the share of misses a run may have, the lockstep, start and
//! set-up timeouts and each service's real-time settings.
//!
//! The safe current's real limit is the vehicle's i_max, a rule across two files: see
//! [`super::cross::check_safe_current`].

use super::error::Validator;
use super::LoadableConfig;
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
