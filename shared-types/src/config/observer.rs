//! Schema of the observer configuration (`configs/observer.ron`): which estimator runs
//! (extended Kalman filter, fixed-gain filter, or the true state passed through) and the
//! tuning the filters share: the road prior, process noise, initial uncertainty, the
//! fixed gain's linearisation and the bad-data rules.
//!
//! Every tuning value has an upper bound beyond which it no longer describes a vehicle, a
//! road or a sensor (a 1e308 process noise is not a tuning but an observer that ignores
//! its model); each field's doc says the bound and why.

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
    /// change it causes over one tick, m/s (rad/s at 1 m lever for pitch and roll), in
    /// (0, 1] (1 m/s in one tick is 100 g: no model error is that large).
    pub body_velocity_noise_m_s: f64,
    /// Model error of each road wheel, as above, m/s, in (0, 1].
    pub wheel_velocity_noise_m_s: f64,
    /// Body disturbance accelerations (what the model cannot know, chiefly the force of a
    /// stuck friction package): stationary standard deviation of heave m/s², pitch
    /// rad/s², roll rad/s², each in (0, 100] (≈ 10 g, more than any road gives the body).
    pub body_disturbance_sigma: (f64, f64, f64),
    /// Correlation time of the body disturbances, s, in (0, 3600] (a longer one is a
    /// constant bias).
    pub body_disturbance_correlation_time_s: f64,
    /// IMU turn-on biases the filter estimates: prior standard deviation.
    pub imu_bias_sigma: ImuBiasSigma,
    /// Initial standard deviations (the filter starts at the static equilibrium).
    pub initial_sigma: InitialSigma,
    /// Integrator sub-steps per tick of the filter's prediction: `(min, max)`, 1 ≤ min ≤
    /// max ≤ 64.
    pub prediction_substeps: (u32, u32),
    /// Fixed gain: relative velocity across every spring and damper at the linearisation
    /// point, m/s (a sliding, not a stuck, friction state), in (0, 10] (no road drives a
    /// suspension element faster).
    pub fixed_gain_linearisation_velocity_m_s: f64,
    /// Fixed gain: damper current at the linearisation point, A, within [0, 100] on its
    /// own and within the vehicle's damper current range when the loop starts.
    pub fixed_gain_current_a: f64,
    /// Fixed gain: most Riccati iterations at start-up, in 10..=1,000,000 (bounds the
    /// start-up's work; the iteration stops earlier once it converges).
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
    /// G_d(n₀) of the design road, m³ (ISO 8608 class C: 256e-6), in
    /// (0, [`ISO8608_CLASS_H_M3`]] (class H, the roughest class ISO 8608 defines).
    pub roughness_m3: f64,
    /// Design speed, m/s, in (0, 50] (the scenarios' speed limit).
    pub speed_m_s: f64,
    /// Correlation length of the road height (how far the road mean is remembered), m,
    /// in (0, 1000] (ten times ISO 8608's longest wavelength, 100 m).
    pub correlation_length_m: f64,
    /// Shortest wavelength the tyre follows, as a spatial frequency, cycle/m, in (0, 10]
    /// (ISO 8608 ends at 10 cycle/m; shorter wavelengths are enveloped): the road rate is
    /// white up to `V·n_max` and modelled as a Gauss–Markov rate with that bandwidth.
    pub max_cycles_per_m: f64,
}

/// G_d(n₀) of ISO 8608 class H, the roughest class the standard defines, m³
/// (16e-6 · 4⁷).
pub const ISO8608_CLASS_H_M3: f64 = 0.262_144;

/// Prior standard deviations of the IMU biases, and how fast they wander (a random walk:
/// the in-run bias instability).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuBiasSigma {
    /// Accelerometer, m/s², in (0, 2] (0.2 g: above the turn-on bias of consumer-grade
    /// MEMS accelerometers, ±150 mg; the tactical-grade IMU of `sensors.ron` has 1 mg).
    pub acceleration_m_s2: f64,
    /// Gyroscopes, rad/s, in (0, 0.5] (≈ 29 °/s: above the zero-rate offset of
    /// consumer-grade MEMS gyroscopes, ±20 °/s).
    pub rate_rad_s: f64,
    /// Accelerometer bias random walk, m/s² per √s, in (0, 2] (the bias may not wander
    /// further in a second than the prior allows in all).
    pub acceleration_drift_m_s2_per_sqrt_s: f64,
    /// Gyroscope bias random walk, rad/s per √s, in (0, 0.5] (as above).
    pub rate_drift_rad_s_per_sqrt_s: f64,
}

