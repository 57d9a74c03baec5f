//! Benchmarks that print numbers and assert nothing (these machines are shared and noisy):
//! `skyloop bench sim`, how fast the plant and a law simulate on one core (simulated
//! seconds per wall second) on the bump and an ISO 8608 road; `skyloop bench accuracy`,
//! how close the integrator settings come to a much finer solution of the same model.

use crate::args::{BenchAccuracyArgs, BenchSimArgs};
use crate::output::say;
use anyhow::{Context, Result};
use skyloop_model::checks::check_scenario;
use skyloop_model::sim::{run_ticks, tick_count};
use skyloop_model::{simulate, LawKind, LawParams, Plant, Road, VehicleModel};
use skyloop_shared_types::config::{embedded, IntegratorConfig, VehicleConfig};
use std::time::Instant;

/// Pins the benchmark's thread to `cpu`, if given, saying so (or that it could not).
pub fn pin_benchmark(cpu: Option<usize>) -> Result<()> {
    if let Some(cpu) = cpu {
        let ids = core_affinity::get_core_ids().unwrap_or_default();
        match ids.into_iter().find(|c| c.id == cpu) {
            Some(id) if core_affinity::set_for_current(id) => say!("pinned to CPU {cpu}")?,
            _ => say!("warning: could not pin to CPU {cpu}; running unpinned")?,
        }
    }
    Ok(())
}

/// Runs `skyloop bench sim`.
pub fn run_sim(model: &VehicleModel, args: &BenchSimArgs) -> Result<()> {
    pin_benchmark(args.cpu)?;
    let tick_s = model.config.tick_period_s;
    say!(
        "simulation speed, law {}, {} s simulated per run, median of {} runs, integrator steps {}–{} per tick",
        args.law, args.seconds, args.repeats, model.config.integrator.min_substeps, model.config.integrator.max_substeps
    )?;
    say!(
        "{:<10} {:>14} {:>14} {:>12} {:>12}",
        "scenario",
        "sim s / wall s",
        "µs per tick",
        "steps/tick",
        "wall s"
    )?;
    for name in ["bump", "iso8608"] {
        let mut scenario = embedded::scenario_loaded(name)?;
        scenario.duration_s = args.seconds;
        check_scenario(model, &scenario, None)?;
        let ticks = tick_count(args.seconds, tick_s);
        let mut walls = Vec::new();
        let mut steps = 0u64;
        for _ in 0..args.repeats {
            let mut plant = Plant::new(model.clone(), Road::new(&scenario, model));
            let mut law = args.law.instantiate(&LawParams::from_model(model));
            let t = Instant::now();
            steps = 0;
            run_ticks(&mut plant, law.as_mut(), ticks, |s| {
                steps += u64::from(s.integrator_steps);
            });
            walls.push(t.elapsed().as_secs_f64());
        }
        walls.sort_by(f64::total_cmp);
        let wall = walls[walls.len() / 2];
        say!(
            "{:<10} {:>14.0} {:>14.3} {:>12.2} {:>12.3}",
            name,
            args.seconds / wall,
            wall / ticks as f64 * 1e6,
            steps as f64 / ticks as f64,
            wall
        )?;
    }
    Ok(())
}

/// Runs `skyloop bench accuracy`.
pub fn run_accuracy(config: &VehicleConfig, args: &BenchAccuracyArgs) -> Result<()> {
    let mut scenario = embedded::scenario(&args.scenario)?;
    scenario
        .set_speed_m_s(args.speed)
        .map_err(anyhow::Error::msg)?;
    let with = |integrator: IntegratorConfig| -> Result<VehicleModel> {
        let mut c = config.clone();
        c.integrator = integrator;
        VehicleModel::new(&c).context("cannot build the vehicle model")
    };
    let fixed = |n: u32| IntegratorConfig {
        min_substeps: n,
        max_substeps: n,
        ..config.integrator.clone()
    };
    let tighter = IntegratorConfig {
        position_tolerance_m: config.integrator.position_tolerance_m / 10.0,
        velocity_tolerance_m_s: config.integrator.velocity_tolerance_m_s / 10.0,
        ..config.integrator.clone()
    };
    let settings = [
        ("fixed 1 step/tick".to_string(), fixed(1)),
        ("fixed 2 steps/tick".to_string(), fixed(2)),
        ("fixed 8 steps/tick".to_string(), fixed(8)),
        (
            "configured (adaptive)".to_string(),
            config.integrator.clone(),
        ),
        ("tolerances ÷ 10".to_string(), tighter),
    ];
    let reference_model = with(fixed(args.reference_substeps))?;
    say!(
        "integrator accuracy on the {} scenario at {} m/s, {} ground contact, against fixed {} \
         steps/tick; relative errors, and the largest difference of a wheel's time off the ground",
        args.scenario,
        args.speed,
        reference_model.ground_contact.name(),
        args.reference_substeps
    )?;
    for law in [LawKind::Passive, LawKind::SkyhookNonlinear] {
        let reference = simulate(&reference_model, &scenario, law);
        say!(
            "\nlaw {law} (reference: {} lift-offs, longest time off the ground {:.1} ms)",
            reference.metrics.lift_off_events_total,
            reference.metrics.time_off_ground_max_s * 1e3
        )?;
        say!(
            "{:<24} {:>10} {:>10} {:>10} {:>10} {:>10} {:>12} {:>11}",
            "integrator",
            "heave RMS",
            "roll RMS",
            "heave max",
            "z(t) max",
            "Δt_off ms",
            "steps/tick",
            "µs/tick"
        )?;

        for (name, integrator) in &settings {
            let model = with(integrator.clone())?;
            let t = Instant::now();
            let run = simulate(&model, &scenario, law);
            let us_per_tick = t.elapsed().as_secs_f64() / run.samples.len() as f64 * 1e6;
            let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
            let (m, r) = (&run.metrics, &reference.metrics);
            let z_max = reference
                .samples
                .iter()
                .fold(0.0f64, |acc, s| acc.max(s.state.heave_m().abs()));
            let z_err = run
                .samples
                .iter()
                .zip(&reference.samples)
                .fold(0.0f64, |acc, (a, b)| {
                    acc.max((a.state.heave_m() - b.state.heave_m()).abs())
                });
            // Lift-off and touch-down: a wheel's time off the ground (F ≤ 0), in ticks.
            let off_err_s = run
                .metrics
                .wheels
                .iter()
                .zip(&reference.metrics.wheels)
                .map(|(a, b)| (a.time_off_ground_s - b.time_off_ground_s).abs())
                .fold(0.0, f64::max);
            let steps: u64 = run
                .samples
                .iter()
                .map(|s| u64::from(s.integrator_steps))
                .sum();
            say!(
                "{:<24} {:>10.1e} {:>10.1e} {:>10.1e} {:>10.1e} {:>10.1} {:>12.2} {:>11.2}",
                name,
                rel(m.heave_acc_rms, r.heave_acc_rms),
                rel(m.roll_acc_rms, r.roll_acc_rms),
                rel(m.heave_acc_max, r.heave_acc_max),
                z_err / z_max,
                off_err_s * 1e3,
                steps as f64 / run.samples.len() as f64,
                us_per_tick
            )?;
        }
    }
    Ok(())
}
