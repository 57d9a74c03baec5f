//! The FMI C interface, hand-written from the official headers FMPy ships
//! (`fmi2FunctionTypes.h`, `fmi2TypesPlatform.h`, `fmi3FunctionTypes.h`,
//! `fmi3PlatformTypes.h`): the function-pointer types skyloop calls, resolved with
//! libloading from the library loaded out of the FMU's sealed copy, and thin safe
//! wrappers ([`Instance`]) whose invariants make the calls sound. This module and
//! [`crate::messages`] are the crate's whole unsafe surface.
//!
//! Every function skyloop will call is resolved when the FMU is opened ([`Api::resolve`]):
//! the core set always, the setters of the parameter types the params file sets, and the
//! state functions when the FMU declares the capability. A missing one refuses the FMU,
//! naming it.
// Calling through resolved symbols trusts their declared types, and the FMU's pointers;
// each block says what makes it sound.
#![allow(unsafe_code)]

pub(crate) mod fmi2;
pub(crate) mod fmi3;
mod instance;
mod states;
mod version;

use crate::messages::Environment;
use crate::params::SetValue;
use crate::FmiStatus;
use libloading::os::unix::Library;
use std::ffi::{c_void, CStr};

/// A function that is not exported.
#[derive(Debug)]
pub(crate) struct Missing {
    /// Its name.
    pub function: &'static str,
    /// The loader's message.
    pub message: String,
}

/// Resolves `symbol` (NUL-terminated) as a `T`, copied out of the library.
///
/// # Safety
/// `T` must be the function-pointer type the FMI header declares for `symbol`.
unsafe fn resolve<T: Copy>(library: &Library, symbol: &'static [u8]) -> Result<T, Missing> {
    // SAFETY: the caller guarantees the type; the copy is used only while the library is
    // loaded (`FmuLawLibrary` keeps the loaded object alive for as long as any instance).
    match unsafe { library.get::<T>(symbol) } {
        Ok(f) => Ok(*f),
        Err(e) => Err(Missing {
            function: symbol_name(symbol),
            message: without_loader_path(&e.to_string()),
        }),
    }
}

/// Resolves `symbol` if `wanted`, else `None`.
///
/// # Safety
/// As [`resolve`].
unsafe fn resolve_if<T: Copy>(
    wanted: bool,
    library: &Library,
    symbol: &'static [u8],
) -> Result<Option<T>, Missing> {
    if wanted {
        // SAFETY: as the caller's.
        unsafe { resolve(library, symbol) }.map(Some)
    } else {
        Ok(None)
    }
}

/// The loader's message without the `/proc/self/fd/…: ` it names the sealed copy by.
fn without_loader_path(message: &str) -> String {
    match message.strip_prefix("/proc/self/fd/") {
        Some(rest) => rest.split_once(": ").map_or(rest, |(_, m)| m).to_string(),
        None => message.to_string(),
    }
}

fn symbol_name(symbol: &'static [u8]) -> &'static str {
    let bare = symbol.strip_suffix(b"\0").unwrap_or(symbol);
    std::str::from_utf8(bare).unwrap_or("(non-UTF-8 symbol)")
}

/// Which optional functions to resolve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Wants {
    /// One bit per [`SetValue`] kind the params file sets ([`kind_bit`]).
    pub value_kinds: u16,
    /// Get/Set/FreeFMUstate (`canGetAndSetFMUstate`).
    pub state: bool,
    /// The serialisation functions (`canSerializeFMUstate`).
    pub serialize: bool,
}

/// The bit of `value`'s kind in [`Wants::value_kinds`].
pub(crate) fn kind_bit(value: &SetValue) -> u16 {
    1 << match value {
        SetValue::F64(_) => 0,
        SetValue::F32(_) => 1,
        SetValue::I8(_) => 2,
        SetValue::U8(_) => 3,
        SetValue::I16(_) => 4,
        SetValue::U16(_) => 5,
        SetValue::I32(_) => 6,
        SetValue::U32(_) => 7,
        SetValue::I64(_) => 8,
        SetValue::U64(_) => 9,
        SetValue::Bool(_) => 10,
        SetValue::Text(_) => 11,
    }
}

/// The resolved functions of one loaded FMU.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Api {
    V2(fmi2::Api),
    V3(fmi3::Api),
}

impl Api {
    /// Resolves every function skyloop will call (see the module doc).
    pub(crate) fn resolve(
        version: crate::FmiVersion,
        library: &Library,
        wants: Wants,
    ) -> Result<Self, Missing> {
        Ok(match version {
            crate::FmiVersion::Fmi2 => Api::V2(fmi2::Api::resolve(library, wants)?),
            crate::FmiVersion::Fmi3 => Api::V3(fmi3::Api::resolve(library, wants)?),
        })
    }

