//! The whole FMI 2.0 API of fmi2Functions.h (2.0.1, as FMPy ships it): the common, the
//! co-simulation and the model-exchange functions, with the signatures of
//! fmi2FunctionTypes.h and fmi2TypesPlatform.h (`fmi2Boolean` = `int`, `fmi2Real` =
//! `double`, `fmi2ValueReference` = `unsigned int`). Importers resolve every one by name,
//! so all are here; what this co-simulation FMU does not provide (model exchange,
//! directional derivatives, input/output derivatives, asynchronous steps) returns
//! `fmi2Error` and logs "not supported by this FMU: …".
// The functions are the C ABI: they dereference the importer's pointers. Every unsafe
// block says which part of the FMI 2.0 contract makes it sound.
#![allow(unsafe_code)]

use crate::callbacks::{Fmi2CallbackFunctions, Logger};
use crate::ffi::{catching, guarded, slice, slice_mut, string, string_or_empty, write_out, ERROR};
use crate::instance::{create, CallError, Instance, Instantiation};
use crate::resources::{directory_of_uri, ResourceError};
use crate::states;
use skyloop_fmu_export::{FmiVersion, SlaveError};
use std::ffi::{c_char, c_double, c_int, c_uint, c_void};

/// `fmi2Status`.
pub type Fmi2Status = c_int;
/// `fmi2Component`.
pub type Fmi2Component = *mut c_void;
/// `fmi2FMUstate`.
pub type Fmi2FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type Fmi2ValueReference = c_uint;
/// `fmi2Boolean`.
pub type Fmi2Boolean = c_int;
/// `fmi2Type`'s `fmi2CoSimulation`.
const FMI2_CO_SIMULATION: c_int = 1;
/// `fmi2StatusKind`'s `fmi2LastSuccessfulTime`.
const FMI2_LAST_SUCCESSFUL_TIME: c_int = 2;
/// `fmi2StatusKind`'s `fmi2Terminated`.
const FMI2_TERMINATED: c_int = 3;

/// `fmi2EventInfo` (model exchange; never filled in).
#[repr(C)]
pub struct Fmi2EventInfo {
    /// newDiscreteStatesNeeded.
    pub new_discrete_states_needed: Fmi2Boolean,
    /// terminateSimulation.
    pub terminate_simulation: Fmi2Boolean,
    /// nominalsOfContinuousStatesChanged.
    pub nominals_of_continuous_states_changed: Fmi2Boolean,
    /// valuesOfContinuousStatesChanged.
    pub values_of_continuous_states_changed: Fmi2Boolean,
    /// nextEventTimeDefined.
    pub next_event_time_defined: Fmi2Boolean,
    /// nextEventTime.
    pub next_event_time: c_double,
}

fn unsupported(c: Fmi2Component, call: &'static str, what: &'static str) -> Fmi2Status {
    guarded(c, call, |_| Err(SlaveError::NotSupported(what).into()))
}

const MODEL_EXCHANGE: &str = "model exchange (this is a co-simulation FMU)";

// ---------------------------------------------------------------- common functions

/// `fmi2GetTypesPlatform`.
#[no_mangle]
extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    catching(std::ptr::null(), || c"default".as_ptr())
}

/// `fmi2GetVersion`.
#[no_mangle]
extern "C" fn fmi2GetVersion() -> *const c_char {
    catching(std::ptr::null(), || c"2.0".as_ptr())
}

/// `fmi2SetDebugLogging`.
#[no_mangle]
extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n_categories: usize,
    categories: *const *const c_char,
) -> Fmi2Status {
    guarded(c, "fmi2SetDebugLogging", |inst| {
        // SAFETY: FMI: `categories` holds `nCategories` strings.
        let names = unsafe { slice(categories, n_categories, "categories") }?;
        let names = names
            .iter()
            // SAFETY: each is a NUL-terminated string (FMI).
            .map(|&p| unsafe { string(p, "categories") })
            .collect::<Result<Vec<_>, _>>()?;
        inst.set_debug_logging(logging_on != 0, &names)
    })
}

