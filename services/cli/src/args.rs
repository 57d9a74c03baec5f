//! The command line, declared with clap's derive API. Every option names its unit, and
//! every numeric option with a range has a value parser from [`crate::ranges`], so that
//! clap refuses a value out of range (exit status 2, naming the option). What clap cannot
//! check here (an option the subcommand or its scenario does not use) is checked in
//! [`crate::usage`].

use crate::ranges::{
    BENCH_OBSERVER_S, BENCH_SIM_S, COUNT, DURATION_S, FIFO_OR_NONE, FREQUENCY_HZ, INJECT_DELAY_US,
    JOBS, LATENCY_DURATION_S, LOAD_HOGS, PERIOD, POLL_WINDOW_US, REFERENCE_SUBSTEPS,
    RELEASE_SPIN_US, SPEED_M_S, STALL_TRIGGER_US, SWAP_EVERY_MS, SWEEP_COUNT,
};
use clap::{Args, Parser, Subcommand};
use skyloop_controller::law_spec::LawSpec;
use skyloop_model::LawKind;
use skyloop_shared_types::config::ObserverKind;
use std::path::PathBuf;

/// Semi-active suspension control of the 2S1 tracked platform: simulator and tools.
#[derive(Debug, Parser)]
#[command(name = "skyloop", version, about, long_about = None)]
pub struct Cli {
    /// Vehicle configuration (RON). Default: the embedded configs/vehicle-2s1.ron. Not
    /// for `show-config`, `cleanup`, `law`, `list` and `top`, which do not read it.
    #[arg(long, global = true, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one scenario with one law (in process).
    Sim(SimArgs),
    /// Reproduce the paper's experiments for its three laws (tables, figures, paper.json),
    /// and the hybrid law beside them in a separate beyond-the-paper part.
    Paper(PaperArgs),
    /// The loop with realistic sensors and an observer, scored against the truth: RMSE of
    /// the law's inputs, NIS, closed-loop metrics (in process, bit for bit the lockstep
    /// loop).
    Estimate(EstimateArgs),
    /// Run the three-process loop (plant, observer, controller) over iceoryx2.
    Run(RunArgs),
    /// The main job: the bump at 12 m/s, passive then skyhook-nonlinear, each for real in
    /// the three-process loop at 1 kHz; comparison, latency summary and a report.
    Demo(DemoArgs),
    /// ISO 8608 campaign: road classes × speeds × laws (× seeds, vehicles, contact
    /// models) on all cores, resumable; campaign.json, campaign.md and figures of each
    /// law against passive, for comfort and road holding.
    Campaign(CampaignArgs),
    /// Benchmarks that print numbers (never pass/fail).
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Ask the controller of a running loop (`skyloop run`) for its control law's status,
    /// or replace the law while the loop runs (`law swap`, `law status`).
    #[command(subcommand)]
    Law(LawCommand),
    /// FMUs for other tools: `fmu export` writes the 2S1 model, or a built-in law, as a
    /// co-simulation FMU (FMI 2.0 or 3.0) for Simulink, Dymola, OpenModelica or FMPy.
    #[command(subcommand)]
    Fmu(FmuCommand),
    /// Remove what a stopped loop left in /dev/shm and in iceoryx2's root directory (the
    /// resources of dead processes, the instance's management file); nothing while a
    /// process of the instance is alive (exit 1, naming it by PID and command line). Run
    /// by the systemd units' `ExecStopPost=`.
    Cleanup(CleanupArgs),
    /// Flight recorder: record every message of a running instance into an MCAP file
    /// (Foxglove, PlotJuggler), with gap records for what it missed.
    Record(crate::recording_args::RecordArgs),
    /// Replay a recording's measurements through the observer and the controller in
    /// process and compare every estimate and command bit for bit (exit 1 at the first
    /// divergence); with `--law`/`--observer`, what another one would have done.
    Replay(crate::recording_args::ReplayArgs),
    /// Export a recording as one CSV per topic.
    Export(crate::recording_args::ExportArgs),
    /// Draw a recording as the simulator's SVG panels.
    Plot(crate::recording_args::PlotArgs),
    /// The loops running on this machine: their instances, the services up (pid, since
    /// when) and, from their stats, rate and misses.
    List(crate::telemetry_args::ListArgs),
    /// Live telemetry of the running loops: a terminal screen of every service's rate,
    /// misses, law, observer health, resources and stage latencies (q quits); `--json`
    /// streams the stats instead, `--once --json` prints them once.
    Top(crate::telemetry_args::TopArgs),
    /// Live telemetry over zenoh: forward a running loop's stats, a decimated stream of
    /// estimates and commands, and its law status (a queryable) to other hosts; an
    /// ordinary process that never slows the loop (keys: `skyloop bridge --help`).
    Bridge(crate::bridge_args::BridgeArgs),
    /// Print what bridges publish (NDJSON), a query's reply, or the bridges alive: the
    /// other end of `skyloop bridge`, for scripts and tests.
    BridgeListen(crate::bridge_args::BridgeListenArgs),
    /// Print an embedded configuration (vehicle, loop, sensors, observer, controller,
    /// budgets, or a scenario by name), or `iceoryx2`: an instance's iceoryx2.toml, with
    /// which the stock `iox2` CLI sees that instance (put it in config/iceoryx2.toml below
    /// iox2's working directory).
    ShowConfig {
        /// `vehicle`, `loop`, `sensors`, `observer`, `controller`, `budgets`, a built-in
        /// scenario name, or `iceoryx2`.
        #[arg(default_value = "vehicle")]
        name: String,
        /// With `iceoryx2`: the instance (default: the embedded loop configuration's).
        #[arg(long)]
        instance: Option<String>,
    },
}

