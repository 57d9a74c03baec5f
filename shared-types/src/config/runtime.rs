//! Schema of the loop configuration (`configs/loop.ron`): the instance, the plant's
//! command-miss policy, the lockstep timeout and each service's real-time settings.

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
    /// dampers at `safe_current_a`, ≥ 1.
    pub miss_limit_ticks: u32,
    /// Current of the safe state, A (not 0 A: at 0 A the dampers give almost no damping).
    pub safe_current_a: f64,
    /// Lockstep: how long the plant waits for Command{k} before ending the run with an
    /// error, s, in (0, 600].
    pub lockstep_timeout_s: f64,
    /// How long the plant waits for the observer and the controller to connect, s.
    pub start_timeout_s: f64,
    /// Hybrid release: the plant sleeps until this long before t_k and spins on the clock
    /// for the rest, µs, in [0, 500] (0: sleep to t_k).
    pub release_spin_us: u32,
    /// Plant process.
    pub plant: ServiceRealtime,
    /// Observer process.
    pub observer: ServiceRealtime,
    /// Controller process.
    pub controller: ServiceRealtime,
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
        if self.miss_limit_ticks == 0 {
            v.fail("miss_limit_ticks", "must be at least 1");
        }
        v.within("safe_current_a", self.safe_current_a, 0.0, 100.0);
        v.within("lockstep_timeout_s", self.lockstep_timeout_s, 1e-3, 600.0);
        v.within("start_timeout_s", self.start_timeout_s, 1e-3, 600.0);
        if self.release_spin_us > 500 {
            v.fail(
                "release_spin_us",
                format!("must be within [0, 500], got {}", self.release_spin_us),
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
