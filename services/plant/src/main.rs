//! `skyloop-plant`: owns the tick. Steps the vehicle model over the scenario's road at
//! 1 kHz on CLOCK_MONOTONIC (or in lockstep, as fast as the controller answers),
//! publishes Measurement{k} and Truth{k}, applies Command{k} from tick k+1, and writes a
//! summary ([`skyloop_plant::RunSummary`]). `--forever` runs it as a service, until
//! SIGTERM; under systemd it notifies `READY=1` after its first tick, `STATUS=` every
//! second and `WATCHDOG=1` while it ticks ([`skyloop_runtime::skeleton`]); the same thread
//! publishes its start event (the effective configurations) on `events/plant`. The logic
//! is in the library; this file wires it: configuration → ports → loop → summary.
//!
//! Exit status: 0 the run completed (or was stopped by SIGINT/SIGTERM: outcome
//! `interrupted`); 1 a start-up, transfer or lockstep-timeout error, or a completed run
//! whose share of missed ticks exceeded `max_miss_ratio` (its summary is written first).

use anyhow::{bail, Result};
use skyloop_plant::args::PlantArgs;
use skyloop_plant::setup::PlantSetup;
use skyloop_plant::status::{fill_stats, COUNTERS, WATCHED};
use skyloop_plant::summary::{timing_csv, RunContext};
use skyloop_plant::{Ending, RunSummary};
use skyloop_runtime::results::write_atomically;
use skyloop_runtime::service::{Role, ServiceContext};
use skyloop_runtime::skeleton::{self, write_summary, SummaryHeader, Supervised};
use skyloop_shared_types::messages::Topic;
use std::process::ExitCode;
use std::time::{Duration, Instant};

fn main() -> ExitCode {
    skeleton::main(Role::Plant, run)
}

fn run(args: PlantArgs) -> Result<()> {
    let setup = PlantSetup::load(&args)?;
    let (scenario, ticks) = (setup.scenario.clone(), setup.ticks);
    let mut ctx = ServiceContext::start(Role::Plant, &args.service)?;
    let cfg = ctx.loop_config.clone();
    let ports = (
        ctx.ipc.sender(Topic::Measurement)?,
        ctx.ipc.sender(Topic::Truth)?,
        ctx.ipc.receiver(Topic::Command)?,
    );
    ctx.startup_finished();
    // The loop stores its counters and beats the heartbeat; the supervision thread sends
    // WATCHDOG=1 (on progress) and STATUS=, and logs foreign commands once.
    let started = setup.started.clone().config("loop", &cfg)?.build();
    let (supervised, stats_feed) =
        Supervised::start(&ctx, &COUNTERS, WATCHED, fill_stats, started)?;
    let mut lp = setup.into_loop(ports, &cfg).with_stats_feed(stats_feed);

    let peers = lp.wait_for_peers(
        usize::from(args.readers),
        &ctx.shutdown,
        cfg.start_timeout_s,
        &supervised,
    )?;
    tracing::info!(%scenario, ticks, forever = args.forever, mode = args.clock(), "running");
    supervised.live().set_running();
    let started = Instant::now();
    let ending = if !peers {
        // Stopped while waiting for the peers: no tick ran; the summary says so.
        Ending::Interrupted
    } else if args.lockstep {
        let timeout = Duration::from_secs_f64(cfg.lockstep_timeout_s);
        lp.run_lockstep(ticks, timeout, &ctx.shutdown, &supervised)?
    } else {
        let spin_ns = u64::from(cfg.release_spin_us) * 1000;
        lp.run_realtime(ticks, spin_ns, &ctx.shutdown, &supervised)?
    };
    let wall_s = started.elapsed().as_secs_f64();
    let watchdog = supervised.finish(true);
    let (foreign, writer_changes) = (lp.foreign_commands(), lp.command_writer_changes());
    let (poll_caught, poll_missed) = lp.poll_windows();
    if cfg.poll_window_us > 0 {
        tracing::info!(
            caught = poll_caught,
            missed = poll_missed,
            "paced input: command windows that caught their input, and that closed without it"
        );
    }
    let results = lp.finish();
    let context = RunContext {
        header: SummaryHeader::new(Role::Plant, &ctx, ending.name()),
        scenario: &scenario,
        clock: args.clock(),
        forever: args.forever,
        max_miss_ratio: args.max_miss_ratio.unwrap_or(cfg.max_miss_ratio),
        loop_config: &cfg,
        wall_s,
        realtime: &ctx.realtime,
    };
    let summary = RunSummary::new(context, ending, &results, foreign, writer_changes);
    tracing::info!(
        outcome = ending.name(),
        ticks = summary.ticks,
        misses = summary.misses,
        late = summary.late,
        safe_state_ticks = summary.safe_state_ticks,
        foreign_commands = foreign,
        watchdog_pings = watchdog.pets,
        watchdog_withheld = watchdog.withheld,
        "finished"
    );
    if let Some(path) = &args.timing {
        write_atomically(path, timing_csv(&results).as_bytes())?;
    }
    write_summary(args.service.summary.as_deref(), &summary, true)?;
    match summary.failure {
        Some(reason) => bail!("the run failed: {reason}"),
        None => Ok(()),
    }
}
