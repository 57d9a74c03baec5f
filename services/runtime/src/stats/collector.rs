//! The stats thread's side: once a second it drains the loop's [`LoopSample`]s into two
//! sets of per-stage histograms — the last window and since start, HdrHistogram, made
//! once — and builds the service's [`Stats`] from them, the loop's live counters and the
//! process's resources. Everything here allocates freely: it never runs on a loop thread.

use super::feed::{LoopSample, SampleDrain};
use super::histograms::StageHistograms;
use super::process::process_stats;
use hdrhistogram::Histogram;
use skyloop_shared_types::config::LatencyStage;
use skyloop_shared_types::messages::{Percentiles, StageStats, Stats, StatsSource};

/// The stages `source` measures, as [`Stats::stages_present`] bits: the plant sees the
/// whole step (its command's stamps), the observer the step up to its estimate, the
/// controller up to its command.
pub fn stages_measured_by(source: StatsSource) -> u32 {
    match source {
        StatsSource::Plant => 0xff,
        StatsSource::Observer => 0x0f,
        StatsSource::Controller => 0x3f,
    }
}

/// Builds one service's [`Stats`], window after window.
pub struct StatsCollector {
    source: StatsSource,
    drain: SampleDrain,
    loop_tid: i32,
    window: StageHistograms,
    total: StageHistograms,
    started_ns: u64,
    window_start_ns: u64,
    handled_at_window_start: u64,
    sequence: u64,
    last: Stats,
    observer: ObserverWindow,
}

#[derive(Debug, Default)]
struct ObserverWindow {
    nis_sum: f64,
    dof_sum: f64,
    updates: u64,
    rejected_estimates: u64,
    rejected_channels: u32,
}

impl StatsCollector {
    /// Collects `source`'s samples from `drain`; `loop_tid` is the loop thread's id (its
    /// CPU time is reported), `started_ns` the service's start on CLOCK_MONOTONIC.
    pub fn new(source: StatsSource, drain: SampleDrain, loop_tid: i32, started_ns: u64) -> Self {
        Self {
            source,
            drain,
            loop_tid,
            window: StageHistograms::default(),
            total: StageHistograms::default(),
            started_ns,
            window_start_ns: started_ns,
            handled_at_window_start: 0,
            sequence: 0,
            last: Stats::new(source),
            observer: ObserverWindow::default(),
        }
    }

    /// Drains the samples waiting and returns the stats of the window that ends at
    /// `now_ns`; `fill` sets the loop's counters ([`Stats::counters`], the observer's
    /// totals, the law's swap and fault counts) from the live counters. The next window
    /// starts at `now_ns`.
    pub fn collect(&mut self, now_ns: u64, fill: impl FnOnce(&mut Stats)) -> Stats {
        let (source, window, total, observer) = (
            self.source,
            &mut self.window,
            &mut self.total,
            &mut self.observer,
        );
        let mut law = None;
        self.drain.drain(|s| {
            record(window, total, s);
            if source == StatsSource::Observer {
                observer.absorb(s);
            }
            if source == StatsSource::Controller && s.law_name[0] != 0 {
                law = Some((s.law_name, s.law_generation));
            }
        });
        let mut stats = Stats::new(self.source);
        stats.sequence = self.sequence;
        stats.publish_ns = now_ns;
        stats.uptime_ns = now_ns.saturating_sub(self.started_ns);
        stats.window_ns = now_ns.saturating_sub(self.window_start_ns);
        stats.stages_present = stages_measured_by(self.source);
        for stage in LatencyStage::ALL {
            stats.stages[stage.index()] = StageStats {
                window: percentiles(self.window.get(stage)),
                total: percentiles(self.total.get(stage)),
            };
        }
        stats.law = self.last.law;
        if let Some((name, generation)) = law {
            stats.law.name = name;
            stats.law.generation = generation;
        }
        fill(&mut stats);
        stats.counters.samples_dropped = self.drain.dropped();
        stats.counters.handled_in_window = stats
            .counters
            .handled
            .saturating_sub(self.handled_at_window_start);
        self.observer.finish(&mut stats);
        stats.process = process_stats(self.loop_tid);

        self.window.reset();
        self.window_start_ns = now_ns;
        self.handled_at_window_start = stats.counters.handled;
        self.sequence += 1;
        self.last = stats;
        stats
    }
}

fn record(window: &mut StageHistograms, total: &mut StageHistograms, s: &LoopSample) {
    for (stage, d) in LatencyStage::ALL.iter().zip(s.timing.stage_durations()) {
        if let Some(ns) = d {
            window.record(*stage, ns);
            total.record(*stage, ns);
        }
    }
}

impl ObserverWindow {
    fn absorb(&mut self, s: &LoopSample) {
        if s.nis_dof > 0 {
            self.nis_sum += s.nis;
            self.dof_sum += f64::from(s.nis_dof);
            self.updates += 1;
        }
        if s.rejected_channels != 0 {
            self.rejected_estimates += 1;
            self.rejected_channels |= s.rejected_channels;
        }
    }