/// Initial standard deviations of the estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSigma {
    /// Positions, m (rad for pitch and roll), in (0, 1] (the filter starts at the static
    /// equilibrium; the whole wheel travel is ≈ 0.3 m).
    pub position_m: f64,
    /// Velocities, m/s (rad/s), in (0, 10] (the vehicle starts at rest).
    pub velocity_m_s: f64,
    /// Road heights, m, in (0, 1] (the scenarios' largest road step).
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
        let r = &self.road;
        v.positive_up_to(
            "road.roughness_m3",
            r.roughness_m3,
            ISO8608_CLASS_H_M3,
            "ISO 8608 class H, the roughest class",
        );
        v.positive_up_to(
            "road.speed_m_s",
            r.speed_m_s,
            50.0,
            "the scenarios' speed limit",
        );
        v.positive_up_to(
            "road.correlation_length_m",
            r.correlation_length_m,
            1000.0,
            "ten times ISO 8608's longest wavelength",
        );
        v.positive_up_to(
            "road.max_cycles_per_m",
            r.max_cycles_per_m,
            10.0,
            "ISO 8608 ends at 10 cycle/m",
        );
        v.within("sign_smoothing_m_s", self.sign_smoothing_m_s, 1e-6, 1.0);
        let per_tick = "1 m/s in one tick is 100 g";
        v.positive_up_to(
            "body_velocity_noise_m_s",
            self.body_velocity_noise_m_s,
            1.0,
            per_tick,
        );
        v.positive_up_to(
            "wheel_velocity_noise_m_s",
            self.wheel_velocity_noise_m_s,
            1.0,
            per_tick,
        );
        let (h, p, roll) = self.body_disturbance_sigma;
        for (name, value) in [("heave", h), ("pitch", p), ("roll", roll)] {
            v.positive_up_to(
                &format!("body_disturbance_sigma.{name}"),
                value,
                100.0,
                "≈ 10 g, more than any road gives the body",
            );
        }
        v.positive_up_to(
            "body_disturbance_correlation_time_s",
            self.body_disturbance_correlation_time_s,
            3600.0,
            "an hour; a longer correlation is a constant bias",
        );
        let b = &self.imu_bias_sigma;
        let accelerometer = "0.2 g, above a consumer MEMS accelerometer's turn-on bias";
        let gyroscope = "≈ 29 °/s, above a consumer MEMS gyroscope's zero-rate offset";
        for (name, value, max, why) in [
            ("acceleration_m_s2", b.acceleration_m_s2, 2.0, accelerometer),
            ("rate_rad_s", b.rate_rad_s, 0.5, gyroscope),
            (
                "acceleration_drift_m_s2_per_sqrt_s",
                b.acceleration_drift_m_s2_per_sqrt_s,
                2.0,
                accelerometer,
            ),
            (
                "rate_drift_rad_s_per_sqrt_s",
                b.rate_drift_rad_s_per_sqrt_s,
                0.5,
                gyroscope,
            ),
        ] {
            v.positive_up_to(&format!("imu_bias_sigma.{name}"), value, max, why);
        }
        let i = &self.initial_sigma;
        let start = "the filter starts at rest at the static equilibrium";
        v.positive_up_to("initial_sigma.position_m", i.position_m, 1.0, start);
        v.positive_up_to("initial_sigma.velocity_m_s", i.velocity_m_s, 10.0, start);
        v.positive_up_to("initial_sigma.road_m", i.road_m, 1.0, start);
        let (lo, hi) = self.prediction_substeps;
        if !(1..=64).contains(&lo) || !(lo..=64).contains(&hi) {
            v.fail(
                "prediction_substeps",
                format!("must be (min, max) with 1 ≤ min ≤ max ≤ 64, got ({lo}, {hi})"),
            );
        }
        v.positive_up_to(
            "fixed_gain_linearisation_velocity_m_s",
            self.fixed_gain_linearisation_velocity_m_s,
            10.0,
            "no road drives a suspension element faster",
        );
        v.within(
            "fixed_gain_current_a",
            self.fixed_gain_current_a,
            0.0,
            100.0,
        );
        if !(10..=1_000_000).contains(&self.fixed_gain_max_iterations) {
            v.fail(
                "fixed_gain_max_iterations",
                format!(
                    "must be within 10..=1000000, got {}",
                    self.fixed_gain_max_iterations
                ),
            );
        }
        v.positive("road_event_gate_sigma", self.road_event_gate_sigma);
        if self.frozen_after_samples < 2 {
            v.fail("frozen_after_samples", "must be at least 2");
        }
    }
}
