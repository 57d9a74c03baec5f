//! `skyloop law swap|status`: the operator's handle on the control law of a running
//! controller. Builds a [`LawRequest`] from the command line (the law's name or absolute
//! path, the parameter file's content), sends it to the controller's law manager with
//! [`LawControlClient`] and prints the reply; everything that can be checked here (an
//! unreadable or oversized parameter file, a name that does not fit) is refused before
//! anything is sent. The loop's iceoryx2 root is found as for `skyloop top`
//! ([`crate::reach`]): as root on a systemd host it is `/run/skyloop`, opened as its owner.

use crate::args::{LawStatusArgs, LawSwapArgs, LawTargetArgs};
use crate::output::{print_document, say, say_err, say_raw};
use anyhow::{bail, Context, Result};
use serde_json::Value;
use skyloop_runtime::law_control::{parse_status, status_request, ControlError, LawControlClient};
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::{FixedText, LawOutcome, LawReply, LawRequest, LawRequestKind};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The iceoryx2 node name of the CLI in the loop's instance.
const NODE_NAME: &str = "skyloop-law";

/// The command has printed its outcome itself (`rejected: …`); exit 1 without more.
#[derive(Debug, thiserror::Error)]
#[error("the request was refused")]
pub struct Reported;

/// `skyloop law swap`.
pub fn swap(args: &LawSwapArgs) -> Result<()> {
    let request = swap_request(args)?;
    let instance = instance(&args.target)?;
    let reply = ask(&instance, &request, &args.target)?;
    let text = reply_text(&reply)?;
    match reply.outcome {
        LawOutcome::Accepted => {
            say!("accepted: {text} took over at tick {}", reply.tick)?;
            Ok(())
        }
        LawOutcome::Rejected => {
            say_err!("rejected: {text}");
            Err(Reported.into())
        }
        LawOutcome::BadRequest => {
            bail!("the controller of instance `{instance}` could not read the request: {text}")
        }
        LawOutcome::Status => {
            bail!("the controller of instance `{instance}` answered a swap with a status")
        }
    }
}

/// `skyloop law status`.
pub fn status(args: &LawStatusArgs) -> Result<()> {
    let instance = instance(&args.target)?;
    let reply = ask(&instance, &status_request(), &args.target)?;
    let status = parse_status(&instance, &reply)?;
    if args.json {
        print_document(&status.document)?;
    } else {
        say_raw!("{}", summary(&status.document, status.tick))?;
    }
    Ok(())
}

/// The instance asked: `--instance`, else the loop configuration's (as `skyloop run`).
fn instance(target: &LawTargetArgs) -> Result<String> {
    match &target.instance {
        Some(instance) => Ok(instance.clone()),
        None => Ok(embedded::loop_or_file(target.loop_config.as_deref())?.instance),
    }
}

/// The swap request of the command line, checked before anything is sent.
fn swap_request(args: &LawSwapArgs) -> Result<LawRequest> {
    let cwd = std::env::current_dir().context("cannot read the current directory")?;
    let law = law_spec(&args.law, &cwd)?;
    let law = FixedText::new(&law, "the law's name or path").map_err(anyhow::Error::new)?;
    let (params, params_origin) = match &args.params {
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

/// `--law` as sent: a value with a '/' is a path, made absolute against `cwd` (the
/// controller has another working directory); a bare word is a plugin name, sent as is.
fn law_spec(law: &str, cwd: &Path) -> Result<String> {
    if law.is_empty() {
        bail!("--law is empty: give a law plugin's name or a path to a law library");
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
    absolute
        .to_str()
        .map(str::to_string)
        .with_context(|| format!("the law path `{}` is not UTF-8", absolute.display()))
}

/// The content and the name (as given) of the parameter file.
fn params_file(
    path: &Path,
) -> Result<(
    FixedText<{ skyloop_shared_types::messages::LAW_PARAMS_BYTES }>,
    FixedText<{ skyloop_shared_types::messages::LAW_PARAMS_ORIGIN_BYTES }>,
)> {
    let shown = path.display().to_string();
    let content = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the parameter file `{shown}`"))?;
    let params = FixedText::new(&content, "its content")
        .with_context(|| format!("the parameter file `{shown}` is too large to send"))?;
    let origin = FixedText::new(&shown, "the parameter file's name")
        .with_context(|| format!("the parameter file name `{shown}` is too long to send"))?;
    Ok((params, origin))
}

/// Sends `request` to the controller of `instance` and waits for its reply.
fn ask(instance: &str, request: &LawRequest, target: &LawTargetArgs) -> Result<LawReply> {
    let timeout = Duration::from_millis(target.timeout_ms);
    // The loop's root, and the right to open it (root becomes the root's owner).
    let reached = crate::reach::reach(Some(instance))?;
    let answer = {
        let ipc = Ipc::new(instance, NODE_NAME)?;
        // A caller beyond the service's client slots waits for one (within the same
        // timeout) instead of failing: concurrent `law` commands are served in turn.
        let deadline = std::time::Instant::now() + timeout;
        LawControlClient::connect(&ipc, deadline).and_then(|client| {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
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
        ControlError::NoController { .. } => match &reached.hint {
            Some(hint) => anyhow::anyhow!("{e}; {hint}"),
            None => e.into(),
        },
        // They name the instance already.
        ControlError::Timeout { .. } | ControlError::Busy { .. } => e.into(),
        e => {
            anyhow::Error::new(e).context(format!("asking the controller of instance `{instance}`"))
        }
    })
}

/// The reply's text, or why it is unreadable.
fn reply_text(reply: &LawReply) -> Result<&str> {
    reply
        .text
        .as_str()
        .map_err(|e| anyhow::anyhow!("the controller's reply is unreadable: {e}"))
}

/// A short human summary of a status: one `key: value` line per top-level field (text
/// unquoted, nested values as compact JSON), with the reply's tick unless the status has
/// its own.
fn summary(status: &Value, tick: u64) -> String {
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
        assert!(law_spec("", cwd).is_err());
    }

    #[test]
    fn the_summary_prints_one_line_per_field_and_nested_values_compactly() {
        let status: Value = serde_json::from_str(
            r#"{"law": "passive", "swaps": 2, "ok": true, "params": {"gain": 1.5, "on": [1, 2]}}"#,
        )
        .unwrap();
        let text = summary(&status, 99);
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
        assert_eq!(summary(&own, 99), "tick: 5\n");
    }
}
