//! `skyloop bench latency` (also the `skyloop-latency` binary): does the loop meet its
//! timing on this machine? In one invocation it measures the baselines — cyclictest on
//! the plant's core at the same priority and duration, and an iceoryx2 ping-pong floor
//! between two pinned processes — then runs the real three services pinned, with
//! SCHED_FIFO and mlockall where permitted, records every control step's stamps, and
//! reports each stage's percentiles, the budgets of `configs/budgets.ron` (pass or fail)
//! and the ratios to the baselines; a second cyclictest beside the loop (the stall witness,
//! [`crate::commands::latency_witness`]) says which misses fell in a stall of the machine.
//! Optional CPU hogs (`--load N`) and an injected
//! controller delay show what happens under stress.
//!
//! Exit status: 0 every budget passed; 1 a budget failed; 2 the run itself failed.

use crate::args::{LatencyArgs, RunArgs, ScenarioArgs};
use crate::commands::latency_witness;
use crate::commands::swapper::{SwapPlan, Swapper};
use crate::output::{ensure_dir, say, write_atomically, write_figure, write_json};
use crate::plot::{Panel, Scale, Series};
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use skyloop_controller::law_spec::LawSpec;
use skyloop_latency::budgets::{all_pass, evaluate, BudgetResult};
use skyloop_latency::cyclictest::{self, CyclictestRun};
use skyloop_latency::histograms::{percentile_distribution, StageHistograms, StageSummary};
use skyloop_latency::ipc_floor::{self, FloorConfig};
use skyloop_latency::stages::{parse_timing_csv, record_steps};
use skyloop_shared_types::config::{embedded, LatencyStage, LoopConfig};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// How the harness ended, for the exit status.
#[derive(Debug, thiserror::Error)]
pub enum LatencyOutcome {
    /// A budget failed (exit 1).
    #[error("{0} budget(s) failed")]
    BudgetFailed(usize),
    /// The run itself failed (exit 2).
    #[error("the latency run failed: {0:#}")]
    RunFailed(anyhow::Error),
}

/// A helper child process (CPU hog or ping-pong partner), killed when dropped.
struct Helper(Child);

