//! The per-tick transfer error costs the loop nothing: making a [`TransferError`] for
//! every operation the ports report allocates nothing (the counting allocator sees zero),
//! while showing it — which happens off the loop, where it is reported — does allocate,
//! so the counter is known to see allocations in this binary. The value is `Copy`, so it
//! cannot own heap memory; this test keeps the constructor honest as well (no formatted
//! detail sneaking back in).

use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::port::notifier::NotifierNotifyError;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use skyloop_runtime::ports::{Cause, Operation, TransferError};
use skyloop_shared_types::messages::Topic;
use skyloop_test_support::alloc_count::allocations_in;

#[test]
fn making_a_transfer_error_allocates_nothing_and_showing_it_does() {
    let cases = [
        (Operation::Loan, Cause::Loan(LoanError::ExceedsMaxLoans)),
        (Operation::Send, Cause::Send(SendError::ConnectionCorrupted)),
        (
            Operation::Notify,
            Cause::Notify(NotifierNotifyError::MissedDeadline),
        ),
        (
            Operation::Receive,
            Cause::Receive(ReceiveError::ExceedsMaxBorrows),
        ),
        (
            Operation::Wait,
            Cause::Wait(ListenerWaitError::InternalFailure),
        ),
        (Operation::Poll, Cause::Os(nix::errno::Errno::EBADF)),
    ];
    for (operation, cause) in cases {
        let (result, allocations) = allocations_in(|| {
            let failed: Result<(), TransferError> =
                Err(TransferError::new(operation, Topic::Command, cause));
            std::hint::black_box(failed)
        });
        assert_eq!(allocations, 0, "{operation:?} allocated");
        let e = result.unwrap_err();
        let (text, shown) = allocations_in(|| e.to_string());
        assert!(
            shown > 0,
            "showing {text} allocated nothing: is the counter on?"
        );
        assert!(text.starts_with(operation.name()), "{text}");
    }
}
