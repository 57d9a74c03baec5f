//! What `skyloop top` knows about the loops it watches, apart from where the numbers come
//! from and how they are drawn: fed `(host, StatsReport)` items — host `None` for this
//! machine's iceoryx2, a name for a remote source — and the clock, it keeps per instance
//! and service the latest report, whether it is stale (no stats for longer than
//! [`STALE_AFTER`]), restarts (a new pid, or `sequence` going back), the CPU share between
//! two reports, and the plant's end-to-end p99 of every second for the sparkline (at most
//! [`HISTORY_LEN`] values). Pure: no I/O, no wall clock of its own, so it is tested alone.

use skyloop_shared_types::config::LatencyStage;
use skyloop_shared_types::messages::StatsSource;
use skyloop_shared_types::telemetry::StatsReport;
use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

/// A service whose stats stop for longer than this is shown as stale.
pub const STALE_AFTER: Duration = Duration::from_secs(3);
/// An instance none of whose services reported for this long is forgotten.
pub const FORGET_AFTER: Duration = Duration::from_secs(60);
/// Seconds of end-to-end p99 the sparkline shows (one value per plant report).
pub const HISTORY_LEN: usize = 60;

/// Where an instance runs and its name: `(host, instance)`, host `None` for this machine.
pub type InstanceKey = (Option<String>, String);

/// An instance a source knows runs, before (or without) its stats.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Known {
    /// The host (`None`: this machine).
    pub host: Option<String>,
    /// The instance.
    pub instance: String,
    /// Why its stats cannot be read, if they cannot.
    pub problem: Option<String>,
}

/// A service's state as shown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Liveness {
    /// Its stats arrive.
    Up,
    /// Nothing for this long (more than [`STALE_AFTER`]): stopped, or stuck.
    Stale(Duration),
}

/// One service of one instance.
#[derive(Debug, Clone, PartialEq)]
pub struct ServiceView {
    /// The latest report.
    pub latest: StatsReport,
    /// When it arrived.
    pub received: Instant,
    /// Restarts seen (a new pid, or `sequence` going back).
    pub restarts: u64,
    /// Process CPU time over uptime between the last two reports of this process, % of
    /// one CPU (since start for its first report).
    pub cpu_percent: f64,
    /// Misses since the report before (plant).
    pub misses_since_last: u64,
}

impl ServiceView {
    fn new(report: StatsReport, now: Instant) -> Self {
        let cpu_percent = percent(report.process.cpu_s, report.uptime_s);
        Self {
            latest: report,
            received: now,
            restarts: 0,
            cpu_percent,
            misses_since_last: 0,
        }
    }

    /// Up, or stale since how long, at `now`.
    pub fn liveness(&self, now: Instant) -> Liveness {
        let silent = now.saturating_duration_since(self.received);
        if silent > STALE_AFTER {
            Liveness::Stale(silent)
        } else {
            Liveness::Up
        }
    }

    /// Misses as a share of ticks since start, %.
    pub fn miss_percent(&self) -> f64 {
        100.0 * self.latest.misses as f64 / self.latest.handled.max(1) as f64
    }
}

fn percent(part_s: f64, whole_s: f64) -> f64 {
    if whole_s > 0.0 {
        100.0 * part_s / whole_s
    } else {
        0.0
    }
}

/// One instance.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InstanceView {
    /// Its services that reported, in loop order (plant, observer, controller).
    pub services: BTreeMap<StatsSource, ServiceView>,
    /// The plant's end-to-end p99 of each report, µs, oldest first.
    pub e2e_p99_us: VecDeque<f64>,
    /// Why its stats cannot be read (from the source).
    pub problem: Option<String>,
    /// When the source last listed it or it last reported.
    pub seen: Option<Instant>,
}

impl InstanceView {
    /// The service `source`, if it reported.
    pub fn service(&self, source: StatsSource) -> Option<&ServiceView> {
        self.services.get(&source)
    }
}

/// Everything `top` shows.
#[derive(Debug, Clone, Default)]
pub struct Model {
    instances: BTreeMap<InstanceKey, InstanceView>,
}

