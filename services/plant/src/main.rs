//! `skyloop-plant`: owns the tick. Steps the vehicle model over the scenario's road at
//! 1 kHz on CLOCK_MONOTONIC (or in lockstep, as fast as the controller answers),
//! publishes Measurement{k} and Truth{k}, applies Command{k} from tick k+1, and writes a
//! summary (outcome, ticks, misses, late, safe-state ticks, foreign commands, trajectory
//! digest, metrics, latency). `--forever` runs it as a service, until SIGTERM; under
//! systemd it notifies `READY=1` after its first tick, `STATUS=` every second and
//! `WATCHDOG=1` while it ticks ([`skyloop_runtime::notify`]).
//!
//! Exit status: 0 the run completed (or was stopped by SIGINT/SIGTERM: outcome
//! `interrupted`); 1 a start-up, transfer or lockstep-timeout error, or a completed run
//! whose share of missed ticks exceeded `max_miss_ratio` (its summary is written first).

use anyhow::{bail, Context, Result};
use clap::Parser;
use serde_json::json;
use skyloop_model::checks::{check_loop_setup, LoopSetup};
use skyloop_model::sensors::Sensors;
use skyloop_model::sim::tick_count;
use skyloop_model::{Plant, Road, VehicleModel};
use skyloop_plant::{LoopCounters, PlantLoop, RunSummary};
use skyloop_runtime::clock::{now_ns, sleep_until_ns, TickSchedule};
use skyloop_runtime::live::{ForeignWatch, LiveCounters};
use skyloop_runtime::notify::{Heartbeat, Supervision};
use skyloop_runtime::service::{exit_status, Role, ServiceArgs, ServiceContext};
use skyloop_shared_types::config::{embedded, LoopConfig};
use skyloop_shared_types::messages::Topic;
use std::path::PathBuf;
use std::process::ExitCode;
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
    /// Write every control step's timing here (CSV, real time only; see
    /// skyloop_shared_types::timing).
    #[arg(long, value_name = "FILE")]
    timing: Option<PathBuf>,
    /// Largest share of ticks that may miss their command, 0–1; overrides loop.ron's
    /// `max_miss_ratio`. A completed run above it writes its summary and exits 1.
    #[arg(long, value_name = "RATIO")]
    max_miss_ratio: Option<f64>,
}

fn main() -> ExitCode {
    skyloop_runtime::logging::init("skyloop-plant");
    exit_status(run(&Args::parse()))
}

/// Why the tick loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ending {
    /// Every tick of the scenario ran.
    Completed,
    /// SIGINT or SIGTERM stopped it.
    Interrupted,
}

impl Ending {
    fn name(self) -> &'static str {
        match self {
            Ending::Completed => "completed",
            Ending::Interrupted => "interrupted",
        }
    }
}

