//! The command lines of the live-telemetry commands, `skyloop list` and `skyloop top`,
//! which read the stats every service of a running loop publishes once a second.

use crate::ranges::TOP_INTERVAL_MS;
use clap::Args;

/// `skyloop top`.
#[derive(Debug, Args)]
pub struct TopArgs {
    /// Watch this instance only (default: every instance running under the IPC root).
    #[arg(long)]
    pub instance: Option<String>,
    /// How often the screen polls the stats and redraws, ms, in [20, 10000] (the services
    /// publish once a second).
    #[arg(long, default_value_t = 200, value_name = "MILLISECONDS",
          allow_negative_numbers = true, value_parser = TOP_INTERVAL_MS.parser::<u64>())]
    pub interval_ms: u64,
    /// No screen: one JSON line (a `skyloop.stats.v1` report) per stats message as it
    /// arrives, until the instances stop or SIGINT; with `--once`, one document.
    #[arg(long)]
    pub json: bool,
    /// With `--json`: wait (3 s at most) for the latest stats of every running service,
    /// print them as one `skyloop.top.v1` document and exit.
    #[arg(long, requires = "json")]
    pub once: bool,
    /// Show the instances of other hosts instead of this machine's: connect to this zenoh
    /// endpoint (a `skyloop bridge --listen`, or a router that bridges reach), e.g.
    /// tcp/192.0.2.7:7447; repeatable. Every instance whose stats it sees is shown, by host.
    #[arg(long, value_name = "ENDPOINT", value_parser = crate::bridge_args::endpoint)]
    pub zenoh: Vec<skyloop_bridge::Endpoint>,
}

/// `skyloop list`.
#[derive(Debug, Args)]
pub struct ListArgs {
    /// Print a `skyloop.list.v1` JSON document instead of the table.
    #[arg(long)]
    pub json: bool,
}