impl Command {
    /// Whether the command line asks for its result as JSON on standard output
    /// (`--json` of `sim`, `estimate`, `run`, `law status`, `list` and `top`).
    pub fn json_stdout(&self) -> bool {
        match self {
            Command::Sim(a) => a.json,
            Command::Estimate(a) => a.json,
            Command::Run(a) => a.json,
            Command::Replay(a) => a.json,
            Command::Law(LawCommand::Status(a)) => a.json,
            Command::List(a) => a.json,
            Command::Top(a) => a.json,
            _ => false,
        }
    }
}

/// The scenario, law and overrides that `sim` and `run` share.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// Built-in scenario name (flat, step-heave, step-pitch, step-roll, bump, sine,
    /// iso8608) or a path to a scenario RON file.
    #[arg(long, default_value = "bump")]
    pub scenario: String,
    /// Control law: passive, skyhook-linear, skyhook-nonlinear or hybrid, or a file: a
    /// law library (`.so`, Rust or C) or a co-simulation FMU (`.fmu`). Default for `sim`
    /// and `estimate`: skyhook-nonlinear. In the loop (`run`) the controller loads the
    /// plugin of that name, or the file; default: the controller configuration's `law`.
    #[arg(long, value_name = "NAME|FILE")]
    pub law: Option<LawSpec>,
    /// Parameter file (RON) of the law: a plugin's parameters (a built-in law then runs
    /// as its plugin, e.g. `(current_a: 0.4)` for passive), or an FMU's renames and
    /// parameter values.
    #[arg(long, value_name = "FILE")]
    pub law_params: Option<PathBuf>,
    /// Vehicle speed, m/s, in (0, 50] (bump and iso8608 scenarios only).
    #[arg(long, value_name = "M_PER_S", allow_negative_numbers = true,
          value_parser = SPEED_M_S.parser())]
    pub speed: Option<f64>,
    /// Simulated duration, s, in (0, 3600] (overrides the scenario's).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true,
          value_parser = DURATION_S.parser())]
    pub duration: Option<f64>,
    /// Sensors and observer.
    #[command(flatten)]
    pub observer: ObserverArgs,
}

