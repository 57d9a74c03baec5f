//! run.json, the document of a run: its top level is the plant's results (ticks, misses,
//! digest, metrics, latencies) with the run's `outcome`; `law` is the law the run started
//! with, `law_history` every take-over, refused swap and fault the controller recorded,
//! `final_law` the law running at the end; `services` keeps the three services' own
//! summaries whole, `rss` what the supervisor measured, and with a recorder `recording`
//! and `recorder`. Written with `schema_version` first ([`VersionFirst`]). Also the
//! readers of a run.json that replays of a loop run need ([`misses_of`], [`observer_of`]).

use crate::binaries::SERVICES;
use crate::outcome::Outcome;
use crate::plan::Plan;
use crate::recorder::recording_outcome;
use crate::supervise::RssSamples;
use crate::InstanceError;
use serde_json::Value;
use skyloop_runtime::results::SCHEMA_VERSION;
use skyloop_shared_types::config::ObserverKind;
use std::path::{Path, PathBuf};
use std::process::ExitStatus;

/// The result of a run: its run.json, and why it failed although it completed (its share
/// of missed ticks above `max_miss_ratio`), if it did.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The content of run.json.
    pub json: Value,
    /// Set when the run completed but missed more ticks than it may.
    pub failure: Option<String>,
}

impl RunResult {
    /// The run.json, or the failure as an error (after run.json was written).
    pub fn into_checked(self) -> Result<Value, InstanceError> {
        match self.failure {
            Some(reason) => Err(InstanceError::TooManyMisses(reason)),
            None => Ok(self.json),
        }
    }
}

/// run.json: the plant's summary (if it wrote one), the outcome, the other services'
/// summaries and what the supervisor measured. Returns the run's result and its outcome
/// as recorded.
pub(crate) fn assemble(
    plan: &Plan,
    run_json_path: &Path,
    outcome: &Outcome,
    rss: &RssSamples,
    recorder_status: Option<ExitStatus>,
) -> (RunResult, Outcome) {
    let read = |path: &Path| -> Option<Value> {
        let text = std::fs::read_to_string(path).ok()?;
        serde_json::from_str(&text).ok()
    };
    let plant = read(&plan.summaries[2]);
    let controller = read(&plan.summaries[1]);
    let mut run = plant.clone().unwrap_or_else(|| serde_json::json!({}));
    if let Some(top) = run.as_object_mut() {
        // The plant's own name stays in its summary under `services`.
        top.remove("service");
    }
    // The plant stops by itself at the end of the scenario; its own outcome says whether
    // it completed (it exits 1 after a completed run above the miss ratio).
    let outcome = match (outcome, run.get("outcome").and_then(Value::as_str)) {
        (Outcome::ChildFailed { name, .. }, Some("completed")) if *name == "skyloop-plant" => {
            Outcome::Completed
        }
        (o, _) => o.clone(),
    };
    run["outcome"] = Value::from(outcome.text());
    run["schema_version"] = Value::from(SCHEMA_VERSION);
    run["law"] = Value::from(plan.law.clone());
    // The controller's story of the laws (absent if it left no summary).
    let story = |key: &str| controller.as_ref().map_or(Value::Null, |c| c[key].clone());
    run["law_history"] = story("law_history");
    run["final_law"] = story("final_law");
    run["observer"] = Value::from(plan.observer.clone());
    run["instance"] = Value::from(plan.instance.clone());
    run["max_miss_ratio"] = Value::from(plan.max_miss_ratio);
    let mut services = serde_json::Map::new();
    services.insert(
        "skyloop-observer".into(),
        read(&plan.summaries[0]).unwrap_or(Value::Null),
    );
    services.insert(
        "skyloop-controller".into(),
        controller.unwrap_or(Value::Null),
    );
    services.insert("skyloop-plant".into(), plant.unwrap_or(Value::Null));
    run["services"] = Value::Object(services);
    let mut rss_json = serde_json::Map::new();
    for (i, name) in SERVICES.iter().enumerate() {
        rss_json.insert(
            name.to_string(),
            serde_json::json!({
                "after_2_s_kb": rss.early.get(i).copied().flatten(),
                "last_kb": rss.last.get(i).copied().flatten(),
            }),
        );
    }
    run["rss"] = Value::Object(rss_json);
    if let Some(r) = &plan.recorder {
        let summary = read(&r.summary);
        run["recording"] = recording_outcome(&r.file, recorder_status, summary.as_ref());
        run["recorder"] = summary.unwrap_or(Value::Null);
    }
    let failure = match (&outcome, run["ticks"].as_u64(), run["misses"].as_u64()) {
        (Outcome::Completed, Some(ticks), Some(misses)) => {
            let ratio = misses as f64 / ticks.max(1) as f64;
            (ratio > plan.max_miss_ratio).then(|| {
                format!(
                    "{misses} of {ticks} ticks missed their command ({:.3} %), more than \
                     max_miss_ratio {} allows; results in {}",
                    100.0 * ratio,
                    plan.max_miss_ratio,
                    run_json_path.display()
                )
            })
        }
        _ => None,
    };
    run["failure"] = failure.clone().map_or(Value::Null, Value::from);
    (RunResult { json: run, failure }, outcome)
}

