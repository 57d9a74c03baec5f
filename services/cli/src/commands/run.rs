//! `skyloop run`: starts the three services as child processes, supervises them and
//! writes `run.json`. Everything is checked before a process starts — the configurations,
//! the scenario's overrides, a run of at least one tick, that `--out` is writable, that
//! the IPC root and the instance's files are safe, and that no other process holds the
//! instance (the supervisor takes the instance's `run` claim and finds every service role
//! free; each service then takes its own). The observer and the controller start first;
//! the plant waits for them, runs the scenario and exits; then the others are stopped
//! with SIGTERM. A child that dies early, Ctrl-C and SIGTERM stop the rest, and run.json
//! is written whatever happened, with an `outcome` (`completed`, `interrupted`,
//! `child-died: NAME (SIGNAL)`, `child-failed: NAME (exit status N)`) and every summary
//! the services left. At the end the resources of any process that died are reclaimed.
//! Each child's standard output and error come out on this process's standard error, line
//! by line, prefixed with its name (`plant     │ …`, [`super::child_output`]); none of it
//! reaches standard output, which `--json` keeps for run.json's document.
//!
//! run.json starts with `schema_version`; its top level is the plant's results (ticks,
//! misses, digest, metrics, latencies) with the run's `outcome`; `law` is the law the run
//! started with, `law_history` every take-over (tick, from, to, cause, plugin), refused
//! swap and fault the controller recorded, `final_law` the law running at the end; and
//! `services` keeps the three services' own summaries whole.
//!
//! With `--record FILE` the flight recorder (`skyloop record`) starts first, its path
//! checked like `--out` before anything starts (its directory exists and takes a file,
//! not a directory, no existing recording unless `--overwrite`: a usage error, exit 2).
//! The supervisor watches it as it watches the services: a recorder that dies does not
//! stop the loop, but run.json's `recording` says what became of the recording
//! ([`recording_outcome`]: `finished`, `recorder-died`, `recorder-failed`,
//! `not-started`) and the run exits 1 unless the recording finished.

use super::child_output::{self, Forwarder};
use crate::args::RunArgs;
use crate::output::{say, say_err};
use anyhow::{bail, Context, Result};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use serde_json::Value;
use skyloop_controller::law_spec::LawSpec;
use skyloop_model::checks::{check_loop_setup, LoopSetup};
use skyloop_model::sim::tick_count;
use skyloop_runtime::guard::ipc_root::IpcRoot;
use skyloop_runtime::guard::{claim, file_audit};
use skyloop_runtime::ports::remove_instance_leftovers;
use skyloop_runtime::results::{probe_writable, write_json, SCHEMA_VERSION};
use skyloop_runtime::service::SUPERVISED_ENV;
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::config::{check_keyframe_period, embedded};
use skyloop_shared_types::messages::ServiceNames;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How long a service gets to stop after SIGTERM before SIGKILL.
const STOP_GRACE: Duration = Duration::from_secs(3);

/// How long the flight recorder gets to write out what it holds after SIGTERM (a
/// lockstep run outpaces its writer: its queue may hold a few seconds of the loop).
const RECORDER_GRACE: Duration = Duration::from_secs(120);

/// The service binaries, in the order they start.
const SERVICES: [&str; 3] = ["skyloop-observer", "skyloop-controller", "skyloop-plant"];

