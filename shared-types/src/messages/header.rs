//! The header every message starts with.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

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

/// The CLOCK_MONOTONIC stamps of one control step, carried forward from message to message
/// (Estimate{k} from Measurement{k}, Command{k} from Estimate{k}) so that the plant, when
/// Command{k} arrives, holds the whole step's timing without any extra traffic. 0: not
/// stamped (lockstep release, or a producer that does not stamp).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("skyloop::StepStamps::v1")]
pub struct StepStamps {
    /// Scheduled release t_k.
    pub release_ns: u64,
    /// The plant's actual wake for tick k.
    pub plant_wake_ns: u64,
    /// Measurement{k} published.
    pub measurement_publish_ns: u64,
    /// The observer took Measurement{k}.
    pub observer_input_ns: u64,
    /// Estimate{k} published.
    pub estimate_publish_ns: u64,
    /// The controller took Estimate{k}.
    pub controller_input_ns: u64,
    /// Command{k} published.
    pub command_publish_ns: u64,
}

impl StepStamps {
    /// The stamps the plant's Measurement{k} header holds.
    pub fn of_measurement(h: &MessageHeader) -> Self {
        Self {
            release_ns: h.release_ns,
            plant_wake_ns: h.input_arrival_ns,
            measurement_publish_ns: h.publish_ns,
            ..Self::default()
        }
    }
}
