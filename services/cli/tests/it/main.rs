//! The CLI's integration tests, one test binary: they run the `skyloop` binary and the
//! service binaries cargo built beside it (build the workspace first, see
//! scripts/test.sh). Each module was a test file of its own; [`common`] is what they
//! share. Their instances, directories and temporary files carry the module's prefix (or
//! the test's name) and the PID, so the modules' tests run side by side; the modules
//! that run whole real-time loops still take their own lock, one loop of theirs at a
//! time ([`recording`], [`telemetry_bridge`], [`systemd_deploy`]), and the harness runs
//! as many tests at once as it has threads (`-- --test-threads=2` on 2 cores).

mod common;

mod cleanup;
mod cli;
mod guard_cli;
mod guard_instance;
mod guard_laws;
mod guard_limits;
mod guard_results;
mod iox2_cli;
mod latency_harness;
mod law_cli;
mod laws;
mod outputs;
mod recording;
mod run_story;
mod service_events;
mod systemd_deploy;
mod telemetry_bridge;
mod telemetry_top;
mod three_process_loop;
