//! `skyloop`: the command-line entry point. Offline simulation of one scenario (`sim`),
//! reproduction of the paper's experiments (`paper`), and benchmarks (`bench`).
//!
//! Exit status: 0 success; 1 a run failed (bad configuration, unwritable output, …), with
//! the reason on stderr; 2 the command line was invalid (from clap). `bench latency`: 0
//! every budget passed, 1 a budget failed, 2 the run itself failed.

mod args;
mod commands;
mod observing;
mod output;
mod plot;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = args::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("skyloop: error: {e:#}");
            // The latency harness: 1 a budget failed, 2 the run itself failed.
            match e.downcast_ref::<commands::latency::LatencyOutcome>() {
                Some(commands::latency::LatencyOutcome::RunFailed(_)) => ExitCode::from(2),
                _ => ExitCode::from(1),
            }
        }
    }
}
