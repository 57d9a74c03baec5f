//! What one run of an instance is asked to do: the plain counterpart of `skyloop run`'s
//! command line (the CLI maps its arguments into it), so that the CLI, the latency
//! harness and the demo start an instance the same way.

use skyloop_controller::law_spec::LawSpec;
use skyloop_recording::MessageEncoding;
use skyloop_shared_types::config::ObserverKind;
use std::path::PathBuf;

/// One run of the three services.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Vehicle configuration (RON); `None`: the embedded one.
    pub vehicle_config: Option<PathBuf>,
    /// Built-in scenario name or a scenario RON file.
    pub scenario: String,
    /// The controller's law; `None`: the controller configuration's.
    pub law: Option<LawSpec>,
    /// The law's parameter file (RON).
    pub law_params: Option<PathBuf>,
    /// Speed override, m/s.
    pub speed_m_s: Option<f64>,
    /// Duration override, s.
    pub duration_s: Option<f64>,
    /// Sensors and observer.
    pub observer: ObserverOptions,
    /// Simulated clock, as fast as the three processes go.
    pub lockstep: bool,
    /// Loop configuration (RON); `None`: the embedded one.
    pub loop_config: Option<PathBuf>,
    /// Instance name; `None`: the loop configuration's.
    pub instance: Option<String>,
    /// Where run.json and the services' summaries go.
    pub out: PathBuf,
    /// Also write every control step's timing to `out/timing.csv`.
    pub timing: bool,
    /// Controller configuration (RON); `None`: the embedded one.
    pub controller_config: Option<PathBuf>,
    /// More directories the controller admits laws from.
    pub plugin_dirs: Vec<PathBuf>,
    /// Test hook: the controller delays every `inject_every`-th command this long, µs.
    pub inject_delay_us: Option<u64>,
    /// Test hook (with `inject_delay_us`).
    pub inject_every: u64,
    /// Largest share of ticks that may miss; `None`: the loop configuration's.
    pub max_miss_ratio: Option<f64>,
    /// Run the flight recorder beside the loop.
    pub record: Option<RecordOptions>,
}

impl RunOptions {
    /// A run of `scenario` into `out` with every other option at its default (the
    /// embedded configurations, the controller's law, no recorder).
    pub fn new(scenario: impl Into<String>, out: impl Into<PathBuf>) -> Self {
        Self {
            vehicle_config: None,
            scenario: scenario.into(),
            law: None,
            law_params: None,
            speed_m_s: None,
            duration_s: None,
            observer: ObserverOptions::default(),
            lockstep: false,
            loop_config: None,
            instance: None,
            out: out.into(),
            timing: false,
            controller_config: None,
            plugin_dirs: Vec::new(),
            inject_delay_us: None,
            inject_every: 1,
            max_miss_ratio: None,
            record: None,
        }
    }

    /// `out/run.json`.
    pub fn run_json_path(&self) -> PathBuf {
        self.out.join("run.json")
    }
}

/// Which observer feeds the law, and the files of sensors and observer.
#[derive(Debug, Clone, Default)]
pub struct ObserverOptions {
    /// Estimator kind; `None`: the observer configuration's.
    pub kind: Option<ObserverKind>,
    /// Observer configuration (RON).
    pub observer_config: Option<PathBuf>,
    /// Sensor configuration (RON).
    pub sensors: Option<PathBuf>,
}

/// The flight recorder started with the loop (`skyloop run --record FILE`).
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The MCAP file.
    pub file: PathBuf,
    /// Its message encoding.
    pub encoding: MessageEncoding,
    /// Replace an existing recording.
    pub overwrite: bool,
    /// Rotate into segments of this many seconds of recorded time.
    pub split_every_s: Option<f64>,
    /// Rotate into segments of at most this many megabytes.
    pub max_size_mb: Option<f64>,
}
