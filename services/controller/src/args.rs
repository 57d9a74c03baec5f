//! The controller binary's command line, in the library so that `main` stays glue: the
//! law to start with and its parameters, and the test hooks.

use crate::InjectedDelay;
use skyloop_runtime::service::ServiceArgs;
use skyloop_shared_types::config::ControllerConfig;
use std::path::{Path, PathBuf};

/// skyloop controller (control-law plugin + inverse damper model, hot-swappable).
#[derive(Debug, clap::Parser)]
#[command(name = "skyloop-controller", version)]
pub struct ControllerArgs {
    /// Options every service takes.
    #[command(flatten)]
    pub service: ServiceArgs,
    /// Controller configuration (RON): law, plugin directories, pins, swap rules.
    /// Default: the embedded configs/controller.ron.
    #[arg(long, value_name = "FILE")]
    pub controller_config: Option<PathBuf>,
    /// Control law to start with: a plugin name (passive, skyhook-linear,
    /// skyhook-nonlinear, hybrid, …) or a plugin path; overrides the configuration's.
    #[arg(long, value_name = "NAME|PATH")]
    pub law: Option<String>,
    /// Parameter file (RON) of that law; overrides the configuration's `params`.
    #[arg(long, value_name = "FILE")]
    pub law_params: Option<PathBuf>,
    /// Also admit laws (plugins, FMUs) from this absolute directory, after the
    /// configuration's `plugin_dirs` (repeatable). `skyloop run --law PATH` passes the
    /// law's own directory here.
    #[arg(long = "plugin-dir", value_name = "DIR")]
    pub plugin_dirs: Vec<PathBuf>,
    /// Test hook (off by default): delay every `--inject-every`-th command by this many
    /// µs, to prove that late commands are detected and counted.
    #[arg(long, value_name = "MICROSECONDS", hide = true)]
    pub inject_delay_us: Option<u64>,
    /// Test hook: which commands `--inject-delay-us` delays (every N-th).
    #[arg(long, default_value_t = 1, hide = true)]
    pub inject_every: u64,
}

/// The law's parameter file cannot be read.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot read the law's parameter file: {io_error}", path.display())]
pub struct ParamsError {
    /// The file.
    pub path: PathBuf,
    /// The OS error.
    pub io_error: std::io::Error,
}

impl ControllerArgs {
    /// The initial law's parameters: `--law-params`, else the configuration's `params`
    /// (relative to the configuration file), else the law's defaults (empty text).
    pub fn initial_params(
        &self,
        config: &ControllerConfig,
    ) -> Result<(String, String), ParamsError> {
        let path = match (&self.law_params, &config.params) {
            (Some(p), _) => p.clone(),
            (None, Some(p)) => relative_to_config(self.controller_config.as_deref(), p),
            (None, None) => return Ok((String::new(), String::new())),
        };
        let text = std::fs::read_to_string(&path).map_err(|io_error| ParamsError {
            path: path.clone(),
            io_error,
        })?;
        Ok((text, path.display().to_string()))
    }

    /// The delay `--inject-delay-us` asks for (a test hook), if any.
    pub fn injected_delay(&self) -> Option<InjectedDelay> {
        self.inject_delay_us.map(|delay_us| InjectedDelay {
            delay_us,
            every: self.inject_every,
        })
    }
}

/// `params` relative to the directory of `config_file` (absolute paths stay).
fn relative_to_config(config_file: Option<&Path>, params: &Path) -> PathBuf {
    match config_file.and_then(Path::parent) {
        Some(dir) if params.is_relative() => dir.join(params),
        _ => params.to_path_buf(),
    }
}
