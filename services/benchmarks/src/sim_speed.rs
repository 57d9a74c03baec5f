//! `skyloop bench sim`: how fast the plant and a law simulate on one core (simulated
//! seconds per wall second) on the bump and an ISO 8608 road, the median of a number of
//! runs. Prints numbers and asserts nothing (these machines are shared and noisy).

use crate::error::BenchError;
use skyloop_model::checks::check_scenario;
use skyloop_model::sim::{run_ticks, tick_count};
use skyloop_model::{LawKind, LawParams, Plant, Road, VehicleModel};
use skyloop_shared_types::config::embedded;
use std::time::Instant;

/// The scenarios measured, in order.
pub const SIM_SPEED_SCENARIOS: [&str; 2] = ["bump", "iso8608"];

/// What `skyloop bench sim` measures.
#[derive(Debug, Clone)]
pub struct SimSpeedOptions {
    /// The law simulated with the plant.
    pub law: LawKind,
    /// Simulated time per run, s.
    pub seconds: f64,
    /// Runs per scenario (the median is reported; at least 1).
    pub repeats: u32,
}

/// One scenario's speed: the median run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSpeedRow {
    /// The scenario's name.
    pub scenario: String,
    /// Simulated seconds per wall second.
    pub sim_s_per_wall_s: f64,
    /// Wall time per tick, µs.
    pub wall_us_per_tick: f64,
    /// Integrator steps per tick (of the last run; the same in every run).
    pub steps_per_tick: f64,
    /// Wall time of the median run, s.
    pub wall_s: f64,
}

/// The lines above the rows: what is measured and the column names.
pub fn sim_speed_header(model: &VehicleModel, options: &SimSpeedOptions) -> String {
    format!(
        "simulation speed, law {}, {} s simulated per run, median of {} runs, integrator steps {}–{} per tick\n{:<10} {:>14} {:>14} {:>12} {:>12}",
        options.law, options.seconds, options.repeats, model.config.integrator.min_substeps, model.config.integrator.max_substeps,
        "scenario",
        "sim s / wall s",
        "µs per tick",
        "steps/tick",
        "wall s"
    )
}

/// Measures `scenario` (an embedded scenario's name, e.g. of [`SIM_SPEED_SCENARIOS`]).
pub fn measure_sim_speed(
    model: &VehicleModel,
    options: &SimSpeedOptions,
    scenario: &str,
) -> Result<SimSpeedRow, BenchError> {
    let tick_s = model.config.tick_period_s;
    let mut loaded = embedded::scenario_loaded(scenario)?;
    loaded.duration_s = options.seconds;
    check_scenario(model, &loaded, None)?;
    let ticks = tick_count(options.seconds, tick_s);
    let mut walls = Vec::new();
    let mut steps = 0u64;
    for _ in 0..options.repeats {
        let mut plant = Plant::new(model.clone(), Road::new(&loaded, model));
        let mut law = options.law.instantiate(&LawParams::from_model(model));
        let t = Instant::now();
        steps = 0;
        run_ticks(&mut plant, law.as_mut(), ticks, |s| {
            steps += u64::from(s.integrator_steps);
        });
        walls.push(t.elapsed().as_secs_f64());
    }
    walls.sort_by(f64::total_cmp);
    let wall = walls[walls.len() / 2];
    Ok(SimSpeedRow {
        scenario: scenario.to_string(),
        sim_s_per_wall_s: options.seconds / wall,
        wall_us_per_tick: wall / ticks as f64 * 1e6,
        steps_per_tick: steps as f64 / ticks as f64,
        wall_s: wall,
    })
}

impl SimSpeedRow {
    /// The row as `skyloop bench sim` prints it, under [`sim_speed_header`].
    pub fn text(&self) -> String {
        format!(
            "{:<10} {:>14.0} {:>14.3} {:>12.2} {:>12.3}",
            self.scenario,
            self.sim_s_per_wall_s,
            self.wall_us_per_tick,
            self.steps_per_tick,
            self.wall_s
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_measures_every_tick_of_the_run() {
        let model = VehicleModel::load(None).unwrap();
        let options = SimSpeedOptions {
            law: LawKind::Passive,
            seconds: 0.05,
            repeats: 3,
        };
        let row = measure_sim_speed(&model, &options, "bump").unwrap();
        assert!(row.steps_per_tick >= f64::from(model.config.integrator.min_substeps));
        assert!(row.wall_s > 0.0 && row.sim_s_per_wall_s > 0.0);
        assert!(row.text().starts_with("bump "), "{}", row.text());
        assert!(sim_speed_header(&model, &options).contains("median of 3 runs"));
        assert!(matches!(
            measure_sim_speed(&model, &options, "no-such-scenario"),
            Err(BenchError::Config(_))
        ));
    }
}
