//! Schema of the latency budgets (`configs/budgets.ron`): the timing a deployment must
//! meet, per stage of the control step, checked by the latency harness (`skyloop-latency`)
//! as pass or fail.

use super::error::Validator;
use super::LoadableConfig;
use serde::{Deserialize, Serialize};

/// A stage of the control step, measured per tick from the message headers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LatencyStage {
    /// Actual wake of the plant − scheduled release t_k.
    ReleaseLateness,
    /// Plant wake → Measurement{k} published (sensors sampled).
    PlantCompute,
    /// Measurement{k} published → observer woken with it.
    MeasurementToObserver,
    /// Observer input → Estimate{k} published.
    ObserverCompute,
    /// Estimate{k} published → controller woken with it.
    EstimateToController,
    /// Controller input → Command{k} published.
    ControllerCompute,
    /// Command{k} published → the plant has it.
    CommandToPlant,
    /// t_k → the plant has Command{k}.
    EndToEnd,
}

impl LatencyStage {
    /// Every stage, in loop order.
    pub const ALL: [LatencyStage; 8] = [
        LatencyStage::ReleaseLateness,
        LatencyStage::PlantCompute,
        LatencyStage::MeasurementToObserver,
        LatencyStage::ObserverCompute,
        LatencyStage::EstimateToController,
        LatencyStage::ControllerCompute,
        LatencyStage::CommandToPlant,
        LatencyStage::EndToEnd,
    ];

    /// Report name (snake case).
    pub fn name(self) -> &'static str {
        match self {
            LatencyStage::ReleaseLateness => "release_lateness",
            LatencyStage::PlantCompute => "plant_compute",
            LatencyStage::MeasurementToObserver => "measurement_to_observer",
            LatencyStage::ObserverCompute => "observer_compute",
            LatencyStage::EstimateToController => "estimate_to_controller",
            LatencyStage::ControllerCompute => "controller_compute",
            LatencyStage::CommandToPlant => "command_to_plant",
            LatencyStage::EndToEnd => "end_to_end",
        }
    }

    /// Position in [`Self::ALL`].
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|&s| s == self).unwrap_or(0)
    }
}

/// One latency budget: a percentile of a stage below a limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatencyBudget {
    /// Name in the report, non-empty.
    pub name: String,
    /// Which stage.
    pub stage: LatencyStage,
    /// Percentile, in (0, 100] (100: the maximum).
    pub percentile: f64,
    /// Limit, µs, > 0.
    pub limit_us: f64,
}

/// The budgets of a deployment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetConfig {
    /// Latency budgets, at least one.
    pub latency: Vec<LatencyBudget>,
    /// Largest share of ticks whose command was missing (missed or late), in [0, 1].
    pub max_miss_ratio: f64,
}

impl LoadableConfig for BudgetConfig {
    fn validate(&self, v: &mut Validator<'_>) {
        if self.latency.is_empty() {
            v.fail("latency", "must list at least one budget");
        }
        for (i, b) in self.latency.iter().enumerate() {
            let at = |field: &str| format!("latency[{i}].{field}");
            if b.name.trim().is_empty() {
                v.fail(&at("name"), "must not be empty");
            }
            if self.latency[..i].iter().any(|o| o.name == b.name) {
                v.fail(&at("name"), format!("`{}` is listed twice", b.name));
            }
            if !(b.percentile > 0.0 && b.percentile <= 100.0) {
                v.fail(
                    &at("percentile"),
                    format!("must be within (0, 100], got {}", b.percentile),
                );
            }
            v.positive(&at("limit_us"), b.limit_us);
        }
        v.within("max_miss_ratio", self.max_miss_ratio, 0.0, 1.0);
    }
}
