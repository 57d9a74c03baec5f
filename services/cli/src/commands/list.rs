//! `skyloop list`: the command line onto [`skyloop_telemetry_view::ListOptions`] (the
//! library is `skyloop-telemetry-view`).

use crate::telemetry_args::ListArgs;
use anyhow::Result;
use skyloop_telemetry_view::ListOptions;

/// `skyloop list`.
pub fn run(args: &ListArgs) -> Result<()> {
    let options = ListOptions { json: args.json };
    skyloop_telemetry_view::list(options, &mut std::io::stdout(), &mut std::io::stderr())
        .map_err(super::top::failure)
}
