//! The wire messages of the three-process loop (docs/design.md §1): fixed-size, `#[repr(C)]`,
//! zero-copy over iceoryx2 shared memory, one file per topic. Every type carries an
//! explicit versioned type name, so that processes built from mismatched commits fail at
//! connect time (iceoryx2 reports incompatible types) instead of misreading bytes.
//!
//! Every message starts with a [`MessageHeader`]: the tick, the simulated time and
//! CLOCK_MONOTONIC stamps, so that any subscriber can read latency without extra traffic.

mod command;
mod controller_keyframe;
mod estimate;
mod header;
mod law_control;
mod measurement;
mod observer_keyframe;
mod service_event;
mod service_names;
mod stats;
mod truth;

pub use command::{Command, CommandStatus, LAW_NAME_BYTES};
pub use controller_keyframe::{
    ControllerKeyframe, LawIdentityStatus, LawSlotKind, LawSnapshot, LawStateStatus, SlewSnapshot,
    CONTROLLER_KEYFRAME_FORMAT, KEYFRAME_NOTE_BYTES, LAW_SHA256_HEX_BYTES, LAW_STATE_BYTES,
};
pub use estimate::{Estimate, EstimateStatus};
pub use header::{MessageHeader, StepStamps};
pub use law_control::{
    FixedText, LawOutcome, LawReply, LawRequest, LawRequestKind, TextTooLong, LAW_PARAMS_BYTES,
    LAW_PARAMS_ORIGIN_BYTES, LAW_REPLY_BYTES, LAW_SPEC_BYTES,
};
pub use measurement::{
    Measurement, DEFLECTION0, HEAVE_ACCELERATION, PITCH_RATE, ROLL_RATE, SENSOR_CHANNELS,
};
pub use observer_keyframe::{
    CovarianceCheckKeyframe, CovarianceKeyframe, KalmanKeyframe, KeyframeEstimator,
    ObserverKeyframe, PassThroughKeyframe, OBSERVER_CHANNELS, OBSERVER_FILTER_STATES,
    OBSERVER_KEYFRAME_FORMAT, OBSERVER_TRIANGLE_ENTRIES,
};
pub use service_event::{
    LawTookOverInfo, ServiceEvent, ServiceEventKind, StartedInfo, TakeOverCause, EVENT_LAW_BYTES,
    EVENT_TEXT_BYTES, NO_TICK,
};
pub use service_names::{EventSource, ServiceNames, Topic, DEFAULT_INSTANCE};
pub use stats::{
    LawStats, ObserverHealth, Percentiles, ProcessStats, StageStats, Stats, StatsCounters,
    StatsSource, STAGES,
};
pub use truth::{TickStatus, Truth};
