//! One run of an instance, start to end: the plan is checked ([`crate::plan`]), the
//! instance claimed ([`crate::claim`]); the recorder (with `record`) starts first, then
//! the observer and the controller, then the plant, which runs the scenario and exits;
//! the others are then stopped with SIGTERM. A child that dies early, Ctrl-C and SIGTERM
//! stop the rest, and run.json is written whatever happened once a process has started
//! ([`crate::run_json`]). At the end the resources of any process that died are
//! reclaimed. The caller says the [`FinishedRun::summary`] and then asks
//! [`FinishedRun::into_completed`] whether the run completed.

use crate::binaries::{label, SERVICES};
use crate::child::Service;
use crate::claim::{claim_instance, reclaim_dead_nodes};
use crate::options::RunOptions;
use crate::outcome::Outcome;
use crate::plan::plan;
use crate::recorder::{recording_not_started, start_recorder, RECORDER_GRACE};
use crate::run_json::{assemble, RunResult, VersionFirst};
use crate::supervise::{supervise, RssSamples};
use crate::InstanceError;
use skyloop_runtime::results::{write_json, SCHEMA_VERSION};
use skyloop_runtime::shutdown::Shutdown;
use std::path::PathBuf;

/// A run that got as far as writing its run.json.
#[derive(Debug, Clone)]
pub struct FinishedRun {
    /// How it ended, as run.json's `outcome` says.
    pub outcome: Outcome,
    /// run.json, and the miss-ratio failure of a completed run.
    pub result: RunResult,
    /// Where run.json was written.
    pub run_json: PathBuf,
}

impl FinishedRun {
    /// The two lines `skyloop run` says at the end (without a final newline): the outcome,
    /// ticks, clock, misses, late, safe-state ticks, foreign commands and digest; then
    /// where run.json is.
    pub fn summary(&self) -> String {
        let j = &self.result.json;
        format!(
            "run: {}, {} ticks ({}), misses {}, late {}, safe-state ticks {}, foreign commands {}, digest {}\nwrote {}",
            self.outcome.text(),
            j["ticks"],
            j["clock"].as_str().unwrap_or("?"),
            j["misses"],
            j["late"],
            j["safe_state_ticks"],
            j["foreign_commands"],
            j["trajectory_digest"].as_str().unwrap_or("?"),
            self.run_json.display()
        )
    }

    /// The result of a run that completed and whose recording (if any) finished; else
    /// why not. The miss-ratio failure stays in [`RunResult::failure`].
    pub fn into_completed(self) -> Result<RunResult, InstanceError> {
        if self.outcome != Outcome::Completed {
            return Err(InstanceError::NotCompleted {
                outcome: self.outcome.text(),
                run_json: self.run_json,
            });
        }
        let recording = &self.result.json["recording"];
        match recording["state"].as_str() {
            None | Some("finished") => Ok(self.result),
            Some(state) => Err(InstanceError::RecordingUnfinished {
                state: state.to_string(),
                part: recording["part"].as_str().map(str::to_string),
                run_json: self.run_json,
            }),
        }
    }
}

