//! `skyloop paper`: reproduces the paper's experiments for its three laws — the steps of
//! Figs. 8–10, the bump of Tables 2–4 at 12–16 m/s, the transmissibility sweeps of Figs.
//! 11–15 — plus the model's natural frequencies. Runs the independent simulations on all
//! cores with a progress bar and writes `paper.json`, `tables.md` and SVG figures.
//!
//! Beyond the paper, and kept apart from its tables and figures: the hybrid
//! skyhook–groundhook law on the same bump and sine sweeps, compared with passive and the
//! nonlinear skyhook, plus the transmissibility of the damped road wheels near the wheel
//! hop (`beyond_the_paper` in `paper.json`, `beyond-the-paper.md`, `beyond-*.svg`).

use super::figures::{self, Curve};
use crate::args::PaperArgs;
use crate::output::{ensure_dir, say, say_raw, write_atomically, write_json};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use skyloop_model::checks::check_scenario;
use skyloop_model::laws::{groundhook_damping_n_s_m, HybridGains};
use skyloop_model::metrics::exposure_times_s;
use skyloop_model::metrics::transmissibility::{
    log_spaced_hz, TransmissibilityMeter, FLOOR_DB, OUTPUTS,
};
use skyloop_model::modes::natural_modes;
use skyloop_model::sim::run_ticks;
use skyloop_model::sweep::{transmissibility_point, TransmissibilityPoint};
use skyloop_model::{simulate, LawKind, LawParams, Plant, Road, RunOutput, VehicleModel};
use skyloop_shared_types::config::{
    embedded, RoadConfig, ScenarioConfig, SineCase, SineRoad, SweepConfig,
};
use skyloop_shared_types::stations::{DAMPER_NAMES, DAMPER_STATIONS};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

/// Bump speeds of Tables 2–4, m/s.
pub const BUMP_SPEEDS_M_S: [f64; 5] = [12.0, 13.0, 14.0, 15.0, 16.0];
/// The step scenarios of Figs. 8–10.
const STEP_SCENARIOS: [(&str, u32); 3] = [("step-heave", 8), ("step-pitch", 9), ("step-roll", 10)];

/// Laws beyond the paper: run on the bump and the sine sweeps, reported apart.
const BEYOND_LAWS: [LawKind; 1] = [LawKind::HybridSkyhookGroundhook];
/// The comparison of the beyond-the-paper part: passive, the paper's law, the hybrid.
const BEYOND_COMPARISON: [LawKind; 3] = [
    LawKind::Passive,
    LawKind::SkyhookNonlinear,
    LawKind::HybridSkyhookGroundhook,
];
/// Frequency band of the body resonances (heave 1.45 Hz, pitch 1.37 Hz, roll 1.97 Hz), Hz.
const BODY_BAND_HZ: (f64, f64) = (0.5, 4.0);
/// Frequency band of the wheel hop (10.88–10.91 Hz), Hz.
const WHEEL_BAND_HZ: (f64, f64) = (7.0, 15.0);
/// The wheel-hop sweep of the damped road wheels: front-axle sine, 9.5–12.5 Hz in
/// 0.25 Hz steps.
const WHEEL_HOP_CASE: SineCase = SineCase::FrontAxle;
const WHEEL_HOP_POINTS: usize = 13;
const WHEEL_HOP_MIN_HZ: f64 = 9.5;
const WHEEL_HOP_STEP_HZ: f64 = 0.25;
/// Damper slots of the road wheels the front-axle sine drives (right-1, left-1).
const WHEEL_HOP_DAMPERS: [usize; 2] = [0, 2];

/// The paper's Tables 2–4: per speed, (passive RMS, passive max, controlled RMS,
/// controlled max) of heave [m/s²], pitch and roll [rad/s²; the paper prints m/s²].
const PAPER_TABLES: [[[f64; 4]; 5]; 3] = [
    [
        [0.0734, 0.4627, 0.0727, 0.4568],
        [0.0556, 0.4319, 0.0548, 0.4274],
        [0.0453, 0.4037, 0.0442, 0.4004],
        [0.0391, 0.3821, 0.0377, 0.3795],
        [0.0356, 0.3600, 0.0340, 0.3581],
    ],
    [
        [0.0416, 0.2853, 0.0407, 0.2849],
        [0.0330, 0.2176, 0.0320, 0.2126],
        [0.0282, 0.2126, 0.0273, 0.2041],
        [0.0253, 0.2010, 0.0245, 0.1920],
        [0.0223, 0.1785, 0.0216, 0.1696],
    ],
    [
        [0.0185, 0.0804, 0.0177, 0.0813],
        [0.0144, 0.0651, 0.0135, 0.0643],
        [0.0119, 0.0602, 0.0110, 0.0595],
        [0.0105, 0.0567, 0.0095, 0.0561],
        [0.0096, 0.0531, 0.0087, 0.0528],
    ],
];
/// The paper's exposure times: whole chassis (one wheel), s.
const PAPER_EXPOSURE_S: [(f64, f64); 5] = [
    (0.50, 0.0828),
    (0.46, 0.0765),
    (0.43, 0.0710),
    (0.40, 0.0663),
    (0.37, 0.0621),
];

