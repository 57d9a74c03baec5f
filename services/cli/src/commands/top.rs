//! `skyloop top`: the command line onto [`skyloop_telemetry_view::TopOptions`], the
//! library's errors onto exit statuses (the library is `skyloop-telemetry-view`).

use crate::telemetry_args::TopArgs;
use anyhow::Result;
use skyloop_telemetry_view::{TelemetryError, TopOptions, TopOutput};
use std::time::Duration;

/// `skyloop top`.
pub fn run(args: &TopArgs) -> Result<()> {
    let options = TopOptions {
        instance: args.instance.clone(),
        interval: Duration::from_millis(args.interval_ms),
        output: match (args.json, args.once) {
            (_, true) => TopOutput::JsonOnce,
            (true, false) => TopOutput::JsonStream,
            (false, false) => TopOutput::Screen,
        },
        zenoh: args.zenoh.clone(),
    };
    skyloop_telemetry_view::top(&options, &mut std::io::stdout(), &mut std::io::stderr())
        .map_err(failure)
}

/// A closed or full standard output as the CLI's [`crate::output::StdoutError`], a
/// usage error of the zenoh side (a bad endpoint) as exit status 2, anything else as it is.
pub fn failure(e: TelemetryError) -> anyhow::Error {
    match e {
        TelemetryError::Output(io) => crate::output::StdoutError::from(io).into(),
        TelemetryError::Remote(e) => super::bridge_listen::usage_or(e),
        e => e.into(),
    }
}