/// The law `sim` and `estimate` run without `--law`.
pub const DEFAULT_LAW: LawKind = LawKind::SkyhookNonlinear;

impl ScenarioArgs {
    /// `--law`, else [`DEFAULT_LAW`] (the default of `sim` and `estimate`).
    pub fn law_or_default(&self) -> LawSpec {
        self.law.clone().unwrap_or(LawSpec::Builtin(DEFAULT_LAW))
    }
}

/// Which observer feeds the law, and the configurations of sensors and observer.
#[derive(Debug, Clone, Default, Args)]
pub struct ObserverArgs {
    /// Estimator feeding the law: ekf, fixed or truth (default: the observer
    /// configuration's, ekf).
    #[arg(long, value_name = "KIND")]
    pub observer: Option<ObserverKind>,
    /// Observer configuration (RON). Default: the embedded configs/observer.ron.
    #[arg(long, value_name = "FILE")]
    pub observer_config: Option<PathBuf>,
    /// Sensor configuration (RON). Default: the embedded configs/sensors.ron.
    #[arg(long, value_name = "FILE")]
    pub sensors: Option<PathBuf>,
}

/// `skyloop campaign`.
#[derive(Debug, Args)]
pub struct CampaignArgs {
    /// The campaign (RON, docs/campaign.md). Default: the embedded configs/campaign.ron
    /// (4 classes × 3 speeds × 4 laws × 2 contact models, 20 s each).
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// Directory of the campaign: cells/ (one file per finished drive; a campaign run
    /// again with the same directory computes only what is missing), campaign.json,
    /// campaign.md and the figures.
    #[arg(long, value_name = "DIR", default_value = "skyloop-out/campaign")]
    pub out: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=256))]
    pub jobs: Option<u16>,
    /// No progress bar and no table on standard output (the files are written).
    #[arg(long)]
    pub quiet: bool,
}

/// `skyloop sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// What to simulate.
    #[command(flatten)]
    pub run: ScenarioArgs,
    /// Excitation frequency, Hz, in (0, 100] (sine scenarios only).
    #[arg(long, value_name = "HZ", allow_negative_numbers = true,
          value_parser = FREQUENCY_HZ.parser())]
    pub frequency: Option<f64>,
    /// Random-road seed (iso8608 scenarios only).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write timeseries.csv, summary.json and plot.svg here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the trajectory digest (SHA-256 of every tick's state and applied currents).
    #[arg(long)]
    pub digest: bool,
    /// Replay the command misses of a loop run: read `missed_ticks`, `miss_limit_ticks`
    /// and `safe_current_a` from its run.json and withhold those commands.
    #[arg(long, value_name = "RUN_JSON")]
    pub misses_from: Option<PathBuf>,
    /// Print the summary (summary.json's document) as JSON on standard output, and
    /// nothing else there (the human summary goes to standard error).
    #[arg(long)]
    pub json: bool,
}

/// `skyloop estimate`.
#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// What to run.
    #[command(flatten)]
    pub run: ScenarioArgs,
    /// Sensor noise seed (overrides the sensor configuration's).
    #[arg(long)]
    pub sensor_seed: Option<u64>,
    /// Write estimate.json and estimate.svg here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Print the estimate (estimate.json's document) as JSON on standard output, and
    /// nothing else there (the human summary goes to standard error).
    #[arg(long)]
    pub json: bool,
}

