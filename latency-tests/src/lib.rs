//! The latency harness's library: per-stage latency histograms, budgets, the baselines
//! measured in the same invocation (cyclictest, an iceoryx2 ping-pong floor), the stall
//! witness that tells the machine's misses from the loop's, and the harness run itself
//! with its report ([`harness`]: the loop run as an instance of `skyloop_instance`).
//! `skyloop bench latency` (services/cli/src/commands/latency.rs) maps its command line
//! into [`harness::HarnessOptions`] and draws the figure; the `skyloop-latency` binary only
//! re-runs that command beside it with the same arguments.
//! Its logic is tested here without a wall-clock bound. [`console`] is the panic-free
//! standard output both binaries share.

pub mod budgets;
pub mod console;
pub mod cyclictest;
pub mod harness;
pub use skyloop_runtime::stats::histograms;
pub mod ipc_floor;
pub mod stages;
pub mod stall_witness;
