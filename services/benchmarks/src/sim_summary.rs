//! The results of `skyloop sim` (one scenario, one law, in process): the summary it
//! prints, `summary.json` and `timeseries.csv` — what the run measured, as text.

use serde_json::json;
use skyloop_model::metrics::road_holding::WheelRoadHolding;
use skyloop_model::metrics::{exposure_times_s, Axis, RunMetrics};
use skyloop_model::vehicle::station_name;
use skyloop_model::{RunOutput, VehicleModel};
use skyloop_shared_types::config::{RoadConfig, ScenarioConfig};
use skyloop_shared_types::signal_names as names;
use skyloop_shared_types::stations::NUM_STATIONS;
use std::fmt::Write as _;

/// `summary.json` of `skyloop sim` (without its `schema_version`): the scenario, the law,
/// the trajectory digest and the run's metrics, each wheel named by its station.
pub fn sim_summary_json(
    model: &VehicleModel,
    scenario: &ScenarioConfig,
    law: &str,
    out: &RunOutput,
) -> serde_json::Value {
    let mut summary = json!({
        "scenario": scenario.name,
        "description": scenario.description,
        "law": law,
        "duration_s": scenario.duration_s,
        "tick_s": model.config.tick_period_s,
        "ticks": out.samples.len(),
        "trajectory_digest": out.digest_hex,
        "ground_contact": model.ground_contact.name(),
        "metrics": serde_json::to_value(&out.metrics).unwrap_or_default(),
    });
    // Name each wheel of the road-holding array (station order).
    if let Some(wheels) = summary["metrics"]["wheels"].as_array_mut() {
        for (j, w) in wheels.iter_mut().enumerate() {
            w["station"] = json!(station_name(j));
        }
    }
    if let Some(v) = scenario.speed_m_s() {
        summary["speed_m_s"] = json!(v);
    }
    if let RoadConfig::Bump(b) = &scenario.road {
        let (chassis, wheel) = exposure_times_s(model, b.speed_m_s);
        summary["exposure_time_s"] = json!(chassis);
        summary["wheel_exposure_time_s"] = json!(wheel);
    }
    summary
}

/// The summary `skyloop sim` prints: the accelerations, ISO 2631, travel and loads, road
/// holding, damper power.
pub fn sim_summary_text(
    model: &VehicleModel,
    scenario: &ScenarioConfig,
    law: &str,
    out: &RunOutput,
) -> String {
    let m = &out.metrics;
    let mut s = String::new();
    let speed = scenario
        .speed_m_s()
        .map(|v| format!(" at {v} m/s"))
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "{} ({}){speed}, law {}, {} ticks",
        scenario.name,
        scenario.description,
        law,
        out.samples.len()
    );
    for (axis, name, unit) in [
        (Axis::Heave, "heave acc ", "m/s² "),
        (Axis::Pitch, "pitch acc ", "rad/s²"),
        (Axis::Roll, "roll acc  ", "rad/s²"),
    ] {
        let (rms, max) = m.acceleration_rms_max(axis);
        let _ = writeln!(
            s,
            "  {name} RMS {rms:.4} {unit}  max {max:.4} {}",
            unit.trim_end()
        );
    }
    let _ = writeln!(
        s,
        "  ISO 2631 Wk RMS {:.4} m/s², VDV {:.4} m/s^1.75",
        m.heave_acc_wk_rms_m_s2, m.heave_vdv_m_s1_75
    );
    let _ = writeln!(
        s,
        "  travel max {:.1} mm, dynamic wheel load max {:.1} kN, min ground force {:.1} kN{}",
        m.suspension_travel_max_m * 1e3,
        m.dynamic_wheel_load_max_n * 1e-3,
        m.ground_force_min_n * 1e-3,
        if m.ground_force_min_n < 0.0 {
            " (tension: a real wheel would lift off)"
        } else {
            ""
        }
    );
    let _ = writeln!(s, "{}", road_holding_text(model, &out.metrics));
    let _ = write!(
        s,
        "  damper power mean {:.1} W, mean current {:.3} A",
        m.damper_power_mean_w, m.current_mean_a
    );
    s
}

