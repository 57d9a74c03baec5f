//! The paper's experiments for its three laws — the steps of Figs. 8–10, the bump of
//! Tables 2–4 at 12–16 m/s, the transmissibility sweeps of Figs. 11–15 — plus the
//! model's natural frequencies: what `skyloop paper` computes and writes (`paper.json`'s
//! content, `tables.md`, SVG figures).
//!
//! Beyond the paper, and kept apart from its tables and figures: the hybrid
//! skyhook–groundhook law on the same bump and sine sweeps, compared with passive and the
//! nonlinear skyhook, plus the transmissibility of the damped road wheels near the wheel
//! hop (`beyond_the_paper` in `paper.json`, `beyond-the-paper.md`, `beyond-*.svg`).
//!
//! [`run`] plans the independent simulations, runs them on a number of threads
//! (reporting each finished one to a [`Progress`] callback) and returns a [`Paper`]:
//! the JSON document's body, the two Markdown reports, and [`Paper::write_files`] for
//! the Markdown and the figures. The job is split by what each part does: `plan` (the
//! experiments and their jobs), `parallel` (the thread pool), `tables` (the paper's rows
//! and tables), `beyond` (the part beyond the paper), `figures` (the SVGs); the physics
//! is the model's (`skyloop_model::sweep`, `skyloop_model::metrics`).

mod beyond;
mod error;
mod figures;
mod parallel;
mod plan;
mod run;
mod tables;

pub use error::PaperError;
pub use run::{run, Paper, PaperOptions, Progress};
