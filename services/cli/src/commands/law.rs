//! `skyloop law swap|status`: the operator's handle on the control law of a running
//! controller. The command line onto [`skyloop_runtime::law_control::operator`] (the
//! request checked before anything is sent, the loop's root found as for `skyloop top`,
//! the controller asked), and its answer printed.

use crate::args::{LawStatusArgs, LawSwapArgs, LawTargetArgs};
use crate::output::{print_document, say, say_err, say_raw};
use anyhow::Result;
use skyloop_runtime::law_control::operator::{self, SwapError};
use skyloop_shared_types::config::embedded;
use std::time::Duration;

/// The command has printed its outcome itself (`rejected: …`); exit 1 without more.
#[derive(Debug, thiserror::Error)]
#[error("the request was refused")]
pub struct Reported;

/// `skyloop law swap`.
pub fn swap(args: &LawSwapArgs) -> Result<()> {
    let request = operator::swap_request(&args.law, args.params.as_deref())?;
    let instance = instance(&args.target)?;
    let timeout = Duration::from_millis(args.target.timeout_ms);
    match operator::swap(&instance, &request, timeout, &mut std::io::stderr()) {
        Ok(accepted) => {
            say!(
                "accepted: {} took over at tick {}",
                accepted.text,
                accepted.tick
            )?;
            Ok(())
        }
        Err(SwapError::Rejected(text)) => {
            say_err!("rejected: {text}");
            Err(Reported.into())
        }
        Err(e) => Err(e.into()),
    }
}

/// `skyloop law status`.
pub fn status(args: &LawStatusArgs) -> Result<()> {
    let instance = instance(&args.target)?;
    let timeout = Duration::from_millis(args.target.timeout_ms);
    let status = operator::status(&instance, timeout, &mut std::io::stderr())?;
    if args.json {
        print_document(&status.document)?;
    } else {
        say_raw!(
            "{}",
            operator::status_summary(&status.document, status.tick)
        )?;
    }
    Ok(())
}

/// The instance asked: `--instance`, else the loop configuration's (as `skyloop run`).
fn instance(target: &LawTargetArgs) -> Result<String> {
    match &target.instance {
        Some(instance) => Ok(instance.clone()),
        None => Ok(embedded::loop_or_file(target.loop_config.as_deref())?.instance),
    }
}
