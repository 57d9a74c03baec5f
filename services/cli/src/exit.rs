//! How `skyloop` ends: the exit status of an outcome and the one error line on stderr.
//!
//! - 0: done; also when standard output's reader has gone (EPIPE, `skyloop … | head`),
//!   quietly, as ripgrep does.
//! - 1: the run failed (bad configuration, unwritable output, standard output full, …),
//!   with `skyloop: error: <reason>` on stderr; `law swap`: the controller rejected the
//!   swap (its `rejected: <reason>` already on stderr).
//! - 2: the command line is invalid (clap's message, printed before anything runs; or a
//!   [`UsageError`] found once the command runs, e.g. a hostname that is no zenoh key
//!   segment: `skyloop: error: <reason>`).
//! - `replay`: 3 when what was replayed is identical but some recorded ticks could not
//!   be replayed ([`crate::commands::replay::ReplayIncomplete`]); 1 a divergence.
//! - `bench latency`: 0 every budget passed, 1 a budget failed, 2 the run itself failed
//!   (including a failure to write standard output, a closed pipe too: it gives no
//!   verdict).

use crate::commands::latency::LatencyOutcome;
use crate::commands::law::Reported;
use crate::output::{say_err, StdoutError};
use std::process::ExitCode;

/// An invalid command line found once the command runs (a default that cannot be used):
/// one line on stderr, exit status 2, like clap's own errors.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// The exit status of `outcome`, after reporting its error on stderr.
pub fn status(outcome: anyhow::Result<()>) -> ExitCode {
    let Err(e) = outcome else {
        return ExitCode::SUCCESS;
    };
    if let Some(latency) = e.downcast_ref::<LatencyOutcome>() {
        say_err!("skyloop: error: {e:#}");
        return match latency {
            LatencyOutcome::BudgetFailed(_) => ExitCode::from(1),
            LatencyOutcome::RunFailed(_) => ExitCode::from(2),
        };
    }
    if e.is::<crate::commands::replay::ReplayIncomplete>() {
        say_err!("skyloop: error: {e:#}");
        return ExitCode::from(3);
    }
    if e.is::<UsageError>() {
        say_err!("skyloop: error: {e:#}");
        return ExitCode::from(2);
    }
    if e.is::<Reported>() {
        return ExitCode::from(1);
    }
    match StdoutError::find(e.as_ref()) {
        Some(StdoutError::Closed) => ExitCode::SUCCESS,
        Some(failed) => {
            say_err!("skyloop: error: {failed}");
            ExitCode::from(1)
        }
        None => {
            say_err!("skyloop: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
