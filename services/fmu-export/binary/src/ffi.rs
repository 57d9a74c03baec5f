//! The C side of both FMI versions that is not a function: the status codes (the same
//! numbers in FMI 2.0 and 3.0), the instance handle, and the one boundary every exported
//! function goes through — [`guarded`], which turns the importer's pointer into the
//! [`Instance`], catches any panic (never unwinding into C) and logs what went wrong —
//! plus the helpers that turn the importer's pointer-and-length pairs into slices.
// The importer hands us raw pointers; every unsafe block says which part of the FMI
// calling contract makes it sound.
#![allow(unsafe_code)]

use crate::instance::{CallError, Instance};
use std::ffi::{c_char, c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// `fmi2OK` / `fmi3OK`.
pub const OK: c_int = 0;
/// `fmi2Error` / `fmi3Error`.
pub const ERROR: c_int = 3;
/// `fmi2Fatal` / `fmi3Fatal`.
pub const FATAL: c_int = 4;

/// Runs `body` on the instance behind `handle` (an `fmi2Component` / `fmi3Instance` this
/// library returned), as call `call`: `OK` when it succeeds; otherwise the error is
/// logged through the importer's logger and `ERROR` returned. A panic is caught, logged
/// with its location and returned as `ERROR`; the instance then refuses every call but
/// reset and free. A null handle is `ERROR` (there is no logger to tell).
pub fn guarded(
    handle: *mut c_void,
    call: &'static str,
    body: impl FnOnce(&mut Instance) -> Result<(), CallError>,
) -> c_int {
    if handle.is_null() {
        return ERROR;
    }
    let instance = handle.cast::<Instance>();
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: FMI requires the importer to pass a handle returned by this library's
        // instantiate function and not yet freed, and not to call into one instance from
        // two threads at once: `handle` is a live, unaliased `Box<Instance>` pointer.
        let instance = unsafe { &mut *instance };
        instance.call(call, body)
    }));
    match result {
        Ok(status) => status,
        Err(payload) => {
            let message = crate::panics::describe(&*payload);
            let _ = catch_unwind(AssertUnwindSafe(|| {
                // SAFETY: as above; the borrow inside the closure ended when it unwound.
                let instance = unsafe { &mut *instance };
                instance.poison(call, &message);
            }));
            ERROR
        }
    }
}

/// Runs `body`, catching a panic: for the functions that have no instance yet
/// (instantiation) or return no status. `on_panic` is returned after a panic.
pub fn catching<R>(on_panic: R, body: impl FnOnce() -> R) -> R {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or(on_panic)
}

/// The `n` values at `ptr` as a slice (empty for `n = 0`, whatever `ptr` is).
///
/// # Safety
/// When `n > 0` and `ptr` is not null, `ptr` must point to `n` initialised values that
/// stay valid and unmodified for `'a` (FMI's contract for an input array).
pub unsafe fn slice<'a, T>(
    ptr: *const T,
    n: usize,
    what: &'static str,
) -> Result<&'a [T], CallError> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(CallError::Null(what));
    }
    // SAFETY: the caller's contract: `n` valid values at a non-null `ptr`.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// The `n` values at `ptr` as a mutable slice (empty for `n = 0`).
///
/// # Safety
/// When `n > 0` and `ptr` is not null, `ptr` must point to `n` writable values, not
/// aliased for `'a` (FMI's contract for an output array).
pub unsafe fn slice_mut<'a, T>(
    ptr: *mut T,
    n: usize,
    what: &'static str,
) -> Result<&'a mut [T], CallError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(CallError::Null(what));
    }
    // SAFETY: the caller's contract: `n` writable, unaliased values at a non-null `ptr`.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

/// The NUL-terminated UTF-8 string at `ptr`.
///
/// # Safety
/// `ptr` must be null or point to a NUL-terminated string valid for `'a`.
pub unsafe fn string<'a>(ptr: *const c_char, what: &'static str) -> Result<&'a str, CallError> {
    if ptr.is_null() {
        return Err(CallError::Null(what));
    }
    // SAFETY: the caller's contract: a NUL-terminated string at a non-null `ptr`.
    let s = unsafe { CStr::from_ptr(ptr) };
    s.to_str().map_err(|_| CallError::NotUtf8(what))
}

/// The string at `ptr`, or `""` for null (for names an importer may leave out).
///
/// # Safety
/// As [`string`].
pub unsafe fn string_or_empty<'a>(ptr: *const c_char) -> &'a str {
    if ptr.is_null() {
        return "";
    }
    // SAFETY: the caller's contract: a NUL-terminated string at a non-null `ptr`.
    unsafe { CStr::from_ptr(ptr) }.to_str().unwrap_or("")
}

/// Writes `value` through `ptr` if it is not null.
///
/// # Safety
/// `ptr` must be null or valid for a write of one `T`.
pub unsafe fn write_out<T>(ptr: *mut T, value: T) {
    if !ptr.is_null() {
        // SAFETY: the caller's contract: a non-null `ptr` is writable.
        unsafe { ptr.write(value) };
    }
}
