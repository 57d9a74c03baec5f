//! FMI 2.0 for co-simulation: the types of `fmi2TypesPlatform.h` (platform "default")
//! and `fmi2FunctionTypes.h` that skyloop uses, the resolved functions ([`Api`]) and one
//! instance ([`Instance`]). `fmi2Status`, `fmi2Type` and `fmi2Boolean` are C `int`s;
//! `fmi2ValueReference` is `unsigned int`; `fmi2Real` is `double`.
#![allow(unsafe_code)]

use super::states::{BoundStates, StateApi, StateNames, StateVersion};
use super::{resolve, resolve_if, Instantiation, Missing, StepOutcome, Wants};
use crate::messages::Environment;
use crate::params::SetValue;
use crate::FmiStatus;
use libloading::os::unix::Library;
use std::ffi::{c_char, c_int, c_uint, c_void};

type Component = *mut c_void;
type Status = c_int;
type ValueReference = c_uint;
type Boolean = c_int;

const FMI2_TRUE: Boolean = 1;
const FMI2_FALSE: Boolean = 0;
/// `fmi2CoSimulation` of `fmi2Type`.
const FMI2_CO_SIMULATION: c_int = 1;

/// `fmi2CallbackLogger`: variadic, so defined in C (`fmi2_logger.c`).
type CallbackLogger = unsafe extern "C" fn(
    env: *mut c_void,
    instance_name: *const c_char,
    status: Status,
    category: *const c_char,
    message: *const c_char,
    ...
);

/// `fmi2CallbackFunctions` (`#pragma pack(8)`: natural alignment on x86-64).
#[repr(C)]
struct CallbackFunctions {
    logger: CallbackLogger,
    allocate_memory: unsafe extern "C" fn(nobj: usize, size: usize) -> *mut c_void,
    free_memory: unsafe extern "C" fn(obj: *mut c_void),
    step_finished: Option<unsafe extern "C" fn(env: *mut c_void, status: Status)>,
    component_environment: *mut c_void,
}

extern "C" {
    /// The shim of `fmi2_logger.c`.
    fn skyloop_fmi2_logger(
        env: *mut c_void,
        instance_name: *const c_char,
        status: c_int,
        category: *const c_char,
        message: *const c_char,
        ...
    );
    fn calloc(nobj: usize, size: usize) -> *mut c_void;
    fn free(obj: *mut c_void);
}

type InstantiateFn = unsafe extern "C" fn(
    instance_name: *const c_char,
    fmu_type: c_int,
    fmu_guid: *const c_char,
    fmu_resource_location: *const c_char,
    functions: *const CallbackFunctions,
    visible: Boolean,
    logging_on: Boolean,
) -> Component;
type FreeInstanceFn = unsafe extern "C" fn(c: Component);
type SetupExperimentFn = unsafe extern "C" fn(
    c: Component,
    tolerance_defined: Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Boolean,
    stop_time: f64,
) -> Status;
type ModeFn = unsafe extern "C" fn(c: Component) -> Status;
type GetRealFn = unsafe extern "C" fn(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut f64,
) -> Status;
type SetRealFn = unsafe extern "C" fn(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const f64,
) -> Status;
type SetIntegerFn = unsafe extern "C" fn(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const c_int,
) -> Status;
type SetBooleanFn = unsafe extern "C" fn(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const Boolean,
) -> Status;
type SetStringFn = unsafe extern "C" fn(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const *const c_char,
) -> Status;
type DoStepFn = unsafe extern "C" fn(
    c: Component,
    current_communication_point: f64,
    communication_step_size: f64,
    no_set_fmu_state_prior_to_current_point: Boolean,
) -> Status;
/// The FMI 2.0 spelling of the state functions; `fmi2Byte` is `char`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Fmi2States;

impl StateVersion for Fmi2States {
    type Byte = c_char;
    const NAMES: StateNames = StateNames {
        get: c"fmi2GetFMUstate",
        set: c"fmi2SetFMUstate",
        free: c"fmi2FreeFMUstate",
        serialized_size: c"fmi2SerializedFMUstateSize",
        serialize: c"fmi2SerializeFMUstate",
        deserialize: c"fmi2DeSerializeFMUstate",
    };
    fn status(code: Status) -> FmiStatus {
        FmiStatus::from_fmi2(code)
    }
}

