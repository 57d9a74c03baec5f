//! `skyloop replay`: runs the observer and the controller in process on a recording's
//! Measurements ([`engine`]), with the recorded law swaps at their recorded ticks and the
//! recorded timing faults re-enacted, and compares every replayed Estimate and Command
//! with the recorded one, bit for bit ([`compare`]). The plant's side — which commands
//! it missed, held or replaced by the safe current — is in the recorded Measurements
//! themselves (the currents they carry), so it needs no replaying.
//!
//! A replay needs every measurement from tick 0: the observer is a filter, and its state
//! after a missing measurement is unknown. It replays up to the first tick it cannot and
//! names what it left: ticks before the recording started, gaps, a restarted service, a
//! damaged end of file. `--law` / `--observer` replay what another law or observer would
//! have done on the same measurements, and write it beside the recorded channels in a
//! new recording ([`whatif`]).

pub mod compare;
pub mod engine;
mod load;
mod whatif;

use crate::output::{print_document, say};
use crate::progress::RunProgress;
use crate::recording_args::ReplayArgs;
use anyhow::{anyhow, Context, Result};
use compare::{first_difference, FieldDifference};
use engine::Replayer;
use load::Recorded;
use serde::Serialize;
use skyloop_recording::{read_recording, Recordable};
use std::path::Path;

/// The first replayed message that differs from the recorded one.
#[derive(Debug, Clone, Serialize)]
pub struct Divergence {
    /// Its tick.
    pub tick: u64,
    /// `/estimate` or `/command`.
    pub topic: String,
    /// The field, its recorded and its replayed value.
    pub field: String,
    /// Recorded value.
    pub recorded: String,
    /// Replayed value.
    pub replayed: String,
}

/// What a replay found.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    /// The recording.
    pub file: String,
    /// `identical`, `diverged` or `nothing-replayable`.
    pub outcome: String,
    /// Ticks replayed (each through the observer and the controller).
    pub ticks: u64,
    /// First and last tick replayed.
    pub first_tick: Option<u64>,
    /// Last tick replayed.
    pub last_tick: Option<u64>,
    /// Estimates compared with recorded ones.
    pub estimates_compared: u64,
    /// Commands compared with recorded ones.
    pub commands_compared: u64,
    /// Law swaps re-enacted at their recorded ticks.
    pub swaps: u64,
    /// Recorded timing faults re-enacted.
    pub timing_faults: u64,
    /// Ticks the plant missed its command, from the recorded Truth (`TickStatus`).
    pub recorded_misses: u64,
    /// The plant's own count at the last recorded Truth (run.json's `misses`).
    pub plant_misses_counter: Option<u64>,
    /// The first difference, if any.
    pub divergence: Option<Divergence>,
    /// What could not be replayed or compared, and why.
    pub not_replayed: Vec<String>,
    /// Laws created from another build than the recorded one (name: recorded → found).
    pub other_builds: Vec<String>,
}

/// Runs `skyloop replay`; exit 1 (an error) on a divergence.
pub fn run(args: &ReplayArgs) -> Result<()> {
    let rec = read_recording(&args.file)?;
    let loaded = Recorded::from_recording(&rec)?;
    if args.law.is_some() || args.observer.is_some() {
        return whatif::run(args, &rec, &loaded);
    }
    let report = replay(&args.file, &loaded)?;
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
        (None, "nothing-replayable") => Err(anyhow!(
            "nothing could be replayed: {}",
            report.not_replayed.join("; ")
        )),
        _ => Ok(()),
    }
}

/// Replays `loaded` (from `file`) and compares.
pub fn replay(file: &Path, loaded: &Recorded) -> Result<ReplayReport> {
    let mut report = ReplayReport {
        file: file.display().to_string(),
        outcome: "identical".into(),
        ticks: 0,
        first_tick: None,
        last_tick: None,
        estimates_compared: 0,
        commands_compared: 0,
        swaps: 0,
        timing_faults: 0,
        recorded_misses: loaded.recorded_misses,
        plant_misses_counter: loaded.plant_misses_counter,
        divergence: None,
        not_replayed: loaded.not_replayable.clone(),
        other_builds: Vec::new(),
    };
    let Some(span) = loaded.span else {
        report.outcome = "nothing-replayable".into();
        return Ok(report);
    };
    let exe = std::env::current_exe().context("cannot find this executable")?;
    let exe_dir = exe.parent().unwrap_or(Path::new("."));
    let setup = loaded.setup()?;
    let mut replayer = Replayer::new(&setup, exe_dir, None, None)?;
    let mut progress = RunProgress::new(span.1 - span.0 + 1, "replay");
    for tick in span.0..=span.1 {
        progress.tick(tick - span.0);
        let (swaps, forced) = loaded.enact_at(&mut replayer, tick)?;
        report.swaps += swaps;
        report.timing_faults += u64::from(forced.is_some());
        let m = &loaded.measurements[&tick];
        let (estimate, command) = replayer.step(m, forced);
        report.ticks += 1;
        report.first_tick.get_or_insert(tick);
        report.last_tick = Some(tick);
        if let Some(recorded) = loaded.estimates.get(&tick) {
            report.estimates_compared += 1;
            if let Some(d) = differ(recorded, &estimate)? {
                report.divergence = Some(divergence(tick, "/estimate", d));
                break;
            }
        }
        if let Some(recorded) = loaded.commands.get(&tick) {
            report.commands_compared += 1;
            if let Some(d) = differ(recorded, &command)? {
                report.divergence = Some(divergence(tick, "/command", d));
                break;
            }
        }
    }
    report.other_builds = replayer
        .other_builds
        .iter()
        .map(|(name, rec, found)| format!("{name}: recorded {rec}, found {found}"))
        .collect();
    if report.divergence.is_some() {
        report.outcome = "diverged".into();
    }
    Ok(report)
}

fn differ<M: Recordable>(recorded: &M, replayed: &M) -> Result<Option<FieldDifference>> {
    let a = serde_json::to_value(recorded.to_record())?;
    let b = serde_json::to_value(replayed.to_record())?;
    Ok(first_difference(&a, &b))
}

fn divergence(tick: u64, topic: &str, d: FieldDifference) -> Divergence {
    Divergence {
        tick,
        topic: topic.into(),
        field: d.field,
        recorded: d.recorded,
        replayed: d.replayed,
    }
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
            r.ticks - 1
        )?,
        (None, Some(a), Some(b)) => say!(
            "identical over {} ticks ({a}..={b}): {} estimates and {} commands compared bit \
             for bit, {} law swap(s) and {} timing fault(s) re-enacted",
            r.ticks,
            r.estimates_compared,
            r.commands_compared,
            r.swaps,
            r.timing_faults
        )?,
        _ => say!("nothing replayed")?,
    }
    let counter = r
        .plant_misses_counter
        .map_or(String::new(), |c| format!(" (the plant's counter: {c})"));
    say!("recorded misses: {}{counter}", r.recorded_misses)?;
    for n in &r.not_replayed {
        say!("not replayed: {n}")?;
    }
    for b in &r.other_builds {
        say!("note: law from another build: {b}")?;
    }
    Ok(())
}
