//! `skyloop bridge-listen`: the other end of `skyloop bridge`, for scripts, tests and the
//! telemetry benchmark. [`listen`] writes what it receives as NDJSON — one `{"key": …,
//! "payload": …}` object a sample (the payload parsed when it is JSON, else as text), or
//! the replies of one query, or the bridges alive — and, when it stops subscribing, how
//! many samples and payload bytes it received and at what rate (on the diagnostics).

use crate::endpoint::Endpoint;
use crate::error::BridgeError;
use crate::remote::{RemoteListener, RemoteReply};
use crate::session::Network;
use serde_json::{json, Value};
use skyloop_runtime::shutdown::Shutdown;
use std::io::Write;
use std::time::{Duration, Instant};

/// How long one wait for a sample lasts before the stop flag and the deadline are looked at.
const TURN: Duration = Duration::from_millis(100);
/// How long one query waits for its replies.
const QUERY_WAIT: Duration = Duration::from_secs(3);
/// The default limit of a query and of the list of bridges.
pub const DEFAULT_ASK_TIMEOUT: Duration = Duration::from_secs(10);

/// What to listen to, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct ListenOptions {
    /// The endpoints of bridges (or routers).
    pub connect: Vec<Endpoint>,
    /// Subscribe, query, or list the bridges.
    pub what: Listen,
    /// The time limit (subscribing: none by default; asking: [`DEFAULT_ASK_TIMEOUT`]).
    pub timeout: Option<Duration>,
}

/// What [`listen`] does.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Listen {
    /// Print the samples of a key expression, until `count` of them (if given), the time
    /// limit or a signal.
    Subscribe {
        /// The key expression.
        key: String,
        /// Stop after this many samples (an error if the time limit passes first).
        count: Option<u64>,
    },
    /// Query a key until a reply comes.
    Query {
        /// The key expression.
        key: String,
    },
    /// List the bridges alive (their liveliness tokens).
    Bridges,
}

