//! `skyloop cleanup --instance I`: what a loop leaves once all its processes are gone.
//! iceoryx2 reclaims a dead node's resources only when another node of the prefix comes
//! up, and even a clean stop leaves the prefix's one `…global_mgmt` file in /dev/shm; under
//! systemd nothing else would remove them, so each unit runs this as `ExecStopPost=`. The
//! unit that stops last finds no live process and removes the files; the others find a
//! live one and leave everything alone (exit status 0 in both cases).

use crate::args::CleanupArgs;
use crate::output::say;
use anyhow::{Context, Result};
use skyloop_runtime::ports::{instance_files, remove_instance_leftovers};

/// Removes the instance's leftovers and says what it did.
pub fn run(args: &CleanupArgs) -> Result<()> {
    let instance = &args.instance;
    let removed = remove_instance_leftovers(instance)
        .with_context(|| format!("cannot clean up instance `{instance}`"))?;
    let left = instance_files(instance);
    if left.is_empty() {
        say!("cleanup: instance `{instance}`: removed {removed} file(s) from /dev/shm; none left")?;
    } else {
        say!(
            "cleanup: instance `{instance}`: a process of the instance is alive; {} file(s) in /dev/shm left as they are",
            left.len()
        )?;
    }
    Ok(())
}