/// The road-holding line: lift-offs, time off the ground and DLC, each with its worst
/// wheel ("off the ground" is F ≤ 0 for either contact model).
fn road_holding_text(model: &VehicleModel, m: &RunMetrics) -> String {
    let worst = |f: fn(&WheelRoadHolding) -> f64| {
        let j = (0..NUM_STATIONS)
            .max_by(|&a, &b| f(&m.wheels[a]).total_cmp(&f(&m.wheels[b])))
            .unwrap_or(0);
        station_name(j)
    };
    let wheels_off = m.wheels.iter().filter(|w| w.lift_off_events > 0).count();
    let off = if wheels_off == 0 {
        "every wheel on the ground at every tick".to_string()
    } else {
        format!(
            "{} lift-offs on {wheels_off} wheels, time off ground max {:.1} ms ({:.2} % of the \
             run, {})",
            m.lift_off_events_total,
            m.time_off_ground_max_s * 1e3,
            m.fraction_off_ground_max * 100.0,
            worst(|w| w.time_off_ground_s),
        )
    };
    format!(
        "  road holding ({} contact): {off}, DLC max {:.3} ({})",
        model.ground_contact.name(),
        m.dynamic_load_coefficient_max,
        worst(|w| w.dynamic_load_coefficient),
    )
}

/// Column names of the time series, in order (the shared signal names, so that a column
/// is named as the FMU variable of the same signal).
fn csv_header() -> String {
    let mut cols: Vec<String> = vec!["tick".to_string(), names::TIME.to_string()];
    cols.extend((0..3).map(names::position));
    cols.extend((0..3).map(names::rate));
    cols.extend(names::BODY_ACCELERATION.iter().map(|s| s.to_string()));
    cols.extend(names::per_damper(names::applied_current));
    cols.extend(names::per_damper(names::commanded_current));
    cols.extend(names::per_damper(names::damper_force));
    cols.extend(names::per_damper(names::damper_velocity));
    // Stations in their index order: right 1–7, then left 1–7.
    cols.extend((0..NUM_STATIONS).map(names::road_height));
    cols.join(",")
}

/// `timeseries.csv` of `skyloop sim`: one row per tick, one column per signal (named by
/// the shared signal names, as the FMU variables are).
pub fn sim_timeseries_csv(out: &RunOutput) -> String {
    let mut csv = csv_header();
    csv.push('\n');
    for s in &out.samples {
        let _ = write!(csv, "{},{}", s.tick, s.time_s);
        let values = s.state.position[..3]
            .iter()
            .chain(&s.state.velocity[..3])
            .chain(&s.body_acceleration)
            .chain(&s.applied_current_a)
            .chain(&s.commanded_current_a)
            .chain(&s.damper_force_n)
            .chain(&s.damper_velocity_m_s)
            .chain(&s.road_height_m);
        for v in values {
            let _ = write!(csv, ",{v:e}");
        }
        csv.push('\n');
    }
    csv
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_model::{simulate, LawKind};
    use skyloop_shared_types::config::embedded;

    fn short_bump() -> (VehicleModel, ScenarioConfig, RunOutput) {
        let model = VehicleModel::load(None).unwrap();
        let mut scenario = embedded::scenario("bump").unwrap();
        scenario.duration_s = 0.05;
        let out = simulate(&model, &scenario, LawKind::Passive);
        (model, scenario, out)
    }

    #[test]
    fn every_row_of_the_time_series_has_a_value_per_column() {
        let (_, _, out) = short_bump();
        let csv = sim_timeseries_csv(&out);
        let mut lines = csv.lines();
        let columns = lines.next().unwrap().split(',').count();
        assert_eq!(columns, 2 + 3 + 3 + 3 + 4 * 4 + NUM_STATIONS);
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), out.samples.len());
        for row in rows {
            assert_eq!(row.split(',').count(), columns, "{row}");
        }
    }

    #[test]
    fn the_summary_names_every_wheel_and_the_bump_speed() {
        let (model, scenario, out) = short_bump();
        let summary = sim_summary_json(&model, &scenario, "passive", &out);
        let wheels = summary["metrics"]["wheels"].as_array().unwrap();
        assert_eq!(wheels.len(), NUM_STATIONS);
        for (j, w) in wheels.iter().enumerate() {
            assert_eq!(w["station"], station_name(j));
        }
        assert_eq!(summary["speed_m_s"], scenario.speed_m_s().unwrap());
        assert!(summary["exposure_time_s"].as_f64().unwrap() > 0.0);
        assert_eq!(summary["ticks"], out.samples.len());
        let text = sim_summary_text(&model, &scenario, "passive", &out);
        assert!(
            text.starts_with(&format!("bump ({})", scenario.description)),
            "{text}"
        );
        assert!(text.contains(&format!("law passive, {} ticks", out.samples.len())));
    }
}
