//! What the `skyloop` binary writes and prints, as documents: every JSON file of `sim`,
//! `estimate` and `run` starts with `schema_version` and names the unit of every
//! physical key; `--json` puts that document, and nothing else, on standard output;
//! no progress bar reaches a standard error that is not a terminal; `skyloop run` puts
//! its children's lines on its stderr, each whole and prefixed with its service's name;
//! `show-config` lists exactly the names it accepts.

use crate::common;

use common::{skyloop, stderr, stdout, Instance};
use serde_json::Value;

/// The schema version every document carries (services/runtime/src/results.rs).
const SCHEMA_VERSION: u64 = skyloop_runtime::results::SCHEMA_VERSION as u64;

/// The endings that name a unit, or that say the value is a ratio.
const UNIT_SUFFIXES: [&str; 16] = [
    "_m", "_m_s", "_m_s2", "_rad", "_rad_s", "_rad_s2", "_s", "_hz", "_n", "_a", "_w", "_us",
    "_ns", "_ms", "_ratio", "_m_s1_75",
];

/// Keys without a unit: names, digests, counts and groups of other keys.
const UNITLESS: [&str; 22] = [
    "schema_version",
    "scenario",
    "description",
    "law",
    "observer",
    "trajectory_digest",
    "metrics",
    "accuracy",
    "rmse",
    "rmse_above_0_5_hz",
    "truth_rms",
    "nis",
    "ticks",
    "samples",
    "sensor_seed",
    "bad_input_ticks",
    "covariance_resets",
    "ground_contact",
    "wheels",
    "station",
    "lift_off_events",
    "lift_off_events_total",
];

/// NIS statistics, χ² values and their degrees of freedom (dimensionless, documented in
/// `skyloop_observer::accuracy::NisReport`).
const NIS_KEYS: [&str; 2] = ["mean", "mean_dof"];

/// Every key of `value` (recursively) that neither names a unit nor is known unitless.
fn keys_without_unit(value: &Value, path: &str, found: &mut Vec<String>) {
    match value {
        Value::Object(fields) => {
            for (key, v) in fields {
                let known = UNITLESS.contains(&key.as_str())
                    || UNIT_SUFFIXES.iter().any(|s| key.ends_with(s))
                    || (path.ends_with(".nis") && NIS_KEYS.contains(&key.as_str()));
                if !known {
                    found.push(format!("{path}.{key}"));
                }
                keys_without_unit(v, &format!("{path}.{key}"), found);
            }
        }
        Value::Array(items) => items.iter().for_each(|v| keys_without_unit(v, path, found)),
        _ => {}
    }
}

/// Reads the JSON document at `path`, checking that `schema_version` is its first field.
fn document(path: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap();
    assert_first_field_is_the_schema_version(&text);
    serde_json::from_str(&text).unwrap()
}

fn assert_first_field_is_the_schema_version(text: &str) {
    let first = text.lines().nth(1).unwrap_or_default().trim();
    assert_eq!(
        first,
        format!("\"schema_version\": {SCHEMA_VERSION},"),
        "{text}"
    );
}

/// Standard output as the one JSON document it must be.
fn stdout_document(o: &std::process::Output) -> Value {
    let text = stdout(o);
    assert_first_field_is_the_schema_version(&text);
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {text}"))
}

/// The in-process commands and the document each writes with `--out`.
const IN_PROCESS: [(&str, &str); 2] = [("sim", "summary.json"), ("estimate", "estimate.json")];

