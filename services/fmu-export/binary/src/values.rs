//! The one body of FMI 3.0's getters and setters (`fmi3Get<T>` / `fmi3Set<T>`): every
//! variable of this FMU is a scalar, so `nValues` must equal `nValueReferences`; both
//! arrays become slices of the importer's memory — `values` read-only for a setter
//! (`*const T`), writable for a getter (`*mut T`: [`ValuesArray`]) — and go to the
//! function's own part, behind [`guarded`]. A type this FMU has no variable of refuses
//! every value reference ([`refuse_type`]).
// The importer hands us raw pointers; every unsafe block says which part of the FMI 3.0
// contract makes it sound.
#![allow(unsafe_code)]

use crate::ffi::{guarded, slice, slice_mut};
use crate::fmi3::{Fmi3Instance, Fmi3Status, Fmi3ValueReference};
use crate::instance::{CallError, Instance};

/// A getter's or setter's `values` argument, as a slice of `n` values.
pub trait ValuesArray<'a> {
    /// `&[T]` for a setter's `*const T`, `&mut [T]` for a getter's `*mut T`.
    type Slice;
    /// The `n` values (empty for `n = 0`; a null array of more is an error).
    ///
    /// # Safety
    /// As [`slice`] / [`slice_mut`]: FMI's contract for an input / output array.
    unsafe fn values(self, n: usize) -> Result<Self::Slice, CallError>;
}

impl<'a, T: 'a> ValuesArray<'a> for *const T {
    type Slice = &'a [T];
    unsafe fn values(self, n: usize) -> Result<&'a [T], CallError> {
        // SAFETY: the caller's contract.
        unsafe { slice(self, n, "values") }
    }
}

impl<'a, T: 'a> ValuesArray<'a> for *mut T {
    type Slice = &'a mut [T];
    unsafe fn values(self, n: usize) -> Result<&'a mut [T], CallError> {
        // SAFETY: the caller's contract.
        unsafe { slice_mut(self, n, "values") }
    }
}

/// Checks that `nValues` equals `nValueReferences` (every variable is a scalar).
fn scalars(vrs: usize, values: usize) -> Result<(), CallError> {
    if vrs == values {
        Ok(())
    } else {
        Err(CallError::ValueCount { vrs, values })
    }
}

/// The getter or setter `call`: one value per value reference, both arrays as slices
/// handed to `body`.
///
/// # Safety
/// FMI's contract: `value_references` holds `n_value_references` elements and `values`
/// `n_values` (readable for a setter, writable for a getter), valid during the call.
pub unsafe fn with_values<'a, V: ValuesArray<'a>>(
    instance: Fmi3Instance,
    call: &'static str,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    values: V,
    n_values: usize,
    body: impl FnOnce(&mut Instance, &'a [u32], V::Slice) -> Result<(), CallError>,
) -> Fmi3Status {
    guarded(instance, call, |inst| {
        scalars(n_value_references, n_values)?;
        // SAFETY: the caller's contract.
        let (vrs, values) = unsafe {
            (
                slice(value_references, n_value_references, "valueReferences")?,
                values.values(n_values)?,
            )
        };
        body(inst, vrs, values)
    })
}

/// The getter or setter `call` of a type this FMU has no variable of (`type_name`): any
/// value reference is refused (unknown, or of another type), an empty list is fine.
///
/// # Safety
/// FMI's contract: `value_references` holds `n_value_references` elements.
pub unsafe fn refuse_type(
    instance: Fmi3Instance,
    call: &'static str,
    value_references: *const Fmi3ValueReference,
    n_value_references: usize,
    type_name: &'static str,
) -> Fmi3Status {
    guarded(instance, call, |inst| {
        // SAFETY: the caller's contract.
        let vrs = unsafe { slice(value_references, n_value_references, "valueReferences") }?;
        Ok(inst.slave.refuse_type(vrs, type_name)?)
    })
}
