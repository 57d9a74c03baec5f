//! Schema of the observer configuration (`configs/observer.ron`): which estimator runs
//! (extended Kalman filter, fixed-gain filter, or the true state passed through) and the
//! tuning the filters share: the road prior, process noise, initial uncertainty, the
//! fixed gain's linearisation and the bad-data rules.

use super::error::Validator;
use super::LoadableConfig;
use serde::{Deserialize, Serialize};

/// Which estimator the observer runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ObserverKind {
    /// Extended Kalman filter, relinearised at every tick.
    Ekf,
    /// Steady-state (fixed-gain) Kalman filter, gain computed at start-up.
    Fixed,
    /// The true state passed through (the paper's full-state assumption).
    Truth,
}

impl ObserverKind {
    /// Command-line and report name.
    pub fn name(self) -> &'static str {
        match self {
            ObserverKind::Ekf => "ekf",
            ObserverKind::Fixed => "fixed",
            ObserverKind::Truth => "truth",
        }
    }
}

impl std::str::FromStr for ObserverKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "ekf" => Ok(Self::Ekf),
            "fixed" => Ok(Self::Fixed),
            "truth" => Ok(Self::Truth),
            other => Err(format!(
                "unknown observer '{other}' (expected ekf, fixed or truth)"
            )),
        }
    }
}

/// The observer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverConfig {
    /// The estimator.
    pub kind: ObserverKind,
    /// What the filter assumes about the unknown road.
    pub road: RoadPrior,
    /// ε of the smooth sign `tanh(v/ε)` in the filter's model, m/s, in (0, 1]. Wider than
    /// the plant's (1 mm/s): the filter knows a relative velocity only to centimetres per
    /// second, so it models friction and the dampers' yield force by their expected value
    /// over that uncertainty (a statistical linearisation) instead of a near-step that
    /// flips with every noise sample.
    pub sign_smoothing_m_s: f64,
    /// Model error of the body: white acceleration, standard deviation of the velocity
    /// change it causes over one tick, m/s (rad/s at 1 m lever for pitch and roll), > 0.
    pub body_velocity_noise_m_s: f64,
    /// Model error of each road wheel, as above, m/s, > 0.
    pub wheel_velocity_noise_m_s: f64,
    /// Body disturbance accelerations (what the model cannot know, chiefly the force of a
    /// stuck friction package): stationary standard deviation of heave m/s², pitch
    /// rad/s², roll rad/s², each > 0.
    pub body_disturbance_sigma: (f64, f64, f64),
    /// Correlation time of the body disturbances, s, > 0.
    pub body_disturbance_correlation_time_s: f64,
    /// IMU turn-on biases the filter estimates: prior standard deviation.
    pub imu_bias_sigma: ImuBiasSigma,
    /// Initial standard deviations (the filter starts at the static equilibrium).
    pub initial_sigma: InitialSigma,
    /// Integrator sub-steps per tick of the filter's prediction: `(min, max)`, 1 ≤ min ≤
    /// max ≤ 64.
    pub prediction_substeps: (u32, u32),
    /// Fixed gain: relative velocity across every spring and damper at the linearisation
    /// point, m/s (a sliding, not a stuck, friction state), > 0.
    pub fixed_gain_linearisation_velocity_m_s: f64,
    /// Fixed gain: damper current at the linearisation point, A, ≥ 0.
    pub fixed_gain_current_a: f64,
    /// Fixed gain: most Riccati iterations at start-up, ≥ 10.
    pub fixed_gain_max_iterations: u32,
    /// A road event (a bump, a pothole) that the road prior cannot follow: when a
    /// deflection's innovation exceeds this many standard deviations, the EKF widens the
    /// uncertainty of that wheel and its road by the size of the surprise before the
    /// update, so that the wheel follows its sensor and the body is not blamed; > 0
    /// (use a large value to turn it off).
    pub road_event_gate_sigma: f64,
    /// A channel whose reading repeats exactly for this many samples is frozen, ≥ 2.
    pub frozen_after_samples: u32,
}

/// The road as the filter models it: under each wheel a first-order Gauss–Markov height
/// whose rate is a band-limited white noise with the ISO 8608 level of a design road at
/// a design speed (the n⁻² displacement PSD of ISO 8608 is a white road rate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadPrior {
    /// G_d(n₀) of the design road, m³ (ISO 8608 class C: 256e-6), > 0.
    pub roughness_m3: f64,
    /// Design speed, m/s, > 0.
    pub speed_m_s: f64,
    /// Correlation length of the road height (how far the road mean is remembered), m,
    /// > 0.
    pub correlation_length_m: f64,
    /// Shortest wavelength the tyre follows, as a spatial frequency, cycle/m, > 0: the
    /// road rate is white up to `V·n_max` and modelled as a Gauss–Markov rate with that
    /// bandwidth.
    pub max_cycles_per_m: f64,
}