#[derive(Debug, Clone)]
enum Job {
    Step {
        index: usize,
        law: LawKind,
    },
    Bump {
        index: usize,
        law: LawKind,
    },
    Sine {
        case: SineCase,
        law: LawKind,
        freq_index: usize,
    },
    WheelHop {
        law: LawKind,
        freq_index: usize,
    },
}

enum JobResult {
    Run(Box<RunOutput>),
    Point(TransmissibilityPoint),
    WheelHop(WheelHopPoint),
}

/// Transmissibility (Eq. 29) of the two damped road wheels that the front-axle sine
/// drives, at one frequency.
#[derive(Debug, Clone, Copy)]
struct WheelHopPoint {
    frequency_hz: f64,
    /// Road wheel right-1, road wheel left-1, body heave; dB re 1 m/m.
    db: [f64; 3],
    converged: bool,
}

/// Runs `skyloop paper`.
pub fn run(model: &VehicleModel, args: &PaperArgs) -> Result<()> {
    let started = Instant::now();
    ensure_dir(&args.out)?;
    // The paper's roads on this vehicle (`--config`): none may lift a wheel off.
    let checked = |name: &str| -> Result<ScenarioConfig> {
        let s = embedded::scenario_loaded(name)?;
        check_scenario(model, &s, None)?;
        Ok(s.into_inner())
    };
    let steps: Vec<ScenarioConfig> = STEP_SCENARIOS
        .iter()
        .map(|(name, _)| checked(name))
        .collect::<Result<_>>()?;
    let bumps: Vec<ScenarioConfig> = BUMP_SPEEDS_M_S
        .iter()
        .map(|&v| {
            let mut s = checked("bump")?;
            s.set_speed_m_s(v).map_err(anyhow::Error::msg)?;
            Ok(s)
        })
        .collect::<Result<_>>()?;
    let sine = match checked("sine")?.road {
        RoadConfig::Sine(s) => s,
        _ => bail!("the embedded sine scenario is not a sine road"),
    };
    // Within [2, 1000]: `--frequencies` by clap, the sweep's count by the configuration.
    let count = args.frequencies.unwrap_or(sine.sweep.count);
    let freqs = log_spaced_hz(sine.sweep.min_hz, sine.sweep.max_hz, count as usize);

    let wheel_hop_hz: Vec<f64> = (0..WHEEL_HOP_POINTS)
        .map(|i| WHEEL_HOP_MIN_HZ + WHEEL_HOP_STEP_HZ * i as f64)
        .collect();
    // The paper's laws and, for the bump and the sine sweeps, those beyond it.
    let swept_laws: Vec<LawKind> = LawKind::PAPER.into_iter().chain(BEYOND_LAWS).collect();

    // Longest jobs first (low-frequency sine points), so that the cores finish together.
    let mut jobs = Vec::new();
    for freq_index in 0..freqs.len() {
        for case in SineCase::ALL {
            for &law in &swept_laws {
                jobs.push(Job::Sine {
                    case,
                    law,
                    freq_index,
                });
            }
        }
    }
    for freq_index in 0..wheel_hop_hz.len() {
        for law in BEYOND_COMPARISON {
            jobs.push(Job::WheelHop { law, freq_index });
        }
    }
    for index in 0..bumps.len() {
        for &law in &swept_laws {
            jobs.push(Job::Bump { index, law });
        }
    }
    for index in 0..steps.len() {
        for law in LawKind::PAPER {
            jobs.push(Job::Step { index, law });
        }
    }
    let workers = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let results = run_parallel(&jobs, workers, args.quiet, |job| match job {
        Job::Step { index, law } => JobResult::Run(Box::new(simulate(model, &steps[*index], *law))),
        Job::Bump { index, law } => JobResult::Run(Box::new(simulate(model, &bumps[*index], *law))),
        Job::Sine {
            case,
            law,
            freq_index,
        } => JobResult::Point(transmissibility_point(
            model,
            *law,
            *case,
            sine.amplitude_m,
            freqs[*freq_index],
            sine.ramp_periods,
            &sine.sweep,
        )),
        Job::WheelHop { law, freq_index } => JobResult::WheelHop(wheel_hop_point(
            model,
            *law,
            sine.amplitude_m,
            wheel_hop_hz[*freq_index],
            sine.ramp_periods,
            &sine.sweep,
        )),
    })?;

    let mut step_runs = BTreeMap::new();
    let mut bump_runs = BTreeMap::new();
    let mut points = BTreeMap::new();
    let mut wheel_hop = BTreeMap::new();
    for (job, result) in jobs.iter().zip(results) {
        match (job, result) {
            (Job::Step { index, law }, JobResult::Run(r)) => {
                step_runs.insert((*index, *law), r);
            }
            (Job::Bump { index, law }, JobResult::Run(r)) => {
                bump_runs.insert((*index, *law), r);
            }
            (
                Job::Sine {
                    case,
                    law,
                    freq_index,
                },
                JobResult::Point(p),
            ) => {
                points.insert((case.paper_figure(), *law, *freq_index), p);
            }
            (Job::WheelHop { law, freq_index }, JobResult::WheelHop(p)) => {
                wheel_hop.insert((*law, *freq_index), p);
            }
            _ => unreachable!("every job kind returns its own result kind"),
        }
    }

    let modes = natural_modes(model);
    let paper_json = json!({
        "generator": format!("skyloop {} paper", env!("CARGO_PKG_VERSION")),
        "modes_hz": modes.iter().map(|m| m.frequency_hz).collect::<Vec<_>>(),
        "modes": modes,
        "bump": bump_json(model, &bumps, &bump_runs, &LawKind::PAPER),
        "steps": steps_json(&steps, &step_runs),
        "transmissibility": transmissibility_json(&freqs, &points, &sine, &LawKind::PAPER),
        "beyond_the_paper": beyond_json(model, &bumps, &bump_runs, &freqs, &points, &sine, &wheel_hop),
    });
    write_json(&args.out.join("paper.json"), &paper_json)?;
    write_atomically(
        &args.out.join("tables.md"),
        tables_markdown(model, &bump_runs, &modes).as_bytes(),
    )?;
    let beyond_md = beyond_markdown(model, &bump_runs, &freqs, &points, &wheel_hop);
    write_atomically(&args.out.join("beyond-the-paper.md"), beyond_md.as_bytes())?;

    for (index, (name, fig)) in STEP_SCENARIOS.iter().enumerate() {
        let runs: Vec<(&str, &RunOutput)> = LawKind::PAPER
            .iter()
            .map(|l| (l.name(), step_runs[&(index, *l)].as_ref()))
            .collect();
        figures::time_response(
            &args.out.join(format!("fig{fig:02}-{name}.svg")),
            &steps[index],
            &runs,
        )?;
    }
    for (index, v) in BUMP_SPEEDS_M_S.iter().enumerate() {
        for (laws, prefix) in [
            (&LawKind::PAPER[..], "bump"),
            (&BEYOND_COMPARISON[..], "beyond-hybrid-bump"),
        ] {
            let runs: Vec<(&str, &RunOutput)> = laws
                .iter()
                .map(|l| (l.name(), bump_runs[&(index, *l)].as_ref()))
                .collect();
            figures::time_response(
                &args.out.join(format!("{prefix}-{v:.0}m_s.svg")),
                &bumps[index],
                &runs,
            )?;
        }
    }
    for case in SineCase::ALL {
        let fig = case.paper_figure();
        transmissibility_figure(
            &args.out.join(format!("fig{fig:02}-{}.svg", case.name())),
            &format!("Fig. {fig}: transmissibility, {} excitation", case.name()),
            &LawKind::PAPER,
            &freqs,
            &points,
            fig,
        )?;
        transmissibility_figure(
            &args.out.join(format!("beyond-hybrid-{}.svg", case.name())),
            &format!(
                "Beyond the paper (cf. Fig. {fig}): transmissibility with the hybrid law, {} excitation",
                case.name()
            ),
            &BEYOND_COMPARISON,
            &freqs,
            &points,
            fig,
        )?;
    }
    let unconverged = points.values().filter(|p| !p.converged).count();
    say!(
        "paper: {} simulations on {workers} threads in {:.1} s; wrote {}",
        jobs.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    )?;
    if unconverged > 0 {
        say!("note: {unconverged} of {} transmissibility points reached the time limit before steady state (their last window is reported; see `converged` in paper.json)", points.len())?;
    }
    say_raw!("{}", tables_markdown(model, &bump_runs, &modes))?;
    say_raw!("{beyond_md}")?;
    Ok(())
}

