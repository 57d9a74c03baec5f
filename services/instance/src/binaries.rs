//! Where the service binaries a run starts are found: `SKYLOOP_BIN_DIR`, else beside the
//! running executable (the workspace's binaries are built into one directory).

use crate::InstanceError;
use std::path::{Path, PathBuf};

/// The service binaries, in the order they start.
pub const SERVICES: [&str; 3] = ["skyloop-observer", "skyloop-controller", "skyloop-plant"];

/// The path of the binary `name`: `SKYLOOP_BIN_DIR`, else beside this executable.
pub fn service_binary(name: &str) -> Result<PathBuf, InstanceError> {
    let dir = match std::env::var_os("SKYLOOP_BIN_DIR") {
        Some(d) => PathBuf::from(d),
        None => std::env::current_exe()
            .map_err(InstanceError::OwnPath)?
            .parent()
            .map(Path::to_path_buf)
            .ok_or(InstanceError::OwnDirectory)?,
    };
    let path = dir.join(name);
    if !path.is_file() {
        return Err(InstanceError::NoServiceBinary(path));
    }
    Ok(path)
}

/// What a service's forwarded lines are prefixed with: its name without `skyloop-`.
pub fn label(service: &'static str) -> &'static str {
    service.strip_prefix("skyloop-").unwrap_or(service)
}
