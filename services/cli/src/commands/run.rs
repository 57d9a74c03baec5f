//! `skyloop run`: the command line mapped into [`skyloop_instance::RunOptions`], the run
//! ([`skyloop_instance::run`], which starts the three services, supervises them and
//! writes run.json), its two summary lines, and its errors mapped (a refused `--record`
//! path is a usage error, exit 2).

use crate::args::RunArgs;
use crate::exit::UsageError;
use crate::output::say;
use anyhow::Result;
use skyloop_instance::{InstanceError, ObserverOptions, RecordOptions, RunOptions, RunResult};
use std::path::Path;

/// `skyloop run`'s options from its command line.
pub fn options(vehicle_config: Option<&Path>, args: &RunArgs) -> RunOptions {
    let o = &args.run.observer;
    RunOptions {
        vehicle_config: vehicle_config.map(Path::to_path_buf),
        scenario: args.run.scenario.clone(),
        law: args.run.law.clone(),
        law_params: args.run.law_params.clone(),
        speed_m_s: args.run.speed,
        duration_s: args.run.duration,
        observer: ObserverOptions {
            kind: o.observer,
            observer_config: o.observer_config.clone(),
            sensors: o.sensors.clone(),
        },
        lockstep: args.lockstep,
        loop_config: args.loop_config.clone(),
        instance: args.instance.clone(),
        out: args.out.clone(),
        timing: args.timing,
        controller_config: args.controller_config.clone(),
        plugin_dirs: args.plugin_dirs.clone(),
        inject_delay_us: args.inject_delay_us,
        inject_every: args.inject_every,
        max_miss_ratio: args.max_miss_ratio,
        record: args.record.clone().map(|file| RecordOptions {
            file,
            encoding: args.record_encoding.encoding,
            overwrite: args.overwrite,
            split_every_s: args.record_split_every,
            max_size_mb: args.record_max_size,
        }),
    }
}

/// Runs `skyloop run`: writes run.json whatever happens once a process has started; the
/// result says whether the run completed within its miss ratio.
pub fn run(vehicle_config: Option<&Path>, args: &RunArgs) -> Result<RunResult> {
    run_instance(&options(vehicle_config, args))
}

/// Runs one instance, says its summary lines, and fails unless it completed (the
/// miss-ratio failure stays in the result).
pub fn run_instance(options: &RunOptions) -> Result<RunResult> {
    let finished = skyloop_instance::run(options).map_err(cli_error)?;
    say!("{}", finished.summary())?;
    Ok(finished.into_completed()?)
}

/// A refused `--record` path is a usage error (exit status 2).
fn cli_error(e: InstanceError) -> anyhow::Error {
    match e {
        InstanceError::Record(r) if r.is_usage() => UsageError(format!("--record: {r}")).into(),
        e => e.into(),
    }
}
