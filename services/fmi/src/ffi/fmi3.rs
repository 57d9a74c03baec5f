//! FMI 3.0 for co-simulation: the types of `fmi3PlatformTypes.h` and
//! `fmi3FunctionTypes.h` that skyloop uses, the resolved functions ([`Api`]) and one
//! instance ([`Instance`]). `fmi3Status` is a C enum (`int`), `fmi3Boolean` C `bool`,
//! `fmi3ValueReference` `uint32_t`; the logger is not variadic
//! ([`crate::messages::fmi3_log_message`]).
#![allow(unsafe_code)]

use super::states::{BoundStates, StateApi, StateNames, StateVersion};
use super::{resolve, resolve_if, Instantiation, Missing, StepOutcome, Wants};
use crate::messages::{fmi3_log_message, Environment};
use crate::params::SetValue;
use crate::FmiStatus;
use libloading::os::unix::Library;
use std::ffi::{c_char, c_int, c_void};

type Instance3 = *mut c_void;
type Status = c_int;

type LogMessageFn = unsafe extern "C" fn(
    env: *mut c_void,
    status: Status,
    category: *const c_char,
    message: *const c_char,
);
type IntermediateUpdateFn = unsafe extern "C" fn(
    env: *mut c_void,
    intermediate_update_time: f64,
    intermediate_variable_set_requested: bool,
    intermediate_variable_get_allowed: bool,
    intermediate_step_finished: bool,
    can_return_early: bool,
    early_return_requested: *mut bool,
    early_return_time: *mut f64,
);
type InstantiateCoSimulationFn = unsafe extern "C" fn(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    required_intermediate_variables: *const u32,
    n_required_intermediate_variables: usize,
    instance_environment: *mut c_void,
    log_message: Option<LogMessageFn>,
    intermediate_update: Option<IntermediateUpdateFn>,
) -> Instance3;
type FreeInstanceFn = unsafe extern "C" fn(instance: Instance3);
type EnterInitializationModeFn = unsafe extern "C" fn(
    instance: Instance3,
    tolerance_defined: bool,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: bool,
    stop_time: f64,
) -> Status;
type ModeFn = unsafe extern "C" fn(instance: Instance3) -> Status;
type GetFloat64Fn = unsafe extern "C" fn(
    instance: Instance3,
    vrs: *const u32,
    n_vrs: usize,
    values: *mut f64,
    n_values: usize,
) -> Status;
/// Every `fmi3Set<T>` of a scalar type: value references, then `nValues` values.
type SetFn<T> = unsafe extern "C" fn(
    instance: Instance3,
    vrs: *const u32,
    n_vrs: usize,
    values: *const T,
    n_values: usize,
) -> Status;
type DoStepFn = unsafe extern "C" fn(
    instance: Instance3,
    current_communication_point: f64,
    communication_step_size: f64,
    no_set_fmu_state_prior_to_current_point: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status;
/// The FMI 3.0 spelling of the state functions; `fmi3Byte` is `uint8_t`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Fmi3States;

impl StateVersion for Fmi3States {
    type Byte = u8;
    const NAMES: StateNames = StateNames {
        get: c"fmi3GetFMUState",
        set: c"fmi3SetFMUState",
        free: c"fmi3FreeFMUState",
        serialized_size: c"fmi3SerializedFMUStateSize",
        serialize: c"fmi3SerializeFMUState",
        deserialize: c"fmi3DeserializeFMUState",
    };
    fn status(code: Status) -> FmiStatus {
        FmiStatus::from_fmi3(code)
    }
}

/// The optional scalar setters, resolved for the parameter types the params file sets.
#[derive(Debug, Clone, Copy, Default)]
struct Setters {
    float32: Option<SetFn<f32>>,
    int8: Option<SetFn<i8>>,
    uint8: Option<SetFn<u8>>,
    int16: Option<SetFn<i16>>,
    uint16: Option<SetFn<u16>>,
    int32: Option<SetFn<i32>>,
    uint32: Option<SetFn<u32>>,
    int64: Option<SetFn<i64>>,
    uint64: Option<SetFn<u64>>,
    boolean: Option<SetFn<bool>>,
    string: Option<SetFn<*const c_char>>,
}

/// The FMI 3.0 functions skyloop calls.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Api {
    instantiate: InstantiateCoSimulationFn,
    free_instance: FreeInstanceFn,
    enter_initialization_mode: EnterInitializationModeFn,
    exit_initialization_mode: ModeFn,
    terminate: ModeFn,
    get_float64: GetFloat64Fn,
    set_float64: SetFn<f64>,
    do_step: DoStepFn,
    setters: Setters,
    states: StateApi<Fmi3States>,
}

