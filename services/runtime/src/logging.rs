//! Logging through `tracing` to stderr (the journal under systemd). `RUST_LOG` filters;
//! the default is `info`. Never called from inside a real-time loop body.

/// Installs the stderr subscriber once; later calls are ignored.
pub fn init(service: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .try_init();
    tracing::debug!(service, "logging ready");
}