    /// Writes the window's means into `stats` and starts a new window.
    fn finish(&mut self, stats: &mut Stats) {
        if stats.source == StatsSource::Observer {
            let n = self.updates.max(1) as f64;
            stats.observer.nis_mean = self.nis_sum / n;
            stats.observer.nis_dof_mean = self.dof_sum / n;
            stats.observer.rejected_in_window = self.rejected_estimates;
            stats.observer.rejected_channels = self.rejected_channels;
        }
        *self = Self::default();
    }
}

/// The percentiles of `h`, ns (all 0 when empty).
fn percentiles(h: &Histogram<u64>) -> Percentiles {
    if h.is_empty() {
        return Percentiles::default();
    }
    Percentiles {
        count: h.len(),
        p50_ns: h.value_at_quantile(0.5),
        p99_ns: h.value_at_quantile(0.99),
        p999_ns: h.value_at_quantile(0.999),
        max_ns: h.max(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::feed::stats_feed;
    use skyloop_shared_types::messages::{StepStamps, LAW_NAME_BYTES};
    use skyloop_shared_types::timing::StepTiming;

    /// A whole step released at `t0` whose command reached the plant `e2e_ns` later.
    fn step(tick: u64, t0: u64, e2e_ns: u64) -> LoopSample {
        LoopSample::timing(StepTiming {
            tick,
            stamps: StepStamps {
                release_ns: t0,
                plant_wake_ns: t0 + 10,
                measurement_publish_ns: t0 + 20,
                observer_input_ns: t0 + 30,
                estimate_publish_ns: t0 + 40,
                controller_input_ns: t0 + 50,
                command_publish_ns: t0 + 60,
            },
            command_arrival_ns: t0 + e2e_ns,
        })
    }

    #[test]
    fn the_window_restarts_each_collection_and_the_total_keeps_everything() {
        let (mut feed, drain) = stats_feed(4096);
        let mut c = StatsCollector::new(StatsSource::Plant, drain, 0, 1_000);
        for k in 0..1000 {
            feed.push(step(k, 1_000_000 * (k + 1), 100_000 + k));
        }
        let first = c.collect(1_000_000_000, |s| s.counters.handled = 1000);
        let e2e = LatencyStage::EndToEnd.index();
        assert_eq!(first.stages[e2e].window.count, 1000);
        assert_eq!(first.counters.handled_in_window, 1000);
        assert_eq!(first.sequence, 0);
        assert_eq!(first.window_ns, 1_000_000_000 - 1_000);
        // One slow step in the second window: its max, not the first window's.
        feed.push(step(1000, 1, 5_000_000));
        let second = c.collect(2_000_000_000, |s| s.counters.handled = 1001);
        assert_eq!(second.stages[e2e].window.count, 1);
        assert_eq!(second.stages[e2e].total.count, 1001);
        assert!(second.stages[e2e].window.max_ns >= 4_990_000);
        assert!(first.stages[e2e].window.max_ns < 110_000);
        assert_eq!(second.counters.handled_in_window, 1);
        assert_eq!(second.sequence, 1);
        assert_eq!(second.rate_hz(), 1.0);
        // An empty window: zero percentiles, the total unchanged.
        let third = c.collect(3_000_000_000, |s| s.counters.handled = 1001);
        assert_eq!(third.stages[e2e].window, Percentiles::default());
        assert_eq!(third.stages[e2e].total.count, 1001);
    }

    #[test]
    fn the_observer_reports_its_window_nis_and_rejections_and_measures_four_stages() {
        let (mut feed, drain) = stats_feed(16);
        let mut c = StatsCollector::new(StatsSource::Observer, drain, 0, 0);
        for (nis, dof, rejected) in [(2.0, 2, 0), (4.0, 2, 0b100), (0.0, 0, 0b1)] {
            let mut s = step(0, 1, 0);
            s.timing.command_arrival_ns = 0;
            (s.nis, s.nis_dof, s.rejected_channels) = (nis, dof, rejected);
            feed.push(s);
        }
        let s = c.collect(10, |_| {});
        assert_eq!(s.observer.nis_mean, 3.0);
        assert_eq!(s.observer.nis_dof_mean, 2.0);
        assert_eq!(s.observer.rejected_in_window, 2);
        assert_eq!(s.observer.rejected_channels, 0b101);
        assert!(s.has_stage(3) && !s.has_stage(4));
        // The command's stages were never stamped: nothing recorded there.
        assert_eq!(s.stages[LatencyStage::EndToEnd.index()].total.count, 0);
        let next = c.collect(20, |_| {});
        assert_eq!(next.observer.rejected_channels, 0);
    }

    #[test]
    fn the_controller_keeps_its_latest_law_across_empty_windows() {
        let (mut feed, drain) = stats_feed(16);
        let mut c = StatsCollector::new(StatsSource::Controller, drain, 0, 0);
        let mut s = step(0, 1, 0);
        s.law_name = [0; LAW_NAME_BYTES];
        s.law_name[..6].copy_from_slice(b"hybrid");
        s.law_generation = 3;
        feed.push(s);
        assert_eq!(c.collect(10, |_| {}).law.name(), "hybrid");
        let later = c.collect(20, |_| {});
        assert_eq!((later.law.name(), later.law.generation), ("hybrid", 3));
    }
}
