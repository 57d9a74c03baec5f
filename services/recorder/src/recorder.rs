//! [`Recorder`]: a flight recorder running on two threads of the calling process — the
//! reader ([`crate::taps`]), which only copies messages out of shared memory, and the
//! writer ([`crate::sink`]), which orders, encodes, compresses, notes gaps and cuts
//! segments. The loop never waits for either: a recorder that falls behind loses
//! samples, counts them and writes gap records.
//!
//! [`Recorder::start`] checks everything first (the policy and `--out`: [`crate::segments`];
//! the lock: [`crate::lock`]), then subscribes and returns once every chosen topic has
//! its subscriber; [`Recorder::stop`] drains what the loop published before it, finishes
//! the last segment and returns the summary. systemd's notifications are the caller's:
//! [`Recorder::writer_turns`] is the heartbeat, [`Recorder::status`] the `STATUS=` line.

use crate::lock::RecordingLock;
use crate::segment_metadata::base_metadata;
use crate::segments::{segment_path, SegmentPolicy, Segments};
use crate::sink::{Progress, Sink};
use crate::summary::{RecordSummary, SinkReport};
use crate::taps::{self, Behind, TapResult, QUEUE_CAPACITY};
use crate::topics::TopicSelection;
use crate::RecorderError;
use skyloop_runtime::shutdown::Shutdown;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often the writer looks at the window, the budget and its heartbeat when idle.
const TURN: Duration = Duration::from_millis(100);

/// What to record, and where.
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    /// The instance (service namespace) to record.
    pub instance: String,
    /// The files: `--out`, splitting, keyframe period, budget.
    pub segments: SegmentPolicy,
    /// The topic groups to record (`--topics`).
    pub topics: TopicSelection,
    /// Replace an existing single-file recording (`--overwrite`).
    pub overwrite: bool,
    /// Entries added to every segment's `skyloop` metadata (command line, revision, …).
    pub metadata: BTreeMap<String, String>,
    /// How the segments are written (encoding, compression, chunk size).
    pub writer: skyloop_recording::WriterOptions,
}

/// How a recording was stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopCause {
    /// Asked to (a signal).
    Requested,
    /// Its duration was reached.
    Duration,
}

/// A running recorder.
pub struct Recorder {
    instance: String,
    options: RecorderOptions,
    reader: JoinHandle<TapResult>,
    writer: JoinHandle<Result<SinkReport, RecorderError>>,
    reader_stop: Shutdown,
    progress: Arc<Progress>,
    started: Instant,
    cpu_start_s: f64,
    earlier: Vec<PathBuf>,
    _lock: RecordingLock,
}

