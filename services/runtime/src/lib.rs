//! What every skyloop service shares: iceoryx2 node and ports with an explicit
//! configuration ([`ports`]), the absolute-time tick on CLOCK_MONOTONIC ([`clock`]), the
//! optional real-time settings ([`realtime`]), clean shutdown on SIGINT/SIGTERM
//! ([`shutdown`]), logging setup ([`logging`]), the writer of a service's event topic
//! ([`events`]), the producers' keyframe services ([`keyframes`]), what the observer and
//! the controller, which serve one input topic each, share ([`input_loop`]), the guards
//! that keep an instance to itself ([`guard`]: the IPC root's StrictModes check, the
//! audit of the instance's files, one process per role, a start-up deadline) and result
//! files written atomically ([`results`]); the instance's configuration as a file for the
//! stock `iox2` CLI ([`iox2_config`]).

pub mod clock;
pub mod controller_keyframes;
pub mod events;
pub mod guard;
pub mod input_loop;
pub mod iox2_config;
pub mod keyframes;
pub mod law_control;
pub mod live;
pub mod logging;
pub mod notify;
pub mod pacing;
pub mod ports;
pub mod realtime;
pub mod results;
pub mod service;
pub mod shutdown;
pub mod skeleton;
pub mod stats;
pub mod transfer;
