//! The filter's process model: the plant's nonlinear model advanced over one tick by the
//! plant's own ROS2 integrator, with the estimated road held under the wheels; the road
//! heights and the body disturbances as first-order Gauss–Markov processes, the IMU biases
//! as constants; and the process noise Q per tick. The model is built from the plant's
//! vehicle configuration, so it has the plant's wheel–ground contact rule (bilateral or
//! unilateral), and its Jacobian takes each wheel's contact slopes at the estimate
//! (`linearisation::Tangents`: zero while a unilateral wheel is off the ground).
//!
//! The road under each wheel has a white rate (ISO 8608's n⁻² displacement PSD) with
//! one-sided PSD `S = (2π)²·G_d(n₀)·n₀²·V`, so one tick adds `q_r = S/2·T` of variance to
//! the road height. The same road motion acts on the wheel through the tyre damping c_t,
//! which adds `(c_t/m_u)²·q_r` to the wheel velocity, correlated with the road.

use super::layout::{Covariance, StateVector, BIAS0, BODY, DISTURBANCE0, N, ROAD0, ROAD_RATE0, V0};
use super::linearisation::Structure;
use skyloop_model::integrator::{RoadSource, Rosenbrock2, StepControl};
use skyloop_model::{Evaluation, ModelError, RoadInput, VehicleModel};
use skyloop_shared_types::config::ObserverConfig;
use skyloop_shared_types::state::DamperCurrents;
use skyloop_shared_types::stations::NUM_STATIONS;

/// The estimated road over one tick: heights moving at the estimated rates.
struct EstimatedRoad<'a> {
    height_m: &'a [f64],
    rate_m_s: &'a [f64],
    t0_s: f64,
}

impl<'a> EstimatedRoad<'a> {
    fn of(x: &'a StateVector) -> Self {
        Self {
            height_m: &x.as_slice()[ROAD0..ROAD_RATE0],
            rate_m_s: &x.as_slice()[ROAD_RATE0..DISTURBANCE0],
            t0_s: 0.0,
        }
    }
}

impl RoadSource for EstimatedRoad<'_> {
    fn road_at(&self, t_s: f64, out: &mut RoadInput) {
        let dt = t_s - self.t0_s;
        for j in 0..NUM_STATIONS {
            out.height_m[j] = self.height_m[j] + dt * self.rate_m_s[j];
            out.rate_m_s[j] = self.rate_m_s[j];
        }
    }
    fn next_breakpoint_s(&self, _t_s: f64, _before_s: f64) -> Option<f64> {
        None
    }
}

/// Process model and noise of the filter.
#[derive(Debug, Clone)]
pub struct ProcessModel {
    /// The vehicle model (the plant's, from the same configuration).
    pub model: VehicleModel,
    /// Constant parts of the Jacobian.
    pub structure: Structure,
    integrator: Rosenbrock2,
    road_decay: f64,
    road_rate_decay: f64,
    disturbance_decay: f64,
    disturbance_variance: [f64; 3],
    bias_variance: [f64; 3],
    body_velocity_variance: f64,
    wheel_velocity_variance: f64,
    road_rate_variance: f64,
    /// Initial covariance diagonal.
    pub initial_variance: StateVector,
}