/// Runs `command` (with `extra`) on half a second of the bump, writing to a directory of
/// `dir`; returns its output and the document `file` it wrote there.
fn bump_run(
    dir: &Instance,
    command: &str,
    file: &str,
    extra: &[&str],
) -> (std::process::Output, Value) {
    let out = dir.dir.join(command);
    let mut args = vec![command, "--scenario", "bump", "--duration", "0.5"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    let o = skyloop(&args);
    assert!(o.status.success(), "{command}: {}", stderr(&o));
    let doc = document(&out.join(file));
    (o, doc)
}

#[test]
fn sim_and_estimate_documents_are_versioned_and_every_key_names_its_unit() {
    let dir = Instance::new("outputs-docs");
    for (command, file) in IN_PROCESS {
        let (_, doc) = bump_run(&dir, command, file, &[]);
        assert_eq!(doc["schema_version"], SCHEMA_VERSION);
        let mut missing = Vec::new();
        keys_without_unit(&doc, command, &mut missing);
        assert!(missing.is_empty(), "keys without a unit: {missing:?}");
        assert!(doc["metrics"]["heave_acc_rms_m_s2"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn sim_and_estimate_json_print_their_document_alone_on_stdout() {
    let dir = Instance::new("outputs-json");
    for (command, file) in IN_PROCESS {
        let (o, written) = bump_run(&dir, command, file, &["--json"]);
        assert_eq!(stdout_document(&o), written, "{command}");
        // The human summary went to standard error.
        assert!(stderr(&o).contains("skyhook-nonlinear"), "{}", stderr(&o));
        assert!(stderr(&o).contains("wrote"), "{}", stderr(&o));
    }
    // Without --out too; the digest line of `--digest` is not on stdout either.
    let o = skyloop(&[
        "sim",
        "--scenario",
        "sine",
        "--duration",
        "0.2",
        "--json",
        "--digest",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let printed = stdout_document(&o);
    let digest = printed["trajectory_digest"].as_str().unwrap();
    assert!(
        stderr(&o).contains(&format!("digest {digest}")),
        "{}",
        stderr(&o)
    );
    // And without --json nothing of it is on stdout.
    let o = skyloop(&["sim", "--scenario", "sine", "--duration", "0.2"]);
    assert!(!stdout(&o).contains("schema_version"), "{}", stdout(&o));
}

/// A short lockstep `skyloop run --json` of a new instance for `test`.
fn short_json_run(test: &str) -> (Instance, std::process::Output) {
    let instance = Instance::new(test);
    let o = instance.run(&[
        "--lockstep",
        "--scenario",
        "bump",
        "--duration",
        "0.2",
        "--json",
    ]);
    (instance, o)
}

#[test]
fn run_json_prints_run_json_alone_on_stdout() {
    let (instance, o) = short_json_run("outputs-run");
    assert!(o.status.success(), "{}", stderr(&o));
    let mut printed = stdout_document(&o);
    // run.json itself is written by `skyloop run` (with its own schema_version).
    let text = std::fs::read_to_string(instance.dir.join("run.json")).unwrap();
    let mut written: Value = serde_json::from_str(&text).unwrap();
    for doc in [&mut printed, &mut written] {
        doc.as_object_mut().unwrap().remove("schema_version");
    }
    assert_eq!(printed, written);
    assert!(stderr(&o).contains("wrote"), "{}", stderr(&o));
}

/// The services of a run, as their lines on `skyloop run`'s stderr are prefixed.
const PREFIXED: [(&str, &str); 3] = [
    ("observer  │ ", "skyloop-observer"),
    ("controller│ ", "skyloop-controller"),
    ("plant     │ ", "skyloop-plant"),
];

#[test]
fn run_prefixes_each_childs_lines_with_its_name_on_stderr_and_never_mixes_two() {
    let (_instance, o) = short_json_run("outputs-prefix");
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    // Nothing of the children on stdout: the document alone.
    stdout_document(&o);
    for (prefix, service) in PREFIXED {
        let started = err
            .lines()
            .find(|l| l.starts_with(prefix) && l.contains(" started "))
            .unwrap_or_else(|| panic!("no `{prefix}… started` line:\n{err}"));
        // The service's own line under its own name.
        assert!(
            started.contains(&format!("service=\"{service}\"")),
            "{started}"
        );
    }
    // Per service: whether its last line was the first line of one of iceoryx2's own log
    // entries, which its console logger writes as two lines, `N [W] origin` and
    // `| message` (the second is whole only right after the first, of the same service).
    let mut iceoryx2_entry_open = [false; PREFIXED.len()];
    for line in err.lines() {
        match PREFIXED.iter().position(|(p, _)| line.starts_with(p)) {
            Some(index) => {
                let (prefix, service) = PREFIXED[index];
                let rest = &line[prefix.len()..];
                let continues_entry = std::mem::take(&mut iceoryx2_entry_open[index]);
                if rest.starts_with("| ") {
                    assert!(continues_entry, "a torn line: {line:?}");
                } else {
                    // A whole tracing line (it starts with its time stamp), or the first
                    // line of an iceoryx2 entry (its counter, then its level).
                    assert!(rest.starts_with(|c: char| c.is_ascii_digit()), "{line:?}");
                    iceoryx2_entry_open[index] = rest
                        .split_once(' ')
                        .is_some_and(|(_, after)| is_iceoryx2_level(after));
                }
                assert!(!rest.contains('│'), "two lines in one: {line:?}");
                for (_, other) in PREFIXED.iter().filter(|(_, s)| *s != service) {
                    assert!(!rest.contains(other), "{line:?}");
                }
            }
            // The CLI's own lines (human text on stderr under --json).
            None => assert!(
                ["run: ", "wrote "].iter().any(|p| line.starts_with(p)),
                "a line of no service: {line:?}\n{err}"
            ),
        }
    }
}

/// Whether `text` starts with an iceoryx2 console log level, `[T]` … `[F]` and a space.
fn is_iceoryx2_level(text: &str) -> bool {
    ["[T] ", "[D] ", "[I] ", "[W] ", "[E] ", "[F] "]
        .iter()
        .any(|level| text.starts_with(level))
}

#[test]
fn a_long_run_draws_no_progress_bar_on_a_stderr_that_is_not_a_terminal() {
    // Several wall seconds: long enough for the bar to appear on a terminal.
    let o = skyloop(&["sim", "--scenario", "iso8608", "--duration", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
    assert!(stdout(&o).contains("20000 ticks"), "{}", stdout(&o));
}

#[test]
fn show_config_lists_exactly_the_names_it_accepts() {
    let o = skyloop(&["show-config", "nosuch"]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    let (_, list) = err
        .split_once("choose one of: ")
        .unwrap_or_else(|| panic!("no list of names: {err}"));
    let names: Vec<&str> = list.trim().split(", ").collect();
    for name in ["vehicle", "controller", "budgets", "bump", "iso8608"] {
        assert!(names.contains(&name), "{name} missing from {names:?}");
    }
    for name in &names {
        let shown = skyloop(&["show-config", name]);
        assert!(shown.status.success(), "{name}: {}", stderr(&shown));
        assert!(!stdout(&shown).trim().is_empty(), "{name} shows nothing");
    }
}
