//! The steady-state (fixed-gain) Kalman filter: the gain is computed once at start-up by
//! iterating the Riccati recursion of the model linearised at the static equilibrium
//! (with every spring and damper sliding at a configured relative velocity, so that the
//! gain is not that of stuck friction) until it stops changing. Each tick then costs the
//! nonlinear prediction of the mean and one 68×17 gain product.
//! [`FixedGain::step`] does not allocate.

use super::kalman::KalmanCore;
use super::layout::{set_vehicle_state, Covariance, StateVector, M, N, V0};
use super::linearisation::{Discretisation, SparseRow, Tangents};
use super::update::{mirror_upper, ChannelUpdates, Stored};
use super::{catch_up, FilterOutput, ObserverError, Predicting};
use nalgebra::{SMatrix, SVector};
use skyloop_model::Evaluation;
use skyloop_shared_types::config::ObserverConfig;
use skyloop_shared_types::messages::{EstimateStatus, KalmanKeyframe, Measurement};
use skyloop_shared_types::state::DamperCurrents;
use skyloop_shared_types::stations::NUM_STATIONS;
use skyloop_shared_types::VehicleState;

/// The Riccati recursion did not settle.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[error(
    "the fixed gain did not converge in {iterations} Riccati iterations (last relative \
     change {change:.2e}); raise fixed_gain_max_iterations or check the tuning"
)]
pub struct GainNotConverged {
    /// Iterations run.
    pub iterations: u32,
    /// Relative change of the gain over the last check interval.
    pub change: f64,
}

/// Relative change of the gain over [`CHECK_EVERY`] iterations at which it has settled.
const CONVERGED: f64 = 1e-5;
const CHECK_EVERY: u32 = 50;

/// The fixed-gain filter.
pub struct FixedGain {
    core: KalmanCore,
    gain: SMatrix<f64, N, M>,
    innovation_information: SMatrix<f64, M, M>,
    variance: VehicleState,
    iterations: u32,
}

/// The batch gain `K = P⁻Hᵀ S⁻¹` and `S⁻¹` at the prior covariance `p`.
fn batch_gain(
    p: &Covariance,
    rows: &[SparseRow; M],
    variance: &[f64; M],
) -> Option<(SMatrix<f64, N, M>, SMatrix<f64, M, M>, SMatrix<f64, M, M>)> {
    let mut h = SMatrix::<f64, M, N>::zeros();
    for (i, row) in rows.iter().enumerate() {
        for (c, v) in row.entries() {
            h[(i, c)] += v;
        }
    }
    let pht = p * h.transpose();
    let mut s = h * pht;
    for i in 0..M {
        s[(i, i)] += variance[i];
    }
    let s = 0.5 * (s + s.transpose());
    let s_inv = s.cholesky()?.inverse();
    Some((pht * s_inv, s_inv, s))
}

