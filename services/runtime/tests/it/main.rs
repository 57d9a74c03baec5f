//! The runtime's integration tests, one test binary: each module was a test file of its
//! own, each with instance names and directories of its own (prefixed by the module and
//! the PID), so they run side by side. [`startup_deadline`] runs this binary again as
//! its child (by the test's full name). The counting allocator [`transfer_error_alloc`]
//! needs is this binary's global allocator (below); it counts only on a thread inside
//! `allocations_in`, so the tests running beside it are never counted.

use skyloop_test_support::alloc_count::CountingAllocator;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

mod events;
mod ipc_root;
mod law_control;
mod notify;
mod one_writer;
mod startup_deadline;
mod stats;
mod transfer_error_alloc;
