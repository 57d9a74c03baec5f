//! One HdrHistogram per stage of the control step, in nanoseconds with three significant
//! digits from 1 ns to 60 s: recording, merging (runs, or threads of one run), the
//! percentiles the report and the budgets use, and HdrHistogram's text "percentile
//! distribution" format (`.hgrm`), which HdrHistogram's plotters read.

use hdrhistogram::Histogram;
use serde::Serialize;
use skyloop_shared_types::config::LatencyStage;
use std::fmt::Write as _;

/// Largest value a histogram holds, ns (larger values are clamped to it, and counted).
pub const MAX_NS: u64 = 60_000_000_000;

/// A latency histogram in nanoseconds.
pub fn new_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, MAX_NS, 3).expect("valid histogram bounds")
}

/// The value at `percentile` (0–100], µs; the maximum at 100; 0 when empty.
pub fn percentile_us(h: &Histogram<u64>, percentile: f64) -> f64 {
    if h.is_empty() {
        return 0.0;
    }
    let ns = if percentile >= 100.0 {
        h.max()
    } else {
        h.value_at_quantile(percentile / 100.0)
    };
    ns as f64 / 1e3
}

/// Percentiles of one stage, µs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageSummary {
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// 99.99th percentile.
    pub p9999_us: f64,
    /// Largest.
    pub max_us: f64,
    /// Samples.
    pub count: u64,
}

impl StageSummary {
    /// Of `h`.
    pub fn of(h: &Histogram<u64>) -> Self {
        Self {
            p50_us: percentile_us(h, 50.0),
            p99_us: percentile_us(h, 99.0),
            p999_us: percentile_us(h, 99.9),
            p9999_us: percentile_us(h, 99.99),
            max_us: percentile_us(h, 100.0),
            count: h.len(),
        }
    }
}

/// The histograms of every stage.
#[derive(Debug, Clone)]
pub struct StageHistograms {
    stages: Vec<Histogram<u64>>,
    /// Values above [`MAX_NS`] that were clamped.
    pub clamped: u64,
}

impl Default for StageHistograms {
    fn default() -> Self {
        Self {
            stages: LatencyStage::ALL.iter().map(|_| new_histogram()).collect(),
            clamped: 0,
        }
    }
}

impl StageHistograms {
    /// Records one sample of `stage`, ns (0 is recorded as 1 ns, the lowest trackable).
    pub fn record(&mut self, stage: LatencyStage, ns: u64) {
        if ns > MAX_NS {
            self.clamped += 1;
        }
        let _ = self.stages[stage.index()].record(ns.clamp(1, MAX_NS));
    }

    /// Empties every stage (keeps the allocation: a window's histograms are reused).
    pub fn reset(&mut self) {
        for h in &mut self.stages {
            h.reset();
        }
        self.clamped = 0;
    }

    /// The histogram of `stage`.
    pub fn get(&self, stage: LatencyStage) -> &Histogram<u64> {
        &self.stages[stage.index()]
    }

    /// Adds every count of `other` (another run, or another recorder of the same run).
    pub fn merge(&mut self, other: &StageHistograms) {
        for (mine, theirs) in self.stages.iter_mut().zip(&other.stages) {
            mine.add(theirs).expect("histograms of the same bounds");
        }
        self.clamped += other.clamped;
    }

    /// Percentiles of `stage`.
    pub fn summary(&self, stage: LatencyStage) -> StageSummary {
        StageSummary::of(self.get(stage))
    }
}