impl FixedGain {
    /// The filter for `model` with the sensors of `sensors`; computes the gain (about
    /// 0.1–1 s on this machine).
    pub(crate) fn new(
        core: KalmanCore,
        config: &ObserverConfig,
    ) -> Result<Box<Self>, ObserverError> {
        let (process, sensors) = (&core.process, &core.sensors);

        // Linearisation point: rest, every wheel moving up at v so that every spring and
        // damper slides (deflection rate +v).
        let mut at = VehicleState::AT_REST;
        for j in 0..NUM_STATIONS {
            at.velocity[3 + j] = config.fixed_gain_linearisation_velocity_m_s;
        }
        let mut x_lin = StateVector::zeros();
        set_vehicle_state(&mut x_lin, &at);
        let mut eval = Evaluation::default();
        process.evaluate(
            &x_lin,
            &DamperCurrents::uniform(config.fixed_gain_current_a),
            &mut eval,
        );
        let mut predicted = [0.0; M];
        let mut rows = [SparseRow::default(); M];
        sensors.predict(&process.structure, &x_lin, &eval, &mut predicted, &mut rows);
        let disc = Discretisation::new(&process.structure, &Tangents::of(&eval))
            .map_err(|_| ObserverError::Singular("A = I − T·J at the linearisation point"))?;

        let mut p = process.initial_covariance();
        let mut last_gain: Option<SMatrix<f64, N, M>> = None;
        let mut iterations = 0;
        let mut change = f64::INFINITY;
        let mut dummy = StateVector::zeros();
        loop {
            disc.propagate(&mut p);
            process.add_process_noise(&mut p);
            iterations += 1;
            if iterations % CHECK_EVERY == 0 {
                let (gain, s_inv, s) = batch_gain(&p, &rows, &sensors.variance)
                    .ok_or(ObserverError::Singular("the innovation covariance S"))?;
                if let Some(last) = &last_gain {
                    change = (gain - last).amax() / gain.amax().max(f64::MIN_POSITIVE);
                    if change <= CONVERGED {
                        // Posterior covariance diagonal: P⁻ − K S Kᵀ.
                        let posterior = p - gain * s * gain.transpose();
                        let mut variance = VehicleState::AT_REST;
                        for i in 0..NUM_STATIONS + 3 {
                            variance.position[i] = posterior[(i, i)];
                            variance.velocity[i] = posterior[(V0 + i, V0 + i)];
                        }
                        return Ok(Box::new(Self {
                            core,
                            gain,
                            innovation_information: s_inv,
                            variance,
                            iterations,
                        }));
                    }
                }
                last_gain = Some(gain);
            }
            if iterations >= config.fixed_gain_max_iterations {
                return Err(GainNotConverged { iterations, change }.into());
            }
            let mut updates = ChannelUpdates::new(true);
            for (i, row) in rows.iter().enumerate() {
                let stored = if i == 0 { Stored::Whole } else { Stored::Upper };
                updates.update(&mut dummy, &mut p, stored, row, 0.0, sensors.variance[i]);
            }
            updates.flush(&mut p);
            mirror_upper(&mut p);
        }
    }

    /// Riccati iterations the gain took.
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// The estimate at Measurement{k}'s tick.
    pub fn step(&mut self, m: &Measurement) -> FilterOutput {
        let mut flags = EstimateStatus::FIXED_GAIN;
        flags |= catch_up(self, m);
        let core = &mut self.core;
        let verdict = core.health.check(&m.sensors);
        core.evaluate(m);
        core.sensors
            .predict_values(&core.x, &core.eval, &mut core.predicted);
        let mut nu = SVector::<f64, M>::zeros();
        let mut dof = 0;
        for i in 0..M {
            if verdict.accepts(i) {
                nu[i] = m.sensors[i] - core.predicted[i];
                dof += 1;
            }
        }
        core.x.gemv(1.0, &self.gain, &nu, 1.0);
        if !core.x.iter().all(|v| v.is_finite()) {
            core.x = StateVector::zeros();
            flags |= EstimateStatus::COVARIANCE_RESET;
        }
        let nis = nu.dot(&(self.innovation_information * nu));
        core.output(flags, &verdict, self.variance, nis, dof)
    }
}

impl FixedGain {
    /// Everything it remembers, for a keyframe: x̂, the last tick and the channel health
    /// (the gain is the configuration's).
    pub(crate) fn save(&self, kalman: &mut KalmanKeyframe) {
        self.core.save(kalman);
    }

    /// Back to what [`FixedGain::save`] gave (validated by the caller).
    pub(crate) fn restore(&mut self, kalman: &KalmanKeyframe) {
        self.core.restore(kalman);
    }
}

impl Predicting for FixedGain {
    fn core(&mut self) -> &mut KalmanCore {
        &mut self.core
    }

    /// The mean only: the gain is fixed.
    fn predict_tick(&mut self, currents: &DamperCurrents) -> bool {
        self.core.predict_mean(currents);
        true
    }

    fn restart(&mut self) {
        self.core.x = StateVector::zeros();
    }
}
