//! `skyloop demo`, the main job: two drives, each with `passive` and then
//! `skyhook-nonlinear`, each run for real in the three-process loop at 1 kHz — the
//! paper's bump at 12 m/s (where the nonlinear law gains about 1 % in heave RMS), then a
//! short ISO 8608 drive (class C at 12 m/s, 10 s), where a law pays tens of percent.
//! Prints comfort beside road holding and the loop's latency, and writes `report.md`
//! with an SVG of each drive. The plotted trajectories are the in-process replays of the
//! loop runs (with the loop's own missed commands); their digests are checked against
//! the loop's, so the plot is the loop's trajectory, bit for bit.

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

/// One drive of the demo.
struct Drive {
    /// The built-in scenario.
    scenario: &'static str,
    /// Speed, m/s.
    speed_m_s: f64,
    /// Length, s (`None`: the scenario's).
    duration_s: Option<f64>,
    /// Directory of its runs under `--out` and stem of its figure.
    stem: &'static str,
    /// What the report calls it.
    title: String,
}

/// The ISO 8608 drive: class C (the embedded scenario's) at 12 m/s for 10 s.
const ISO_SPEED_M_S: f64 = 12.0;
const ISO_DURATION_S: f64 = 10.0;

/// Runs `skyloop demo`.
pub fn run(vehicle_config: Option<&Path>, args: &DemoArgs) -> Result<()> {
    let model = VehicleModel::load(vehicle_config)?;
    ensure_dir(&args.out)?;
    let drives = [
        Drive {
            scenario: "bump",
            speed_m_s: args.speed,
            duration_s: None,
            stem: "demo",
            title: format!("bump at {} m/s", args.speed),
        },
        Drive {
            scenario: "iso8608",
            speed_m_s: ISO_SPEED_M_S,
            duration_s: Some(ISO_DURATION_S),
            stem: "demo-iso8608",
            title: format!("ISO 8608 class C road at {ISO_SPEED_M_S} m/s, {ISO_DURATION_S} s"),
        },
    ];
    // Runs that missed more ticks than loop.ron's `max_miss_ratio`: the report is still
    // written (its trajectories replay the loop's misses exactly), then the demo fails.
    let mut failures: Vec<String> = Vec::new();
    let mut report = String::new();
    let mut all_runs: Vec<(String, Value)> = Vec::new();
    let mut figures_written = Vec::new();
    for drive in &drives {
        let mut scenario = embedded::scenario(drive.scenario)?;
        scenario
            .set_speed_m_s(drive.speed_m_s)
            .map_err(anyhow::Error::msg)?;
        if let Some(d) = drive.duration_s {
            scenario.duration_s = d;
        }
        let mut runs: Vec<(LawKind, Value, RunOutput)> = Vec::new();
        for law in [LawKind::Passive, LawKind::SkyhookNonlinear] {
            say!(
                "demo: {}, {law}, three-process loop at 1 kHz …",
                drive.title
            )?;
            let out_dir = args.out.join(drive.stem).join(law.name());
            let run = run_loop(
                vehicle_config,
                &RunArgs {
                    run: ScenarioArgs {
                        scenario: drive.scenario.into(),
                        law: Some(LawSpec::Builtin(law)),
                        law_params: None,
                        speed: Some(drive.speed_m_s),
                        duration: drive.duration_s,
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
                failures.push(format!("{}, {law}: {reason}", drive.title));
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
                bail!(
                    "the in-process replay of the {law} run on the {} does not reproduce its digest",
                    drive.title
                );
            }
            all_runs.push((format!("{}, {law}", drive.scenario), run.clone()));
            runs.push((law, run, replay));
        }
        let svg = format!("{}-{}.svg", "demo", drive.scenario);
        let plotted: Vec<(&str, &RunOutput)> = runs.iter().map(|(l, _, r)| (l.name(), r)).collect();
        figures::time_response(&args.out.join(&svg), &scenario, &plotted)?;
        report.push_str(&drive_markdown(&drive.title, &svg, &runs));
        figures_written.push(svg);
    }
    let report = report_markdown(&report, &all_runs);
    write_atomically(&args.out.join("report.md"), report.as_bytes())?;
    say_raw!("{report}")?;
    say!(
        "wrote {}/report.md and {}",
        args.out.display(),
        figures_written.join(", ")
    )?;
    if !failures.is_empty() {
        bail!("{}", failures.join("; "));
    }
    Ok(())
}

/// One drive's section: comfort beside road holding for each law, and the nonlinear
/// law's change against passive.
fn drive_markdown(title: &str, svg: &str, runs: &[(LawKind, Value, RunOutput)]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## {title}\n");
    let _ = writeln!(md, "| law | heave RMS [m/s²] | heave Wk RMS [m/s²] | pitch RMS [rad/s²] | roll RMS [rad/s²] | largest DLC | most time off ground [%] | lift-offs | smallest ground force [kN] |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for (law, _, replay) in runs {
        let m = &replay.metrics;
        let _ = writeln!(
            md,
            "| {law} | {:.4} | {:.4} | {:.4} | {:.4} | {:.3} | {:.1} | {} | {:.1} |",
            m.heave_acc_rms,
            m.heave_acc_wk_rms_m_s2,
            m.pitch_acc_rms,
            m.roll_acc_rms,
            m.dynamic_load_coefficient_max,
            100.0 * m.fraction_off_ground_max,
            m.lift_off_events_total,
            m.ground_force_min_n / 1000.0
        );
    }
    if let [(_, _, p), (_, _, n)] = runs {
        let change = |a: f64, b: f64| 100.0 * (a / b - 1.0);
        let (p, n) = (&p.metrics, &n.metrics);
        let _ = writeln!(
            md,
            "\nskyhook-nonlinear vs passive: heave RMS {:+.1} %, Wk RMS {:+.1} %, largest DLC {:+.1} %",
            change(n.heave_acc_rms, p.heave_acc_rms),
            change(n.heave_acc_wk_rms_m_s2, p.heave_acc_wk_rms_m_s2),
            change(n.dynamic_load_coefficient_max, p.dynamic_load_coefficient_max)
        );
    }
    let _ = writeln!(md, "\n![{title}]({svg})\n");
    md
}

fn report_markdown(drives: &str, runs: &[(String, Value)]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# skyloop demo: the three-process loop on two roads\n");
    let observer = runs
        .first()
        .and_then(|(_, r)| r["observer"].as_str())
        .unwrap_or("?");
    let _ = writeln!(md, "Each law ran for real: plant, observer and controller as separate processes over iceoryx2 at 1 kHz (real time on CLOCK_MONOTONIC). The law reads the `{observer}` observer's estimate built from the plant's sensors (configs/sensors.ron, configs/observer.ron). Comfort: RMS of the body's accelerations and the ISO 2631 Wk-weighted heave RMS; road holding: the largest dynamic load coefficient of a wheel (σ of its ground force ÷ static load), its time off the ground (ground force ≤ 0; the paper's bilateral tyre then pulls) and the smallest ground force.\n");
    md.push_str(drives);
    let _ = writeln!(md, "## Loop timing\n");
    let _ = writeln!(md, "| run | ticks | misses | late | safe-state ticks | release lateness p50 / p99 / max [µs] | tick release → command p50 / p99 / max [µs] |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for (name, run) in runs {
        let p = |k: &str, q: &str| run[k][q].as_f64().unwrap_or(f64::NAN);
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {:.0} / {:.0} / {:.0} | {:.0} / {:.0} / {:.0} |",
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
        "\nA missed command is held (docs/design.md §2); the trajectories in the figures are the loop runs themselves, reproduced in process with their missed ticks (digests checked)."
    );
    md
}
