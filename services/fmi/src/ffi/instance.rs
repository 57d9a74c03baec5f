//! What a co-simulation instance is in either FMI version, written once: the functions
//! skyloop resolves ([`Api`], in one order for both), and one live instance ([`Instance`])
//! with the environment (and, in FMI 2.0, the callback table) it was given. The
//! functions whose C types are the same in both headers (FreeInstance,
//! ExitInitializationMode, Terminate, the state functions) are called here; each
//! version's module gives the types of the others ([`Version`]) and writes the calls
//! that differ (instantiate, initialization, set, get, step) as methods of
//! `Instance<ItsVersion>`.
#![allow(unsafe_code)]

use super::states::{BoundStates, StateApi};
use super::version::{Version, NAMES};
use super::{resolve, Missing, Wants};
use crate::messages::Environment;
use crate::FmiStatus;
use libloading::os::unix::Library;
use std::ffi::{c_int, c_void};

/// `fmi2Component` / `fmi3Instance`.
pub(super) type Handle = *mut c_void;
/// `fmi2FreeInstance` / `fmi3FreeInstance`.
type FreeInstanceFn = unsafe extern "C" fn(instance: Handle);
/// A function of the instance alone: `(instance) -> status` (ExitInitializationMode,
/// Terminate; FMI 2.0's EnterInitializationMode).
pub(super) type ModeFn = unsafe extern "C" fn(instance: Handle) -> c_int;

/// The functions skyloop calls of one loaded FMU of version `V`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Api<V: Version> {
    pub(super) instantiate: V::Instantiate,
    free_instance: FreeInstanceFn,
    pub(super) initialization: V::Initialization,
    exit_initialization_mode: ModeFn,
    terminate: ModeFn,
    pub(super) get_f64: V::GetF64,
    pub(super) set_f64: V::SetF64,
    pub(super) do_step: V::DoStep,
    pub(super) setters: V::Setters,
    states: StateApi<V>,
}

impl<V: Version> Api<V> {
    /// Resolves the core functions, and the optional ones `wants` asks for, in the order
    /// of the fields (the first missing one is named).
    pub(crate) fn resolve(lib: &Library, wants: Wants) -> Result<Self, Missing> {
        let n = &NAMES;
        // SAFETY (every call): each symbol is resolved as the type its header declares
        // for it (`Version`'s contract; FreeInstance's and the mode functions' types are
        // the same in both headers).
        unsafe {
            Ok(Self {
                instantiate: resolve(lib, n.instantiate.symbol::<V>())?,
                free_instance: resolve(lib, n.free_instance.symbol::<V>())?,
                initialization: V::resolve_initialization(lib)?,
                exit_initialization_mode: resolve(lib, n.exit_initialization_mode.symbol::<V>())?,
                terminate: resolve(lib, n.terminate.symbol::<V>())?,
                get_f64: resolve(lib, n.get_f64.symbol::<V>())?,
                set_f64: resolve(lib, n.set_f64.symbol::<V>())?,
                do_step: resolve(lib, n.do_step.symbol::<V>())?,
                setters: V::resolve_setters(lib, wants)?,
                states: StateApi::resolve(lib, wants.state, wants.serialize)?,
            })
        }
    }
}

/// One co-simulation instance of version `V` (a non-null handle), with what it was
/// given, which lives exactly as long as it.
pub(crate) struct Instance<V: Version> {
    pub(super) api: Api<V>,
    pub(super) handle: Handle,
    // What the FMU may keep the address of until FreeInstance.
    kept: V::Kept,
    env: Box<Environment>,
}

// SAFETY: FMI 2.0 and 3.0 let an instance be called from any thread as long as calls do
// not overlap; every call goes through `&mut self` (or consumes it), `Instance` is not
// `Sync`, and the environment's ring is itself thread-safe.
unsafe impl<V: Version> Send for Instance<V> {}

impl<V: Version> Instance<V> {
    /// The instance `handle` made by `api.instantiate` with `env` (and `kept`), or `env`
    /// back for a null handle.
    ///
    /// # Safety
    /// A non-null `handle` must be the live instance that call returned, given `env`'s
    /// address and what `kept` holds.
    pub(super) unsafe fn made(
        api: Api<V>,
        handle: Handle,
        kept: V::Kept,
        env: Box<Environment>,
    ) -> Result<Self, Box<Environment>> {
        if handle.is_null() {
            return Err(env);
        }
        Ok(Self {
            api,
            handle,
            kept,
            env,
        })
    }

    pub(crate) fn env(&self) -> &Environment {
        &self.env
    }

    pub(crate) fn id(&self) -> usize {
        self.handle as usize
    }

    pub(crate) fn exit_initialization(&mut self) -> Result<(), (&'static str, FmiStatus)> {
        // SAFETY: a live instance.
        let s = V::status(unsafe { (self.api.exit_initialization_mode)(self.handle) });
        super::ok_or(NAMES.exit_initialization_mode.text::<V>(), s)
    }

    pub(crate) fn terminate(&mut self) -> FmiStatus {
        // SAFETY: a live instance.
        V::status(unsafe { (self.api.terminate)(self.handle) })
    }

    /// The state functions, bound to this instance.
    pub(super) fn states(&mut self) -> BoundStates<'_, V> {
        // SAFETY: a live instance, called into only through this borrow of `self`.
        unsafe { self.api.states.bind(self.handle) }
    }

    pub(crate) fn free(self) {
        // SAFETY: a live instance, freed once (consumed); what it was given is dropped
        // only after the call.
        unsafe { (self.api.free_instance)(self.handle) };
        drop(self.kept);
        drop(self.env);
    }
}