impl Helper {
    fn spawn(args: &[&str]) -> Result<Self> {
        let exe = std::env::current_exe().context("cannot locate the skyloop executable")?;
        let child = Command::new(exe)
            .args(args)
            .env(
                skyloop_runtime::service::SUPERVISED_ENV,
                std::process::id().to_string(),
            )
            .stdin(Stdio::null())
            .spawn()
            .context("cannot start a helper process")?;
        Ok(Self(child))
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `skyloop bench hog`: spins on one CPU until killed (the harness's `--load`).
pub fn hog() -> Result<()> {
    follow_parent();
    let mut x = 0u64;
    loop {
        x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
    }
}

/// `skyloop bench ipc-pong`: the partner process of the IPC floor.
pub fn ipc_pong(instance: &str, cpu: Option<usize>, samples: u64, period_us: u64) -> Result<()> {
    follow_parent();
    let config = FloorConfig {
        pong_cpu: cpu,
        samples,
        period_ns: period_us * 1000,
        ..FloorConfig::new(instance)
    };
    ipc_floor::run_pong(&config, ipc_floor::DEFAULT_PONG_STOP_AFTER)?;
    Ok(())
}

/// A helper stops when the harness dies, even by SIGKILL.
fn follow_parent() {
    if std::env::var_os(skyloop_runtime::service::SUPERVISED_ENV).is_some() {
        let _ = nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGKILL);
    }
}

/// The loop configuration of the run: the given one (or embedded) with the harness's
/// cores and real-time settings.
fn loop_config(args: &LatencyArgs) -> Result<LoopConfig> {
    let mut c = embedded::loop_or_file(args.loop_config.as_deref())?;
    c.instance = args.instance.clone();
    c.plant.cpu = Some(args.plant_cpu);
    c.observer.cpu = Some(args.observer_cpu);
    c.controller.cpu = Some(args.controller_cpu);
    for s in [&mut c.plant, &mut c.observer, &mut c.controller] {
        s.fifo_priority = (args.fifo > 0).then_some(args.fifo);
        s.lock_memory = !args.no_mlock;
    }
    if let Some(v) = args.release_spin_us {
        c.release_spin_us = v;
    }
    if let Some(v) = args.poll_window_us {
        c.poll_window_us = v;
    }
    if let Some(v) = args.poll_lead_us {
        c.poll_lead_us = v;
    }
    if c.poll_lead_us > c.poll_window_us {
        bail!(
            "--poll-lead-us {} is longer than the poll window ({} µs): the window would close \
             before the input is due",
            c.poll_lead_us,
            c.poll_window_us
        );
    }
    Ok(c)
}

/// Runs `skyloop bench latency`.
pub fn run(vehicle_config: Option<&Path>, args: &LatencyArgs) -> Result<(), LatencyOutcome> {
    let report = measure(vehicle_config, args).map_err(LatencyOutcome::RunFailed)?;
    let failed = report["budgets"]
        .as_array()
        .map(|b| b.iter().filter(|r| r["pass"] == false).count())
        .unwrap_or(0);
    if failed > 0 {
        return Err(LatencyOutcome::BudgetFailed(failed));
    }
    Ok(())
}

fn measure(vehicle_config: Option<&Path>, args: &LatencyArgs) -> Result<Value> {
    // The value ranges are clap's (`crate::ranges`).
    if args.swap_every_ms.is_some() && args.swap_laws.iter().all(|l| l.trim().is_empty()) {
        bail!("--swap-every-ms needs at least one law in --swap-laws");
    }
    let budgets = embedded::budgets_or_file(args.budgets.as_deref())?;
    let config = loop_config(args)?;
    ensure_dir(&args.out)?;
    let loop_path = args.out.join("loop.ron");
    let text = ron::ser::to_string_pretty(&config, ron::ser::PrettyConfig::default())
        .context("cannot encode the loop configuration")?;
    write_atomically(&loop_path, text.as_bytes())?;

    // Stress for the whole invocation, so the baselines see it too.
    let hogs: Vec<Helper> = (0..args.load)
        .map(|_| Helper::spawn(&["bench", "hog"]))
        .collect::<Result<_>>()?;
    if args.load > 0 {
        say!("latency: {} CPU hog(s) running", hogs.len())?;
    }

    // Baseline 1: cyclictest on the plant's core, same priority and duration.
    let fifo = (args.fifo > 0).then_some(args.fifo);
    say!(
        "latency: cyclictest on CPU {} for {} s …",
        args.plant_cpu,
        args.duration
    )?;
    // Its histogram in ns, like the stages'.
    let cyclic = cyclictest::run(&CyclictestRun {
        cpu: Some(args.plant_cpu),
        priority: fifo,
        duration_s: args.duration,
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
            say!("latency: cyclictest baseline unavailable: {e}")?;
            json!({"available": false, "reason": e.to_string()})
        }
    };

    // Baseline 2: the IPC floor between the plant's and the observer's cores.
    say!(
        "latency: iceoryx2 ping-pong floor, CPUs {} ↔ {} …",
        args.plant_cpu,
        args.observer_cpu
    )?;
    let floor_instance = ipc_floor::floor_instance();
    let samples = args.floor_samples;
    let floor = {
        let _pong = Helper::spawn(&[
            "bench",
            "ipc-pong",
            "--instance",
            &floor_instance,
            "--cpu",
            &args.observer_cpu.to_string(),
            "--samples",
            &samples.to_string(),
            "--period-us",
            &args.floor_period_us.to_string(),
        ])?;
        // On its own thread: pinning and FIFO must not stick to the supervising thread.
        let config = FloorConfig {
            ping_cpu: Some(args.plant_cpu),
            samples,
            period_ns: args.floor_period_us * 1000,
            fifo_priority: fifo,
            ..FloorConfig::new(floor_instance.clone())
        };
        let r = std::thread::spawn(move || ipc_floor::run_ping(&config))
            .join()
            .map_err(|_| anyhow::anyhow!("the IPC floor's ping thread panicked"))?;
        std::thread::sleep(Duration::from_millis(200));
        r
    };
    let _ = skyloop_runtime::ports::remove_instance_leftovers(&floor_instance);
    let floor = floor.context("the IPC floor measurement failed")?;
    let floor_summary = StageSummary::of(&floor.one_way_ns);

    // The loop itself.
    say!(
        "latency: the loop for {} s, plant on CPU {}, observer {}, controller {}, FIFO {:?} …",
        args.duration,
        args.plant_cpu,
        args.observer_cpu,
        args.controller_cpu,
        fifo
    )?;
    let (witness, witness_unavailable) = latency_witness::start(
        !args.no_stall_witness,
        &[args.plant_cpu, args.observer_cpu, args.controller_cpu],
        fifo,
        args.duration,
        args.stall_trigger_us,
    )?;
    let run_dir = args.out.join("run");
    let swapper = match args.swap_every_ms {
        Some(every_ms) => {
            say!(
                "latency: swapping the law every {every_ms} ms ({}) …",
                args.swap_laws.join(" ↔ ")
            )?;
            Some(Swapper::start(
                &args.instance,
                SwapPlan {
                    every_ms,
                    laws: args.swap_laws.clone(),
                    last_tick: (args.duration * 1000.0) as u64,
                },
            ))
        }
        None => None,
    };
    let run = crate::commands::run::run(
        vehicle_config,
        &RunArgs {
            run: ScenarioArgs {
                scenario: args.scenario.clone(),
                law: Some(LawSpec::Builtin(skyloop_model::LawKind::SkyhookNonlinear)),
                law_params: None,
                speed: None,
                duration: Some(args.duration),
                observer: Default::default(),
            },
            lockstep: false,
            loop_config: Some(loop_path.clone()),
            instance: Some(args.instance.clone()),
            out: run_dir.clone(),
            timing: true,
            controller_config: None,
            // The directories of the law files `--swap-laws` names join the allowlist.
            plugin_dirs: args
                .swap_laws
                .iter()
                .filter(|law| law.contains('/'))
                .filter_map(|law| Path::new(law).parent().map(Path::to_path_buf))
                .collect(),
            inject_delay_us: args.inject_delay_us,
            inject_every: args.inject_every,
            // The harness judges the loop's timing by its budgets (misses included).
            max_miss_ratio: Some(1.0),
            json: false,
            record: args.record.clone(),
            record_encoding: crate::args::RecordEncoding {
                encoding: args.record_encoding.encoding,
            },
            overwrite: false,
            record_split_every: None,
            record_max_size: None,
        },
    )
    .map(|r| r.json);
    let swaps = swapper.map(Swapper::finish);
    let run = run?;
    drop(hogs);
    if let Some(s) = &swaps {
        say!(
            "latency: swaps every {} ms: {} requested, {} accepted, {} refused, {} failed; reply p50 {:.1} / p99 {:.1} / max {:.1} ms",
            s.every_ms, s.requested, s.accepted, s.rejected, s.failed, s.reply_ms.p50_ms, s.reply_ms.p99_ms, s.reply_ms.max_ms
        )?;
        for r in &s.reasons {
            say!("latency:   {r}")?;
        }
    }

    let csv = std::fs::read_to_string(run_dir.join("timing.csv"))
        .context("the plant wrote no timing.csv")?;
    let steps = parse_timing_csv(&csv).map_err(anyhow::Error::msg)?;
    let mut h = StageHistograms::default();
    let incomplete = record_steps(&mut h, &steps);
    let ticks = run["ticks"].as_u64().unwrap_or(0);
    let misses = run["misses"].as_u64().unwrap_or(0);
    let late = run["late"].as_u64().unwrap_or(0);
    let results = evaluate(&budgets, &h, misses, ticks);
    let stall_witness = latency_witness::finish(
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
            &args.out.join(format!("{}.hgrm", stage.name())),
            percentile_distribution(h.get(stage)).as_bytes(),
        )?;
    }
    if let Ok((ns, _)) = &cyclic {
        write_atomically(
            &args.out.join("cyclictest.hgrm"),
            percentile_distribution(ns).as_bytes(),
        )?;
    }
    let release = h.summary(LatencyStage::ReleaseLateness);
    let e2e = h.summary(LatencyStage::EndToEnd);
    let mut ratios = json!({
        "end_to_end_p99_to_three_hop_floor_p99_ratio": e2e.p99_us / (3.0 * floor_summary.p99_us),
        "end_to_end_p50_to_three_hop_floor_p50_ratio": e2e.p50_us / (3.0 * floor_summary.p50_us),
    });
    for stage in [
        LatencyStage::MeasurementToObserver,
        LatencyStage::EstimateToController,
        LatencyStage::CommandToPlant,
    ] {
        let s = h.summary(stage);
        ratios[format!("{}_p50_to_floor_ratio", stage.name())] =
            json!(s.p50_us / floor_summary.p50_us);
        ratios[format!("{}_p99_to_floor_ratio", stage.name())] =
            json!(s.p99_us / floor_summary.p99_us);
    }
    if let Ok((ns, _)) = &cyclic {
        let base = StageSummary::of(ns);
        for (name, ours, theirs) in [
            ("p50", release.p50_us, base.p50_us),
            ("p99", release.p99_us, base.p99_us),
            ("p999", release.p999_us, base.p999_us),
            ("max", release.max_us, base.max_us),
        ] {
            ratios[format!("release_lateness_{name}_to_cyclictest_ratio")] = json!(ours / theirs);
        }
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
        "ratios": ratios,
        "ticks": ticks,
        "misses": misses,
        "late": late,
        "stall_witness": stall_witness,
        "steps_recorded": steps.len(),
        "recorder": run.get("recorder").cloned().unwrap_or(Value::Null),
        "steps_incomplete": incomplete,
        "load_hogs": args.load,
        "inject_delay_us": args.inject_delay_us,
        "swaps": swaps,
        "realtime": run["realtime"].clone(),
        "rss": run["rss"].clone(),
        "loop_config": loop_path.display().to_string(),
    });
    write_json(&args.out.join("latency.json"), &report)?;
    plot(
        &args.out.join("latency.svg"),
        &h,
        cyclic.as_ref().ok().map(|c| &c.0),
    )?;
    print_summary(
        &report,
        &h,
        cyclic.as_ref().ok().map(|c| &c.0),
        &floor_summary,
        &results,
    )?;
    say!(
        "wrote {}/latency.json, latency.svg and one .hgrm per stage",
        args.out.display()
    )?;
    Ok(report)
}

