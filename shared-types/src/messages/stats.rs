//! Stats: what one service reports about itself once a second on `<instance>/stats/<service>`
//! — its counters, the latency of every stage of the control step it can see (last second
//! and since start), its law or observer health, and its process's memory and CPU time.
//! The service's supervision thread builds it (never the loop thread); `skyloop top`, the
//! zenoh bridge and systemd's `STATUS=` line all read these same numbers.
//!
//! Fixed-size and `#[repr(C)]` like every message; [`crate::telemetry::StatsReport`] is its
//! JSON form (units in the field names) for scripts and remote hosts.

use super::command::LAW_NAME_BYTES;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// The stages a [`Stats`] carries, in [`crate::config::LatencyStage::ALL`] order.
pub const STAGES: usize = 8;

/// The service a [`Stats`] describes (one writer per stats topic).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, ZeroCopySend)]
#[type_name("skyloop::StatsSource::v1")]
pub enum StatsSource {
    /// `skyloop-plant`.
    Plant = 1,
    /// `skyloop-observer`.
    Observer = 2,
    /// `skyloop-controller`.
    Controller = 3,
}

impl StatsSource {
    /// Every source, in loop order.
    pub const ALL: [StatsSource; 3] = [
        StatsSource::Plant,
        StatsSource::Observer,
        StatsSource::Controller,
    ];

    /// Its name (`plant`, `observer`, `controller`).
    pub fn name(self) -> &'static str {
        match self {
            StatsSource::Plant => "plant",
            StatsSource::Observer => "observer",
            StatsSource::Controller => "controller",
        }
    }

    /// The source named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// Percentiles of one stage over one span, ns (all 0 when `count` is 0).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::Percentiles::v1")]
pub struct Percentiles {
    /// Samples in the span.
    pub count: u64,
    /// Median, ns.
    pub p50_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// 99.9th percentile, ns.
    pub p999_ns: u64,
    /// Largest sample, ns.
    pub max_ns: u64,
}

/// One stage's latency over the last window and since the service started.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::StageStats::v1")]
pub struct StageStats {
    /// Over [`Stats::window_ns`] before [`Stats::publish_ns`].
    pub window: Percentiles,
    /// Since the service started.
    pub total: Percentiles,
}

/// The counters of a service's loop (a field is 0 where it does not apply).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::StatsCounters::v1")]
pub struct StatsCounters {
    /// Iterations of the loop: ticks (plant), estimates (observer), commands (controller).
    pub handled: u64,
    /// Of those, in the last window.
    pub handled_in_window: u64,
    /// The latest tick handled ([`super::NO_TICK`]: none yet).
    pub tick: u64,
    /// Plant: ticks whose command did not arrive in time.
    pub misses: u64,
    /// Plant: commands that arrived after their deadline (discarded).
    pub late: u64,
    /// Plant: ticks with the dampers held at the safe current.
    pub safe_state_ticks: u64,
    /// Plant: times the safe state was entered.
    pub safe_state_entries: u64,
    /// Plant: 1 while the dampers are held at the safe current.
    pub in_safe_state: u64,
    /// Samples from a publisher other than the topic's writer, dropped (commands for the
    /// plant, measurements for the observer, estimates for the controller).
    pub foreign_samples: u64,
    /// Loop samples the stats thread could not take (its queue was full): the stage
    /// percentiles are then missing those steps (never the loop's ticks).
    pub samples_dropped: u64,
}

/// The controller's law (zero for the other services).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("skyloop::LawStats::v1")]
pub struct LawStats {
    /// The law of the latest command (NUL-padded UTF-8).
    pub name: [u8; LAW_NAME_BYTES],
    /// Its generation (install number; 0 the safe law).
    pub generation: u64,
    /// Swaps installed since start.
    pub swaps: u64,
    /// Law faults since start.
    pub faults: u64,
}

impl Default for LawStats {
    fn default() -> Self {
        Self {
            name: [0; LAW_NAME_BYTES],
            generation: 0,
            swaps: 0,
            faults: 0,
        }
    }
}

impl LawStats {
    /// The law's name (the valid UTF-8 before the first NUL).
    pub fn name(&self) -> &str {
        let end = self
            .name
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(LAW_NAME_BYTES);
        match std::str::from_utf8(&self.name[..end]) {
            Ok(s) => s,
            Err(e) => std::str::from_utf8(&self.name[..e.valid_up_to()]).unwrap_or(""),
        }
    }
}