    /// The name of the instantiation function.
    pub(crate) fn instantiate_name(&self) -> &'static str {
        match self {
            Api::V2(_) => "fmi2Instantiate",
            Api::V3(_) => "fmi3InstantiateCoSimulation",
        }
    }
}

/// An FMU state saved by [`Instance::get_state`]: opaque, and usable only with the
/// instance that made it (checked).
#[derive(Debug)]
pub(crate) struct StatePtr {
    owner: usize,
    ptr: *mut c_void,
}

// SAFETY: the pointer is only ever passed back to the instance that made it, which is
// itself `Send` (see `Instance`); the state is plain memory of the FMU.
unsafe impl Send for StatePtr {}

/// What a DoStep reported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StepOutcome {
    /// The status.
    pub status: FmiStatus,
    /// FMI 3.0 `terminateSimulation`.
    pub terminate: bool,
    /// FMI 3.0 `earlyReturn`.
    pub early_return: bool,
    /// FMI 3.0 `lastSuccessfulTime`, s (FMI 2.0: the end of the step).
    pub last_successful_time_s: f64,
}

/// One live FMU instance of either version, owning its environment. Freed only by
/// [`Instance::free`], or deliberately never ([`Instance::abandon`]).
pub(crate) enum Instance {
    V2(fmi2::Instance),
    V3(fmi3::Instance),
}

/// What instantiation needs besides the API.
pub(crate) struct Instantiation<'a> {
    /// The instance's environment, given back (with what the FMU logged) on NULL.
    pub env: Box<Environment>,
    /// The instance's name.
    pub name: &'a CStr,
    /// GUID / instantiationToken.
    pub token: &'a CStr,
    /// FMI 2.0: the `file://` URI; FMI 3.0: the path with a trailing `/`.
    pub resources: &'a CStr,
}

impl Instance {
    /// Instantiates a co-simulation instance with `what.env` as its environment; on NULL,
    /// the environment back (with what the FMU logged).
    pub(crate) fn instantiate(
        api: &Api,
        what: Instantiation<'_>,
    ) -> Result<Self, Box<Environment>> {
        match api {
            Api::V2(api) => fmi2::Instance::instantiate(*api, what).map(Instance::V2),
            Api::V3(api) => fmi3::Instance::instantiate(*api, what).map(Instance::V3),
        }
    }

    /// The instance's environment (its messages).
    pub(crate) fn env(&self) -> &Environment {
        match self {
            Instance::V2(i) => i.env(),
            Instance::V3(i) => i.env(),
        }
    }

    /// FMI 2.0: SetupExperiment (no tolerance, start 0, no stop time) and
    /// EnterInitializationMode; FMI 3.0: EnterInitializationMode with the same.
    /// `Err` names the function that did not return OK.
    pub(crate) fn enter_initialization(&mut self) -> Result<(), (&'static str, FmiStatus)> {
        match self {
            Instance::V2(i) => i.enter_initialization(),
            Instance::V3(i) => i.enter_initialization(),
        }
    }

    /// ExitInitializationMode.
    pub(crate) fn exit_initialization(&mut self) -> Result<(), (&'static str, FmiStatus)> {
        match self {
            Instance::V2(i) => i.exit_initialization(),
            Instance::V3(i) => i.exit_initialization(),
        }
    }

    /// Sets one parameter; the name of the setter with the status.
    pub(crate) fn set_value(&mut self, vr: u32, value: &SetValue) -> (&'static str, FmiStatus) {
        match self {
            Instance::V2(i) => i.set_value(vr, value),
            Instance::V3(i) => i.set_value(vr, value),
        }
    }

    /// SetReal / SetFloat64 of `vrs` to `values` (the shorter length). No allocation.
    #[inline]
    pub(crate) fn set_f64(&mut self, vrs: &[u32], values: &[f64]) -> FmiStatus {
        match self {
            Instance::V2(i) => i.set_f64(vrs, values),
            Instance::V3(i) => i.set_f64(vrs, values),
        }
    }

    /// GetReal / GetFloat64 of `vrs` into `values` (the shorter length). No allocation.
    #[inline]
    pub(crate) fn get_f64(&mut self, vrs: &[u32], values: &mut [f64]) -> FmiStatus {
        match self {
            Instance::V2(i) => i.get_f64(vrs, values),
            Instance::V3(i) => i.get_f64(vrs, values),
        }
    }