fn run(args: &Args) -> Result<()> {
    let vehicle = embedded::vehicle_loaded(args.service.config.as_deref())?;
    let model = VehicleModel::from_loaded(&vehicle)?;
    let mut scenario = embedded::scenario_loaded(&args.scenario)?;
    scenario
        .apply_overrides(args.speed, args.duration)
        .map_err(anyhow::Error::msg)?;
    let sensor_config = embedded::sensors_loaded(args.service.sensors.as_deref())?;
    let loop_config = embedded::loop_loaded(args.service.loop_config.as_deref())?;
    let road = Road::new(&scenario, &model);
    // Every rule that spans the files, before the instance is touched.
    check_loop_setup(&LoopSetup {
        vehicle: &vehicle,
        loop_config: Some(&loop_config),
        scenario: Some(&scenario),
        sensors: Some(&sensor_config),
        observer: None,
        road: Some(&road),
        real_time: !args.lockstep,
    })?;
    let sensors = Sensors::new(&sensor_config, &model).map_err(anyhow::Error::msg)?;
    let tick_s = model.config.tick_period_s;
    // For ever: u64::MAX ticks (5.8e8 years at 1 kHz), and no per-tick records.
    let (ticks, recorded) = if args.forever {
        (u64::MAX, 0)
    } else {
        let n = tick_count(scenario.duration_s, tick_s);
        if n == 0 {
            bail!(
                "a run of 0 ticks: the duration {} s is shorter than half a tick ({} s)",
                scenario.duration_s,
                tick_s
            );
        }
        (n, n)
    };
    let mut ctx = ServiceContext::start(Role::Plant, &args.service)?;
    let cfg = ctx.loop_config.clone();
    let max_miss_ratio = args.max_miss_ratio.unwrap_or(cfg.max_miss_ratio);
    let ports = (
        ctx.ipc.sender(Topic::Measurement)?,
        ctx.ipc.sender(Topic::Truth)?,
        ctx.ipc.receiver(Topic::Command)?,
    );
    ctx.startup_finished();
    let plant = Plant::new(model.clone(), road);
    let mut lp = PlantLoop::new(
        plant,
        sensors,
        ports,
        recorded,
        cfg.miss_limit_ticks,
        cfg.safe_current_a,
    );

    // systemd: the loop only beats the heartbeat and stores its counters; the supervision
    // thread sends WATCHDOG=1 (on progress) and STATUS=, and logs foreign commands once.
    let live = Arc::new(LiveCounters::new(&COUNTERS));
    let supervision = {
        let live = Arc::clone(&live);
        let mut foreign = ForeignWatch::new(ctx.ipc.names().data(Topic::Command));
        Supervision::start(move || {
            foreign.check(live.load(FOREIGN));
            status_line(&live)
        })
        .context("cannot start the supervision thread")?
    };
    let heartbeat = supervision.heartbeat().clone();

    let peers = wait_for_peers(&lp, &ctx, &cfg, &heartbeat)?;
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
    live.set_running();
    let started = Instant::now();
    let timeout = Duration::from_secs_f64(cfg.lockstep_timeout_s);
    let mut ending = if peers {
        Ending::Completed
    } else {
        Ending::Interrupted
    };
    if !peers {
        // Stopped while waiting for the peers: no tick ran; the summary says so.
    } else if args.lockstep {
        for k in 0..ticks {
            if ctx.shutdown.requested() {
                ending = Ending::Interrupted;
                break;
            }
            lp.tick(0, now_ns())?;
            store(&live, &lp);
            heartbeat.beat();
            if k + 1 < ticks && !lp.wait_for_command(timeout)? {
                if ctx.shutdown.requested() {
                    ending = Ending::Interrupted;
                    break;
                }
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
                ending = Ending::Interrupted;
                break;
            }
            let wake = schedule.wait_for_tick_spinning(k, spin_ns);
            lp.tick(schedule.release_ns(k), wake)?;
            store(&live, &lp);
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
    let (foreign_commands, writer_changes) = (lp.foreign_commands(), lp.command_writer_changes());
    let summary = lp.finish();
    let c = summary.counters;
    tracing::info!(
        outcome = ending.name(),
        ticks = c.ticks,
        misses = c.misses,
        late = c.late,
        safe_state_ticks = c.safe_state_ticks,
        foreign_commands,
        watchdog_pings = watchdog.pets,
        watchdog_withheld = watchdog.withheld,
        "finished"
    );
    let miss_ratio = c.misses as f64 / c.ticks.max(1) as f64;
    let failure = (ending == Ending::Completed && miss_ratio > max_miss_ratio).then(|| {
        format!(
            "{} of {} ticks missed their command ({:.3} %), more than max_miss_ratio {} \
             ({:.3} %)",
            c.misses,
            c.ticks,
            100.0 * miss_ratio,
            max_miss_ratio,
            100.0 * max_miss_ratio
        )
    });
    let report = Report {
        args,
        cfg: &cfg,
        scenario: &scenario.name,
        mode,
        ending,
        failure: failure.as_deref(),
        max_miss_ratio,
        foreign_commands,
        writer_changes,
        wall_s,
        realtime: &ctx.realtime,
    };
    let json = report.json(&summary)?;
    if let Some(path) = &args.timing {
        let mut csv = String::with_capacity(100 * summary.timings.len() + 200);
        csv.push_str(skyloop_shared_types::timing::CSV_HEADER);
        csv.push('\n');
        for t in &summary.timings {
            csv.push_str(&t.to_csv());
            csv.push('\n');
        }
        skyloop_runtime::results::write_atomically(path, csv.as_bytes())?;
    }
    match &args.service.summary {
        Some(path) => skyloop_runtime::results::write_json(path, &json)?,
        None => {
            use std::io::Write;
            let text = serde_json::to_string_pretty(&json)? + "\n";
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())
                .and_then(|()| out.flush())
                .context("cannot write the summary to standard output")?;
        }
    }
    match failure {
        Some(reason) => bail!("the run failed: {reason}"),
        None => Ok(()),
    }
}

/// Waits until the observer listens and the controller publishes; false when a stop was
/// requested first. Bounded by loop.ron's `start_timeout_s`.
fn wait_for_peers(
    lp: &PlantLoop,
    ctx: &ServiceContext,
    cfg: &LoopConfig,
    heartbeat: &Heartbeat,
) -> Result<bool> {
    let waited = Instant::now();
    while lp.peers().0 < 1 || lp.peers().1 < 1 {
        heartbeat.beat();
        if ctx.shutdown.requested() {
            return Ok(false);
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
    Ok(true)
}

/// The counters of `STATUS=`, in order.
const COUNTERS: [&str; 6] = [
    "ticks",
    "misses",
    "late",
    "safe-state ticks",
    "foreign commands",
    "safe-state entries",
];
/// Indices into [`COUNTERS`].
const TICKS: usize = 0;
const MISSES: usize = 1;
const LATE: usize = 2;
const SAFE_STATE_TICKS: usize = 3;
const FOREIGN: usize = 4;

/// Stores the loop's counters for the supervision thread (relaxed atomics).
fn store(live: &LiveCounters, lp: &PlantLoop) {
    let c: LoopCounters = lp.counters();
    live.store_all(&[
        c.ticks,
        c.misses,
        c.late,
        c.safe_state_ticks,
        lp.foreign_commands(),
        c.safe_state_entries,
    ]);
}

/// `ticks N, misses M (x %), late L, …`, or what the plant waits for.
fn status_line(live: &LiveCounters) -> String {
    if !live.running() {
        return "waiting for the observer and the controller".into();
    }
    let ticks = live.load(TICKS);
    let misses = live.load(MISSES);
    format!(
        "ticks {ticks}, misses {misses} ({:.2} %), late {}, safe-state ticks {}, foreign commands {}",
        100.0 * misses as f64 / ticks.max(1) as f64,
        live.load(LATE),
        live.load(SAFE_STATE_TICKS),
        live.load(FOREIGN),
    )
}

/// What the summary says beside the loop's own results.
struct Report<'a> {
    args: &'a Args,
    cfg: &'a LoopConfig,
    scenario: &'a str,
    mode: &'static str,
    ending: Ending,
    failure: Option<&'a str>,
    max_miss_ratio: f64,
    foreign_commands: u64,
    writer_changes: u64,
    wall_s: f64,
    realtime: &'a skyloop_runtime::realtime::RealtimeOutcome,
}

impl Report<'_> {
    /// The plant's summary (the core of `skyloop run`'s run.json).
    fn json(&self, summary: &RunSummary) -> Result<serde_json::Value> {
        let c = summary.counters;
        // For ever, no per-tick records were kept: no list (a replay must not take an
        // empty one for "no misses") and no percentiles.
        let records = |value: serde_json::Value| {
            if self.args.forever {
                serde_json::Value::Null
            } else {
                value
            }
        };
        Ok(json!({
            "outcome": self.ending.name(),
            "failure": self.failure,
            "scenario": self.scenario,
            "clock": self.mode,
            "ticks": c.ticks,
            "misses": c.misses,
            "miss_ratio": c.misses as f64 / c.ticks.max(1) as f64,
            "max_miss_ratio": self.max_miss_ratio,
            "late": c.late,
            "safe_state_ticks": c.safe_state_ticks,
            "safe_state_entries": c.safe_state_entries,
            "foreign_commands": self.foreign_commands,
            "future_commands": c.future,
            "command_writer_changes": self.writer_changes,
            "forever": self.args.forever,
            "missed_ticks": records(serde_json::to_value(&summary.missed_ticks)?),
            "safe_state_intervals": summary.safe_intervals,
            "miss_limit_ticks": self.cfg.miss_limit_ticks,
            "safe_current_a": self.cfg.safe_current_a,
            "trajectory_digest": summary.digest_hex,
            "metrics": serde_json::to_value(&summary.metrics)?,
            "end_to_end_us": records(serde_json::to_value(summary.end_to_end)?),
            "release_lateness_us": records(serde_json::to_value(summary.release_lateness)?),
            "wall_s": self.wall_s,
            "ticks_per_s": c.ticks as f64 / self.wall_s.max(1e-9),
            "realtime": {
                "cpu": self.realtime.pinned_cpu,
                "fifo_priority": self.realtime.fifo_priority,
                "memory_locked": self.realtime.memory_locked,
                "warnings": self.realtime.warnings,
            },
        }))
    }
}
