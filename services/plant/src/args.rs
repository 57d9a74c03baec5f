//! The plant binary's command line, in the library so that `main` stays glue and the
//! loop's set-up ([`crate::setup`]) reads the same options tests can build.

use skyloop_runtime::service::ServiceArgs;
use std::path::PathBuf;

/// skyloop plant (vehicle, road, sensors, MR dampers); owns the 1 kHz tick.
#[derive(Debug, clap::Parser)]
#[command(name = "skyloop-plant", version)]
pub struct PlantArgs {
    /// Options every service takes.
    #[command(flatten)]
    pub service: ServiceArgs,
    /// Built-in scenario name or path to a scenario RON file.
    #[arg(long, default_value = "bump")]
    pub scenario: String,
    /// Vehicle speed, m/s (bump and iso8608 scenarios).
    #[arg(long, value_name = "M_PER_S")]
    pub speed: Option<f64>,
    /// Simulated duration, s (overrides the scenario's).
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Run until SIGTERM/SIGINT instead of for the scenario's duration (a service under
    /// systemd). The road is the scenario's, continued past its duration: `sine` and
    /// `flat` go on for ever, a bump or step passes once, the `iso8608` profile covers the
    /// scenario's duration and then stays level. Memory stays flat: no per-tick records
    /// are kept (the summary has the counters, digest and metrics but no latency
    /// percentiles or missed-tick list; no --timing).
    #[arg(long, conflicts_with_all = ["duration", "timing"])]
    pub forever: bool,
    /// Lockstep: no sleeping; wait for Command{k} before tick k+1.
    #[arg(long)]
    pub lockstep: bool,
    /// Write every control step's timing here (CSV, real time only; see
    /// skyloop_shared_types::timing).
    #[arg(long, value_name = "FILE")]
    pub timing: Option<PathBuf>,
    /// Largest share of ticks that may miss their command, 0–1; overrides loop.ron's
    /// `max_miss_ratio`. A completed run above it writes its summary and exits 1.
    #[arg(long, value_name = "RATIO")]
    pub max_miss_ratio: Option<f64>,
    /// Before tick 0, wait until this many processes read the measurements: 1, the
    /// observer; `skyloop run --record` asks for 2, so that the flight recorder sees the
    /// run from its first tick.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=8))]
    pub readers: u16,
}

impl PlantArgs {
    /// `lockstep` or `real-time`, as the summary's `clock` says.
    pub fn clock(&self) -> &'static str {
        if self.lockstep {
            "lockstep"
        } else {
            "real-time"
        }
    }
}