/// What a service's forwarded lines are prefixed with: its name without `skyloop-`.
fn label(service: &'static str) -> &'static str {
    service.strip_prefix("skyloop-").unwrap_or(service)
}

/// Where the service binaries are: `SKYLOOP_BIN_DIR`, else beside this executable.
pub fn service_binary(name: &str) -> Result<PathBuf> {
    let dir = match std::env::var_os("SKYLOOP_BIN_DIR") {
        Some(d) => PathBuf::from(d),
        None => std::env::current_exe()
            .context("cannot locate the skyloop executable")?
            .parent()
            .map(Path::to_path_buf)
            .context("the skyloop executable has no directory")?,
    };
    let path = dir.join(name);
    if !path.is_file() {
        bail!(
            "service binary {} not found (build the workspace: cargo build --release; or set SKYLOOP_BIN_DIR)",
            path.display()
        );
    }
    Ok(path)
}

struct Service {
    name: &'static str,
    child: Child,
    status: Option<ExitStatus>,
    /// Forwards its stdout and stderr to ours, each line prefixed with its label; taken
    /// by [`Service::finish_output`].
    output: Option<Forwarder>,
}

impl Service {
    /// Starts the binary `name` with `args`, its output forwarded under `label`.
    fn spawn(name: &'static str, label: &'static str, args: &[String]) -> Result<Self> {
        let mut command = Command::new(service_binary(name)?);
        command
            .args(args)
            .env(SUPERVISED_ENV, std::process::id().to_string())
            .stdin(Stdio::null());
        let output = child_output::forward(&mut command, label)
            .with_context(|| format!("cannot forward the output of {name}"))?;
        let child = command
            .spawn()
            .with_context(|| format!("cannot start {name}"))?;
        // Its copies of the pipe's write end: the child's exit must be the pipe's end.
        drop(command);
        Ok(Self {
            name,
            child,
            status: None,
            output: Some(output),
        })
    }

    /// Once the child has exited: waits until its last line is out.
    fn finish_output(&mut self) {
        if let Some(output) = self.output.take() {
            output.finish();
        }
    }

    fn poll(&mut self) -> Result<Option<ExitStatus>> {
        if self.status.is_none() {
            self.status = self.child.try_wait()?;
        }
        Ok(self.status)
    }

    fn terminate(&mut self) {
        if self.poll().ok().flatten().is_none() {
            let _ = kill(Pid::from_raw(self.child.id() as i32), Signal::SIGTERM);
        }
    }

    fn stop(&mut self) {
        self.stop_within(STOP_GRACE);
    }

    fn stop_within(&mut self, grace: Duration) {
        if self.poll().ok().flatten().is_some() {
            return;
        }
        self.terminate();
        let start = Instant::now();
        while start.elapsed() < grace {
            if self.poll().ok().flatten().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        self.status = self.child.wait().ok();
    }
}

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
    pub fn into_checked(self) -> Result<Value> {
        match self.failure {
            Some(reason) => bail!("{reason}"),
            None => Ok(self.json),
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Outcome {
    Completed,
    Interrupted,
    ChildDied { name: &'static str, signal: String },
    ChildFailed { name: &'static str, code: i32 },
}

impl Outcome {
    fn text(&self) -> String {
        match self {
            Outcome::Completed => "completed".into(),
            Outcome::Interrupted => "interrupted".into(),
            Outcome::ChildDied { name, signal } => format!("child-died: {name} ({signal})"),
            Outcome::ChildFailed { name, code } => {
                format!("child-failed: {name} (exit status {code})")
            }
        }
    }

    fn of_exit(name: &'static str, status: ExitStatus) -> Self {
        match (status.code(), status.signal()) {
            (_, Some(sig)) => Outcome::ChildDied {
                name,
                signal: Signal::try_from(sig)
                    .map(|s| s.as_str().to_string())
                    .unwrap_or_else(|_| format!("signal {sig}")),
            },
            (Some(code), None) => Outcome::ChildFailed { name, code },
            (None, None) => Outcome::ChildFailed { name, code: -1 },
        }
    }
}

/// The validated plan of a run: what every child is started with.
struct Plan {
    instance: String,
    law: String,
    observer: String,
    max_miss_ratio: f64,
    children: [Vec<String>; 3],
    summaries: [PathBuf; 3],
    /// `skyloop record`'s command line and summary, with `--record`.
    recorder: Option<Recorder>,
}

/// `skyloop record` as `--record` starts it.
struct Recorder {
    args: Vec<String>,
    /// `--record`.
    file: PathBuf,
    summary: PathBuf,
    ready_file: PathBuf,
}

/// How long `--record` waits for the recorder to subscribe.
const RECORDER_START: Duration = Duration::from_secs(30);

/// Starts the recorder and waits until it has subscribed (its ready file), so that the
/// services' start events reach it as they are published.
fn start_recorder(r: &Recorder) -> Result<Service> {
    let _ = std::fs::remove_file(&r.ready_file);
    let mut s = Service::spawn("skyloop", "recorder", &r.args)?;
    let start = Instant::now();
    while !r.ready_file.exists() {
        if let Some(status) = s.poll()? {
            s.finish_output();
            bail!(
                "the flight recorder stopped before it subscribed ({status}); see its error above"
            );
        }
        if start.elapsed() > RECORDER_START {
            s.stop();
            s.finish_output();
            bail!(
                "the flight recorder did not subscribe within {} s",
                RECORDER_START.as_secs()
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = std::fs::remove_file(&r.ready_file);
    Ok(s)
}

/// `--flag=value`: a value that starts with `-` can never be read as another flag.
fn flag(name: &str, value: impl std::fmt::Display) -> String {
    format!("--{name}={value}")
}

fn path_flag(name: &str, path: &Path) -> String {
    flag(name, path.display())
}

/// Checks everything a run needs and builds the children's command lines. No process is
/// started and nothing of the instance is touched.
fn plan(vehicle_config: Option<&Path>, args: &RunArgs) -> Result<Plan> {
    let vehicle = embedded::vehicle_loaded(vehicle_config)?;
    let loop_config = embedded::loop_loaded(args.loop_config.as_deref())?;
    let mut scenario = embedded::scenario_loaded(&args.run.scenario)?;
    scenario
        .apply_overrides(args.run.speed, args.run.duration)
        .map_err(anyhow::Error::msg)?;
    let o = &args.run.observer;
    let observer = embedded::observer_loaded(o.observer_config.as_deref())?;
    check_loop_setup(&LoopSetup {
        vehicle: &vehicle,
        loop_config: Some(&loop_config),
        scenario: Some(&scenario),
        sensors: Some(&embedded::sensors_loaded(o.sensors.as_deref())?),
        observer: Some(&observer),
        road: None,
        real_time: !args.lockstep,
    })?;
    if tick_count(scenario.duration_s, vehicle.tick_period_s) == 0 {
        bail!(
            "a run of 0 ticks: the duration {} s is shorter than half a tick ({} s)",
            scenario.duration_s,
            vehicle.tick_period_s
        );
    }
    let controller = embedded::controller_or_file(args.controller_config.as_deref())?;
    let observer_kind = o.observer.unwrap_or(observer.kind);
    let instance = args
        .instance
        .clone()
        .unwrap_or(loop_config.instance.clone());
    ServiceNames::new(&instance).map_err(anyhow::Error::msg)?;
    let max_miss_ratio = args.max_miss_ratio.unwrap_or(loop_config.max_miss_ratio);
    let cwd = std::env::current_dir().context("cannot read the current directory")?;
    let requested = args.run.law.as_ref().map(|spec| spec.absolute(&cwd));
    let law = requested
        .as_ref()
        .map_or(controller.law.clone(), LawSpec::label);
    // A law file's directory, and every `--plugin-dir`, join the controller's allowlist.
    let mut plugin_dirs: Vec<PathBuf> = Vec::new();
    if let Some(LawSpec::File(path)) = &requested {
        if !path.is_file() {
            bail!("--law {}: no such file", path.display());
        }
        plugin_dirs.extend(path.parent().map(Path::to_path_buf));
    }
    for dir in &args.plugin_dirs {
        let absolute = cwd.join(dir);
        if !absolute.is_dir() {
            bail!("--plugin-dir {}: no such directory", dir.display());
        }
        plugin_dirs.push(absolute);
    }
    if let Some(p) = &args.run.law_params {
        if !p.is_file() {
            bail!("--law-params {}: no such file", p.display());
        }
    }
    probe_writable(&args.out).with_context(|| {
        format!(
            "the output directory {} cannot take the run's results",
            args.out.display()
        )
    })?;

    let summaries = [
        args.out.join("observer.json"),
        args.out.join("controller.json"),
        args.out.join("plant.json"),
    ];
    let mut common = vec![flag("instance", &instance)];
    if let Some(c) = vehicle_config {
        common.push(path_flag("config", c));
    }
    if let Some(c) = &args.loop_config {
        common.push(path_flag("loop-config", c));
    }
    if let Some(p) = &o.sensors {
        common.push(path_flag("sensors", p));
    }
    if let Some(p) = &o.observer_config {
        common.push(path_flag("observer-config", p));
    }
    if let Some(k) = o.observer {
        common.push(flag("observer", k.name()));
    }
    let with_summary = |i: usize| {
        let mut a = common.clone();
        a.push(path_flag("summary", &summaries[i]));
        a
    };
    let observer_args = with_summary(0);
    let mut controller_args = with_summary(1);
    controller_args.push(flag("law", &law));
    for dir in &plugin_dirs {
        controller_args.push(path_flag("plugin-dir", dir));
    }
    if let Some(p) = &args.run.law_params {
        controller_args.push(path_flag("law-params", &cwd.join(p)));
    }
    if let Some(c) = &args.controller_config {
        controller_args.push(path_flag("controller-config", c));
    }
    if let Some(d) = args.inject_delay_us {
        controller_args.push(flag("inject-delay-us", d));
        controller_args.push(flag("inject-every", args.inject_every));
    }
    let mut plant_args = with_summary(2);
    plant_args.push(flag("scenario", &args.run.scenario));
    plant_args.push(flag("max-miss-ratio", max_miss_ratio));
    if let Some(v) = args.run.speed {
        plant_args.push(flag("speed", v));
    }
    if let Some(d) = args.run.duration {
        plant_args.push(flag("duration", d));
    }
    if args.lockstep {
        plant_args.push("--lockstep".into());
    }
    if args.timing {
        plant_args.push(path_flag("timing", &args.out.join("timing.csv")));
    }
    let recorder = match &args.record {
        None => None,
        Some(file) => {
            // The recorder cuts segments at the ticks the observer and the controller
            // publish keyframes at: the loop's period, not the recorder's default.
            let keyframe_every_ticks = check_keyframe_period(&loop_config, &vehicle)?;
            skyloop_recorder::SegmentPolicy::from_units(
                file.clone(),
                keyframe_every_ticks,
                args.record_max_size,
                args.record_split_every,
                None,
            )
            .check(args.overwrite)
            .map_err(|e| super::record::cli_error(e).context("--record"))
            .map_err(usage_kept)?;
            // The plant starts once the recorder reads its measurements too: tick 0 is in
            // the recording.
            plant_args.push(flag("readers", 2));
            let summary = args.out.join("recorder.json");
            let ready_file = args.out.join("recorder.ready");
            let mut recorder_args = vec![
                "record".to_string(),
                flag("instance", &instance),
                path_flag("out", file),
                path_flag("summary", &summary),
                path_flag("ready-file", &ready_file),
            ];
            if args.overwrite {
                recorder_args.push("--overwrite".into());
            }
            recorder_args.push(flag("encoding", args.record_encoding.encoding));
            recorder_args.push(flag("keyframe-every-ticks", keyframe_every_ticks));
            if let Some(s) = args.record_split_every {
                recorder_args.push(flag("split-every", s));
            }
            if let Some(mb) = args.record_max_size {
                recorder_args.push(flag("max-size", mb));
            }
            Some(Recorder {
                args: recorder_args,
                file: file.clone(),
                summary,
                ready_file,
            })
        }
    };
    Ok(Plan {
        instance,
        law,
        observer: observer_kind.name().to_string(),
        max_miss_ratio,
        children: [observer_args, controller_args, plant_args],
        summaries,
        recorder,
    })
}

/// Takes the instance for this run: the root and the instance's files are checked, the
/// supervisor's `run` claim is taken, and every service role must be free.
fn claim_instance(instance: &str) -> Result<claim::Claim> {
    let prefix = ServiceNames::new(instance)
        .map_err(anyhow::Error::msg)?
        .iceoryx_prefix();
    let root = IpcRoot::from_env()?;
    root.prepare()?;
    let held = claim::acquire(root.path(), instance, &prefix, "run")?;
    for role in ["plant", "observer", "controller"] {
        if let Some(holder) = claim::holder(root.path(), &prefix, role)? {
            return Err(skyloop_runtime::guard::GuardError::Claimed {
                instance: instance.to_string(),
                role: role.to_string(),
                holder: Some(holder),
                lock: claim::lock_path(root.path(), &prefix, role),
            }
            .into());
        }
    }
    file_audit::audit(instance, root.path(), &prefix)?;
    Ok(held)
}

/// Runs `skyloop run`: writes run.json whatever happens once a process has started; the
/// result says whether the run completed within its miss ratio.
pub fn run(vehicle_config: Option<&Path>, args: &RunArgs) -> Result<RunResult> {
    let plan = plan(vehicle_config, args)?;
    let claim = claim_instance(&plan.instance)?;
    let shutdown = Shutdown::install().context("cannot install signal handlers")?;
    for stale in plan.summaries.iter().chain([&args.out.join("run.json")]) {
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
                    "recording": recording_not_started(&format!("{e:#}")),
                });
                write_json(&args.out.join("run.json"), &VersionFirst::of(&json))?;
                return Err(e.context(format!(
                    "no service was started; see {}",
                    args.out.join("run.json").display()
                )));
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
    let (result, outcome) = assemble(&plan, args, &outcome, &rss, recorder_status)?;
    write_json(&args.out.join("run.json"), &VersionFirst::of(&result.json))?;
    let j = &result.json;
    say!(
        "run: {}, {} ticks ({}), misses {}, late {}, safe-state ticks {}, foreign commands {}, digest {}",
        outcome.text(),
        j["ticks"],
        j["clock"].as_str().unwrap_or("?"),
        j["misses"],
        j["late"],
        j["safe_state_ticks"],
        j["foreign_commands"],
        j["trajectory_digest"].as_str().unwrap_or("?")
    )?;
    say!("wrote {}", args.out.join("run.json").display())?;
    if outcome != Outcome::Completed {
        bail!(
            "the run did not complete: {}; what it has is in {}",
            outcome.text(),
            args.out.join("run.json").display()
        );
    }
    let recording = &result.json["recording"];
    match recording["state"].as_str() {
        None | Some("finished") => {}
        Some(state) => bail!(
            "the run completed but its recording did not: {state}{}; see `recording` in {}",
            recording["part"]
                .as_str()
                .map(|p| format!(" (what it wrote is in {p})"))
                .unwrap_or_default(),
            args.out.join("run.json").display()
        ),
    }
    Ok(result)
}

/// run.json: the plant's summary (if it wrote one), the outcome, the other services'
/// summaries and what the supervisor measured.
/// Returns the run's result and its outcome as recorded.
fn assemble(
    plan: &Plan,
    args: &RunArgs,
    outcome: &Outcome,
    rss: &RssSamples,
    recorder_status: Option<ExitStatus>,
) -> Result<(RunResult, Outcome)> {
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
                    args.out.join("run.json").display()
                )
            })
        }
        _ => None,
    };
    run["failure"] = failure.clone().map_or(Value::Null, Value::from);
    Ok((RunResult { json: run, failure }, outcome))
}

/// A JSON object written with `schema_version` first and the other keys after it (in
/// their sorted order): a `serde_json::Value` alone would sort `schema_version` among them.
#[derive(serde::Serialize)]
struct VersionFirst<'a> {
    schema_version: u32,
    #[serde(flatten)]
    rest: std::collections::BTreeMap<&'a str, &'a Value>,
}

impl<'a> VersionFirst<'a> {
    fn of(json: &'a Value) -> Self {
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
pub fn observer_of(run: &Value) -> Result<Option<skyloop_shared_types::config::ObserverKind>> {
    match run.get("observer").and_then(Value::as_str) {
        None => Ok(None),
        Some(name) => name.parse().map(Some).map_err(anyhow::Error::msg),
    }
}

/// The missed ticks, miss limit and safe current recorded in a run.json.
pub fn misses_of(run: &Value, source: &Path) -> Result<(Vec<u64>, u32, f64)> {
    let field = |name: &str| {
        run.get(name)
            .with_context(|| format!("{}: no field `{name}`", source.display()))
    };
    let mut ticks: Vec<u64> = field("missed_ticks")?
        .as_array()
        .with_context(|| format!("{}: `missed_ticks` is not an array", source.display()))?
        .iter()
        .map(|v| {
            v.as_u64().with_context(|| {
                format!("{}: `missed_ticks` holds a non-integer", source.display())
            })
        })
        .collect::<Result<_>>()?;
    ticks.sort_unstable();
    let limit = field("miss_limit_ticks")?
        .as_u64()
        .with_context(|| format!("{}: bad `miss_limit_ticks`", source.display()))?;
    let limit = u32::try_from(limit)
        .with_context(|| format!("{}: `miss_limit_ticks` out of range", source.display()))?;
    let safe = field("safe_current_a")?
        .as_f64()
        .with_context(|| format!("{}: bad `safe_current_a`", source.display()))?;
    Ok((ticks, limit, safe))
}

/// Resident set size of a process, kB (`VmRSS` in /proc/PID/status).
fn rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

/// RSS of each service: once start-up is over (2 s in) and the last sample before the
/// plant finished (sampled every second), kB.
#[derive(Debug, Default)]
struct RssSamples {
    early: Vec<Option<u64>>,
    last: Vec<Option<u64>>,
}

/// Waits until the plant (the last service) exits, a service exits before it, or a stop
/// is requested; says which.
fn supervise(
    services: &mut [Service],
    mut recorder: Option<&mut Service>,
    shutdown: &Shutdown,
    rss: &mut RssSamples,
) -> Result<Outcome> {
    let started = Instant::now();
    let mut next_sample = Duration::from_secs(2);
    let mut recorder_gone = false;
    loop {
        // A recorder that ends before the run does not stop the loop; it is said at once
        // and in run.json's `recording`.
        if let Some(r) = recorder.as_deref_mut() {
            if !recorder_gone {
                if let Some(status) = r.poll()? {
                    recorder_gone = true;
                    say_err!(
                        "skyloop: the flight recorder ended during the run ({status}); the \
                         loop goes on unrecorded"
                    );
                }
            }
        }
        if started.elapsed() >= next_sample {
            let sample: Vec<Option<u64>> = services.iter().map(|s| rss_kb(s.child.id())).collect();
            if rss.early.is_empty() {
                rss.early = sample.clone();
            }
            rss.last = sample;
            next_sample += Duration::from_secs(1);
        }
        let (plant, others) = services.split_last_mut().context("no plant")?;
        if let Some(status) = plant.poll()? {
            return Ok(if shutdown.requested() {
                Outcome::Interrupted
            } else if status.success() {
                Outcome::Completed
            } else {
                Outcome::of_exit(plant.name, status)
            });
        }
        for s in others.iter_mut() {
            if let Some(status) = s.poll()? {
                say_err!("skyloop: {} exited before the run ended ({status})", s.name);
                return Ok(if shutdown.requested() {
                    Outcome::Interrupted
                } else {
                    Outcome::of_exit(s.name, status)
                });
            }
        }
        if shutdown.requested() {
            return Ok(Outcome::Interrupted);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// run.json's `recording` when the recorder could not start: `{"state": "not-started",
/// "reason": …}`.
fn recording_not_started(reason: &str) -> Value {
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
fn recording_outcome(file: &Path, status: Option<ExitStatus>, summary: Option<&Value>) -> Value {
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
            let sig = s.signal().unwrap_or(0);
            let signal = Signal::try_from(sig)
                .map(|s| s.as_str().to_string())
                .unwrap_or_else(|_| format!("signal {sig}"));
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

/// A usage error keeps its kind (exit status 2) under the context added to it.
fn usage_kept(e: anyhow::Error) -> anyhow::Error {
    if e.chain().any(|c| c.is::<crate::exit::UsageError>()) {
        crate::exit::UsageError(format!("{e:#}")).into()
    } else {
        e
    }
}

/// Reclaims what dead processes of the instance left and, once none is alive, the
/// instance's last shared-memory file.
fn reclaim_dead_nodes(instance: &str) {
    if let Err(e) = remove_instance_leftovers(instance) {
        say_err!("skyloop: warning: cannot clean up instance `{instance}`: {e}");
    }
}