    /// DoStep from `t_s` over `h_s`. No allocation.
    #[inline]
    pub(crate) fn do_step(&mut self, t_s: f64, h_s: f64) -> StepOutcome {
        match self {
            Instance::V2(i) => i.do_step(t_s, h_s),
            Instance::V3(i) => i.do_step(t_s, h_s),
        }
    }

    /// Names of the step's three calls: set, DoStep, get.
    pub(crate) fn step_names(&self) -> [&'static str; 3] {
        match self {
            Instance::V2(_) => ["fmi2SetReal", "fmi2DoStep", "fmi2GetReal"],
            Instance::V3(_) => ["fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64"],
        }
    }

    /// Terminate.
    pub(crate) fn terminate(&mut self) -> FmiStatus {
        match self {
            Instance::V2(i) => i.terminate(),
            Instance::V3(i) => i.terminate(),
        }
    }

    /// GetFMUstate: a new saved state.
    pub(crate) fn get_state(&mut self) -> Result<StatePtr, (&'static str, FmiStatus)> {
        let made = match self {
            Instance::V2(i) => i.states().get(),
            Instance::V3(i) => i.states().get(),
        };
        self.new_state(made)
    }

    /// SetFMUstate from a state this instance saved.
    pub(crate) fn set_state(&mut self, state: &StatePtr) -> Result<(), (&'static str, FmiStatus)> {
        let ours = state.owner == self.id();
        let (name, status) = match self {
            Instance::V2(i) => i.states().set(state.ptr, ours),
            Instance::V3(i) => i.states().set(state.ptr, ours),
        };
        ok_or(name, status)
    }

    /// FreeFMUstate of a state this instance saved.
    pub(crate) fn free_state(&mut self, state: StatePtr) -> Result<(), (&'static str, FmiStatus)> {
        let ours = state.owner == self.id();
        let (name, status) = match self {
            Instance::V2(i) => i.states().free(state.ptr, ours),
            Instance::V3(i) => i.states().free(state.ptr, ours),
        };
        ok_or(name, status)
    }

    /// SerializedFMUstateSize and SerializeFMUstate of a state this instance saved.
    pub(crate) fn serialize_state(
        &mut self,
        state: &StatePtr,
    ) -> Result<Vec<u8>, (&'static str, FmiStatus)> {
        let ours = state.owner == self.id();
        match self {
            Instance::V2(i) => i.states().serialize(state.ptr, ours),
            Instance::V3(i) => i.states().serialize(state.ptr, ours),
        }
    }

    /// DeSerializeFMUstate: a new saved state from bytes.
    pub(crate) fn deserialize_state(
        &mut self,
        bytes: &[u8],
    ) -> Result<StatePtr, (&'static str, FmiStatus)> {
        let made = match self {
            Instance::V2(i) => i.states().deserialize(bytes),
            Instance::V3(i) => i.states().deserialize(bytes),
        };
        self.new_state(made)
    }

    /// The state a Get or DeSerialize call `made` (its name, status and pointer), owned by
    /// this instance; a null pointer with an OK status is an Error.
    fn new_state(
        &self,
        (name, status, ptr): (&'static str, FmiStatus, *mut c_void),
    ) -> Result<StatePtr, (&'static str, FmiStatus)> {
        if status.is_ok() && !ptr.is_null() {
            Ok(StatePtr {
                owner: self.id(),
                ptr,
            })
        } else {
            Err((
                name,
                if status.is_ok() {
                    FmiStatus::Error
                } else {
                    status
                },
            ))
        }
    }

    /// FreeInstance, then the environment.
    pub(crate) fn free(self) {
        match self {
            Instance::V2(i) => i.free(),
            Instance::V3(i) => i.free(),
        }
    }

    /// Never calls the FMU again and never frees the instance or its environment (after
    /// Fatal the standard forbids any call, FreeInstance included, and the FMU may still
    /// hold the environment's address).
    pub(crate) fn abandon(self) {
        std::mem::forget(self);
    }

    fn id(&self) -> usize {
        match self {
            Instance::V2(i) => i.id(),
            Instance::V3(i) => i.id(),
        }
    }
}

fn ok_or(name: &'static str, status: FmiStatus) -> Result<(), (&'static str, FmiStatus)> {
    if status.is_ok() {
        Ok(())
    } else {
        Err((name, status))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loader_path_is_left_out_of_messages() {
        assert_eq!(
            without_loader_path("/proc/self/fd/././/4: undefined symbol: fmi2DoStep"),
            "undefined symbol: fmi2DoStep"
        );
        assert_eq!(without_loader_path("other"), "other");
        assert_eq!(symbol_name(b"fmi3DoStep\0"), "fmi3DoStep");
    }
}
