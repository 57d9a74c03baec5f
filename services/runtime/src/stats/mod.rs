//! The one stats path of a service (issue 15): the loop thread pushes a sample per
//! iteration into a wait-free ring ([`feed`]); the supervision thread drains it once a
//! second into HdrHistograms ([`collector`], [`histograms`]), adds the live counters and
//! the process's resources ([`process`]) and publishes the resulting
//! [`skyloop_shared_types::messages::Stats`] on `<instance>/stats/<service>`
//! ([`publisher`]); systemd's `STATUS=` is made from the same message
//! ([`skyloop_shared_types::telemetry::status_line`]). `skyloop top` and the zenoh bridge
//! read the topic.

pub mod collector;
pub mod feed;
pub mod histograms;
pub mod process;
pub mod publisher;
pub mod reader;

pub use collector::{stages_measured_by, StatsCollector};
pub use feed::{stats_feed, LoopSample, SampleDrain, StatsFeed, FEED_CAPACITY};
pub use publisher::StatsPublisher;
pub use reader::StatsReader;
