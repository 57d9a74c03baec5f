//! The paper's part of the results for its three laws: the rows of `paper.json` (bump,
//! steps, transmissibility) and `tables.md` — Tables 2–4 in the paper's layout, ours
//! beside the paper's numbers, and the model's natural frequencies.

use crate::plan::{Runs, SweepPoints, BUMP_SPEEDS_M_S};
use serde_json::{json, Value};
use skyloop_model::metrics::{exposure_times_s, Axis};
use skyloop_model::modes::Mode;
use skyloop_model::sweep::TransmissibilityPoint;
use skyloop_model::{LawKind, VehicleModel};
use skyloop_shared_types::config::{ScenarioConfig, SineCase, SineRoad};
use std::fmt::Write as _;

/// The paper's Tables 2–4: per speed, (passive RMS, passive max, controlled RMS,
/// controlled max) of heave [m/s²], pitch and roll [rad/s²; the paper prints m/s²],
/// indexed by [`Axis::index`].
const PAPER_TABLES: [[[f64; 4]; 5]; 3] = [
    [
        [0.0734, 0.4627, 0.0727, 0.4568],
        [0.0556, 0.4319, 0.0548, 0.4274],
        [0.0453, 0.4037, 0.0442, 0.4004],
        [0.0391, 0.3821, 0.0377, 0.3795],
        [0.0356, 0.3600, 0.0340, 0.3581],
    ],
    [
        [0.0416, 0.2853, 0.0407, 0.2849],
        [0.0330, 0.2176, 0.0320, 0.2126],
        [0.0282, 0.2126, 0.0273, 0.2041],
        [0.0253, 0.2010, 0.0245, 0.1920],
        [0.0223, 0.1785, 0.0216, 0.1696],
    ],
    [
        [0.0185, 0.0804, 0.0177, 0.0813],
        [0.0144, 0.0651, 0.0135, 0.0643],
        [0.0119, 0.0602, 0.0110, 0.0595],
        [0.0105, 0.0567, 0.0095, 0.0561],
        [0.0096, 0.0531, 0.0087, 0.0528],
    ],
];
/// The paper's exposure times: whole chassis (one wheel), s.
const PAPER_EXPOSURE_S: [(f64, f64); 5] = [
    (0.50, 0.0828),
    (0.46, 0.0765),
    (0.43, 0.0710),
    (0.40, 0.0663),
    (0.37, 0.0621),
];

/// The bump rows of `paper.json` for `laws`: the run's indicators, speed, exposure times
/// and trajectory digest.
pub fn bump_json(
    model: &VehicleModel,
    bumps: &[ScenarioConfig],
    runs: &Runs,
    laws: &[LawKind],
) -> Value {
    let mut rows = Vec::new();
    for (index, scenario) in bumps.iter().enumerate() {
        let speed = scenario.speed_m_s().unwrap_or_default();
        let (chassis, wheel) = exposure_times_s(model, speed);
        for &law in laws {
            let r = &runs[&(index, law)];
            let mut row = serde_json::to_value(&r.metrics).unwrap_or_default();
            row["speed_m_s"] = json!(speed);
            row["law"] = json!(law.name());
            row["exposure_time_s"] = json!(chassis);
            row["wheel_exposure_time_s"] = json!(wheel);
            row["trajectory_digest"] = json!(r.digest_hex);
            rows.push(row);
        }
    }
    Value::Array(rows)
}

/// The step rows of `paper.json`.
pub fn steps_json(steps: &[ScenarioConfig], runs: &Runs) -> Value {
    let mut rows = Vec::new();
    for (index, scenario) in steps.iter().enumerate() {
        for law in LawKind::PAPER {
            let r = &runs[&(index, law)];
            rows.push(json!({
                "scenario": scenario.name,
                "law": law.name(),
                "metrics": serde_json::to_value(&r.metrics).unwrap_or_default(),
                "trajectory_digest": r.digest_hex,
            }));
        }
    }
    Value::Array(rows)
}

/// The transmissibility curves of `paper.json` for `laws`: one row per case, law and
/// body axis.
pub fn transmissibility_json(
    freqs: &[f64],
    points: &SweepPoints,
    sine: &SineRoad,
    laws: &[LawKind],
) -> Value {
    let mut rows = Vec::new();
    for case in SineCase::ALL {
        for &law in laws {
            for axis in Axis::ALL {
                let pts: Vec<&TransmissibilityPoint> = (0..freqs.len())
                    .map(|i| &points[&(case.paper_figure(), law, i)])
                    .collect();
                rows.push(json!({
                    "case": case.name(),
                    "figure": case.paper_figure(),
                    "law": law.name(),
                    "output": axis.name(),
                    "amplitude_m": sine.amplitude_m,
                    "freq_hz": freqs,
                    "db": pts.iter().map(|p| p.db[axis.index()]).collect::<Vec<_>>(),
                    "converged": pts.iter().map(|p| p.converged).collect::<Vec<_>>(),
                }));
            }
        }
    }
    Value::Array(rows)
}

/// Tables 2–4 in the paper's layout (the paper's three laws), ours beside the paper's, and
/// the natural frequencies.
pub fn tables_markdown(model: &VehicleModel, runs: &Runs, modes: &[Mode]) -> String {
    let mut md = String::new();
    let titles = [
        (
            Axis::Heave,
            "Table 2. Vertical acceleration of the body at the centre of gravity",
            "m/s²",
        ),
        (
            Axis::Pitch,
            "Table 3. Angular acceleration, pitch",
            "rad/s²",
        ),
        (Axis::Roll, "Table 4. Angular acceleration, roll", "rad/s²"),
    ];
    for (axis, title, unit) in titles {
        let _ = writeln!(md, "\n### {title} [{unit}]\n");
        let _ = writeln!(
            md,
            "| V [m/s] | exposure [s] | passive RMS | passive max | linear RMS | linear max | nonlinear RMS | nonlinear max | nonlinear vs passive RMS | paper passive RMS | paper controlled RMS | paper Δ RMS |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for (i, &v) in BUMP_SPEEDS_M_S.iter().enumerate() {
            let pick = |law: LawKind| runs[&(i, law)].metrics.acceleration_rms_max(axis);
            let (p, l, n) = (
                pick(LawKind::Passive),
                pick(LawKind::SkyhookLinear),
                pick(LawKind::SkyhookNonlinear),
            );
            let (chassis, wheel) = exposure_times_s(model, v);
            let paper = PAPER_TABLES[axis.index()][i];
            let _ = writeln!(
                md,
                "| {v:.0} | {chassis:.2} ({wheel:.4}) | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:+.1} % | {:.4} | {:.4} | {:+.1} % |",
                p.0,
                p.1,
                l.0,
                l.1,
                n.0,
                n.1,
                100.0 * (n.0 / p.0 - 1.0),
                paper[0],
                paper[2],
                100.0 * (paper[2] / paper[0] - 1.0)
            );
        }
    }
    let _ = writeln!(
        md,
        "\nPaper's exposure times [s]: {}",
        PAPER_EXPOSURE_S
            .iter()
            .map(|(c, w)| format!("{c:.2} ({w:.4})"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        md,
        "\n### Natural frequencies of the model linearised at static equilibrium\n"
    );
    let _ = writeln!(
        md,
        "| # | f [Hz] | dominant coordinate | energy share |\n|---|---|---|---|"
    );
    for (i, m) in modes.iter().enumerate() {
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:?} | {:.3} |",
            i + 1,
            m.frequency_hz,
            m.shape,
            m.share
        );
    }
    md
}