/// `fmi2Instantiate`: a co-simulation instance of this FMU, or NULL (with the reason
/// logged) for model exchange, a missing or foreign resources directory, or a GUID that
/// is not this FMU's.
#[no_mangle]
extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    fmu_guid: *const c_char,
    fmu_resource_location: *const c_char,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    catching(std::ptr::null_mut(), || {
        // SAFETY: FMI: the strings are NUL-terminated (or null), `functions` points to the
        // callbacks (or is null), all valid for the duration of this call.
        let (name, guid, location, callbacks) = unsafe {
            (
                string_or_empty(instance_name),
                string_or_empty(fmu_guid),
                (!fmu_resource_location.is_null()).then(|| string_or_empty(fmu_resource_location)),
                functions.as_ref(),
            )
        };
        let logger = Logger::Fmi2 {
            callback: callbacks.and_then(|f| f.logger),
            environment: callbacks.map_or(std::ptr::null_mut(), |f| f.component_environment),
            instance_name: crate::callbacks::c_string(name),
        };
        if fmu_type != FMI2_CO_SIMULATION {
            logger.log(
                ERROR,
                "logStatusError",
                &format!("{name}: cannot instantiate: not supported by this FMU: {MODEL_EXCHANGE}"),
            );
            return std::ptr::null_mut();
        }
        let resources = location
            .ok_or(ResourceError::Missing)
            .and_then(directory_of_uri);
        let request = Instantiation {
            fmi: FmiVersion::V2,
            name,
            token: guid,
            resources,
            logging_on: logging_on != 0,
        };
        create(request, logger).map_or(std::ptr::null_mut(), |b| Box::into_raw(b).cast())
    })
}

/// `fmi2FreeInstance`.
#[no_mangle]
extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    if c.is_null() {
        return;
    }
    catching((), || {
        // SAFETY: FMI: `c` came from fmi2Instantiate and is freed once, after which the
        // importer does not use it.
        drop(unsafe { Box::from_raw(c.cast::<Instance>()) });
    })
}

/// `fmi2SetupExperiment`: the start time (0 for the plant) and, if defined, the stop
/// time, which the plant takes as its run's duration. The tolerance is not used.
#[no_mangle]
extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    _tolerance_defined: Fmi2Boolean,
    _tolerance: c_double,
    start_time: c_double,
    stop_time_defined: Fmi2Boolean,
    stop_time: c_double,
) -> Fmi2Status {
    guarded(c, "fmi2SetupExperiment", |inst| {
        let stop = (stop_time_defined != 0).then_some(stop_time);
        Ok(inst.slave.setup_experiment(start_time, stop)?)
    })
}

/// `fmi2EnterInitializationMode`.
#[no_mangle]
extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    guarded(c, "fmi2EnterInitializationMode", |inst| {
        Ok(inst.slave.enter_initialization_mode()?)
    })
}

/// `fmi2ExitInitializationMode`: checks the parameters (a refused one is named).
#[no_mangle]
extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    guarded(
        c,
        "fmi2ExitInitializationMode",
        Instance::exit_initialization_mode,
    )
}

/// `fmi2Terminate`.
#[no_mangle]
extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    guarded(c, "fmi2Terminate", Instance::terminate)
}

/// `fmi2Reset`.
#[no_mangle]
extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    guarded(c, "fmi2Reset", |inst| {
        inst.reset();
        Ok(())
    })
}

/// `fmi2GetReal`.
#[no_mangle]
extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut c_double,
) -> Fmi2Status {
    guarded(c, "fmi2GetReal", |inst| {
        // SAFETY: FMI: `vr` and `value` hold `nvr` elements each.
        let (vrs, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        Ok(inst.slave.get_real(vrs, out)?)
    })
}

/// `fmi2GetInteger`.
#[no_mangle]
extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut c_int,
) -> Fmi2Status {
    guarded(c, "fmi2GetInteger", |inst| {
        // SAFETY: FMI: `vr` and `value` hold `nvr` elements each.
        let (vrs, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        Ok(inst.slave.get_integer(vrs, out)?)
    })
}

/// `fmi2GetBoolean`: this FMU has no Boolean variables.
#[no_mangle]
extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    _value: *mut Fmi2Boolean,
) -> Fmi2Status {
    guarded(c, "fmi2GetBoolean", |inst| {
        // SAFETY: FMI: `vr` holds `nvr` elements.
        let vrs = unsafe { slice(vr, nvr, "vr") }?;
        Ok(inst.slave.refuse_type(vrs, "Boolean")?)
    })
}