/// The FMI 2.0 functions skyloop calls.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Api {
    instantiate: InstantiateFn,
    free_instance: FreeInstanceFn,
    setup_experiment: SetupExperimentFn,
    enter_initialization_mode: ModeFn,
    exit_initialization_mode: ModeFn,
    terminate: ModeFn,
    get_real: GetRealFn,
    set_real: SetRealFn,
    do_step: DoStepFn,
    set_integer: Option<SetIntegerFn>,
    set_boolean: Option<SetBooleanFn>,
    set_string: Option<SetStringFn>,
    states: StateApi<Fmi2States>,
}

impl Api {
    /// Resolves the core functions, and the optional ones `wants` asks for.
    pub(crate) fn resolve(lib: &Library, wants: Wants) -> Result<Self, Missing> {
        use crate::params::SetValue as V;
        let kind = |v: SetValue| wants.value_kinds & super::kind_bit(&v) != 0;
        // SAFETY (every call): each symbol is resolved as the type fmi2FunctionTypes.h
        // declares for it (the aliases above, transcribed from the header).
        unsafe {
            Ok(Self {
                instantiate: resolve(lib, b"fmi2Instantiate\0")?,
                free_instance: resolve(lib, b"fmi2FreeInstance\0")?,
                setup_experiment: resolve(lib, b"fmi2SetupExperiment\0")?,
                enter_initialization_mode: resolve(lib, b"fmi2EnterInitializationMode\0")?,
                exit_initialization_mode: resolve(lib, b"fmi2ExitInitializationMode\0")?,
                terminate: resolve(lib, b"fmi2Terminate\0")?,
                get_real: resolve(lib, b"fmi2GetReal\0")?,
                set_real: resolve(lib, b"fmi2SetReal\0")?,
                do_step: resolve(lib, b"fmi2DoStep\0")?,
                set_integer: resolve_if(kind(V::I32(0)), lib, b"fmi2SetInteger\0")?,
                set_boolean: resolve_if(kind(V::Bool(false)), lib, b"fmi2SetBoolean\0")?,
                set_string: resolve_if(kind(V::Text(Default::default())), lib, b"fmi2SetString\0")?,
                states: StateApi::resolve(lib, wants.state, wants.serialize)?,
            })
        }
    }
}

/// One FMI 2.0 co-simulation instance (a non-null `fmi2Component`), with the callback
/// table and environment it was given, which live exactly as long as it.
pub(crate) struct Instance {
    api: Api,
    c: Component,
    // Boxed: the FMU may keep both addresses until FreeInstance.
    callbacks: Box<CallbackFunctions>,
    env: Box<Environment>,
}

// SAFETY: FMI 2.0 lets an instance be called from any thread as long as calls do not
// overlap; every call goes through `&mut self` (or consumes it), `Instance` is not
// `Sync`, and the environment's ring is itself thread-safe.
unsafe impl Send for Instance {}

fn status(code: Status) -> FmiStatus {
    FmiStatus::from_fmi2(code)
}

impl Instance {
    pub(crate) fn instantiate(
        api: Api,
        what: &Instantiation<'_>,
        env: Box<Environment>,
    ) -> Result<Self, Box<Environment>> {
        let callbacks = Box::new(CallbackFunctions {
            logger: skyloop_fmi2_logger,
            allocate_memory: calloc,
            free_memory: free,
            step_finished: None,
            component_environment: env.as_ptr(),
        });
        // SAFETY: the strings are NUL-terminated and outlive the call; `callbacks` and
        // `env` are heap-allocated and outlive the instance (they are freed after
        // FreeInstance, or never); the type is the header's.
        let c = unsafe {
            (api.instantiate)(
                what.name.as_ptr(),
                FMI2_CO_SIMULATION,
                what.token.as_ptr(),
                what.resources.as_ptr(),
                &*callbacks,
                FMI2_FALSE,
                FMI2_FALSE,
            )
        };
        if c.is_null() {
            return Err(env);
        }
        Ok(Self {
            api,
            c,
            callbacks,
            env,
        })
    }

    pub(crate) fn env(&self) -> &Environment {
        &self.env
    }

    pub(crate) fn id(&self) -> usize {
        self.c as usize
    }

    pub(crate) fn enter_initialization(&mut self) -> Result<(), (&'static str, FmiStatus)> {
        // SAFETY: a live component; plain values.
        let s = status(unsafe {
            (self.api.setup_experiment)(self.c, FMI2_FALSE, 0.0, 0.0, FMI2_FALSE, 0.0)
        });
        super::ok_or("fmi2SetupExperiment", s)?;
        // SAFETY: a live component.
        let s = status(unsafe { (self.api.enter_initialization_mode)(self.c) });
        super::ok_or("fmi2EnterInitializationMode", s)
    }

