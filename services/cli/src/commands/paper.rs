//! `skyloop paper`: reproduces the paper's experiments for all three laws — the steps of
//! Figs. 8–10, the bump of Tables 2–4 at 12–16 m/s, the transmissibility sweeps of Figs.
//! 11–15 — plus the model's natural frequencies. Runs the independent simulations on all
//! cores with a progress bar and writes `paper.json`, `tables.md` and SVG figures.

use super::figures::{self, Curve};
use crate::args::PaperArgs;
use crate::output::{ensure_dir, write_atomically, write_json};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use skyloop_model::metrics::exposure_times_s;
use skyloop_model::metrics::transmissibility::{log_spaced_hz, OUTPUTS};
use skyloop_model::modes::natural_modes;
use skyloop_model::sweep::{transmissibility_point, TransmissibilityPoint};
use skyloop_model::{simulate, LawKind, RunOutput, VehicleModel};
use skyloop_shared_types::config::{embedded, RoadConfig, ScenarioConfig, SineCase, SineRoad};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

/// Bump speeds of Tables 2–4, m/s.
pub const BUMP_SPEEDS_M_S: [f64; 5] = [12.0, 13.0, 14.0, 15.0, 16.0];
/// The step scenarios of Figs. 8–10.
const STEP_SCENARIOS: [(&str, u32); 3] = [("step-heave", 8), ("step-pitch", 9), ("step-roll", 10)];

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
}

enum JobResult {
    Run(Box<RunOutput>),
    Point(TransmissibilityPoint),
}

/// Runs `skyloop paper`.
pub fn run(model: &VehicleModel, args: &PaperArgs) -> Result<()> {
    let started = Instant::now();
    ensure_dir(&args.out)?;
    let steps: Vec<ScenarioConfig> = STEP_SCENARIOS
        .iter()
        .map(|(name, _)| embedded::scenario(name))
        .collect::<Result<_, _>>()?;
    let bumps: Vec<ScenarioConfig> = BUMP_SPEEDS_M_S
        .iter()
        .map(|&v| {
            let mut s = embedded::scenario("bump")?;
            s.set_speed_m_s(v).map_err(anyhow::Error::msg)?;
            Ok(s)
        })
        .collect::<Result<_>>()?;
    let sine = match embedded::scenario("sine")?.road {
        RoadConfig::Sine(s) => s,
        _ => bail!("the embedded sine scenario is not a sine road"),
    };
    let count = args.frequencies.unwrap_or(sine.sweep.count);
    if !(2..=1000).contains(&count) {
        bail!("--frequencies must be within [2, 1000], got {count}");
    }
    let freqs = log_spaced_hz(sine.sweep.min_hz, sine.sweep.max_hz, count as usize);

    // Longest jobs first (low-frequency sine points), so that the cores finish together.
    let mut jobs = Vec::new();
    for freq_index in 0..freqs.len() {
        for case in SineCase::ALL {
            for law in LawKind::ALL {
                jobs.push(Job::Sine {
                    case,
                    law,
                    freq_index,
                });
            }
        }
    }
    for index in 0..bumps.len() {
        for law in LawKind::ALL {
            jobs.push(Job::Bump { index, law });
        }
    }
    for index in 0..steps.len() {
        for law in LawKind::ALL {
            jobs.push(Job::Step { index, law });
        }
    }
    let workers = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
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
    })?;

    let mut step_runs = BTreeMap::new();
    let mut bump_runs = BTreeMap::new();
    let mut points = BTreeMap::new();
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
            _ => unreachable!("every job kind returns its own result kind"),
        }
    }

    let modes = natural_modes(model);
    let paper_json = json!({
        "generator": format!("skyloop {} paper", env!("CARGO_PKG_VERSION")),
        "modes_hz": modes.iter().map(|m| m.frequency_hz).collect::<Vec<_>>(),
        "modes": modes,
        "bump": bump_json(model, &bumps, &bump_runs),
        "steps": steps_json(&steps, &step_runs),
        "transmissibility": transmissibility_json(&freqs, &points, &sine),
    });
    write_json(&args.out.join("paper.json"), &paper_json)?;
    write_atomically(
        &args.out.join("tables.md"),
        tables_markdown(model, &bump_runs, &modes).as_bytes(),
    )?;

    for (index, (name, fig)) in STEP_SCENARIOS.iter().enumerate() {
        let runs: Vec<(&str, &RunOutput)> = LawKind::ALL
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
        let runs: Vec<(&str, &RunOutput)> = LawKind::ALL
            .iter()
            .map(|l| (l.name(), bump_runs[&(index, *l)].as_ref()))
            .collect();
        figures::time_response(
            &args.out.join(format!("bump-{v:.0}m_s.svg")),
            &bumps[index],
            &runs,
        )?;
    }
    for case in SineCase::ALL {
        let fig = case.paper_figure();
        let per_law: Vec<(LawKind, [Vec<f64>; 3])> = LawKind::ALL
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
                freq_hz: &freqs,
                db: [&db[0], &db[1], &db[2]],
            })
            .collect();
        figures::transmissibility(
            &args.out.join(format!("fig{fig:02}-{}.svg", case.name())),
            &format!("Fig. {fig}: transmissibility, {} excitation", case.name()),
            &curves,
        )?;
    }
    let unconverged = points.values().filter(|p| !p.converged).count();
    println!(
        "paper: {} simulations on {workers} threads in {:.1} s; wrote {}",
        jobs.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    if unconverged > 0 {
        println!("note: {unconverged} of {} transmissibility points reached the time limit before steady state (their last window is reported; see `converged` in paper.json)", points.len());
    }
    print!("{}", tables_markdown(model, &bump_runs, &modes));
    Ok(())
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
) -> Value {
    let mut rows = Vec::new();
    for (index, scenario) in bumps.iter().enumerate() {
        let speed = scenario.speed_m_s().unwrap_or_default();
        let (chassis, wheel) = exposure_times_s(model, speed);
        for law in LawKind::ALL {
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
        for law in LawKind::ALL {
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
) -> Value {
    let mut rows = Vec::new();
    for case in SineCase::ALL {
        for law in LawKind::ALL {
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

/// Tables 2–4 in the paper's layout, ours beside the paper's, and the natural frequencies.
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
            let pick = |law: LawKind| {
                let m = &runs[&(i, law)].metrics;
                match t {
                    0 => (m.heave_acc_rms, m.heave_acc_max),
                    1 => (m.pitch_acc_rms, m.pitch_acc_max),
                    _ => (m.roll_acc_rms, m.roll_acc_max),
                }
            };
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
