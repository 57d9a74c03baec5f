//! What a harness run is asked to do: the plain counterpart of `skyloop bench latency`'s
//! command line (the CLI maps its arguments into it).

use skyloop_recording::MessageEncoding;
use std::path::PathBuf;

/// One harness run.
#[derive(Debug, Clone)]
pub struct HarnessOptions {
    /// Vehicle configuration (RON); `None`: the embedded one.
    pub vehicle_config: Option<PathBuf>,
    /// The program started as the CPU hogs (`PROGRAM bench hog`) and as the IPC floor's
    /// partner (`PROGRAM bench ipc-pong --instance I --cpu C --samples N --period-us P`):
    /// the `skyloop` executable.
    pub helper_exe: PathBuf,
    /// Seconds of the loop run and of the cyclictest baseline.
    pub duration_s: f64,
    /// latency.json, latency.svg, one .hgrm per stage, `run/`.
    pub out: PathBuf,
    /// Loop configuration to start from (RON); `None`: the embedded one.
    pub loop_config: Option<PathBuf>,
    /// Budgets (RON); `None`: the embedded ones.
    pub budgets: Option<PathBuf>,
    /// Instance name of the run.
    pub instance: String,
    /// Scenario the plant runs.
    pub scenario: String,
    /// CPU of the plant (and of cyclictest, and of the floor's ping side).
    pub plant_cpu: usize,
    /// CPU of the observer (and of the floor's pong side).
    pub observer_cpu: usize,
    /// CPU of the controller.
    pub controller_cpu: usize,
    /// SCHED_FIFO priority of the services and the baselines (0: none).
    pub fifo: u8,
    /// Do not lock the services' memory.
    pub no_mlock: bool,
    /// Hybrid release spin, µs; `None`: the loop configuration's.
    pub release_spin_us: Option<u32>,
    /// Paced input's poll window, µs; `None`: the loop configuration's.
    pub poll_window_us: Option<u32>,
    /// Paced input's lead, µs; `None`: the loop configuration's.
    pub poll_lead_us: Option<u32>,
    /// CPU hogs during the whole measurement.
    pub load: u32,
    /// Round trips of the IPC floor.
    pub floor_samples: u64,
    /// Period of the IPC floor's pings, µs.
    pub floor_period_us: u64,
    /// Test hook: the controller delays every `inject_every`-th command this long, µs.
    pub inject_delay_us: Option<u64>,
    /// Test hook (with `inject_delay_us`).
    pub inject_every: u64,
    /// Hot-swap the law every this many ms.
    pub swap_every_ms: Option<u64>,
    /// The laws the swaps alternate through (plugin names or paths).
    pub swap_laws: Vec<String>,
    /// Run the flight recorder beside the loop into this file.
    pub record: Option<PathBuf>,
    /// The recording's message encoding.
    pub record_encoding: MessageEncoding,
    /// Do not run the stall witness.
    pub no_stall_witness: bool,
    /// The stall witness records wake-ups later than this, µs.
    pub stall_trigger_us: u64,
}