/// One transmissibility figure (z, pitch, roll) of sine case `fig` for `laws`.
fn transmissibility_figure(
    path: &std::path::Path,
    title: &str,
    laws: &[LawKind],
    freqs: &[f64],
    points: &BTreeMap<(u32, LawKind, usize), TransmissibilityPoint>,
    fig: u32,
) -> Result<()> {
    let per_law: Vec<(LawKind, [Vec<f64>; 3])> = laws
        .iter()
        .map(|&law| {
            let db = |k: usize| {
                (0..freqs.len())
                    .map(|i| points[&(fig, law, i)].db[k])
                    .collect::<Vec<f64>>()
            };
            (law, [db(0), db(1), db(2)])
        })
        .collect();
    let curves: Vec<Curve<'_>> = per_law
        .iter()
        .map(|(law, db)| Curve {
            law: law.name(),
            freq_hz: freqs,
            db: [&db[0], &db[1], &db[2]],
        })
        .collect();
    figures::transmissibility(path, title, &curves)
}

/// Transmissibility (Eq. 29) of the road wheels right-1 and left-1 and of the body heave
/// under the front-axle sine at `frequency_hz`: the same run from rest, settling and
/// window convergence as [`transmissibility_point`], with the damped wheels as outputs.
fn wheel_hop_point(
    model: &VehicleModel,
    law: LawKind,
    amplitude_m: f64,
    frequency_hz: f64,
    ramp_periods: f64,
    sweep: &SweepConfig,
) -> WheelHopPoint {
    let tick_s = model.config.tick_period_s;
    let road = Road::sine(
        model,
        WHEEL_HOP_CASE,
        amplitude_m,
        frequency_hz,
        ramp_periods,
    );
    let reference = road.clone();
    let mut plant = Plant::new(model.clone(), road);
    let mut law = law.instantiate(&LawParams::from_model(model));
    let mut meter = TransmissibilityMeter::new(
        frequency_hz,
        tick_s,
        sweep.settle_s + ramp_periods / frequency_hz,
        sweep.window_s,
        sweep.tolerance_db,
    );
    let wheels = WHEEL_HOP_DAMPERS.map(|d| DAMPER_STATIONS[d]);
    let max_ticks = (sweep.max_s / tick_s).round() as u64;
    let mut done = false;
    while !done && plant.tick() < max_ticks {
        let ticks = 500.min(max_ticks - plant.tick());
        run_ticks(&mut plant, law.as_mut(), ticks, |s| {
            if !done {
                let w = reference.reference_input_m(s.time_s);
                done = meter.push(
                    w,
                    [
                        s.state.wheel_heave_m(wheels[0]),
                        s.state.wheel_heave_m(wheels[1]),
                        s.state.heave_m(),
                    ],
                );
            }
        });
    }
    WheelHopPoint {
        frequency_hz,
        db: meter.latest_db().unwrap_or([FLOOR_DB; 3]),
        converged: meter.converged_db().is_some(),
    }
}