impl Api {
    /// Resolves the core functions, and the optional ones `wants` asks for.
    pub(crate) fn resolve(lib: &Library, wants: Wants) -> Result<Self, Missing> {
        use crate::params::SetValue as V;
        let kind = |v: SetValue| wants.value_kinds & super::kind_bit(&v) != 0;
        // SAFETY (every call): each symbol is resolved as the type fmi3FunctionTypes.h
        // declares for it (the aliases above, transcribed from the header).
        unsafe {
            Ok(Self {
                instantiate: resolve(lib, b"fmi3InstantiateCoSimulation\0")?,
                free_instance: resolve(lib, b"fmi3FreeInstance\0")?,
                enter_initialization_mode: resolve(lib, b"fmi3EnterInitializationMode\0")?,
                exit_initialization_mode: resolve(lib, b"fmi3ExitInitializationMode\0")?,
                terminate: resolve(lib, b"fmi3Terminate\0")?,
                get_float64: resolve(lib, b"fmi3GetFloat64\0")?,
                set_float64: resolve(lib, b"fmi3SetFloat64\0")?,
                do_step: resolve(lib, b"fmi3DoStep\0")?,
                setters: Setters {
                    float32: resolve_if(kind(V::F32(0.0)), lib, b"fmi3SetFloat32\0")?,
                    int8: resolve_if(kind(V::I8(0)), lib, b"fmi3SetInt8\0")?,
                    uint8: resolve_if(kind(V::U8(0)), lib, b"fmi3SetUInt8\0")?,
                    int16: resolve_if(kind(V::I16(0)), lib, b"fmi3SetInt16\0")?,
                    uint16: resolve_if(kind(V::U16(0)), lib, b"fmi3SetUInt16\0")?,
                    int32: resolve_if(kind(V::I32(0)), lib, b"fmi3SetInt32\0")?,
                    uint32: resolve_if(kind(V::U32(0)), lib, b"fmi3SetUInt32\0")?,
                    int64: resolve_if(kind(V::I64(0)), lib, b"fmi3SetInt64\0")?,
                    uint64: resolve_if(kind(V::U64(0)), lib, b"fmi3SetUInt64\0")?,
                    boolean: resolve_if(kind(V::Bool(false)), lib, b"fmi3SetBoolean\0")?,
                    string: resolve_if(kind(V::Text(Default::default())), lib, b"fmi3SetString\0")?,
                },
                states: StateApi::resolve(lib, wants.state, wants.serialize)?,
            })
        }
    }
}

/// One FMI 3.0 co-simulation instance (a non-null `fmi3Instance`), with the environment
/// it was given, which lives exactly as long as it.
pub(crate) struct Instance {
    api: Api,
    i: Instance3,
    env: Box<Environment>,
}

// SAFETY: FMI 3.0 lets an instance be called from any thread as long as calls do not
// overlap; every call goes through `&mut self` (or consumes it), `Instance` is not
// `Sync`, and the environment's ring is itself thread-safe.
unsafe impl Send for Instance {}

fn status(code: Status) -> FmiStatus {
    FmiStatus::from_fmi3(code)
}

/// Calls a scalar setter `f` (if resolved) for one value reference.
fn set_one<T>(f: Option<SetFn<T>>, i: Instance3, vr: u32, value: &T) -> FmiStatus {
    match f {
        // SAFETY: a live instance, one value reference and one value valid for the call;
        // `f` was resolved as the setter of exactly this type.
        Some(f) => status(unsafe { f(i, &vr, 1, value, 1) }),
        None => FmiStatus::Error,
    }
}

impl Instance {
    pub(crate) fn instantiate(
        api: Api,
        what: &Instantiation<'_>,
        env: Box<Environment>,
    ) -> Result<Self, Box<Environment>> {
        // SAFETY: the strings are NUL-terminated and outlive the call; `env` is
        // heap-allocated and outlives the instance (freed after FreeInstance, or never);
        // no intermediate variables, no intermediate-update callback.
        let i = unsafe {
            (api.instantiate)(
                what.name.as_ptr(),
                what.token.as_ptr(),
                what.resources.as_ptr(),
                false,
                false,
                false,
                false,
                std::ptr::null(),
                0,
                env.as_ptr(),
                Some(fmi3_log_message),
                None,
            )
        };
        if i.is_null() {
            return Err(env);
        }
        Ok(Self { api, i, env })
    }

    pub(crate) fn env(&self) -> &Environment {
        &self.env
    }

