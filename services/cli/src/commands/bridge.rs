//! `skyloop bridge`: a running loop's telemetry on zenoh (the library is
//! `skyloop-bridge`; the keys are in `skyloop bridge --help` and README "Live telemetry
//! over zenoh"). An ordinary process beside the loop: SCHED_OTHER at the lowest priority
//! (nice 19), kept off the plant's CPU, reading iceoryx2 only through listener-less
//! polling subscribers, so that it never slows the loop; a slow or absent network drops
//! telemetry. Under systemd it notifies `READY=1` once subscribed, `STATUS=` with what it
//! forwarded and `WATCHDOG=1` while its main thread turns. SIGINT or SIGTERM: it withdraws
//! its liveliness token, closes the session and exits 0.

use crate::bridge_args::{BridgeArgs, DEFAULT_LISTEN};
use crate::exit::UsageError;
use anyhow::{Context, Result};
use skyloop_bridge::{
    Bridge, BridgeConfig, BridgeError, Endpoint, HostName, InstanceKeys, Network,
};
use skyloop_runtime::notify::Supervision;
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::config::embedded;
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Runs the bridge until a signal.
pub fn run(vehicle_config: Option<&Path>, args: &BridgeArgs) -> Result<()> {
    let loop_config = embedded::loop_or_file(args.loop_config.as_deref())?;
    let instance = args.instance.clone().unwrap_or(loop_config.instance);
    let host = match &args.host {
        Some(host) => host.clone(),
        None => HostName::of_this_machine().map_err(usage)?,
    };
    let keys = InstanceKeys::new(host, &instance).map_err(usage)?;
    let tick_period_s = embedded::vehicle_or_file(vehicle_config)?.tick_period_s;
    let network = Network {
        listen: if args.listen.is_empty() && args.connect.is_empty() {
            vec![Endpoint::parse(DEFAULT_LISTEN).expect("the default endpoint parses")]
        } else {
            args.listen.clone()
        },
        connect: args.connect.clone(),
    };
    super::off_the_loop::keep_off(loop_config.plant.cpu);
    skyloop_runtime::logging::init("skyloop-bridge");
    let shutdown = Shutdown::install().context("cannot install the signal handlers")?;
    let config = BridgeConfig {
        keys,
        network,
        rate_hz: args.rate_hz,
        tick_period_s,
    };
    let bridge = Bridge::start(config.clone()).map_err(|e| failed(&config, e))?;
    let status = Arc::new(Mutex::new(String::from("starting")));
    let supervision = {
        let status = Arc::clone(&status);
        Supervision::start(move || status.lock().map(|s| s.clone()).unwrap_or_default())?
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
    crate::output::say_err!("skyloop bridge: stopped; {last}");
    Ok(())
}

/// A command-line error found at run time (exit status 2).
fn usage(e: BridgeError) -> anyhow::Error {
    UsageError(e.to_string()).into()
}

/// A failure of the bridge, naming the instance and the key prefix; a usage error stays
/// one (exit 2).
fn failed(config: &BridgeConfig, e: BridgeError) -> anyhow::Error {
    if e.is_usage() {
        return usage(e);
    }
    anyhow::Error::new(e).context(format!(
        "bridging instance `{}` to {}",
        config.keys.instance(),
        config.keys.prefix()
    ))
}
