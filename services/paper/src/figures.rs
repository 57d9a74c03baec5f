//! The SVG figures of `skyloop paper`: the steps (Figs. 8–10), the bumps, the
//! transmissibility (Figs. 11–15) of the paper's laws and, apart (`beyond-*.svg`), with
//! the hybrid law; drawn by `skyloop_plots::figures`.

use crate::plan::{Plan, Results, SweepPoints, BEYOND_COMPARISON, BUMP_SPEEDS_M_S, STEP_SCENARIOS};
use skyloop_model::metrics::Axis;
use skyloop_model::{LawKind, RunOutput};
use skyloop_plots::figures::{self, Curve};
use skyloop_plots::PlotError;
use skyloop_shared_types::config::SineCase;
use std::path::Path;

/// The SVG figures: the steps (Figs. 8–10), the bumps, the transmissibility (Figs.
/// 11–15), each of the paper's laws and, apart, with the hybrid law.
pub fn write_figures(out_dir: &Path, plan: &Plan, results: &Results) -> Result<(), PlotError> {
    let Results {
        step_runs,
        bump_runs,
        points,
        ..
    } = results;
    for (index, (name, fig)) in STEP_SCENARIOS.iter().enumerate() {
        let runs: Vec<(&str, &RunOutput)> = LawKind::PAPER
            .iter()
            .map(|l| (l.name(), step_runs[&(index, *l)].as_ref()))
            .collect();
        figures::time_response(
            &out_dir.join(format!("fig{fig:02}-{name}.svg")),
            &plan.steps[index],
            &runs,
        )?;
    }
    for (index, v) in BUMP_SPEEDS_M_S.iter().enumerate() {
        for (laws, prefix) in [
            (&LawKind::PAPER[..], "bump"),
            (&BEYOND_COMPARISON[..], "beyond-hybrid-bump"),
        ] {
            let runs: Vec<(&str, &RunOutput)> = laws
                .iter()
                .map(|l| (l.name(), bump_runs[&(index, *l)].as_ref()))
                .collect();
            figures::time_response(
                &out_dir.join(format!("{prefix}-{v:.0}m_s.svg")),
                &plan.bumps[index],
                &runs,
            )?;
        }
    }
    for case in SineCase::ALL {
        let fig = case.paper_figure();
        transmissibility_figure(
            &out_dir.join(format!("fig{fig:02}-{}.svg", case.name())),
            &format!("Fig. {fig}: transmissibility, {} excitation", case.name()),
            &LawKind::PAPER,
            &plan.freqs,
            points,
            fig,
        )?;
        transmissibility_figure(
            &out_dir.join(format!("beyond-hybrid-{}.svg", case.name())),
            &format!(
                "Beyond the paper (cf. Fig. {fig}): transmissibility with the hybrid law, {} excitation",
                case.name()
            ),
            &BEYOND_COMPARISON,
            &plan.freqs,
            points,
            fig,
        )?;
    }
    Ok(())
}

/// One transmissibility figure (z, pitch, roll) of sine case `fig` for `laws`.
fn transmissibility_figure(
    path: &Path,
    title: &str,
    laws: &[LawKind],
    freqs: &[f64],
    points: &SweepPoints,
    fig: u32,
) -> Result<(), PlotError> {
    let per_law: Vec<(LawKind, [Vec<f64>; 3])> = laws
        .iter()
        .map(|&law| {
            let db = |axis: Axis| {
                (0..freqs.len())
                    .map(|i| points[&(fig, law, i)].db[axis.index()])
                    .collect::<Vec<f64>>()
            };
            (law, Axis::ALL.map(db))
        })
        .collect();
    let curves: Vec<Curve<'_>> = per_law
        .iter()
        .map(|(law, db)| Curve {
            law: law.name(),
            freq_hz: freqs,
            db: [&db[0], &db[1], &db[2]],
        })
        .collect();
    figures::transmissibility(path, title, &curves)
}
