//! The plan of a run: everything checked before a process starts — the configurations,
//! the scenario's overrides, a run of at least one tick, the law's files, that `out` is
//! writable, the recording's path — and the command line of every child built from it.
//! Nothing of the instance is touched here.

use crate::options::{RecordOptions, RunOptions};
use crate::InstanceError;
use skyloop_controller::law_spec::LawSpec;
use skyloop_model::checks::{check_loop_setup, LoopSetup};
use skyloop_model::sim::tick_count;
use skyloop_runtime::results::probe_writable;
use skyloop_shared_types::config::Loaded;
use skyloop_shared_types::config::{check_keyframe_period, embedded, LoopConfig, VehicleConfig};
use skyloop_shared_types::messages::ServiceNames;
use std::path::{Path, PathBuf};

/// The validated plan of a run: what every child is started with.
pub(crate) struct Plan {
    pub(crate) instance: String,
    pub(crate) law: String,
    pub(crate) observer: String,
    pub(crate) max_miss_ratio: f64,
    /// The observer's, the controller's and the plant's arguments, in [`crate::binaries::SERVICES`]'s order.
    pub(crate) children: [Vec<String>; 3],
    /// Where each service writes its summary, in the same order.
    pub(crate) summaries: [PathBuf; 3],
    /// `skyloop record`'s command line and summary, with `record`.
    pub(crate) recorder: Option<RecorderPlan>,
}

/// `skyloop record` as `record` starts it.
pub(crate) struct RecorderPlan {
    pub(crate) args: Vec<String>,
    /// The recording.
    pub(crate) file: PathBuf,
    pub(crate) summary: PathBuf,
    pub(crate) ready_file: PathBuf,
}

/// `--flag=value`: a value that starts with `-` can never be read as another flag.
fn flag(name: &str, value: impl std::fmt::Display) -> String {
    format!("--{name}={value}")
}

fn path_flag(name: &str, path: &Path) -> String {
    flag(name, path.display())
}

