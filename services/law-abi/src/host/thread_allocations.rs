//! Heap allocations of the calling thread, counted for the whole process — whoever
//! allocates: a Rust plugin, a law written in C, the binary of an FMU, or libc on their
//! behalf (`strdup`, `fopen`, `qsort` of a large array …).
//!
//! A Rust plugin counts its own allocations (`skyloop_law_allocations`), but a law in C or
//! an FMU calls libc's `malloc` directly, which no Rust allocator sees. So the controller
//! binary interposes the C allocation functions ([`count_thread_allocations!`]): its
//! `malloc`, `calloc`, `realloc`, `memalign`, `aligned_alloc`, `posix_memalign`, `valloc`
//! and `pvalloc` add one to a counter in the calling thread's static thread-local storage
//! and forward to glibc's own (`__libc_malloc`, …), so the heap and `free` stay glibc's.
//! A symbol defined in the executable is the one the dynamic linker binds every library
//! to, including those loaded later with `dlopen`, so the count covers everything the
//! thread calls. The loop reads the counter before and after a step: two thread-local
//! loads, no system call.
//!
//! What it cannot see (say so when a law is judged): memory from `mmap`/`brk` called
//! directly, allocators with their own arenas carved out at creation (a pool allocated in
//! `create` and used in `step` is not a heap allocation in the step), allocations made on
//! other threads the law started, and anything in a binary linked statically against its
//! own `malloc`.
//!
//! Without the interposer (a test binary, the CLI), [`count`] returns `None` and the host
//! falls back to the plugin's own counter.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};

thread_local! {
    /// Allocation calls made on this thread since it started.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// Set by the first counted allocation: the interposer is in this process.
static INSTALLED: AtomicBool = AtomicBool::new(false);

/// Allocation calls made so far on the calling thread, or `None` when this process does
/// not count them ([`count_thread_allocations!`] is not in its executable). Never
/// allocates.
pub fn count() -> Option<u64> {
    if INSTALLED.load(Ordering::Relaxed) {
        Some(ALLOCATIONS.with(Cell::get))
    } else {
        None
    }
}

/// Counts one allocation call of the calling thread (the interposer's hook).
#[doc(hidden)]
#[inline]
pub fn note_allocation() {
    // `try_with`: a thread's storage may already be gone while its destructors free.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
    if !INSTALLED.load(Ordering::Relaxed) {
        INSTALLED.store(true, Ordering::Relaxed);
    }
}

/// Defines, in the binary crate that invokes it (once, at its root), the C allocation
/// functions that count every allocation of the calling thread for [`count`] and forward
/// to glibc's. Only for executables on glibc (the forwarders are glibc's `__libc_*`).
#[macro_export]
macro_rules! count_thread_allocations {
    () => {
        /// The interposed C allocators (`skyloop_law_abi::host::thread_allocations`).
        #[allow(unsafe_code, missing_docs)]
        mod skyloop_counting_c_allocator {
            use ::std::ffi::c_void;
            use $crate::host::thread_allocations::note_allocation;

            extern "C" {
                fn __libc_malloc(size: usize) -> *mut c_void;
                fn __libc_calloc(count: usize, size: usize) -> *mut c_void;
                fn __libc_realloc(ptr: *mut c_void, size: usize) -> *mut c_void;
                fn __libc_memalign(alignment: usize, size: usize) -> *mut c_void;
                fn __libc_valloc(size: usize) -> *mut c_void;
                fn __libc_pvalloc(size: usize) -> *mut c_void;
            }

            /// `malloc`, counted.
            ///
            /// # Safety
            /// C's contract of `malloc`.
            #[no_mangle]
            pub unsafe extern "C" fn malloc(size: usize) -> *mut c_void {
                note_allocation();
                // SAFETY: glibc's own malloc, with the caller's arguments.
                unsafe { __libc_malloc(size) }
            }

            /// `calloc`, counted.
            ///
            /// # Safety
            /// C's contract of `calloc`.
            #[no_mangle]
            pub unsafe extern "C" fn calloc(count: usize, size: usize) -> *mut c_void {
                note_allocation();
                // SAFETY: glibc's own calloc, with the caller's arguments.
                unsafe { __libc_calloc(count, size) }
            }

            /// `realloc`, counted.
            ///
            /// # Safety
            /// C's contract of `realloc`.
            #[no_mangle]
            pub unsafe extern "C" fn realloc(ptr: *mut c_void, size: usize) -> *mut c_void {
                note_allocation();
                // SAFETY: glibc's own realloc, with the caller's arguments.
                unsafe { __libc_realloc(ptr, size) }
            }

            /// `memalign`, counted.
            ///
            /// # Safety
            /// C's contract of `memalign`.
            #[no_mangle]
            pub unsafe extern "C" fn memalign(alignment: usize, size: usize) -> *mut c_void {
                note_allocation();
                // SAFETY: glibc's own memalign, with the caller's arguments.
                unsafe { __libc_memalign(alignment, size) }
            }

            /// `aligned_alloc`, counted (glibc's is memalign).
            ///
            /// # Safety
            /// C's contract of `aligned_alloc`.
            #[no_mangle]
            pub unsafe extern "C" fn aligned_alloc(alignment: usize, size: usize) -> *mut c_void {
                note_allocation();
                // SAFETY: glibc's aligned_alloc is its memalign.
                unsafe { __libc_memalign(alignment, size) }
            }

            /// `posix_memalign`, counted, with its argument checks.
            ///
            /// # Safety
            /// C's contract of `posix_memalign`: `out` is valid for a write.
            #[no_mangle]
            pub unsafe extern "C" fn posix_memalign(
                out: *mut *mut c_void,
                alignment: usize,
                size: usize,
            ) -> i32 {
                const EINVAL: i32 = 22;
                const ENOMEM: i32 = 12;
                let word = ::std::mem::size_of::<*mut c_void>();
                if alignment % word != 0 || !(alignment / word).is_power_of_two() {
                    return EINVAL;
                }
                note_allocation();
                // SAFETY: glibc's own memalign, with a checked alignment.
                let p = unsafe { __libc_memalign(alignment, size) };
                if p.is_null() {
                    return ENOMEM;
                }
                // SAFETY: the caller guarantees `out` is writable.
                unsafe { *out = p };
                0
            }

            /// `valloc`, counted.
            ///
            /// # Safety
            /// C's contract of `valloc`.
            #[no_mangle]
            pub unsafe extern "C" fn valloc(size: usize) -> *mut c_void {
                note_allocation();
                // SAFETY: glibc's own valloc, with the caller's arguments.
                unsafe { __libc_valloc(size) }
            }

            /// `pvalloc`, counted.
            ///
            /// # Safety
            /// C's contract of `pvalloc`.
            #[no_mangle]
            pub unsafe extern "C" fn pvalloc(size: usize) -> *mut c_void {
                note_allocation();
                // SAFETY: glibc's own pvalloc, with the caller's arguments.
                unsafe { __libc_pvalloc(size) }
            }
        }
    };
}
