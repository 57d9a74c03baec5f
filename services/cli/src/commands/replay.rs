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
use skyloop_replay::{replay, LawSpec, ReplayPlan, ReplayReport, Series, SpanReplayers, TickRange};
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
        print_human(&report)?;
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
            Err(anyhow!("nothing could be replayed: {}", reasons(&report)))
        }
        (None, "incomplete") => Err(ReplayIncomplete(format!(
            "incomplete: replayed {} of {} recorded ticks (identical where replayed): {}",
            report.covered_ticks,
            report.recorded_ticks,
            reasons(&report)
        ))
        .into()),
        _ => Ok(()),
    }
}

fn reasons(r: &ReplayReport) -> String {
    let mut out: Vec<String> = r
        .uncovered
        .iter()
        .map(|u| format!("ticks {}..={}: {}", u.first_tick, u.last_tick, u.reason))
        .collect();
    out.extend(
        r.damage
            .iter()
            .map(|d| format!("{d} (what it held is lost)")),
    );
    if out.is_empty() {
        out = r.not_replayed.clone();
    }
    if out.is_empty() {
        out.push("the recording has no measurement".into());
    }
    out.join("; ")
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
    let span = match (r.first_tick, r.last_tick) {
        (Some(a), Some(b)) => format!(" ({a}..={b})"),
        _ => String::new(),
    };
    let fmt = |v: &[f64; 4]| {
        let items: Vec<String> = v.iter().map(|x| format!("{x:.3}")).collect();
        format!("[{}]", items.join(", "))
    };
    say!(
        "what-if over {} ticks{span}: {} command(s) differ from the recorded ones; mean \
         current recorded {} A, what-if {} A (right-1, right-7, left-1, left-7)",
        r.ticks,
        r.differing_commands,
        fmt(&r.mean_recorded_current_a),
        fmt(&r.mean_whatif_current_a)
    )?;
    say!(
        "wrote {} ({:.1} MB): the recording with {} and {} beside it",
        r.out.display(),
        r.bytes as f64 / 1e6,
        skyloop_replay::whatif::WHATIF_ESTIMATE,
        skyloop_replay::whatif::WHATIF_COMMAND
    )?;
    for n in &r.not_replayed {
        say!("not replayed: {n}")?;
    }
    Ok(())
}

fn print_human(r: &ReplayReport) -> Result<()> {
    match (&r.divergence, r.first_tick, r.last_tick) {
        (Some(d), _, _) => say!(
            "diverged at tick {} on {}: field {} recorded {} replayed {} (after {} identical \
             ticks)",
            d.tick,
            d.topic,
            d.field,
            d.recorded,
            d.replayed,
            r.covered_ticks.saturating_sub(1)
        )?,
        (None, Some(a), Some(b)) => {
            let what = if r.outcome == "identical" {
                "identical"
            } else {
                "identical where replayed"
            };
            say!(
                "{what} over {} ticks ({a}..={b}) of {} recorded: {} estimates and {} commands \
                 compared bit for bit, {} law swap(s) and {} timing fault(s) re-enacted",
                r.covered_ticks,
                r.recorded_ticks,
                r.estimates_compared,
                r.commands_compared,
                r.swaps,
                r.timing_faults
            )?
        }
        _ => say!("nothing replayed")?,
    }
    let asked_from = r.requested_ticks.map(|(a, _)| a);
    if r.spans.len() > 1
        || r.spans
            .first()
            .is_some_and(|s| s.start != "tick 0" || Some(s.first_tick) != asked_from)
    {
        for s in &r.spans {
            say!(
                "  from {}: ticks {}..={} ({} replayed)",
                s.start,
                s.first_tick,
                s.last_tick,
                s.ticks
            )?;
        }
    }
    for d in &r.damage {
        say!("damaged: {d}; what it held is lost")?;
    }
    if let Some(later) = &r.started_later {
        say!("note: {later}")?;
    }
    for u in &r.uncovered {
        say!(
            "not replayed: ticks {}..={} ({} recorded): {}",
            u.first_tick,
            u.last_tick,
            u.recorded_ticks,
            u.reason
        )?;
    }
    let counter = r
        .plant_misses_counter
        .map_or(String::new(), |c| format!(" (the plant's counter: {c})"));
    say!("recorded misses: {}{counter}", r.recorded_misses)?;
    for n in &r.not_replayed {
        say!("note: {n}")?;
    }
    for b in &r.other_builds {
        say!("note: law from another build: {b}")?;
    }
    Ok(())
}
