//! `skyloop-latency`: the latency harness under its own name. It is `skyloop bench
//! latency` (services/cli/src/commands/latency.rs), which it runs from the same directory
//! with the same arguments and exit status, so that there is one implementation. The
//! child writes standard output itself (panic-free, see `skyloop_latency::console`); this
//! binary writes only its own errors, to standard error, without panicking either.

use skyloop_latency::say_err;
use std::process::{Command, ExitCode};

fn main() -> ExitCode {
    let skyloop = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join("skyloop")))
        .filter(|p| p.is_file());
    let Some(skyloop) = skyloop else {
        say_err!(
            "skyloop-latency: error: the `skyloop` binary is not beside this one (build the workspace: cargo build --release)"
        );
        return ExitCode::from(2);
    };
    match Command::new(&skyloop)
        .args(["bench", "latency"])
        .args(std::env::args_os().skip(1))
        .status()
    {
        Ok(status) => ExitCode::from(status.code().map_or(2, |c| c.clamp(0, 255) as u8)),
        Err(e) => {
            say_err!(
                "skyloop-latency: error: cannot run {}: {e}",
                skyloop.display()
            );
            ExitCode::from(2)
        }
    }
}
