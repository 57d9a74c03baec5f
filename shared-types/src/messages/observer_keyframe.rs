//! ObserverKeyframe{k}: everything the observer's estimator remembers after Estimate{k},
//! so that an estimator built afresh from the same configurations and given this goes on
//! from Measurement{k+1} bit for bit as the one that wrote it. The observer publishes one
//! at every keyframe tick (`LoopConfig::keyframe_every_s`), after Estimate{k}; a replay
//! restores it to start at any keyframe (`skyloop_observer::Estimator::restore`).
//!
//! What an estimator remembers from one measurement to the next, and whether it is here:
//!
//! - **x̂** (EKF, fixed gain): the 68 filter states ([`KalmanKeyframe::state`]). Needed.
//! - **The tick of the last measurement** (EKF, fixed gain): decides how many ticks the
//!   next measurement predicts across, or whether it restarts the filter (a gap beyond
//!   `MAX_CATCH_UP_TICKS`, a tick that goes back). Needed
//!   ([`KalmanKeyframe::last_tick`]).
//! - **The channel health** (EKF, fixed gain): each channel's last finite reading and how
//!   many times in a row it repeated, from which a channel is judged frozen. Needed
//!   ([`KalmanKeyframe::health_last`], [`KalmanKeyframe::health_repeats`]); a last reading
//!   is NaN until a channel has read a finite value (and after a non-finite one).
//! - **P** (EKF): the 68×68 covariance. It is symmetric by construction when a keyframe is
//!   taken — every measurement update ends by mirroring its upper triangle onto the lower
//!   one, and a reset sets it to the diagonal initial covariance — so its upper triangle
//!   is kept ([`CovarianceKeyframe::upper`], row by row: (0,0), (0,1) … (0,67), (1,1) …
//!   (67,67)) and mirrored back. Needed.
//! - **The covariance check** (EKF): the updates since the last copy of P taken for the
//!   full Cholesky check (its cadence), and the copy being factored over the next updates
//!   with how many of its columns are done (a failure found there resets P). Needed, all
//!   three: a replay that restarted the cadence would reset P at other ticks. Only the
//!   lower triangle of the copy is read by the factorisation, so that is kept
//!   ([`CovarianceCheckKeyframe::factor_lower`], column by column: (0,0), (1,0) …
//!   (67,0), (1,1) … (67,67)); it is all zeros when no factorisation is in progress
//!   (its content is then overwritten by the next copy before it is read).
//! - **The road-event gate** (EKF): no memory — each update compares that update's
//!   innovation with the gate and widens P there, which P then carries. Nothing more.
//! - **Fusing channel updates in pairs** (EKF): a constant of the build (on, but for the
//!   test that proves it equal to sequential updates bit for bit). Not kept.
//! - **The model's evaluation, predicted readings and Jacobian rows** (EKF, fixed gain):
//!   scratch, overwritten by every step before they are read. Not kept.
//! - **The fixed gain, its innovation information and posterior variance**: computed
//!   from the configurations at start-up by the same deterministic recursion. Not kept.
//! - **The last finite true state** (pass-through): what it reports for a non-finite
//!   input. Needed ([`PassThroughKeyframe`]).
//!
//! A keyframe of another layout is refused: [`ObserverKeyframe::format`] must be
//! [`OBSERVER_KEYFRAME_FORMAT`] and the dimensions those of this build; the type name is
//! versioned too, so that a process of another build cannot even subscribe.

use crate::state::VehicleState;
use crate::stations::{NUM_DOF, NUM_STATIONS};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// The layout version of [`ObserverKeyframe`]; a keyframe with another is refused.
pub const OBSERVER_KEYFRAME_FORMAT: u32 = 1;

/// The observer's filter states: the plant's 34, the road height and rate under each of
/// the 14 wheels, three body disturbances, three IMU biases.
pub const OBSERVER_FILTER_STATES: usize = 2 * NUM_DOF + 2 * NUM_STATIONS + 6;

