//! Logging through `tracing` to stderr (the journal under systemd). `RUST_LOG` filters;
//! the default is `info`. Colours only when stderr is a terminal (the journal and log
//! files get plain text). Never called from inside a real-time loop body.

use std::io::IsTerminal;

/// Installs the stderr subscriber once; later calls are ignored.
pub fn init(service: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .try_init();
    tracing::debug!(service, "logging ready");
}
