//! The model's integration tests, one test binary (one link against the dependencies,
//! not one per file): each module was a test file of its own; [`common`] is what they
//! share. The counting allocator [`no_allocation`] needs is this binary's global
//! allocator (below); it counts only on a thread inside `allocations_in`, so the tests
//! running beside it on other threads are never counted.

use skyloop_test_support::alloc_count::CountingAllocator;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

mod common;

mod bump_comparison;
mod config_checks;
mod determinism;
mod energy_conservation;
mod fused_evaluation;
mod hybrid_law;
mod integrator_accuracy;
mod natural_frequencies;
mod no_allocation;
mod skyhook_closed_form;
mod static_equilibrium;
mod transmissibility_physics;
mod unilateral_contact;
mod width_bit_for_bit;