    pub(crate) fn id(&self) -> usize {
        self.i as usize
    }

    pub(crate) fn enter_initialization(&mut self) -> Result<(), (&'static str, FmiStatus)> {
        // SAFETY: a live instance; no tolerance, start time 0, no stop time.
        let s = status(unsafe {
            (self.api.enter_initialization_mode)(self.i, false, 0.0, 0.0, false, 0.0)
        });
        super::ok_or("fmi3EnterInitializationMode", s)
    }

    pub(crate) fn exit_initialization(&mut self) -> Result<(), (&'static str, FmiStatus)> {
        // SAFETY: a live instance.
        let s = status(unsafe { (self.api.exit_initialization_mode)(self.i) });
        super::ok_or("fmi3ExitInitializationMode", s)
    }

    pub(crate) fn set_value(&mut self, vr: u32, value: &SetValue) -> (&'static str, FmiStatus) {
        let s = &self.api.setters;
        let i = self.i;
        match value {
            SetValue::F64(x) => (
                "fmi3SetFloat64",
                set_one(Some(self.api.set_float64), i, vr, x),
            ),
            SetValue::F32(x) => ("fmi3SetFloat32", set_one(s.float32, i, vr, x)),
            SetValue::I8(x) => ("fmi3SetInt8", set_one(s.int8, i, vr, x)),
            SetValue::U8(x) => ("fmi3SetUInt8", set_one(s.uint8, i, vr, x)),
            SetValue::I16(x) => ("fmi3SetInt16", set_one(s.int16, i, vr, x)),
            SetValue::U16(x) => ("fmi3SetUInt16", set_one(s.uint16, i, vr, x)),
            SetValue::I32(x) => ("fmi3SetInt32", set_one(s.int32, i, vr, x)),
            SetValue::U32(x) => ("fmi3SetUInt32", set_one(s.uint32, i, vr, x)),
            SetValue::I64(x) => ("fmi3SetInt64", set_one(s.int64, i, vr, x)),
            SetValue::U64(x) => ("fmi3SetUInt64", set_one(s.uint64, i, vr, x)),
            SetValue::Bool(x) => ("fmi3SetBoolean", set_one(s.boolean, i, vr, x)),
            SetValue::Text(x) => ("fmi3SetString", set_one(s.string, i, vr, &x.as_ptr())),
        }
    }

    #[inline]
    pub(crate) fn set_f64(&mut self, vrs: &[u32], values: &[f64]) -> FmiStatus {
        let n = vrs.len().min(values.len());
        // SAFETY: a live instance; `n` scalar value references and `n` values.
        status(unsafe { (self.api.set_float64)(self.i, vrs.as_ptr(), n, values.as_ptr(), n) })
    }

    #[inline]
    pub(crate) fn get_f64(&mut self, vrs: &[u32], values: &mut [f64]) -> FmiStatus {
        let n = vrs.len().min(values.len());
        // SAFETY: a live instance; `n` scalar value references and room for `n` values.
        status(unsafe { (self.api.get_float64)(self.i, vrs.as_ptr(), n, values.as_mut_ptr(), n) })
    }

    #[inline]
    pub(crate) fn do_step(&mut self, t_s: f64, h_s: f64) -> StepOutcome {
        let mut event_handling_needed = false;
        let mut terminate = false;
        let mut early_return = false;
        // An FMU that does not write it is taken to have reached the end.
        let mut last_successful_time_s = t_s + h_s;
        // SAFETY: a live instance; the four out-pointers are to locals valid for the call.
        // `noSetFMUStatePriorToCurrentPoint` is false: skyloop may restore a saved state.
        let s = status(unsafe {
            (self.api.do_step)(
                self.i,
                t_s,
                h_s,
                false,
                &mut event_handling_needed,
                &mut terminate,
                &mut early_return,
                &mut last_successful_time_s,
            )
        });
        StepOutcome {
            status: s,
            terminate,
            early_return,
            last_successful_time_s,
        }
    }

    pub(crate) fn terminate(&mut self) -> FmiStatus {
        // SAFETY: a live instance.
        status(unsafe { (self.api.terminate)(self.i) })
    }

    pub(super) fn states(&mut self) -> BoundStates<'_, Fmi3States> {
        // SAFETY: a live instance, called into only through this borrow of `self`.
        unsafe { self.api.states.bind(self.i) }
    }

    pub(crate) fn free(self) {
        // SAFETY: a live instance, freed once (consumed); the environment is dropped only
        // after the call.
        unsafe { (self.api.free_instance)(self.i) };
        drop(self.env);
    }
}
