//! `skyloop-plant`: owns the tick. Steps the vehicle model over the scenario's road at
//! 1 kHz on CLOCK_MONOTONIC (or in lockstep, as fast as the controller answers),
//! publishes Measurement{k} and Truth{k}, applies Command{k} from tick k+1, and writes a
//! summary (ticks, misses, late, safe-state ticks, trajectory digest, metrics, latency).
//! `--forever` runs it as a service, until SIGTERM; under systemd it notifies `READY=1`
//! after its first tick, `STATUS=` every second and `WATCHDOG=1` while it ticks
//! ([`skyloop_runtime::notify`]).
//!
//! Exit status: 0 the run completed (or was stopped by SIGINT/SIGTERM); 1 a start-up,
//! transfer or lockstep-timeout error.

use anyhow::{bail, Context, Result};
use clap::Parser;
use serde_json::json;
use skyloop_model::sensors::Sensors;
use skyloop_model::sim::tick_count;
use skyloop_model::{Plant, Road, VehicleModel};
use skyloop_plant::{LoopCounters, PlantLoop};
use skyloop_runtime::clock::{now_ns, sleep_until_ns, TickSchedule};
use skyloop_runtime::notify::Supervision;
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::Topic;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Debug, Parser)]
#[command(
    name = "skyloop-plant",
    version,
    about = "skyloop plant (vehicle, road, sensors, MR dampers); owns the 1 kHz tick"
)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
    /// Built-in scenario name or path to a scenario RON file.
    #[arg(long, default_value = "bump")]
    scenario: String,
    /// Vehicle speed, m/s (bump and iso8608 scenarios).
    #[arg(long, value_name = "M_PER_S")]
    speed: Option<f64>,
    /// Simulated duration, s (overrides the scenario's).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Run until SIGTERM/SIGINT instead of for the scenario's duration (a service under
    /// systemd). The road is the scenario's, continued past its duration: `sine` and
    /// `flat` go on for ever, a bump or step passes once, the `iso8608` profile covers the
    /// scenario's duration and then stays level. Memory stays flat: no per-tick records
    /// are kept (the summary has the counters, digest and metrics but no latency
    /// percentiles or missed-tick list; no --timing).
    #[arg(long, conflicts_with_all = ["duration", "timing"])]
    forever: bool,
    /// Lockstep: no sleeping; wait for Command{k} before tick k+1.
    #[arg(long)]
    lockstep: bool,
    /// Write the run summary (JSON) here; otherwise print it on stdout.
    #[arg(long, value_name = "FILE")]
    summary: Option<PathBuf>,
    /// Write every control step's timing here (CSV, real time only; see
    /// skyloop_shared_types::timing).
    #[arg(long, value_name = "FILE")]
    timing: Option<PathBuf>,
}

fn main() -> ExitCode {
    skyloop_runtime::logging::init("skyloop-plant");
    exit_status(run(&Args::parse()))
}

