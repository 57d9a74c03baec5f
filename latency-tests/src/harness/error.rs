//! Why a harness run failed (the `bench latency` exit status 2: no verdict). The
//! messages are those `skyloop bench latency` prints after `the latency run failed: `.

use crate::console::StdoutError;
use std::io;
use std::path::PathBuf;

/// What can go wrong in [`super::measure`].
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    /// `--swap-every-ms` without a law to swap to.
    #[error("--swap-every-ms needs at least one law in --swap-laws")]
    NoSwapLaws,
    /// The poll window would close before the input is due.
    #[error(
        "--poll-lead-us {lead_us} is longer than the poll window ({window_us} µs): the window would close before the input is due"
    )]
    PollLead {
        /// `--poll-lead-us`.
        lead_us: u32,
        /// The poll window, µs.
        window_us: u32,
    },
    /// A configuration could not be loaded.
    #[error(transparent)]
    Config(#[from] skyloop_shared_types::config::ConfigError),
    /// The output directory cannot be created.
    #[error("cannot create output directory {}", .0.display())]
    OutDir(PathBuf, #[source] io::Error),
    /// The run's loop configuration cannot be written as RON.
    #[error("cannot encode the loop configuration")]
    EncodeLoopConfig(#[source] ron::Error),
    /// A result file could not be written.
    #[error(transparent)]
    Write(#[from] skyloop_runtime::results::WriteError),
    /// A CPU hog or the ping-pong partner could not be started.
    #[error("cannot start a helper process")]
    Helper(#[source] io::Error),
    /// The ping side of the IPC floor panicked.
    #[error("the IPC floor's ping thread panicked")]
    PingPanicked,
    /// The IPC floor could not be measured.
    #[error("the IPC floor measurement failed")]
    Floor(#[source] crate::ipc_floor::FloorError),
    /// The loop run failed or did not complete.
    #[error(transparent)]
    Run(#[from] skyloop_instance::InstanceError),
    /// The plant left no timing.csv.
    #[error("the plant wrote no timing.csv")]
    NoTiming(#[source] io::Error),
    /// The plant's timing.csv cannot be read.
    #[error("{0}")]
    Timing(String),
    /// Standard output (what the harness says) could not be written.
    #[error(transparent)]
    Stdout(#[from] StdoutError),
}

impl From<io::Error> for HarnessError {
    /// A failure to write what the harness says.
    fn from(e: io::Error) -> Self {
        Self::Stdout(StdoutError::from(e))
    }
}
