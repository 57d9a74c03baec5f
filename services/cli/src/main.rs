//! `skyloop`: the command-line entry point. Offline simulation of one scenario (`sim`),
//! reproduction of the paper's experiments (`paper`), benchmarks (`bench`), and the law
//! of a running controller (`law swap`, `law status`).
//!
//! Exit status: 0 success; 1 a run failed (bad configuration, unwritable output, …), with
//! the reason on stderr; 2 the command line was invalid (from clap). `bench latency`: 0
//! every budget passed, 1 a budget failed, 2 the run itself failed. `law swap`: 1 the
//! controller rejected the swap (its reason already on stderr).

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
        // Already reported in the command's own words (`rejected: …`).
        Err(e) if e.is::<commands::law::Reported>() => ExitCode::from(1),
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