/// Prior standard deviations of the IMU biases, and how fast they wander (a random walk:
/// the in-run bias instability).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuBiasSigma {
    /// Accelerometer, m/s², > 0.
    pub acceleration_m_s2: f64,
    /// Gyroscopes, rad/s, > 0.
    pub rate_rad_s: f64,
    /// Accelerometer bias random walk, m/s² per √s, > 0.
    pub acceleration_drift_m_s2_per_sqrt_s: f64,
    /// Gyroscope bias random walk, rad/s per √s, > 0.
    pub rate_drift_rad_s_per_sqrt_s: f64,
}

/// Initial standard deviations of the estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSigma {
    /// Positions, m (rad for pitch and roll), > 0.
    pub position_m: f64,
    /// Velocities, m/s (rad/s), > 0.
    pub velocity_m_s: f64,
    /// Road heights, m, > 0.
    pub road_m: f64,
}

impl RoadPrior {
    /// One-sided PSD of the road rate at the design speed, m²/s² per Hz:
    /// `(2π)²·G_d(n₀)·n₀²·V` with n₀ = 0.1 cycle/m.
    pub fn rate_psd_m2_s2_per_hz(&self) -> f64 {
        let n0 = 0.1;
        4.0 * std::f64::consts::PI.powi(2) * self.roughness_m3 * n0 * n0 * self.speed_m_s
    }
    /// Correlation time of the road rate at the design speed, s: 1/(2π·V·n_max).
    pub fn rate_correlation_time_s(&self) -> f64 {
        1.0 / (2.0 * std::f64::consts::PI * self.speed_m_s * self.max_cycles_per_m)
    }
    /// Correlation time of the road height at the design speed, s.
    pub fn correlation_time_s(&self) -> f64 {
        self.correlation_length_m / self.speed_m_s
    }
}

impl LoadableConfig for ObserverConfig {
    fn validate(&self, v: &mut Validator<'_>) {
        v.positive("road.roughness_m3", self.road.roughness_m3);
        v.positive("road.speed_m_s", self.road.speed_m_s);
        v.positive("road.correlation_length_m", self.road.correlation_length_m);
        v.positive("road.max_cycles_per_m", self.road.max_cycles_per_m);
        v.within("sign_smoothing_m_s", self.sign_smoothing_m_s, 1e-6, 1.0);
        v.positive("body_velocity_noise_m_s", self.body_velocity_noise_m_s);
        v.positive("wheel_velocity_noise_m_s", self.wheel_velocity_noise_m_s);
        let (h, p, r) = self.body_disturbance_sigma;
        for (name, value) in [("heave", h), ("pitch", p), ("roll", r)] {
            v.positive(&format!("body_disturbance_sigma.{name}"), value);
        }
        v.positive(
            "body_disturbance_correlation_time_s",
            self.body_disturbance_correlation_time_s,
        );
        v.positive(
            "imu_bias_sigma.acceleration_m_s2",
            self.imu_bias_sigma.acceleration_m_s2,
        );
        v.positive("imu_bias_sigma.rate_rad_s", self.imu_bias_sigma.rate_rad_s);
        v.positive(
            "imu_bias_sigma.acceleration_drift_m_s2_per_sqrt_s",
            self.imu_bias_sigma.acceleration_drift_m_s2_per_sqrt_s,
        );
        v.positive(
            "imu_bias_sigma.rate_drift_rad_s_per_sqrt_s",
            self.imu_bias_sigma.rate_drift_rad_s_per_sqrt_s,
        );
        v.positive("initial_sigma.position_m", self.initial_sigma.position_m);
        v.positive(
            "initial_sigma.velocity_m_s",
            self.initial_sigma.velocity_m_s,
        );
        v.positive("initial_sigma.road_m", self.initial_sigma.road_m);
        let (lo, hi) = self.prediction_substeps;
        if !(1..=64).contains(&lo) || !(lo..=64).contains(&hi) {
            v.fail(
                "prediction_substeps",
                format!("must be (min, max) with 1 ≤ min ≤ max ≤ 64, got ({lo}, {hi})"),
            );
        }
        v.positive(
            "fixed_gain_linearisation_velocity_m_s",
            self.fixed_gain_linearisation_velocity_m_s,
        );
        v.non_negative("fixed_gain_current_a", self.fixed_gain_current_a);
        if self.fixed_gain_max_iterations < 10 {
            v.fail("fixed_gain_max_iterations", "must be at least 10");
        }
        v.positive("road_event_gate_sigma", self.road_event_gate_sigma);
        if self.frozen_after_samples < 2 {
            v.fail("frozen_after_samples", "must be at least 2");
        }
    }
}
