//! [`run`]: the plan's simulations on the worker threads, then what they give — the body
//! of `paper.json`, `tables.md` and `beyond-the-paper.md` — held in a [`Paper`] that
//! writes its files.

use crate::error::PaperError;
use crate::plan::{Plan, Results};
use crate::{beyond, figures, parallel, tables};
use serde_json::{json, Value};
use skyloop_model::modes::natural_modes;
use skyloop_model::{LawKind, VehicleModel};
use skyloop_runtime::results::write_atomically;
use std::path::Path;

/// How to run the paper's experiments.
#[derive(Debug, Clone)]
pub struct PaperOptions {
    /// Worker threads (at least 1).
    pub workers: usize,
    /// Frequencies per transmissibility curve (the CLI allows 2–1000); `None`: the
    /// embedded sine scenario's sweep count.
    pub frequencies: Option<u32>,
}

/// How far the simulations are: `done` of `total` finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Simulations finished.
    pub done: usize,
    /// Simulations planned.
    pub total: usize,
}

/// The results of the paper's experiments on one vehicle.
pub struct Paper {
    /// The scenarios, frequencies and jobs that were run.
    plan: Plan,
    /// What the jobs gave, by experiment.
    results: Results,
    /// The body of `paper.json` (without its `schema_version`, which the writer of the
    /// document adds): modes, bump, steps, transmissibility, `beyond_the_paper`.
    pub json: Value,
    /// `tables.md`: Tables 2–4 in the paper's layout, ours beside the paper's numbers,
    /// and the natural frequencies.
    pub tables_markdown: String,
    /// `beyond-the-paper.md`: the hybrid law beside passive and the nonlinear skyhook,
    /// and the wheel-hop sweep.
    pub beyond_markdown: String,
}

/// Runs the paper's experiments on `model` (the paper's roads on this vehicle: none may
/// lift a wheel off, else [`PaperError::Config`]); `progress` hears of every finished
/// simulation. `generator` names the program in `paper.json` (e.g. `skyloop 0.1.0
/// paper`).
pub fn run(
    model: &VehicleModel,
    options: &PaperOptions,
    generator: &str,
    progress: &dyn Fn(Progress),
) -> Result<Paper, PaperError> {
    let plan = Plan::new(model, options.frequencies)?;
    let results = parallel::run_parallel(&plan.jobs, options.workers, progress, |job| {
        plan.run(model, job)
    })?;
    let results = plan.gather(results);
    let Results {
        step_runs,
        bump_runs,
        points,
        wheel_hop,
    } = &results;
    let (steps, bumps, sine, freqs) = (&plan.steps, &plan.bumps, &plan.sine, &plan.freqs);

    let modes = natural_modes(model);
    let json = json!({
        "generator": generator,
        "modes_hz": modes.iter().map(|m| m.frequency_hz).collect::<Vec<_>>(),
        "modes": modes,
        "bump": tables::bump_json(model, bumps, bump_runs, &LawKind::PAPER),
        "steps": tables::steps_json(steps, step_runs),
        "transmissibility": tables::transmissibility_json(freqs, points, sine, &LawKind::PAPER),
        "beyond_the_paper": beyond::beyond_json(model, bumps, bump_runs, freqs, points, sine, wheel_hop),
    });
    let tables_markdown = tables::tables_markdown(model, bump_runs, &modes);
    let beyond_markdown = beyond::beyond_markdown(model, bump_runs, freqs, points, wheel_hop);
    Ok(Paper {
        plan,
        results,
        json,
        tables_markdown,
        beyond_markdown,
    })
}

impl Paper {
    /// Number of simulations that were run.
    pub fn simulations(&self) -> usize {
        self.plan.jobs.len()
    }

    /// Number of points of the paper's and the hybrid law's sine sweeps.
    pub fn sweep_points(&self) -> usize {
        self.results.points.len()
    }

    /// Those of [`Paper::sweep_points`] that reached the time limit before steady state
    /// (their last window is reported; `converged` in `paper.json`).
    pub fn unconverged_points(&self) -> usize {
        self.results
            .points
            .values()
            .filter(|p| !p.converged)
            .count()
    }

    /// Writes `tables.md`, `beyond-the-paper.md` and the SVG figures into `out_dir` (which
    /// must exist), each atomically.
    pub fn write_files(&self, out_dir: &Path) -> Result<(), PaperError> {
        write_atomically(&out_dir.join("tables.md"), self.tables_markdown.as_bytes())?;
        write_atomically(
            &out_dir.join("beyond-the-paper.md"),
            self.beyond_markdown.as_bytes(),
        )?;
        figures::write_figures(out_dir, &self.plan, &self.results)?;
        Ok(())
    }
}
