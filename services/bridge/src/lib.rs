//! The zenoh side of skyloop (issue 15): everything that speaks zenoh lives in this crate,
//! so that only it (and the `skyloop` CLI through it) compiles zenoh, and the services of
//! the loop never link a network stack.
//!
//! - [`Bridge`]: a non-real-time process beside one loop instance that reads iceoryx2 only
//!   through listener-less polling subscribers and forwards, as JSON, every service's
//!   stats (1 Hz), a decimated stream of estimates and commands, and answers the
//!   law-status query; see [`keys`] for the key expressions and [`payload`] for the JSON.
//! - [`RemoteStats`]: the reading side on another host: every bridge's stats, by host
//!   (what `skyloop top --zenoh` shows).
//! - [`RemoteListener`]: any key expression's samples and a query's replies, for scripts
//!   and tests; [`listen()`] prints them (`skyloop bridge-listen`).
//! - [`service::run_until_signal`]: the bridge as a process beside the loop (`skyloop
//!   bridge`): kept off the plant's CPU ([`off_the_loop`]), supervised by systemd.
//!
//! A slow or absent network never blocks a reader: every publication uses zenoh's
//! congestion control `Drop`, and the loop never waits for the bridge.

pub mod bridge;
pub mod counters;
pub mod decimate;
pub mod endpoint;
pub mod error;
pub mod forward;
pub mod keys;
pub mod law_status;
pub mod listen;
pub mod off_the_loop;
pub mod payload;
pub mod remote;
pub mod service;
pub mod session;

pub use bridge::{Bridge, BridgeConfig};
pub use counters::{BridgeCounters, CountersSnapshot};
pub use decimate::Decimation;
pub use endpoint::{Endpoint, SUPPORTED_PROTOCOLS};
pub use error::BridgeError;
pub use keys::{HostName, InstanceKeys};
pub use listen::{listen, Listen, ListenError, ListenOptions};
pub use remote::{RemoteListener, RemoteReply, RemoteSample, RemoteStats};
pub use service::{run_until_signal, ServiceError};
pub use session::Network;
