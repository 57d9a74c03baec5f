//! The start-up every service shares: common command-line options, the loop
//! configuration, real-time settings (with the OS's refusals logged as warnings), the
//! shutdown flag and the iceoryx2 node.

use crate::ports::Ipc;
use crate::realtime::{self, RealtimeOutcome, RealtimeSettings};
use crate::shutdown::Shutdown;
use skyloop_shared_types::config::{embedded, LoopConfig, ServiceRealtime};
use std::path::PathBuf;

/// Set by `skyloop run` in its children's environment to its own PID: the service then
/// stops when its supervisor dies.
pub const SUPERVISED_ENV: &str = "SKYLOOP_SUPERVISED";

/// Options every service takes.
#[derive(Debug, Clone, clap::Args)]
pub struct ServiceArgs {
    /// Vehicle configuration (RON). Default: the embedded configs/vehicle-2s1.ron.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Loop configuration (RON). Default: the embedded configs/loop.ron.
    #[arg(long, value_name = "FILE")]
    pub loop_config: Option<PathBuf>,
    /// Sensor configuration (RON). Default: the embedded configs/sensors.ron.
    #[arg(long, value_name = "FILE")]
    pub sensors: Option<PathBuf>,
    /// Observer configuration (RON). Default: the embedded configs/observer.ron.
    #[arg(long, value_name = "FILE")]
    pub observer_config: Option<PathBuf>,
    /// Estimator (ekf, fixed, truth); overrides the observer configuration's.
    #[arg(long, value_name = "KIND")]
    pub observer: Option<skyloop_shared_types::config::ObserverKind>,
    /// Instance name (service namespace); overrides the loop configuration's.
    #[arg(long)]
    pub instance: Option<String>,
    /// Pin the loop to this CPU; overrides the loop configuration.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority 1–99; overrides the loop configuration.
    #[arg(long, value_name = "PRIO")]
    pub fifo: Option<u8>,
}

/// Which service is starting (selects its real-time section).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `skyloop-plant`.
    Plant,
    /// `skyloop-observer`.
    Observer,
    /// `skyloop-controller`.
    Controller,
}

impl Role {
    /// Node and log name.
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "skyloop-plant",
            Role::Observer => "skyloop-observer",
            Role::Controller => "skyloop-controller",
        }
    }
}

/// Errors of service start-up.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The loop configuration is invalid.
    #[error(transparent)]
    Config(#[from] skyloop_shared_types::ConfigError),
    /// The ports could not be set up.
    #[error(transparent)]
    Ports(#[from] crate::ports::PortError),
    /// Signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
}

/// A started service.
pub struct ServiceContext {
    /// The loop configuration (with command-line overrides applied).
    pub loop_config: LoopConfig,
    /// The node.
    pub ipc: Ipc,
    /// Set on SIGINT/SIGTERM.
    pub shutdown: Shutdown,
    /// What the OS granted.
    pub realtime: RealtimeOutcome,
}

impl ServiceContext {
    /// Loads the configuration, applies the real-time settings of `role` to the calling
    /// thread, installs the signal handlers and creates the node.
    pub fn start(role: Role, args: &ServiceArgs) -> Result<Self, StartError> {
        let mut loop_config = embedded::loop_or_file(args.loop_config.as_deref())?;
        if let Some(instance) = &args.instance {
            loop_config.instance = instance.clone();
        }
        let section: &mut ServiceRealtime = match role {
            Role::Plant => &mut loop_config.plant,
            Role::Observer => &mut loop_config.observer,
            Role::Controller => &mut loop_config.controller,
        };
        if args.cpu.is_some() {
            section.cpu = args.cpu;
        }
        if args.fifo.is_some() {
            section.fifo_priority = args.fifo;
        }
        let settings = RealtimeSettings {
            cpu: section.cpu,
            fifo_priority: section.fifo_priority,
            lock_memory: section.lock_memory,
        };
        let shutdown = Shutdown::install().map_err(StartError::Signals)?;
        if std::env::var_os(SUPERVISED_ENV).is_some() {
            // Started by `skyloop run`: if the supervisor dies, even by SIGKILL, stop too
            // (a clean SIGTERM stop), so that no orphan keeps the instance busy.
            if let Err(e) = nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM) {
                tracing::warn!(
                    service = role.name(),
                    "cannot follow the supervisor's death: {e}"
                );
            }
        }
        let realtime = realtime::apply(&settings);
        for w in &realtime.warnings {
            tracing::warn!(service = role.name(), "{w}");
        }
        let ipc = Ipc::new(&loop_config.instance, role.name())?;
        tracing::info!(
            service = role.name(),
            instance = %loop_config.instance,
            cpu = ?realtime.pinned_cpu,
            fifo = ?realtime.fifo_priority,
            mlock = realtime.memory_locked,
            "started"
        );
        Ok(Self {
            loop_config,
            ipc,
            shutdown,
            realtime,
        })
    }
}

/// The end of every service's `main`: logs the error (with its causes) and maps the
/// result to the documented exit status, 0 success and 1 failure.
pub fn exit_status<E: std::fmt::Display>(result: Result<(), E>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            std::process::ExitCode::from(1)
        }
    }
}