/// `skyloop run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// What to run.
    #[command(flatten)]
    pub run: ScenarioArgs,
    /// Lockstep: simulated clock, as fast as the three processes go.
    #[arg(long)]
    pub lockstep: bool,
    /// Loop configuration (RON). Default: the embedded configs/loop.ron.
    #[arg(long, value_name = "FILE")]
    pub loop_config: Option<PathBuf>,
    /// Instance name (service namespace); default from the loop configuration.
    #[arg(long)]
    pub instance: Option<String>,
    /// Write run.json and the services' summaries here.
    #[arg(long, default_value = "skyloop-out/run", value_name = "DIR")]
    pub out: PathBuf,
    /// Also write every control step's timing to DIR/timing.csv (real time only: not with
    /// `--lockstep`).
    #[arg(long, conflicts_with = "lockstep")]
    pub timing: bool,
    /// Controller configuration (RON): plugin directories, pins, swap rules. Default: the
    /// embedded configs/controller.ron (plugins beside the binaries). `--law` picks the law.
    #[arg(long, value_name = "FILE")]
    pub controller_config: Option<PathBuf>,
    /// Also admit laws from this directory in the controller, for later `skyloop law
    /// swap --law FILE` (repeatable; `--law FILE`'s own directory is admitted anyway).
    #[arg(long = "plugin-dir", value_name = "DIR")]
    pub plugin_dirs: Vec<PathBuf>,
    /// Test hook passed to the controller: delay every `--inject-every`-th command, µs.
    #[arg(long, value_name = "MICROSECONDS", hide = true,
          value_parser = INJECT_DELAY_US.parser::<u64>())]
    pub inject_delay_us: Option<u64>,
    /// Test hook passed to the controller (with `--inject-delay-us`).
    #[arg(long, default_value_t = 1, hide = true, requires = "inject_delay_us",
          value_parser = COUNT.parser::<u64>())]
    pub inject_every: u64,
    /// Largest share of ticks that may miss their command, 0–1 (default: loop.ron's
    /// `max_miss_ratio`, 1 %). A completed run above it writes run.json and exits 1.
    #[arg(long, value_name = "RATIO")]
    pub max_miss_ratio: Option<f64>,
    /// Print run.json's document on standard output, and nothing else there (the human
    /// lines go to standard error).
    #[arg(long)]
    pub json: bool,
    /// Record every message of the run into this MCAP file (`skyloop record` started
    /// with the loop; the plant waits for it before tick 0). Its summary goes into
    /// run.json's `recorder`.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub record_encoding: RecordEncoding,
    /// Replace an existing recording at `--record` (without it, an existing file is
    /// refused before anything starts).
    #[arg(long, requires = "record")]
    pub overwrite: bool,
    /// Rotate `--record` into numbered segments (`drive.mcap` → `drive-0001.mcap`, …),
    /// one every this many seconds of recorded time, cut at the loop's keyframe ticks
    /// (`skyloop record --split-every`).
    #[arg(long, value_name = "SECONDS", requires = "record", value_parser = crate::ranges::RECORD_S.parser())]
    pub record_split_every: Option<f64>,
    /// Rotate `--record` into numbered segments of at most this many megabytes
    /// (`skyloop record --max-size`).
    #[arg(long, value_name = "MB", requires = "record", value_parser = crate::ranges::RECORD_MB.parser())]
    pub record_max_size: Option<f64>,
}

/// `--encoding` beside a `--record FILE` (`skyloop run`, `skyloop bench latency`).
#[derive(Debug, Args)]
pub struct RecordEncoding {
    /// Message encoding of `--record`'s file: `cdr` or `json` (see `skyloop record`;
    /// `scripts/bench-recorder.sh` compares them).
    #[arg(
        long,
        value_name = "cdr|json",
        default_value = "cdr",
        requires = "record"
    )]
    pub encoding: skyloop_recording::MessageEncoding,
}

/// `skyloop demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output directory of the report.
    #[arg(long, default_value = "skyloop-out", value_name = "DIR")]
    pub out: PathBuf,
    /// Loop configuration (RON). Default: the embedded configs/loop.ron.
    #[arg(long, value_name = "FILE")]
    pub loop_config: Option<PathBuf>,
    /// Vehicle speed, m/s, in (0, 50].
    #[arg(long, default_value_t = 12.0, value_name = "M_PER_S", allow_negative_numbers = true,
          value_parser = SPEED_M_S.parser())]
    pub speed: f64,
    /// Instance name (service namespace); default from the loop configuration.
    #[arg(long)]
    pub instance: Option<String>,
    /// Largest share of ticks each run may miss, 0–1 (default: loop.ron's
    /// `max_miss_ratio`). The report is written either way; above it the demo exits 1.
    #[arg(long, value_name = "RATIO")]
    pub max_miss_ratio: Option<f64>,
}

