//! The header every message starts with.

use iceoryx2::prelude::ZeroCopySend;

/// Tick, simulated time and CLOCK_MONOTONIC stamps of one message.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::MessageHeader::v1")]
pub struct MessageHeader {
    /// Tick number k the message belongs to.
    pub tick: u64,
    /// Simulated time t_k = k·T, ns.
    pub sim_time_ns: u64,
    /// Scheduled release of tick k on CLOCK_MONOTONIC, ns (0 in lockstep), carried
    /// forward unchanged by every message of tick k.
    pub release_ns: u64,
    /// CLOCK_MONOTONIC when the producer's input for this message arrived (the plant: its
    /// actual wake-up for tick k), ns.
    pub input_arrival_ns: u64,
    /// CLOCK_MONOTONIC just before the message was published, ns.
    pub publish_ns: u64,
}

impl MessageHeader {
    /// The header of a message produced from `input` (same tick, times carried forward).
    pub fn following(input: &MessageHeader, input_arrival_ns: u64) -> Self {
        Self {
            tick: input.tick,
            sim_time_ns: input.sim_time_ns,
            release_ns: input.release_ns,
            input_arrival_ns,
            publish_ns: 0,
        }
    }
}
