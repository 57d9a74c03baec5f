//! FMI 3.0 for co-simulation: the types of `fmi3PlatformTypes.h` and
//! `fmi3FunctionTypes.h` that skyloop uses, the version's types ([`Fmi3`]), and the
//! calls of an instance that differ from FMI 2.0's (instantiation, initialization, the
//! setters of every scalar type, DoStep's out-arguments); the rest is
//! [`super::instance`]'s. `fmi3Status` is a C enum (`int`), `fmi3Boolean` C `bool`,
//! `fmi3ValueReference` `uint32_t`; the logger is not variadic
//! ([`crate::messages::fmi3_log_message`]).
#![allow(unsafe_code)]

use super::instance;
use super::version::Version;
use super::{resolve, resolve_if, Instantiation, Missing, StepOutcome, Wants};
use crate::messages::{fmi3_log_message, Environment};
use crate::params::SetValue;
use crate::{FmiStatus, FmiVersion};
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
type EnterInitializationModeFn = unsafe extern "C" fn(
    instance: Instance3,
    tolerance_defined: bool,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: bool,
    stop_time: f64,
) -> Status;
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
/// FMI 3.0, for [`super::instance`] and [`super::states`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fmi3;

/// The optional scalar setters, resolved for the parameter types the params file sets.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Setters {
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

// SAFETY: the types are fmi3FunctionTypes.h's for the names (the aliases above,
// transcribed from the header), and each symbol below is resolved as its alias.
unsafe impl Version for Fmi3 {
    const FMI: FmiVersion = FmiVersion::Fmi3;
    type Instantiate = InstantiateCoSimulationFn;
    type Initialization = EnterInitializationModeFn;
    type GetF64 = GetFloat64Fn;
    type SetF64 = SetFn<f64>;
    type DoStep = DoStepFn;
    type Setters = Setters;
    /// Nothing but the environment.
    type Kept = ();
    fn status(code: Status) -> FmiStatus {
        FmiStatus::from_fmi3(code)
    }

    fn resolve_initialization(lib: &Library) -> Result<EnterInitializationModeFn, Missing> {
        // SAFETY: as the impl's.
        unsafe { resolve(lib, b"fmi3EnterInitializationMode\0") }
    }

    fn resolve_setters(lib: &Library, wants: Wants) -> Result<Setters, Missing> {
        use crate::params::SetValue as V;
        let kind = |v: SetValue| wants.value_kinds & super::kind_bit(&v) != 0;
        // SAFETY: as the impl's.
        unsafe {
            Ok(Setters {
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
            })
        }
    }
}

/// The FMI 3.0 functions skyloop calls.
pub(crate) type Api = instance::Api<Fmi3>;

/// One FMI 3.0 co-simulation instance (a non-null `fmi3Instance`), with the environment
/// it was given, which lives exactly as long as it.
pub(crate) type Instance = instance::Instance<Fmi3>;

/// Calls a scalar setter `f` (if resolved) for one value reference.
fn set_one<T>(f: Option<SetFn<T>>, i: Instance3, vr: u32, value: &T) -> FmiStatus {
    match f {
        // SAFETY: a live instance, one value reference and one value valid for the call;
        // `f` was resolved as the setter of exactly this type.
        Some(f) => Fmi3::status(unsafe { f(i, &vr, 1, value, 1) }),
        None => FmiStatus::Error,
    }
}

impl Instance {
    pub(crate) fn instantiate(api: Api, what: Instantiation<'_>) -> Result<Self, Box<Environment>> {
        let env = what.env;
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
        // SAFETY: `i` is what InstantiateCoSimulation returned, given `env`.
        unsafe { Self::made(api, i, (), env) }
    }

    pub(crate) fn enter_initialization(&mut self) -> Result<(), (&'static str, FmiStatus)> {
        // SAFETY: a live instance; no tolerance, start time 0, no stop time.
        let s = Fmi3::status(unsafe {
            (self.api.initialization)(self.handle, false, 0.0, 0.0, false, 0.0)
        });
        super::ok_or("fmi3EnterInitializationMode", s)
    }

    pub(crate) fn set_value(&mut self, vr: u32, value: &SetValue) -> (&'static str, FmiStatus) {
        let s = &self.api.setters;
        let i = self.handle;
        match value {
            SetValue::F64(x) => ("fmi3SetFloat64", set_one(Some(self.api.set_f64), i, vr, x)),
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
        Fmi3::status(unsafe {
            (self.api.set_f64)(self.handle, vrs.as_ptr(), n, values.as_ptr(), n)
        })
    }

    #[inline]
    pub(crate) fn get_f64(&mut self, vrs: &[u32], values: &mut [f64]) -> FmiStatus {
        let n = vrs.len().min(values.len());
        // SAFETY: a live instance; `n` scalar value references and room for `n` values.
        Fmi3::status(unsafe {
            (self.api.get_f64)(self.handle, vrs.as_ptr(), n, values.as_mut_ptr(), n)
        })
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
        let s = Fmi3::status(unsafe {
            (self.api.do_step)(
                self.handle,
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
}