/// `skyloop paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Output directory.
    #[arg(long, default_value = "skyloop-out", value_name = "DIR")]
    pub out: PathBuf,
    /// Worker threads, 1–1024 (default: the available cores).
    #[arg(long, allow_negative_numbers = true, value_parser = JOBS.parser::<usize>())]
    pub jobs: Option<usize>,
    /// Frequencies per transmissibility curve, 2–1000 (default: the sine scenario's sweep
    /// count).
    #[arg(long, allow_negative_numbers = true, value_parser = SWEEP_COUNT.parser::<u32>())]
    pub frequencies: Option<u32>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `skyloop cleanup`. iceoryx2's root directory is `SKYLOOP_IPC_ROOT`'s when it is set,
/// as for the services.
#[derive(Debug, Args)]
pub struct CleanupArgs {
    /// Instance name (service namespace) of the stopped loop.
    #[arg(long)]
    pub instance: String,
}

/// `skyloop fmu …`.
#[derive(Debug, Subcommand)]
pub enum FmuCommand {
    /// Write the vehicle model (road, spring packages, MR dampers, sensors) as a
    /// co-simulation FMU: inputs the four damper currents, parameters `scenario`,
    /// `speed_m_s` and `seed`, outputs the accelerations, state, sensor readings, damper
    /// and ground forces (docs/fmu-export.md). With `--law NAME`, a built-in law instead.
    Export(FmuExportArgs),
}

/// `skyloop fmu export`.
#[derive(Debug, Args)]
pub struct FmuExportArgs {
    /// The FMU to write (replaced whole if it exists).
    #[arg(long, value_name = "FILE.fmu")]
    pub out: PathBuf,
    /// FMI version: 2 (FMI 2.0, the most widely imported) or 3 (FMI 3.0).
    #[arg(long, default_value_t = 2, value_name = "2|3",
          value_parser = clap::value_parser!(u8).range(2..=3))]
    pub fmi: u8,
    /// Export this built-in law (passive, skyhook-linear, skyhook-nonlinear, hybrid)
    /// instead of the vehicle: inputs the 17 positions, 17 rates and `time_s`, outputs
    /// the four commanded currents.
    #[arg(long, value_name = "NAME")]
    pub law: Option<LawKind>,
    /// Sensor configuration (RON) baked into the vehicle FMU. Default: the embedded
    /// configs/sensors.ron.
    #[arg(long, value_name = "FILE")]
    pub sensors: Option<PathBuf>,
}

/// `skyloop law …`: talks to the law manager of a running controller over iceoryx2
/// request-response. Exit status: 0 done (swap accepted, status printed); 1 the swap was
/// rejected (reason on stderr), no controller serves the instance, or it did not answer
/// within the timeout; 2 the command line was invalid.
#[derive(Debug, Subcommand)]
pub enum LawCommand {
    /// Replace the running law: prints `accepted: <law> took over at tick <k>`, or
    /// `rejected: <reason>` on stderr (the running law is then unchanged).
    Swap(LawSwapArgs),
    /// The controller's law status: one `key: value` line per field, or the JSON.
    Status(LawStatusArgs),
}

