//! FMU-state handles, shared by both versions: an `fmi2FMUstate` / `fmi3FMUState` is a
//! `Box<FmuState>` this library allocated and the importer holds until it frees it. The
//! handles carry the slave's own copy of its state ([`FmuState`]); serialising goes
//! through the slave (the law's is bit-exact little-endian bytes; the plant's is not
//! serialisable).
// The importer hands us state handles and byte buffers as raw pointers; every unsafe
// block says which part of the FMI contract makes it sound.
#![allow(unsafe_code)]

use crate::ffi::{slice, slice_mut, write_out};
use crate::instance::{CallError, Instance};
use skyloop_fmu_export::FmuState;
use std::ffi::c_void;

/// `GetFMUstate`: a copy of the instance's state in `*out`, allocated when `*out` is
/// null, written over the state `*out` holds otherwise (as FMI allows).
///
/// # Safety
/// `out` must be null or valid for reads and writes; a non-null `*out` must be a handle
/// this library returned and the importer has not freed.
pub unsafe fn get(instance: &mut Instance, out: *mut *mut c_void) -> Result<(), CallError> {
    if out.is_null() {
        return Err(CallError::Null("FMUstate"));
    }
    let state = instance.slave.get_state();
    // SAFETY: `out` is non-null and valid (the caller's contract).
    let existing = unsafe { *out };
    if existing.is_null() {
        // SAFETY: as above.
        unsafe { *out = Box::into_raw(Box::new(state)).cast() };
    } else {
        // SAFETY: a non-null `*out` is a live `Box<FmuState>` of ours.
        unsafe { *existing.cast::<FmuState>() = state };
    }
    Ok(())
}

/// The state behind handle `handle`.
///
/// # Safety
/// `handle` must be null or a live handle this library returned.
unsafe fn state<'a>(handle: *mut c_void) -> Result<&'a FmuState, CallError> {
    if handle.is_null() {
        return Err(CallError::Null("FMUstate"));
    }
    // SAFETY: a non-null handle is a live `Box<FmuState>` of ours (the caller's contract).
    Ok(unsafe { &*handle.cast::<FmuState>() })
}

/// `SetFMUstate`.
///
/// # Safety
/// `handle` must be null or a live handle this library returned.
pub unsafe fn set(instance: &mut Instance, handle: *mut c_void) -> Result<(), CallError> {
    // SAFETY: the caller's contract.
    let s = unsafe { state(handle) }?;
    Ok(instance.slave.set_state(s)?)
}

/// `FreeFMUstate`: frees `*handle` and sets it to null (a null `*handle` is nothing to
/// free).
///
/// # Safety
/// `handle` must be null or valid for reads and writes, and a non-null `*handle` a live
/// handle this library returned.
pub unsafe fn free(handle: *mut *mut c_void) -> Result<(), CallError> {
    if handle.is_null() {
        return Err(CallError::Null("FMUstate"));
    }
    // SAFETY: `handle` is valid (the caller's contract).
    let state = unsafe { *handle };
    if !state.is_null() {
        // SAFETY: a non-null `*handle` is a `Box<FmuState>` of ours, freed once: FMI
        // requires the importer not to use it after this call, and it is set to null.
        drop(unsafe { Box::from_raw(state.cast::<FmuState>()) });
        // SAFETY: `handle` is valid for writes.
        unsafe { *handle = std::ptr::null_mut() };
    }
    Ok(())
}

/// `SerializedFMUstateSize`.
///
/// # Safety
/// `handle` must be null or a live handle this library returned; `size` must be null or
/// writable.
pub unsafe fn size(
    instance: &mut Instance,
    handle: *mut c_void,
    size: *mut usize,
) -> Result<(), CallError> {
    if size.is_null() {
        return Err(CallError::Null("size"));
    }
    // SAFETY: the caller's contract.
    let bytes = instance.slave.serialize_state(unsafe { state(handle) }?)?;
    // SAFETY: `size` is non-null and writable.
    unsafe { write_out(size, bytes.len()) };
    Ok(())
}

/// `SerializeFMUstate`: the state's bytes into the importer's buffer of `len` bytes.
///
/// # Safety
/// `handle` must be null or a live handle this library returned; `buffer` must be valid
/// for `len` byte writes.
pub unsafe fn serialize(
    instance: &mut Instance,
    handle: *mut c_void,
    buffer: *mut u8,
    len: usize,
) -> Result<(), CallError> {
    // SAFETY: the caller's contract.
    let bytes = instance.slave.serialize_state(unsafe { state(handle) }?)?;
    if len < bytes.len() {
        return Err(CallError::BufferTooSmall {
            need: bytes.len(),
            have: len,
        });
    }
    // SAFETY: `buffer` holds `len` writable bytes (the caller's contract).
    let out = unsafe { slice_mut(buffer, len, "serializedState") }?;
    out[..bytes.len()].copy_from_slice(&bytes);
    Ok(())
}

/// `DeSerializeFMUstate`: a new handle in `*out` for the state in `len` bytes at `bytes`.
///
/// # Safety
/// `bytes` must be valid for `len` byte reads; `out` null or writable.
pub unsafe fn deserialize(
    instance: &mut Instance,
    bytes: *const u8,
    len: usize,
    out: *mut *mut c_void,
) -> Result<(), CallError> {
    if out.is_null() {
        return Err(CallError::Null("FMUstate"));
    }
    // SAFETY: the caller's contract.
    let data = unsafe { slice(bytes, len, "serializedState") }?;
    let state = instance.slave.deserialize_state(data)?;
    // SAFETY: `out` is non-null and writable.
    unsafe { *out = Box::into_raw(Box::new(state)).cast() };
    Ok(())
}
