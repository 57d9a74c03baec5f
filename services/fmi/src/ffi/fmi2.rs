//! FMI 2.0 for co-simulation: the types of `fmi2TypesPlatform.h` (platform "default")
//! and `fmi2FunctionTypes.h` that skyloop uses, the version's types ([`Fmi2`]), and the
//! calls of an instance that differ from FMI 3.0's (instantiation with a callback table,
//! SetupExperiment before initialization, the setters, DoStep); the rest is
//! [`super::instance`]'s. `fmi2Status`, `fmi2Type` and `fmi2Boolean` are C `int`s;
//! `fmi2ValueReference` is `unsigned int`; `fmi2Real` is `double`.
#![allow(unsafe_code)]

use super::instance::{self, ModeFn};
use super::version::Version;
use super::{resolve, resolve_if, Instantiation, Missing, StepOutcome, Wants};
use crate::messages::Environment;
use crate::params::SetValue;
use crate::{FmiStatus, FmiVersion};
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
pub(crate) struct CallbackFunctions {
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
type SetupExperimentFn = unsafe extern "C" fn(
    c: Component,
    tolerance_defined: Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Boolean,
    stop_time: f64,
) -> Status;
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

/// FMI 2.0, for [`super::instance`] and [`super::states`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fmi2;

/// What entering initialization mode calls.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Initialization {
    setup_experiment: SetupExperimentFn,
    enter_initialization_mode: ModeFn,
}

/// The optional setters, resolved for the parameter types the params file sets.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Setters {
    integer: Option<SetIntegerFn>,
    boolean: Option<SetBooleanFn>,
    string: Option<SetStringFn>,
}

// SAFETY: the types are fmi2FunctionTypes.h's for the names (the aliases above,
// transcribed from the header), and each symbol below is resolved as its alias.
unsafe impl Version for Fmi2 {
    const FMI: FmiVersion = FmiVersion::Fmi2;
    type Instantiate = InstantiateFn;
    type Initialization = Initialization;
    type GetF64 = GetRealFn;
    type SetF64 = SetRealFn;
    type DoStep = DoStepFn;
    type Setters = Setters;
    /// The callback table (boxed: the FMU may keep its address until FreeInstance).
    type Kept = Box<CallbackFunctions>;
    fn status(code: Status) -> FmiStatus {
        FmiStatus::from_fmi2(code)
    }

    fn resolve_initialization(lib: &Library) -> Result<Initialization, Missing> {
        // SAFETY: as the impl's.
        unsafe {
            Ok(Initialization {
                setup_experiment: resolve(lib, b"fmi2SetupExperiment\0")?,
                enter_initialization_mode: resolve(lib, b"fmi2EnterInitializationMode\0")?,
            })
        }
    }

    fn resolve_setters(lib: &Library, wants: Wants) -> Result<Setters, Missing> {
        use crate::params::SetValue as V;
        let kind = |v: SetValue| wants.value_kinds & super::kind_bit(&v) != 0;
        // SAFETY: as the impl's.
        unsafe {
            Ok(Setters {
                integer: resolve_if(kind(V::I32(0)), lib, b"fmi2SetInteger\0")?,
                boolean: resolve_if(kind(V::Bool(false)), lib, b"fmi2SetBoolean\0")?,
                string: resolve_if(kind(V::Text(Default::default())), lib, b"fmi2SetString\0")?,
            })
        }
    }
}

/// The FMI 2.0 functions skyloop calls.
pub(crate) type Api = instance::Api<Fmi2>;

/// One FMI 2.0 co-simulation instance (a non-null `fmi2Component`), with the callback
/// table and environment it was given, which live exactly as long as it.
pub(crate) type Instance = instance::Instance<Fmi2>;

impl Instance {
    pub(crate) fn instantiate(api: Api, what: Instantiation<'_>) -> Result<Self, Box<Environment>> {
        let env = what.env;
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
        // SAFETY: `c` is what Instantiate returned, given `callbacks` and `env`.
        unsafe { Self::made(api, c, callbacks, env) }
    }

    pub(crate) fn enter_initialization(&mut self) -> Result<(), (&'static str, FmiStatus)> {
        let init = self.api.initialization;
        // SAFETY: a live component; plain values.
        let s = Fmi2::status(unsafe {
            (init.setup_experiment)(self.handle, FMI2_FALSE, 0.0, 0.0, FMI2_FALSE, 0.0)
        });
        super::ok_or("fmi2SetupExperiment", s)?;
        // SAFETY: a live component.
        let s = Fmi2::status(unsafe { (init.enter_initialization_mode)(self.handle) });
        super::ok_or("fmi2EnterInitializationMode", s)
    }

    pub(crate) fn set_value(&mut self, vr: u32, value: &SetValue) -> (&'static str, FmiStatus) {
        let (c, vr, setters) = (self.handle, [vr], &self.api.setters);
        match value {
            SetValue::F64(x) => {
                // SAFETY: a live component, one value reference and one value valid for
                // the call; SetReal has exactly this type.
                let s = unsafe { (self.api.set_f64)(c, vr.as_ptr(), 1, x) };
                ("fmi2SetReal", Fmi2::status(s))
            }
            SetValue::I32(i) => match setters.integer {
                Some(f) => {
                    // SAFETY: as SetReal; SetInteger was resolved for Integer parameters.
                    let s = unsafe { f(c, vr.as_ptr(), 1, i) };
                    ("fmi2SetInteger", Fmi2::status(s))
                }
                None => ("fmi2SetInteger", FmiStatus::Error),
            },
            SetValue::Bool(b) => match setters.boolean {
                Some(f) => {
                    let v: Boolean = if *b { FMI2_TRUE } else { FMI2_FALSE };
                    // SAFETY: as SetReal; SetBoolean was resolved for Boolean parameters.
                    let s = unsafe { f(c, vr.as_ptr(), 1, &v) };
                    ("fmi2SetBoolean", Fmi2::status(s))
                }
                None => ("fmi2SetBoolean", FmiStatus::Error),
            },
            SetValue::Text(text) => match setters.string {
                Some(f) => {
                    let p = [text.as_ptr()];
                    // SAFETY: as SetReal, with one pointer to a NUL-terminated string that
                    // outlives the call (the FMU copies it); SetString was resolved.
                    let s = unsafe { f(c, vr.as_ptr(), 1, p.as_ptr()) };
                    ("fmi2SetString", Fmi2::status(s))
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
        Fmi2::status(unsafe { (self.api.set_f64)(self.handle, vrs.as_ptr(), n, values.as_ptr()) })
    }

    #[inline]
    pub(crate) fn get_f64(&mut self, vrs: &[u32], values: &mut [f64]) -> FmiStatus {
        let n = vrs.len().min(values.len());
        // SAFETY: a live component; `n` value references, and room for `n` values.
        Fmi2::status(unsafe {
            (self.api.get_f64)(self.handle, vrs.as_ptr(), n, values.as_mut_ptr())
        })
    }

    #[inline]
    pub(crate) fn do_step(&mut self, t_s: f64, h_s: f64) -> StepOutcome {
        // SAFETY: a live component; plain values. `noSetFMUStatePriorToCurrentPoint` is
        // false: skyloop may restore a saved state.
        let s = Fmi2::status(unsafe { (self.api.do_step)(self.handle, t_s, h_s, FMI2_FALSE) });
        StepOutcome {
            status: s,
            terminate: false,
            early_return: false,
            last_successful_time_s: t_s + h_s,
        }
    }
}
