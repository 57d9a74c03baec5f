//! The bridge's errors: typed, so that the CLI can tell a bad command line (an endpoint
//! or a host name that cannot be used: exit status 2) from a failure at run time (a port
//! already in use, an instance whose iceoryx2 files cannot be opened: exit status 1).

use skyloop_runtime::ports::PortError;

/// What can go wrong in the bridge or a remote reader.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// An endpoint that zenoh cannot parse or this build cannot use.
    #[error("invalid endpoint `{endpoint}`: {reason}")]
    Endpoint {
        /// As given.
        endpoint: String,
        /// Why not.
        reason: String,
    },
    /// A host name that is not one key-expression segment.
    #[error("invalid host name `{host}`: {reason}")]
    Host {
        /// As given (cut when long).
        host: String,
        /// Why not.
        reason: String,
    },
    /// An instance name that the loop would refuse.
    #[error("{0}")]
    Instance(String),
    /// A key expression zenoh refuses.
    #[error("invalid key expression `{key}`: {reason}")]
    Key {
        /// As given.
        key: String,
        /// zenoh's reason.
        reason: String,
    },
    /// zenoh failed (opening the session, declaring a publisher, …).
    #[error("zenoh: {what}: {detail}")]
    Zenoh {
        /// What was attempted.
        what: &'static str,
        /// zenoh's error.
        detail: String,
    },
    /// The loop's iceoryx2 side could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// A thread of the bridge could not be started, or died.
    #[error("the bridge's {thread} thread: {detail}")]
    Thread {
        /// Which thread.
        thread: &'static str,
        /// What happened.
        detail: String,
    },
}

impl BridgeError {
    /// True for an error of the command line (a bad endpoint, host, instance or key
    /// expression): the CLI exits with status 2 for these.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            Self::Endpoint { .. } | Self::Host { .. } | Self::Instance(_) | Self::Key { .. }
        )
    }

    /// A [`BridgeError::Zenoh`] of `what`.
    pub(crate) fn zenoh(what: &'static str, e: impl std::fmt::Display) -> Self {
        Self::Zenoh {
            what,
            detail: zenoh_message(e),
        }
    }
}

/// zenoh's error text without the source location it appends (` at /…/file.rs:615.`):
/// a user's error line names the problem, not zenoh's code.
pub(crate) fn zenoh_message(e: impl std::fmt::Display) -> String {
    let text = e.to_string();
    match text.find(" at /") {
        Some(at) if text[at..].contains(".rs:") => text[..at].trim_end_matches('.').to_string(),
        _ => text,
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn zenoh_s_source_locations_are_cut() {
        assert_eq!(
            super::zenoh_message(
                "Endpoints must be of the form x: y at /root/.cargo/z/endpoint.rs:615."
            ),
            "Endpoints must be of the form x: y"
        );
        assert_eq!(super::zenoh_message("plain at noon"), "plain at noon");
    }
}
