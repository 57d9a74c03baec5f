//! `skyloop record`: the flight recorder's command line. It parses the options into
//! [`skyloop_recorder::RecorderOptions`], pins the process if asked, and runs a
//! [`skyloop_recorder::Recorder`] until SIGINT/SIGTERM, `--duration` or a failure of its
//! writer; the recording itself (taps, gaps, segments cut by ticks, the lock, the budget)
//! is the library's (services/recorder). Under systemd it notifies `READY=1` once
//! subscribed, `WATCHDOG=1` while the recorder's writer turns and `STATUS=` with what it
//! recorded. Bad options — an existing or unwritable `--out`, a recording another
//! recorder holds, `--keep` without splitting, an unknown `--topics` name — are usage
//! errors (exit status 2).

use crate::exit::UsageError;
use crate::recording_args::RecordArgs;
use anyhow::{anyhow, Context, Result};
use skyloop_recorder::{
    Recorder, RecorderError, RecorderOptions, SegmentPolicy, StopCause, TopicSelection,
};
use skyloop_runtime::notify::Supervision;
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::config::{embedded, LoopConfig};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// How often the command looks at the signal flag, the clock and the writer.
const TURN: Duration = Duration::from_millis(50);

/// A recorder's error as the CLI reports it: a usage error (exit 2) or a failure.
pub fn cli_error(e: RecorderError) -> anyhow::Error {
    if e.is_usage() {
        UsageError(e.to_string()).into()
    } else {
        e.into()
    }
}

/// The recorder's options from the command line (checked: [`SegmentPolicy::check`] and
/// `--topics`), and a note when `--split-every` was rounded up to keyframe ticks.
pub fn options(
    args: &RecordArgs,
    instance: String,
    loop_config: &LoopConfig,
) -> Result<(RecorderOptions, Option<String>)> {
    let keyframe_every_ticks = args
        .keyframe_every_ticks
        .unwrap_or_else(|| loop_config.keyframe_every_ticks(1.0 / skyloop_recorder::TICKS_PER_S));
    let split = args
        .split_every
        .map(|s| SegmentPolicy::split_every_s(s, keyframe_every_ticks));
    let note = split
        .filter(|(asked, used)| asked != used)
        .map(|(asked, used)| {
            format!(
                "--split-every {} s is {asked} ticks, not a multiple of the keyframe period \
             ({keyframe_every_ticks} ticks): segments are cut every {used} ticks ({} s)",
                args.split_every.unwrap_or_default(),
                used as f64 / 1000.0
            )
        });
    let segments = SegmentPolicy::from_units(
        args.out.clone(),
        keyframe_every_ticks,
        args.max_size,
        args.split_every,
        args.keep,
    );
    segments.check(args.overwrite).map_err(cli_error)?;
    let topics = TopicSelection::parse(&args.topics).map_err(cli_error)?;
    let mut metadata = BTreeMap::new();
    metadata.insert(
        "git_revision".into(),
        option_env!("SKYLOOP_GIT_REVISION")
            .unwrap_or("unknown")
            .into(),
    );
    metadata.insert(
        "command_line".into(),
        std::env::args().collect::<Vec<_>>().join(" "),
    );
    if let Some(d) = args.duration {
        metadata.insert("duration_s".into(), d.to_string());
    }
    let options = RecorderOptions {
        instance,
        segments,
        topics,
        overwrite: args.overwrite,
        metadata,
        writer: skyloop_recording::WriterOptions {
            encoding: args.encoding,
            ..skyloop_recording::WriterOptions::default()
        },
    };
    Ok((options, note))
}

/// Runs the recorder until a signal, `--duration` or a failure.
pub fn run(args: &RecordArgs) -> Result<()> {
    let loop_config = embedded::loop_or_file(args.loop_config.as_deref())?;
    let instance = args
        .instance
        .clone()
        .unwrap_or_else(|| loop_config.instance.clone());
    let (options, note) = options(args, instance.clone(), &loop_config)?;
    if let Some(cpu) = args.cpu {
        let ids = core_affinity::get_core_ids().unwrap_or_default();
        let id = ids
            .into_iter()
            .find(|c| c.id == cpu)
            .ok_or_else(|| UsageError(format!("--cpu {cpu}: no such CPU")))?;
        if !core_affinity::set_for_current(id) {
            return Err(anyhow!("--cpu {cpu}: the OS refused to pin the recorder"));
        }
    }
    skyloop_runtime::logging::init("skyloop-recorder");
    if let Some(note) = note {
        tracing::info!("{note}");
    }
    let shutdown = Shutdown::install().context("cannot install the signal handlers")?;
    let started = Instant::now();
    let recorder = Recorder::start(options).map_err(cli_error)?;
    if let Some(path) = &args.ready_file {
        std::fs::write(path, format!("{}\n", std::process::id()))
            .with_context(|| format!("cannot write --ready-file {}", path.display()))?;
    }
    let supervision = Supervision::start(recorder.status_source())?;
    supervision.ready();
    tracing::info!(%instance, out = %args.out.display(), topics = %args.topics, "recording");
    if let Some(last) = recorder.earlier_segments().last() {
        tracing::info!(
            earlier = recorder.earlier_segments().len(),
            last = %last.display(),
            "going on after the earlier segments beside --out (counted in --keep)"
        );
    }
    let deadline = args.duration.map(Duration::from_secs_f64);
    let mut turns = recorder.writer_turns();
    let cause = loop {
        // The watchdog's heartbeat: only while the writer turns.
        let now = recorder.writer_turns();
        if now != turns {
            supervision.heartbeat().beat();
            turns = now;
        }
        if shutdown.requested() || recorder.writer_ended() {
            break StopCause::Requested;
        }
        if deadline.is_some_and(|d| started.elapsed() >= d) {
            break StopCause::Duration;
        }
        std::thread::sleep(TURN);
    };
    supervision.stopping();
    let summary = recorder.stop(cause);
    supervision.stop();
    if let Some(path) = &args.summary {
        skyloop_runtime::results::write_json(path, &summary)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(failure) = &summary.failure {
        return Err(anyhow!("{failure}"));
    }
    let report = &summary.sink;
    let missing: u64 = report.topics.values().map(|t| t.missing_ticks).sum();
    crate::output::say!(
        "recorded {} messages into {} file(s), {:.1} MB; {} gap record(s), {missing} missing \
         tick(s); CPU {:.1} %",
        report.topics.values().map(|t| t.recorded).sum::<u64>(),
        report.files.len(),
        report.bytes as f64 / 1e6,
        report.gaps,
        100.0 * summary.cpu_ratio
    )?;
    Ok(())
}
