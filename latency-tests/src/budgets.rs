//! Budget evaluation: each latency budget of `configs/budgets.ron` against the stage's
//! histogram, and the miss ratio against its limit, each pass or fail.

use crate::histograms::{percentile_us, StageHistograms};
use serde::Serialize;
use skyloop_shared_types::config::BudgetConfig;

/// The verdict on one budget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BudgetResult {
    /// The budget's name.
    pub name: String,
    /// Its limit: µs for a latency budget, a ratio for the miss ratio.
    pub limit_us: f64,
    /// What the run measured, in the same unit.
    pub measured_us: f64,
    /// Unit of the two numbers (`us` or `ratio`).
    pub unit: &'static str,
    /// `measured ≤ limit` (and there was something to measure).
    pub pass: bool,
}

/// Every budget of `config` against the run's `histograms`, `misses` of `ticks`. A stage
/// with no samples fails its budgets (nothing was shown to meet them).
pub fn evaluate(
    config: &BudgetConfig,
    histograms: &StageHistograms,
    misses: u64,
    ticks: u64,
) -> Vec<BudgetResult> {
    let mut out: Vec<BudgetResult> = config
        .latency
        .iter()
        .map(|b| {
            let h = histograms.get(b.stage);
            let measured = percentile_us(h, b.percentile);
            BudgetResult {
                name: b.name.clone(),
                limit_us: b.limit_us,
                measured_us: measured,
                unit: "us",
                pass: !h.is_empty() && measured <= b.limit_us,
            }
        })
        .collect();
    let ratio = if ticks == 0 {
        1.0
    } else {
        misses as f64 / ticks as f64
    };
    out.push(BudgetResult {
        name: "miss_ratio".into(),
        limit_us: config.max_miss_ratio,
        measured_us: ratio,
        unit: "ratio",
        pass: ticks > 0 && ratio <= config.max_miss_ratio,
    });
    out
}

/// True when every budget passed.
pub fn all_pass(results: &[BudgetResult]) -> bool {
    results.iter().all(|r| r.pass)
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::config::{LatencyBudget, LatencyStage};

    fn config() -> BudgetConfig {
        BudgetConfig {
            latency: vec![
                LatencyBudget {
                    name: "e2e_p99".into(),
                    stage: LatencyStage::EndToEnd,
                    percentile: 99.0,
                    limit_us: 500.0,
                },
                LatencyBudget {
                    name: "e2e_max".into(),
                    stage: LatencyStage::EndToEnd,
                    percentile: 100.0,
                    limit_us: 1000.0,
                },
                LatencyBudget {
                    name: "hop".into(),
                    stage: LatencyStage::CommandToPlant,
                    percentile: 50.0,
                    limit_us: 10.0,
                },
            ],
            max_miss_ratio: 0.01,
        }
    }

    #[test]
    fn each_budget_passes_or_fails_on_its_own_percentile() {
        let mut h = StageHistograms::default();
        // 995 samples at 200 µs, 5 at 2 ms: p99 passes, the maximum does not.
        for _ in 0..995 {
            h.record(LatencyStage::EndToEnd, 200_000);
        }
        for _ in 0..5 {
            h.record(LatencyStage::EndToEnd, 2_000_000);
        }
        let r = evaluate(&config(), &h, 5, 1000);
        assert_eq!(r.len(), 4);
        assert!(
            r[0].pass && (r[0].measured_us - 200.0).abs() < 0.5,
            "{:?}",
            r[0]
        );
        assert!(
            !r[1].pass && (r[1].measured_us - 2000.0).abs() < 2.0,
            "{:?}",
            r[1]
        );
        // No samples of the hop stage: not shown, so not passed.
        assert!(!r[2].pass && r[2].measured_us == 0.0, "{:?}", r[2]);
        assert_eq!((r[3].name.as_str(), r[3].unit), ("miss_ratio", "ratio"));
        assert!(r[3].pass && (r[3].measured_us - 0.005).abs() < 1e-12);
        assert!(!all_pass(&r));
    }

    #[test]
    fn the_miss_ratio_fails_above_its_limit_and_with_no_ticks() {
        let h = StageHistograms::default();
        let r = evaluate(&config(), &h, 11, 1000);
        assert!(!r.last().unwrap().pass);
        let r = evaluate(&config(), &h, 0, 0);
        assert!(!r.last().unwrap().pass);
    }
}
