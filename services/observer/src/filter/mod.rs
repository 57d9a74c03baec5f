//! The state observers: an extended Kalman filter, a fixed-gain Kalman filter and the
//! full-state pass-through, behind one [`Estimator`] that turns Measurement{k} into the
//! contents of Estimate{k}. The in-process simulator and the observer service run the
//! same code, so the two agree bit for bit.
//!
//! The filters' model is the plant's (the same configuration), with what the observer
//! cannot know added as estimated states ([`layout`]): the road height and its rate under
//! each wheel (driven by white noise), three body disturbance accelerations and the three
//! IMU biases — 17 positions, 17 velocities, 14 road heights, 14 road rates, 3
//! disturbances and 3 biases, 68 states. Each filter predicts over the elapsed ticks
//! (`catch_up`) and then updates with the healthy channels: the EKF in
//! [`Ekf::predict`] and [`Ekf::update`], the fixed gain in [`FixedGain::step`]; what
//! the two share is in `kalman.rs`, the scalar update in [`update`] (the EKF's, with P
//! written once per measurement, in `deferred_update.rs`). Every estimator's
//! memory goes into a keyframe and comes back from one bit for bit (`keyframe.rs`:
//! [`Estimator::keyframe`], [`Estimator::restore`]).

mod covariance_check;
mod deferred_update;
mod ekf;
mod fixed_gain;
mod health;
mod kalman;
mod keyframe;
pub mod layout;
pub mod linearisation;
mod measurement;
mod process;
pub mod update;

pub use ekf::{Ekf, MeasurementUpdate};
pub use fixed_gain::{FixedGain, GainNotConverged};
pub use health::{ChannelHealth, Verdict};
pub use keyframe::KeyframeError;
pub use measurement::SensorModel;
/// The width the EKF's propagation and update run at: the model's run-time choice (one
/// module with the workspace's `unsafe`, for the plant and the filter alike).
pub use skyloop_model::width::Width;

use kalman::KalmanCore;
use skyloop_model::VehicleModel;
use skyloop_shared_types::config::{ObserverConfig, ObserverKind, SensorConfig};
use skyloop_shared_types::messages::{
    Estimate, EstimateStatus, Measurement, MessageHeader, StepStamps,
};
use skyloop_shared_types::state::DamperCurrents;
use skyloop_shared_types::VehicleState;

