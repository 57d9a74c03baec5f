//! The parts of latency.json and of the table the harness prints: a stage's summary, a
//! budget's verdict keyed by its unit, the ratios to the baselines, and the summary
//! table written at the end of a run.

use crate::budgets::BudgetResult;
use crate::histograms::{StageHistograms, StageSummary};
use hdrhistogram::Histogram;
use serde_json::{json, Value};
use skyloop_shared_types::config::LatencyStage;
use std::io::{self, Write};

/// A cyclictest histogram (µs) in ns, like the stage histograms.
pub(crate) fn scaled_to_ns(us: &Histogram<u64>) -> Histogram<u64> {
    let mut ns = crate::histograms::new_histogram();
    for v in us.iter_recorded() {
        let _ = ns.record_n(v.value_iterated_to() * 1000, v.count_at_value());
    }
    ns
}

/// One budget's verdict, its limit and measurement keyed by their unit (`limit_us` or
/// `limit_ratio`, …).
pub(crate) fn budget_json(r: &BudgetResult) -> Value {
    let mut v = json!({"name": r.name});
    v[format!("limit_{}", r.unit)] = json!(r.limit_us);
    v[format!("measured_{}", r.unit)] = json!(r.measured_us);
    v["pass"] = json!(r.pass);
    v
}

/// A stage's percentiles as latency.json keeps them.
pub(crate) fn summary_json(s: &StageSummary) -> Value {
    serde_json::to_value(s).unwrap_or(Value::Null)
}

/// latency.json's `ratios`: the stages against the IPC floor and, when it ran, release
/// lateness against cyclictest.
pub(crate) fn ratios(
    h: &StageHistograms,
    floor: &StageSummary,
    cyclictest_ns: Option<&Histogram<u64>>,
) -> Value {
    let release = h.summary(LatencyStage::ReleaseLateness);
    let e2e = h.summary(LatencyStage::EndToEnd);
    let mut ratios = json!({
        "end_to_end_p99_to_three_hop_floor_p99_ratio": e2e.p99_us / (3.0 * floor.p99_us),
        "end_to_end_p50_to_three_hop_floor_p50_ratio": e2e.p50_us / (3.0 * floor.p50_us),
    });
    for stage in [
        LatencyStage::MeasurementToObserver,
        LatencyStage::EstimateToController,
        LatencyStage::CommandToPlant,
    ] {
        let s = h.summary(stage);
        ratios[format!("{}_p50_to_floor_ratio", stage.name())] = json!(s.p50_us / floor.p50_us);
        ratios[format!("{}_p99_to_floor_ratio", stage.name())] = json!(s.p99_us / floor.p99_us);
    }
    if let Some(ns) = cyclictest_ns {
        let base = StageSummary::of(ns);
        for (name, ours, theirs) in [
            ("p50", release.p50_us, base.p50_us),
            ("p99", release.p99_us, base.p99_us),
            ("p999", release.p999_us, base.p999_us),
            ("max", release.max_us, base.max_us),
        ] {
            ratios[format!("release_lateness_{name}_to_cyclictest_ratio")] = json!(ours / theirs);
        }
    }
    ratios
}

/// The table at the end of a run: every stage's percentiles, the baselines, the counts,
/// the ratios and each budget's verdict.
pub(crate) fn write_summary(
    out: &mut dyn Write,
    report: &Value,
    h: &StageHistograms,
    cyclictest_ns: Option<&Histogram<u64>>,
    floor: &StageSummary,
    results: &[BudgetResult],
) -> io::Result<()> {
    writeln!(
        out,
        "\n{:<26} {:>9} {:>9} {:>9} {:>10} {:>10} {:>8}",
        "stage", "p50 µs", "p99 µs", "p99.9 µs", "p99.99 µs", "max µs", "count"
    )?;
    let row = |out: &mut dyn Write, name: &str, s: &StageSummary| {
        writeln!(
            out,
            "{:<26} {:>9.1} {:>9.1} {:>9.1} {:>10.1} {:>10.1} {:>8}",
            name, s.p50_us, s.p99_us, s.p999_us, s.p9999_us, s.max_us, s.count
        )
    };
    for stage in LatencyStage::ALL {
        row(out, stage.name(), &h.summary(stage))?;
    }
    match cyclictest_ns {
        Some(c) => row(out, "cyclictest (baseline)", &StageSummary::of(c))?,
        None => writeln!(
            out,
            "cyclictest (baseline)      unavailable: {}",
            report["baseline"]["cyclictest"]["reason"]
                .as_str()
                .unwrap_or("?")
        )?,
    }
    row(out, "ipc floor, one hop", floor)?;
    writeln!(
        out,
        "\nticks {}, misses {}, late {}",
        report["ticks"], report["misses"], report["late"]
    )?;
    if let Some(r) = report["ratios"].as_object() {
        for (k, v) in r {
            let name = k.strip_suffix("_ratio").unwrap_or(k);
            writeln!(out, "ratio {name}: {:.2}", v.as_f64().unwrap_or(f64::NAN))?;
        }
    }
    for r in results {
        writeln!(
            out,
            "budget {:<24} {:>10.3} {} (limit {:.3}) {}",
            r.name,
            r.measured_us,
            r.unit,
            r.limit_us,
            if r.pass { "PASS" } else { "FAIL" }
        )?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_budget_is_keyed_by_its_unit() {
        let r = BudgetResult {
            name: "end_to_end_p99".into(),
            unit: "us",
            limit_us: 300.0,
            measured_us: 120.5,
            pass: true,
        };
        assert_eq!(
            budget_json(&r),
            json!({"name": "end_to_end_p99", "limit_us": 300.0, "measured_us": 120.5, "pass": true})
        );
    }

    #[test]
    fn cyclictest_microseconds_become_nanoseconds() {
        let mut us = crate::histograms::new_histogram();
        us.record_n(7, 3).unwrap();
        let ns = scaled_to_ns(&us);
        assert_eq!(ns.len(), 3);
        assert_eq!(ns.value_at_quantile(0.5), ns.highest_equivalent(7000));
    }
}