/// A cyclictest histogram (µs) in ns, like the stage histograms.
fn scaled_to_ns(us: &hdrhistogram::Histogram<u64>) -> hdrhistogram::Histogram<u64> {
    let mut ns = skyloop_latency::histograms::new_histogram();
    for v in us.iter_recorded() {
        let _ = ns.record_n(v.value_iterated_to() * 1000, v.count_at_value());
    }
    ns
}

/// One budget's verdict, its limit and measurement keyed by their unit (`limit_us` or
/// `limit_ratio`, …).
fn budget_json(r: &BudgetResult) -> Value {
    let mut v = json!({"name": r.name});
    v[format!("limit_{}", r.unit)] = json!(r.limit_us);
    v[format!("measured_{}", r.unit)] = json!(r.measured_us);
    v["pass"] = json!(r.pass);
    v
}

fn summary_json(s: &StageSummary) -> Value {
    serde_json::to_value(s).unwrap_or(Value::Null)
}

/// Percentile plot: latency against 1/(1 − percentile), every stage and cyclictest; one
/// panel up to p99.9 (where a linear axis still shows the hundreds of microseconds) and
/// one over the whole range (the stalls).
fn plot(
    path: &Path,
    h: &StageHistograms,
    cyclictest_ns: Option<&hdrhistogram::Histogram<u64>>,
) -> Result<()> {
    let curve = |label: &str, hist: &hdrhistogram::Histogram<u64>, max_x: f64| {
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for v in hist.iter_quantiles(5) {
            let q = v.quantile_iterated_to();
            if q < 1.0 && 1.0 / (1.0 - q) <= max_x {
                x.push(1.0 / (1.0 - q));
                y.push(v.value_iterated_to() as f64 * 1e-3);
            }
        }
        Series {
            label: label.to_string(),
            x,
            y,
        }
    };
    let panel = |title: &str, max_x: f64| {
        let mut series: Vec<Series> = LatencyStage::ALL
            .iter()
            .filter(|s| !h.get(**s).is_empty())
            .map(|s| curve(s.name(), h.get(*s), max_x))
            .collect();
        if let Some(c) = cyclictest_ns {
            series.push(curve("cyclictest (baseline)", c, max_x));
        }
        Panel {
            title: title.into(),
            x_label: "1/(1 − percentile): 10 = p90, 100 = p99, 1000 = p99.9".into(),
            y_label: "latency [µs]".into(),
            x_scale: Scale::Log,
            series,
        }
    };
    let panels = [
        panel("up to p99.9", 1000.0),
        panel("the whole distribution", f64::INFINITY),
    ];
    if panels[0].series.is_empty() {
        return Ok(());
    }
    write_figure(path, "skyloop latency by stage", &panels, 1)
}

