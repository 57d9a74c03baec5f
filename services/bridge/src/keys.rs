//! The key expressions of the bridge, in one place (docs/telemetry.md, "Over zenoh",
//! lists them):
//!
//! | key | payload | when |
//! | --- | --- | --- |
//! | `skyloop/<host>/<instance>/stats/<service>` | `StatsReport` (`skyloop.stats.v1`) | once a second per service |
//! | `skyloop/<host>/<instance>/estimate` | [`crate::payload::EstimateSample`] | every Nth tick |
//! | `skyloop/<host>/<instance>/command` | [`crate::payload::CommandSample`] | every Nth tick |
//! | `skyloop/<host>/<instance>/law/status` | queryable: `skyloop law status --json`'s document | on a query |
//! | `skyloop/<host>/<instance>/bridge` | [`crate::payload::BridgeInfo`], and a liveliness token | once a second |
//!
//! `<host>` names the machine (its hostname by default) and `<instance>` the loop, so
//! that one subscriber sees every vehicle: `skyloop/*/*/stats/*`.

use crate::endpoint::cut;
use crate::error::BridgeError;
use skyloop_shared_types::messages::{ServiceNames, StatsSource};
use std::fmt;

/// The first segment of every key.
pub const ROOT: &str = "skyloop";
/// Every bridge's stats, on every host.
pub const STATS_ALL: &str = "skyloop/*/*/stats/*";
/// Everything every bridge publishes.
pub const EVERYTHING: &str = "skyloop/**";
/// Every bridge's info message and liveliness token.
pub const BRIDGES_ALL: &str = "skyloop/*/*/bridge";
/// Longest host segment accepted.
pub const MAX_HOST_BYTES: usize = 64;

/// A host name that is one key-expression segment: 1–64 characters of A–Z, a–z, 0–9,
/// '-', '_' and '.' (a hostname's characters; no '/', '*', '$', '?', '#' or '@').
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HostName(String);

impl HostName {
    /// Checks `host`.
    pub fn parse(host: &str) -> Result<Self, BridgeError> {
        let bad = |reason: &str| BridgeError::Host {
            host: cut(host),
            reason: reason.to_string(),
        };
        if host.is_empty() {
            return Err(bad("it is empty"));
        }
        if host.len() > MAX_HOST_BYTES {
            return Err(bad("it is longer than 64 bytes"));
        }
        if !host
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'))
        {
            return Err(bad(
                "a key segment takes only A-Z, a-z, 0-9, '-', '_' and '.' (no '/', '*', '$', '?', '#', '@')",
            ));
        }
        Ok(Self(host.to_string()))
    }

    /// The machine's hostname, checked: a hostname that is not a key segment is an error
    /// that asks for `--host`.
    pub fn of_this_machine() -> Result<Self, BridgeError> {
        let name = nix::sys::utsname::uname()
            .map_err(|e| BridgeError::Host {
                host: String::new(),
                reason: format!("cannot read this machine's hostname ({e}); give --host NAME"),
            })?
            .nodename()
            .to_string_lossy()
            .into_owned();
        Self::parse(&name).map_err(|e| match e {
            BridgeError::Host { host, reason } => BridgeError::Host {
                host,
                reason: format!(
                    "{reason}; this machine's hostname cannot be used: give --host NAME"
                ),
            },
            e => e,
        })
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for HostName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The keys of one instance on one host.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InstanceKeys {
    host: HostName,
    instance: String,
}

impl InstanceKeys {
    /// The keys of `instance` (checked as the loop checks it) on `host`.
    pub fn new(host: HostName, instance: &str) -> Result<Self, BridgeError> {
        ServiceNames::new(instance).map_err(BridgeError::Instance)?;
        Ok(Self {
            host,
            instance: instance.to_string(),
        })
    }

    /// The host.
    pub fn host(&self) -> &HostName {
        &self.host
    }

    /// The instance.
    pub fn instance(&self) -> &str {
        &self.instance
    }

    /// `skyloop/<host>/<instance>`.
    pub fn prefix(&self) -> String {
        format!("{ROOT}/{}/{}", self.host, self.instance)
    }

    /// `…/stats/<service>`.
    pub fn stats(&self, source: StatsSource) -> String {
        format!("{}/stats/{}", self.prefix(), source.name())
    }

    /// `…/estimate`.
    pub fn estimate(&self) -> String {
        format!("{}/estimate", self.prefix())
    }

    /// `…/command`.
    pub fn command(&self) -> String {
        format!("{}/command", self.prefix())
    }

    /// `…/law/status` (the queryable).
    pub fn law_status(&self) -> String {
        format!("{}/law/status", self.prefix())
    }

    /// `…/bridge` (info message and liveliness token).
    pub fn bridge(&self) -> String {
        format!("{}/bridge", self.prefix())
    }
}

/// The host, instance and service of a stats key (`skyloop/<host>/<instance>/stats/<service>`).
pub fn parse_stats_key(key: &str) -> Option<(&str, &str, &str)> {
    let mut parts = key.split('/');
    let (root, host, instance, stats, service) = (
        parts.next()?,
        parts.next()?,
        parts.next()?,
        parts.next()?,
        parts.next()?,
    );
    (root == ROOT && stats == "stats" && parts.next().is_none())
        .then_some((host, instance, service))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_keys_of_an_instance() {
        let k = InstanceKeys::new(HostName::parse("veh-1.local").unwrap(), "skyloop").unwrap();
        assert_eq!(
            k.stats(StatsSource::Plant),
            "skyloop/veh-1.local/skyloop/stats/plant"
        );
        assert_eq!(k.estimate(), "skyloop/veh-1.local/skyloop/estimate");
        assert_eq!(k.command(), "skyloop/veh-1.local/skyloop/command");
        assert_eq!(k.law_status(), "skyloop/veh-1.local/skyloop/law/status");
        assert_eq!(k.bridge(), "skyloop/veh-1.local/skyloop/bridge");
        for source in StatsSource::ALL {
            let key = k.stats(source);
            assert_eq!(
                parse_stats_key(&key),
                Some(("veh-1.local", "skyloop", source.name()))
            );
            let ke = zenoh::key_expr::KeyExpr::try_from(key.as_str()).unwrap();
            let all = zenoh::key_expr::KeyExpr::try_from(STATS_ALL).unwrap();
            assert!(all.intersects(&ke));
        }
        assert_eq!(parse_stats_key("skyloop/h/i/estimate"), None);
        assert_eq!(parse_stats_key("skyloop/h/i/stats/plant/x"), None);
    }

    #[test]
    fn host_names_must_be_one_segment() {
        for bad in [
            "",
            "a/b",
            "a*",
            "$x",
            "a b",
            "a?",
            "a#b",
            "@x",
            &"h".repeat(65),
        ] {
            let e = HostName::parse(bad).unwrap_err();
            assert!(e.is_usage(), "{bad}");
            assert!(e.to_string().starts_with("invalid host name"), "{e}");
        }
        assert!(HostName::parse("vehicle_7.fleet-a").is_ok());
        assert!(InstanceKeys::new(HostName::parse("h").unwrap(), "a/b")
            .unwrap_err()
            .is_usage());
    }
}
