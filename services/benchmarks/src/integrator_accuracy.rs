//! `skyloop bench accuracy`: how close the integrator settings (fixed 1, 2 and 8 steps per
//! tick, the configured adaptive one, its tolerances ÷ 10) come to a much finer solution
//! of the same model, for the passive law and the nonlinear skyhook: relative errors of
//! the indicators, of the heave trajectory, and of a wheel's time off the ground. The
//! wall time per tick is printed beside them; nothing is asserted.

use crate::error::BenchError;
use skyloop_model::{simulate, LawKind, RunOutput, VehicleModel};
use skyloop_shared_types::config::{embedded, IntegratorConfig, ScenarioConfig, VehicleConfig};
use std::time::Instant;

/// The laws compared, in order.
pub const ACCURACY_LAWS: [LawKind; 2] = [LawKind::Passive, LawKind::SkyhookNonlinear];

/// What `skyloop bench accuracy` compares.
#[derive(Debug, Clone)]
pub struct AccuracyOptions {
    /// The scenario (an embedded name or a file).
    pub scenario: String,
    /// Its speed, m/s.
    pub speed_m_s: f64,
    /// Integrator steps per tick of the reference solution.
    pub reference_substeps: u32,
}

/// The integrator settings against one reference: the vehicle, the scenario and the
/// reference model.
pub struct AccuracyBench {
    config: VehicleConfig,
    options: AccuracyOptions,
    scenario: ScenarioConfig,
    reference_model: VehicleModel,
    settings: Vec<(String, IntegratorConfig)>,
}

/// One integrator setting against the reference run of one law.
#[derive(Debug, Clone, PartialEq)]
pub struct AccuracyRow {
    /// The setting's name.
    pub setting: String,
    /// Relative error of the heave acceleration RMS.
    pub heave_rms_rel: f64,
    /// Relative error of the roll acceleration RMS.
    pub roll_rms_rel: f64,
    /// Relative error of the largest heave acceleration.
    pub heave_max_rel: f64,
    /// Largest heave difference over the run, relative to the reference's largest heave.
    pub heave_trajectory_rel: f64,
    /// Largest difference of a wheel's time off the ground, s.
    pub time_off_ground_diff_s: f64,
    /// Integrator steps per tick.
    pub steps_per_tick: f64,
    /// Wall time per tick, µs.
    pub wall_us_per_tick: f64,
}

impl AccuracyBench {
    /// The settings of `config`'s integrator and the reference model.
    pub fn new(config: &VehicleConfig, options: &AccuracyOptions) -> Result<Self, BenchError> {
        let mut scenario = embedded::scenario(&options.scenario)?;
        scenario
            .set_speed_m_s(options.speed_m_s)
            .map_err(BenchError::Scenario)?;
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
        let settings = vec![
            ("fixed 1 step/tick".to_string(), fixed(1)),
            ("fixed 2 steps/tick".to_string(), fixed(2)),
            ("fixed 8 steps/tick".to_string(), fixed(8)),
            (
                "configured (adaptive)".to_string(),
                config.integrator.clone(),
            ),
            ("tolerances ÷ 10".to_string(), tighter),
        ];
        let reference_model = model_with(config, fixed(options.reference_substeps))?;
        Ok(Self {
            config: config.clone(),
            options: options.clone(),
            scenario,
            reference_model,
            settings,
        })
    }

    /// What is compared, as the first line says it.
    pub fn header(&self) -> String {
        format!(
            "integrator accuracy on the {} scenario at {} m/s, {} ground contact, against fixed {} \
             steps/tick; relative errors, and the largest difference of a wheel's time off the ground",
            self.options.scenario,
            self.options.speed_m_s,
            self.reference_model.ground_contact.name(),
            self.options.reference_substeps
        )
    }

    /// The reference run of `law`.
    pub fn reference(&self, law: LawKind) -> RunOutput {
        simulate(&self.reference_model, &self.scenario, law)
    }