/// The largest of `db` over the frequencies within `band`: (dB, Hz).
fn band_peak(freqs: &[f64], db: impl Fn(usize) -> f64, band: (f64, f64)) -> (f64, f64) {
    (0..freqs.len())
        .filter(|&i| (band.0..=band.1).contains(&freqs[i]))
        .map(|i| (db(i), freqs[i]))
        .fold((f64::NEG_INFINITY, f64::NAN), |best, p| {
            if p.0 > best.0 {
                p
            } else {
                best
            }
        })
}

/// Wheel-to-ground force at the four damped road wheels over a run: the smallest value
/// (negative: the bilateral tyre in tension) and the RMS of its change from the static
/// preload, N.
fn damped_wheel_loads_n(model: &VehicleModel, run: &RunOutput) -> (f64, f64) {
    let mut min_n = f64::INFINITY;
    let (mut sum_sq, mut count) = (0.0, 0usize);
    for s in &run.samples {
        for j in DAMPER_STATIONS {
            let force = s.ground_force_n[j];
            min_n = min_n.min(force);
            let dynamic = force - model.ground_preload_n[j];
            sum_sq += dynamic * dynamic;
            count += 1;
        }
    }
    (min_n, (sum_sq / count.max(1) as f64).sqrt())
}

/// The hybrid law's gains as the `hybrid` law runs them in `skyloop paper`.
fn hybrid_gains_json(model: &VehicleModel) -> Value {
    let gains = HybridGains::default();
    json!({
        "skyhook_share": gains.skyhook_share,
        "groundhook_zeta": gains.groundhook_zeta,
        "groundhook_damping_n_s_m":
            groundhook_damping_n_s_m(&LawParams::from_model(model), gains.groundhook_zeta),
    })
}

