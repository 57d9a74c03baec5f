//! The operator's side of the law-control service (`skyloop law swap|status`): the swap
//! request built from what an operator gives (the law's name or path, a parameter file),
//! checked before anything is sent (an unreadable or oversized parameter file, a name that
//! does not fit), the question put to a running controller — its iceoryx2 root found and
//! opened as for `skyloop top` ([`crate::guard::reach`]), a client slot waited for — and
//! the reading of its answer. Here, beside [`LawControlClient`], so that the CLI only maps
//! a command line onto it and prints.

use super::{parse_status, status_request, ControlError, LawControlClient, LawStatus, StatusError};
use crate::guard::reach::{reach, ReachError};
use crate::ports::{remove_instance_leftovers, Ipc, PortError};
use serde_json::Value;
use skyloop_shared_types::messages::{
    FixedText, LawOutcome, LawReply, LawRequest, LawRequestKind, TextTooLong, LAW_PARAMS_BYTES,
    LAW_PARAMS_ORIGIN_BYTES,
};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The iceoryx2 node name of the operator's client in the loop's instance.
pub const NODE_NAME: &str = "skyloop-law";

/// Why a swap request cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum SwapRequestError {
    /// The working directory (to make a relative law path absolute) cannot be read.
    #[error("cannot read the current directory")]
    CurrentDir(#[source] std::io::Error),
    /// No law given.
    #[error("--law is empty: give a law plugin's name or a path to a law library")]
    EmptyLaw,
    /// A law path that is no UTF-8.
    #[error("the law path `{}` is not UTF-8", .0.display())]
    NotUtf8(PathBuf),
    /// The law's name or path does not fit the request.
    #[error(transparent)]
    LawTooLong(TextTooLong),
    /// The parameter file cannot be read.
    #[error("cannot read the parameter file `{shown}`")]
    ReadParams {
        /// The file, as given.
        shown: String,
        /// Why not.
        #[source]
        source: std::io::Error,
    },
    /// The parameter file does not fit the request.
    #[error("the parameter file `{shown}` is too large to send")]
    ParamsTooLarge {
        /// The file, as given.
        shown: String,
        /// By how much.
        #[source]
        source: TextTooLong,
    },
    /// The parameter file's name does not fit the request.
    #[error("the parameter file name `{shown}` is too long to send")]
    OriginTooLong {
        /// The file, as given.
        shown: String,
        /// By how much.
        #[source]
        source: TextTooLong,
    },
}

