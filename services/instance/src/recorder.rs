//! The flight recorder beside a run (`record`): started first and waited for until it has
//! subscribed, so that the services' start events reach it; at the end, run.json's
//! `recording` says what became of the recording ([`recording_outcome`]: `finished`,
//! `recorder-died`, `recorder-failed`, `not-started`). A recorder that dies does not stop
//! the loop.

use crate::child::Service;
use crate::outcome::signal_name;
use crate::plan::RecorderPlan;
use crate::InstanceError;
use serde_json::Value;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::time::{Duration, Instant};

/// How long the flight recorder gets to write out what it holds after SIGTERM (a
/// lockstep run outpaces its writer: its queue may hold a few seconds of the loop).
pub const RECORDER_GRACE: Duration = Duration::from_secs(120);

/// How long the run waits for the recorder to subscribe.
pub const RECORDER_START: Duration = Duration::from_secs(30);

/// Starts the recorder and waits until it has subscribed (its ready file).
pub(crate) fn start_recorder(r: &RecorderPlan) -> Result<Service, InstanceError> {
    let _ = std::fs::remove_file(&r.ready_file);
    let mut s = Service::spawn("skyloop", "recorder", &r.args)?;
    let start = Instant::now();
    while !r.ready_file.exists() {
        if let Some(status) = s.poll()? {
            s.finish_output();
            return Err(InstanceError::RecorderStopped(status));
        }
        if start.elapsed() > RECORDER_START {
            s.stop();
            s.finish_output();
            return Err(InstanceError::RecorderSlow(RECORDER_START.as_secs()));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = std::fs::remove_file(&r.ready_file);
    Ok(s)
}

/// run.json's `recording` when the recorder could not start: `{"state": "not-started",
/// "reason": …}`.
pub(crate) fn recording_not_started(reason: &str) -> Value {
    serde_json::json!({ "state": "not-started", "reason": reason })
}

/// run.json's `recording`: what became of the recording `file`, from how the recorder
/// exited and its summary.
/// - `{"state": "finished", "path", "bytes", "segments": [{path, bytes, first_tick,
///   end_tick, cut}], "files": [...]}`: it stopped cleanly;
/// - `{"state": "recorder-died", "signal": "SIGKILL", "part": "x.mcap.part" | null}`:
///   killed; `part` is the unfinished file it leaves (readable up to its last chunk);
/// - `{"state": "recorder-failed", "exit_status": N, "error": …}`: it failed;
/// - `{"state": "not-started", "reason"}` ([`recording_not_started`]).
pub(crate) fn recording_outcome(
    file: &Path,
    status: Option<ExitStatus>,
    summary: Option<&Value>,
) -> Value {
    let part = |path: &Path| {
        let part = skyloop_recording::part_path(path);
        part.exists().then(|| part.display().to_string())
    };
    // The unfinished file: the single file's, or the newest segment's.
    let unfinished = || {
        part(file).or_else(|| {
            let dir = file.parent().filter(|d| !d.as_os_str().is_empty())?;
            let stem = file.file_stem()?.to_string_lossy().into_owned();
            let mut parts: Vec<PathBuf> = std::fs::read_dir(dir)
                .ok()?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                        n.starts_with(&format!("{stem}-")) && n.ends_with(".mcap.part")
                    })
                })
                .collect();
            parts.sort();
            parts.pop().map(|p| p.display().to_string())
        })
    };
    match status {
        None => {
            serde_json::json!({ "state": "recorder-died", "signal": Value::Null, "part": unfinished() })
        }
        Some(s) if s.signal().is_some() => {
            let signal = signal_name(s.signal().unwrap_or(0));
            serde_json::json!({ "state": "recorder-died", "signal": signal, "part": unfinished() })
        }
        Some(s) if s.success() && summary.is_some_and(|j| j["outcome"] != "failed") => {
            let j = summary.cloned().unwrap_or(Value::Null);
            serde_json::json!({
                "state": "finished",
                "path": file.display().to_string(),
                "bytes": j["bytes"],
                "files": j["files"],
                "segments": j["segments"],
            })
        }
        Some(s) => serde_json::json!({
            "state": "recorder-failed",
            "exit_status": s.code(),
            "error": summary.map_or(Value::Null, |j| j["failure"].clone()),
            "part": unfinished(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn exited(code: i32) -> ExitStatus {
        ExitStatus::from_raw(code << 8)
    }

    #[test]
    fn a_clean_exit_with_a_summary_is_a_finished_recording() {
        let summary =
            json!({"outcome": "finished", "bytes": 42, "files": ["a.mcap"], "segments": []});
        let r = recording_outcome(Path::new("a.mcap"), Some(exited(0)), Some(&summary));
        assert_eq!(r["state"], "finished");
        assert_eq!(r["path"], "a.mcap");
        assert_eq!(r["bytes"], 42);
    }

    #[test]
    fn a_kill_is_a_death_with_its_signal_and_a_failure_keeps_its_reason() {
        let r = recording_outcome(Path::new("a.mcap"), Some(ExitStatus::from_raw(9)), None);
        assert_eq!(r["state"], "recorder-died");
        assert_eq!(r["signal"], "SIGKILL");
        let summary = json!({"outcome": "failed", "failure": "disk full"});
        let r = recording_outcome(Path::new("a.mcap"), Some(exited(1)), Some(&summary));
        assert_eq!(r["state"], "recorder-failed");
        assert_eq!(r["exit_status"], 1);
        assert_eq!(r["error"], "disk full");
    }
}
