//! The command lines of the zenoh commands: `bridge` (forward a running loop's telemetry
//! to other hosts) and `bridge-listen` (print what bridges publish, for scripts and
//! tests). Endpoints, host names and key expressions are checked by clap's value parsers,
//! so that a bad one is refused before anything opens (exit status 2, naming the option).

use clap::Args;
use skyloop_bridge::{Endpoint, HostName};
use std::path::PathBuf;

use crate::ranges::FloatRange;

/// `--rate-hz`: (0, 1000] Hz (at most every tick of a 1 kHz loop).
pub const BRIDGE_RATE_HZ: FloatRange = FloatRange::above(0.0, 1000.0, "Hz");
/// `--timeout-s`: (0, 86400] s.
pub const LISTEN_TIMEOUT_S: FloatRange = FloatRange::above(0.0, 86_400.0, "s");
/// The endpoint a bridge listens on when given neither `--listen` nor `--connect`.
pub const DEFAULT_LISTEN: &str = "tcp/[::]:7447";

/// The key expressions, shown by `skyloop bridge --help`.
pub const KEYS_HELP: &str = "\
Key expressions (<host>: --host, default the hostname; <instance>: the loop):
  skyloop/<host>/<instance>/stats/<service>  StatsReport JSON (skyloop.stats.v1), once a second
                                             per service (plant, observer, controller)
  skyloop/<host>/<instance>/estimate         estimate JSON (skyloop.estimate.v1), every Nth tick
  skyloop/<host>/<instance>/command          command JSON (skyloop.command.v1), every Nth tick
  skyloop/<host>/<instance>/law/status       queryable: `skyloop law status --json`'s document,
                                             or an error reply (skyloop.query_error.v1)
  skyloop/<host>/<instance>/bridge           bridge info JSON (skyloop.bridge.v1) once a second,
                                             and a liveliness token while it runs
Subscribe to every host's stats with skyloop/*/*/stats/*; docs/telemetry.md (\"Over
zenoh\") documents every field. Congestion control is Drop: a slow network loses
telemetry, never slows the loop. No multicast scouting: give the endpoints.";

/// clap's parser of a zenoh endpoint (the reason alone: clap names the argument).
pub(crate) fn endpoint(text: &str) -> Result<Endpoint, String> {
    Endpoint::parse(text).map_err(|e| match e {
        skyloop_bridge::BridgeError::Endpoint { reason, .. } => reason,
        e => e.to_string(),
    })
}

fn host(text: &str) -> Result<HostName, String> {
    HostName::parse(text).map_err(|e| match e {
        skyloop_bridge::BridgeError::Host { reason, .. } => reason,
        e => e.to_string(),
    })
}

fn instance(text: &str) -> Result<String, String> {
    skyloop_shared_types::messages::ServiceNames::new(text)?;
    Ok(text.to_string())
}

/// `skyloop bridge`.
#[derive(Debug, Args)]
#[command(after_help = KEYS_HELP)]
pub struct BridgeArgs {
    /// Instance name (service namespace) of the loop to forward; default from the loop
    /// configuration, as for `skyloop run`.
    #[arg(long, value_parser = instance)]
    pub instance: Option<String>,
    /// Loop configuration (RON): the default instance, and the plant's CPU, which the
    /// bridge keeps off. Default: the embedded configs/loop.ron.
    #[arg(long, value_name = "FILE")]
    pub loop_config: Option<PathBuf>,
    /// Connect to this zenoh endpoint (a router, or a peer such as `skyloop
    /// bridge-listen`), e.g. tcp/192.0.2.7:7447; repeatable; retried in the background.
    #[arg(long, value_name = "ENDPOINT", value_parser = endpoint)]
    pub connect: Vec<Endpoint>,
    /// Listen on this zenoh endpoint, e.g. tcp/127.0.0.1:7447; repeatable. Default, when
    /// neither --listen nor --connect is given: `tcp/[::]:7447`.
    #[arg(long, value_name = "ENDPOINT", value_parser = endpoint)]
    pub listen: Vec<Endpoint>,
    /// Estimates and commands forwarded per second, Hz, in (0, 1000]: every Nth tick by
    /// tick number, N = loop rate / this, rounded (20 at 50 Hz of a 1 kHz loop).
    #[arg(long, default_value_t = 50.0, value_name = "HZ", allow_negative_numbers = true,
          value_parser = BRIDGE_RATE_HZ.parser())]
    pub rate_hz: f64,
    /// The host segment of the keys (1–64 of A–Z a–z 0–9 - _ .). Default: the hostname.
    #[arg(long, value_name = "NAME", value_parser = host)]
    pub host: Option<HostName>,
}

/// `skyloop bridge-listen`.
#[derive(Debug, Args)]
pub struct BridgeListenArgs {
    /// The zenoh endpoint of a bridge (or a router), e.g. tcp/127.0.0.1:7447; repeatable.
    #[arg(long, value_name = "ENDPOINT", required = true, value_parser = endpoint)]
    pub connect: Vec<Endpoint>,
    /// Print the samples of this key expression, one JSON object a line: `{"key": …,
    /// "payload": …}`.
    #[arg(long, value_name = "EXPR", default_value = "skyloop/**")]
    pub key: String,
    /// Exit after this many samples (exit 1 if `--timeout-s` passes first).
    #[arg(long, value_name = "N", value_parser = crate::ranges::COUNT.parser::<u64>())]
    pub count: Option<u64>,
    /// Instead of subscribing, query this key (e.g. skyloop/HOST/INSTANCE/law/status),
    /// retrying until a reply comes: prints `{"key": …, "reply": …}` and exits 0, or
    /// `{"key": …, "error": …}` and exits 1.
    #[arg(long, value_name = "EXPR", conflicts_with_all = ["count", "bridges"])]
    pub query: Option<String>,
    /// Instead of subscribing, list the bridges alive (their liveliness tokens,
    /// skyloop/*/*/bridge), one JSON object a line.
    #[arg(long, conflicts_with = "count")]
    pub bridges: bool,
    /// Give up after this many seconds (exit 1). Default: never for a subscription, 10 s
    /// for --query and --bridges.
    #[arg(long, value_name = "SECONDS", value_parser = LISTEN_TIMEOUT_S.parser())]
    pub timeout_s: Option<f64>,
}
