//! How a run ended, as run.json's `outcome` says it: `completed`, `interrupted`,
//! `child-died: NAME (SIGNAL)`, `child-failed: NAME (exit status N)`.

use nix::sys::signal::Signal;
use std::os::unix::process::ExitStatusExt;
use std::process::ExitStatus;

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// The plant ran the scenario to its end.
    Completed,
    /// Ctrl-C or SIGTERM stopped it.
    Interrupted,
    /// A child was killed by a signal.
    ChildDied {
        /// The binary.
        name: &'static str,
        /// The signal's name (`SIGKILL`).
        signal: String,
    },
    /// A child exited with a failure.
    ChildFailed {
        /// The binary.
        name: &'static str,
        /// Its exit status (-1: none).
        code: i32,
    },
}

impl Outcome {
    /// run.json's `outcome`.
    pub fn text(&self) -> String {
        match self {
            Outcome::Completed => "completed".into(),
            Outcome::Interrupted => "interrupted".into(),
            Outcome::ChildDied { name, signal } => format!("child-died: {name} ({signal})"),
            Outcome::ChildFailed { name, code } => {
                format!("child-failed: {name} (exit status {code})")
            }
        }
    }

    /// How the run ended when the child `name` ended with `status`.
    pub(crate) fn of_exit(name: &'static str, status: ExitStatus) -> Self {
        match (status.code(), status.signal()) {
            (_, Some(sig)) => Outcome::ChildDied {
                name,
                signal: signal_name(sig),
            },
            (Some(code), None) => Outcome::ChildFailed { name, code },
            (None, None) => Outcome::ChildFailed { name, code: -1 },
        }
    }
}

/// `SIGKILL` for 9; `signal N` for a number that is no signal.
pub(crate) fn signal_name(sig: i32) -> String {
    Signal::try_from(sig)
        .map(|s| s.as_str().to_string())
        .unwrap_or_else(|_| format!("signal {sig}"))
}
