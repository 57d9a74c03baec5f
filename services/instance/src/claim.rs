//! Taking the instance before a run: the IPC root and the instance's files are checked,
//! the supervisor's `run` claim is taken, and every service role must be free (each
//! service then takes its own). At the end, what dead processes left is reclaimed.

use crate::InstanceError;
use skyloop_runtime::guard::ipc_root::IpcRoot;
use skyloop_runtime::guard::{claim, file_audit, GuardError};
use skyloop_runtime::ports::remove_instance_leftovers;
use skyloop_shared_types::messages::ServiceNames;

/// Takes the instance for a run; released when the claim is dropped.
pub(crate) fn claim_instance(instance: &str) -> Result<claim::Claim, InstanceError> {
    let prefix = ServiceNames::new(instance)
        .map_err(InstanceError::InstanceName)?
        .iceoryx_prefix();
    let root = IpcRoot::from_env()?;
    root.prepare()?;
    let held = claim::acquire(root.path(), instance, &prefix, "run")?;
    for role in ["plant", "observer", "controller"] {
        if let Some(holder) = claim::holder(root.path(), &prefix, role)? {
            return Err(GuardError::Claimed {
                instance: instance.to_string(),
                role: role.to_string(),
                holder: Some(holder),
                lock: claim::lock_path(root.path(), &prefix, role),
            }
            .into());
        }
    }
    file_audit::audit(instance, root.path(), &prefix)?;
    Ok(held)
}

/// Reclaims what dead processes of the instance left and, once none is alive, the
/// instance's last shared-memory file; a failure is a warning.
pub(crate) fn reclaim_dead_nodes(instance: &str) {
    if let Err(e) = remove_instance_leftovers(instance) {
        crate::warning::warn(format_args!(
            "skyloop: warning: cannot clean up instance `{instance}`: {e}"
        ));
    }
}
