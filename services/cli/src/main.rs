//! `skyloop`: the command-line entry point. Offline simulation of one scenario (`sim`),
//! reproduction of the paper's experiments (`paper`), benchmarks (`bench`), the law of a
//! running controller (`law swap`, `law status`), live telemetry of the running loops
//! (`list`, `top`, and over zenoh `bridge`, `bridge-listen`), and the flight recorder
//! (`record`, `replay`, `export`, `plot`).
//!
//! Exit status (see [`exit`]): 0 success (or standard output's reader has gone); 1 a run
//! failed (bad configuration, unwritable output, …), with the reason on stderr; 2 the
//! command line was invalid (clap's errors, values out of range, options the subcommand
//! does not use). `bench latency`: 0 every budget passed, 1 a budget failed, 2 the run
//! itself failed. `law swap`: 1 the controller rejected the swap (its reason already on
//! stderr). `replay`: 1 a replayed estimate or command differs from the recorded one, or
//! nothing could be replayed.

mod args;
mod bridge_args;
mod commands;
mod exit;
mod observing;
mod output;
mod progress;
mod ranges;
mod recording_args;
mod telemetry_args;
mod usage;

use std::process::ExitCode;

fn main() -> ExitCode {
    let outcome = usage::parse()
        .map_err(anyhow::Error::from)
        .and_then(|cli| cli.map_or(Ok(()), commands::run));
    exit::status(outcome)
}