/// `fmi2GetString`: the pointers stay valid until the next `fmi2GetString`.
#[no_mangle]
extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut *const c_char,
) -> Fmi2Status {
    guarded(c, "fmi2GetString", |inst| {
        // SAFETY: FMI: `vr` and `value` hold `nvr` elements each.
        let (vrs, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        for (o, s) in out.iter_mut().zip(inst.get_strings(vrs)?) {
            *o = s.as_ptr();
        }
        Ok(())
    })
}

/// `fmi2SetReal`.
#[no_mangle]
extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const c_double,
) -> Fmi2Status {
    guarded(c, "fmi2SetReal", |inst| {
        // SAFETY: FMI: `vr` and `value` hold `nvr` elements each.
        let (vrs, values) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        Ok(inst.slave.set_real(vrs, values)?)
    })
}

/// `fmi2SetInteger`.
#[no_mangle]
extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const c_int,
) -> Fmi2Status {
    guarded(c, "fmi2SetInteger", |inst| {
        // SAFETY: FMI: `vr` and `value` hold `nvr` elements each.
        let (vrs, values) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        Ok(inst.slave.set_integer(vrs, values)?)
    })
}

/// `fmi2SetBoolean`: this FMU has no Boolean variables.
#[no_mangle]
extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    _value: *const Fmi2Boolean,
) -> Fmi2Status {
    guarded(c, "fmi2SetBoolean", |inst| {
        // SAFETY: FMI: `vr` holds `nvr` elements.
        let vrs = unsafe { slice(vr, nvr, "vr") }?;
        Ok(inst.slave.refuse_type(vrs, "Boolean")?)
    })
}

/// `fmi2SetString`.
#[no_mangle]
extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const *const c_char,
) -> Fmi2Status {
    guarded(c, "fmi2SetString", |inst| {
        // SAFETY: FMI: `vr` and `value` hold `nvr` elements each, each value a
        // NUL-terminated string.
        let (vrs, values) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        let values = values
            .iter()
            // SAFETY: as above.
            .map(|&p| unsafe { string(p, "value") })
            .collect::<Result<Vec<_>, CallError>>()?;
        Ok(inst.slave.set_string(vrs, &values)?)
    })
}

/// `fmi2GetFMUstate`.
#[no_mangle]
extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: FMI: `state` is valid and `*state` null or a state of this FMU.
    guarded(c, "fmi2GetFMUstate", |inst| unsafe {
        states::get(inst, state)
    })
}

/// `fmi2SetFMUstate`.
#[no_mangle]
extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    // SAFETY: FMI: `state` is a state of this FMU, not yet freed.
    guarded(c, "fmi2SetFMUstate", |inst| unsafe {
        states::set(inst, state)
    })
}

/// `fmi2FreeFMUstate`.
#[no_mangle]
extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: FMI: `state` is valid and `*state` null or a state of this FMU.
    guarded(c, "fmi2FreeFMUstate", |_| unsafe { states::free(state) })
}

/// `fmi2SerializedFMUstateSize` (the law FMUs; the plant's state is not serialisable).
#[no_mangle]
extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    // SAFETY: FMI: `state` is a state of this FMU, `size` writable.
    guarded(c, "fmi2SerializedFMUstateSize", |inst| unsafe {
        states::size(inst, state, size)
    })
}

/// `fmi2SerializeFMUstate`.
#[no_mangle]
extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FmuState,
    serialized_state: *mut c_char,
    size: usize,
) -> Fmi2Status {
    // SAFETY: FMI: `state` is a state of this FMU, the buffer holds `size` bytes.
    guarded(c, "fmi2SerializeFMUstate", |inst| unsafe {
        states::serialize(inst, state, serialized_state.cast(), size)
    })
}

/// `fmi2DeSerializeFMUstate`.
#[no_mangle]
extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    serialized_state: *const c_char,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: FMI: the buffer holds `size` bytes, `state` is writable.
    guarded(c, "fmi2DeSerializeFMUstate", |inst| unsafe {
        states::deserialize(inst, serialized_state.cast(), size, state)
    })
}

