//! `skyloop bridge` as a process: a running loop's telemetry on zenoh, run until SIGINT or
//! SIGTERM. An ordinary process beside the loop: SCHED_OTHER at the lowest priority
//! (nice 19), kept off the plant's CPU ([`crate::off_the_loop`]), reading iceoryx2 only
//! through listener-less polling subscribers ([`Bridge`]), so that it never slows the loop;
//! a slow or absent network drops telemetry. Under systemd it notifies `READY=1` once
//! subscribed, `STATUS=` with what it forwarded and `WATCHDOG=1` while its main thread
//! turns. On a signal it withdraws its liveliness token, closes the session and returns.

use crate::bridge::{Bridge, BridgeConfig};
use crate::error::BridgeError;
use skyloop_runtime::notify::Supervision;
use skyloop_runtime::shutdown::Shutdown;
use std::io::Write;
use std::sync::{Arc, Mutex};

/// Why the bridge process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// An error of the command line found at run time ([`BridgeError::is_usage`]; boxed,
    /// as in every variant: a bridge error is large).
    #[error(transparent)]
    Usage(Box<BridgeError>),
    /// The bridge failed.
    #[error("bridging instance `{instance}` to {prefix}")]
    Failed {
        /// The instance bridged.
        instance: String,
        /// Its key prefix (`skyloop/<host>/<instance>`).
        prefix: String,
        /// What failed.
        #[source]
        source: Box<BridgeError>,
    },
    /// The signal handlers cannot be installed.
    #[error("cannot install the signal handlers")]
    Signals(#[source] std::io::Error),
    /// The systemd supervision (notify socket, watchdog) cannot start.
    #[error(transparent)]
    Supervision(std::io::Error),
}

/// Runs the bridge of `config` until a signal, kept off `plant_cpu`; warnings and the
/// closing line (`skyloop bridge: stopped; forwarded …`) go to `diagnostics`.
pub fn run_until_signal(
    config: BridgeConfig,
    plant_cpu: Option<usize>,
    diagnostics: &mut dyn Write,
) -> Result<(), ServiceError> {
    crate::off_the_loop::keep_off(plant_cpu, diagnostics);
    skyloop_runtime::logging::init("skyloop-bridge");
    let shutdown = Shutdown::install().map_err(ServiceError::Signals)?;
    let bridge = Bridge::start(config.clone()).map_err(|e| failed(&config, e))?;
    let status = Arc::new(Mutex::new(String::from("starting")));
    let supervision = {
        let status = Arc::clone(&status);
        Supervision::start(move || status.lock().map(|s| s.clone()).unwrap_or_default())
            .map_err(ServiceError::Supervision)?
    };
    supervision.ready();
    let info = bridge.info();
    tracing::info!(
        key = %config.keys.prefix(),
        every_ticks = info.rates.every_ticks,
        listen = ?info.listen,
        connect = ?info.connect,
        "bridging"
    );
    let outcome = bridge.run(&shutdown, |c| {
        supervision.heartbeat().beat();
        if let Ok(mut s) = status.lock() {
            *s = format!(
                "forwarded {} stats, {} estimates, {} commands, {:.1} MB; {} law queries",
                c.stats,
                c.estimates,
                c.commands,
                c.payload_bytes as f64 / 1e6,
                c.queries
            );
        }
    });
    supervision.stopping();
    supervision.stop();
    outcome.map_err(|e| failed(&config, e))?;
    let last = status.lock().map(|s| s.clone()).unwrap_or_default();
    let _ = writeln!(diagnostics, "skyloop bridge: stopped; {last}");
    let _ = diagnostics.flush();
    Ok(())
}

/// A failure of the bridge, naming the instance and the key prefix; a usage error stays
/// one.
fn failed(config: &BridgeConfig, e: BridgeError) -> ServiceError {
    if e.is_usage() {
        return ServiceError::Usage(Box::new(e));
    }
    ServiceError::Failed {
        instance: config.keys.instance().to_string(),
        prefix: config.keys.prefix(),
        source: Box::new(e),
    }
}
