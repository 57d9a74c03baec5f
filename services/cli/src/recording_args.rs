//! The command lines of the flight recorder's commands: `record`, `replay`, `export` and
//! `plot` (recordings are MCAP files; see docs/recording.md).

use crate::ranges::{RECORD_MB, RECORD_S};
use clap::Args;
use skyloop_recording::MessageEncoding;
use skyloop_shared_types::config::ObserverKind;
use std::path::PathBuf;

/// `skyloop record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// Instance name (service namespace) of the loop to record; default from the loop
    /// configuration, as for `skyloop run`.
    #[arg(long)]
    pub instance: Option<String>,
    /// Loop configuration (RON) of the loop being recorded: its `instance` (unless
    /// `--instance`) and its keyframe period (unless `--keyframe-every-ticks`). Default:
    /// the embedded configs/loop.ron.
    #[arg(long, value_name = "FILE")]
    pub loop_config: Option<PathBuf>,
    /// The recording (`.mcap`); with `--max-size` or `--split-every`, the name the
    /// numbered segments are made from (`drive.mcap` → `drive-0001.mcap`, …).
    #[arg(long, value_name = "FILE.mcap")]
    pub out: PathBuf,
    /// Stop after this many seconds (default: at SIGINT/SIGTERM).
    #[arg(long, value_name = "SECONDS", value_parser = RECORD_S.parser())]
    pub duration: Option<f64>,
    /// Close a segment when it reaches this many megabytes (10⁶ bytes) and start the next.
    #[arg(long, value_name = "MB", value_parser = RECORD_MB.parser())]
    pub max_size: Option<f64>,
    /// Cut a segment every this many seconds of recorded time (S·1000 ticks, rounded up
    /// to a multiple of `--keyframe-every-ticks`), whatever the wall clock.
    #[arg(long, value_name = "SECONDS", value_parser = RECORD_S.parser())]
    pub split_every: Option<f64>,
    /// The loop's keyframe period: segments are cut only at ticks k with k % N == 0 (the
    /// ticks a replay can start from), unless `--max-size` forces a cut in between.
    /// Default: `keyframe_every_s` of the loop configuration (`--loop-config`, else the
    /// embedded one: 10 s, 10000 ticks).
    #[arg(long, value_name = "TICKS", value_parser = clap::value_parser!(u64).range(1..))]
    pub keyframe_every_ticks: Option<u64>,
    /// Disk budget: remove the oldest segments while the recording's files, the one being
    /// written included, exceed this many megabytes (needs `--max-size` or
    /// `--split-every`).
    #[arg(long, value_name = "MB", value_parser = RECORD_MB.parser())]
    pub keep: Option<f64>,
    /// The topics to record, comma-separated: measurement, truth, estimate, command,
    /// events, gaps, keyframes.
    #[arg(long, value_name = "LIST", default_value = skyloop_recorder::DEFAULT_TOPICS)]
    pub topics: String,
    /// Replace an existing recording at `--out` (a single file; numbered segments never
    /// replace earlier ones: they are numbered after them).
    #[arg(long)]
    pub overwrite: bool,
    /// Write the recorder's summary (JSON) here when it stops.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// Create this file once subscribed to every topic (`skyloop run --record` waits for
    /// it before it starts the services, so that their start events reach the recorder
    /// as they are published).
    #[arg(long, value_name = "FILE", hide = true)]
    pub ready_file: Option<PathBuf>,
    /// Pin the recorder to this CPU (default: no pinning; never the plant's core unless
    /// asked).
    #[arg(long, value_name = "CPU")]
    pub cpu: Option<usize>,
    /// Message encoding of the recording: `cdr` (ROS 2 CDR with ros2msg schemas: about
    /// half the recorder's CPU and 0.86× the bytes of JSON) or `json` (JSON with JSON
    /// Schemas). Foxglove and PlotJuggler read both; `replay`, `export` and `plot` too.
    #[arg(long, value_name = "cdr|json", default_value = "cdr")]
    pub encoding: MessageEncoding,
}

/// `skyloop replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording: a file, the segments of a rotated one (in any order), or the
    /// directory that holds them.
    #[arg(required = true, value_name = "FILE.mcap|DIR")]
    pub files: Vec<PathBuf>,
    /// Replay from this recorded time, s (from the nearest keyframe before it; a replay
    /// that has to start later says where and why).
    #[arg(long, value_name = "S", value_parser = non_negative_seconds)]
    pub from: Option<f64>,
    /// Replay up to this recorded time, s.
    #[arg(long, value_name = "S", value_parser = non_negative_seconds)]
    pub to: Option<f64>,
    /// What-if: run this law (plugin name) instead of the recorded ones, from tick 0,
    /// and write its commands as extra channels into a new recording (`--out`).
    #[arg(long)]
    pub law: Option<String>,
    /// Parameters (RON) of `--law` (default: its defaults).
    #[arg(long, value_name = "FILE", requires = "law")]
    pub law_params: Option<PathBuf>,
    /// What-if: run this observer (`ekf`, `fixed`, `truth`) instead of the recorded one.
    #[arg(long, value_name = "KIND")]
    pub observer: Option<ObserverKind>,
    /// The what-if recording (default: FILE with `.whatif.mcap`).
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// Print the replay's result as JSON on standard output.
    #[arg(long)]
    pub json: bool,
}

/// A recorded time in seconds: finite and not negative.
fn non_negative_seconds(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .parse()
        .map_err(|_| format!("`{text}` is not a number of seconds"))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "`{text}`: a recorded time is a finite number of seconds ≥ 0"
        ))
    }
}

/// `skyloop export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The recording.
    pub file: PathBuf,
    /// Write one CSV per topic into this directory.
    #[arg(long, value_name = "DIR")]
    pub csv: PathBuf,
}

/// `skyloop plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The recording.
    pub file: PathBuf,
    /// Write the SVG panels into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}
