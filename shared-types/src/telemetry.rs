//! The JSON form of a service's [`Stats`] ([`StatsReport`], schema `skyloop.stats.v1`) and
//! the one-line summary of it that systemd's `STATUS=` shows ([`status_line`]). `skyloop
//! top --once --json`, the zenoh bridge and `STATUS=` all start from the same [`Stats`]
//! message, so they never disagree. Durations are in µs (`*_us`) or s (`*_s`), sizes in
//! bytes; README "Live telemetry" documents every field.

use crate::config::LatencyStage;
use crate::messages::{Percentiles, StageStats, Stats, StatsSource, NO_TICK};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// [`StatsReport::schema`].
pub const STATS_SCHEMA: &str = "skyloop.stats.v1";

/// Percentiles of one stage over one span, µs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PercentilesReport {
    /// Samples.
    pub count: u64,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

impl From<&Percentiles> for PercentilesReport {
    fn from(p: &Percentiles) -> Self {
        let us = |ns: u64| ns as f64 / 1000.0;
        Self {
            count: p.count,
            p50_us: us(p.p50_ns),
            p99_us: us(p.p99_ns),
            p999_us: us(p.p999_ns),
            max_us: us(p.max_ns),
        }
    }
}

/// One stage: the last window and since start.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StageReport {
    /// Over the last window (`window_s`).
    pub window: PercentilesReport,
    /// Since the service started.
    pub total: PercentilesReport,
}

impl From<&StageStats> for StageReport {
    fn from(s: &StageStats) -> Self {
        Self {
            window: (&s.window).into(),
            total: (&s.total).into(),
        }
    }
}

/// The controller's law.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LawReport {
    /// The law of the latest command.
    pub name: String,
    /// Its generation (install number; 0 the safe law).
    pub generation: u64,
    /// Swaps installed since start.
    pub swaps: u64,
    /// Faults since start.
    pub faults: u64,
}

/// The observer's health.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ObserverReport {
    /// Mean NIS over the window's updates.
    pub nis_mean: f64,
    /// Mean degrees of freedom of those updates.
    pub nis_dof_mean: f64,
    /// Covariance resets since start.
    pub covariance_resets: u64,
    /// Measurements with unusable input since start.
    pub bad_measurements: u64,
    /// Estimates with a rejected channel in the window.
    pub rejected_in_window: u64,
    /// Sensor channels rejected at least once in the window (indices).
    pub rejected_channels: Vec<u32>,
}

/// The process's resources.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ProcessReport {
    /// Resident set size, bytes.
    pub rss_bytes: u64,
    /// CPU time of the process since it started (user + system), s.
    pub cpu_s: f64,
    /// CPU time of its loop thread, s.
    pub loop_cpu_s: f64,
}

/// One service's stats as JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatsReport {
    /// [`STATS_SCHEMA`].
    pub schema: String,
    /// The loop instance.
    pub instance: String,
    /// `plant`, `observer` or `controller`.
    pub service: String,
    /// Its process id.
    pub pid: u32,
    /// Stats the service published before this one (0 after a restart).
    pub sequence: u64,
    /// Since the service started, s.
    pub uptime_s: f64,
    /// The window of `rate_hz`, `handled_in_window` and the `window` percentiles, s.
    pub window_s: f64,
    /// Loop iterations per second over the window.
    pub rate_hz: f64,
    /// The latest tick handled (`null`: none yet).
    pub tick: Option<u64>,
    /// Iterations since start: ticks (plant), estimates (observer), commands (controller).
    pub handled: u64,
    /// Iterations in the window.
    pub handled_in_window: u64,
    /// Plant: ticks whose command was missing.
    pub misses: u64,
    /// Plant: commands that came after their deadline.
    pub late: u64,
    /// Plant: ticks at the safe current.
    pub safe_state_ticks: u64,
    /// Plant: entries into the safe state.
    pub safe_state_entries: u64,
    /// Plant: the dampers are held at the safe current now.
    pub in_safe_state: bool,
    /// Samples from a foreign publisher, dropped.
    pub foreign_samples: u64,
    /// Loop samples the stats thread could not take (percentiles miss them).
    pub samples_dropped: u64,
    /// Per-stage latency, by stage name (`end_to_end`, …), only the stages this service
    /// measures.
    pub stages: BTreeMap<String, StageReport>,
    /// The controller's law (`null` for the other services).
    pub law: Option<LawReport>,
    /// The observer's health (`null` for the other services).
    pub observer: Option<ObserverReport>,
    /// The process.
    pub process: ProcessReport,
}

