//! `skyloop replay`: parses the arguments, calls the replay library (skyloop-replay) and
//! prints its report. Exit status: 0 every recorded tick asked for was replayed and is
//! identical; 1 a divergence, or nothing could be replayed; 3 what was replayed is
//! identical but some recorded ticks could not be replayed ([`ReplayIncomplete`]: the
//! report says which and why).

use crate::output::{print_document, say};
use crate::progress::RunProgress;
use crate::recording_args::ReplayArgs;
use anyhow::{anyhow, Context, Result};
use skyloop_replay::whatif::{whatif, whatif_path, WhatIf};
use skyloop_replay::{replay, LawSpec, ReplayPlan, Series, SpanReplayers, TickRange};
use std::path::{Path, PathBuf};

/// A replay that matched where it ran but did not cover every recorded tick asked for
/// (exit status 3).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ReplayIncomplete(pub String);

fn exe_dir() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot find this executable")?;
    Ok(exe.parent().unwrap_or(Path::new(".")).to_path_buf())
}

/// Runs `skyloop replay`.
pub fn run(args: &ReplayArgs) -> Result<()> {
    if let (Some(a), Some(b)) = (args.from, args.to) {
        if b < a {
            return Err(crate::exit::UsageError(format!("--to {b} is before --from {a}")).into());
        }
    }
    let series = Series::open(&args.files)?;
    let plan = ReplayPlan::scan(&series)?;
    let mut replayers = SpanReplayers::new(&plan, exe_dir()?);
    if args.law.is_some() || args.observer.is_some() {
        return run_whatif(args, &series, &plan, &mut replayers);
    }
    let tick = |s: Option<f64>| s.map(|s| plan.tick_at(s)).transpose();
    let range = TickRange {
        from: tick(args.from)?,
        to: tick(args.to)?,
    };
    let mut bar: Option<RunProgress> = None;
    let report = replay(
        &series,
        &plan,
        range,
        &mut |span, keyframes| replayers.make(span, keyframes),
        &mut |done, total| {
            bar.get_or_insert_with(|| RunProgress::new(total, "replay"))
                .tick(done)
        },
    )?;
    drop(bar);
    if args.json {
        print_document(&serde_json::to_value(&report)?)?;
    } else {
        for line in report.human_lines() {
            say!("{line}")?;
        }
    }
    match (&report.divergence, report.outcome.as_str()) {
        (Some(d), _) => Err(anyhow!(
            "diverged at tick {} on {}: {} recorded {} replayed {}",
            d.tick,
            d.topic,
            d.field,
            d.recorded,
            d.replayed
        )),
        (None, "nothing-replayable") => {
            Err(anyhow!("nothing could be replayed: {}", report.reasons()))
        }
        (None, "incomplete") => Err(ReplayIncomplete(format!(
            "incomplete: replayed {} of {} recorded ticks (identical where replayed): {}",
            report.covered_ticks,
            report.recorded_ticks,
            report.reasons()
        ))
        .into()),
        _ => Ok(()),
    }
}

fn run_whatif(
    args: &ReplayArgs,
    series: &Series,
    plan: &ReplayPlan,
    replayers: &mut SpanReplayers<'_>,
) -> Result<()> {
    if args.from.is_some() || args.to.is_some() {
        return Err(crate::exit::UsageError(
            "--from/--to are not used by a what-if replay (--law/--observer): it replays \
             the whole recording"
                .into(),
        )
        .into());
    }
    let law = match &args.law {
        None => None,
        Some(name) => {
            let (params_ron, params_origin) = match &args.law_params {
                None => (String::new(), String::new()),
                Some(p) => (
                    std::fs::read_to_string(p)
                        .with_context(|| format!("cannot read --law-params {}", p.display()))?,
                    p.display().to_string(),
                ),
            };
            Some(LawSpec {
                name: name.clone(),
                sha256: None,
                params_ron,
                params_origin,
            })
        }
    };
    replayers.law = law.clone();
    replayers.observer = args.observer;
    let first = plan
        .files
        .first()
        .cloned()
        .unwrap_or_else(|| args.files[0].clone());
    let what = WhatIf {
        law,
        observer: args.observer,
        out: args.out.clone().unwrap_or_else(|| whatif_path(&first)),
    };
    let mut bar: Option<RunProgress> = None;
    let r = whatif(
        series,
        plan,
        &what,
        &mut |span, keyframes| replayers.make(span, keyframes),
        &mut |done, total| {
            bar.get_or_insert_with(|| RunProgress::new(total, "what-if"))
                .tick(done)
        },
    )?;
    drop(bar);
    for line in r.human_lines() {
        say!("{line}")?;
    }
    Ok(())
}
