//! The observer's integration tests, one test binary: each module was a test file of its
//! own; [`common`] is what they share. The counting allocator [`no_allocation`] needs is
//! this binary's global allocator (below); it counts only on a thread inside
//! `allocations_in`, so the tests running beside it are never counted.

use skyloop_test_support::alloc_count::CountingAllocator;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

mod common;

mod accuracy;
mod keyframes;
mod no_allocation;
