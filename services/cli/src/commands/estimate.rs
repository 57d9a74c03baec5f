//! `skyloop estimate`: the loop with realistic sensors and the chosen observer, in process
//! (the same code as the services, bit for bit the lockstep run), scored against the
//! truth: RMSE of the law's inputs, NIS, closed-loop metrics → `DIR/estimate.json`, and
//! `DIR/estimate.csv` and `DIR/estimate.svg` with the estimated and true signals over each
//! other.

use crate::args::EstimateArgs;
use crate::observing::{fail_on_fault, law_of, ObserverSetup};
use crate::output::{ensure_dir, print_document, say, write_atomically, write_figure, write_json};
use crate::plot::{Panel, Scale, Series};
use anyhow::Result;
use serde_json::json;
use skyloop_model::checks::check_simulation;
use skyloop_model::laws::ControlLaw;
use skyloop_model::VehicleModel;
use skyloop_observer::accuracy::{AccuracyAccumulator, AccuracyReport};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::stations::DAMPER_NAMES;
use std::fmt::Write as _;

/// Runs `skyloop estimate`; returns the written estimate.json value (printed as well
/// with `--json`).
pub fn run(model: &VehicleModel, args: &EstimateArgs) -> Result<serde_json::Value> {
    let mut scenario = embedded::scenario_loaded(&args.run.scenario)?;
    scenario
        .apply_overrides(args.run.speed, args.run.duration)
        .map_err(anyhow::Error::msg)?;
    let mut law = law_of(&args.run, model)?;
    let sensors = embedded::sensors_loaded(args.run.observer.sensors.as_deref())?;
    check_simulation(model, &scenario, Some(&sensors))?;
    let mut setup = ObserverSetup::from_args(&args.run.observer)?;
    if let Some(seed) = args.sensor_seed {
        setup.sensors.seed = seed;
    }
    let mut accuracy = AccuracyAccumulator::new(model.geometry, model.config.tick_period_s);
    // (time, truth, estimate) of the plotted signals, every tick (decimated when drawn).
    let mut trace: Vec<(f64, [f64; 4], [f64; 4])> = Vec::new();
    let plotted = |s: &skyloop_shared_types::VehicleState| {
        [
            s.heave_rate_m_s(),
            s.pitch_rate_rad_s(),
            s.roll_rate_rad_s(),
            model.geometry.damper_velocities_m_s(s)[2],
        ]
    };
    let mut csv = String::from(
        "time_s,heave_rate_m_s,est_heave_rate_m_s,pitch_rate_rad_s,est_pitch_rate_rad_s,\
         roll_rate_rad_s,est_roll_rate_rad_s,damper_left1_m_s,est_damper_left1_m_s,nis,nis_dof,flags\n",
    );
    let out = setup.simulate(model, &scenario, &mut law, None, |s, e| {
        accuracy.push(&s.state, e);
        if args.out.is_some() {
            let (t, x) = (plotted(&s.state), plotted(&e.state));
            let _ = writeln!(
                csv,
                "{:.3},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:.3},{},{}",
                s.time_s,
                t[0],
                x[0],
                t[1],
                x[1],
                t[2],
                x[2],
                t[3],
                x[3],
                e.nis,
                e.nis_dof,
                e.status.flags
            );
        }
        if args.out.is_some() {
            trace.push((s.time_s, plotted(&s.state), plotted(&e.state)));
        }
    })?;
    let report = accuracy.finish();
    let kind = setup.observer.kind.name();
    let value = json!({
        "scenario": scenario.name,
        "law": law.name(),
        "observer": kind,
        "speed_m_s": args.run.speed,
        "duration_s": scenario.duration_s,
        "sensor_seed": setup.sensors.seed,
        "accuracy": serde_json::to_value(report)?,
        "metrics": serde_json::to_value(&out.metrics)?,
        "trajectory_digest": out.digest_hex,
    });
    say!(
        "{}",
        summary_text(&scenario.name, law.name(), kind, &report)
    )?;
    if args.json {
        print_document(&value)?;
    }
    if let Some(dir) = &args.out {
        ensure_dir(dir)?;
        write_json(&dir.join("estimate.json"), &value)?;
        write_atomically(&dir.join("estimate.csv"), csv.as_bytes())?;
        let panels = [
            ("heave rate ż", "m/s"),
            ("pitch rate φ̇", "rad/s"),
            ("roll rate θ̇", "rad/s"),
            (DAMPER_NAMES[2], "damper relative velocity [m/s]"),
        ]
        .iter()
        .enumerate()
        .map(|(i, (title, unit))| {
            let time_s: Vec<f64> = trace.iter().map(|t| t.0).collect();
            let truth: Vec<f64> = trace.iter().map(|t| t.1[i]).collect();
            let estimate: Vec<f64> = trace.iter().map(|t| t.2[i]).collect();
            Panel {
                title: title.to_string(),
                x_label: "time [s]".into(),
                y_label: unit.to_string(),
                x_scale: Scale::Linear,
                series: vec![
                    Series::decimated("truth", &time_s, &truth),
                    Series::decimated(format!("estimate ({kind})"), &time_s, &estimate),
                ],
            }
        })
        .collect::<Vec<_>>();
        write_figure(
            &dir.join("estimate.svg"),
            &format!("{} — {} fed by {kind}", scenario.name, law.name()),
            &panels,
            2,
        )?;
        say!(
            "wrote {}/estimate.json, estimate.csv and estimate.svg",
            dir.display()
        )?;
    }
    fail_on_fault(&law)?;
    Ok(value)
}

fn summary_text(scenario: &str, law: &str, observer: &str, r: &AccuracyReport) -> String {
    let d = &r.rmse.damper_velocity_m_s;
    let t = &r.truth_rms;
    format!(
        "{scenario}, {law} fed by {observer}, {} ticks\n\
         RMSE (truth RMS):  ż {:.4} m/s ({:.4})  φ̇ {:.5} rad/s ({:.5})  θ̇ {:.5} rad/s ({:.5})\n\
         damper velocity RMSE, m/s: {:.4} {:.4} {:.4} {:.4} (truth RMS {:.4} {:.4} {:.4} {:.4})\n\
         RMSE above 0.5 Hz: ż {:.4} m/s  φ̇ {:.5} rad/s  θ̇ {:.5} rad/s\n\
         NIS mean {:.2} over {:.1} channels (per dof {:.3}), {:.1} % of ticks in the 95 % band; \
         {} ticks with rejected input, {} covariance resets",
        r.ticks,
        r.rmse.heave_rate_m_s,
        t.heave_rate_m_s,
        r.rmse.pitch_rate_rad_s,
        t.pitch_rate_rad_s,
        r.rmse.roll_rate_rad_s,
        t.roll_rate_rad_s,
        d[0],
        d[1],
        d[2],
        d[3],
        t.damper_velocity_m_s[0],
        t.damper_velocity_m_s[1],
        t.damper_velocity_m_s[2],
        t.damper_velocity_m_s[3],
        r.rmse_above_0_5_hz.heave_rate_m_s,
        r.rmse_above_0_5_hz.pitch_rate_rad_s,
        r.rmse_above_0_5_hz.roll_rate_rad_s,
        r.nis.mean,
        r.nis.mean_dof,
        r.nis.mean_per_dof,
        100.0 * r.nis.share_in_95_band,
        r.bad_input_ticks,
        r.covariance_resets
    )
}
