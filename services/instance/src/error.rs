//! Why a run of an instance could not be planned, started or finished, and why a
//! run.json could not be read back. The messages are the ones `skyloop run` prints after
//! `skyloop: error:`; a cause is a separate error (`{:#}` prints the chain).

use skyloop_recorder::RecorderError;
use skyloop_runtime::guard::GuardError;
use skyloop_runtime::results::WriteError;
use skyloop_shared_types::config::ConfigError;
use std::io;
use std::path::PathBuf;

/// What can go wrong in [`crate::run`] and the readers of a run.json.
#[derive(Debug, thiserror::Error)]
pub enum InstanceError {
    /// A configuration could not be loaded or is inconsistent.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The vehicle, loop, sensors and observer do not make a loop.
    #[error(transparent)]
    LoopSetup(#[from] skyloop_model::ModelError),
    /// The scenario's speed or duration override is refused.
    #[error("{0}")]
    Scenario(String),
    /// The run would have no tick.
    #[error(
        "a run of 0 ticks: the duration {duration_s} s is shorter than half a tick ({tick_period_s} s)"
    )]
    NoTicks {
        /// The scenario's duration, s.
        duration_s: f64,
        /// The vehicle's tick period, s.
        tick_period_s: f64,
    },
    /// The instance name cannot name services.
    #[error("{0}")]
    InstanceName(String),
    /// The current directory (relative paths are resolved against it) is unreadable.
    #[error("cannot read the current directory")]
    CurrentDir(#[source] io::Error),
    /// `--law FILE` names no file.
    #[error("--law {}: no such file", .0.display())]
    NoLawFile(PathBuf),
    /// A `--plugin-dir` is no directory.
    #[error("--plugin-dir {}: no such directory", .0.display())]
    NoPluginDir(PathBuf),
    /// `--law-params` names no file.
    #[error("--law-params {}: no such file", .0.display())]
    NoLawParams(PathBuf),
    /// The output directory cannot take run.json.
    #[error("the output directory {} cannot take the run's results", .out.display())]
    OutUnwritable {
        /// The output directory.
        out: PathBuf,
        /// What the probe met.
        #[source]
        source: WriteError,
    },
    /// `--record FILE` is refused (a usage error when [`RecorderError::is_usage`]).
    #[error("--record")]
    Record(#[source] RecorderError),
    /// The IPC root, a claim of the instance or its files refuse the run.
    #[error(transparent)]
    Guard(#[from] GuardError),
    /// Ctrl-C and SIGTERM could not be caught.
    #[error("cannot install signal handlers")]
    Signals(#[source] io::Error),
    /// The executable's own path (where the service binaries are looked for) is unknown.
    #[error("cannot locate the skyloop executable")]
    OwnPath(#[source] io::Error),
    /// The executable's path has no directory.
    #[error("the skyloop executable has no directory")]
    OwnDirectory,
    /// A service binary is missing.
    #[error(
        "service binary {} not found (build the workspace: cargo build --release; or set SKYLOOP_BIN_DIR)",
        .0.display()
    )]
    NoServiceBinary(PathBuf),
    /// A child's output could not be piped to us.
    #[error("cannot forward the output of {name}")]
    Forward {
        /// The binary.
        name: &'static str,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// A child could not be started.
    #[error("cannot start {name}")]
    Spawn {
        /// The binary.
        name: &'static str,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// A child's state could not be read.
    #[error(transparent)]
    Wait(io::Error),
    /// No service was started (the supervisor's list was empty).
    #[error("no plant")]
    NoPlant,
    /// The flight recorder exited before it subscribed.
    #[error("the flight recorder stopped before it subscribed ({0}); see its error above")]
    RecorderStopped(std::process::ExitStatus),
    /// The flight recorder did not subscribe in time.
    #[error("the flight recorder did not subscribe within {0} s")]
    RecorderSlow(u64),
    /// The recorder did not start, so neither did a service; run.json says so.
    #[error("no service was started; see {}", .run_json.display())]
    NothingStarted {
        /// The run.json written.
        run_json: PathBuf,
        /// Why the recorder did not start.
        #[source]
        source: Box<InstanceError>,
    },
    /// run.json could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The run ended otherwise than completed (run.json was written).
    #[error("the run did not complete: {outcome}; what it has is in {}", .run_json.display())]
    NotCompleted {
        /// [`crate::Outcome::text`].
        outcome: String,
        /// The run.json written.
        run_json: PathBuf,
    },
    /// The loop completed but its recording did not (run.json was written).
    #[error(
        "the run completed but its recording did not: {state}{}; see `recording` in {}",
        .part.as_ref().map(|p| format!(" (what it wrote is in {p})")).unwrap_or_default(),
        .run_json.display()
    )]
    RecordingUnfinished {
        /// run.json's `recording.state`.
        state: String,
        /// The unfinished file, if any.
        part: Option<String>,
        /// The run.json written.
        run_json: PathBuf,
    },
    /// The run completed but missed more ticks than `max_miss_ratio` allows.
    #[error("{0}")]
    TooManyMisses(String),
    /// A run.json lacks a field or holds a bad one.
    #[error("{}: {problem}", .source_path.display())]
    RunJson {
        /// The run.json read.
        source_path: PathBuf,
        /// What is wrong with it.
        problem: String,
        /// The conversion that failed, if one did.
        #[source]
        source: Option<std::num::TryFromIntError>,
    },
    /// A run.json's `observer` names no observer.
    #[error("{0}")]
    Observer(String),
}
