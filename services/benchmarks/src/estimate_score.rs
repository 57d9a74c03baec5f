//! The scoring of `skyloop estimate` (the loop with realistic sensors and an observer, in
//! process): every tick's estimate against the truth ([`EstimateScore`]), then what the
//! command prints and writes — the summary, `estimate.json`, `estimate.csv` and
//! `estimate.svg` with the estimated and true signals over each other.

use skyloop_model::{RunOutput, TickSample, VehicleModel};
use skyloop_observer::accuracy::{AccuracyAccumulator, AccuracyReport};
use skyloop_plots::{write_svg, Panel, PlotError, Scale, Series};
use skyloop_shared_types::messages::Estimate;
use skyloop_shared_types::stations::DAMPER_NAMES;
use skyloop_shared_types::VehicleState;
use std::fmt::Write as _;
use std::path::Path;

/// The header of `estimate.csv`.
const CSV_HEADER: &str =
    "time_s,heave_rate_m_s,est_heave_rate_m_s,pitch_rate_rad_s,est_pitch_rate_rad_s,\
     roll_rate_rad_s,est_roll_rate_rad_s,damper_left1_m_s,est_damper_left1_m_s,nis,nis_dof,flags\n";

/// The plotted signals, their panels' titles and units: the body rates and the relative
/// velocity of one damper.
const PLOTTED: [(&str, &str); 4] = [
    ("heave rate ż", "m/s"),
    ("pitch rate φ̇", "rad/s"),
    ("roll rate θ̇", "rad/s"),
    (DAMPER_NAMES[2], "damper relative velocity [m/s]"),
];

/// The score of a run so far: the accuracy of the estimates and, when the run's files are
/// wanted, its CSV rows and the plotted signals of every tick.
pub struct EstimateScore<'a> {
    model: &'a VehicleModel,
    accuracy: AccuracyAccumulator,
    /// `estimate.csv` and the traces are kept (`--out`).
    keep_files: bool,
    csv: String,
    /// (time, truth, estimate) of the plotted signals, every tick (decimated when drawn).
    trace: Vec<(f64, [f64; 4], [f64; 4])>,
}

/// What a scored run gives.
pub struct EstimateScored {
    /// The accuracy of the law's inputs, NIS, resets.
    pub report: AccuracyReport,
    /// `estimate.csv` (its header alone unless the files were kept).
    pub csv: String,
    trace: Vec<(f64, [f64; 4], [f64; 4])>,
}

impl<'a> EstimateScore<'a> {
    /// A score of a run of `model`; `keep_files`: keep the CSV rows and the traces of
    /// the figure.
    pub fn new(model: &'a VehicleModel, keep_files: bool) -> Self {
        Self {
            model,
            accuracy: AccuracyAccumulator::new(model.geometry, model.config.tick_period_s),
            keep_files,
            csv: String::from(CSV_HEADER),
            trace: Vec::new(),
        }
    }

    /// Scores one tick: the truth and the estimate the law was fed.
    pub fn push(&mut self, s: &TickSample, e: &Estimate) {
        self.accuracy.push(&s.state, e);
        if self.keep_files {
            let (t, x) = (self.plotted(&s.state), self.plotted(&e.state));
            let _ = writeln!(
                self.csv,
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
            self.trace.push((s.time_s, t, x));
        }
    }

    /// The signals of [`PLOTTED`] in `s`.
    fn plotted(&self, s: &VehicleState) -> [f64; 4] {
        [
            s.heave_rate_m_s(),
            s.pitch_rate_rad_s(),
            s.roll_rate_rad_s(),
            self.model.geometry.damper_velocities_m_s(s)[2],
        ]
    }

    /// The score of the whole run.
    pub fn finish(self) -> EstimateScored {
        EstimateScored {
            report: self.accuracy.finish(),
            csv: self.csv,
            trace: self.trace,
        }
    }
}

/// What `estimate.json` says of a run besides its accuracy.
pub struct EstimateRun<'a> {
    /// The scenario's name.
    pub scenario: &'a str,
    /// The law's name.
    pub law: &'a str,
    /// The observer's kind.
    pub observer: &'a str,
    /// The speed given on the command line, m/s (`null` if none).
    pub speed_m_s: Option<f64>,
    /// The run's length, s.
    pub duration_s: f64,
    /// The sensors' noise seed.
    pub sensor_seed: u64,
    /// The run.
    pub out: &'a RunOutput,
}

