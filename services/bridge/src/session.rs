//! The zenoh session of a bridge or a remote reader, configured in code (no zenoh
//! configuration file is read): peer mode, the given endpoints, and **no multicast
//! scouting** — a vehicle's bridge is found at the endpoints an operator gives, never by
//! multicast on whatever networks the machine has (and tests send nothing beyond
//! loopback). A peer that cannot reach a `--connect` endpoint keeps trying in the
//! background (zenoh's default for peers), so an absent network never stops the bridge;
//! a `--listen` endpoint that cannot be bound is an error at start.

use crate::endpoint::Endpoint;
use crate::error::BridgeError;
use zenoh::{Config, Session, Wait};

/// Where a session listens and what it connects to.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Network {
    /// Endpoints to connect to (retried in the background).
    pub connect: Vec<Endpoint>,
    /// Endpoints to listen on (none: the session accepts no connection).
    pub listen: Vec<Endpoint>,
}

impl Network {
    /// The zenoh configuration of this network.
    pub fn config(&self) -> Result<Config, BridgeError> {
        let mut config = Config::default();
        let set = |config: &mut Config, key: &str, value: String| {
            config
                .insert_json5(key, &value)
                .map_err(|e| BridgeError::zenoh("configuring the session", format!("{key}: {e}")))
        };
        let list = |endpoints: &[Endpoint]| {
            serde_json::to_string(&endpoints.iter().map(Endpoint::as_str).collect::<Vec<_>>())
                .expect("a list of strings is JSON")
        };
        set(&mut config, "mode", "\"peer\"".into())?;
        set(&mut config, "scouting/multicast/enabled", "false".into())?;
        set(&mut config, "connect/endpoints", list(&self.connect))?;
        set(&mut config, "listen/endpoints", list(&self.listen))?;
        Ok(config)
    }

    /// Opens the session (binding every listen endpoint; connecting in the background).
    pub fn open(&self) -> Result<Session, BridgeError> {
        zenoh::open(self.config()?)
            .wait()
            .map_err(|e| BridgeError::zenoh("opening the session", e))
    }
}
