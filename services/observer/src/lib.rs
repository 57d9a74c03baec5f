//! The observer service's library: the estimators ([`filter`]: an EKF, a fixed-gain
//! Kalman filter and the pass-through, over the 68-state layout of [`filter::layout`] —
//! the plant's 34 states, the road heights and rates under the 14 wheels, three body
//! disturbances, three IMU biases), the estimate's accuracy against the truth
//! ([`accuracy`]) and the loop body, so that tests and the in-process simulator drive the
//! same code as the service. Every pending Measurement{k} becomes an Estimate{k} with the
//! tick and stamps carried forward. At every keyframe tick the estimator's memory follows
//! the estimate on the keyframe service ([`keyframes`]). [`ObserverLoop::serve_pending`]
//! does not allocate.

pub mod accuracy;
pub mod filter;
pub mod keyframes;
pub mod recorded;
pub mod service;

pub use filter::{Estimator, FilterOutput, KeyframeError};

use keyframes::KeyframeOutput;
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::ports::{Receiver, Sender, TransferError};
use skyloop_runtime::skeleton::InputStamps;
use skyloop_runtime::stats::{LoopSample, StatsFeed};
use skyloop_shared_types::messages::{Estimate, EstimateStatus, Measurement};
use skyloop_shared_types::timing::StepTiming;

/// The observer's ports, estimator and counters.
pub struct ObserverLoop {
    measurements: Receiver<Measurement>,
    estimates: Sender<Estimate>,
    estimator: Estimator,
    /// Estimates published.
    pub handled: u64,
    /// Measurements with unusable input (a non-finite state or a rejected channel).
    pub bad_inputs: u64,
    /// Covariance resets.
    pub resets: u64,
    /// The tick of the latest estimate published.
    pub last_tick: Option<u64>,
    /// Release and publish stamps of the latest measurement served (for the pacer).
    pub last_input: Option<InputStamps>,
    /// Where each estimate's stamps and health go for the stats thread (none in tests and
    /// the simulator).
    stats: Option<StatsFeed>,
    /// Where the keyframes go (none: no keyframes).
    keyframes: Option<KeyframeOutput>,
}

impl ObserverLoop {
    /// Over the given ports, with `estimator`.
    pub fn new(
        measurements: Receiver<Measurement>,
        estimates: Sender<Estimate>,
        estimator: Estimator,
    ) -> Self {
        Self {
            measurements,
            estimates,
            estimator,
            handled: 0,
            bad_inputs: 0,
            resets: 0,
            last_tick: None,
            last_input: None,
            stats: None,
            keyframes: None,
        }
    }

    /// Publishes the estimator's keyframe after the estimate of every keyframe tick, on
    /// `output`.
    pub fn with_keyframes(mut self, output: KeyframeOutput) -> Self {
        self.keyframes = Some(output);
        self
    }

    /// The keyframe output, if any (its counters).
    pub fn keyframes(&self) -> Option<&KeyframeOutput> {
        self.keyframes.as_ref()
    }

    /// Hands every published estimate's stamps, NIS and rejected channels to `feed`
    /// (wait-free, no allocation).
    pub fn with_stats_feed(mut self, feed: StatsFeed) -> Self {
        self.stats = Some(feed);
        self
    }

    /// The measurement receiver (to block on).
    pub fn input(&self) -> &Receiver<Measurement> {
        &self.measurements
    }

    /// Turns every pending measurement into an estimate; returns how many.
    pub fn serve_pending(&mut self) -> Result<usize, TransferError> {
        let mut n = 0;
        while let Some(m) = self.measurements.try_receive()? {
            let mut estimate = self.estimator.estimate(&m, now_ns());
            if estimate.status.has(EstimateStatus::BAD_INPUT) {
                self.bad_inputs += 1;
            }
            if estimate.status.has(EstimateStatus::COVARIANCE_RESET) {
                self.resets += 1;
            }
            estimate.header.publish_ns = now_ns();
            estimate.stamps.estimate_publish_ns = estimate.header.publish_ns;
            self.estimates.send(estimate)?;
            if let Some(feed) = &mut self.stats {
                feed.push(LoopSample {
                    nis: estimate.nis,
                    nis_dof: estimate.nis_dof,
                    rejected_channels: estimate.status.rejected_channels,
                    ..LoopSample::timing(StepTiming {
                        tick: estimate.header.tick,
                        stamps: estimate.stamps,
                        command_arrival_ns: 0,
                    })
                });
            }
            self.handled += 1;
            self.last_tick = Some(estimate.header.tick);
            self.last_input = Some(InputStamps {
                release_ns: m.header.release_ns,
                publish_ns: m.header.publish_ns,
            });
            // After the estimate went: the keyframe does not delay the loop's hop.
            if let Some(keyframes) = &mut self.keyframes {
                keyframes.after_estimate(estimate.header.tick, &self.estimator);
            }
            n += 1;
        }
        Ok(n)
    }
}
