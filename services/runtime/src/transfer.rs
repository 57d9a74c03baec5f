//! The error of one per-tick transfer (send, receive, wait) on the loop's ports. It is
//! made on the real-time thread, so it is small and `Copy`: which operation failed, on
//! which topic, and iceoryx2's (or the OS's) own copyable error value. Making one neither
//! allocates nor formats; the text is produced only when it is displayed, where the
//! error is reported — off the loop. Set-up errors, which may carry file names and
//! advice, stay in [`crate::ports::PortError`].

use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::port::notifier::NotifierNotifyError;
use iceoryx2::port::update_connections::ConnectionFailure;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use skyloop_shared_types::messages::Topic;

/// A per-tick transfer that failed: `operation` on `topic`, because of `cause`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{} on the {topic:?} topic failed: {cause}", operation.name())]
pub struct TransferError {
    /// What was attempted.
    pub operation: Operation,
    /// The topic of the port.
    pub topic: Topic,
    /// Why it failed.
    pub cause: Cause,
}

/// The operations of a port that run every tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operation {
    /// Loaning a sample of shared memory to publish into.
    Loan,
    /// Publishing the loaned sample.
    Send,
    /// Waking the listeners of the paired event.
    Notify,
    /// Taking a sample from the subscriber.
    Receive,
    /// Waiting on, or draining, the paired event's listener.
    Wait,
    /// Waiting on the listener's file descriptor until a deadline (`ppoll`).
    Poll,
    /// Connecting new subscribers and handing them the history (an event topic's
    /// writer, off the loop).
    Connect,
}

impl Operation {
    /// The operation's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Operation::Loan => "loan",
            Operation::Send => "send",
            Operation::Notify => "notify",
            Operation::Receive => "receive",
            Operation::Wait => "wait",
            Operation::Poll => "ppoll",
            Operation::Connect => "update connections",
        }
    }
}

/// The error iceoryx2 or the OS returned, by value (each of these types is `Copy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cause {
    /// From `Publisher::loan_uninit`.
    Loan(LoanError),
    /// From `SampleMut::send`.
    Send(SendError),
    /// From `Notifier::notify`.
    Notify(NotifierNotifyError),
    /// From `Subscriber::receive`.
    Receive(ReceiveError),
    /// From `Listener::timed_wait` or `try_wait`.
    Wait(ListenerWaitError),
    /// From `ppoll`.
    Os(nix::errno::Errno),
    /// From `Publisher::update_connections` (or `Subscriber::has_samples`, which updates
    /// them first).
    Connect(ConnectionFailure),
}

impl std::fmt::Display for Cause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Cause::Loan(e) => write!(f, "{e:?}"),
            Cause::Send(e) => write!(f, "{e:?}"),
            Cause::Notify(e) => write!(f, "{e:?}"),
            Cause::Receive(e) => write!(f, "{e:?}"),
            Cause::Wait(e) => write!(f, "{e:?}"),
            Cause::Os(e) => write!(f, "{e}"),
            Cause::Connect(e) => write!(f, "{e:?}"),
        }
    }
}

impl TransferError {
    /// `operation` on `topic` failed because of `cause`. Allocates nothing.
    #[inline]
    pub fn new(operation: Operation, topic: Topic, cause: Cause) -> Self {
        Self {
            operation,
            topic,
            cause,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `Copy` type owns no heap memory: this fails to compile if a field ever does.
    fn is_copy<T: Copy>() {}

    #[test]
    fn the_error_is_copy_and_names_the_operation_topic_and_cause_when_shown() {
        is_copy::<TransferError>();
        let e = TransferError::new(
            Operation::Send,
            Topic::Command,
            Cause::Send(SendError::ConnectionCorrupted),
        );
        assert_eq!(
            e.to_string(),
            "send on the Command topic failed: ConnectionCorrupted"
        );
        let e = TransferError::new(
            Operation::Poll,
            Topic::Estimate,
            Cause::Os(nix::errno::Errno::EBADF),
        );
        assert!(
            e.to_string()
                .starts_with("ppoll on the Estimate topic failed: EBADF"),
            "{e}"
        );
    }
}