impl StatsReport {
    /// The report of `stats`, published in `instance`.
    pub fn new(instance: &str, stats: &Stats) -> Self {
        let c = &stats.counters;
        let stages = LatencyStage::ALL
            .iter()
            .enumerate()
            .filter(|(i, _)| stats.has_stage(*i))
            .map(|(i, stage)| (stage.name().to_string(), (&stats.stages[i]).into()))
            .collect();
        let law = (stats.source == StatsSource::Controller).then(|| LawReport {
            name: stats.law.name().to_string(),
            generation: stats.law.generation,
            swaps: stats.law.swaps,
            faults: stats.law.faults,
        });
        let o = &stats.observer;
        let observer = (stats.source == StatsSource::Observer).then(|| ObserverReport {
            nis_mean: o.nis_mean,
            nis_dof_mean: o.nis_dof_mean,
            covariance_resets: o.covariance_resets,
            bad_measurements: o.bad_measurements,
            rejected_in_window: o.rejected_in_window,
            rejected_channels: (0..32)
                .filter(|i| o.rejected_channels & (1 << i) != 0)
                .collect(),
        });
        Self {
            schema: STATS_SCHEMA.to_string(),
            instance: instance.to_string(),
            service: stats.source.name().to_string(),
            pid: stats.pid,
            sequence: stats.sequence,
            uptime_s: stats.uptime_ns as f64 * 1e-9,
            window_s: stats.window_ns as f64 * 1e-9,
            rate_hz: stats.rate_hz(),
            tick: (c.tick != NO_TICK).then_some(c.tick),
            handled: c.handled,
            handled_in_window: c.handled_in_window,
            misses: c.misses,
            late: c.late,
            safe_state_ticks: c.safe_state_ticks,
            safe_state_entries: c.safe_state_entries,
            in_safe_state: c.in_safe_state != 0,
            foreign_samples: c.foreign_samples,
            samples_dropped: c.samples_dropped,
            stages,
            law,
            observer,
            process: ProcessReport {
                rss_bytes: stats.process.rss_bytes,
                cpu_s: stats.process.cpu_ns as f64 * 1e-9,
                loop_cpu_s: stats.process.loop_cpu_ns as f64 * 1e-9,
            },
        }
    }

    /// The stage named like `stage`, if this service measures it.
    pub fn stage(&self, stage: LatencyStage) -> Option<&StageReport> {
        self.stages.get(stage.name())
    }
}

