//! The extended Kalman filter: at every tick [`Ekf::predict`] moves the mean by the
//! plant's nonlinear model and the covariance by the model linearised at the last
//! estimate (spring packages at their tangent stiffness), and [`Ekf::update`] lets the
//! healthy channels update both, one channel at a time (P written once, after the last:
//! `deferred_update.rs`). After every update the mean is
//! checked for finiteness and the covariance's diagonal for finite positive entries, and
//! every `CHOLESKY_EVERY_UPDATES` updates a copy of the whole covariance for positive
//! definiteness (Cholesky, spread over the next `CHOLESKY_SLICES` updates; see
//! `covariance_check.rs`); a failure resets it to its initial value.
//! [`Ekf::step`] does both and does not allocate.

use super::covariance_check::CovarianceCheck;
use super::deferred_update::DeferredUpdates;
use super::health::Verdict;
use super::kalman::KalmanCore;
use super::layout::{vehicle_variance, wheel_block, Covariance, StateVector, M, N};
use super::linearisation::{Discretisation, SparseRow, Tangents};
use super::{catch_up, FilterOutput, Predicting};
use skyloop_model::width::Width;
use skyloop_shared_types::config::ObserverConfig;
use skyloop_shared_types::messages::{
    CovarianceKeyframe, EstimateStatus, KalmanKeyframe, Measurement, ObserverKeyframe, DEFLECTION0,
};
use skyloop_shared_types::state::DamperCurrents;

/// The EKF's working set (boxed: the covariance alone is 37 KiB).
pub struct Ekf {
    core: KalmanCore,
    p: Covariance,
    rows: [SparseRow; M],
    road_event_gate_sq: f64,
    check: CovarianceCheck,
    /// The channel updates of the measurement in progress (P is written once, at its end).
    updates: DeferredUpdates,
    /// The instructions the propagation and the update run with ([`Width::detected`]
    /// unless set; every width gives the same bits).
    width: Width,
}

/// What a measurement update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementUpdate {
    /// νᵀS⁻¹ν over the channels used.
    pub nis: f64,
    /// Channels used.
    pub dof: u32,
    /// `ROAD_EVENT` and `COVARIANCE_RESET` as they happened.
    pub flags: u32,
}

impl Ekf {
    /// A filter over `core` (the plant's model and the sensors, [`KalmanCore::new`]),
    /// starting at the static equilibrium with the configured initial uncertainty.
    pub(crate) fn new(core: KalmanCore, config: &ObserverConfig) -> Box<Self> {
        let p = core.process.initial_covariance();
        Box::new(Self {
            core,
            p,
            rows: [SparseRow::default(); M],
            road_event_gate_sq: config.road_event_gate_sigma.powi(2),
            check: CovarianceCheck::default(),
            updates: DeferredUpdates::default(),
            width: Width::detected(),
        })
    }

    /// The instructions its propagation and update run with.
    pub fn width(&self) -> Width {
        self.width
    }

    /// Runs the propagation and the update with `width`'s instructions (the results
    /// are the same to the bit; for the benchmark and the tests).
    pub fn set_width(&mut self, width: Width) {
        self.width = width;
    }

    fn reset(&mut self) {
        self.core.x = StateVector::zeros();
        self.p = self.core.process.initial_covariance();
    }

    /// A road event at station j: the deflection innovation `nu` is beyond the gate of
    /// its innovation variance `s` (its channel's `h a + r`). Widens the variance of the
    /// wheel's position, velocity, road height and road rate by the surprise (ν², ν/T
    /// squared), so that this and the next updates move the wheel and its road to the
    /// sensor rather than the body. Returns whether it fired.
    #[inline(always)]
    fn road_event(&mut self, j: usize, nu: f64, s: f64) -> bool {
        if nu * nu <= self.road_event_gate_sq * s {
            return false;
        }
        let rate = nu / self.core.process.structure.tick_s;
        let [z, v, r, u] = wheel_block(j);
        self.updates.widen(z, nu * nu);
        self.updates.widen(r, nu * nu);
        self.updates.widen(v, rate * rate);
        self.updates.widen(u, rate * rate);
        true
    }

    /// `P hᵀ` of channel `i`'s row for the P it sees (the earlier channels' updates
    /// applied).
    #[inline(always)]
    fn times_row(&self, i: usize) -> StateVector {
        self.updates.times_row(&self.p, &self.rows[i])
    }