/// Entries of one triangle (diagonal included) of the filter's covariance.
pub const OBSERVER_TRIANGLE_ENTRIES: usize =
    OBSERVER_FILTER_STATES * (OBSERVER_FILTER_STATES + 1) / 2;

/// Sensor channels the observer's channel health follows.
pub const OBSERVER_CHANNELS: usize = super::SENSOR_CHANNELS;

/// The estimator a keyframe is of (`ObserverKeyframe::kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyframeEstimator {
    /// `observer = truth`.
    PassThrough,
    /// `observer = ekf`.
    Ekf,
    /// `observer = fixed`.
    FixedGain,
}

impl KeyframeEstimator {
    /// Its code in [`ObserverKeyframe::kind`] (0 is no estimator: a zeroed keyframe).
    pub const fn code(self) -> u32 {
        match self {
            KeyframeEstimator::PassThrough => 1,
            KeyframeEstimator::Ekf => 2,
            KeyframeEstimator::FixedGain => 3,
        }
    }

    /// The estimator of a code, `None` for an unknown one.
    pub const fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(KeyframeEstimator::PassThrough),
            2 => Some(KeyframeEstimator::Ekf),
            3 => Some(KeyframeEstimator::FixedGain),
            _ => None,
        }
    }

    /// Its name, as in the observer configuration (`truth`, `ekf`, `fixed`).
    pub const fn name(self) -> &'static str {
        match self {
            KeyframeEstimator::PassThrough => "truth",
            KeyframeEstimator::Ekf => "ekf",
            KeyframeEstimator::FixedGain => "fixed",
        }
    }
}

/// What both Kalman filters (EKF, fixed gain) remember.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::KalmanKeyframe::v1")]
pub struct KalmanKeyframe {
    /// 1: the filter has had a measurement, at `last_tick`; 0: none yet (the next one
    /// starts it without a prediction).
    pub has_last_tick: u32,
    /// The tick of the last measurement (0 when `has_last_tick` is 0).
    pub last_tick: u64,
    /// x̂ in the filter's layout: 17 positions (m, rad), 17 velocities (m/s, rad/s), 14
    /// road heights (m), 14 road rates (m/s), 3 body disturbances (m/s², rad/s², rad/s²),
    /// 3 IMU biases (m/s², rad/s, rad/s).
    pub state: [f64; OBSERVER_FILTER_STATES],
    /// Each channel's last finite reading (its unit), NaN when there is none.
    pub health_last: [f64; OBSERVER_CHANNELS],
    /// Times in a row each channel repeated its last reading exactly.
    pub health_repeats: [u32; OBSERVER_CHANNELS],
}

/// The EKF's covariance check in progress (`covariance_check.rs`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::CovarianceCheckKeyframe::v1")]
pub struct CovarianceCheckKeyframe {
    /// Measurement updates since the last copy of P was taken for the Cholesky check.
    pub updates_since_copy: u32,
    /// Columns of the copy already factored; [`OBSERVER_FILTER_STATES`] when no
    /// factorisation is in progress.
    pub factored_columns: u32,
    /// The lower triangle of the copy being factored, column by column (the first
    /// `factored_columns` columns hold the Cholesky factor L, the rest the copy of P);
    /// zeros when none is in progress.
    pub factor_lower: [f64; OBSERVER_TRIANGLE_ENTRIES],
}

/// The EKF's covariance and its check.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::CovarianceKeyframe::v1")]
pub struct CovarianceKeyframe {
    /// P's upper triangle, row by row (squared units of the states).
    pub upper: [f64; OBSERVER_TRIANGLE_ENTRIES],
    /// The check of P's positive definiteness, mid-way.
    pub check: CovarianceCheckKeyframe,
}

/// What the pass-through remembers.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::PassThroughKeyframe::v1")]
pub struct PassThroughKeyframe {
    /// 1: `last_good` holds the last finite true state; 0: none yet.
    pub has_last_good: u32,
    /// The last finite true state (at rest when `has_last_good` is 0).
    pub last_good: VehicleState,
}