/// Runs one instance as `options` says and writes run.json whatever happens once a
/// process has started. An error means run.json was not written, or (the recorder did
/// not start: [`InstanceError::NothingStarted`]) says only that nothing started.
pub fn run(options: &RunOptions) -> Result<FinishedRun, InstanceError> {
    let plan = plan(options)?;
    let claim = claim_instance(&plan.instance)?;
    let shutdown = Shutdown::install().map_err(InstanceError::Signals)?;
    let run_json = options.run_json_path();
    for stale in plan.summaries.iter().chain([&run_json]) {
        let _ = std::fs::remove_file(stale);
    }

    if let Some(r) = &plan.recorder {
        let _ = std::fs::remove_file(&r.summary);
    }
    // The recorder first: subscribed before any service starts.
    let mut recorder = match &plan.recorder {
        None => None,
        Some(r) => match start_recorder(r) {
            Ok(s) => Some(s),
            Err(e) => {
                drop(claim);
                reclaim_dead_nodes(&plan.instance);
                let json = serde_json::json!({
                    "schema_version": SCHEMA_VERSION,
                    "outcome": "not-started",
                    "instance": plan.instance,
                    "recording": recording_not_started(&error_chain(&e)),
                });
                write_json(&run_json, &VersionFirst::of(&json))?;
                return Err(InstanceError::NothingStarted {
                    run_json,
                    source: Box::new(e),
                });
            }
        },
    };
    let mut services: Vec<Service> = Vec::with_capacity(3);
    let mut started = Ok(());
    for (name, child_args) in SERVICES.iter().zip(&plan.children) {
        match Service::spawn(name, label(name), child_args) {
            Ok(s) => services.push(s),
            Err(e) => {
                started = Err(e);
                break;
            }
        }
    }
    let mut rss = RssSamples::default();
    // A failure to supervise still stops the children below before it is reported.
    let outcome = match &started {
        Ok(()) => supervise(&mut services, recorder.as_mut(), &shutdown, &mut rss),
        Err(_) => Ok(Outcome::Interrupted),
    };
    // The others first: the plant's summary is written as it stops.
    for s in services.iter_mut() {
        s.terminate();
    }
    for s in services.iter_mut() {
        s.stop();
    }
    // Last: it writes out what the loop published before it stopped.
    if let Some(r) = recorder.as_mut() {
        r.stop_within(RECORDER_GRACE);
    }
    // Every child has exited: their last lines, before anything of ours that follows.
    for s in services.iter_mut().chain(recorder.as_mut()) {
        s.finish_output();
    }
    // Released first: the clean-up does nothing while a claim of the instance is held.
    drop(claim);
    reclaim_dead_nodes(&plan.instance);
    started?;
    let outcome = outcome?;

    let recorder_status = recorder.as_ref().and_then(|r| r.status);
    let (result, outcome) = assemble(&plan, &run_json, &outcome, &rss, recorder_status);
    write_json(&run_json, &VersionFirst::of(&result.json))?;
    Ok(FinishedRun {
        outcome,
        result,
        run_json,
    })
}

/// `error` and its causes, `: `-separated (as `{:#}` of the CLI's errors prints them).
fn error_chain(error: &(dyn std::error::Error + 'static)) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn finished(outcome: Outcome, json: serde_json::Value) -> FinishedRun {
        FinishedRun {
            outcome,
            result: RunResult {
                json,
                failure: None,
            },
            run_json: PathBuf::from("out/run.json"),
        }
    }

    #[test]
    fn the_summary_says_the_outcome_and_the_counts_then_where_run_json_is() {
        let run = finished(
            Outcome::Completed,
            json!({"ticks": 10, "clock": "monotonic", "misses": 1, "late": 0,
                   "safe_state_ticks": 0, "foreign_commands": 0, "trajectory_digest": "ab"}),
        );
        assert_eq!(
            run.summary(),
            "run: completed, 10 ticks (monotonic), misses 1, late 0, safe-state ticks 0, \
             foreign commands 0, digest ab\nwrote out/run.json"
        );
    }

    #[test]
    fn only_a_completed_run_with_a_finished_recording_is_completed() {
        assert!(finished(Outcome::Completed, json!({}))
            .into_completed()
            .is_ok());
        let e = finished(Outcome::Interrupted, json!({}))
            .into_completed()
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "the run did not complete: interrupted; what it has is in out/run.json"
        );
        let e = finished(
            Outcome::Completed,
            json!({"recording": {"state": "recorder-died", "part": "x.mcap.part"}}),
        )
        .into_completed()
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "the run completed but its recording did not: recorder-died (what it wrote is in \
             x.mcap.part); see `recording` in out/run.json"
        );
    }

    #[test]
    fn the_chain_of_an_error_is_its_causes_in_order() {
        let e = InstanceError::Spawn {
            name: "skyloop",
            source: std::io::Error::other("no such file"),
        };
        assert_eq!(error_chain(&e), "cannot start skyloop: no such file");
    }
}