impl EstimateScored {
    /// `estimate.json` (without its `schema_version`).
    pub fn json(&self, run: &EstimateRun<'_>) -> Result<serde_json::Value, serde_json::Error> {
        Ok(serde_json::json!({
            "scenario": run.scenario,
            "law": run.law,
            "observer": run.observer,
            "speed_m_s": run.speed_m_s,
            "duration_s": run.duration_s,
            "sensor_seed": run.sensor_seed,
            "accuracy": serde_json::to_value(self.report)?,
            "metrics": serde_json::to_value(&run.out.metrics)?,
            "trajectory_digest": run.out.digest_hex,
        }))
    }

    /// The summary `skyloop estimate` prints.
    pub fn summary_text(&self, scenario: &str, law: &str, observer: &str) -> String {
        let r = &self.report;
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

    /// `estimate.svg`: truth and estimate (of `observer`) of each plotted signal, under
    /// `title`.
    pub fn write_figure(&self, path: &Path, title: &str, observer: &str) -> Result<(), PlotError> {
        let panels = PLOTTED
            .iter()
            .enumerate()
            .map(|(i, (title, unit))| {
                let time_s: Vec<f64> = self.trace.iter().map(|t| t.0).collect();
                let truth: Vec<f64> = self.trace.iter().map(|t| t.1[i]).collect();
                let estimate: Vec<f64> = self.trace.iter().map(|t| t.2[i]).collect();
                Panel {
                    title: title.to_string(),
                    x_label: "time [s]".into(),
                    y_label: unit.to_string(),
                    x_scale: Scale::Linear,
                    series: vec![
                        Series::decimated("truth", &time_s, &truth),
                        Series::decimated(format!("estimate ({observer})"), &time_s, &estimate),
                    ],
                }
            })
            .collect::<Vec<_>>();
        write_svg(path, title, &panels, 2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_model::sim::{simulate_observed, TrueState};
    use skyloop_model::LawKind;
    use skyloop_shared_types::config::embedded;

    fn scored(keep_files: bool) -> (EstimateScored, usize) {
        let model = VehicleModel::load(None).unwrap();
        let mut scenario = embedded::scenario("bump").unwrap();
        scenario.duration_s = 0.05;
        let mut score = EstimateScore::new(&model, keep_files);
        let out = simulate_observed(
            &model,
            &scenario,
            LawKind::SkyhookNonlinear,
            None,
            &mut TrueState,
            None,
            |s, e| score.push(s, e),
        );
        (score.finish(), out.samples.len())
    }

    #[test]
    fn the_csv_has_a_row_per_tick_only_when_the_files_are_kept() {
        let (kept, ticks) = scored(true);
        let mut lines = kept.csv.lines();
        let columns = lines.next().unwrap().split(',').count();
        assert_eq!(columns, 12);
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), ticks);
        assert!(rows.iter().all(|r| r.split(',').count() == columns));
        assert_eq!(kept.report.ticks as usize, ticks);
        let (dropped, _) = scored(false);
        assert_eq!(dropped.csv, CSV_HEADER);
        assert_eq!(dropped.report, kept.report);
    }

    #[test]
    fn the_true_state_is_estimated_without_error() {
        let (scored, _) = scored(false);
        assert_eq!(scored.report.rmse.heave_rate_m_s, 0.0);
        assert_eq!(scored.report.rmse.damper_velocity_m_s, [0.0; 4]);
        let text = scored.summary_text("bump", "skyhook-nonlinear", "truth");
        assert!(
            text.starts_with("bump, skyhook-nonlinear fed by truth, "),
            "{text}"
        );
    }
}
