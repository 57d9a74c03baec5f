//! `skyloop paper`: reproduces the paper's experiments ([`skyloop_paper`]) on all cores
//! with a progress bar and writes `paper.json`, `tables.md`, `beyond-the-paper.md` and
//! the SVG figures, then prints the tables.

use crate::args::PaperArgs;
use crate::output::{ensure_dir, say, say_raw, write_json};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use skyloop_model::VehicleModel;
use skyloop_paper::{PaperOptions, Progress};
use std::time::Instant;

/// Runs `skyloop paper`.
pub fn run(model: &VehicleModel, args: &PaperArgs) -> Result<()> {
    let started = Instant::now();
    ensure_dir(&args.out)?;
    let workers = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} simulations (eta {eta})",
        )
        .context("progress bar template")?,
    );
    let options = PaperOptions {
        workers,
        frequencies: args.frequencies,
    };
    let generator = format!("skyloop {} paper", env!("CARGO_PKG_VERSION"));
    let paper = skyloop_paper::run(model, &options, &generator, &|p: Progress| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
    });
    bar.finish_and_clear();
    let paper = paper?;
    write_json(&args.out.join("paper.json"), &paper.json)?;
    paper.write_files(&args.out)?;

    let unconverged = paper.unconverged_points();
    say!(
        "paper: {} simulations on {workers} threads in {:.1} s; wrote {}",
        paper.simulations(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    )?;
    if unconverged > 0 {
        say!("note: {unconverged} of {} transmissibility points reached the time limit before steady state (their last window is reported; see `converged` in paper.json)", paper.sweep_points())?;
    }
    say_raw!("{}", paper.tables_markdown)?;
    say_raw!("{}", paper.beyond_markdown)?;
    Ok(())
}
