//! One harness run, in order: the run's loop configuration, the CPU hogs, the cyclictest
//! baseline, the IPC floor, then the loop itself (with the stall witness beside it and the
//! law swapper if asked), and the report built from the plant's timing.csv.

use super::figure::{self, PercentilePanel};
use super::helpers::Helper;
use super::loop_config::loop_config;
use super::report::{budget_json, ratios, scaled_to_ns, summary_json, write_summary};
use super::{witness, HarnessError, HarnessOptions};
use crate::budgets::{all_pass, evaluate, BudgetResult};
use crate::cyclictest::{self, CyclictestRun};
use crate::histograms::{percentile_distribution, StageHistograms, StageSummary};
use crate::ipc_floor::{self, FloorConfig};
use crate::stages::{parse_timing_csv, record_steps};
use hdrhistogram::Histogram;
use serde_json::{json, Value};
use skyloop_controller::law_spec::LawSpec;
use skyloop_instance::swapper::{SwapPlan, Swapper};
use skyloop_instance::{RecordOptions, RunOptions};
use skyloop_runtime::results::write_atomically;
use skyloop_shared_types::config::{embedded, LatencyStage};
use std::io::Write;
use std::path::Path;
use std::time::Duration;

/// What a harness run measured.
#[derive(Debug)]
pub struct Measurement {
    /// latency.json's document.
    pub report: Value,
    histograms: StageHistograms,
    cyclictest_ns: Option<Histogram<u64>>,
    floor: StageSummary,
    budgets: Vec<BudgetResult>,
}

impl Measurement {
    /// The panels of latency.svg (none when no stage recorded anything: no figure).
    pub fn figure(&self) -> Vec<PercentilePanel> {
        figure::panels(&self.histograms, self.cyclictest_ns.as_ref())
    }

    /// Writes the summary table: stages, baselines, counts, ratios, budgets.
    pub fn write_summary(&self, out: &mut dyn Write) -> Result<(), HarnessError> {
        write_summary(
            out,
            &self.report,
            &self.histograms,
            self.cyclictest_ns.as_ref(),
            &self.floor,
            &self.budgets,
        )?;
        Ok(())
    }

    /// How many budgets failed.
    pub fn failed_budgets(&self) -> usize {
        self.budgets.iter().filter(|r| !r.pass).count()
    }
}

/// A line of what the harness does on `out`, flushed.
macro_rules! tell {
    ($out:expr, $($arg:tt)+) => {{
        writeln!($out, $($arg)+).and_then(|()| $out.flush())
    }};
}