/// Checks everything a run needs and builds the children's command lines.
pub(crate) fn plan(options: &RunOptions) -> Result<Plan, InstanceError> {
    let vehicle_config = options.vehicle_config.as_deref();
    let vehicle = embedded::vehicle_loaded(vehicle_config)?;
    let loop_config = embedded::loop_loaded(options.loop_config.as_deref())?;
    let mut scenario = embedded::scenario_loaded(&options.scenario)?;
    scenario
        .apply_overrides(options.speed_m_s, options.duration_s)
        .map_err(InstanceError::Scenario)?;
    let o = &options.observer;
    let observer = embedded::observer_loaded(o.observer_config.as_deref())?;
    check_loop_setup(&LoopSetup {
        vehicle: &vehicle,
        loop_config: Some(&loop_config),
        scenario: Some(&scenario),
        sensors: Some(&embedded::sensors_loaded(o.sensors.as_deref())?),
        observer: Some(&observer),
        road: None,
        real_time: !options.lockstep,
    })?;
    if tick_count(scenario.duration_s, vehicle.tick_period_s) == 0 {
        return Err(InstanceError::NoTicks {
            duration_s: scenario.duration_s,
            tick_period_s: vehicle.tick_period_s,
        });
    }
    let controller = embedded::controller_or_file(options.controller_config.as_deref())?;
    let observer_kind = o.kind.unwrap_or(observer.kind);
    let instance = options
        .instance
        .clone()
        .unwrap_or(loop_config.instance.clone());
    ServiceNames::new(&instance).map_err(InstanceError::InstanceName)?;
    let max_miss_ratio = options.max_miss_ratio.unwrap_or(loop_config.max_miss_ratio);
    let cwd = std::env::current_dir().map_err(InstanceError::CurrentDir)?;
    let requested = options.law.as_ref().map(|spec| spec.absolute(&cwd));
    let law = requested
        .as_ref()
        .map_or(controller.law.clone(), LawSpec::label);
    // A law file's directory, and every plugin directory, join the controller's allowlist.
    let mut plugin_dirs: Vec<PathBuf> = Vec::new();
    if let Some(LawSpec::File(path)) = &requested {
        if !path.is_file() {
            return Err(InstanceError::NoLawFile(path.clone()));
        }
        plugin_dirs.extend(path.parent().map(Path::to_path_buf));
    }
    for dir in &options.plugin_dirs {
        let absolute = cwd.join(dir);
        if !absolute.is_dir() {
            return Err(InstanceError::NoPluginDir(dir.clone()));
        }
        plugin_dirs.push(absolute);
    }
    if let Some(p) = &options.law_params {
        if !p.is_file() {
            return Err(InstanceError::NoLawParams(p.clone()));
        }
    }
    let out = &options.out;
    probe_writable(out).map_err(|source| InstanceError::OutUnwritable {
        out: out.clone(),
        source,
    })?;

    let summaries = [
        out.join("observer.json"),
        out.join("controller.json"),
        out.join("plant.json"),
    ];
    let mut common = vec![flag("instance", &instance)];
    if let Some(c) = vehicle_config {
        common.push(path_flag("config", c));
    }
    if let Some(c) = &options.loop_config {
        common.push(path_flag("loop-config", c));
    }
    if let Some(p) = &o.sensors {
        common.push(path_flag("sensors", p));
    }
    if let Some(p) = &o.observer_config {
        common.push(path_flag("observer-config", p));
    }
    if let Some(k) = o.kind {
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
    if let Some(p) = &options.law_params {
        controller_args.push(path_flag("law-params", &cwd.join(p)));
    }
    if let Some(c) = &options.controller_config {
        controller_args.push(path_flag("controller-config", c));
    }
    if let Some(d) = options.inject_delay_us {
        controller_args.push(flag("inject-delay-us", d));
        controller_args.push(flag("inject-every", options.inject_every));
    }
    let mut plant_args = with_summary(2);
    plant_args.push(flag("scenario", &options.scenario));
    plant_args.push(flag("max-miss-ratio", max_miss_ratio));
    if let Some(v) = options.speed_m_s {
        plant_args.push(flag("speed", v));
    }
    if let Some(d) = options.duration_s {
        plant_args.push(flag("duration", d));
    }
    if options.lockstep {
        plant_args.push("--lockstep".into());
    }
    if options.timing {
        plant_args.push(path_flag("timing", &out.join("timing.csv")));
    }
    let recorder = match &options.record {
        None => None,
        Some(record) => {
            // The plant starts once the recorder reads its measurements too: tick 0 is in
            // the recording.
            let recorder = recorder_plan(record, &instance, out, &loop_config, &vehicle)?;
            plant_args.push(flag("readers", 2));
            Some(recorder)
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

/// The recorder's command line, its path checked (its directory exists and takes a
/// file, no existing recording unless `overwrite`).
fn recorder_plan(
    record: &RecordOptions,
    instance: &str,
    out: &Path,
    loop_config: &Loaded<LoopConfig>,
    vehicle: &Loaded<VehicleConfig>,
) -> Result<RecorderPlan, InstanceError> {
    let file = &record.file;
    // The recorder cuts segments at the ticks the observer and the controller publish
    // keyframes at: the loop's period, not the recorder's default.
    let keyframe_every_ticks = check_keyframe_period(loop_config, vehicle)?;
    skyloop_recorder::SegmentPolicy::from_units(
        file.clone(),
        keyframe_every_ticks,
        record.max_size_mb,
        record.split_every_s,
        None,
    )
    .check(record.overwrite)
    .map_err(InstanceError::Record)?;
    let summary = out.join("recorder.json");
    let ready_file = out.join("recorder.ready");
    let mut args = vec![
        "record".to_string(),
        flag("instance", instance),
        path_flag("out", file),
        path_flag("summary", &summary),
        path_flag("ready-file", &ready_file),
    ];
    if record.overwrite {
        args.push("--overwrite".into());
    }
    args.push(flag("encoding", record.encoding));
    args.push(flag("keyframe-every-ticks", keyframe_every_ticks));
    if let Some(s) = record.split_every_s {
        args.push(flag("split-every", s));
    }
    if let Some(mb) = record.max_size_mb {
        args.push(flag("max-size", mb));
    }
    Ok(RecorderPlan {
        args,
        file: file.clone(),
        summary,
        ready_file,
    })
}
