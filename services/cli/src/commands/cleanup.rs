//! `skyloop cleanup --instance I`: what a loop leaves once all its processes are gone.
//! iceoryx2 reclaims a dead node's resources only when another node of the prefix comes
//! up, and even a clean stop leaves the prefix's one `…global_mgmt` file in /dev/shm; under
//! systemd nothing else would remove them, so each unit runs this as `ExecStopPost=`. The
//! unit that stops last finds no live process and removes the files; the others find a
//! live one (or a claim held), leave everything alone and exit 1 naming the processes —
//! PID and command line of the claim's holder or of each live iceoryx2 node's process
//! (the units run it as `ExecStopPost=-…`, so that exit does not fail the stop).
//! Files under the instance's names that belong to another user are named, not removed.

use crate::args::CleanupArgs;
use crate::output::say;
use anyhow::{bail, Context, Result};
use skyloop_runtime::ports::{clean_instance, instance_files};

/// Removes the instance's leftovers and says what it did; an error naming who uses the
/// instance when it is in use.
pub fn run(args: &CleanupArgs) -> Result<()> {
    let instance = &args.instance;
    let done = clean_instance(instance)
        .with_context(|| format!("cannot clean up instance `{instance}`"))?;
    let left = instance_files(instance);
    if let Some(why) = &done.busy {
        bail!(
            "cannot clean up instance `{instance}`: it is in use ({why}); {} file(s) in /dev/shm left as they are",
            left.len()
        );
    }
    say!(
        "cleanup: instance `{instance}`: removed {} file(s); {} left in /dev/shm",
        done.removed,
        left.len()
    )?;
    for path in &done.foreign {
        say!(
            "cleanup: left {}: it belongs to another user (remove it as that user or root)",
            path.display()
        )?;
    }
    Ok(())
}