/// Which loop a `law` command talks to, and how long it waits.
#[derive(Debug, Clone, Args)]
pub struct LawTargetArgs {
    /// Instance name (service namespace) of the running loop; default from the loop
    /// configuration, as for `skyloop run`.
    #[arg(long)]
    pub instance: Option<String>,
    /// Loop configuration (RON) that supplies the default instance (so not with
    /// `--instance`). Default: the embedded configs/loop.ron.
    #[arg(long, value_name = "FILE", conflicts_with = "instance")]
    pub loop_config: Option<PathBuf>,
    /// How long to wait for the controller's reply, ms, at least 1.
    #[arg(long, default_value_t = 5000, value_name = "MILLISECONDS",
          allow_negative_numbers = true, value_parser = PERIOD.parser::<u64>())]
    pub timeout_ms: u64,
}

/// `skyloop law swap`.
#[derive(Debug, Args)]
pub struct LawSwapArgs {
    /// The new law: a plugin name (e.g. `passive`), or a path to a law library (any
    /// value containing '/'; a relative path is taken from the current directory).
    #[arg(long, value_name = "NAME|PATH")]
    pub law: String,
    /// Parameter file (RON) of the new law, sent with the request. Default: the law's
    /// own defaults.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// The loop.
    #[command(flatten)]
    pub target: LawTargetArgs,
}

/// `skyloop law status`.
#[derive(Debug, Args)]
pub struct LawStatusArgs {
    /// Print the controller's status as a JSON document (`schema_version` first) on
    /// standard output instead of `key: value` lines.
    #[arg(long)]
    pub json: bool,
    /// The loop.
    #[command(flatten)]
    pub target: LawTargetArgs,
}

/// `skyloop bench …`.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Simulation speed: simulated seconds per wall second, plant + law on one core.
    Sim(BenchSimArgs),
    /// Integrator accuracy: step settings against a much finer solution of the bump.
    Accuracy(BenchAccuracyArgs),
    /// Observer step cost (p50, p99, max) for the EKF, the fixed gain and the truth.
    Observer(BenchObserverArgs),
    /// Law step cost as the controller pays it (p50, p99, max): native plugins, C laws
    /// and FMUs side by side, in turns, on a closed-loop run's estimates.
    Law(BenchLawArgs),
    /// The latency harness: the real loop pinned, with cyclictest and IPC-floor baselines
    /// and the budgets of configs/budgets.ron (exit 0 pass, 1 a budget failed, 2 the run
    /// failed).
    Latency(Box<LatencyArgs>),
    /// Internal: a CPU hog for `bench latency --load`.
    #[command(hide = true)]
    Hog,
    /// Internal: the partner process of the IPC floor.
    #[command(hide = true)]
    IpcPong {
        /// Instance (iceoryx2 prefix) of the ping-pong.
        #[arg(long)]
        instance: String,
        /// Pin to this CPU.
        #[arg(long)]
        cpu: Option<usize>,
        /// Round trips to answer (after the warm-up), at least 1.
        #[arg(long, value_parser = COUNT.parser::<u64>())]
        samples: u64,
        /// Period of the pings, µs, at least 1.
        #[arg(long, value_parser = PERIOD.parser::<u64>())]
        period_us: u64,
    },
}