fn run(args: &Args) -> Result<()> {
    let model = VehicleModel::load(args.service.config.as_deref())?;
    let mut scenario = embedded::scenario(&args.scenario)?;
    scenario
        .apply_overrides(args.speed, args.duration)
        .map_err(anyhow::Error::msg)?;
    let sensor_config = embedded::sensors_or_file(args.service.sensors.as_deref())?;
    let sensors = Sensors::new(&sensor_config, &model).map_err(anyhow::Error::msg)?;
    let ctx = ServiceContext::start(Role::Plant, &args.service)?;
    let cfg = ctx.loop_config.clone();
    let ports = (
        ctx.ipc.sender(Topic::Measurement)?,
        ctx.ipc.sender(Topic::Truth)?,
        ctx.ipc.receiver(Topic::Command)?,
    );
    // For ever: u64::MAX ticks (5.8e8 years at 1 kHz), and no per-tick records.
    let (ticks, recorded) = if args.forever {
        (u64::MAX, 0)
    } else {
        let n = tick_count(scenario.duration_s, model.config.tick_period_s);
        (n, n)
    };
    let plant = Plant::new(model.clone(), Road::new(&scenario, &model));
    let mut lp = PlantLoop::new(
        plant,
        sensors,
        ports,
        recorded,
        cfg.miss_limit_ticks,
        cfg.safe_current_a,
    );

    // systemd: the loop only beats the heartbeat and stores its counters; the watchdog
    // thread sends WATCHDOG=1 (on progress) and STATUS=.
    let live = Arc::new(LiveCounters::default());
    let supervision = {
        let live = Arc::clone(&live);
        Supervision::start(move || live.status()).context("cannot start the watchdog thread")?
    };
    let heartbeat = supervision.heartbeat().clone();

    // Start only when the observer listens and the controller publishes.
    let waited = Instant::now();
    while lp.peers().0 < 1 || lp.peers().1 < 1 {
        heartbeat.beat();
        if ctx.shutdown.requested() {
            supervision.stopping();
            return Ok(());
        }
        if waited.elapsed().as_secs_f64() > cfg.start_timeout_s {
            bail!(
                "observer or controller did not connect within {} s (measurement subscribers {}, command publishers {})",
                cfg.start_timeout_s,
                lp.peers().0,
                lp.peers().1
            );
        }
        sleep_until_ns(now_ns() + 1_000_000);
    }
    let mode = if args.lockstep {
        "lockstep"
    } else {
        "real-time"
    };
    if args.forever {
        tracing::info!(scenario = %scenario.name, mode, "running until stopped");
    } else {
        tracing::info!(scenario = %scenario.name, ticks, mode, "running");
    }
    live.running.store(true, Ordering::Relaxed);
    let started = Instant::now();
    let timeout = Duration::from_secs_f64(cfg.lockstep_timeout_s);
    if args.lockstep {
        for k in 0..ticks {
            if ctx.shutdown.requested() {
                break;
            }
            lp.tick(0, now_ns())?;
            live.store(&lp.counters());
            heartbeat.beat();
            if k + 1 < ticks && !lp.wait_for_command(timeout)? {
                bail!(
                    "lockstep: no Command{{{k}}} within {} s; is the controller running?",
                    cfg.lockstep_timeout_s
                );
            }
            if k == 0 {
                supervision.ready();
            }
        }
    } else {
        let schedule = TickSchedule::new(now_ns() + 20_000_000, lp.tick_ns());
        let spin_ns = u64::from(cfg.release_spin_us) * 1000;
        for k in 0..ticks {
            if ctx.shutdown.requested() {
                break;
            }
            let wake = schedule.wait_for_tick_spinning(k, spin_ns);
            lp.tick(schedule.release_ns(k), wake)?;
            live.store(&lp.counters());
            heartbeat.beat();
            // Take Command{k} the moment it arrives (event-driven, until the next release
            // begins).
            if k + 1 < ticks {
                lp.await_command(schedule.release_ns(k + 1).saturating_sub(spin_ns))?;
            }
            if k == 0 {
                // Once, after Measurement{0} is out and the wait for Command{0} ended: no
                // system call between the publication and the command's arrival stamp.
                supervision.ready();
            }
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    supervision.stopping();
    let watchdog = supervision.stop();
    let summary = lp.finish();
    let c = summary.counters;
    tracing::info!(
        ticks = c.ticks,
        misses = c.misses,
        late = c.late,
        safe_state_ticks = c.safe_state_ticks,
        watchdog_pings = watchdog.pets,
        watchdog_withheld = watchdog.withheld,
        "finished"
    );
    // For ever, no per-tick records were kept: no list (a replay must not take an empty
    // one for "no misses") and no percentiles.
    let records = |value: serde_json::Value| {
        if args.forever {
            serde_json::Value::Null
        } else {
            value
        }
    };
    let json = json!({
        "scenario": scenario.name,
        "clock": mode,
        "ticks": c.ticks,
        "misses": c.misses,
        "late": c.late,
        "safe_state_ticks": c.safe_state_ticks,
        "safe_state_entries": c.safe_state_entries,
        "foreign_commands": c.foreign,
        "forever": args.forever,
        "missed_ticks": records(serde_json::to_value(&summary.missed_ticks)?),
        "safe_state_intervals": summary.safe_intervals,
        "miss_limit_ticks": cfg.miss_limit_ticks,
        "safe_current_a": cfg.safe_current_a,
        "trajectory_digest": summary.digest_hex,
        "metrics": serde_json::to_value(&summary.metrics)?,
        "end_to_end_us": records(serde_json::to_value(summary.end_to_end)?),
        "release_lateness_us": records(serde_json::to_value(summary.release_lateness)?),
        "wall_s": wall_s,
        "ticks_per_s": c.ticks as f64 / wall_s.max(1e-9),
        "realtime": {
            "cpu": ctx.realtime.pinned_cpu,
            "fifo_priority": ctx.realtime.fifo_priority,
            "memory_locked": ctx.realtime.memory_locked,
            "warnings": ctx.realtime.warnings,
        },
    });
    if let Some(path) = &args.timing {
        let mut csv = String::with_capacity(100 * summary.timings.len() + 200);
        csv.push_str(skyloop_shared_types::timing::CSV_HEADER);
        csv.push('\n');
        for t in &summary.timings {
            csv.push_str(&t.to_csv());
            csv.push('\n');
        }
        write_atomically(path, &csv)?;
    }
    let text = serde_json::to_string_pretty(&json)? + "\n";
    match &args.summary {
        Some(path) => write_atomically(path, &text)?,
        None => print!("{text}"),
    }
    Ok(())
}

/// The loop's counters for the watchdog thread's `STATUS=` line: the loop stores them
/// with relaxed atomics after every tick, the thread reads them.
#[derive(Debug, Default)]
struct LiveCounters {
    running: AtomicBool,
    ticks: AtomicU64,
    misses: AtomicU64,
    late: AtomicU64,
    safe_state_ticks: AtomicU64,
}

impl LiveCounters {
    fn store(&self, c: &LoopCounters) {
        self.ticks.store(c.ticks, Ordering::Relaxed);
        self.misses.store(c.misses, Ordering::Relaxed);
        self.late.store(c.late, Ordering::Relaxed);
        self.safe_state_ticks
            .store(c.safe_state_ticks, Ordering::Relaxed);
    }

    fn status(&self) -> String {
        if !self.running.load(Ordering::Relaxed) {
            return "waiting for the observer and the controller".into();
        }
        let ticks = self.ticks.load(Ordering::Relaxed);
        let misses = self.misses.load(Ordering::Relaxed);
        format!(
            "ticks {ticks}, misses {misses} ({:.2} %), late {}, safe-state ticks {}",
            100.0 * misses as f64 / ticks.max(1) as f64,
            self.late.load(Ordering::Relaxed),
            self.safe_state_ticks.load(Ordering::Relaxed),
        )
    }
}

/// Writes `text` to `path` through a temporary file and a rename.
fn write_atomically(path: &std::path::Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}
