//! `skyloop bridge`: a running loop's telemetry on zenoh. The command line onto a
//! [`BridgeConfig`] (the instance and the plant's CPU from the loop configuration, the
//! tick period from the vehicle's), run by [`skyloop_bridge::run_until_signal`] (the keys
//! are in `skyloop bridge --help` and docs/telemetry.md, "Over zenoh").

use crate::bridge_args::{BridgeArgs, DEFAULT_LISTEN};
use crate::exit::UsageError;
use anyhow::Result;
use skyloop_bridge::{
    BridgeConfig, BridgeError, Endpoint, HostName, InstanceKeys, Network, ServiceError,
};
use skyloop_shared_types::config::embedded;
use std::path::Path;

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
    let config = BridgeConfig {
        keys,
        network,
        rate_hz: args.rate_hz,
        tick_period_s,
    };
    skyloop_bridge::run_until_signal(config, loop_config.plant.cpu, &mut std::io::stderr()).map_err(
        |e| match e {
            ServiceError::Usage(e) => usage(*e),
            e => e.into(),
        },
    )
}

/// A command-line error found at run time (exit status 2).
fn usage(e: BridgeError) -> anyhow::Error {
    UsageError(e.to_string()).into()
}
