//! `skyloop paper`: reproduces the paper's experiments for its three laws — the steps of
//! Figs. 8–10, the bump of Tables 2–4 at 12–16 m/s, the transmissibility sweeps of Figs.
//! 11–15 — plus the model's natural frequencies. Runs the independent simulations on all
//! cores with a progress bar and writes `paper.json`, `tables.md` and SVG figures.
//!
//! Beyond the paper, and kept apart from its tables and figures: the hybrid
//! skyhook–groundhook law on the same bump and sine sweeps, compared with passive and the
//! nonlinear skyhook, plus the transmissibility of the damped road wheels near the wheel
//! hop (`beyond_the_paper` in `paper.json`, `beyond-the-paper.md`, `beyond-*.svg`).

//! The job is split by what each part does: [`plan`] (the experiments and their jobs),
//! [`parallel`] (the thread pool), [`tables`] (the paper's rows and tables), [`beyond`]
//! (the part beyond the paper); the physics is the model's (`skyloop_model::sweep`,
//! `skyloop_model::metrics`). This file runs them and writes the files.

mod beyond;
mod parallel;
mod plan;
mod tables;

use super::figures::{self, Curve};
use crate::args::PaperArgs;
use crate::output::{ensure_dir, say, say_raw, write_atomically, write_json};
use anyhow::Result;
use plan::{Plan, Results, SweepPoints, BEYOND_COMPARISON, BUMP_SPEEDS_M_S, STEP_SCENARIOS};
use serde_json::json;
use skyloop_model::metrics::Axis;
use skyloop_model::modes::natural_modes;
use skyloop_model::{LawKind, RunOutput, VehicleModel};
use skyloop_shared_types::config::SineCase;
use std::time::Instant;

/// Runs `skyloop paper`.
pub fn run(model: &VehicleModel, args: &PaperArgs) -> Result<()> {
    let started = Instant::now();
    ensure_dir(&args.out)?;
    // The paper's roads on this vehicle (`--config`): none may lift a wheel off.
    let plan = Plan::new(model, args.frequencies)?;
    let workers = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let results =
        parallel::run_parallel(&plan.jobs, workers, args.quiet, |job| plan.run(model, job))?;
    let results = plan.gather(results);
    let Results {
        step_runs,
        bump_runs,
        points,
        wheel_hop,
    } = &results;
    let (steps, bumps, sine, freqs) = (&plan.steps, &plan.bumps, &plan.sine, &plan.freqs);

    let modes = natural_modes(model);
    let paper_json = json!({
        "generator": format!("skyloop {} paper", env!("CARGO_PKG_VERSION")),
        "modes_hz": modes.iter().map(|m| m.frequency_hz).collect::<Vec<_>>(),
        "modes": modes,
        "bump": tables::bump_json(model, bumps, bump_runs, &LawKind::PAPER),
        "steps": tables::steps_json(steps, step_runs),
        "transmissibility": tables::transmissibility_json(freqs, points, sine, &LawKind::PAPER),
        "beyond_the_paper": beyond::beyond_json(model, bumps, bump_runs, freqs, points, sine, wheel_hop),
    });
    write_json(&args.out.join("paper.json"), &paper_json)?;
    let tables_md = tables::tables_markdown(model, bump_runs, &modes);
    write_atomically(&args.out.join("tables.md"), tables_md.as_bytes())?;
    let beyond_md = beyond::beyond_markdown(model, bump_runs, freqs, points, wheel_hop);
    write_atomically(&args.out.join("beyond-the-paper.md"), beyond_md.as_bytes())?;
    write_figures(args, &plan, &results)?;

    let unconverged = points.values().filter(|p| !p.converged).count();
    say!(
        "paper: {} simulations on {workers} threads in {:.1} s; wrote {}",
        plan.jobs.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    )?;
    if unconverged > 0 {
        say!("note: {unconverged} of {} transmissibility points reached the time limit before steady state (their last window is reported; see `converged` in paper.json)", points.len())?;
    }
    say_raw!("{tables_md}")?;
    say_raw!("{beyond_md}")?;
    Ok(())
}

/// The SVG figures: the steps (Figs. 8–10), the bumps, the transmissibility (Figs.
/// 11–15), each of the paper's laws and, apart, with the hybrid law.
fn write_figures(args: &PaperArgs, plan: &Plan, results: &Results) -> Result<()> {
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
            &args.out.join(format!("fig{fig:02}-{name}.svg")),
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
                &args.out.join(format!("{prefix}-{v:.0}m_s.svg")),
                &plan.bumps[index],
                &runs,
            )?;
        }
    }
    for case in SineCase::ALL {
        let fig = case.paper_figure();
        transmissibility_figure(
            &args.out.join(format!("fig{fig:02}-{}.svg", case.name())),
            &format!("Fig. {fig}: transmissibility, {} excitation", case.name()),
            &LawKind::PAPER,
            &plan.freqs,
            points,
            fig,
        )?;
        transmissibility_figure(
            &args.out.join(format!("beyond-hybrid-{}.svg", case.name())),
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
    path: &std::path::Path,
    title: &str,
    laws: &[LawKind],
    freqs: &[f64],
    points: &SweepPoints,
    fig: u32,
) -> Result<()> {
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