/// The bump rows of `beyond_the_paper`: those of `bump` for [`BEYOND_COMPARISON`], plus
/// the wheel-to-ground force at the damped road wheels.
fn beyond_bump_json(
    model: &VehicleModel,
    bumps: &[ScenarioConfig],
    runs: &BTreeMap<(usize, LawKind), Box<RunOutput>>,
) -> Value {
    let mut rows = bump_json(model, bumps, runs, &BEYOND_COMPARISON);
    if let Value::Array(rows) = &mut rows {
        let keys = (0..bumps.len()).flat_map(|i| BEYOND_COMPARISON.map(|law| (i, law)));
        for (row, key) in rows.iter_mut().zip(keys) {
            let (min_n, rms_n) = damped_wheel_loads_n(model, &runs[&key]);
            row["damped_wheel_ground_force_min_n"] = json!(min_n);
            row["damped_wheel_dynamic_load_rms_n"] = json!(rms_n);
        }
    }
    rows
}

/// `beyond_the_paper` of `paper.json`: the hybrid law beside passive and the nonlinear
/// skyhook on the bump and the sine sweeps, and the wheel-hop sweep of the damped wheels.
fn beyond_json(
    model: &VehicleModel,
    bumps: &[ScenarioConfig],
    bump_runs: &BTreeMap<(usize, LawKind), Box<RunOutput>>,
    freqs: &[f64],
    points: &BTreeMap<(u32, LawKind, usize), TransmissibilityPoint>,
    sine: &SineRoad,
    wheel_hop: &BTreeMap<(LawKind, usize), WheelHopPoint>,
) -> Value {
    let mut peaks = Vec::new();
    for case in SineCase::ALL {
        for law in BEYOND_COMPARISON {
            for (k, output) in OUTPUTS.iter().enumerate() {
                let db = |i: usize| points[&(case.paper_figure(), law, i)].db[k];
                let (body_db, body_hz) = band_peak(freqs, db, BODY_BAND_HZ);
                let (wheel_db, wheel_hz) = band_peak(freqs, db, WHEEL_BAND_HZ);
                peaks.push(json!({
                    "case": case.name(),
                    "law": law.name(),
                    "output": output,
                    "body_band_hz": [BODY_BAND_HZ.0, BODY_BAND_HZ.1],
                    "body_peak_db": body_db,
                    "body_peak_hz": body_hz,
                    "wheel_band_hz": [WHEEL_BAND_HZ.0, WHEEL_BAND_HZ.1],
                    "wheel_peak_db": wheel_db,
                    "wheel_peak_hz": wheel_hz,
                }));
            }
        }
    }
    let hop_hz: Vec<f64> = (0..WHEEL_HOP_POINTS)
        .map(|i| wheel_hop[&(LawKind::Passive, i)].frequency_hz)
        .collect();
    let mut hop = Vec::new();
    for law in BEYOND_COMPARISON {
        let pts: Vec<&WheelHopPoint> = (0..WHEEL_HOP_POINTS)
            .map(|i| &wheel_hop[&(law, i)])
            .collect();
        let outputs = [
            format!("wheel {}", DAMPER_NAMES[WHEEL_HOP_DAMPERS[0]]),
            format!("wheel {}", DAMPER_NAMES[WHEEL_HOP_DAMPERS[1]]),
            "z".to_string(),
        ];
        for (k, output) in outputs.iter().enumerate() {
            hop.push(json!({
                "case": WHEEL_HOP_CASE.name(),
                "law": law.name(),
                "output": output,
                "freq_hz": hop_hz,
                "db": pts.iter().map(|p| p.db[k]).collect::<Vec<_>>(),
                "converged": pts.iter().map(|p| p.converged).collect::<Vec<_>>(),
                "peak_db": pts.iter().map(|p| p.db[k]).fold(f64::NEG_INFINITY, f64::max),
            }));
        }
    }
    json!({
        "hybrid": {
            "law": LawKind::HybridSkyhookGroundhook.name(),
            "gains": hybrid_gains_json(model),
            "compared_with": BEYOND_COMPARISON.map(LawKind::name),
            "bump": beyond_bump_json(model, bumps, bump_runs),
            "transmissibility": transmissibility_json(freqs, points, sine, &BEYOND_COMPARISON),
            "transmissibility_peaks": peaks,
            "wheel_hop": hop,
        }
    })
}