/// The observer's health (zero for the other services).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("skyloop::ObserverHealth::v1")]
pub struct ObserverHealth {
    /// Mean NIS over the window's updates (0 when none).
    pub nis_mean: f64,
    /// Mean degrees of freedom of those updates (NIS / dof ≈ 1 for a consistent filter).
    pub nis_dof_mean: f64,
    /// Covariance resets since start.
    pub covariance_resets: u64,
    /// Measurements with unusable input since start.
    pub bad_measurements: u64,
    /// Estimates with at least one rejected sensor channel, in the window.
    pub rejected_in_window: u64,
    /// Bit i: sensor channel i was rejected at least once in the window.
    pub rejected_channels: u32,
    /// Reserved (0).
    pub reserved: u32,
}

/// The process's resources.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::ProcessStats::v1")]
pub struct ProcessStats {
    /// Resident set size, bytes.
    pub rss_bytes: u64,
    /// User + system CPU time of the whole process since it started, ns.
    pub cpu_ns: u64,
    /// CPU time of the loop thread, ns (0 when unknown).
    pub loop_cpu_ns: u64,
}

/// One service's stats, once a second.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::Stats::v1")]
pub struct Stats {
    /// Which service.
    pub source: StatsSource,
    /// Process id of the writer.
    pub pid: u32,
    /// Stats this writer published before (0 for its first: a jump back to 0 is a
    /// restarted service).
    pub sequence: u64,
    /// CLOCK_MONOTONIC when published, ns.
    pub publish_ns: u64,
    /// Since the service started, ns.
    pub uptime_ns: u64,
    /// The window the `*_in_window` counters and `window` percentiles cover, ns.
    pub window_ns: u64,
    /// Loop counters.
    pub counters: StatsCounters,
    /// Bit i set: stage i ([`crate::config::LatencyStage::ALL`]) is measured by this
    /// service (the plant sees all eight; the observer the first four; the controller
    /// the first six).
    pub stages_present: u32,
    /// Reserved (0).
    pub reserved: u32,
    /// Per-stage latency.
    pub stages: [StageStats; STAGES],
    /// The controller's law.
    pub law: LawStats,
    /// The observer's health.
    pub observer: ObserverHealth,
    /// The process.
    pub process: ProcessStats,
}

impl Stats {
    /// Empty stats of `source` (pid set, everything else 0, no tick yet).
    pub fn new(source: StatsSource) -> Self {
        Self {
            source,
            pid: std::process::id(),
            sequence: 0,
            publish_ns: 0,
            uptime_ns: 0,
            window_ns: 0,
            counters: StatsCounters {
                tick: super::NO_TICK,
                ..StatsCounters::default()
            },
            stages_present: 0,
            reserved: 0,
            stages: [StageStats::default(); STAGES],
            law: LawStats::default(),
            observer: ObserverHealth::default(),
            process: ProcessStats::default(),
        }
    }

    /// Loop iterations per second over the window (0 for an empty window).
    pub fn rate_hz(&self) -> f64 {
        if self.window_ns == 0 {
            return 0.0;
        }
        self.counters.handled_in_window as f64 * 1e9 / self.window_ns as f64
    }

    /// True when stage `index` is measured by this service.
    pub fn has_stage(&self, index: usize) -> bool {
        index < STAGES && self.stages_present & (1 << index) != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_law_name_reads_back_up_to_its_nul_and_survives_a_cut_character() {
        let mut law = LawStats::default();
        law.name[..6].copy_from_slice(b"hybrid");
        assert_eq!(law.name(), "hybrid");
        // "é" cut in half at the end of the buffer: the valid part is kept.
        let mut cut = LawStats::default();
        cut.name.fill(b'a');
        cut.name[LAW_NAME_BYTES - 1] = 0xC3;
        assert_eq!(cut.name(), "a".repeat(LAW_NAME_BYTES - 1));
    }

    #[test]
    fn the_rate_is_the_window_count_over_the_window() {
        let mut s = Stats::new(StatsSource::Plant);
        assert_eq!(s.rate_hz(), 0.0);
        s.window_ns = 2_000_000_000;
        s.counters.handled_in_window = 1990;
        assert_eq!(s.rate_hz(), 995.0);
        assert_eq!(s.counters.tick, super::super::NO_TICK);
    }

    #[test]
    fn sources_round_trip_by_name() {
        for s in StatsSource::ALL {
            assert_eq!(StatsSource::from_name(s.name()), Some(s));
        }
        assert_eq!(StatsSource::from_name("laws"), None);
    }
}
