//! The law ABI's integration tests, one test binary: each module was a test file of its
//! own; [`common`] is what they share. [`quiet_panic`] runs this binary again as its
//! child (by the test's full name). The counting allocator [`host_step_alloc`] needs is
//! this binary's global allocator (below); it counts only on a thread inside
//! `allocations_in`, so the tests running beside it are never counted.
//!
//! `tests/c_laws.rs` stays a binary of its own: it interposes the C allocation functions
//! for its whole process (`count_thread_allocations!`, as the controller does), and in a
//! process that has them the host counts a step's allocations through them instead of
//! through the plugin's own counter — which would change what every test here observes.

use skyloop_test_support::alloc_count::CountingAllocator;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

mod common;

mod faults;
mod host_step_alloc;
mod law_state;
mod laws;
mod quiet_panic;
mod refusals;
mod step_probes;
