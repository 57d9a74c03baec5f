//! The observer's loop body, as a library so that tests can drive it over real ports:
//! every pending Measurement{k} becomes an Estimate{k} with the tick and stamps carried
//! forward. For now the estimator is a full-state pass-through (the paper's assumption)
//! that flags non-finite measurements and holds the last good state.
//! [`ObserverLoop::serve_pending`] does not allocate.

use skyloop_runtime::clock::now_ns;
use skyloop_runtime::ports::{PortError, Receiver, Sender};
use skyloop_shared_types::messages::{Estimate, EstimateStatus, Measurement, MessageHeader};
use skyloop_shared_types::VehicleState;

/// The pass-through estimator: x̂_k = measured x_k, holding the last finite one.
#[derive(Debug, Default, Clone, Copy)]
pub struct PassThrough {
    last_good: Option<VehicleState>,
}

impl PassThrough {
    /// The estimate of one measurement that arrived at `arrival_ns`.
    pub fn estimate(&mut self, m: &Measurement, arrival_ns: u64) -> Estimate {
        let mut flags = EstimateStatus::PASS_THROUGH;
        let state = if m.state.is_finite() {
            self.last_good = Some(m.state);
            m.state
        } else {
            flags |= EstimateStatus::BAD_INPUT;
            self.last_good.unwrap_or_default()
        };
        Estimate {
            header: MessageHeader::following(&m.header, arrival_ns),
            state,
            status: EstimateStatus { flags },
        }
    }
}

/// The observer's ports, estimator and counters.
pub struct ObserverLoop {
    measurements: Receiver<Measurement>,
    estimates: Sender<Estimate>,
    observer: PassThrough,
    /// Estimates published.
    pub handled: u64,
    /// Measurements that were not finite.
    pub bad_inputs: u64,
}

impl ObserverLoop {
    /// Over the given ports.
    pub fn new(measurements: Receiver<Measurement>, estimates: Sender<Estimate>) -> Self {
        Self {
            measurements,
            estimates,
            observer: PassThrough::default(),
            handled: 0,
            bad_inputs: 0,
        }
    }

    /// The measurement receiver (to block on).
    pub fn input(&self) -> &Receiver<Measurement> {
        &self.measurements
    }

    /// Turns every pending measurement into an estimate; returns how many.
    pub fn serve_pending(&mut self) -> Result<usize, PortError> {
        let mut n = 0;
        while let Some(m) = self.measurements.try_receive()? {
            let mut estimate = self.observer.estimate(&m, now_ns());
            if estimate.status.flags & EstimateStatus::BAD_INPUT != 0 {
                self.bad_inputs += 1;
            }
            estimate.header.publish_ns = now_ns();
            self.estimates.send(estimate)?;
            self.handled += 1;
            n += 1;
        }
        Ok(n)
    }
}
