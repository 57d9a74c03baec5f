//! What can stop `top` and `list`: typed, so that the CLI can tell a bad command line (a
//! zenoh endpoint or key the bridge library refuses: exit status 2) and a closed standard
//! output (exit 0, quietly) from a failure (exit 1). The messages are the CLI's error lines.

use skyloop_bridge::BridgeError;
use skyloop_runtime::guard::reach::ReachError;
use skyloop_runtime::guard::GuardError;

/// Why `top` or `list` stopped.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    /// The loop's iceoryx2 root cannot be reached or opened.
    #[error(transparent)]
    Reach(#[from] ReachError),
    /// The claims under the root cannot be scanned.
    #[error(transparent)]
    Scan(#[from] GuardError),
    /// Nothing runs to be shown (`--json`, `--once`): `no skyloop instance is running …`.
    #[error("{0}")]
    NothingRuns(String),
    /// No bridge sent stats in time (`--zenoh … --once`).
    #[error(
        "no stats from any skyloop bridge at {label} within {wait_s} s ({peers} zenoh peer(s) \
         reached): is `skyloop bridge` running there, with --listen on that endpoint?"
    )]
    NoBridge {
        /// The endpoints (`zenoh tcp/…`).
        label: String,
        /// How long it waited, s.
        wait_s: u64,
        /// zenoh peers reached.
        peers: usize,
    },
    /// The remote source (zenoh) failed; [`BridgeError::is_usage`] tells a bad endpoint.
    #[error(transparent)]
    Remote(#[from] BridgeError),
    /// The SIGINT/SIGTERM handlers cannot be installed.
    #[error("cannot install the SIGINT/SIGTERM handlers")]
    Signals(#[source] std::io::Error),
    /// The screen was asked for and standard output is no terminal.
    #[error(
        "skyloop top draws on a terminal and standard output is not one: use `skyloop top \
         --json` (a stream of JSON lines) or `skyloop top --once --json`"
    )]
    NotATerminal,
    /// The terminal failed (`cannot set up the terminal`, `cannot draw on the terminal`,
    /// `cannot read the terminal`).
    #[error("cannot {what} the terminal")]
    Terminal {
        /// What was attempted.
        what: &'static str,
        /// Why it failed.
        #[source]
        source: std::io::Error,
    },
    /// A document cannot be formatted (`cannot format the stats`).
    #[error("cannot format the {what}")]
    Format {
        /// `stats` or `list`.
        what: &'static str,
        /// serde's reason.
        #[source]
        source: serde_json::Error,
    },
    /// The output writer failed (standard output full or closed).
    #[error(transparent)]
    Output(std::io::Error),
}
