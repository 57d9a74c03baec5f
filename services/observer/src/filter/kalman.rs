//! What the two Kalman filters ([`super::Ekf`], [`super::FixedGain`]) share: the process
//! and sensor models, the channel health, the mean x̂ and the tick it belongs to; the
//! model evaluated at x̂ before a measurement update; the mean's prediction over one
//! tick; and the estimate they report. Each filter adds its own covariance and gain.

use super::health::{ChannelHealth, Verdict};
use super::layout::{vehicle_state, StateVector, M};
use super::measurement::SensorModel;
use super::process::ProcessModel;
use super::{output_status, FilterOutput, ObserverError};
use skyloop_model::{Evaluation, VehicleModel};
use skyloop_shared_types::config::{ObserverConfig, SensorConfig};
use skyloop_shared_types::messages::{KalmanKeyframe, Measurement};
use skyloop_shared_types::state::DamperCurrents;
use skyloop_shared_types::VehicleState;

/// The working set both Kalman filters have.
pub(crate) struct KalmanCore {
    /// The plant's model with the road and disturbance states.
    pub process: ProcessModel,
    /// What the sensors read of a filter state.
    pub sensors: SensorModel,
    /// Which channels a measurement may use.
    pub health: ChannelHealth,
    /// x̂.
    pub x: StateVector,
    /// The tick of the last measurement.
    pub last_tick: Option<u64>,
    /// The model evaluated at the latest x̂ (scratch).
    pub eval: Evaluation,
    /// The sensors' predicted readings (scratch).
    pub predicted: [f64; M],
}

impl KalmanCore {
    /// For `model` with the sensors of `sensors`, x̂ at the static equilibrium.
    pub fn new(
        model: &VehicleModel,
        sensors: &SensorConfig,
        config: &ObserverConfig,
    ) -> Result<Self, ObserverError> {
        let process = ProcessModel::new(model, config)?;
        let sensors = SensorModel::new(sensors, model);
        let health = ChannelHealth::new(sensors.range, config.frozen_after_samples);
        Ok(Self {
            process,
            sensors,
            health,
            x: StateVector::zeros(),
            last_tick: None,
            eval: Evaluation::default(),
            predicted: [0.0; M],
        })
    }

    /// What it remembers from one measurement to the next, for a keyframe: x̂, the last
    /// tick, the channel health (the evaluation and predicted readings are scratch).
    pub fn save(&self, out: &mut KalmanKeyframe) {
        out.has_last_tick = u32::from(self.last_tick.is_some());
        out.last_tick = self.last_tick.unwrap_or(0);
        out.state.copy_from_slice(self.x.as_slice());
        self.health
            .save(&mut out.health_last, &mut out.health_repeats);
    }

    /// Back to what [`KalmanCore::save`] gave.
    pub fn restore(&mut self, saved: &KalmanKeyframe) {
        self.last_tick = (saved.has_last_tick != 0).then_some(saved.last_tick);
        self.x.as_mut_slice().copy_from_slice(&saved.state);
        self.health
            .restore(&saved.health_last, &saved.health_repeats);
    }

    /// The model at x̂ with the currents Measurement{k} says are applied from t_k (what the
    /// sensors' readings are predicted from).
    pub fn evaluate(&mut self, m: &Measurement) {
        let now = DamperCurrents {
            current_a: m.current_a,
        };
        self.process.evaluate(&self.x, &now, &mut self.eval);
    }

    /// x̂ one tick ahead by the nonlinear model, with `currents`.
    pub fn predict_mean(&mut self, currents: &DamperCurrents) {
        self.process
            .predict_mean(&mut self.x, currents, &mut self.eval);
    }

    /// The estimate: x̂'s vehicle part with `variance`, the NIS over `dof` channels and
    /// the status of `flags` and `verdict`.
    pub fn output(
        &self,
        flags: u32,
        verdict: &Verdict,
        variance: VehicleState,
        nis: f64,
        dof: u32,
    ) -> FilterOutput {
        FilterOutput {
            state: vehicle_state(&self.x),
            variance,
            nis,
            nis_dof: dof,
            status: output_status(flags, verdict, dof),
        }
    }
}
