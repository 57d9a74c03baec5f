//! How well an estimator did against the truth: RMS errors of the quantities the skyhook
//! laws read (body heave, pitch and roll rates and the four damper relative velocities),
//! the RMS of the true signals for scale, and the consistency of the filter (NIS against
//! its χ² band). The offline `skyloop estimate` and the tests use it.

use serde::Serialize;
use skyloop_model::kinematics::StationGeometry;
use skyloop_shared_types::messages::{Estimate, EstimateStatus};
use skyloop_shared_types::stations::NUM_DAMPERS;
use skyloop_shared_types::VehicleState;

/// The quantities the laws read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LawInputs {
    /// Body heave velocity ż, m/s.
    pub heave_rate_m_s: f64,
    /// Body pitch rate φ̇, rad/s.
    pub pitch_rate_rad_s: f64,
    /// Body roll rate θ̇, rad/s.
    pub roll_rate_rad_s: f64,
    /// Damper relative velocities ż_wz (extension positive), m/s.
    pub damper_velocity_m_s: [f64; NUM_DAMPERS],
}

impl LawInputs {
    fn of(s: &VehicleState, geometry: &StationGeometry) -> Self {
        Self {
            heave_rate_m_s: s.heave_rate_m_s(),
            pitch_rate_rad_s: s.pitch_rate_rad_s(),
            roll_rate_rad_s: s.roll_rate_rad_s(),
            damper_velocity_m_s: geometry.damper_velocities_m_s(s),
        }
    }
    fn as_array(&self) -> [f64; 3 + NUM_DAMPERS] {
        let d = &self.damper_velocity_m_s;
        [
            self.heave_rate_m_s,
            self.pitch_rate_rad_s,
            self.roll_rate_rad_s,
            d[0],
            d[1],
            d[2],
            d[3],
        ]
    }
    fn from_array(a: [f64; 3 + NUM_DAMPERS]) -> Self {
        Self {
            heave_rate_m_s: a[0],
            pitch_rate_rad_s: a[1],
            roll_rate_rad_s: a[2],
            damper_velocity_m_s: [a[3], a[4], a[5], a[6]],
        }
    }
}

/// NIS statistics of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct NisReport {
    /// Mean NIS over the ticks with an update.
    pub mean: f64,
    /// Mean degrees of freedom (channels per update).
    pub mean_dof: f64,
    /// Mean NIS divided by the mean degrees of freedom (1 for a consistent filter).
    #[serde(rename = "mean_per_dof_ratio")]
    pub mean_per_dof: f64,
    /// Share of ticks whose NIS lies inside the two-sided 95 % χ² band of its degrees of
    /// freedom (0.95 for a consistent filter).
    #[serde(rename = "in_95_band_ratio")]
    pub share_in_95_band: f64,
    /// Ticks with an update.
    pub ticks: u64,
}

/// The accuracy of one run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct AccuracyReport {
    /// Ticks compared.
    pub ticks: u64,
    /// RMS of estimate − truth.
    pub rmse: LawInputs,
    /// RMS of estimate − truth above 0.5 Hz (first-order high-pass of the error): the
    /// band the skyhook laws act in (body modes 1.4–2 Hz). Below it a body velocity is
    /// the integral of an acceleration the size of the accelerometer's bias, which no
    /// filter on these sensors can resolve.
    pub rmse_above_0_5_hz: LawInputs,
    /// RMS of the truth.
    pub truth_rms: LawInputs,
    /// Filter consistency (zero for the pass-through).
    pub nis: NisReport,
    /// Ticks with a rejected channel or unusable input.
    pub bad_input_ticks: u64,
    /// Ticks at which the covariance was reset.
    pub covariance_resets: u64,
}

/// The quantile of χ²(k) at the standard-normal quantile z (Wilson–Hilferty; relative
/// error below 1 % for k ≥ 3 at the 2.5 % and 97.5 % points).
pub fn chi_square_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Corner of the high-pass applied to the errors for [`AccuracyReport::rmse_above_0_5_hz`].
pub const HIGH_PASS_HZ: f64 = 0.5;

/// Standard-normal quantile of 97.5 %.
const Z_975: f64 = 1.959_963_984_540_054;

/// Accumulates [`AccuracyReport`] tick by tick.
#[derive(Debug, Clone)]
pub struct AccuracyAccumulator {
    geometry: StationGeometry,
    ticks: u64,
    error_sq: [f64; 3 + NUM_DAMPERS],
    last_error: [f64; 3 + NUM_DAMPERS],
    high_passed: [f64; 3 + NUM_DAMPERS],
    high_passed_sq: [f64; 3 + NUM_DAMPERS],
    high_pass_keep: f64,
    truth_sq: [f64; 3 + NUM_DAMPERS],
    nis_sum: f64,
    dof_sum: f64,
    in_band: u64,
    nis_ticks: u64,
    bad_input_ticks: u64,
    covariance_resets: u64,
}

