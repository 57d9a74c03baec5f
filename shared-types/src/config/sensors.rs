//! Schema of the sensor configuration (`configs/sensors.ron`): what a real 2S1 can measure,
//! with the noise, bias, quantisation and range of each channel, the seed of the noise, and
//! injectable faults for testing the observer's fault handling.
//!
//! What makes a channel a sensor at all: its range is finite and its bias and its
//! quantisation step are no wider than the range (checked here); its per-sample noise is
//! no wider than the range at the sample rate it runs at (the vehicle's tick, checked
//! when both are known: [`super::cross::check_sensor_noise`]).

use super::cut::short_number as n;
use super::error::Validator;
use super::LoadableConfig;
use crate::stations::NUM_STATIONS;
use serde::{Deserialize, Serialize};

/// The sensor set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Seed of the noise generator (the same seed gives the same noise, bit for bit).
    pub seed: u64,
    /// IMU at the centre of gravity: vertical acceleration with gravity removed, m/s².
    pub heave_acceleration_m_s2: ChannelConfig,
    /// IMU at the centre of gravity: pitch rate, rad/s.
    pub pitch_rate_rad_s: ChannelConfig,
    /// IMU at the centre of gravity: roll rate, rad/s.
    pub roll_rate_rad_s: ChannelConfig,
    /// Spring deflection at each of the 14 stations, m (the same sensor type at each).
    pub deflection_m: ChannelConfig,
    /// Faults to inject (empty in normal operation).
    pub faults: Vec<FaultConfig>,
}

/// One channel's error model, in the channel's unit (stated where the channel is used).
/// The range width `max − min` bounds the rest: a channel whose noise, bias or step is
/// wider than everything it can read measures nothing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelConfig {
    /// White-noise density, unit/√Hz (one-sided); the sampled standard deviation is
    /// `density·√(f_s/2)`, ≥ 0, and at the loop's sample rate (the vehicle's tick) no
    /// more than the range width.
    pub noise_density_per_sqrt_hz: f64,
    /// Constant bias, unit, |bias| ≤ the range width.
    pub bias: f64,
    /// Quantisation step, unit (0: none), within [0, range width].
    pub lsb: f64,
    /// Measurement range `(min, max)`, unit, finite with min < max and a finite width;
    /// readings saturate there.
    pub range: (f64, f64),
}

/// A channel of the sensor set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ChannelId {
    /// IMU vertical acceleration.
    HeaveAcceleration,
    /// IMU pitch rate.
    PitchRate,
    /// IMU roll rate.
    RollRate,
    /// Deflection sensor of station `0..14`.
    Deflection(usize),
}

/// What goes wrong with a channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FaultKind {
    /// The channel reads NaN.
    NotANumber,
    /// The channel repeats the value it had when the fault began.
    Frozen,
    /// The channel reads the top of its range.
    Saturated,
}

/// A fault of one channel over a time window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultConfig {
    /// Which channel.
    pub channel: ChannelId,
    /// What happens.
    pub kind: FaultKind,
    /// Start, s.
    pub from_s: f64,
    /// End, s (exclusive).
    pub until_s: f64,
}

impl ChannelConfig {
    /// Width of the measurement range `max − min`, unit.
    pub fn range_width(&self) -> f64 {
        self.range.1 - self.range.0
    }

    /// Standard deviation of one sample at `sample_rate_hz`: `density·√(f_s/2)`, unit.
    pub fn sample_sigma(&self, sample_rate_hz: f64) -> f64 {
        self.noise_density_per_sqrt_hz * (0.5 * sample_rate_hz).sqrt()
    }

    fn validate(&self, v: &mut Validator<'_>, path: &str) {
        v.non_negative(
            &format!("{path}.noise_density_per_sqrt_hz"),
            self.noise_density_per_sqrt_hz,
        );
        let (lo, hi) = self.range;
        let width = self.range_width();
        if !(lo.is_finite() && hi.is_finite() && lo < hi && width.is_finite()) {
            v.fail(
                &format!("{path}.range"),
                format!(
                    "must be finite with min < max and a finite width, got ({}, {})",
                    n(lo),
                    n(hi)
                ),
            );
            return;
        }
        let bias = format!("{path}.bias");
        if v.finite(&bias, self.bias) && self.bias.abs() > width {
            v.fail(
                &bias,
                format!(
                    "|bias| = {} is wider than the channel's range ({lo}, {hi}), width {width}: \
                     every reading would saturate",
                    n(self.bias.abs())
                ),
            );
        }
        let lsb = format!("{path}.lsb");
        v.non_negative(&lsb, self.lsb);
        if self.lsb > width {
            v.fail(
                &lsb,
                format!(
                    "quantisation step {} is wider than the channel's range ({lo}, {hi}), \
                     width {width}: the channel could not resolve anything",
                    n(self.lsb)
                ),
            );
        }
    }
}

impl SensorConfig {
    /// The four channel types with their field names, in file order.
    pub fn channels(&self) -> [(&'static str, &ChannelConfig); 4] {
        [
            ("heave_acceleration_m_s2", &self.heave_acceleration_m_s2),
            ("pitch_rate_rad_s", &self.pitch_rate_rad_s),
            ("roll_rate_rad_s", &self.roll_rate_rad_s),
            ("deflection_m", &self.deflection_m),
        ]
    }
}

impl LoadableConfig for SensorConfig {
    fn validate(&self, v: &mut Validator<'_>) {
        for (name, channel) in self.channels() {
            channel.validate(v, name);
        }
        for (i, f) in self.faults.iter().enumerate() {
            let at = |field: &str| format!("faults[{i}].{field}");
            if let ChannelId::Deflection(j) = f.channel {
                if j >= NUM_STATIONS {
                    v.fail(
                        &at("channel"),
                        format!("deflection station {j} does not exist (0–13)"),
                    );
                }
            }
            v.non_negative(&at("from_s"), f.from_s);
            if !(f.until_s.is_finite() && f.until_s > f.from_s) {
                v.fail(
                    &at("until_s"),
                    format!("must be after from_s = {}, got {}", f.from_s, f.until_s),
                );
            }
        }
    }
}
