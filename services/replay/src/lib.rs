//! Replays skyloop flight recordings: the observer and the controller in process on the
//! recorded measurements, with the recorded law swaps at their ticks and the recorded
//! timing faults re-enacted, every replayed Estimate and Command compared bit for bit
//! with the recorded one ([`replay`]); or what another law or observer would have done
//! on the same measurements, written beside the recorded channels ([`whatif`]).
//!
//! A recording is one file, the segments of a rotated one, or the directory holding them
//! ([`Series`]). It is read twice, as a stream each time: the first pass plans
//! ([`ReplayPlan`]: where a replay can start — tick 0 or a keyframe — and what it cannot
//! cross), the second replays the planned spans ([`drive`]). Memory is bounded by a
//! window of ticks and by the number of holes in the recording, not by its length.
//!
//! The plant's side — which commands it missed, held or replaced by the safe current —
//! is in the recorded Measurements themselves (the currents they carry), so it needs no
//! replaying.

pub mod compare;
pub mod drive;
pub mod engine;
pub mod error;
pub mod plan;
pub mod report;
mod report_text;
pub mod setup;
pub mod source;
pub mod span_replayers;
pub mod tick_ranges;
pub mod whatif;

pub use engine::{LawSpec, ReplaySetup, Replayer};
pub use error::ReplayError;
pub use plan::{ReplayPlan, Span, SpanStart, Uncovered};
pub use report::{replay, Divergence, ReplayReport, SpanReport, TickRange};
pub use source::Series;
pub use span_replayers::SpanReplayers;