/// `fmi2GetDirectionalDerivative`: not provided (`providesDirectionalDerivative="false"`).
#[no_mangle]
extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _v_unknown_ref: *const Fmi2ValueReference,
    _n_unknown: usize,
    _v_known_ref: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const c_double,
    _dv_unknown: *mut c_double,
) -> Fmi2Status {
    unsupported(
        c,
        "fmi2GetDirectionalDerivative",
        "directional derivatives (providesDirectionalDerivative is false)",
    )
}

// ---------------------------------------------------------------- model exchange

/// `fmi2EnterEventMode`: model exchange only.
#[no_mangle]
extern "C" fn fmi2EnterEventMode(c: Fmi2Component) -> Fmi2Status {
    unsupported(c, "fmi2EnterEventMode", MODEL_EXCHANGE)
}

/// `fmi2NewDiscreteStates`: model exchange only.
#[no_mangle]
extern "C" fn fmi2NewDiscreteStates(
    c: Fmi2Component,
    _event_info: *mut Fmi2EventInfo,
) -> Fmi2Status {
    unsupported(c, "fmi2NewDiscreteStates", MODEL_EXCHANGE)
}

/// `fmi2EnterContinuousTimeMode`: model exchange only.
#[no_mangle]
extern "C" fn fmi2EnterContinuousTimeMode(c: Fmi2Component) -> Fmi2Status {
    unsupported(c, "fmi2EnterContinuousTimeMode", MODEL_EXCHANGE)
}

/// `fmi2CompletedIntegratorStep`: model exchange only.
#[no_mangle]
extern "C" fn fmi2CompletedIntegratorStep(
    c: Fmi2Component,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
    _enter_event_mode: *mut Fmi2Boolean,
    _terminate_simulation: *mut Fmi2Boolean,
) -> Fmi2Status {
    unsupported(c, "fmi2CompletedIntegratorStep", MODEL_EXCHANGE)
}

/// `fmi2SetTime`: model exchange only.
#[no_mangle]
extern "C" fn fmi2SetTime(c: Fmi2Component, _time: c_double) -> Fmi2Status {
    unsupported(c, "fmi2SetTime", MODEL_EXCHANGE)
}

/// `fmi2SetContinuousStates`: model exchange only.
#[no_mangle]
extern "C" fn fmi2SetContinuousStates(
    c: Fmi2Component,
    _x: *const c_double,
    _nx: usize,
) -> Fmi2Status {
    unsupported(c, "fmi2SetContinuousStates", MODEL_EXCHANGE)
}

/// `fmi2GetDerivatives`: model exchange only.
#[no_mangle]
extern "C" fn fmi2GetDerivatives(
    c: Fmi2Component,
    _derivatives: *mut c_double,
    _nx: usize,
) -> Fmi2Status {
    unsupported(c, "fmi2GetDerivatives", MODEL_EXCHANGE)
}

/// `fmi2GetEventIndicators`: model exchange only.
#[no_mangle]
extern "C" fn fmi2GetEventIndicators(
    c: Fmi2Component,
    _event_indicators: *mut c_double,
    _ni: usize,
) -> Fmi2Status {
    unsupported(c, "fmi2GetEventIndicators", MODEL_EXCHANGE)
}

/// `fmi2GetContinuousStates`: model exchange only.
#[no_mangle]
extern "C" fn fmi2GetContinuousStates(
    c: Fmi2Component,
    _x: *mut c_double,
    _nx: usize,
) -> Fmi2Status {
    unsupported(c, "fmi2GetContinuousStates", MODEL_EXCHANGE)
}

/// `fmi2GetNominalsOfContinuousStates`: model exchange only.
#[no_mangle]
extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: Fmi2Component,
    _x_nominal: *mut c_double,
    _nx: usize,
) -> Fmi2Status {
    unsupported(c, "fmi2GetNominalsOfContinuousStates", MODEL_EXCHANGE)
}

// ---------------------------------------------------------------- co-simulation

/// `fmi2SetRealInputDerivatives`: not provided (`canInterpolateInputs="false"`).
#[no_mangle]
extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *const c_double,
) -> Fmi2Status {
    unsupported(
        c,
        "fmi2SetRealInputDerivatives",
        "input derivatives (canInterpolateInputs is false: the currents are held)",
    )
}

