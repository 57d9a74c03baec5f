//! `skyloop cleanup --instance I`: what a loop leaves once all its processes are gone.
//! iceoryx2 reclaims a dead node's resources only when another node of the prefix comes
//! up, and even a clean stop leaves the prefix's one `…global_mgmt` file in /dev/shm; under
//! systemd nothing else would remove them, so each unit runs this as `ExecStopPost=`. The
//! unit that stops last finds no live process and removes the files; the others find a
//! live one (or a claim held) and leave everything alone (exit status 0 in both cases).
//! Files under the instance's names that belong to another user are named, not removed.

use crate::args::CleanupArgs;
use crate::output::say;
use anyhow::{Context, Result};
use skyloop_runtime::ports::{clean_instance, instance_files};

/// Removes the instance's leftovers and says what it did.
pub fn run(args: &CleanupArgs) -> Result<()> {
    let instance = &args.instance;
    let done = clean_instance(instance)
        .with_context(|| format!("cannot clean up instance `{instance}`"))?;
    let left = instance_files(instance);
    match &done.busy {
        Some(why) => say!(
            "cleanup: instance `{instance}` is in use ({why}); {} file(s) in /dev/shm left as they are",
            left.len()
        )?,
        None => say!(
            "cleanup: instance `{instance}`: removed {} file(s); {} left in /dev/shm",
            done.removed,
            left.len()
        )?,
    }
    for path in &done.foreign {
        say!(
            "cleanup: left {}: it belongs to another user (remove it as that user or root)",
            path.display()
        )?;
    }
    Ok(())
}