fn print_summary(
    report: &Value,
    h: &StageHistograms,
    cyclictest_ns: Option<&hdrhistogram::Histogram<u64>>,
    floor: &StageSummary,
    results: &[BudgetResult],
) -> Result<()> {
    say!(
        "\n{:<26} {:>9} {:>9} {:>9} {:>10} {:>10} {:>8}",
        "stage",
        "p50 µs",
        "p99 µs",
        "p99.9 µs",
        "p99.99 µs",
        "max µs",
        "count"
    )?;
    let row = |name: &str, s: &StageSummary| {
        say!(
            "{:<26} {:>9.1} {:>9.1} {:>9.1} {:>10.1} {:>10.1} {:>8}",
            name,
            s.p50_us,
            s.p99_us,
            s.p999_us,
            s.p9999_us,
            s.max_us,
            s.count
        )
    };
    for stage in LatencyStage::ALL {
        row(stage.name(), &h.summary(stage))?;
    }
    match cyclictest_ns {
        Some(c) => row("cyclictest (baseline)", &StageSummary::of(c))?,
        None => say!(
            "cyclictest (baseline)      unavailable: {}",
            report["baseline"]["cyclictest"]["reason"]
                .as_str()
                .unwrap_or("?")
        )?,
    }
    row("ipc floor, one hop", floor)?;
    say!(
        "\nticks {}, misses {}, late {}",
        report["ticks"],
        report["misses"],
        report["late"]
    )?;
    if let Some(r) = report["ratios"].as_object() {
        for (k, v) in r {
            let name = k.strip_suffix("_ratio").unwrap_or(k);
            say!("ratio {name}: {:.2}", v.as_f64().unwrap_or(f64::NAN))?;
        }
    }
    for r in results {
        say!(
            "budget {:<24} {:>10.3} {} (limit {:.3}) {}",
            r.name,
            r.measured_us,
            r.unit,
            r.limit_us,
            if r.pass { "PASS" } else { "FAIL" }
        )?;
    }
    Ok(())
}
