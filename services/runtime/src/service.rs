//! The start-up every service shares: common command-line options, the loop
//! configuration, the instance's claim (one process per role, issue 12), a deadline for
//! the whole start-up, real-time settings (with the OS's refusals logged as warnings), the
//! shutdown flag and the iceoryx2 node.

use crate::guard::claim::{self, Claim};
use crate::guard::file_audit;
use crate::guard::ipc_root::IpcRoot;
use crate::guard::startup::StartupDeadline;
use crate::guard::GuardError;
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
    /// Write the service's summary (JSON: counters, outcome) here when it stops, written
    /// atomically; the plant prints it on stdout when this is absent.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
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

    /// The source of the role's event topic
    /// ([`skyloop_shared_types::messages::Topic::Events`]).
    pub fn event_source(self) -> skyloop_shared_types::messages::EventSource {
        use skyloop_shared_types::messages::EventSource;
        match self {
            Role::Plant => EventSource::Plant,
            Role::Observer => EventSource::Observer,
            Role::Controller => EventSource::Controller,
        }
    }

    /// The role's claim ([`crate::guard::claim`]).
    pub fn claim(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Observer => "observer",
            Role::Controller => "controller",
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
    /// The instance cannot be used: its claim is held, or its root or files are unsafe.
    #[error(transparent)]
    Guard(#[from] GuardError),
    /// The start-up deadline's watcher thread could not start.
    #[error("cannot start the start-up deadline: {0}")]
    Deadline(std::io::Error),
    /// Signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
}

/// A started service.
pub struct ServiceContext {
    /// Which service this is.
    pub role: Role,
    /// The loop configuration (with command-line overrides applied).
    pub loop_config: LoopConfig,
    /// The node.
    pub ipc: Ipc,
    /// Set on SIGINT/SIGTERM.
    pub shutdown: Shutdown,
    /// What the OS granted.
    pub realtime: RealtimeOutcome,
    /// The instance's claim for this role, held for the life of the process.
    pub claim: Claim,
    /// The start-up deadline, until [`ServiceContext::startup_finished`].
    deadline: Option<StartupDeadline>,
}

impl ServiceContext {
    /// Loads the configuration, takes the instance's claim for `role` (refused at once,
    /// naming the holder, while another process holds it), arms the start-up deadline,
    /// applies the real-time settings of `role` to the calling thread, installs the signal
    /// handlers and creates the node (after the root's and the instance files' checks).
    /// The service calls [`ServiceContext::startup_finished`] once its ports exist.
    pub fn start(role: Role, args: &ServiceArgs) -> Result<Self, StartError> {
        let mut loop_config = embedded::loop_or_file(args.loop_config.as_deref())?;
        if let Some(instance) = &args.instance {
            loop_config.instance = instance.clone();
        }
        let names = skyloop_shared_types::messages::ServiceNames::new(&loop_config.instance)
            .map_err(crate::ports::PortError::InvalidInstance)?;
        let prefix = names.iceoryx_prefix();
        let root = IpcRoot::from_env()?;
        root.prepare()?;
        let claim = claim::acquire(root.path(), &loop_config.instance, &prefix, role.claim())?;
        let deadline = {
            let root = root.path().to_path_buf();
            StartupDeadline::arm(
                role.name(),
                &loop_config.instance,
                setup_timeout(&loop_config),
                move || file_audit::instance_paths(&root, &prefix),
            )
            .map_err(StartError::Deadline)?
        };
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
        deadline.stage("creating the iceoryx2 node");
        let ipc = Ipc::new_at(&loop_config.instance, role.name(), &root)?;
        deadline.stage("opening the loop's services");
        tracing::info!(
            service = role.name(),
            instance = %loop_config.instance,
            cpu = ?realtime.pinned_cpu,
            fifo = ?realtime.fifo_priority,
            mlock = realtime.memory_locked,
            "started"
        );
        Ok(Self {
            role,
            loop_config,
            ipc,
            shutdown,
            realtime,
            claim,
            deadline: Some(deadline),
        })
    }

    /// Records what the start-up does now, for the message if its deadline passes.
    pub fn startup_stage(&self, what: &str) {
        if let Some(d) = &self.deadline {
            d.stage(what);
        }
    }

    /// The start-up is over (the ports exist): disarms its deadline.
    pub fn startup_finished(&mut self) {
        if let Some(d) = self.deadline.take() {
            d.finish();
        }
    }
}

/// How long a service's start-up may take (loop.ron's `setup_timeout_s`).
fn setup_timeout(loop_config: &LoopConfig) -> std::time::Duration {
    std::time::Duration::from_secs_f64(loop_config.setup_timeout_s)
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
