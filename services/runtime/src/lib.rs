//! What every skyloop service shares: iceoryx2 node and ports with an explicit
//! configuration ([`ports`]), the absolute-time tick on CLOCK_MONOTONIC ([`clock`]), the
//! optional real-time settings ([`realtime`]), clean shutdown on SIGINT/SIGTERM
//! ([`shutdown`]) and logging setup ([`logging`]).

pub mod alloc_count;
pub mod clock;
pub mod law_control;
pub mod logging;
pub mod notify;
pub mod ports;
pub mod realtime;
pub mod service;
pub mod shutdown;
