//! `skyloop record`: the flight recorder. A separate, ordinary process (SCHED_OTHER, on
//! no particular core) that subscribes to every topic of an instance — Measurement,
//! Truth, Estimate, Command and the services' events — and writes an MCAP recording:
//! one channel per topic, JSON messages with a JSON Schema each, `log_time` the receive
//! time, `publish_time` the message's publish stamp, `sequence` its tick; metadata with
//! the recorder's host and build and every service's start event (its configuration).
//!
//! Two threads: the reader ([`taps`]) only copies messages out of shared memory; the
//! writer (here) encodes, compresses, notes gaps ([`gaps`]) and rotates segments
//! ([`segments`]). The loop never waits for either: a recorder that falls behind loses
//! samples, counts them and writes gap records. Under systemd it notifies `READY=1` once
//! subscribed, `WATCHDOG=1` while its writer turns and `STATUS=` with what it recorded.

pub mod gaps;
pub mod segments;
pub mod sink;
pub mod taps;

use crate::recording_args::RecordArgs;
use anyhow::{anyhow, Context, Result};
use segments::{SegmentPolicy, Segments};
use serde::Serialize;
use sink::{Sink, SinkReport};
use skyloop_runtime::notify::Supervision;
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::config::embedded;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};
use taps::{Behind, QUEUE_CAPACITY};

/// How often the writer looks at the clock, the stop flag and the segment's age.
const TURN: Duration = Duration::from_millis(100);

/// The recorder's summary (`--summary`).
#[derive(Debug, Serialize)]
pub struct RecordSummary {
    /// `schema_version` of the document.
    pub schema_version: u32,
    /// The instance recorded.
    pub instance: String,
    /// `stopped` (a signal), `duration` (`--duration` reached) or `failed`.
    pub outcome: String,
    /// Wall time recorded, s.
    pub wall_s: f64,
    /// CPU time of the recorder (user + system, both threads), s.
    pub cpu_s: f64,
    /// `cpu_s / wall_s`.
    pub cpu_ratio: f64,
    /// What was written.
    #[serde(flatten)]
    pub sink: SinkReport,
}