/// `fmi2GetRealOutputDerivatives`: not provided (`maxOutputDerivativeOrder="0"`).
#[no_mangle]
extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut c_double,
) -> Fmi2Status {
    unsupported(
        c,
        "fmi2GetRealOutputDerivatives",
        "output derivatives (maxOutputDerivativeOrder is 0)",
    )
}

/// `fmi2DoStep`: n ticks for a step of n ticks from the present time; any other step
/// is refused with the reason logged.
#[no_mangle]
extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: c_double,
    communication_step_size: c_double,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Fmi2Status {
    guarded(c, "fmi2DoStep", |inst| {
        Ok(inst
            .slave
            .do_step(current_communication_point, communication_step_size)?)
    })
}

/// `fmi2CancelStep`: steps are synchronous, there is nothing to cancel.
#[no_mangle]
extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    unsupported(
        c,
        "fmi2CancelStep",
        "cancelling a step (canRunAsynchronuously is false: doStep never returns fmi2Pending)",
    )
}

/// `fmi2GetStatus`: only meaningful after `fmi2Pending`, which this FMU never returns.
#[no_mangle]
extern "C" fn fmi2GetStatus(c: Fmi2Component, _s: c_int, _value: *mut Fmi2Status) -> Fmi2Status {
    unsupported(
        c,
        "fmi2GetStatus",
        "fmi2GetStatus (doStep never returns fmi2Pending)",
    )
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` is the FMU's present time.
#[no_mangle]
extern "C" fn fmi2GetRealStatus(c: Fmi2Component, s: c_int, value: *mut c_double) -> Fmi2Status {
    guarded(c, "fmi2GetRealStatus", |inst| {
        if s != FMI2_LAST_SUCCESSFUL_TIME {
            return Err(SlaveError::NotSupported(
                "a Real status other than fmi2LastSuccessfulTime",
            )
            .into());
        }
        if value.is_null() {
            return Err(CallError::Null("value"));
        }
        // SAFETY: FMI: a non-null `value` is writable.
        unsafe { write_out(value, inst.slave.time_s()) };
        Ok(())
    })
}

/// `fmi2GetIntegerStatus`: FMI 2.0 defines no Integer status.
#[no_mangle]
extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, _s: c_int, _value: *mut c_int) -> Fmi2Status {
    unsupported(
        c,
        "fmi2GetIntegerStatus",
        "fmi2GetIntegerStatus (FMI 2.0 defines no Integer status)",
    )
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` is false (this FMU never asks to end the
/// simulation).
#[no_mangle]
extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    s: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    guarded(c, "fmi2GetBooleanStatus", |_| {
        if s != FMI2_TERMINATED {
            return Err(
                SlaveError::NotSupported("a Boolean status other than fmi2Terminated").into(),
            );
        }
        if value.is_null() {
            return Err(CallError::Null("value"));
        }
        // SAFETY: FMI: a non-null `value` is writable.
        unsafe { write_out(value, 0) };
        Ok(())
    })
}

/// `fmi2GetStringStatus`: only `fmi2PendingStatus` is defined, and nothing is ever
/// pending.
#[no_mangle]
extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    _s: c_int,
    _value: *mut *const c_char,
) -> Fmi2Status {
    unsupported(
        c,
        "fmi2GetStringStatus",
        "fmi2GetStringStatus (doStep never returns fmi2Pending)",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_platform_and_version_are_fmi2s() {
        // SAFETY: both return static NUL-terminated strings.
        let (p, v) = unsafe {
            (
                std::ffi::CStr::from_ptr(fmi2GetTypesPlatform()),
                std::ffi::CStr::from_ptr(fmi2GetVersion()),
            )
        };
        assert_eq!(
            (p.to_str().unwrap(), v.to_str().unwrap()),
            ("default", "2.0")
        );
    }

    #[test]
    fn a_null_component_is_an_error_not_a_crash() {
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 1e-3, 0), ERROR);
        assert_eq!(fmi2EnterEventMode(std::ptr::null_mut()), ERROR);
        fmi2FreeInstance(std::ptr::null_mut());
    }
}