/// Why a controller gave no reply.
#[derive(Debug, thiserror::Error)]
pub enum AskError {
    /// The loop's root cannot be reached.
    #[error(transparent)]
    Reach(#[from] ReachError),
    /// Our iceoryx2 node cannot be made.
    #[error(transparent)]
    Node(#[from] PortError),
    /// No controller serves the instance (with where else to look, when known).
    #[error("{error}{}", .hint.as_ref().map(|h| format!("; {h}")).unwrap_or_default())]
    NoController {
        /// The client's error (naming the instance; boxed, as in every variant: a
        /// control error is large).
        error: Box<ControlError>,
        /// [`crate::guard::reach::Reached::hint`].
        hint: Option<String>,
    },
    /// The controller did not answer in time, or every client slot stayed taken.
    #[error(transparent)]
    Unanswered(Box<ControlError>),
    /// Anything else the client met.
    #[error("asking the controller of instance `{instance}`")]
    Client {
        /// The instance asked.
        instance: String,
        /// What went wrong.
        #[source]
        source: Box<ControlError>,
    },
}

/// Why a swap did not happen.
#[derive(Debug, thiserror::Error)]
pub enum SwapError {
    /// No reply.
    #[error(transparent)]
    Ask(#[from] AskError),
    /// The reply's text cannot be read.
    #[error("the controller's reply is unreadable: {0}")]
    Unreadable(&'static str),
    /// The controller refused the law (its reason).
    #[error("rejected: {0}")]
    Rejected(String),
    /// The controller could not read the request.
    #[error("the controller of instance `{instance}` could not read the request: {text}")]
    BadRequest {
        /// The instance asked.
        instance: String,
        /// Its reason.
        text: String,
    },
    /// The controller answered with a status.
    #[error("the controller of instance `{instance}` answered a swap with a status")]
    AnsweredStatus {
        /// The instance asked.
        instance: String,
    },
}

/// Why no status came.
#[derive(Debug, thiserror::Error)]
pub enum LawStatusError {
    /// No reply.
    #[error(transparent)]
    Ask(#[from] AskError),
    /// A reply without a status.
    #[error(transparent)]
    Status(#[from] StatusError),
}

/// An accepted swap.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Accepted {
    /// The controller's text (the law that took over).
    pub text: String,
    /// The tick it took over at.
    pub tick: u64,
}

/// The swap request of `law` (a plugin name, or a path: made absolute against the
/// working directory) with the content of `params` (a parameter file), checked.
pub fn swap_request(law: &str, params: Option<&Path>) -> Result<LawRequest, SwapRequestError> {
    let cwd = std::env::current_dir().map_err(SwapRequestError::CurrentDir)?;
    let law = law_spec(law, &cwd)?;
    let law =
        FixedText::new(&law, "the law's name or path").map_err(SwapRequestError::LawTooLong)?;
    let (params, params_origin) = match params {
        None => (FixedText::EMPTY, FixedText::EMPTY),
        Some(path) => params_file(path)?,
    };
    Ok(LawRequest {
        kind: LawRequestKind::Swap,
        law,
        params,
        params_origin,
    })
}

/// The law as sent: a value with a '/' is a path, made absolute against `cwd` (the
/// controller has another working directory); a bare word is a plugin name, sent as is.
fn law_spec(law: &str, cwd: &Path) -> Result<String, SwapRequestError> {
    if law.is_empty() {
        return Err(SwapRequestError::EmptyLaw);
    }
    if !law.contains('/') {
        return Ok(law.to_string());
    }
    let path = Path::new(law);
    let absolute: PathBuf = if path.is_absolute() {
        path.to_path_buf()
    } else {
        cwd.join(path)
    };
    match absolute.to_str() {
        Some(text) => Ok(text.to_string()),
        None => Err(SwapRequestError::NotUtf8(absolute)),
    }
}

/// The content and the name (as given) of the parameter file.
fn params_file(
    path: &Path,
) -> Result<
    (
        FixedText<LAW_PARAMS_BYTES>,
        FixedText<LAW_PARAMS_ORIGIN_BYTES>,
    ),
    SwapRequestError,
> {
    let shown = path.display().to_string();
    let content = match std::fs::read_to_string(path) {
        Ok(content) => content,
        Err(source) => return Err(SwapRequestError::ReadParams { shown, source }),
    };
    let params = match FixedText::new(&content, "its content") {
        Ok(params) => params,
        Err(source) => return Err(SwapRequestError::ParamsTooLarge { shown, source }),
    };
    let origin = match FixedText::new(&shown, "the parameter file's name") {
        Ok(origin) => origin,
        Err(source) => return Err(SwapRequestError::OriginTooLong { shown, source }),
    };
    Ok((params, origin))
}

/// Sends `request` to the controller of `instance` and waits at most `timeout` for its
/// reply (a free client slot included: concurrent callers are served in turn). The loop's
/// root is reached first ([`reach`], its notices on `diagnostics`).
pub fn ask(
    instance: &str,
    request: &LawRequest,
    timeout: Duration,
    diagnostics: &mut dyn Write,
) -> Result<LawReply, AskError> {
    // The loop's root, and the right to open it (root becomes the root's owner).
    let reached = reach(Some(instance), diagnostics)?;
    let answer = {
        let ipc = Ipc::new(instance, NODE_NAME)?;
        let deadline = Instant::now() + timeout;
        LawControlClient::connect(&ipc, deadline).and_then(|client| {
            let left = deadline.saturating_duration_since(Instant::now());
            client.request(request, left.max(Duration::from_millis(1)))
        })
    };
    if let Err(ControlError::NoController { .. }) = &answer {
        // Our node is gone; if no process of the instance is alive either (a mistyped or
        // stopped instance), remove the management file that creating the node left in
        // /dev/shm. A no-op while any process of the instance runs.
        let _ = remove_instance_leftovers(instance);
    }
    answer.map_err(|e| match e {
        ControlError::NoController { .. } => AskError::NoController {
            error: Box::new(e),
            hint: reached.hint,
        },
        // They name the instance already.
        ControlError::Timeout { .. } | ControlError::Busy { .. } => {
            AskError::Unanswered(Box::new(e))
        }
        source => AskError::Client {
            instance: instance.to_string(),
            source: Box::new(source),
        },
    })
}

/// Asks the controller of `instance` to swap to the law of `request`
/// ([`swap_request`]); [`SwapError::Rejected`] carries the controller's reason.
pub fn swap(
    instance: &str,
    request: &LawRequest,
    timeout: Duration,
    diagnostics: &mut dyn Write,
) -> Result<Accepted, SwapError> {
    let reply = ask(instance, request, timeout, diagnostics)?;
    let text = reply.text.as_str().map_err(SwapError::Unreadable)?;
    match reply.outcome {
        LawOutcome::Accepted => Ok(Accepted {
            text: text.to_string(),
            tick: reply.tick,
        }),
        LawOutcome::Rejected => Err(SwapError::Rejected(text.to_string())),
        LawOutcome::BadRequest => Err(SwapError::BadRequest {
            instance: instance.to_string(),
            text: text.to_string(),
        }),
        LawOutcome::Status => Err(SwapError::AnsweredStatus {
            instance: instance.to_string(),
        }),
    }
}

/// The law status of the controller of `instance`.
pub fn status(
    instance: &str,
    timeout: Duration,
    diagnostics: &mut dyn Write,
) -> Result<LawStatus, LawStatusError> {
    let reply = ask(instance, &status_request(), timeout, diagnostics)?;
    Ok(parse_status(instance, &reply)?)
}

/// A short human summary of a status: one `key: value` line per top-level field (text
/// unquoted, nested values as compact JSON), with the reply's tick unless the status has
/// its own.
pub fn status_summary(status: &Value, tick: u64) -> String {
    let Value::Object(fields) = status else {
        return format!("{status}\n");
    };
    let mut out = String::new();
    if !fields.contains_key("tick") {
        out.push_str(&format!("tick: {tick}\n"));
    }
    for (key, value) in fields {
        match value {
            Value::String(s) => out.push_str(&format!("{key}: {s}\n")),
            other => out.push_str(&format!("{key}: {other}\n")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bare_word_is_a_name_and_a_relative_path_becomes_absolute() {
        let cwd = Path::new("/home/op/work");
        assert_eq!(law_spec("passive", cwd).unwrap(), "passive");
        assert_eq!(
            law_spec("./target/libfoo.so", cwd).unwrap(),
            "/home/op/work/./target/libfoo.so"
        );
        assert_eq!(
            law_spec("laws/libbar.so", cwd).unwrap(),
            "/home/op/work/laws/libbar.so"
        );
        assert_eq!(law_spec("/opt/l.so", cwd).unwrap(), "/opt/l.so");
        assert!(matches!(law_spec("", cwd), Err(SwapRequestError::EmptyLaw)));
    }

    #[test]
    fn the_summary_prints_one_line_per_field_and_nested_values_compactly() {
        let status: Value = serde_json::from_str(
            r#"{"law": "passive", "swaps": 2, "ok": true, "params": {"gain": 1.5, "on": [1, 2]}}"#,
        )
        .unwrap();
        let text = status_summary(&status, 99);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "tick: 99");
        assert!(lines.contains(&"law: passive"), "{text}");
        assert!(lines.contains(&"swaps: 2"), "{text}");
        assert!(lines.contains(&"ok: true"), "{text}");
        assert!(
            lines.contains(&r#"params: {"gain":1.5,"on":[1,2]}"#),
            "{text}"
        );
        assert_eq!(lines.len(), 5);
        // A status with its own tick is not given a second one.
        let own: Value = serde_json::from_str(r#"{"tick": 5}"#).unwrap();
        assert_eq!(status_summary(&own, 99), "tick: 5\n");
    }

    #[test]
    fn an_oversized_parameter_file_is_refused_before_anything_is_sent() {
        let dir = std::env::temp_dir().join(format!("skyloop-law-operator-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.ron");
        std::fs::write(&big, "x".repeat(LAW_PARAMS_BYTES + 1)).unwrap();
        let refused = swap_request("passive", Some(&big));
        let missing = swap_request("passive", Some(&dir.join("absent.ron")));
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(
            matches!(refused, Err(SwapRequestError::ParamsTooLarge { .. })),
            "{refused:?}"
        );
        assert!(
            matches!(missing, Err(SwapRequestError::ReadParams { .. })),
            "{missing:?}"
        );
        let request = swap_request("passive", None).unwrap();
        assert_eq!(request.kind, LawRequestKind::Swap);
        assert_eq!(request.law.as_str(), Ok("passive"));
    }
}