/// `beyond-the-paper.md`: the hybrid law beside passive and the nonlinear skyhook, in the
/// layout of Tables 2–4, then the transmissibility peaks near the body and wheel
/// resonances and the wheel-hop sweep of the damped wheels.
fn beyond_markdown(
    model: &VehicleModel,
    runs: &BTreeMap<(usize, LawKind), Box<RunOutput>>,
    freqs: &[f64],
    points: &BTreeMap<(u32, LawKind, usize), TransmissibilityPoint>,
    wheel_hop: &BTreeMap<(LawKind, usize), WheelHopPoint>,
) -> String {
    let gains = HybridGains::default();
    let c_gnd = groundhook_damping_n_s_m(&LawParams::from_model(model), gains.groundhook_zeta);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Beyond the paper: hybrid skyhook–groundhook\n\n`hybrid`: F = α·F_sky + (1 − α)·F_gnd per damper, α = {}, ζ_g = {} (c_gnd = {c_gnd:.0} N·s/m), \
         compared with `passive` and `skyhook-nonlinear`.",
        gains.skyhook_share, gains.groundhook_zeta
    );
    let titles = [
        ("Bump: vertical acceleration of the body", "m/s²"),
        ("Bump: angular acceleration, pitch", "rad/s²"),
        ("Bump: angular acceleration, roll", "rad/s²"),
    ];
    for (t, (title, unit)) in titles.iter().enumerate() {
        let _ = writeln!(md, "\n### {title} [{unit}]\n");
        let _ = writeln!(
            md,
            "| V [m/s] | passive RMS | passive max | nonlinear RMS | nonlinear max | hybrid RMS | hybrid max | hybrid vs nonlinear RMS | hybrid vs passive RMS |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
        for (i, &v) in BUMP_SPEEDS_M_S.iter().enumerate() {
            let pick = |law: LawKind| rms_and_max(&runs[&(i, law)].metrics, t);
            let [p, n, h] = BEYOND_COMPARISON.map(pick);
            let _ = writeln!(
                md,
                "| {v:.0} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:+.1} % | {:+.1} % |",
                p.0,
                p.1,
                n.0,
                n.1,
                h.0,
                h.1,
                100.0 * (h.0 / n.0 - 1.0),
                100.0 * (h.0 / p.0 - 1.0)
            );
        }
    }
    let _ = writeln!(
        md,
        "\n### Bump: wheel-to-ground forces [N] (negative: the bilateral tyre in tension)\n"
    );
    let _ = writeln!(
        md,
        "| V [m/s] | min, 14 wheels: passive | nonlinear | hybrid | min, 4 damped wheels: passive | nonlinear | hybrid | dynamic RMS, 4 damped wheels: passive | nonlinear | hybrid |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for (i, &v) in BUMP_SPEEDS_M_S.iter().enumerate() {
        let all = BEYOND_COMPARISON.map(|law| runs[&(i, law)].metrics.ground_force_min_n);
        let damped = BEYOND_COMPARISON.map(|law| damped_wheel_loads_n(model, &runs[&(i, law)]));
        let _ = writeln!(
            md,
            "| {v:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
            all[0],
            all[1],
            all[2],
            damped[0].0,
            damped[1].0,
            damped[2].0,
            damped[0].1,
            damped[1].1,
            damped[2].1
        );
    }
    let _ = writeln!(
        md,
        "\n### Transmissibility of the body heave z: peaks near the body ({}–{} Hz) and wheel ({}–{} Hz) resonances [dB @ Hz]\n",
        BODY_BAND_HZ.0, BODY_BAND_HZ.1, WHEEL_BAND_HZ.0, WHEEL_BAND_HZ.1
    );
    let _ = writeln!(
        md,
        "| case (fig.) | passive body | nonlinear body | hybrid body | passive wheel | nonlinear wheel | hybrid wheel |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for case in SineCase::ALL {
        let fig = case.paper_figure();
        let peak = |law: LawKind, band| band_peak(freqs, |i| points[&(fig, law, i)].db[0], band);
        let body = BEYOND_COMPARISON.map(|law| peak(law, BODY_BAND_HZ));
        let wheel = BEYOND_COMPARISON.map(|law| peak(law, WHEEL_BAND_HZ));
        let cell = |(db, hz): (f64, f64)| format!("{db:+.1} @ {hz:.2}");
        let _ = writeln!(
            md,
            "| {} ({fig}) | {} | {} | {} | {} | {} | {} |",
            case.name(),
            cell(body[0]),
            cell(body[1]),
            cell(body[2]),
            cell(wheel[0]),
            cell(wheel[1]),
            cell(wheel[2])
        );
    }
    let names = WHEEL_HOP_DAMPERS.map(|d| DAMPER_NAMES[d]);
    let _ = writeln!(
        md,
        "\n### Wheel hop: transmissibility of the damped road wheels {} and {} and of the body heave, {} sine [dB re 1 m/m]\n",
        names[0],
        names[1],
        WHEEL_HOP_CASE.name()
    );
    let _ = writeln!(
        md,
        "| f [Hz] | passive {0} | nonlinear {0} | hybrid {0} | passive {1} | nonlinear {1} | hybrid {1} | passive z | nonlinear z | hybrid z |",
        names[0], names[1]
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    let mut peak = [[f64::NEG_INFINITY; 3]; 3];
    for i in 0..WHEEL_HOP_POINTS {
        let p = BEYOND_COMPARISON.map(|law| wheel_hop[&(law, i)]);
        let mut row = format!("| {:.2} |", p[0].frequency_hz);
        for (k, peak_k) in peak.iter_mut().enumerate() {
            for (pl, peak_kl) in p.iter().zip(peak_k.iter_mut()) {
                let _ = write!(
                    row,
                    " {:+.2}{} |",
                    pl.db[k],
                    if pl.converged { "" } else { "*" }
                );
                *peak_kl = peak_kl.max(pl.db[k]);
            }
        }
        let _ = writeln!(md, "{row}");
    }
    let mut row = "| **peak** |".to_string();
    for pk in &peak {
        for v in pk {
            let _ = write!(row, " **{v:+.2}** |");
        }
    }
    let _ = writeln!(md, "{row}");
    let _ = writeln!(
        md,
        "\n`*`: the point reached the time limit before two successive windows agreed (the last window is shown)."
    );
    md
}

/// Runs `work` over `jobs` on `workers` threads; results come back in job order.
fn run_parallel<J: Sync, R: Send>(
    jobs: &[J],
    workers: usize,
    quiet: bool,
    work: impl Fn(&J) -> R + Sync,
) -> Result<Vec<R>> {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(jobs.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} simulations (eta {eta})",
        )
        .context("progress bar template")?,
    );
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel();
    let mut results: Vec<Option<R>> = (0..jobs.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            let tx = tx.clone();
            let (next, work) = (&next, &work);
            scope.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= jobs.len() {
                    break;
                }
                if tx.send((i, work(&jobs[i]))).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        for (i, r) in rx {
            results[i] = Some(r);
            bar.inc(1);
        }
    });
    bar.finish_and_clear();
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.with_context(|| format!("simulation {i} did not finish (a worker panicked)"))
        })
        .collect()
}