/// Why an estimator could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum ObserverError {
    /// The fixed gain's Riccati recursion did not settle.
    #[error(transparent)]
    Gain(#[from] GainNotConverged),
    /// A matrix the fixed gain needs is singular (non-finite tuning or tangents).
    #[error("the fixed gain cannot be computed: {0} is singular")]
    Singular(&'static str),
    /// The filter's model (the vehicle with the observer's smooth sign) is invalid.
    #[error("the observer's vehicle model: {0}")]
    Model(#[from] skyloop_model::ModelError),
}

/// Most ticks a filter predicts across when measurements were lost; a longer gap (or a
/// tick that goes back) restarts the filter from its initial state.
pub const MAX_CATCH_UP_TICKS: u64 = 50;

/// What [`catch_up`] needs of a filter.
pub(crate) trait Predicting {
    /// The shared working set (the tick of the last measurement).
    fn core(&mut self) -> &mut KalmanCore;
    /// Advances the estimate by one tick with `currents`; false if it failed.
    fn predict_tick(&mut self, currents: &DamperCurrents) -> bool;
    /// Back to the initial estimate.
    fn restart(&mut self);
}

/// Brings a filter from the tick of its last measurement to Measurement{k}'s: nothing at
/// the first measurement; one prediction per elapsed tick (more than one when
/// measurements were lost), with the currents of the last interval; a restart after a
/// jump back or too far ahead (another run, a restart) or a failed prediction. Returns
/// the status flags this added.
pub(crate) fn catch_up(filter: &mut impl Predicting, m: &Measurement) -> u32 {
    let k = m.header.tick;
    let last_tick = &mut filter.core().last_tick;
    let elapsed = last_tick.map(|last| k.wrapping_sub(last));
    *last_tick = Some(k);
    let ticks = match elapsed {
        None => return 0,
        Some(n) if (1..=MAX_CATCH_UP_TICKS).contains(&n) => n,
        Some(_) => {
            filter.restart();
            return EstimateStatus::COVARIANCE_RESET;
        }
    };
    let applied = DamperCurrents {
        current_a: m.applied_current_a,
    };
    for _ in 0..ticks {
        if !filter.predict_tick(&applied) {
            filter.restart();
            return EstimateStatus::COVARIANCE_RESET;
        }
    }
    0
}

/// The status of a filter's estimate: its own `flags`, the verdict on the channels and
/// whether any channel was used (`dof`).
pub(crate) fn output_status(mut flags: u32, verdict: &Verdict, dof: u32) -> EstimateStatus {
    flags |= verdict.flags;
    if verdict.rejected() != 0 {
        flags |= EstimateStatus::BAD_INPUT;
    }
    if dof == 0 {
        flags |= EstimateStatus::PREDICTION_ONLY;
    }
    EstimateStatus {
        flags,
        rejected_channels: verdict.rejected(),
    }
}

/// What an estimator reports for one measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOutput {
    /// x̂_k.
    pub state: VehicleState,
    /// Covariance diagonal in the layout of the state.
    pub variance: VehicleState,
    /// νᵀS⁻¹ν of this tick.
    pub nis: f64,
    /// Channels used in the update.
    pub nis_dof: u32,
    /// Flags and rejected channels.
    pub status: EstimateStatus,
}

/// The pass-through estimator: x̂_k = the true x_k, holding the last finite one.
#[derive(Debug, Default, Clone, Copy)]
pub struct PassThrough {
    last_good: Option<VehicleState>,
}

impl PassThrough {
    /// The estimate of one measurement.
    pub fn step(&mut self, m: &Measurement) -> FilterOutput {
        let mut flags = EstimateStatus::PASS_THROUGH;
        let state = if m.state.is_finite() {
            self.last_good = Some(m.state);
            m.state
        } else {
            flags |= EstimateStatus::BAD_INPUT;
            self.last_good.unwrap_or_default()
        };
        FilterOutput {
            state,
            variance: VehicleState::AT_REST,
            nis: 0.0,
            nis_dof: 0,
            status: EstimateStatus {
                flags,
                rejected_channels: 0,
            },
        }
    }
}

/// The configured estimator (built once; the pass-through's few hundred bytes stay
/// inline).
#[allow(clippy::large_enum_variant)]
pub enum Estimator {
    /// `observer = truth`.
    Truth(PassThrough),
    /// `observer = ekf`.
    Ekf(Box<Ekf>),
    /// `observer = fixed`.
    Fixed(Box<FixedGain>),
}

impl Estimator {
    /// The estimator of `config.kind` (the fixed gain is computed here).
    pub fn new(
        model: &VehicleModel,
        sensors: &SensorConfig,
        config: &ObserverConfig,
    ) -> Result<Self, ObserverError> {
        let core = || KalmanCore::new(model, sensors, config);
        Ok(match config.kind {
            ObserverKind::Truth => Estimator::Truth(PassThrough::default()),
            ObserverKind::Ekf => Estimator::Ekf(Ekf::new(core()?, config)),
            ObserverKind::Fixed => Estimator::Fixed(FixedGain::new(core()?, config)?),
        })
    }

    /// Which kind it is, and for the fixed gain the Riccati iterations it took.
    pub fn describe(&self) -> (ObserverKind, Option<u32>) {
        let kind = match self {
            Estimator::Truth(_) => ObserverKind::Truth,
            Estimator::Ekf(_) => ObserverKind::Ekf,
            Estimator::Fixed(f) => return (ObserverKind::Fixed, Some(f.iterations())),
        };
        (kind, None)
    }

    /// The estimate of one measurement.
    pub fn step(&mut self, m: &Measurement) -> FilterOutput {
        match self {
            Estimator::Truth(t) => t.step(m),
            Estimator::Ekf(f) => f.step(m),
            Estimator::Fixed(f) => f.step(m),
        }
    }

    /// Estimate{k} for Measurement{k} that arrived at `arrival_ns` (publish stamp left
    /// for the sender).
    pub fn estimate(&mut self, m: &Measurement, arrival_ns: u64) -> Estimate {
        let out = self.step(m);
        Estimate {
            header: MessageHeader::following(&m.header, arrival_ns),
            state: out.state,
            variance: out.variance,
            nis: out.nis,
            nis_dof: out.nis_dof,
            status: out.status,
            stamps: StepStamps {
                observer_input_ns: arrival_ns,
                ..StepStamps::of_measurement(&m.header)
            },
        }
    }
}

impl skyloop_model::sim::Observe for Estimator {
    fn observe(&mut self, m: &Measurement) -> Estimate {
        self.estimate(m, 0)
    }
}
