//! The extended Kalman filter: at every tick the plant's nonlinear model predicts the
//! mean, the model linearised at the last estimate (spring packages at their tangent
//! stiffness) propagates the covariance, and the healthy channels update both, one at a
//! time in Joseph form. The covariance is checked for symmetric positive definiteness
//! (Cholesky) after every update and reset to its initial value if the check fails.
//! [`Ekf::step`] does not allocate.

use super::health::ChannelHealth;
use super::layout::{vehicle_state, vehicle_variance, wheel_block, Covariance, StateVector, M};
use super::linearisation::{Discretisation, SparseRow, Tangents};
use super::measurement::SensorModel;
use super::process::ProcessModel;
use super::update::update_scalar;
use super::{catch_up, output_status, FilterOutput, ObserverError, Predicting};
use nalgebra::Cholesky;
use skyloop_model::{Evaluation, VehicleModel};
use skyloop_shared_types::config::{ObserverConfig, SensorConfig};
use skyloop_shared_types::messages::{EstimateStatus, Measurement, DEFLECTION0};
use skyloop_shared_types::state::DamperCurrents;

/// The EKF's working set (boxed: the covariance alone is 37 KiB).
pub struct Ekf {
    process: ProcessModel,
    sensors: SensorModel,
    health: ChannelHealth,
    x: StateVector,
    p: Covariance,
    last_tick: Option<u64>,
    eval: Evaluation,
    predicted: [f64; M],
    rows: [SparseRow; M],
    road_event_gate_sq: f64,
}

impl Ekf {
    /// A filter for `model` with the sensors of `sensors`, starting at the static
    /// equilibrium with the configured initial uncertainty.
    pub fn new(
        model: &VehicleModel,
        sensors: &SensorConfig,
        config: &ObserverConfig,
    ) -> Result<Box<Self>, ObserverError> {
        let process = ProcessModel::new(model, config)?;
        let sensors = SensorModel::new(sensors, model);
        let health = ChannelHealth::new(sensors.range, config.frozen_after_samples);
        let p = process.initial_covariance();
        Ok(Box::new(Self {
            process,
            sensors,
            health,
            x: StateVector::zeros(),
            p,
            last_tick: None,
            eval: Evaluation::default(),
            predicted: [0.0; M],
            rows: [SparseRow::default(); M],
            road_event_gate_sq: config.road_event_gate_sigma.powi(2),
        }))
    }

    fn reset(&mut self) {
        self.x = StateVector::zeros();
        self.p = self.process.initial_covariance();
    }

    /// A road event at station j: the deflection innovation `nu` is beyond the gate.
    /// Widens the variance of the wheel's position, velocity, road height and road rate
    /// by the surprise (ν², ν/T squared), so that this and the next updates move the
    /// wheel and its road to the sensor rather than the body. Returns whether it fired.
    fn road_event(&mut self, j: usize, row: &SparseRow, nu: f64, channel: usize) -> bool {
        let s = {
            let mut a = 0.0;
            for (c, hc) in row.entries() {
                for (r, hr) in row.entries() {
                    a += hc * hr * self.p[(r, c)];
                }
            }
            a + self.sensors.variance[channel]
        };
        if nu * nu <= self.road_event_gate_sq * s {
            return false;
        }
        let rate = nu / self.process.structure.tick_s;
        let [z, v, r, u] = wheel_block(j);
        self.p[(z, z)] += nu * nu;
        self.p[(r, r)] += nu * nu;
        self.p[(v, v)] += rate * rate;
        self.p[(u, u)] += rate * rate;
        true
    }

    /// The estimate at Measurement{k}'s tick.
    pub fn step(&mut self, m: &Measurement) -> FilterOutput {
        let mut flags = EstimateStatus::EKF;
        flags |= catch_up(self, m);
        let verdict = self.health.check(&m.sensors);
        let now = DamperCurrents {
            current_a: m.current_a,
        };
        self.process.evaluate(&self.x, &now, &mut self.eval);
        self.sensors.predict(
            &self.process.structure,
            &self.x,
            &self.eval,
            &mut self.predicted,
            &mut self.rows,
        );
        let prior = self.x;
        let mut nis = 0.0;
        let mut dof = 0;
        for i in 0..M {
            if !verdict.accepts(i) {
                continue;
            }
            let row = self.rows[i];
            let nu = m.sensors[i] - self.predicted[i] - (row.dot(&self.x) - row.dot(&prior));
            if i >= DEFLECTION0 && self.road_event(i - DEFLECTION0, &row, nu, i) {
                flags |= EstimateStatus::ROAD_EVENT;
            }
            if let Some(term) =
                update_scalar(&mut self.x, &mut self.p, &row, nu, self.sensors.variance[i])
            {
                nis += term;
                dof += 1;
            }
        }
        if !self.x.iter().all(|v| v.is_finite()) {
            self.reset();
            flags |= EstimateStatus::COVARIANCE_RESET;
        } else if Cholesky::new(self.p).is_none() {
            self.p = self.process.initial_covariance();
            flags |= EstimateStatus::COVARIANCE_RESET;
        }
        FilterOutput {
            state: vehicle_state(&self.x),
            variance: vehicle_variance(&self.p),
            nis,
            nis_dof: dof,
            status: output_status(flags, &verdict, dof),
        }
    }
}

impl Predicting for Ekf {
    fn last_tick_mut(&mut self) -> &mut Option<u64> {
        &mut self.last_tick
    }

    /// The mean by the nonlinear model, the covariance by the model linearised at the
    /// last estimate.
    fn predict_tick(&mut self, currents: &DamperCurrents) -> bool {
        self.process
            .predict_mean(&mut self.x, currents, &mut self.eval);
        match Discretisation::new(&self.process.structure, &Tangents::of(&self.eval)) {
            Ok(d) => {
                d.propagate(&mut self.p);
                self.process.add_process_noise(&mut self.p);
                true
            }
            Err(_) => false,
        }
    }

    fn restart(&mut self) {
        self.reset();
    }
}