/// Runs the harness as `options` says, saying what it does on `out`.
pub fn measure(options: &HarnessOptions, out: &mut dyn Write) -> Result<Measurement, HarnessError> {
    // The value ranges are the command line's.
    if options.swap_every_ms.is_some() && options.swap_laws.iter().all(|l| l.trim().is_empty()) {
        return Err(HarnessError::NoSwapLaws);
    }
    let budgets = embedded::budgets_or_file(options.budgets.as_deref())?;
    let config = loop_config(options)?;
    std::fs::create_dir_all(&options.out)
        .map_err(|e| HarnessError::OutDir(options.out.clone(), e))?;
    let loop_path = options.out.join("loop.ron");
    let text = ron::ser::to_string_pretty(&config, ron::ser::PrettyConfig::default())
        .map_err(HarnessError::EncodeLoopConfig)?;
    write_atomically(&loop_path, text.as_bytes())?;

    // Stress for the whole invocation, so the baselines see it too.
    let hogs: Vec<Helper> = (0..options.load)
        .map(|_| Helper::spawn(&options.helper_exe, &["bench", "hog"]))
        .collect::<Result<_, _>>()?;
    if options.load > 0 {
        tell!(out, "latency: {} CPU hog(s) running", hogs.len())?;
    }

    // Baseline 1: cyclictest on the plant's core, same priority and duration.
    let fifo = (options.fifo > 0).then_some(options.fifo);
    tell!(
        out,
        "latency: cyclictest on CPU {} for {} s …",
        options.plant_cpu,
        options.duration_s
    )?;
    // Its histogram in ns, like the stages'.
    let cyclic = cyclictest::run(&CyclictestRun {
        cpu: Some(options.plant_cpu),
        priority: fifo,
        duration_s: options.duration_s,
        interval_us: 1000,
    })
    .map(|c| (scaled_to_ns(&c.histogram), c.overflows));
    let cyclic_json = match &cyclic {
        Ok((ns, overflows)) => json!({
            "available": true,
            "stats": summary_json(&StageSummary::of(ns)),
            "overflows": overflows,
        }),
        Err(e) => {
            tell!(out, "latency: cyclictest baseline unavailable: {e}")?;
            json!({"available": false, "reason": e.to_string()})
        }
    };
    let cyclictest_ns = cyclic.ok().map(|(ns, _)| ns);

    // Baseline 2: the IPC floor between the plant's and the observer's cores.
    tell!(
        out,
        "latency: iceoryx2 ping-pong floor, CPUs {} ↔ {} …",
        options.plant_cpu,
        options.observer_cpu
    )?;
    let floor_instance = ipc_floor::floor_instance();
    let samples = options.floor_samples;
    let floor = {
        let _pong = Helper::spawn(
            &options.helper_exe,
            &[
                "bench",
                "ipc-pong",
                "--instance",
                &floor_instance,
                "--cpu",
                &options.observer_cpu.to_string(),
                "--samples",
                &samples.to_string(),
                "--period-us",
                &options.floor_period_us.to_string(),
            ],
        )?;
        // On its own thread: pinning and FIFO must not stick to the supervising thread.
        let config = FloorConfig {
            ping_cpu: Some(options.plant_cpu),
            samples,
            period_ns: options.floor_period_us * 1000,
            fifo_priority: fifo,
            ..FloorConfig::new(floor_instance.clone())
        };
        let r = std::thread::spawn(move || ipc_floor::run_ping(&config))
            .join()
            .map_err(|_| HarnessError::PingPanicked)?;
        std::thread::sleep(Duration::from_millis(200));
        r
    };
    let _ = skyloop_runtime::ports::remove_instance_leftovers(&floor_instance);
    let floor = floor.map_err(HarnessError::Floor)?;
    let floor_summary = StageSummary::of(&floor.one_way_ns);

    // The loop itself.
    tell!(
        out,
        "latency: the loop for {} s, plant on CPU {}, observer {}, controller {}, FIFO {:?} …",
        options.duration_s,
        options.plant_cpu,
        options.observer_cpu,
        options.controller_cpu,
        fifo
    )?;
    let (witness, witness_unavailable) = witness::start(
        out,
        !options.no_stall_witness,
        &[
            options.plant_cpu,
            options.observer_cpu,
            options.controller_cpu,
        ],
        fifo,
        options.duration_s,
        options.stall_trigger_us,
    )?;
    let run_dir = options.out.join("run");
    let swapper = match options.swap_every_ms {
        Some(every_ms) => {
            tell!(
                out,
                "latency: swapping the law every {every_ms} ms ({}) …",
                options.swap_laws.join(" ↔ ")
            )?;
            Some(Swapper::start(
                &options.instance,
                SwapPlan {
                    every_ms,
                    laws: options.swap_laws.clone(),
                    last_tick: (options.duration_s * 1000.0) as u64,
                },
            ))
        }
        None => None,
    };
    let run = run_loop(options, &loop_path, &run_dir, out);
    let swaps = swapper.map(Swapper::finish);
    let run = run?;
    drop(hogs);
    if let Some(s) = &swaps {
        tell!(
            out,
            "latency: swaps every {} ms: {} requested, {} accepted, {} refused, {} failed; reply p50 {:.1} / p99 {:.1} / max {:.1} ms",
            s.every_ms, s.requested, s.accepted, s.rejected, s.failed, s.reply_ms.p50_ms, s.reply_ms.p99_ms, s.reply_ms.max_ms
        )?;
        for r in &s.reasons {
            tell!(out, "latency:   {r}")?;
        }
    }

    let csv =
        std::fs::read_to_string(run_dir.join("timing.csv")).map_err(HarnessError::NoTiming)?;
    let steps = parse_timing_csv(&csv).map_err(HarnessError::Timing)?;
    let mut h = StageHistograms::default();
    let incomplete = record_steps(&mut h, &steps);
    let ticks = run["ticks"].as_u64().unwrap_or(0);
    let misses = run["misses"].as_u64().unwrap_or(0);
    let late = run["late"].as_u64().unwrap_or(0);
    let results = evaluate(&budgets, &h, misses, ticks);
    let stall_witness = witness::finish(
        out,
        witness,
        witness_unavailable,
        &steps,
        ticks,
        h.summary(LatencyStage::EndToEnd).p50_us,
    )?;

    let mut stages = serde_json::Map::new();
    for stage in LatencyStage::ALL {
        stages.insert(stage.name().into(), summary_json(&h.summary(stage)));
        write_atomically(
            &options.out.join(format!("{}.hgrm", stage.name())),
            percentile_distribution(h.get(stage)).as_bytes(),
        )?;
    }
    if let Some(ns) = &cyclictest_ns {
        write_atomically(
            &options.out.join("cyclictest.hgrm"),
            percentile_distribution(ns).as_bytes(),
        )?;
    }
    let report = json!({
        "stages": stages,
        "budgets": results.iter().map(budget_json).collect::<Vec<_>>(),
        "pass": all_pass(&results),
        "baseline": {
            "cyclictest": cyclic_json,
            "ipc_floor": {
                "one_way": summary_json(&floor_summary),
                "round_trip": summary_json(&StageSummary::of(&floor.round_trip_ns)),
                "lost": floor.lost,
                "warnings": floor.warnings,
            },
        },
        "ratios": ratios(&h, &floor_summary, cyclictest_ns.as_ref()),
        "ticks": ticks,
        "misses": misses,
        "late": late,
        "stall_witness": stall_witness,
        "steps_recorded": steps.len(),
        "recorder": run.get("recorder").cloned().unwrap_or(Value::Null),
        "steps_incomplete": incomplete,
        "load_hogs": options.load,
        "inject_delay_us": options.inject_delay_us,
        "swaps": swaps,
        "realtime": run["realtime"].clone(),
        "rss": run["rss"].clone(),
        "loop_config": loop_path.display().to_string(),
    });
    Ok(Measurement {
        report,
        histograms: h,
        cyclictest_ns,
        floor: floor_summary,
        budgets: results,
    })
}