    /// The prediction over one tick with `currents`: the mean by the nonlinear model, the
    /// covariance by the model linearised at the last estimate, plus the process noise.
    /// False (nothing of the covariance changed) if the linearised step is singular.
    pub fn predict(&mut self, currents: &DamperCurrents) -> bool {
        self.core.predict_mean(currents);
        match Discretisation::new(&self.core.process.structure, &Tangents::of(&self.core.eval)) {
            Ok(d) => {
                let p = &mut self.p;
                self.width.run(|| d.propagate(p));
                self.core.process.add_process_noise(&mut self.p);
                true
            }
            Err(_) => false,
        }
    }

    /// The measurement update with Measurement{k} at the predicted estimate: the sensors'
    /// readings predicted and linearised at x̂, then each channel `verdict` accepts, in
    /// turn, updates x̂ and P (a deflection beyond the road-event gate first widens its
    /// wheel's variances). A non-finite x̂ restarts the filter; a P found no longer
    /// positive definite (its diagonal at every update, Cholesky on a cadence) goes back
    /// to its initial value.
    pub fn update(&mut self, m: &Measurement, verdict: &Verdict) -> MeasurementUpdate {
        let width = self.width;
        // Inlined into `Width::run`'s build for the width (a closure is not by itself).
        width.run(
            #[inline(always)]
            || self.update_at_width(m, verdict),
        )
    }

    /// [`Ekf::update`]'s work, inlined into [`Width::run`]'s code for the width.
    #[inline(always)]
    fn update_at_width(&mut self, m: &Measurement, verdict: &Verdict) -> MeasurementUpdate {
        let mut flags = 0;
        self.core.evaluate(m);
        let core = &mut self.core;
        core.sensors.predict(
            &core.process.structure,
            &core.x,
            &core.eval,
            &mut core.predicted,
            &mut self.rows,
        );
        let prior = self.core.x;
        let mut nis = 0.0;
        let mut dof = 0;
        self.updates.begin();
        for i in 0..M {
            if !verdict.accepts(i) {
                continue;
            }
            let row = &self.rows[i];
            let nu =
                m.sensors[i] - self.core.predicted[i] - (row.dot(&self.core.x) - row.dot(&prior));
            let variance = self.core.sensors.variance[i];
            let mut a = self.times_row(i);
            let mut s = row.dot(&a) + variance;
            if i >= DEFLECTION0 && self.road_event(i - DEFLECTION0, nu, s) {
                flags |= EstimateStatus::ROAD_EVENT;
                a = self.times_row(i);
                s = self.rows[i].dot(&a) + variance;
            }
            if let Some(term) = self.updates.update(&mut self.core.x, &a, s, nu) {
                nis += term;
                dof += 1;
            }
        }
        self.updates.finish(&mut self.p);
        if !self.core.x.iter().all(|v| v.is_finite()) {
            self.reset();
            flags |= EstimateStatus::COVARIANCE_RESET;
        } else if self.check.fails(&self.p) {
            self.p = self.core.process.initial_covariance();
            flags |= EstimateStatus::COVARIANCE_RESET;
        }
        MeasurementUpdate { nis, dof, flags }
    }

    /// The estimate at Measurement{k}'s tick: [`Ekf::predict`] up to it, then
    /// [`Ekf::update`] with its healthy channels.
    pub fn step(&mut self, m: &Measurement) -> FilterOutput {
        let mut flags = EstimateStatus::EKF;
        flags |= catch_up(self, m);
        let verdict = self.core.health.check(&m.sensors);
        let update = self.update(m, &verdict);
        self.core.output(
            flags | update.flags,
            &verdict,
            vehicle_variance(&self.p),
            update.nis,
            update.dof,
        )
    }
}

impl Ekf {
    /// Everything it remembers, for a keyframe: x̂, the last tick and the channel health
    /// into `kalman`; P's upper triangle (P is symmetric after every step: the update
    /// mirrors it, a reset makes it diagonal) and the covariance check into `covariance`.
    pub(crate) fn save(&self, kalman: &mut KalmanKeyframe, covariance: &mut CovarianceKeyframe) {
        self.core.save(kalman);
        for r in 0..N {
            for c in r..N {
                covariance.upper[ObserverKeyframe::upper_index(r, c)] = self.p[(r, c)];
            }
        }
        self.check.save(&mut covariance.check);
    }