fn bump_json(
    model: &VehicleModel,
    bumps: &[ScenarioConfig],
    runs: &BTreeMap<(usize, LawKind), Box<RunOutput>>,
    laws: &[LawKind],
) -> Value {
    let mut rows = Vec::new();
    for (index, scenario) in bumps.iter().enumerate() {
        let speed = scenario.speed_m_s().unwrap_or_default();
        let (chassis, wheel) = exposure_times_s(model, speed);
        for &law in laws {
            let r = &runs[&(index, law)];
            let mut row = serde_json::to_value(&r.metrics).unwrap_or_default();
            row["speed_m_s"] = json!(speed);
            row["law"] = json!(law.name());
            row["exposure_time_s"] = json!(chassis);
            row["wheel_exposure_time_s"] = json!(wheel);
            row["trajectory_digest"] = json!(r.digest_hex);
            rows.push(row);
        }
    }
    Value::Array(rows)
}

fn steps_json(
    steps: &[ScenarioConfig],
    runs: &BTreeMap<(usize, LawKind), Box<RunOutput>>,
) -> Value {
    let mut rows = Vec::new();
    for (index, scenario) in steps.iter().enumerate() {
        for law in LawKind::PAPER {
            let r = &runs[&(index, law)];
            rows.push(json!({
                "scenario": scenario.name,
                "law": law.name(),
                "metrics": serde_json::to_value(&r.metrics).unwrap_or_default(),
                "trajectory_digest": r.digest_hex,
            }));
        }
    }
    Value::Array(rows)
}

fn transmissibility_json(
    freqs: &[f64],
    points: &BTreeMap<(u32, LawKind, usize), TransmissibilityPoint>,
    sine: &SineRoad,
    laws: &[LawKind],
) -> Value {
    let mut rows = Vec::new();
    for case in SineCase::ALL {
        for &law in laws {
            for (k, output) in OUTPUTS.iter().enumerate() {
                let pts: Vec<&TransmissibilityPoint> = (0..freqs.len())
                    .map(|i| &points[&(case.paper_figure(), law, i)])
                    .collect();
                rows.push(json!({
                    "case": case.name(),
                    "figure": case.paper_figure(),
                    "law": law.name(),
                    "output": output,
                    "amplitude_m": sine.amplitude_m,
                    "freq_hz": freqs,
                    "db": pts.iter().map(|p| p.db[k]).collect::<Vec<_>>(),
                    "converged": pts.iter().map(|p| p.converged).collect::<Vec<_>>(),
                }));
            }
        }
    }
    Value::Array(rows)
}

