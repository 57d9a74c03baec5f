//! The exported FMUs from outside, one test binary: through their C ABI in process
//! ([`c_abi`]), judged by FMPy ([`fmpy`]), the slaves against `skyloop sim`
//! ([`slave_vs_sim`]), and the law FMU's real-time path without an allocation
//! ([`law_no_alloc`]). The counting allocator that test needs is this binary's global
//! allocator (below); it counts only on a thread inside `allocations_in`, so the tests
//! running beside it are never counted.

use skyloop_test_support::alloc_count::CountingAllocator;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

mod common;

mod c_abi;
mod fmpy;
mod law_no_alloc;
mod slave_vs_sim;