    pub(crate) fn exit_initialization(&mut self) -> Result<(), (&'static str, FmiStatus)> {
        // SAFETY: a live component.
        let s = status(unsafe { (self.api.exit_initialization_mode)(self.c) });
        super::ok_or("fmi2ExitInitializationMode", s)
    }

    pub(crate) fn set_value(&mut self, vr: u32, value: &SetValue) -> (&'static str, FmiStatus) {
        let vr = [vr];
        match value {
            SetValue::F64(x) => {
                // SAFETY: a live component, one value reference and one value valid for
                // the call; SetReal has exactly this type.
                let s = unsafe { (self.api.set_real)(self.c, vr.as_ptr(), 1, x) };
                ("fmi2SetReal", status(s))
            }
            SetValue::I32(i) => match self.api.set_integer {
                Some(f) => {
                    // SAFETY: as SetReal; SetInteger was resolved for Integer parameters.
                    let s = unsafe { f(self.c, vr.as_ptr(), 1, i) };
                    ("fmi2SetInteger", status(s))
                }
                None => ("fmi2SetInteger", FmiStatus::Error),
            },
            SetValue::Bool(b) => match self.api.set_boolean {
                Some(f) => {
                    let v: Boolean = if *b { FMI2_TRUE } else { FMI2_FALSE };
                    // SAFETY: as SetReal; SetBoolean was resolved for Boolean parameters.
                    let s = unsafe { f(self.c, vr.as_ptr(), 1, &v) };
                    ("fmi2SetBoolean", status(s))
                }
                None => ("fmi2SetBoolean", FmiStatus::Error),
            },
            SetValue::Text(text) => match self.api.set_string {
                Some(f) => {
                    let p = [text.as_ptr()];
                    // SAFETY: as SetReal, with one pointer to a NUL-terminated string that
                    // outlives the call (the FMU copies it); SetString was resolved.
                    let s = unsafe { f(self.c, vr.as_ptr(), 1, p.as_ptr()) };
                    ("fmi2SetString", status(s))
                }
                None => ("fmi2SetString", FmiStatus::Error),
            },
            // FMI 2.0 has no other types: the description never makes these.
            _ => (
                "fmi2Set (no FMI 2.0 setter for this type)",
                FmiStatus::Error,
            ),
        }
    }

    #[inline]
    pub(crate) fn set_f64(&mut self, vrs: &[u32], values: &[f64]) -> FmiStatus {
        let n = vrs.len().min(values.len());
        // SAFETY: a live component; `n` value references and values, valid for the call.
        status(unsafe { (self.api.set_real)(self.c, vrs.as_ptr(), n, values.as_ptr()) })
    }

    #[inline]
    pub(crate) fn get_f64(&mut self, vrs: &[u32], values: &mut [f64]) -> FmiStatus {
        let n = vrs.len().min(values.len());
        // SAFETY: a live component; `n` value references, and room for `n` values.
        status(unsafe { (self.api.get_real)(self.c, vrs.as_ptr(), n, values.as_mut_ptr()) })
    }

    #[inline]
    pub(crate) fn do_step(&mut self, t_s: f64, h_s: f64) -> StepOutcome {
        // SAFETY: a live component; plain values. `noSetFMUStatePriorToCurrentPoint` is
        // false: skyloop may restore a saved state.
        let s = status(unsafe { (self.api.do_step)(self.c, t_s, h_s, FMI2_FALSE) });
        StepOutcome {
            status: s,
            terminate: false,
            early_return: false,
            last_successful_time_s: t_s + h_s,
        }
    }

    pub(crate) fn terminate(&mut self) -> FmiStatus {
        // SAFETY: a live component.
        status(unsafe { (self.api.terminate)(self.c) })
    }

    pub(super) fn states(&mut self) -> BoundStates<'_, Fmi2States> {
        // SAFETY: a live component, called into only through this borrow of `self`.
        unsafe { self.api.states.bind(self.c) }
    }

    pub(crate) fn free(self) {
        // SAFETY: a live component, freed once (consumed); the callbacks and environment
        // are dropped only after the call.
        unsafe { (self.api.free_instance)(self.c) };
        drop(self.callbacks);
        drop(self.env);
    }
}