/// `skyloop bench latency`.
#[derive(Debug, Args)]
pub struct LatencyArgs {
    /// Seconds of the loop run, and of the cyclictest baseline, in [1, 3600].
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS", allow_negative_numbers = true,
          value_parser = LATENCY_DURATION_S.parser())]
    pub duration: f64,
    /// Output directory: latency.json, latency.svg, one .hgrm per stage, run/.
    #[arg(long, default_value = "skyloop-out/latency", value_name = "DIR")]
    pub out: PathBuf,
    /// Loop configuration to start from (RON). Default: the embedded configs/loop.ron.
    #[arg(long, value_name = "FILE")]
    pub loop_config: Option<PathBuf>,
    /// Budgets (RON). Default: the embedded configs/budgets.ron.
    #[arg(long, value_name = "FILE")]
    pub budgets: Option<PathBuf>,
    /// Instance name of the run.
    #[arg(long, default_value = "skyloop-latency")]
    pub instance: String,
    /// Scenario the plant runs.
    #[arg(long, default_value = "iso8608")]
    pub scenario: String,
    /// CPU of the plant (and of cyclictest, and of the floor's ping side).
    #[arg(long, default_value_t = 0)]
    pub plant_cpu: usize,
    /// CPU of the observer (and of the floor's pong side).
    #[arg(long, default_value_t = 1)]
    pub observer_cpu: usize,
    /// CPU of the controller.
    #[arg(long, default_value_t = 1)]
    pub controller_cpu: usize,
    /// SCHED_FIFO priority of the services and the baselines, 1–99 (0: none).
    #[arg(long, default_value_t = 80, value_name = "PRIO", allow_negative_numbers = true,
          value_parser = FIFO_OR_NONE.parser::<u8>())]
    pub fifo: u8,
    /// Do not lock the services' memory.
    #[arg(long)]
    pub no_mlock: bool,
    /// Hybrid release: spin this long before each tick, µs, 0–500 (0: sleep; default:
    /// the loop configuration's `release_spin_us`).
    #[arg(long, value_name = "MICROSECONDS", allow_negative_numbers = true,
          value_parser = RELEASE_SPIN_US.parser::<u32>())]
    pub release_spin_us: Option<u32>,
    /// Paced input: each receiver polls this long around its input's due time before the
    /// event wait, µs, 0–500 (0: event wait only; default: the loop configuration's
    /// `poll_window_us`).
    #[arg(long, value_name = "MICROSECONDS", allow_negative_numbers = true,
          value_parser = POLL_WINDOW_US.parser::<u32>())]
    pub poll_window_us: Option<u32>,
    /// Paced input: how long before the earliest recent arrival the window opens, µs,
    /// 0–500 and at most the window (default: the loop configuration's `poll_lead_us`).
    #[arg(long, value_name = "MICROSECONDS", allow_negative_numbers = true,
          value_parser = POLL_WINDOW_US.parser::<u32>())]
    pub poll_lead_us: Option<u32>,
    /// CPU hogs to run during the whole measurement, 0–8.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true,
          value_parser = LOAD_HOGS.parser::<u32>())]
    pub load: u32,
    /// Round trips of the IPC floor, at least 1.
    #[arg(long, default_value_t = 10_000, allow_negative_numbers = true,
          value_parser = COUNT.parser::<u64>())]
    pub floor_samples: u64,
    /// Period of the IPC floor's pings, µs, at least 1 (short, so that neither side idles
    /// deeply: the floor of a hop, not of a wake-up from idle).
    #[arg(long, default_value_t = 100, value_name = "MICROSECONDS", allow_negative_numbers = true,
          value_parser = PERIOD.parser::<u64>())]
    pub floor_period_us: u64,
    /// Test hook passed to the controller: delay every `--inject-every`-th command, µs,
    /// 1–1000000.
    #[arg(long, value_name = "MICROSECONDS", allow_negative_numbers = true,
          value_parser = INJECT_DELAY_US.parser::<u64>())]
    pub inject_delay_us: Option<u64>,
    /// Test hook passed to the controller (with `--inject-delay-us`), at least 1.
    #[arg(long, default_value_t = 1, requires = "inject_delay_us", allow_negative_numbers = true,
          value_parser = COUNT.parser::<u64>())]
    pub inject_every: u64,
    /// Hot-swap the control law every N ms while the loop runs, 1–3600000 (default:
    /// never), alternating through `--swap-laws`; latency.json reports the swaps beside
    /// the loop's timing.
    #[arg(long, value_name = "MILLISECONDS", allow_negative_numbers = true,
          value_parser = SWAP_EVERY_MS.parser::<u64>())]
    pub swap_every_ms: Option<u64>,
    /// The laws `--swap-every-ms` alternates through (plugin names or paths).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "skyhook-linear,skyhook-nonlinear",
        value_name = "LAW,LAW",
        requires = "swap_every_ms"
    )]
    pub swap_laws: Vec<String>,
    /// Run the flight recorder beside the loop (`skyloop run --record FILE`): its CPU
    /// share and bytes go into latency.json's `recorder`, so that runs with and without
    /// it compare side by side.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub record_encoding: RecordEncoding,
    /// Do not run the stall witness (a second cyclictest beside the loop, one thread per
    /// loop CPU, that tells which misses fell in a stall of the machine).
    #[arg(long)]
    pub no_stall_witness: bool,
    /// The stall witness records wake-ups later than this (µs).
    #[arg(long, default_value_t = skyloop_latency::stall_witness::DEFAULT_TRIGGER_US,
          value_name = "MICROSECONDS", allow_negative_numbers = true,
          value_parser = STALL_TRIGGER_US.parser::<u64>())]
    pub stall_trigger_us: u64,
}

