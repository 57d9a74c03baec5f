//! The real-time body of the plant and the laws allocates nothing: a counting global
//! allocator watches `Plant::advance`, `Plant::set_next_currents` and `ControlLaw::step`
//! over a bump passage and an ISO 8608 road.

mod common;

use skyloop_model::{Evaluation, LawKind, LawParams, Plant, Road};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread, so that tests running in parallel do not count each other.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// Allocations made by this thread while `body` runs.
fn allocations_in(body: impl FnOnce()) -> usize {
    ALLOCATIONS.with(|a| a.set(0));
    COUNTING.with(|c| c.set(true));
    body();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(|a| a.get())
}

// SAFETY: forwards every call to the system allocator; it only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
            let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
        }
        // SAFETY: the caller's contract is passed through unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is passed through unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn plant_and_laws_do_not_allocate_per_tick() {
    let model = common::reference_model();
    for name in ["bump", "iso8608"] {
        let scenario = common::scenario(name);
        for kind in LawKind::ALL {
            let mut plant = Plant::new(model.clone(), Road::new(&scenario, &model));
            let mut law = kind.instantiate(&LawParams::from_model(&model));
            let mut eval = Evaluation::default();
            let count = allocations_in(|| {
                for _ in 0..2000 {
                    let command = law.step(plant.state());
                    plant.advance(&mut eval);
                    plant.set_next_currents(&command);
                }
            });
            assert_eq!(count, 0, "{name}, {kind}");
            assert!(plant.tick() == 2000 && plant.state().is_finite());
        }
    }
}

#[test]
fn the_counter_sees_an_allocation() {
    let count = allocations_in(|| {
        let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
        drop(v);
    });
    assert!(count >= 1);
}