    /// Back to what [`Ekf::save`] gave (validated by the caller): P mirrored from its
    /// upper triangle.
    pub(crate) fn restore(&mut self, kalman: &KalmanKeyframe, covariance: &CovarianceKeyframe) {
        self.core.restore(kalman);
        for r in 0..N {
            for c in r..N {
                let v = covariance.upper[ObserverKeyframe::upper_index(r, c)];
                self.p[(r, c)] = v;
                self.p[(c, r)] = v;
            }
        }
        self.check.restore(&covariance.check);
    }

    /// P (for the tests of the keyframes).
    #[cfg(test)]
    pub(crate) fn covariance(&self) -> &Covariance {
        &self.p
    }
}

impl Predicting for Ekf {
    fn core(&mut self) -> &mut KalmanCore {
        &mut self.core
    }

    fn predict_tick(&mut self, currents: &DamperCurrents) -> bool {
        self.predict(currents)
    }

    fn restart(&mut self) {
        self.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorded::closed_loop_measurements;
    use crate::Estimator;
    use skyloop_model::VehicleModel;
    use skyloop_shared_types::config::{embedded, ObserverKind, SensorConfig};

    /// The first 3 s of the bump run's measurements (road events included), and the
    /// filter's configuration.
    fn bump_stream() -> (VehicleModel, SensorConfig, ObserverConfig, Vec<Measurement>) {
        let model = VehicleModel::new(&embedded::vehicle()).unwrap();
        let sensors = embedded::sensors_or_file(None).unwrap();
        let mut config = embedded::observer_or_file(None).unwrap();
        config.kind = ObserverKind::Ekf;
        let mut scenario = embedded::scenario("bump").unwrap();
        scenario.duration_s = scenario.duration_s.min(3.0);
        let mut plant_sensors = skyloop_model::sensors::Sensors::new(&sensors, &model).unwrap();
        let estimator = Estimator::new(&model, &sensors, &config).unwrap();
        let stream = closed_loop_measurements(&model, &scenario, &mut plant_sensors, estimator);
        assert!(stream.len() > 100);
        (model, sensors, config, stream)
    }

    /// Steps `a` and `b` through `stream` and asserts the same estimate, covariance,
    /// NIS and status to the bit at every step; returns the steps with a road event.
    fn assert_same_bits(a: &mut Ekf, b: &mut Ekf, stream: &[Measurement]) -> usize {
        let mut road_events = 0;
        for m in stream {
            let out_a = a.step(m);
            let out_b = b.step(m);
            assert_eq!(
                out_a.nis.to_bits(),
                out_b.nis.to_bits(),
                "tick {}",
                m.header.tick
            );
            assert_eq!(out_a.status, out_b.status, "tick {}", m.header.tick);
            for (u, v) in a.core.x.iter().zip(b.core.x.iter()) {
                assert_eq!(u.to_bits(), v.to_bits(), "tick {}", m.header.tick);
            }
            for (u, v) in a.p.iter().zip(b.p.iter()) {
                assert_eq!(u.to_bits(), v.to_bits(), "tick {}", m.header.tick);
            }
            road_events += usize::from(out_a.status.flags & EstimateStatus::ROAD_EVENT != 0);
        }
        road_events
    }

    /// On this CPU, the AVX2 build of the propagation and the update gives the
    /// baseline's (SSE2) estimate, covariance and NIS to the bit at every step of the
    /// bump run (with its road events and a Cholesky check on the cadence).
    #[test]
    fn the_avx2_arithmetic_equals_the_baseline_bit_for_bit() {
        let avx2 = Width::Avx2;
        if !avx2.runs_here() {
            eprintln!("this CPU has no AVX2: only the baseline arithmetic runs here");
            return;
        }
        let (model, sensors, config, stream) = bump_stream();
        let mut wide = Ekf::new(KalmanCore::new(&model, &sensors, &config).unwrap(), &config);
        wide.set_width(avx2);
        let mut baseline = Ekf::new(KalmanCore::new(&model, &sensors, &config).unwrap(), &config);
        baseline.set_width(Width::Baseline);
        assert_eq!((wide.width(), baseline.width()), (avx2, Width::Baseline));
        let road_events = assert_same_bits(&mut wide, &mut baseline, &stream);
        assert!(road_events > 0, "the run should exercise the road events");
        assert!(stream.len() > 2 * super::super::covariance_check::CHOLESKY_EVERY_UPDATES as usize);
    }
}