/// Runs the recorder until a signal or `--duration`.
pub fn run(args: &RecordArgs) -> Result<()> {
    let instance = match &args.instance {
        Some(i) => i.clone(),
        None => embedded::loop_or_file(args.loop_config.as_deref())?.instance,
    };
    let mb = |v: Option<f64>| v.map(|mb| (mb * 1e6) as u64);
    let segments = Segments::new(SegmentPolicy {
        out: args.out.clone(),
        max_bytes: mb(args.max_size),
        split_every: args.split_every.map(Duration::from_secs_f64),
        keep_bytes: mb(args.keep),
    })?;
    if let Some(cpu) = args.cpu {
        let ids = core_affinity::get_core_ids().unwrap_or_default();
        let id = ids
            .into_iter()
            .find(|c| c.id == cpu)
            .ok_or_else(|| anyhow!("--cpu {cpu}: no such CPU"))?;
        if !core_affinity::set_for_current(id) {
            return Err(anyhow!("--cpu {cpu}: the OS refused to pin the recorder"));
        }
    }
    skyloop_runtime::logging::init("skyloop-recorder");
    let shutdown = Shutdown::install().context("cannot install the signal handlers")?;
    let started = Instant::now();
    let cpu_start = cpu_time_s();

    let (queue_tx, queue_rx) = mpsc::sync_channel(QUEUE_CAPACITY);
    let behind = Arc::new(Behind::default());
    let (ready_tx, ready_rx) = mpsc::channel();
    let reader_stop = Shutdown::never();
    let reader = {
        let (instance, behind, stop) = (instance.clone(), Arc::clone(&behind), reader_stop.clone());
        std::thread::Builder::new()
            .name("recorder-read".into())
            .spawn(move || taps::run(&instance, queue_tx, behind, stop, ready_tx))
            .context("cannot start the recorder's reader thread")?
    };
    match ready_rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(anyhow!("cannot subscribe to instance `{instance}`: {e}")),
        Err(_) => {
            return Err(anyhow!(
                "the recorder's reader thread died while subscribing"
            ))
        }
    }

    if let Some(path) = &args.ready_file {
        std::fs::write(path, format!("{}\n", std::process::id()))
            .with_context(|| format!("cannot write --ready-file {}", path.display()))?;
    }
    let recorded = Arc::new(AtomicU64::new(0));
    let segment = Arc::new(AtomicU32::new(0));
    let supervision = {
        let (recorded, segment) = (Arc::clone(&recorded), Arc::clone(&segment));
        let (out, splits) = (args.out.clone(), segments.splits());
        Supervision::start(move || {
            // The file being written: the segment's, when the recording is split.
            let index = segment.load(Ordering::Relaxed);
            let file = if splits && index > 0 {
                segments::segment_path(&out, index)
            } else {
                out.clone()
            };
            format!(
                "recording {}: {} messages",
                file.display(),
                recorded.load(Ordering::Relaxed)
            )
        })?
    };
    supervision.ready();
    tracing::info!(%instance, out = %args.out.display(), "recording");
    if let Some(last) = segments.earlier().last() {
        tracing::info!(
            earlier = segments.earlier().len(),
            last = %last.display(),
            "going on after the earlier segments beside --out (counted in --keep)"
        );
    }

    let mut sink =
        Sink::new(segments, base_metadata(&instance, args), segment).with_encoding(args.encoding);
    let deadline = args.duration.map(Duration::from_secs_f64);
    let mut outcome = "stopped";
    let mut failure = None;
    let mut reader_done = false;
    loop {
        supervision.heartbeat().beat();
        let due = deadline.is_some_and(|d| started.elapsed() >= d);
        if (shutdown.requested() || due) && !reader_done {
            if due && !shutdown.requested() {
                outcome = "duration";
            }
            // The reader drains once more, then ends and closes the queue.
            reader_stop.request();
            reader_done = true;
        }
        match queue_rx.recv_timeout(TURN) {
            Ok(tapped) => {
                if let Err(e) = sink.take(tapped, &behind) {
                    failure = Some(e);
                    break;
                }
                recorded.fetch_add(1, Ordering::Relaxed);
                // Take whatever else is waiting before looking at the clock again.
                while let Ok(t) = queue_rx.try_recv() {
                    if let Err(e) = sink.take(t, &behind) {
                        failure = Some(e);
                        break;
                    }
                    recorded.fetch_add(1, Ordering::Relaxed);
                }
                if failure.is_some() {
                    break;
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if let Err(e) = sink.rotate_if_due() {
            failure = Some(e);
            break;
        }
    }
    reader_stop.request();
    drop(queue_rx);
    let read_result = reader
        .join()
        .map_err(|_| anyhow!("the recorder's reader thread panicked"))?;
    supervision.stopping();
    let report = sink.finish(&behind);
    supervision.stop();
    let wall_s = started.elapsed().as_secs_f64();
    let cpu_s = cpu_time_s() - cpu_start;
    let failed = failure.is_some() || read_result.is_err() || report.is_err();
    let summary = RecordSummary {
        schema_version: skyloop_runtime::results::SCHEMA_VERSION,
        instance,
        outcome: if failed { "failed" } else { outcome }.to_string(),
        wall_s,
        cpu_s,
        cpu_ratio: if wall_s > 0.0 { cpu_s / wall_s } else { 0.0 },
        sink: match &report {
            Ok(r) => r.clone(),
            Err(_) => SinkReport::default(),
        },
    };
    if let Some(path) = &args.summary {
        skyloop_runtime::results::write_json(path, &summary)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(e) = failure {
        return Err(e.context("recording failed"));
    }
    read_result.map_err(|e| anyhow!("reading the loop's topics failed: {e}"))?;
    let report = report?;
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

/// The recorder's own metadata, at the head of every segment.
fn base_metadata(instance: &str, args: &RecordArgs) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("instance".into(), instance.to_string());
    m.insert("skyloop_version".into(), env!("CARGO_PKG_VERSION").into());
    m.insert(
        "git_revision".into(),
        option_env!("SKYLOOP_GIT_REVISION")
            .unwrap_or("unknown")
            .into(),
    );
    let uname = nix::sys::utsname::uname().ok();
    let text = |f: fn(&nix::sys::utsname::UtsName) -> &std::ffi::OsStr| {
        uname
            .as_ref()
            .map(|u| f(u).to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    m.insert("host".into(), text(|u| u.nodename()));
    m.insert(
        "kernel".into(),
        format!(
            "{} {} {}",
            text(|u| u.sysname()),
            text(|u| u.release()),
            text(|u| u.machine())
        ),
    );
    m.insert(
        "clock".into(),
        "log_time and publish_time: CLOCK_MONOTONIC, ns".into(),
    );
    let mono = skyloop_runtime::clock::now_ns();
    let unix = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    m.insert(
        "monotonic_to_unix_offset_ns".into(),
        (unix as i128 - mono as i128).to_string(),
    );
    m.insert("recorder_pid".into(), std::process::id().to_string());
    m.insert(
        "command_line".into(),
        std::env::args().collect::<Vec<_>>().join(" "),
    );
    if let Some(d) = args.duration {
        m.insert("duration_s".into(), d.to_string());
    }
    m
}

/// CPU time of this process (all threads), s.
fn cpu_time_s() -> f64 {
    use nix::sys::resource::{getrusage, UsageWho};
    getrusage(UsageWho::RUSAGE_SELF)
        .map(|u| {
            let t = |tv: nix::sys::time::TimeVal| tv.tv_sec() as f64 + tv.tv_usec() as f64 * 1e-6;
            t(u.user_time()) + t(u.system_time())
        })
        .unwrap_or(0.0)
}