/// A JSON object written with `schema_version` first and the other keys after it (in
/// their sorted order): a `serde_json::Value` alone would sort `schema_version` among them.
#[derive(serde::Serialize)]
pub(crate) struct VersionFirst<'a> {
    schema_version: u32,
    #[serde(flatten)]
    rest: std::collections::BTreeMap<&'a str, &'a Value>,
}

impl<'a> VersionFirst<'a> {
    pub(crate) fn of(json: &'a Value) -> Self {
        let rest = json
            .as_object()
            .map(|o| {
                o.iter()
                    .filter(|(k, _)| k.as_str() != "schema_version")
                    .map(|(k, v)| (k.as_str(), v))
                    .collect()
            })
            .unwrap_or_default();
        Self {
            schema_version: SCHEMA_VERSION,
            rest,
        }
    }
}

/// The observer a run.json records (runs before the observer existed: none).
pub fn observer_of(run: &Value) -> Result<Option<ObserverKind>, InstanceError> {
    match run.get("observer").and_then(Value::as_str) {
        None => Ok(None),
        Some(name) => name
            .parse()
            .map(Some)
            .map_err(|e: String| InstanceError::Observer(e)),
    }
}

/// The missed ticks (sorted), miss limit and safe current, A, recorded in a run.json read
/// from `source`.
pub fn misses_of(run: &Value, source: &Path) -> Result<(Vec<u64>, u32, f64), InstanceError> {
    let bad = |problem: String| InstanceError::RunJson {
        source_path: PathBuf::from(source),
        problem,
        source: None,
    };
    let field = |name: &str| {
        run.get(name)
            .ok_or_else(|| bad(format!("no field `{name}`")))
    };
    let mut ticks: Vec<u64> = field("missed_ticks")?
        .as_array()
        .ok_or_else(|| bad("`missed_ticks` is not an array".into()))?
        .iter()
        .map(|v| {
            v.as_u64()
                .ok_or_else(|| bad("`missed_ticks` holds a non-integer".into()))
        })
        .collect::<Result<_, _>>()?;
    ticks.sort_unstable();
    let limit = field("miss_limit_ticks")?
        .as_u64()
        .ok_or_else(|| bad("bad `miss_limit_ticks`".into()))?;
    let limit = u32::try_from(limit).map_err(|e| InstanceError::RunJson {
        source_path: PathBuf::from(source),
        problem: "`miss_limit_ticks` out of range".into(),
        source: Some(e),
    })?;
    let safe = field("safe_current_a")?
        .as_f64()
        .ok_or_else(|| bad("bad `safe_current_a`".into()))?;
    Ok((ticks, limit, safe))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_misses_come_back_sorted_with_their_limit_and_safe_current() {
        let run = json!({"missed_ticks": [9, 3, 5], "miss_limit_ticks": 4, "safe_current_a": 0.5});
        let (ticks, limit, safe) = misses_of(&run, Path::new("r/run.json")).unwrap();
        assert_eq!((ticks, limit, safe), (vec![3, 5, 9], 4, 0.5));
    }

    #[test]
    fn a_missing_or_bad_field_names_the_file_and_the_field() {
        let e = misses_of(&json!({}), Path::new("r/run.json")).unwrap_err();
        assert_eq!(e.to_string(), "r/run.json: no field `missed_ticks`");
        let run =
            json!({"missed_ticks": [], "miss_limit_ticks": 1u64 << 40, "safe_current_a": 0.5});
        let e = misses_of(&run, Path::new("r/run.json")).unwrap_err();
        assert_eq!(e.to_string(), "r/run.json: `miss_limit_ticks` out of range");
        assert!(std::error::Error::source(&e).is_some());
    }

    #[test]
    fn the_observer_is_read_back_and_an_old_run_has_none() {
        assert_eq!(observer_of(&json!({})).unwrap(), None);
        assert_eq!(
            observer_of(&json!({"observer": "truth"})).unwrap(),
            Some(ObserverKind::Truth)
        );
        assert!(observer_of(&json!({"observer": "crystal-ball"})).is_err());
    }

    #[test]
    fn schema_version_is_written_first_and_once() {
        let run = json!({"ticks": 3, "schema_version": 1, "a": true});
        let text = serde_json::to_string(&VersionFirst::of(&run)).unwrap();
        assert_eq!(
            text,
            format!("{{\"schema_version\":{SCHEMA_VERSION},\"a\":true,\"ticks\":3}}")
        );
    }
}
