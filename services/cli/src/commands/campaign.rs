//! `skyloop campaign`: loads the campaign, runs it with a progress bar
//! ([`skyloop_campaign::run_campaign`]) and writes what its report gives: campaign.json,
//! campaign.md and the figures (SVG).

use crate::args::CampaignArgs;
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use skyloop_campaign::{run_campaign, CampaignReport, CampaignSpec, Progress, RunOptions};
use skyloop_plots::{write_svg, Panel, Scale, Series};
use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

/// Runs `skyloop campaign`.
pub fn run(config: Option<&Path>, args: &CampaignArgs) -> Result<()> {
    if config.is_some() {
        bail!(
            "campaign takes its vehicles from the campaign file (vehicles: [\"embedded\", \
             \"FILE.ron\", …]), not from --config"
        );
    }
    let (spec, base_dir) = match &args.spec {
        Some(path) => (
            CampaignSpec::from_file(path)?,
            path.parent().map(Path::to_path_buf).unwrap_or_default(),
        ),
        None => (CampaignSpec::embedded(), std::env::current_dir()?),
    };
    let jobs = match args.jobs {
        Some(n) => usize::from(n),
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(spec.cell_count() as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} drives (eta {eta}) {msg}",
        )
        .context("progress bar template")?,
    );
    let started = Instant::now();
    let outcome = run_campaign(
        &spec,
        &RunOptions {
            out: args.out.clone(),
            jobs,
            base_dir,
        },
        &|p: &Progress| {
            bar.set_position(p.done as u64);
            bar.set_message(p.last.clone());
        },
    )?;
    bar.finish_and_clear();
    let elapsed_s = started.elapsed().as_secs_f64();
    let (computed, reused) = (outcome.computed, outcome.reused);
    let report = CampaignReport::new(&spec, outcome.results);
    let write = |name: &str, bytes: &[u8]| {
        let path = args.out.join(name);
        std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))
    };
    write(
        "campaign.json",
        &serde_json::to_vec_pretty(&report).context("campaign.json")?,
    )?;
    let markdown = report.markdown();
    write("campaign.md", markdown.as_bytes())?;
    let mut figures = Vec::new();
    for figure in report.figures() {
        let panels: Vec<Panel> = figure
            .panels
            .iter()
            .map(|p| Panel {
                title: p.title.clone(),
                x_label: p.x_label.clone(),
                y_label: p.y_label.clone(),
                x_scale: Scale::Linear,
                series: p
                    .series
                    .iter()
                    .map(|s| Series {
                        label: s.label.clone(),
                        x: s.x.clone(),
                        y: s.y.clone(),
                    })
                    .collect(),
            })
            .collect();
        let path = args.out.join(format!("{}.svg", figure.name));
        write_svg(&path, &figure.title, &panels, 2)?;
        figures.push(path);
    }
    if !args.quiet {
        println!("{markdown}");
    }
    eprintln!(
        "campaign: {} drives ({computed} computed, {reused} from an earlier run) in {elapsed_s:.1} s \
         on {jobs} threads; campaign.json and campaign.md in {}, figures {}",
        report.cells.len(),
        args.out.display(),
        figures
            .iter()
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