impl ProcessModel {
    /// From the observer configuration on `model` (whose smooth sign is widened to the
    /// observer's).
    pub fn new(model: &VehicleModel, config: &ObserverConfig) -> Result<Self, ModelError> {
        let mut vehicle = model.config.clone();
        vehicle.sign_smoothing_m_s = config.sign_smoothing_m_s;
        let model = &VehicleModel::new(&vehicle)?;
        let tick_s = model.config.tick_period_s;
        let tau = config.road.correlation_time_s();
        let tau_d = config.body_disturbance_correlation_time_s;
        let tau_u = config.road.rate_correlation_time_s();
        let structure = Structure::new(model, tau, tau_u, tau_d);
        let (min_substeps, max_substeps) = config.prediction_substeps;
        let i = &model.config.integrator;
        let integrator = Rosenbrock2::new(StepControl {
            min_substeps,
            max_substeps,
            position_tolerance_m: i.position_tolerance_m,
            velocity_tolerance_m_s: i.velocity_tolerance_m_s,
            relative_tolerance: i.relative_tolerance,
        });
        let s = &config.initial_sigma;
        let mut initial_variance = StateVector::zeros();
        for k in 0..N {
            let (dh, dp, dr) = config.body_disturbance_sigma;
            let b = &config.imu_bias_sigma;
            let sigma = if k == BIAS0 {
                b.acceleration_m_s2
            } else if k > BIAS0 {
                b.rate_rad_s
            } else if k >= DISTURBANCE0 {
                [dh, dp, dr][k - DISTURBANCE0]
            } else if k >= ROAD_RATE0 {
                (config.road.rate_psd_m2_s2_per_hz()
                    / (4.0 * config.road.rate_correlation_time_s()))
                .sqrt()
            } else if k >= ROAD0 {
                s.road_m
            } else if k >= V0 {
                s.velocity_m_s
            } else {
                s.position_m
            };
            initial_variance[k] = sigma * sigma;
        }
        Ok(Self {
            model: model.clone(),
            structure,
            integrator,
            road_decay: (-tick_s / tau).exp(),
            road_rate_decay: (-tick_s / tau_u).exp(),
            disturbance_decay: (-tick_s / tau_d).exp(),
            bias_variance: {
                let b = &config.imu_bias_sigma;
                let a = b.acceleration_drift_m_s2_per_sqrt_s.powi(2) * tick_s;
                let g = b.rate_drift_rad_s_per_sqrt_s.powi(2) * tick_s;
                [a, g, g]
            },
            disturbance_variance: {
                let (h, p, r) = config.body_disturbance_sigma;
                let keep = 1.0 - (-2.0 * tick_s / tau_d).exp();
                [h * h * keep, p * p * keep, r * r * keep]
            },
            body_velocity_variance: config.body_velocity_noise_m_s.powi(2),
            wheel_velocity_variance: config.wheel_velocity_noise_m_s.powi(2),
            // First-order Gauss–Markov rate with low-frequency one-sided PSD S:
            // stationary variance S/(4τ_u), per tick (1 − e^(−2T/τ_u)) of it.
            road_rate_variance: config.road.rate_psd_m2_s2_per_hz() / (4.0 * tau_u)
                * (1.0 - (-2.0 * tick_s / tau_u).exp()),
            initial_variance,
        })
    }

    /// The initial covariance.
    pub fn initial_covariance(&self) -> Covariance {
        Covariance::from_diagonal(&self.initial_variance)
    }

    /// Advances the mean over one tick with `currents` held; `first` receives the
    /// equations of motion at the starting state (the linearisation point of the tick).
    pub fn predict_mean(
        &self,
        x: &mut StateVector,
        currents: &DamperCurrents,
        first: &mut Evaluation,
    ) {
        let mut state = super::layout::vehicle_state(x);
        let road = EstimatedRoad::of(x);
        self.integrator.advance(
            &self.model,
            &road,
            currents,
            0.0,
            self.structure.tick_s,
            &mut state,
            first,
        );
        super::layout::set_vehicle_state(x, &state);
        let h = self.structure.tick_s;
        for j in 0..NUM_STATIONS {
            let u = x[ROAD_RATE0 + j];
            x[ROAD0 + j] = (x[ROAD0 + j] + h * u) * self.road_decay;
            x[ROAD_RATE0 + j] = u * self.road_rate_decay;
        }
        // The disturbance accelerations, held over the tick, act on the body.
        for i in 0..3 {
            let d = x[DISTURBANCE0 + i];
            x[i] += 0.5 * h * h * d;
            x[V0 + i] += h * d;
            x[DISTURBANCE0 + i] = d * self.disturbance_decay;
        }
    }

    /// The equations of motion at `x` with `currents`, the estimated road under the
    /// wheels.
    pub fn evaluate(&self, x: &StateVector, currents: &DamperCurrents, out: &mut Evaluation) {
        let state = super::layout::vehicle_state(x);
        let mut road = RoadInput::default();
        EstimatedRoad::of(x).road_at(0.0, &mut road);
        self.model.evaluate(&state, &road, currents, out);
    }

    /// `P += Q` (one tick of process noise).
    pub fn add_process_noise(&self, p: &mut Covariance) {
        for i in 0..3 {
            p[(DISTURBANCE0 + i, DISTURBANCE0 + i)] += self.disturbance_variance[i];
            p[(BIAS0 + i, BIAS0 + i)] += self.bias_variance[i];
        }
        for &b in &BODY[3..] {
            p[(b, b)] += self.body_velocity_variance;
        }
        for j in 0..NUM_STATIONS {
            let v = V0 + 3 + j;
            p[(v, v)] += self.wheel_velocity_variance;
            let u = ROAD_RATE0 + j;
            p[(u, u)] += self.road_rate_variance;
        }
    }
}