impl Model {
    /// An empty model.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes one report that arrived at `now`. A report of an unknown service name is
    /// ignored; one older than the latest of the same process (`sequence` not newer, same
    /// pid) is a repeat and ignored too.
    pub fn ingest(&mut self, now: Instant, host: Option<String>, report: StatsReport) {
        let Some(source) = StatsSource::from_name(&report.service) else {
            return;
        };
        let key = (host, report.instance.clone());
        let view = self.instances.entry(key).or_default();
        view.seen = Some(now);
        view.problem = None;
        let e2e_p99_us = (source == StatsSource::Plant)
            .then(|| report.stage(LatencyStage::EndToEnd))
            .flatten()
            .map(|stage| stage.window.p99_us);
        match view.services.get_mut(&source) {
            None => {
                view.services.insert(source, ServiceView::new(report, now));
            }
            Some(s) => {
                let restarted = report.pid != s.latest.pid || report.sequence < s.latest.sequence;
                if !restarted && report.sequence == s.latest.sequence {
                    return;
                }
                let restarts = s.restarts + u64::from(restarted);
                let (cpu_percent, misses_since_last) = if restarted {
                    (percent(report.process.cpu_s, report.uptime_s), 0)
                } else {
                    (
                        percent(
                            report.process.cpu_s - s.latest.process.cpu_s,
                            report.uptime_s - s.latest.uptime_s,
                        ),
                        report.misses.saturating_sub(s.latest.misses),
                    )
                };
                *s = ServiceView {
                    latest: report,
                    received: now,
                    restarts,
                    cpu_percent,
                    misses_since_last,
                };
            }
        }
        if let Some(p99_us) = e2e_p99_us {
            if view.e2e_p99_us.len() == HISTORY_LEN {
                view.e2e_p99_us.pop_front();
            }
            view.e2e_p99_us.push_back(p99_us);
        }
    }

    /// The instances a source lists at `now` (those without stats yet are shown as
    /// waiting, with the source's problem if it has one); forgets those of the same host
    /// silent for [`FORGET_AFTER`].
    pub fn set_known(&mut self, now: Instant, known: &[Known]) {
        for k in known {
            let view = self
                .instances
                .entry((k.host.clone(), k.instance.clone()))
                .or_default();
            view.seen = Some(now);
            view.problem = k.problem.clone();
        }
        self.forget(now);
    }

    /// Drops the instances nothing was heard of for [`FORGET_AFTER`].
    pub fn forget(&mut self, now: Instant) {
        self.instances.retain(|_, v| {
            v.seen
                .is_some_and(|t| now.saturating_duration_since(t) <= FORGET_AFTER)
        });
    }

    /// How many instances.
    pub fn count(&self) -> usize {
        self.instances.len()
    }