/// `skyloop bench observer`.
#[derive(Debug, Args)]
pub struct BenchObserverArgs {
    /// Simulated seconds of measurements per scenario, in [1, 600].
    #[arg(long, default_value_t = 20.0, value_name = "SECONDS", allow_negative_numbers = true,
          value_parser = BENCH_OBSERVER_S.parser())]
    pub seconds: f64,
    /// Pin the benchmark thread to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Sensors and observer tuning (every observer kind is measured: not `--observer`).
    #[command(flatten)]
    pub observer: ObserverArgs,
}

/// `skyloop bench law`.
#[derive(Debug, Args)]
pub struct BenchLawArgs {
    /// A law to measure: a plugin name, a law library (.so) or an FMU (.fmu); repeat to
    /// compare (the first is the reference of the ratios). Default: skyhook-nonlinear as
    /// its plugin and exported as FMI 2.0 and FMI 3.0 FMUs, and the passive law as an
    /// FMI 2.0 FMU (what the FMI calls alone cost).
    #[arg(long = "law", value_name = "NAME|FILE")]
    pub laws: Vec<String>,
    /// Simulated seconds of closed-loop estimates (iso8608), in [1, 600].
    #[arg(long, default_value_t = 20.0, value_name = "SECONDS", allow_negative_numbers = true,
          value_parser = BENCH_OBSERVER_S.parser())]
    pub seconds: f64,
    /// Rounds: every law steps over every estimate once per round, in turn.
    #[arg(long, default_value_t = 5, value_parser = COUNT.parser::<u32>())]
    pub rounds: u32,
    /// Pin the benchmark thread to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
}

/// `skyloop bench accuracy`.
#[derive(Debug, Args)]
pub struct BenchAccuracyArgs {
    /// Scenario: `bump` (the default) or `iso8608` (the random road, where the step
    /// control takes several steps per tick), or any other with a vehicle speed.
    #[arg(long, default_value = "bump", value_name = "NAME")]
    pub scenario: String,
    /// Vehicle speed, m/s, in (0, 50].
    #[arg(long, default_value_t = 12.0, value_name = "M_PER_S", allow_negative_numbers = true,
          value_parser = SPEED_M_S.parser())]
    pub speed: f64,
    /// Fixed sub-steps per tick of the reference solution, 1–4096.
    #[arg(long, default_value_t = 256, allow_negative_numbers = true,
          value_parser = REFERENCE_SUBSTEPS.parser::<u32>())]
    pub reference_substeps: u32,
}

/// `skyloop bench sim`.
#[derive(Debug, Args)]
pub struct BenchSimArgs {
    /// Control law.
    #[arg(long, default_value = "skyhook-nonlinear")]
    pub law: LawKind,
    /// Simulated seconds per measured run, in (0, 3600].
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS", allow_negative_numbers = true,
          value_parser = BENCH_SIM_S.parser())]
    pub seconds: f64,
    /// Measured repetitions per scenario (the median is reported), at least 1.
    #[arg(long, default_value_t = 3, allow_negative_numbers = true,
          value_parser = COUNT.parser::<u32>())]
    pub repeats: u32,
    /// Pin the benchmark thread to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
}
