//! A zenoh endpoint (`tcp/127.0.0.1:7447`, `tcp/[::]:7447`) checked before anything opens:
//! zenoh's own parser, then the protocols this build links (TCP only: the other links pull
//! in rustls, quinn or WebSocket stacks; see the workspace's Cargo.toml), so that a typo
//! or `quic/…` is one clear line at the command line instead of a session that retries
//! for ever in the background.

use crate::error::BridgeError;
use std::fmt;
use std::str::FromStr;

/// The link protocols this build can use.
pub const SUPPORTED_PROTOCOLS: &[&str] = &["tcp"];

/// A checked zenoh endpoint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint(String);

impl Endpoint {
    /// Parses `text` (`PROTOCOL/ADDRESS[?METADATA][#CONFIG]`) and refuses a protocol this
    /// build does not link, or an address without a port.
    pub fn parse(text: &str) -> Result<Self, BridgeError> {
        // Both parts shortened: zenoh's message and the address can quote the whole text.
        let bad = |reason: String| BridgeError::Endpoint {
            endpoint: cut(text),
            reason: cut_to(&reason, REASON_CHARS),
        };
        let parsed = zenoh::config::EndPoint::from_str(text).map_err(|e| {
            bad(format!(
                "{} (expected PROTOCOL/HOST:PORT, e.g. tcp/127.0.0.1:7447)",
                crate::error::zenoh_message(e)
            ))
        })?;
        let protocol = parsed.protocol().as_str().to_string();
        if !SUPPORTED_PROTOCOLS.contains(&protocol.as_str()) {
            return Err(bad(format!(
                "protocol `{protocol}` is not built in (this build links {})",
                SUPPORTED_PROTOCOLS.join(", ")
            )));
        }
        let address = parsed.address().as_str().to_string();
        let port_ok = address
            .rsplit_once(':')
            .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok());
        if !port_ok {
            return Err(bad(format!(
                "address `{address}` is not HOST:PORT (e.g. 127.0.0.1:7447, [::]:7447)"
            )));
        }
        Ok(Self(text.to_string()))
    }

    /// As zenoh's configuration takes it.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl FromStr for Endpoint {
    type Err = BridgeError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// `text`, cut to 80 characters (an error line never echoes a huge argument whole).
pub(crate) fn cut(text: &str) -> String {
    cut_to(text, 80)
}

/// The longest reason an endpoint error gives, in characters.
const REASON_CHARS: usize = 160;

/// `text`, or its first `max_chars − 3` characters and `...`.
fn cut_to(text: &str, max_chars: usize) -> String {
    if text.chars().count() <= max_chars {
        return text.to_string();
    }
    let head: String = text.chars().take(max_chars - 3).collect();
    format!("{head}...")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tcp_endpoints_parse_and_others_are_refused_with_a_reason() {
        for ok in ["tcp/127.0.0.1:7447", "tcp/[::]:7447", "tcp/localhost:1"] {
            assert_eq!(Endpoint::parse(ok).unwrap().as_str(), ok);
        }
        for (bad, why) in [
            ("127.0.0.1:7447", "expected PROTOCOL/HOST:PORT"),
            ("quic/127.0.0.1:7447", "protocol `quic` is not built in"),
            ("udp/127.0.0.1:7447", "protocol `udp` is not built in"),
            ("tcp/127.0.0.1", "is not HOST:PORT"),
            ("tcp/127.0.0.1:99999", "is not HOST:PORT"),
            ("tcp/:7447", "is not HOST:PORT"),
        ] {
            let e = Endpoint::parse(bad).unwrap_err().to_string();
            assert!(e.contains(why), "{bad}: {e}");
            assert!(e.starts_with(&format!("invalid endpoint `{bad}`")), "{e}");
            assert!(Endpoint::parse(bad).unwrap_err().is_usage());
        }
        let long = format!("tcp/{}", "x".repeat(10_000));
        assert!(Endpoint::parse(&long).unwrap_err().to_string().len() < 300);
    }
}
