//! `skyloop bridge-listen`: the command line onto [`skyloop_bridge::ListenOptions`], run
//! by [`skyloop_bridge::listen()`] (NDJSON on standard output, the closing count on
//! standard error), its errors onto exit statuses.

use crate::bridge_args::BridgeListenArgs;
use crate::output::StdoutError;
use anyhow::Result;
use skyloop_bridge::{Listen, ListenError, ListenOptions};
use std::time::Duration;

/// Runs the listener.
pub fn run(args: &BridgeListenArgs) -> Result<()> {
    let what = match &args.query {
        Some(key) => Listen::Query { key: key.clone() },
        None if args.bridges => Listen::Bridges,
        None => Listen::Subscribe {
            key: args.key.clone(),
            count: args.count,
        },
    };
    let options = ListenOptions {
        connect: args.connect.clone(),
        what,
        timeout: args.timeout_s.map(Duration::from_secs_f64),
    };
    skyloop_bridge::listen(&options, &mut std::io::stdout(), &mut std::io::stderr()).map_err(|e| {
        match e {
            ListenError::Bridge(e) => usage_or(e),
            ListenError::Output(io) => StdoutError::from(io).into(),
            e => e.into(),
        }
    })
}

/// A usage error of the bridge library (a bad key expression) as one; others as they are.
pub(crate) fn usage_or(e: skyloop_bridge::BridgeError) -> anyhow::Error {
    if e.is_usage() {
        crate::exit::UsageError(e.to_string()).into()
    } else {
        e.into()
    }
}