impl Recorder {
    /// Checks the options, takes the recording's lock, subscribes to the chosen topics of
    /// the instance and starts writing; returns once subscribed (the loop's services may
    /// start: their start events reach the recorder as they are published).
    pub fn start(options: RecorderOptions) -> Result<Self, RecorderError> {
        options.segments.check(options.overwrite)?;
        let lock = RecordingLock::acquire(&options.segments.out)?;
        // Checked again under the lock: another recorder may have just finished the file.
        let segments = Segments::new(options.segments.clone(), options.overwrite)?;
        let earlier = segments.earlier();
        let started = Instant::now();
        let cpu_start_s = cpu_time_s();
        let instance = options.instance.clone();

        let (queue_tx, queue_rx) = mpsc::sync_channel(QUEUE_CAPACITY);
        let behind = Arc::new(Behind::default());
        let (ready_tx, ready_rx) = mpsc::channel();
        let reader_stop = Shutdown::never();
        let reader = {
            let (instance, behind, stop) =
                (instance.clone(), Arc::clone(&behind), reader_stop.clone());
            let topics = options.topics;
            std::thread::Builder::new()
                .name("recorder-read".into())
                .spawn(move || taps::run(&instance, topics, queue_tx, behind, stop, ready_tx))
                .map_err(|e| RecorderError::Thread(format!("reader thread cannot start: {e}")))?
        };
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(detail)) => {
                let _ = reader.join();
                return Err(RecorderError::Subscribe { instance, detail });
            }
            Err(_) => {
                let _ = reader.join();
                return Err(RecorderError::Thread(
                    "reader thread died while subscribing".into(),
                ));
            }
        }
        let progress = Arc::new(Progress::default());
        let sink = Sink::new(
            segments,
            base_metadata(&instance, &options.metadata),
            &options.topics,
            Arc::clone(&progress),
        )
        .with_writer_options(options.writer);
        let writer = std::thread::Builder::new()
            .name("recorder-write".into())
            .spawn(move || write(sink, queue_rx, behind))
            .map_err(|e| RecorderError::Thread(format!("writer thread cannot start: {e}")))?;
        Ok(Self {
            instance,
            options,
            reader,
            writer,
            reader_stop,
            progress,
            started,
            cpu_start_s,
            earlier,
            _lock: lock,
        })
    }

    /// Segments of an earlier recorder on the same `--out` that this one goes on after
    /// (counted in `--keep`), oldest first.
    pub fn earlier_segments(&self) -> &[PathBuf] {
        &self.earlier
    }

    /// Turns of the writer so far: it advances while the writer works (the watchdog's
    /// heartbeat), at least every 100 ms.
    pub fn writer_turns(&self) -> u64 {
        self.progress.turns.load(Ordering::Relaxed)
    }

    /// True when the writer stopped by itself (it failed; [`Recorder::stop`] says why).
    pub fn writer_ended(&self) -> bool {
        self.writer.is_finished()
    }

    /// `recording FILE: N messages`, for systemd's `STATUS=`.
    pub fn status(&self) -> String {
        status_line(&self.options.segments, &self.progress)
    }

    /// A closure giving [`Recorder::status`] that outlives a borrow of the recorder (for
    /// a supervision thread).
    pub fn status_source(&self) -> impl FnMut() -> String + Send + 'static {
        let (policy, progress) = (self.options.segments.clone(), Arc::clone(&self.progress));
        move || status_line(&policy, &progress)
    }

    /// Stops reading (after a last drain), writes out everything taken, finishes the last
    /// segment and releases the lock; the summary, with `outcome` `failed` and the reason
    /// if anything went wrong.
    pub fn stop(self, cause: StopCause) -> RecordSummary {
        self.reader_stop.request();
        let read = self
            .reader
            .join()
            .unwrap_or_else(|_| Err("the reader thread panicked".into()));
        let written = self
            .writer
            .join()
            .unwrap_or_else(|_| Err(RecorderError::Thread("writer thread panicked".into())));
        let wall_s = self.started.elapsed().as_secs_f64();
        let cpu_s = cpu_time_s() - self.cpu_start_s;
        let failure = match (&written, &read) {
            (Err(e), _) => Some(format!("recording failed: {e}")),
            (Ok(_), Err(e)) => Some(RecorderError::Read(e.clone()).to_string()),
            _ => None,
        };
        let outcome = match (&failure, cause) {
            (Some(_), _) => "failed",
            (None, StopCause::Requested) => "stopped",
            (None, StopCause::Duration) => "duration",
        };
        let policy = &self.options.segments;
        RecordSummary {
            schema_version: skyloop_runtime::results::SCHEMA_VERSION,
            instance: self.instance,
            outcome: outcome.to_string(),
            failure,
            topics_recorded: self.options.topics.names(),
            keyframe_every_ticks: policy.keyframe_every_ticks,
            split_every_ticks: policy.effective_split_ticks(),
            max_bytes: policy.max_bytes,
            keep_bytes: policy.keep_bytes,
            wall_s,
            cpu_s,
            cpu_ratio: if wall_s > 0.0 { cpu_s / wall_s } else { 0.0 },
            sink: written.unwrap_or_default(),
        }
    }
}

fn status_line(policy: &SegmentPolicy, progress: &Progress) -> String {
    // The file being written: the segment's, when the recording is split.
    let index = progress.segment.load(Ordering::Relaxed);
    let file = if policy.splits() && index > 0 {
        segment_path(&policy.out, index)
    } else {
        policy.out.clone()
    };
    format!(
        "recording {}: {} messages",
        file.display(),
        progress.recorded.load(Ordering::Relaxed)
    )
}

/// The writer thread: takes what the reader queued until the reader ends (the queue
/// closes), then finishes.
fn write(
    mut sink: Sink,
    queue: mpsc::Receiver<taps::Tapped>,
    behind: Arc<Behind>,
) -> Result<SinkReport, RecorderError> {
    let mut quiet = false;
    loop {
        match queue.recv_timeout(TURN) {
            Ok(tapped) => {
                quiet = false;
                sink.take(tapped, &behind)?;
                // Take whatever else is waiting before turning.
                while let Ok(t) = queue.try_recv() {
                    sink.take(t, &behind)?;
                }
            }
            Err(RecvTimeoutError::Timeout) => {
                if !quiet {
                    sink.quiet(&behind)?;
                    quiet = true;
                }
            }
            Err(RecvTimeoutError::Disconnected) => break,
        }
        sink.turned()?;
    }
    sink.finish(&behind)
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
