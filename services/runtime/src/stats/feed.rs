//! The loop thread's side of the stats path: after each iteration it pushes one
//! [`LoopSample`] (the step's stamps and, for the observer and the controller, what they
//! published) into a wait-free single-producer ring (`rtrb`). A push never allocates,
//! locks or waits: when the stats thread has fallen behind and the ring is full, the
//! sample is dropped and counted. The stats thread ([`super::StatsCollector`]) pops them
//! and does the histogram work, so the loop thread never touches a histogram.

use skyloop_shared_types::messages::LAW_NAME_BYTES;
use skyloop_shared_types::timing::StepTiming;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Samples the ring holds: four seconds at 1 kHz, for a stats thread that drains it once
/// a second (≈ 0.5 MB per service, allocated once at start).
pub const FEED_CAPACITY: usize = 4096;

/// What one loop iteration hands the stats thread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSample {
    /// The step's stamps as far as this service sees them (later ones 0): the plant's
    /// include the command's arrival, the controller's end at its publication.
    pub timing: StepTiming,
    /// Observer: NIS of the update (0 otherwise).
    pub nis: f64,
    /// Observer: its degrees of freedom (0: no update, or not the observer).
    pub nis_dof: u32,
    /// Observer: bit i, sensor channel i rejected at this tick.
    pub rejected_channels: u32,
    /// Controller: the law that computed the command (NUL-padded; zero otherwise).
    pub law_name: [u8; LAW_NAME_BYTES],
    /// Controller: that law's generation.
    pub law_generation: u64,
}

impl LoopSample {
    /// A sample carrying only `timing`.
    pub fn timing(timing: StepTiming) -> Self {
        Self {
            timing,
            nis: 0.0,
            nis_dof: 0,
            rejected_channels: 0,
            law_name: [0; LAW_NAME_BYTES],
            law_generation: 0,
        }
    }
}

/// The producer end, owned by the loop.
pub struct StatsFeed {
    ring: rtrb::Producer<LoopSample>,
    dropped: Arc<AtomicU64>,
}

/// The consumer end, owned by the stats thread.
pub struct SampleDrain {
    ring: rtrb::Consumer<LoopSample>,
    dropped: Arc<AtomicU64>,
}

/// A feed and its drain, with room for `capacity` samples (allocated here, once).
pub fn stats_feed(capacity: usize) -> (StatsFeed, SampleDrain) {
    let (producer, consumer) = rtrb::RingBuffer::new(capacity.max(1));
    let dropped = Arc::new(AtomicU64::new(0));
    (
        StatsFeed {
            ring: producer,
            dropped: Arc::clone(&dropped),
        },
        SampleDrain {
            ring: consumer,
            dropped,
        },
    )
}

impl StatsFeed {
    /// Hands `sample` over, or drops and counts it when the ring is full. Wait-free;
    /// allocates nothing.
    #[inline]
    pub fn push(&mut self, sample: LoopSample) {
        if self.ring.push(sample).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

impl SampleDrain {
    /// Pops every sample waiting, oldest first, into `f`; returns how many.
    pub fn drain(&mut self, mut f: impl FnMut(&LoopSample)) -> usize {
        let mut n = 0;
        while let Ok(sample) = self.ring.pop() {
            f(&sample);
            n += 1;
        }
        n
    }

    /// Samples dropped so far because the ring was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(tick: u64) -> LoopSample {
        LoopSample::timing(StepTiming {
            tick,
            ..StepTiming::default()
        })
    }

    #[test]
    fn samples_come_out_in_order_and_a_full_ring_drops_and_counts() {
        let (mut feed, mut drain) = stats_feed(4);
        for k in 0..6 {
            feed.push(sample(k));
        }
        let mut ticks = Vec::new();
        assert_eq!(drain.drain(|s| ticks.push(s.timing.tick)), 4);
        assert_eq!(ticks, [0, 1, 2, 3]);
        assert_eq!(drain.dropped(), 2);
        // Drained, it takes samples again.
        feed.push(sample(9));
        assert_eq!(drain.drain(|_| {}), 1);
        assert_eq!(drain.dropped(), 2);
    }
}