/// Observer → recorder, at every keyframe tick, after Estimate{k}. Only the part of the
/// configured estimator means anything; the others are zeros.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("skyloop::ObserverKeyframe::v1")]
pub struct ObserverKeyframe {
    /// [`OBSERVER_KEYFRAME_FORMAT`] of the build that wrote it.
    pub format: u32,
    /// The estimator: [`KeyframeEstimator::code`].
    pub kind: u32,
    /// The keyframe is the estimator after Estimate{tick}: it goes on with
    /// Measurement{tick + 1}.
    pub tick: u64,
    /// CLOCK_MONOTONIC just before it was published, ns (0: not published, e.g. taken in
    /// process).
    pub publish_ns: u64,
    /// [`OBSERVER_FILTER_STATES`] of the build that wrote it.
    pub filter_states: u32,
    /// [`OBSERVER_CHANNELS`] of the build that wrote it.
    pub channels: u32,
    /// EKF and fixed gain: x̂, the last tick, the channel health.
    pub kalman: KalmanKeyframe,
    /// EKF: P and its check.
    pub covariance: CovarianceKeyframe,
    /// Pass-through: the last finite state.
    pub pass_through: PassThroughKeyframe,
}

impl ObserverKeyframe {
    /// All zeros: of no estimator (`kind` 0), to be filled (by `Estimator::keyframe` or
    /// a record) before it means anything.
    pub const EMPTY: ObserverKeyframe = ObserverKeyframe {
        format: 0,
        kind: 0,
        tick: 0,
        publish_ns: 0,
        filter_states: 0,
        channels: 0,
        kalman: KalmanKeyframe {
            has_last_tick: 0,
            last_tick: 0,
            state: [0.0; OBSERVER_FILTER_STATES],
            health_last: [0.0; OBSERVER_CHANNELS],
            health_repeats: [0; OBSERVER_CHANNELS],
        },
        covariance: CovarianceKeyframe {
            upper: [0.0; OBSERVER_TRIANGLE_ENTRIES],
            check: CovarianceCheckKeyframe {
                updates_since_copy: 0,
                factored_columns: 0,
                factor_lower: [0.0; OBSERVER_TRIANGLE_ENTRIES],
            },
        },
        pass_through: PassThroughKeyframe {
            has_last_good: 0,
            last_good: VehicleState::AT_REST,
        },
    };

    /// The estimator it says it is of, `None` for an unknown code.
    pub fn estimator(&self) -> Option<KeyframeEstimator> {
        KeyframeEstimator::from_code(self.kind)
    }

    /// Index of P's (`row`, `column`), `row <= column`, in [`CovarianceKeyframe::upper`].
    pub const fn upper_index(row: usize, column: usize) -> usize {
        row * OBSERVER_FILTER_STATES - row * (row + 1) / 2 + column
    }

    /// Index of (`row`, `column`), `row >= column`, in
    /// [`CovarianceCheckKeyframe::factor_lower`].
    pub const fn lower_index(row: usize, column: usize) -> usize {
        Self::upper_index(column, row)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_triangle_indices_cover_each_entry_once_in_order() {
        let n = OBSERVER_FILTER_STATES;
        let mut next = 0;
        for r in 0..n {
            for c in r..n {
                assert_eq!(ObserverKeyframe::upper_index(r, c), next, "({r}, {c})");
                assert_eq!(ObserverKeyframe::lower_index(c, r), next, "({c}, {r})");
                next += 1;
            }
        }
        assert_eq!(next, OBSERVER_TRIANGLE_ENTRIES);
        assert_eq!(n, 68);
    }

    #[test]
    fn estimator_codes_round_trip_and_zero_is_none() {
        for e in [
            KeyframeEstimator::PassThrough,
            KeyframeEstimator::Ekf,
            KeyframeEstimator::FixedGain,
        ] {
            assert_eq!(KeyframeEstimator::from_code(e.code()), Some(e));
        }
        assert_eq!(KeyframeEstimator::from_code(0), None);
        assert_eq!(KeyframeEstimator::from_code(4), None);
    }
}
