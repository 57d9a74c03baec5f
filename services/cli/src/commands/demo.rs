//! `skyloop demo`, the main job: the bump at 12 m/s with `passive` and then
//! `skyhook-nonlinear`, each run for real in the three-process loop at 1 kHz. Prints the
//! Table-2-style comparison and the loop's latency, and writes `report.md` with an SVG of
//! both runs. The plotted trajectories are the in-process replays of the two loop runs
//! (with the loop's own missed commands); their digests are checked against the loop's,
//! so the plot is the loop's trajectory, bit for bit.

use super::figures;
use super::run::{misses_of, run as run_loop};
use crate::args::{DemoArgs, RunArgs, ScenarioArgs};
use crate::observing::ObserverSetup;
use crate::output::{ensure_dir, say, say_raw, write_atomically};
use anyhow::{bail, Result};
use serde_json::Value;
use skyloop_controller::law_spec::LawSpec;
use skyloop_model::command_policy::CommandPolicy;
use skyloop_model::sim::Misses;
use skyloop_model::{LawKind, LawParams, RunOutput, VehicleModel};
use skyloop_shared_types::config::embedded;
use std::fmt::Write as _;
use std::path::Path;

/// Runs `skyloop demo`.
pub fn run(vehicle_config: Option<&Path>, args: &DemoArgs) -> Result<()> {
    let model = VehicleModel::load(vehicle_config)?;
    let mut scenario = embedded::scenario("bump")?;
    scenario
        .set_speed_m_s(args.speed)
        .map_err(anyhow::Error::msg)?;
    ensure_dir(&args.out)?;
    let mut runs: Vec<(LawKind, Value, RunOutput)> = Vec::new();
    // Runs that missed more ticks than loop.ron's `max_miss_ratio`: the report is still
    // written (its trajectories replay the loop's misses exactly), then the demo fails.
    let mut failures: Vec<String> = Vec::new();
    for law in [LawKind::Passive, LawKind::SkyhookNonlinear] {
        say!(
            "demo: bump at {} m/s, {law}, three-process loop at 1 kHz …",
            args.speed
        )?;
        let out_dir = args.out.join("demo").join(law.name());
        let run = run_loop(
            vehicle_config,
            &RunArgs {
                run: ScenarioArgs {
                    scenario: "bump".into(),
                    law: Some(LawSpec::Builtin(law)),
                    law_params: None,
                    speed: Some(args.speed),
                    duration: None,
                    observer: Default::default(),
                },
                lockstep: false,
                loop_config: args.loop_config.clone(),
                instance: args.instance.clone(),
                out: out_dir.clone(),
                timing: false,
                controller_config: None,
                plugin_dirs: Vec::new(),
                inject_delay_us: None,
                inject_every: 1,
                max_miss_ratio: args.max_miss_ratio,
                json: false,
                record: None,
                record_encoding: crate::args::RecordEncoding {
                    encoding: skyloop_recording::MessageEncoding::default(),
                },
                overwrite: false,
                record_split_every: None,
                record_max_size: None,
            },
        )?;
        if let Some(reason) = &run.failure {
            failures.push(format!("{law}: {reason}"));
        }
        let run = run.json;
        let (ticks, limit, safe) = misses_of(&run, &out_dir.join("run.json"))?;
        let mut replayed_law = law.instantiate(&LawParams::from_model(&model));
        let replay = ObserverSetup::from_args(&Default::default())?.simulate(
            &model,
            &scenario,
            replayed_law.as_mut(),
            Some(Misses {
                ticks: &ticks,
                policy: CommandPolicy::new(limit, safe),
            }),
            |_, _| {},
        )?;
        if run["trajectory_digest"].as_str() != Some(replay.digest_hex.as_str()) {
            bail!("the in-process replay of the {law} run does not reproduce its digest");
        }
        runs.push((law, run, replay));
    }
    let report = report_markdown(args.speed, &runs);
    let plotted: Vec<(&str, &RunOutput)> = runs.iter().map(|(l, _, r)| (l.name(), r)).collect();
    figures::time_response(&args.out.join("demo-bump.svg"), &scenario, &plotted)?;
    write_atomically(&args.out.join("report.md"), report.as_bytes())?;
    say_raw!("{report}")?;
    say!("wrote {}/report.md and demo-bump.svg", args.out.display())?;
    if !failures.is_empty() {
        bail!("{}", failures.join("; "));
    }
    Ok(())
}

fn report_markdown(speed: f64, runs: &[(LawKind, Value, RunOutput)]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# skyloop demo: bump at {speed} m/s in the three-process loop\n"
    );
    let observer = runs
        .first()
        .and_then(|(_, r, _)| r["observer"].as_str())
        .unwrap_or("?");
    let _ = writeln!(md, "Each law ran for real: plant, observer and controller as separate processes over iceoryx2 at 1 kHz (real time on CLOCK_MONOTONIC). The law reads the `{observer}` observer's estimate built from the plant's sensors (configs/sensors.ron, configs/observer.ron).\n");
    let _ = writeln!(md, "| law | heave RMS [m/s²] | heave max | pitch RMS [rad/s²] | pitch max | roll RMS [rad/s²] | roll max |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for (law, run, _) in runs {
        let m = &run["metrics"];
        let f = |k: &str| m[k].as_f64().unwrap_or(f64::NAN);
        let _ = writeln!(
            md,
            "| {law} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
            f("heave_acc_rms_m_s2"),
            f("heave_acc_max_m_s2"),
            f("pitch_acc_rms_rad_s2"),
            f("pitch_acc_max_rad_s2"),
            f("roll_acc_rms_rad_s2"),
            f("roll_acc_max_rad_s2")
        );
    }
    if let [(_, p, _), (_, n, _)] = runs {
        let rms = |r: &Value| {
            r["metrics"]["heave_acc_rms_m_s2"]
                .as_f64()
                .unwrap_or(f64::NAN)
        };
        let _ = writeln!(
            md,
            "\nskyhook-nonlinear vs passive, heave RMS: {:+.1} %",
            100.0 * (rms(n) / rms(p) - 1.0)
        );
    }
    let _ = writeln!(md, "\n## Loop timing\n");
    let _ = writeln!(md, "| law | ticks | misses | late | safe-state ticks | release lateness p50 / p99 / max [µs] | tick release → command p50 / p99 / max [µs] |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for (law, run, _) in runs {
        let p = |k: &str, q: &str| run[k][q].as_f64().unwrap_or(f64::NAN);
        let _ = writeln!(
            md,
            "| {law} | {} | {} | {} | {} | {:.0} / {:.0} / {:.0} | {:.0} / {:.0} / {:.0} |",
            run["ticks"],
            run["misses"],
            run["late"],
            run["safe_state_ticks"],
            p("release_lateness_us", "p50_us"),
            p("release_lateness_us", "p99_us"),
            p("release_lateness_us", "max_us"),
            p("end_to_end_us", "p50_us"),
            p("end_to_end_us", "p99_us"),
            p("end_to_end_us", "max_us"),
        );
    }
    let _ = writeln!(
        md,
        "\nA missed command is held (docs/design.md §2); the trajectories in `demo-bump.svg` are the loop runs themselves, reproduced in process with their missed ticks (digests checked).\n\n![bump](demo-bump.svg)"
    );
    md
}
