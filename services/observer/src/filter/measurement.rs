//! The sensors as the filter models them: the predicted reading of every channel at a
//! state, its row of the measurement Jacobian H, and its noise variance R.
//!
//! The rates (plus gyro bias) and deflections are linear in the state; the IMU's heave
//! acceleration is the equations of motion's `z̈` at the state with the currents applied
//! from t_k, plus the heave disturbance and the accelerometer bias, and its H row is the
//! heave row of the Jacobian (spring tangents and damper slopes) with those two.

use super::layout::{StateVector, BIAS0, DISTURBANCE0, M, V0};
use super::linearisation::{SparseRow, Structure, Tangents};
use skyloop_model::sensors::Channel;
use skyloop_model::{Evaluation, VehicleModel};
use skyloop_shared_types::config::{ChannelConfig, SensorConfig};
use skyloop_shared_types::messages::{DEFLECTION0, HEAVE_ACCELERATION, PITCH_RATE, ROLL_RATE};
use skyloop_shared_types::stations::NUM_STATIONS;

/// The filter's sensor model.
#[derive(Debug, Clone)]
pub struct SensorModel {
    /// Noise variance of each channel: white noise plus quantisation (lsb²/12).
    pub variance: [f64; M],
    /// Range of each channel: a reading at either end is saturated.
    pub range: [(f64, f64); M],
    static_deflection_m: [f64; NUM_STATIONS],
    /// Rows of the linear channels (the heave acceleration's row is built per state).
    linear_rows: [SparseRow; M],
}

fn variance_of(c: &ChannelConfig, sample_rate_hz: f64) -> f64 {
    let ch = Channel::new(c, sample_rate_hz);
    ch.sigma * ch.sigma + ch.lsb * ch.lsb / 12.0
}

impl SensorModel {
    /// The sensors of `config` on `model`.
    pub fn new(config: &SensorConfig, model: &VehicleModel) -> Self {
        let fs = 1.0 / model.config.tick_period_s;
        let mut variance = [variance_of(&config.deflection_m, fs); M];
        variance[HEAVE_ACCELERATION] = variance_of(&config.heave_acceleration_m_s2, fs);
        variance[PITCH_RATE] = variance_of(&config.pitch_rate_rad_s, fs);
        variance[ROLL_RATE] = variance_of(&config.roll_rate_rad_s, fs);
        let mut range = [config.deflection_m.range; M];
        range[HEAVE_ACCELERATION] = config.heave_acceleration_m_s2.range;
        range[PITCH_RATE] = config.pitch_rate_rad_s.range;
        range[ROLL_RATE] = config.roll_rate_rad_s.range;
        let mut linear_rows = [SparseRow::default(); M];
        linear_rows[PITCH_RATE].push(V0 + 1, 1.0);
        linear_rows[PITCH_RATE].push(BIAS0 + 1, 1.0);
        linear_rows[ROLL_RATE].push(V0 + 2, 1.0);
        linear_rows[ROLL_RATE].push(BIAS0 + 2, 1.0);
        for j in 0..NUM_STATIONS {
            let lever = model.geometry.lever(j);
            let row = &mut linear_rows[DEFLECTION0 + j];
            row.push(3 + j, 1.0);
            for (l, &arm) in lever.iter().enumerate() {
                row.push(l, -arm);
            }
        }
        Self {
            variance,
            range,
            static_deflection_m: model.static_deflection_m,
            linear_rows,
        }
    }

    /// Predicted readings at `x` (whose equations of motion, with the currents applied
    /// from t_k, are `eval`), and the H rows there.
    pub fn predict(
        &self,
        structure: &Structure,
        x: &StateVector,
        eval: &Evaluation,
        predicted: &mut [f64; M],
        rows: &mut [SparseRow; M],
    ) {
        structure.heave_acceleration_row(&Tangents::of(eval), &mut rows[HEAVE_ACCELERATION]);
        predicted[HEAVE_ACCELERATION] = eval.acceleration[0] + x[DISTURBANCE0] + x[BIAS0];
        for i in PITCH_RATE..M {
            rows[i] = self.linear_rows[i];
            predicted[i] = rows[i].dot(x);
        }
        for j in 0..NUM_STATIONS {
            predicted[DEFLECTION0 + j] += self.static_deflection_m[j];
        }
    }

    /// Predicted readings only (no H rows): the fixed-gain filter's per-tick need.
    pub fn predict_values(&self, x: &StateVector, eval: &Evaluation, predicted: &mut [f64; M]) {
        predicted[HEAVE_ACCELERATION] = eval.acceleration[0] + x[DISTURBANCE0] + x[BIAS0];
        for (p, row) in predicted.iter_mut().zip(&self.linear_rows).skip(PITCH_RATE) {
            *p = row.dot(x);
        }
        for j in 0..NUM_STATIONS {
            predicted[DEFLECTION0 + j] += self.static_deflection_m[j];
        }
    }
}