/// The loop run of the harness (its timing judged by the budgets, misses included): its
/// run.json once it completed.
fn run_loop(
    options: &HarnessOptions,
    loop_path: &Path,
    run_dir: &Path,
    out: &mut dyn Write,
) -> Result<Value, HarnessError> {
    let run = RunOptions {
        vehicle_config: options.vehicle_config.clone(),
        law: Some(LawSpec::Builtin(skyloop_model::LawKind::SkyhookNonlinear)),
        duration_s: Some(options.duration_s),
        loop_config: Some(loop_path.to_path_buf()),
        instance: Some(options.instance.clone()),
        timing: true,
        // The directories of the law files the swaps name join the allowlist.
        plugin_dirs: options
            .swap_laws
            .iter()
            .filter(|law| law.contains('/'))
            .filter_map(|law| Path::new(law).parent().map(Path::to_path_buf))
            .collect(),
        inject_delay_us: options.inject_delay_us,
        inject_every: options.inject_every,
        max_miss_ratio: Some(1.0),
        record: options.record.clone().map(|file| RecordOptions {
            file,
            encoding: options.record_encoding,
            overwrite: false,
            split_every_s: None,
            max_size_mb: None,
        }),
        ..RunOptions::new(options.scenario.clone(), run_dir)
    };
    let finished = skyloop_instance::run(&run)?;
    tell!(out, "{}", finished.summary())?;
    Ok(finished.into_completed()?.json)
}
