//! `skyloop bridge-listen`: the other end of `skyloop bridge`, for scripts, tests and the
//! telemetry benchmark. It prints what it receives as NDJSON on standard output — one
//! `{"key": …, "payload": …}` object a sample (the payload parsed when it is JSON, else
//! as text), or the replies of one query, or the bridges alive — and on standard error,
//! when it stops, how many samples and payload bytes it received and at what rate.

use crate::bridge_args::BridgeListenArgs;
use crate::output::say_err;
use anyhow::{bail, Result};
use serde_json::{json, Value};
use skyloop_bridge::{Network, RemoteListener, RemoteReply};
use skyloop_runtime::shutdown::Shutdown;
use std::time::{Duration, Instant};

/// How long one wait for a sample lasts before the stop flag and the deadline are looked at.
const TURN: Duration = Duration::from_millis(100);
/// How long one query waits for its replies.
const QUERY_WAIT: Duration = Duration::from_secs(3);
/// The default limit of `--query` and `--bridges`.
const DEFAULT_ASK_TIMEOUT: Duration = Duration::from_secs(10);

/// Runs the listener.
pub fn run(args: &BridgeListenArgs) -> Result<()> {
    let shutdown = Shutdown::install()?;
    let network = Network {
        connect: args.connect.clone(),
        listen: Vec::new(),
    };
    let mut listener = RemoteListener::connect(&network).map_err(usage_or)?;
    let started = Instant::now();
    let timeout = args.timeout_s.map(Duration::from_secs_f64);
    if let Some(key) = &args.query {
        return query(
            &listener,
            key,
            timeout.unwrap_or(DEFAULT_ASK_TIMEOUT),
            &shutdown,
        );
    }
    if args.bridges {
        return bridges(&listener, timeout.unwrap_or(DEFAULT_ASK_TIMEOUT), &shutdown);
    }
    listener.subscribe(&args.key).map_err(usage_or)?;
    let (mut samples, mut bytes) = (0u64, 0u64);
    let outcome = loop {
        if shutdown.requested() {
            break Ok(());
        }
        if args.count.is_some_and(|n| samples >= n) {
            break Ok(());
        }
        if timeout.is_some_and(|t| started.elapsed() >= t) {
            break match args.count {
                Some(n) => Err(anyhow::anyhow!(
                    "received {samples} of {n} samples of `{}` within {:.1} s",
                    args.key,
                    started.elapsed().as_secs_f64()
                )),
                None => Ok(()),
            };
        }
        let Some(sample) = listener.recv_timeout(TURN) else {
            continue;
        };
        samples += 1;
        bytes += sample.payload.len() as u64;
        line(&json!({"key": sample.key, "payload": payload(&sample.payload)}))?;
    };
    let wall_s = started.elapsed().as_secs_f64();
    say_err!(
        "skyloop bridge-listen: received {samples} samples, {bytes} payload bytes in {wall_s:.1} s ({:.0} B/s)",
        bytes as f64 / wall_s.max(1e-9)
    );
    let _ = listener.close();
    outcome
}

/// Queries `key` until a reply comes (a bridge reached late has no queryable yet).
fn query(listener: &RemoteListener, key: &str, timeout: Duration, stop: &Shutdown) -> Result<()> {
    let started = Instant::now();
    loop {
        let replies = listener
            .query(key, QUERY_WAIT.min(timeout))
            .map_err(usage_or)?;
        let mut failed = None;
        for reply in &replies {
            match reply {
                RemoteReply::Sample(s) => {
                    line(&json!({"key": s.key, "reply": payload(&s.payload)}))?
                }
                RemoteReply::Error(e) => {
                    let error = payload(e);
                    line(&json!({"key": key, "error": error}))?;
                    failed = Some(error);
                }
            }
        }
        if let Some(error) = failed {
            let why = error
                .get("error")
                .and_then(Value::as_str)
                .map(str::to_string);
            bail!(
                "the query of `{key}` was answered with an error: {}",
                why.unwrap_or_else(|| error.to_string())
            );
        }
        if !replies.is_empty() {
            return Ok(());
        }
        if stop.requested() || started.elapsed() >= timeout {
            bail!(
                "no reply to the query of `{key}` within {:.1} s",
                started.elapsed().as_secs_f64()
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Lists the bridges alive, once one is reached (or at the deadline, none).
fn bridges(listener: &RemoteListener, timeout: Duration, stop: &Shutdown) -> Result<()> {
    let started = Instant::now();
    while listener.peers() == 0 && started.elapsed() < timeout && !stop.requested() {
        std::thread::sleep(Duration::from_millis(50));
    }
    for key in listener.bridges(QUERY_WAIT.min(timeout))? {
        line(&json!({"bridge": key}))?;
    }
    Ok(())
}

/// A payload as JSON when it is, else as text.
fn payload(bytes: &[u8]) -> Value {
    serde_json::from_slice(bytes)
        .unwrap_or_else(|_| Value::String(String::from_utf8_lossy(bytes).into_owned()))
}

/// One NDJSON line on standard output, flushed.
fn line(value: &Value) -> Result<()> {
    skyloop_latency::console::stdout_fmt(format_args!("{value}\n"))?;
    Ok(())
}

/// A usage error of the bridge library (a bad key expression) as one; others as they are.
pub(crate) fn usage_or(e: skyloop_bridge::BridgeError) -> anyhow::Error {
    if e.is_usage() {
        crate::exit::UsageError(e.to_string()).into()
    } else {
        e.into()
    }
}