/// `h` (ns) in HdrHistogram's percentile-distribution text format with values in µs
/// (`outputPercentileDistribution(…, 1000.0)`), 5 reporting ticks per half distance.
pub fn percentile_distribution(h: &Histogram<u64>) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    );
    let mut total = 0u64;
    for v in h.iter_quantiles(5) {
        total += v.count_since_last_iteration();
        let q = v.quantile_iterated_to();
        let inverse = if q < 1.0 {
            format!("{:>14.2}", 1.0 / (1.0 - q))
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "{:>12.3} {:>14.12} {:>10} {}",
            v.value_iterated_to() as f64 / 1e3,
            q,
            total,
            inverse
        );
    }
    let (mean, sd, max) = if h.is_empty() {
        (0.0, 0.0, 0.0)
    } else {
        (h.mean() / 1e3, h.stdev() / 1e3, h.max() as f64 / 1e3)
    };
    let _ = writeln!(
        out,
        "#[Mean    = {mean:>12.3}, StdDeviation   = {sd:>12.3}]\n#[Max     = {max:>12.3}, Total count    = {:>12}]\n#[Buckets = {:>12}, SubBuckets     = {:>12}]",
        h.len(),
        h.buckets(),
        h.distinct_values()
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1…1000 µs, one sample each.
    fn ramp() -> Histogram<u64> {
        let mut h = new_histogram();
        for us in 1..=1000u64 {
            h.record(us * 1000).unwrap();
        }
        h
    }

    #[test]
    fn percentiles_of_known_data() {
        let h = ramp();
        let s = StageSummary::of(&h);
        assert_eq!(s.count, 1000);
        // Three significant digits: within 0.1 % of the order statistic at rank q·n (or the
        // next one: HdrHistogram rounds the rank up).
        for (got, want) in [(s.p50_us, 500.0), (s.p99_us, 990.0), (s.p999_us, 999.0)] {
            assert!(
                got >= want * (1.0 - 1e-3) && got <= (want + 1.0) * (1.0 + 1e-3),
                "{got} vs {want}"
            );
        }
        assert!((s.max_us - 1000.0).abs() <= 1.0);
        assert_eq!(StageSummary::of(&new_histogram()), StageSummary::default());
    }

    #[test]
    fn merging_adds_counts_and_keeps_the_extremes() {
        let mut a = StageHistograms::default();
        let mut b = StageHistograms::default();
        for i in 0..900 {
            a.record(LatencyStage::EndToEnd, 100_000 + i);
        }
        for _ in 0..100 {
            b.record(LatencyStage::EndToEnd, 5_000_000); // 5 ms outliers
        }
        b.record(LatencyStage::ReleaseLateness, 42_000);
        a.merge(&b);
        let e = a.summary(LatencyStage::EndToEnd);
        assert_eq!(e.count, 1000);
        assert!(e.p50_us < 101.0, "{e:?}");
        assert!((e.p99_us - 5000.0).abs() < 5.0, "{e:?}");
        assert_eq!(a.summary(LatencyStage::ReleaseLateness).count, 1);
        assert_eq!(a.summary(LatencyStage::PlantCompute).count, 0);
    }

    #[test]
    fn out_of_range_values_are_clamped_and_counted() {
        let mut s = StageHistograms::default();
        s.record(LatencyStage::EndToEnd, 0);
        s.record(LatencyStage::EndToEnd, MAX_NS * 2);
        assert_eq!(s.clamped, 1);
        assert_eq!(s.summary(LatencyStage::EndToEnd).count, 2);
    }

    #[test]
    fn percentile_distribution_is_hdrhistogram_text() {
        let text = percentile_distribution(&ramp());
        let mut lines = text.lines();
        assert!(lines.next().unwrap().contains("Percentile"));
        let rows: Vec<Vec<f64>> = text
            .lines()
            .filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit()))
            .map(|l| {
                l.split_whitespace()
                    .take(3)
                    .map(|x| x.parse().unwrap())
                    .collect()
            })
            .collect();
        assert!(rows.len() > 20);
        // Values and percentiles ascend; the last row holds every sample at 100 %.
        for w in rows.windows(2) {
            assert!(w[1][0] >= w[0][0] && w[1][1] >= w[0][1]);
        }
        let last = rows.last().unwrap();
        assert_eq!(last[1], 1.0);
        assert_eq!(last[2], 1000.0);
        assert!(text.contains("#[Max     ="));
        assert!(text.contains("Total count    =         1000"));
    }
}