/// systemd's `STATUS=` for `stats`: the service's counters, then its widest stage's p99
/// over the last window and since start (end-to-end for the plant, the service's own
/// compute stage for the others).
pub fn status_line(stats: &Stats) -> String {
    let c = &stats.counters;
    let counters = match stats.source {
        StatsSource::Plant => format!(
            "ticks {}, misses {} ({:.2} %), late {}, safe-state ticks {}, foreign commands {}",
            c.handled,
            c.misses,
            100.0 * c.misses as f64 / c.handled.max(1) as f64,
            c.late,
            c.safe_state_ticks,
            c.foreign_samples
        ),
        StatsSource::Observer => format!(
            "estimates {}, bad measurements {}, covariance resets {}, foreign measurements {}",
            c.handled,
            stats.observer.bad_measurements,
            stats.observer.covariance_resets,
            c.foreign_samples
        ),
        StatsSource::Controller => format!(
            "commands {}, law {} (generation {}), law swaps {}, law faults {}, foreign estimates {}",
            c.handled,
            stats.law.name(),
            stats.law.generation,
            stats.law.swaps,
            stats.law.faults,
            c.foreign_samples
        ),
    };
    let stage = headline_stage(stats.source);
    let s = &stats.stages[stage.index()];
    if !stats.has_stage(stage.index()) || s.total.count == 0 {
        return counters;
    }
    format!(
        "{counters}; {} p99 {:.0} µs (last {:.0} s), {:.0} µs (since start)",
        stage.name().replace('_', "-"),
        s.window.p99_ns as f64 / 1000.0,
        stats.window_ns as f64 * 1e-9,
        s.total.p99_ns as f64 / 1000.0
    )
}

/// The stage a service's one-line summaries show: end to end for the plant, its own
/// computation for the others.
pub fn headline_stage(source: StatsSource) -> LatencyStage {
    match source {
        StatsSource::Plant => LatencyStage::EndToEnd,
        StatsSource::Observer => LatencyStage::ObserverCompute,
        StatsSource::Controller => LatencyStage::ControllerCompute,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> Stats {
        let mut s = Stats::new(StatsSource::Plant);
        s.window_ns = 1_000_000_000;
        s.counters.handled = 2000;
        s.counters.handled_in_window = 1000;
        s.counters.tick = 1999;
        s.counters.misses = 20;
        s.counters.safe_state_ticks = 3;
        s.stages_present = 0xff;
        s.stages[7].window = Percentiles {
            count: 1000,
            p50_ns: 300_000,
            p99_ns: 612_345,
            p999_ns: 700_000,
            max_ns: 900_000,
        };
        s.stages[7].total = Percentiles {
            count: 1999,
            p99_ns: 650_000,
            ..s.stages[7].window
        };
        s
    }

    #[test]
    fn the_status_line_keeps_the_counters_first_and_adds_the_p99s() {
        let line = status_line(&plant());
        assert!(
            line.starts_with(
                "ticks 2000, misses 20 (1.00 %), late 0, safe-state ticks 3, foreign commands 0; "
            ),
            "{line}"
        );
        assert!(
            line.ends_with("end-to-end p99 612 µs (last 1 s), 650 µs (since start)"),
            "{line}"
        );
        // Nothing measured yet: counters only.
        let mut quiet = plant();
        quiet.stages[7].total.count = 0;
        assert!(!status_line(&quiet).contains("p99"));
    }

    #[test]
    fn a_report_lists_only_the_measured_stages_and_its_service_sections() {
        let mut s = plant();
        s.stages_present = 0b1111;
        let r = StatsReport::new("i", &s);
        assert_eq!(r.stages.len(), 4);
        assert!(r.stage(LatencyStage::EndToEnd).is_none());
        assert!(r.law.is_none() && r.observer.is_none());
        assert_eq!(r.rate_hz, 1000.0);
        assert_eq!(r.tick, Some(1999));
        let mut o = Stats::new(StatsSource::Observer);
        o.observer.rejected_channels = 0b101;
        let r = StatsReport::new("i", &o);
        assert_eq!(r.observer.unwrap().rejected_channels, vec![0, 2]);
        assert_eq!(r.tick, None);
    }

    #[test]
    fn a_report_round_trips_through_json() {
        let r = StatsReport::new("i", &plant());
        let text = serde_json_like(&r);
        assert!(text.contains("p99_us"));
    }

    /// RON stands in for JSON here (this crate does not depend on serde_json): both go
    /// through the same derive.
    fn serde_json_like(r: &StatsReport) -> String {
        let text = ron::to_string(r).unwrap();
        let back: StatsReport = ron::from_str(&text).unwrap();
        assert_eq!(&back, r);
        text
    }
}
