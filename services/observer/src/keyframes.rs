//! The observer's keyframes on its loop thread: at every keyframe tick, after
//! Estimate{k} was sent (the loop's hop is not delayed), the estimator's memory is
//! written in place into a loaned sample of the observer's keyframe service
//! ([`skyloop_runtime::keyframes`]) — no heap allocation beyond iceoryx2's per loan.
//! A keyframe that cannot be published is counted, not fatal: the loop goes on, and a
//! replay falls back on the keyframe before it.

use crate::Estimator;
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::keyframes::{KeyframePublisher, KeyframeTransferError};
use skyloop_shared_types::messages::ObserverKeyframe;

/// The producer name of the observer's keyframe service (`<instance>/keyframe/observer`).
pub const OBSERVER_KEYFRAMES: &str = "observer";

/// Where the observer's keyframes go, how often, and how many went.
#[derive(Debug)]
pub struct KeyframeOutput {
    publisher: KeyframePublisher<ObserverKeyframe>,
    every_ticks: u64,
    /// Keyframes published.
    pub published: u64,
    /// Keyframes that could not be published.
    pub lost: u64,
    /// Why the last lost one was lost.
    pub last_error: Option<KeyframeTransferError>,
}

impl KeyframeOutput {
    /// Publishes on `publisher` at every tick k with `k % every_ticks == 0` (tick 0
    /// included); `every_ticks` of 0 is taken as 1.
    pub fn new(publisher: KeyframePublisher<ObserverKeyframe>, every_ticks: u64) -> Self {
        Self {
            publisher,
            every_ticks: every_ticks.max(1),
            published: 0,
            lost: 0,
            last_error: None,
        }
    }

    /// The keyframe period in ticks.
    pub fn every_ticks(&self) -> u64 {
        self.every_ticks
    }

    /// After Estimate{tick} was sent: `estimator`'s keyframe of `tick`, if `tick` is a
    /// keyframe tick. Does not allocate (but for iceoryx2's loan).
    pub fn after_estimate(&mut self, tick: u64, estimator: &Estimator) {
        if !tick.is_multiple_of(self.every_ticks) {
            return;
        }
        match self.publisher.publish_with(|out| {
            estimator.keyframe(tick, out);
            out.publish_ns = now_ns();
        }) {
            Ok(()) => self.published += 1,
            Err(e) => {
                self.lost += 1;
                self.last_error = Some(e);
            }
        }
    }
}