    /// The lines above one law's rows: its reference and the column names.
    pub fn law_header(law: LawKind, reference: &RunOutput) -> String {
        format!(
            "\nlaw {law} (reference: {} lift-offs, longest time off the ground {:.1} ms)\n{:<24} {:>10} {:>10} {:>10} {:>10} {:>10} {:>12} {:>11}",
            reference.metrics.lift_off_events_total,
            reference.metrics.time_off_ground_max_s * 1e3,
            "integrator",
            "heave RMS",
            "roll RMS",
            "heave max",
            "z(t) max",
            "Δt_off ms",
            "steps/tick",
            "µs/tick"
        )
    }

    /// Number of integrator settings (rows per law).
    pub fn settings(&self) -> usize {
        self.settings.len()
    }

    /// Runs setting `index` (< [`AccuracyBench::settings`]) under `law` and compares it
    /// with `reference` (that law's [`AccuracyBench::reference`]).
    pub fn measure(
        &self,
        index: usize,
        law: LawKind,
        reference: &RunOutput,
    ) -> Result<AccuracyRow, BenchError> {
        let (name, integrator) = &self.settings[index];
        let model = model_with(&self.config, integrator.clone())?;
        let t = Instant::now();
        let run = simulate(&model, &self.scenario, law);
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
        Ok(AccuracyRow {
            setting: name.clone(),
            heave_rms_rel: rel(m.heave_acc_rms, r.heave_acc_rms),
            roll_rms_rel: rel(m.roll_acc_rms, r.roll_acc_rms),
            heave_max_rel: rel(m.heave_acc_max, r.heave_acc_max),
            heave_trajectory_rel: z_err / z_max,
            time_off_ground_diff_s: off_err_s,
            steps_per_tick: steps as f64 / run.samples.len() as f64,
            wall_us_per_tick: us_per_tick,
        })
    }
}

impl AccuracyRow {
    /// The row as `skyloop bench accuracy` prints it, under [`AccuracyBench::law_header`].
    pub fn text(&self) -> String {
        format!(
            "{:<24} {:>10.1e} {:>10.1e} {:>10.1e} {:>10.1e} {:>10.1} {:>12.2} {:>11.2}",
            self.setting,
            self.heave_rms_rel,
            self.roll_rms_rel,
            self.heave_max_rel,
            self.heave_trajectory_rel,
            self.time_off_ground_diff_s * 1e3,
            self.steps_per_tick,
            self.wall_us_per_tick
        )
    }
}

/// The model of `config` with `integrator`.
fn model_with(
    config: &VehicleConfig,
    integrator: IntegratorConfig,
) -> Result<VehicleModel, BenchError> {
    let mut c = config.clone();
    c.integrator = integrator;
    VehicleModel::new(&c).map_err(BenchError::Model)
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::config::embedded;

    #[test]
    fn the_setting_equal_to_the_reference_has_no_error() {
        let config = embedded::vehicle_or_file(None).unwrap();
        let mut options = AccuracyOptions {
            scenario: "bump".to_string(),
            speed_m_s: 12.0,
            reference_substeps: 8,
        };
        let bench = AccuracyBench::new(&config, &options).unwrap();
        let reference = bench.reference(LawKind::Passive);
        let fixed_8 = 2;
        assert_eq!(bench.settings[fixed_8].0, "fixed 8 steps/tick");
        let row = bench
            .measure(fixed_8, LawKind::Passive, &reference)
            .unwrap();
        assert_eq!(row.heave_rms_rel, 0.0);
        assert_eq!(row.heave_trajectory_rel, 0.0);
        assert_eq!(row.time_off_ground_diff_s, 0.0);
        assert!(row.steps_per_tick >= 8.0, "{}", row.steps_per_tick);
        let one_step = bench.measure(0, LawKind::Passive, &reference).unwrap();
        assert!(one_step.heave_trajectory_rel > 0.0);
        options.speed_m_s = -1.0;
        assert!(matches!(
            AccuracyBench::new(&config, &options),
            Err(BenchError::Scenario(_))
        ));
    }
}
