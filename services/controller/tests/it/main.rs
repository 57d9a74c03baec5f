//! The controller's integration tests, one test binary: each module was a test file of
//! its own; [`common`] is what they share (its plugin directories are numbered per
//! process, so the modules' tests run side by side). [`quiet_panic`] runs this binary
//! again as its child (by the test's full name). The counting allocator [`law_runner`]
//! and [`no_allocation`] need is this binary's global allocator (below); it counts only
//! on a thread inside `allocations_in`, so the tests running beside it are never counted.

use skyloop_test_support::alloc_count::CountingAllocator;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

mod common;

mod keyframes;
mod law_runner;
mod no_allocation;
mod quiet_panic;
mod run_time_guards;