    /// The `index`-th instance (wrapping), if any.
    pub fn nth(&self, index: usize) -> Option<(&InstanceKey, &InstanceView)> {
        if self.instances.is_empty() {
            return None;
        }
        self.instances.iter().nth(index % self.instances.len())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use skyloop_shared_types::messages::{Percentiles, Stats};

    /// A report of `source` in `instance` with the plant's end-to-end window p99 `p99_ns`.
    pub(crate) fn report(
        instance: &str,
        source: StatsSource,
        pid: u32,
        sequence: u64,
        p99_ns: u64,
    ) -> StatsReport {
        let mut s = Stats::new(source);
        s.pid = pid;
        s.sequence = sequence;
        s.uptime_ns = (sequence + 1) * 1_000_000_000;
        s.window_ns = 1_000_000_000;
        s.counters.handled = (sequence + 1) * 1000;
        s.counters.handled_in_window = 1000;
        s.counters.misses = sequence * 2;
        s.process.cpu_ns = (sequence + 1) * 250_000_000;
        s.stages_present = skyloop_runtime::stats::stages_measured_by(source);
        s.stages[LatencyStage::EndToEnd.index()].window = Percentiles {
            count: 1000,
            p50_ns: p99_ns / 2,
            p99_ns,
            p999_ns: p99_ns,
            max_ns: p99_ns * 2,
        };
        StatsReport::new(instance, &s)
    }

    #[test]
    fn a_service_is_stale_once_its_stats_stop_for_more_than_three_seconds() {
        let t0 = Instant::now();
        let mut m = Model::new();
        m.ingest(t0, None, report("a", StatsSource::Plant, 7, 0, 500_000));
        let (_, view) = m.nth(0).unwrap();
        let plant = view.service(StatsSource::Plant).unwrap();
        assert_eq!(plant.liveness(t0 + Duration::from_secs(3)), Liveness::Up);
        assert_eq!(
            plant.liveness(t0 + Duration::from_millis(3500)),
            Liveness::Stale(Duration::from_millis(3500))
        );
        // A new report makes it live again.
        m.ingest(
            t0 + Duration::from_secs(4),
            None,
            report("a", StatsSource::Plant, 7, 1, 500_000),
        );
        let plant = m.nth(0).unwrap().1.service(StatsSource::Plant).unwrap();
        assert_eq!(plant.liveness(t0 + Duration::from_secs(5)), Liveness::Up);
        assert_eq!(plant.misses_since_last, 2);
        // CPU: 0.25 s more over 1 s more uptime.
        assert!(
            (plant.cpu_percent - 25.0).abs() < 1e-9,
            "{}",
            plant.cpu_percent
        );
    }

    #[test]
    fn the_sparkline_history_keeps_the_last_sixty_plant_values_only() {
        let t0 = Instant::now();
        let mut m = Model::new();
        for k in 0..100u64 {
            let at = t0 + Duration::from_secs(k);
            m.ingest(at, None, report("a", StatsSource::Plant, 7, k, k * 1000));
            // The other services have no end-to-end stage: they add nothing.
            m.ingest(at, None, report("a", StatsSource::Observer, 8, k, 1));
        }
        // A repeated report adds nothing.
        m.ingest(t0, None, report("a", StatsSource::Plant, 7, 99, 99_000));
        let view = m.nth(0).unwrap().1;
        assert_eq!(view.e2e_p99_us.len(), HISTORY_LEN);
        assert_eq!(view.e2e_p99_us.front(), Some(&40.0));
        assert_eq!(view.e2e_p99_us.back(), Some(&99.0));
    }

    #[test]
    fn restarts_are_a_new_pid_or_a_sequence_going_back_and_repeats_are_ignored() {
        let t0 = Instant::now();
        let mut m = Model::new();
        let c = StatsSource::Controller;
        m.ingest(t0, None, report("a", c, 10, 5, 0));
        m.ingest(t0, None, report("a", c, 10, 5, 0)); // the same message again
        m.ingest(t0, None, report("a", c, 10, 6, 0));
        let restarts = |m: &Model| m.nth(0).unwrap().1.service(c).unwrap().restarts;
        assert_eq!(restarts(&m), 0);
        m.ingest(t0, None, report("a", c, 11, 0, 0)); // new process
        assert_eq!(restarts(&m), 1);
        m.ingest(t0, None, report("a", c, 11, 1, 0));
        m.ingest(t0, None, report("a", c, 11, 0, 0)); // same pid (a container), back to 0
        assert_eq!(restarts(&m), 2);
        let s = m.nth(0).unwrap().1.service(c).unwrap();
        assert_eq!(s.latest.sequence, 0);
        assert_eq!(s.misses_since_last, 0);
    }

    #[test]
    fn hosts_and_instances_are_kept_apart_and_silent_ones_forgotten() {
        let t0 = Instant::now();
        let mut m = Model::new();
        m.ingest(t0, None, report("a", StatsSource::Plant, 1, 0, 0));
        m.ingest(
            t0,
            Some("car2".into()),
            report("a", StatsSource::Plant, 1, 0, 0),
        );
        m.set_known(
            t0,
            &[Known {
                host: None,
                instance: "b".into(),
                problem: Some("cannot open".into()),
            }],
        );
        let keys: Vec<_> = (0..m.count())
            .map(|i| m.nth(i).unwrap().0.clone())
            .collect();
        assert_eq!(
            keys,
            [
                (None, "a".to_string()),
                (None, "b".to_string()),
                (Some("car2".to_string()), "a".to_string())
            ]
        );
        assert_eq!(m.nth(4).unwrap().0 .1, "b", "nth wraps");
        assert_eq!(m.nth(1).unwrap().1.problem.as_deref(), Some("cannot open"));
        m.ingest(
            t0 + FORGET_AFTER,
            None,
            report("a", StatsSource::Plant, 1, 1, 0),
        );
        m.forget(t0 + FORGET_AFTER + Duration::from_secs(1));
        assert_eq!(m.count(), 1);
        assert_eq!(m.nth(0).unwrap().0, &(None, "a".to_string()));
    }
}