/// Tables 2–4 in the paper's layout (the paper's three laws), ours beside the paper's, and
/// the natural frequencies.
fn tables_markdown(
    model: &VehicleModel,
    runs: &BTreeMap<(usize, LawKind), Box<RunOutput>>,
    modes: &[skyloop_model::modes::Mode],
) -> String {
    let mut md = String::new();
    let titles = [
        (
            "Table 2. Vertical acceleration of the body at the centre of gravity",
            "m/s²",
        ),
        ("Table 3. Angular acceleration, pitch", "rad/s²"),
        ("Table 4. Angular acceleration, roll", "rad/s²"),
    ];
    for (t, (title, unit)) in titles.iter().enumerate() {
        let _ = writeln!(md, "\n### {title} [{unit}]\n");
        let _ = writeln!(
            md,
            "| V [m/s] | exposure [s] | passive RMS | passive max | linear RMS | linear max | nonlinear RMS | nonlinear max | nonlinear vs passive RMS | paper passive RMS | paper controlled RMS | paper Δ RMS |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for (i, &v) in BUMP_SPEEDS_M_S.iter().enumerate() {
            let pick = |law: LawKind| rms_and_max(&runs[&(i, law)].metrics, t);
            let (p, l, n) = (
                pick(LawKind::Passive),
                pick(LawKind::SkyhookLinear),
                pick(LawKind::SkyhookNonlinear),
            );
            let (chassis, wheel) = exposure_times_s(model, v);
            let paper = PAPER_TABLES[t][i];
            let _ = writeln!(
                md,
                "| {v:.0} | {chassis:.2} ({wheel:.4}) | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:+.1} % | {:.4} | {:.4} | {:+.1} % |",
                p.0,
                p.1,
                l.0,
                l.1,
                n.0,
                n.1,
                100.0 * (n.0 / p.0 - 1.0),
                paper[0],
                paper[2],
                100.0 * (paper[2] / paper[0] - 1.0)
            );
            debug_assert!(PAPER_EXPOSURE_S[i].0 > 0.0);
        }
    }
    let _ = writeln!(
        md,
        "\nPaper's exposure times [s]: {}",
        PAPER_EXPOSURE_S
            .iter()
            .map(|(c, w)| format!("{c:.2} ({w:.4})"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        md,
        "\n### Natural frequencies of the model linearised at static equilibrium\n"
    );
    let _ = writeln!(
        md,
        "| # | f [Hz] | dominant coordinate | energy share |\n|---|---|---|---|"
    );
    for (i, m) in modes.iter().enumerate() {
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:?} | {:.3} |",
            i + 1,
            m.frequency_hz,
            m.shape,
            m.share
        );
    }
    md
}

/// RMS (Eq. 28) and peak of the bump table `axis`: 0 heave, 1 pitch, 2 roll.
fn rms_and_max(m: &skyloop_model::metrics::RunMetrics, axis: usize) -> (f64, f64) {
    match axis {
        0 => (m.heave_acc_rms, m.heave_acc_max),
        1 => (m.pitch_acc_rms, m.pitch_acc_max),
        _ => (m.roll_acc_rms, m.roll_acc_max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::stations::{station_index, Side};

    #[test]
    fn every_law_is_either_the_papers_or_reported_beyond_it() {
        for law in LawKind::ALL {
            assert!(
                law.is_paper() != BEYOND_LAWS.contains(&law),
                "{law} must be in exactly one of LawKind::PAPER and BEYOND_LAWS"
            );
        }
        assert_eq!(LawKind::PAPER.len() + BEYOND_LAWS.len(), LawKind::ALL.len());
        for law in BEYOND_LAWS {
            assert!(BEYOND_COMPARISON.contains(&law));
        }
    }

    #[test]
    fn wheel_hop_sweep_spans_the_wheel_hop_modes_on_the_damped_front_wheels() {
        let last = WHEEL_HOP_MIN_HZ + WHEEL_HOP_STEP_HZ * (WHEEL_HOP_POINTS - 1) as f64;
        assert!(
            WHEEL_HOP_MIN_HZ < 10.88 && last > 10.91,
            "{WHEEL_HOP_MIN_HZ}..{last}"
        );
        assert_eq!(
            WHEEL_HOP_DAMPERS.map(|d| DAMPER_STATIONS[d]),
            [station_index(Side::Right, 0), station_index(Side::Left, 0)]
        );
    }

    #[test]
    fn band_peak_picks_the_largest_value_inside_the_band() {
        let f = [0.5, 1.0, 2.0, 8.0, 11.0, 20.0];
        let db = [5.0, 1.0, 3.0, -9.0, -2.0, 40.0];
        assert_eq!(band_peak(&f, |i| db[i], (0.8, 4.0)), (3.0, 2.0));
        assert_eq!(band_peak(&f, |i| db[i], (7.0, 15.0)), (-2.0, 11.0));
    }
}