impl AccuracyAccumulator {
    /// For a vehicle of this geometry sampled every `tick_s`.
    pub fn new(geometry: StationGeometry, tick_s: f64) -> Self {
        let tau = 1.0 / (2.0 * std::f64::consts::PI * HIGH_PASS_HZ);
        Self {
            geometry,
            ticks: 0,
            error_sq: [0.0; 3 + NUM_DAMPERS],
            last_error: [0.0; 3 + NUM_DAMPERS],
            high_passed: [0.0; 3 + NUM_DAMPERS],
            high_passed_sq: [0.0; 3 + NUM_DAMPERS],
            high_pass_keep: tau / (tau + tick_s),
            truth_sq: [0.0; 3 + NUM_DAMPERS],
            nis_sum: 0.0,
            dof_sum: 0.0,
            in_band: 0,
            nis_ticks: 0,
            bad_input_ticks: 0,
            covariance_resets: 0,
        }
    }

    /// One tick: the true state and the estimate of the same tick.
    pub fn push(&mut self, truth: &VehicleState, estimate: &Estimate) {
        let t = LawInputs::of(truth, &self.geometry).as_array();
        let e = LawInputs::of(&estimate.state, &self.geometry).as_array();
        for i in 0..t.len() {
            let error = e[i] - t[i];
            self.error_sq[i] += error * error;
            self.truth_sq[i] += t[i] * t[i];
            let hp = self.high_pass_keep * (self.high_passed[i] + error - self.last_error[i]);
            self.high_passed[i] = hp;
            self.last_error[i] = error;
            self.high_passed_sq[i] += hp * hp;
        }
        self.ticks += 1;
        let status = estimate.status;
        if status.has(EstimateStatus::BAD_INPUT) {
            self.bad_input_ticks += 1;
        }
        if status.has(EstimateStatus::COVARIANCE_RESET) {
            self.covariance_resets += 1;
        }
        if estimate.nis_dof > 0 {
            let k = f64::from(estimate.nis_dof);
            self.nis_sum += estimate.nis;
            self.dof_sum += k;
            self.nis_ticks += 1;
            let (lo, hi) = (
                chi_square_quantile(k, -Z_975),
                chi_square_quantile(k, Z_975),
            );
            if (lo..=hi).contains(&estimate.nis) {
                self.in_band += 1;
            }
        }
    }

    /// The report.
    pub fn finish(&self) -> AccuracyReport {
        let n = self.ticks.max(1) as f64;
        let rms = |sq: &[f64; 3 + NUM_DAMPERS]| {
            let mut a = [0.0; 3 + NUM_DAMPERS];
            for i in 0..a.len() {
                a[i] = (sq[i] / n).sqrt();
            }
            LawInputs::from_array(a)
        };
        let m = self.nis_ticks.max(1) as f64;
        AccuracyReport {
            ticks: self.ticks,
            rmse: rms(&self.error_sq),
            rmse_above_0_5_hz: rms(&self.high_passed_sq),
            truth_rms: rms(&self.truth_sq),
            nis: NisReport {
                mean: self.nis_sum / m,
                mean_dof: self.dof_sum / m,
                mean_per_dof: if self.dof_sum > 0.0 {
                    self.nis_sum / self.dof_sum
                } else {
                    0.0
                },
                share_in_95_band: self.in_band as f64 / m,
                ticks: self.nis_ticks,
            },
            bad_input_ticks: self.bad_input_ticks,
            covariance_resets: self.covariance_resets,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi_square_quantiles_match_tables() {
        // χ²(17): 2.5 % 7.564, 97.5 % 30.191; χ²(3): 0.216, 9.348.
        assert!((chi_square_quantile(17.0, -Z_975) - 7.564).abs() < 0.05);
        assert!((chi_square_quantile(17.0, Z_975) - 30.191).abs() < 0.1);
        assert!((chi_square_quantile(3.0, Z_975) - 9.348).abs() < 0.1);
    }

    #[test]
    fn rmse_of_a_known_error() {
        let geometry = StationGeometry::new(&skyloop_shared_types::config::embedded::vehicle());
        let mut acc = AccuracyAccumulator::new(geometry, 1e-3);
        let mut truth = VehicleState::AT_REST;
        let mut est = Estimate {
            header: Default::default(),
            state: truth,
            variance: truth,
            nis: 17.0,
            nis_dof: 17,
            status: EstimateStatus::default(),
            stamps: Default::default(),
        };
        for k in 0..100 {
            truth.velocity[0] = if k % 2 == 0 { 1.0 } else { -1.0 };
            est.state = truth;
            est.state.velocity[0] += if k < 50 { 0.1 } else { -0.3 };
            acc.push(&truth, &est);
        }
        let r = acc.finish();
        assert!((r.rmse.heave_rate_m_s - (0.5f64 * 0.01 + 0.5 * 0.09).sqrt()).abs() < 1e-12);
        assert!((r.truth_rms.heave_rate_m_s - 1.0).abs() < 1e-12);
        assert_eq!(r.rmse.pitch_rate_rad_s, 0.0);
        // The heave velocity error moves every body point, so every damper sees it.
        assert!((r.rmse.damper_velocity_m_s[0] - r.rmse.heave_rate_m_s).abs() < 1e-12);
        // A constant error has nothing above 0.5 Hz; the alternating part passes.
        assert!(r.rmse_above_0_5_hz.heave_rate_m_s < r.rmse.heave_rate_m_s);
        assert_eq!(r.nis.mean_per_dof, 1.0);
        assert_eq!(r.nis.share_in_95_band, 1.0);
    }
}