/// Why listening ended with an error.
#[derive(Debug, thiserror::Error)]
pub enum ListenError {
    /// zenoh refused something; [`BridgeError::is_usage`] tells a bad key expression.
    #[error(transparent)]
    Bridge(#[from] BridgeError),
    /// The signal handlers cannot be installed.
    #[error(transparent)]
    Signals(std::io::Error),
    /// The output writer failed (standard output full or closed).
    #[error(transparent)]
    Output(std::io::Error),
    /// Fewer samples than asked for came within the time limit.
    #[error("received {received} of {count} samples of `{key}` within {waited_s:.1} s")]
    TooFew {
        /// Received.
        received: u64,
        /// Asked for.
        count: u64,
        /// The key expression.
        key: String,
        /// How long it listened, s.
        waited_s: f64,
    },
    /// The query was answered with an error.
    #[error("the query of `{key}` was answered with an error: {why}")]
    Refused {
        /// The key queried.
        key: String,
        /// The error reply's `error`, or the whole reply.
        why: String,
    },
    /// No reply came within the time limit.
    #[error("no reply to the query of `{key}` within {waited_s:.1} s")]
    NoReply {
        /// The key queried.
        key: String,
        /// How long it waited, s.
        waited_s: f64,
    },
}

/// Listens as `options` say: NDJSON on `out`, the closing count on `diagnostics`.
pub fn listen(
    options: &ListenOptions,
    out: &mut dyn Write,
    diagnostics: &mut dyn Write,
) -> Result<(), ListenError> {
    let shutdown = Shutdown::install().map_err(ListenError::Signals)?;
    let network = Network {
        connect: options.connect.clone(),
        listen: Vec::new(),
    };
    let mut listener = RemoteListener::connect(&network)?;
    let started = Instant::now();
    let timeout = options.timeout;
    let (key, count) = match &options.what {
        Listen::Query { key } => {
            let limit = timeout.unwrap_or(DEFAULT_ASK_TIMEOUT);
            return query(&listener, key, limit, &shutdown, out);
        }
        Listen::Bridges => {
            let limit = timeout.unwrap_or(DEFAULT_ASK_TIMEOUT);
            return bridges(&listener, limit, &shutdown, out);
        }
        Listen::Subscribe { key, count } => (key, *count),
    };
    listener.subscribe(key)?;
    let (mut samples, mut bytes) = (0u64, 0u64);
    let outcome = loop {
        if shutdown.requested() {
            break Ok(());
        }
        if count.is_some_and(|n| samples >= n) {
            break Ok(());
        }
        if timeout.is_some_and(|t| started.elapsed() >= t) {
            break match count {
                Some(n) => Err(ListenError::TooFew {
                    received: samples,
                    count: n,
                    key: key.clone(),
                    waited_s: started.elapsed().as_secs_f64(),
                }),
                None => Ok(()),
            };
        }
        let Some(sample) = listener.recv_timeout(TURN) else {
            continue;
        };
        samples += 1;
        bytes += sample.payload.len() as u64;
        line(
            &json!({"key": sample.key, "payload": payload(&sample.payload)}),
            out,
        )?;
    };
    let wall_s = started.elapsed().as_secs_f64();
    let _ = writeln!(
        diagnostics,
        "skyloop bridge-listen: received {samples} samples, {bytes} payload bytes in {wall_s:.1} s ({:.0} B/s)",
        bytes as f64 / wall_s.max(1e-9)
    );
    let _ = diagnostics.flush();
    let _ = listener.close();
    outcome
}

/// Queries `key` until a reply comes (a bridge reached late has no queryable yet).
fn query(
    listener: &RemoteListener,
    key: &str,
    timeout: Duration,
    stop: &Shutdown,
    out: &mut dyn Write,
) -> Result<(), ListenError> {
    let started = Instant::now();
    loop {
        let replies = listener.query(key, QUERY_WAIT.min(timeout))?;
        let mut failed = None;
        for reply in &replies {
            match reply {
                RemoteReply::Sample(s) => {
                    line(&json!({"key": s.key, "reply": payload(&s.payload)}), out)?
                }
                RemoteReply::Error(e) => {
                    let error = payload(e);
                    line(&json!({"key": key, "error": error}), out)?;
                    failed = Some(error);
                }
            }
        }
        if let Some(error) = failed {
            let why = error
                .get("error")
                .and_then(Value::as_str)
                .map(str::to_string);
            return Err(ListenError::Refused {
                key: key.to_string(),
                why: why.unwrap_or_else(|| error.to_string()),
            });
        }
        if !replies.is_empty() {
            return Ok(());
        }
        if stop.requested() || started.elapsed() >= timeout {
            return Err(ListenError::NoReply {
                key: key.to_string(),
                waited_s: started.elapsed().as_secs_f64(),
            });
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Lists the bridges alive, once one is reached (or at the deadline, none).
fn bridges(
    listener: &RemoteListener,
    timeout: Duration,
    stop: &Shutdown,
    out: &mut dyn Write,
) -> Result<(), ListenError> {
    let started = Instant::now();
    while listener.peers() == 0 && started.elapsed() < timeout && !stop.requested() {
        std::thread::sleep(Duration::from_millis(50));
    }
    for key in listener.bridges(QUERY_WAIT.min(timeout))? {
        line(&json!({ "bridge": key }), out)?;
    }
    Ok(())
}

/// A payload as JSON when it is, else as text.
fn payload(bytes: &[u8]) -> Value {
    serde_json::from_slice(bytes)
        .unwrap_or_else(|_| Value::String(String::from_utf8_lossy(bytes).into_owned()))
}

/// One NDJSON line on `out`, flushed.
fn line(value: &Value, out: &mut dyn Write) -> Result<(), ListenError> {
    writeln!(out, "{value}").map_err(ListenError::Output)?;
    out.flush().map_err(ListenError::Output)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_json_payload_is_parsed_and_anything_else_kept_as_text() {
        assert_eq!(payload(br#"{"a": 1}"#), json!({"a": 1}));
        assert_eq!(payload(b"plain"), Value::String("plain".into()));
        assert_eq!(payload(&[0xff, b'x']), Value::String("\u{fffd}x".into()));
    }

    #[test]
    fn a_line_is_one_compact_json_object_and_a_newline() {
        let mut out = Vec::new();
        line(&json!({"key": "k", "payload": [1, 2]}), &mut out).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "{\"key\":\"k\",\"payload\":[1,2]}\n"
        );
    }
}
