//! The six FMU-state functions (Get/Set/FreeFMUstate, SerializedFMUstateSize,
//! SerializeFMUstate, DeSerializeFMUstate), once for both versions. Their C types are the
//! same in `fmi2FunctionTypes.h` and `fmi3FunctionTypes.h` but for the serialised bytes'
//! pointer, `fmi2Byte*` (`char*`) and `fmi3Byte*` (`uint8_t*`), which have the same ABI
//! and are declared here as `u8`; the names' spelling (`fmi2…FMUstate`, `fmi3…FMUState`)
//! and the status codes are the [`Version`]'s.
#![allow(unsafe_code)]

use super::instance::Handle;
use super::version::{Version, NAMES};
use super::{resolve_if, Missing};
use crate::FmiStatus;
use libloading::os::unix::Library;
use std::ffi::{c_int, c_void};
use std::marker::PhantomData;

/// `fmi2FMUstate` / `fmi3FMUState`.
type FmuState = *mut c_void;
/// `fmi2Status` / `fmi3Status`: a C `int`.
type Status = c_int;

type GetFmuStateFn = unsafe extern "C" fn(instance: Handle, state: *mut FmuState) -> Status;
type SetFmuStateFn = unsafe extern "C" fn(instance: Handle, state: FmuState) -> Status;
type FreeFmuStateFn = unsafe extern "C" fn(instance: Handle, state: *mut FmuState) -> Status;
type SerializedSizeFn =
    unsafe extern "C" fn(instance: Handle, state: FmuState, size: *mut usize) -> Status;
type SerializeFn = unsafe extern "C" fn(
    instance: Handle,
    state: FmuState,
    serialized: *mut u8,
    size: usize,
) -> Status;
type DeserializeFn = unsafe extern "C" fn(
    instance: Handle,
    serialized: *const u8,
    size: usize,
    state: *mut FmuState,
) -> Status;

/// The state functions of one loaded FMU, each resolved only when wanted.
#[derive(Debug, Clone, Copy)]
pub(super) struct StateApi<V: Version> {
    get: Option<GetFmuStateFn>,
    set: Option<SetFmuStateFn>,
    free: Option<FreeFmuStateFn>,
    serialized_size: Option<SerializedSizeFn>,
    serialize: Option<SerializeFn>,
    deserialize: Option<DeserializeFn>,
    /// Whose names the functions were resolved by, and whose status codes they return.
    version: PhantomData<V>,
}

impl<V: Version> StateApi<V> {
    /// Resolves Get/Set/Free if `state` (`canGetAndSetFMUstate`), the serialisation
    /// functions if `serialize` (`canSerializeFMUstate`).
    pub(super) fn resolve(lib: &Library, state: bool, serialize: bool) -> Result<Self, Missing> {
        let n = &NAMES;
        // SAFETY (every call): each symbol is resolved as the type both headers declare
        // for it (the aliases above, with the version's byte type).
        unsafe {
            Ok(Self {
                get: resolve_if(state, lib, n.get_state.symbol::<V>())?,
                set: resolve_if(state, lib, n.set_state.symbol::<V>())?,
                free: resolve_if(state, lib, n.free_state.symbol::<V>())?,
                serialized_size: resolve_if(serialize, lib, n.serialized_state_size.symbol::<V>())?,
                serialize: resolve_if(serialize, lib, n.serialize_state.symbol::<V>())?,
                deserialize: resolve_if(serialize, lib, n.deserialize_state.symbol::<V>())?,
                version: PhantomData,
            })
        }
    }

    /// The functions bound to `instance`, for as long as `self` is borrowed.
    ///
    /// # Safety
    /// `instance` must be a live instance of the FMU these functions were resolved from,
    /// for the whole borrow, and not be called into from elsewhere meanwhile.
    pub(super) unsafe fn bind(&self, instance: Handle) -> BoundStates<'_, V> {
        BoundStates {
            api: self,
            instance,
        }
    }
}

/// The state functions of one live instance ([`StateApi::bind`]).
pub(super) struct BoundStates<'a, V: Version> {
    api: &'a StateApi<V>,
    instance: Handle,
}

impl<V: Version> BoundStates<'_, V> {
    /// GetFMUstate: a new saved state (null when the call failed).
    pub(super) fn get(&self) -> (&'static str, FmiStatus, FmuState) {
        let call = NAMES.get_state.text::<V>();
        let Some(f) = self.api.get else {
            return (call, FmiStatus::Error, std::ptr::null_mut());
        };
        let mut state: FmuState = std::ptr::null_mut();
        // SAFETY: a live instance (`bind`'s contract); a null state asks the FMU for a new one.
        let s = V::status(unsafe { f(self.instance, &mut state) });
        (call, s, state)
    }

    /// SetFMUstate, if the state is `ours` (the instance made it and has not freed it).
    pub(super) fn set(&self, state: FmuState, ours: bool) -> (&'static str, FmiStatus) {
        let call = NAMES.set_state.text::<V>();
        match self.api.set {
            // SAFETY: a live instance and a state it made (`ours`, checked by the caller).
            Some(f) if ours => (call, V::status(unsafe { f(self.instance, state) })),
            _ => (call, FmiStatus::Error),
        }
    }

    /// FreeFMUstate, if the state is `ours` (it is not used again).
    pub(super) fn free(&self, state: FmuState, ours: bool) -> (&'static str, FmiStatus) {
        let call = NAMES.free_state.text::<V>();
        let mut state = state;
        match self.api.free {
            // SAFETY: a live instance and a state it made, freed once (the caller's).
            Some(f) if ours => (call, V::status(unsafe { f(self.instance, &mut state) })),
            _ => (call, FmiStatus::Error),
        }
    }

    /// SerializedFMUstateSize, then SerializeFMUstate into a buffer of that size, if the
    /// state is `ours`.
    pub(super) fn serialize(
        &self,
        state: FmuState,
        ours: bool,
    ) -> Result<Vec<u8>, (&'static str, FmiStatus)> {
        let n = &NAMES;
        let (Some(size_fn), Some(serialize), true) =
            (self.api.serialized_size, self.api.serialize, ours)
        else {
            return Err((n.serialize_state.text::<V>(), FmiStatus::Error));
        };
        let mut size = 0usize;
        // SAFETY: a live instance, a state it made, a place for the size.
        let s = V::status(unsafe { size_fn(self.instance, state, &mut size) });
        super::ok_or(n.serialized_state_size.text::<V>(), s)?;
        let mut bytes = vec![0u8; size];
        // SAFETY: a buffer of exactly the size the FMU asked for.
        let s = V::status(unsafe { serialize(self.instance, state, bytes.as_mut_ptr(), size) });
        super::ok_or(n.serialize_state.text::<V>(), s)?;
        Ok(bytes)
    }

    /// DeSerializeFMUstate: a new saved state from `bytes` (null when the call failed).
    pub(super) fn deserialize(&self, bytes: &[u8]) -> (&'static str, FmiStatus, FmuState) {
        let call = NAMES.deserialize_state.text::<V>();
        let Some(f) = self.api.deserialize else {
            return (call, FmiStatus::Error, std::ptr::null_mut());
        };
        let mut state: FmuState = std::ptr::null_mut();
        // SAFETY: a live instance; `bytes` readable for the call; a null state asks for
        // a new one.
        let s = V::status(unsafe { f(self.instance, bytes.as_ptr(), bytes.len(), &mut state) });
        (call, s, state)
    }
}
