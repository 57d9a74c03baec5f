//! The iceoryx2 configuration file of an instance, for the ecosystem's own tools.
//!
//! skyloop's processes never read an iceoryx2 config file: they build their
//! [`Config`](iceoryx2::config::Config) in [`crate::ports::instance_config`] (the
//! instance's file prefix, the root of [`IPC_ROOT_ENV`](crate::ports::IPC_ROOT_ENV) when it
//! is set). The stock `iox2` CLI of the same iceoryx2 version knows nothing of instances:
//! it reads `config/iceoryx2.toml` below its working directory (then the user's and the
//! system's config directory). [`instance_config_toml`] writes that same configuration as
//! such a file, so that `iox2 service list` and friends, started beside it, see the
//! instance's services (docs/commands.md, "The stock iox2 CLI").

use crate::ports::{instance_config, PortError};

/// Why an instance's iceoryx2.toml could not be made.
#[derive(Debug, thiserror::Error)]
pub enum Iox2ConfigError {
    /// The instance name is unusable, or its configuration (the IPC root) cannot be built.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The configuration does not serialise as TOML.
    #[error("the iceoryx2 configuration cannot be written as TOML: {0}")]
    Toml(#[from] toml::ser::Error),
}
use skyloop_shared_types::messages::ServiceNames;

/// The path below its working directory where `iox2` looks for its configuration first.
pub const IOX2_LOCAL_CONFIG_FILE: &str = "config/iceoryx2.toml";

/// The iceoryx2 configuration of `instance` (with the environment's IPC root) as the
/// TOML text of an `iceoryx2.toml`.
pub fn instance_config_toml(instance: &str) -> Result<String, Iox2ConfigError> {
    let names = ServiceNames::new(instance).map_err(PortError::InvalidInstance)?;
    let text = toml::to_string(&instance_config(&names)?)?;
    Ok(format!(
        "# iceoryx2 configuration of the skyloop instance `{instance}` (written by `skyloop \
         show-config iceoryx2 --instance {instance}`).\n# The stock `iox2` CLI reads it as \
         {IOX2_LOCAL_CONFIG_FILE} below its working directory.\n{text}"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::config::Config;

    #[test]
    fn the_file_reads_back_as_the_configuration_the_processes_use() {
        let text = instance_config_toml("iox2-file").unwrap();
        let read: Config = toml::from_str(&text).unwrap();
        let names = ServiceNames::new("iox2-file").unwrap();
        assert_eq!(read, instance_config(&names).unwrap());
        assert_eq!(
            read.global.prefix.to_string(),
            names.iceoryx_prefix(),
            "{text}"
        );
    }

    #[test]
    fn a_bad_instance_name_is_refused() {
        assert!(matches!(
            instance_config_toml("no/slash"),
            Err(Iox2ConfigError::Port(PortError::InvalidInstance(_)))
        ));
    }
}
