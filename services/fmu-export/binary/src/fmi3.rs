//! The whole FMI 3.0 API of fmi3Functions.h (as FMPy ships it), with the signatures of
//! fmi3FunctionTypes.h and fmi3PlatformTypes.h (`fmi3Boolean` = C `bool`,
//! `fmi3ValueReference` = `uint32_t`). Importers resolve every function by name, so all
//! are here. The variables are Float64, Int32 and String scalars: a getter or setter of
//! another type refuses any value reference (naming it) and accepts an empty list. What
//! this co-simulation FMU does not provide — model exchange, scheduled execution, event
//! mode, configuration mode, clocks, derivatives, per-element dependencies — returns
//! `fmi3Error` and logs "not supported by this FMU: …".
// The functions are the C ABI: they dereference the importer's pointers. Every unsafe
// block says which part of the FMI 3.0 contract makes it sound.
#![allow(unsafe_code)]

use crate::callbacks::{Fmi3LogMessage, Logger};
use crate::ffi::{catching, guarded, slice, string, string_or_empty, write_out, ERROR};
use crate::instance::{create, CallError, Instance, Instantiation};
use crate::resources::ResourceError;
use crate::states;
use crate::values::{refuse_type, with_values};
use skyloop_fmu_export::{FmiVersion, SlaveError};
use std::ffi::{c_char, c_int, c_void};
use std::path::PathBuf;

/// `fmi3Status`.
pub type Fmi3Status = c_int;
/// `fmi3Instance`.
pub type Fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`.
pub type Fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState`.
pub type Fmi3FmuState = *mut c_void;
/// `fmi3ValueReference`.
pub type Fmi3ValueReference = u32;
/// `fmi3IntermediateUpdateCallback`.
pub type Fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(Fmi3InstanceEnvironment, f64, bool, bool, bool, bool, *mut bool, *mut f64),
>;
/// `fmi3ClockUpdateCallback`.
pub type Fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(Fmi3InstanceEnvironment)>;
/// `fmi3LockPreemptionCallback` / `fmi3UnlockPreemptionCallback`.
pub type Fmi3PreemptionCallback = Option<unsafe extern "C" fn()>;

const MODEL_EXCHANGE: &str = "model exchange (this is a co-simulation FMU)";
const NO_EVENT_MODE: &str = "event mode (hasEventMode is false; after \
    fmi3ExitInitializationMode the FMU is in step mode)";
const NO_CLOCKS: &str = "clocks (this FMU has no clocked variables)";
const NO_CONFIGURATION: &str = "configuration mode (this FMU has no structural parameters)";

fn unsupported(instance: Fmi3Instance, call: &'static str, what: &'static str) -> Fmi3Status {
    guarded(instance, call, |_| {
        Err(SlaveError::NotSupported(what).into())
    })
}

/// Defines functions this FMU does not provide: `fn $name(<the arguments listed>) =>
/// what;` is the `#[no_mangle] extern "C" fn $name(instance: fmi3Instance, <the
/// arguments>) -> fmi3Status` of exactly that C signature, which refuses the call
/// ([`unsupported`]: `fmi3Error`, "not supported by this FMU: what" logged). The
/// arguments are never read.
macro_rules! unsupported_functions {
    ($(
        $(#[$attr:meta])*
        fn $name:ident($($arg:ident: $t:ty),* $(,)?) => $what:expr;
    )*) => {
        $(
            $(#[$attr])*
            #[no_mangle]
            extern "C" fn $name(instance: Fmi3Instance, $($arg: $t),*) -> Fmi3Status {
                unsupported(instance, stringify!($name), $what)
            }
        )*
    };
}

// ---------------------------------------------------------------- common functions

/// `fmi3GetVersion`.
#[no_mangle]
extern "C" fn fmi3GetVersion() -> *const c_char {
    catching(std::ptr::null(), || c"3.0".as_ptr())
}

/// `fmi3SetDebugLogging`.
#[no_mangle]
extern "C" fn fmi3SetDebugLogging(
    instance: Fmi3Instance,
    logging_on: bool,
    n_categories: usize,
    categories: *const *const c_char,
) -> Fmi3Status {
    guarded(instance, "fmi3SetDebugLogging", |inst| {
        // SAFETY: FMI: `categories` holds `nCategories` strings.
        let names = unsafe { slice(categories, n_categories, "categories") }?;
        let names = names
            .iter()
            // SAFETY: each is a NUL-terminated string (FMI).
            .map(|&p| unsafe { string(p, "categories") })
            .collect::<Result<Vec<_>, _>>()?;
        inst.set_debug_logging(logging_on, &names)
    })
}

/// Logs through `log_message` that `name` cannot be instantiated as `what`.
fn refuse_instantiation(
    log_message: Option<Fmi3LogMessage>,
    environment: Fmi3InstanceEnvironment,
    name: &str,
    what: &str,
) -> Fmi3Instance {
    let logger = Logger::Fmi3 {
        callback: log_message,
        environment,
    };
    logger.log(
        ERROR,
        "logStatusError",
        &format!("{name}: cannot instantiate: not supported by this FMU: {what}"),
    );
    std::ptr::null_mut()
}

/// `fmi3InstantiateCoSimulation`: an instance of this FMU, or NULL (with the reason
/// logged) for event mode, intermediate variables, a missing or foreign resources
/// directory, or an instantiation token that is not this FMU's.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate_variables: *const Fmi3ValueReference,
    n_required_intermediate_variables: usize,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: Option<Fmi3LogMessage>,
    _intermediate_update: Fmi3IntermediateUpdateCallback,
) -> Fmi3Instance {
    catching(std::ptr::null_mut(), || {
        // SAFETY: FMI: the strings are NUL-terminated or null, valid during this call.
        let (name, token) = unsafe {
            (
                string_or_empty(instance_name),
                string_or_empty(instantiation_token),
            )
        };
        if event_mode_used {
            return refuse_instantiation(log_message, instance_environment, name, NO_EVENT_MODE);
        }
        if n_required_intermediate_variables > 0 {
            return refuse_instantiation(
                log_message,
                instance_environment,
                name,
                "intermediate variable access (providesIntermediateUpdate is false)",
            );
        }
        let resources = if resource_path.is_null() {
            Err(ResourceError::Missing)
        } else {
            // SAFETY: as above.
            Ok(PathBuf::from(unsafe { string_or_empty(resource_path) }))
        };
        let logger = Logger::Fmi3 {
            callback: log_message,
            environment: instance_environment,
        };
        let request = Instantiation {
            fmi: FmiVersion::V3,
            name,
            token,
            resources,
            logging_on,
        };
        create(request, logger).map_or(std::ptr::null_mut(), |b| Box::into_raw(b).cast())
    })
}

/// Defines the instantiation functions of the interfaces this FMU does not implement:
/// `$name(<the arguments after logMessage>) => what;` is the `#[no_mangle] extern "C" fn
/// $name(instanceName, instantiationToken, resourcePath, visible, loggingOn,
/// instanceEnvironment, logMessage, <the arguments>) -> fmi3Instance` of exactly that C
/// signature, which logs through `logMessage` that the FMU cannot be instantiated as
/// `what` ([`refuse_instantiation`]) and returns NULL.
macro_rules! refused_instantiations {
    ($($name:ident($($arg:ident: $t:ty),* $(,)?) => $what:expr;)*) => {
        $(
            #[doc = concat!("`", stringify!($name), "`: NULL (this is a co-simulation FMU).")]
            #[no_mangle]
            #[allow(clippy::too_many_arguments)]
            extern "C" fn $name(
                instance_name: *const c_char,
                _instantiation_token: *const c_char,
                _resource_path: *const c_char,
                _visible: bool,
                _logging_on: bool,
                instance_environment: Fmi3InstanceEnvironment,
                log_message: Option<Fmi3LogMessage>,
                $($arg: $t),*
            ) -> Fmi3Instance {
                catching(std::ptr::null_mut(), || {
                    // SAFETY: FMI: the name is a NUL-terminated string or null.
                    let name = unsafe { string_or_empty(instance_name) };
                    refuse_instantiation(log_message, instance_environment, name, $what)
                })
            }
        )*
    };
}

refused_instantiations! {
    fmi3InstantiateModelExchange() => MODEL_EXCHANGE;
    fmi3InstantiateScheduledExecution(
        _clock_update: Fmi3ClockUpdateCallback,
        _lock_preemption: Fmi3PreemptionCallback,
        _unlock_preemption: Fmi3PreemptionCallback,
    ) => "scheduled execution (this is a co-simulation FMU)";
}

/// `fmi3FreeInstance`.
#[no_mangle]
extern "C" fn fmi3FreeInstance(instance: Fmi3Instance) {
    if instance.is_null() {
        return;
    }
    catching((), || {
        // SAFETY: FMI: `instance` came from fmi3InstantiateCoSimulation and is freed once,
        // after which the importer does not use it.
        drop(unsafe { Box::from_raw(instance.cast::<Instance>()) });
    })
}

/// `fmi3EnterInitializationMode`: the start time (0 for the plant) and, if defined, the
/// stop time, which the plant takes as its run's duration. The tolerance is not used.
#[no_mangle]
extern "C" fn fmi3EnterInitializationMode(
    instance: Fmi3Instance,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: bool,
    stop_time: f64,
) -> Fmi3Status {
    guarded(instance, "fmi3EnterInitializationMode", |inst| {
        inst.slave
            .setup_experiment(start_time, stop_time_defined.then_some(stop_time))?;
        Ok(inst.slave.enter_initialization_mode()?)
    })
}

/// `fmi3ExitInitializationMode`: checks the parameters (a refused one is named) and
/// enters step mode.
#[no_mangle]
extern "C" fn fmi3ExitInitializationMode(instance: Fmi3Instance) -> Fmi3Status {
    guarded(
        instance,
        "fmi3ExitInitializationMode",
        Instance::exit_initialization_mode,
    )
}

unsupported_functions! {
    /// `fmi3EnterEventMode`: no event mode.
    fn fmi3EnterEventMode() => NO_EVENT_MODE;
}

/// `fmi3Terminate`.
#[no_mangle]
extern "C" fn fmi3Terminate(instance: Fmi3Instance) -> Fmi3Status {
    guarded(instance, "fmi3Terminate", Instance::terminate)
}

/// `fmi3Reset`.
#[no_mangle]
extern "C" fn fmi3Reset(instance: Fmi3Instance) -> Fmi3Status {
    guarded(instance, "fmi3Reset", |inst| {
        inst.reset();
        Ok(())
    })
}

// ---------------------------------------------------------------- getters and setters

/// Defines exports of the shape of FMI 3.0's getters and setters: `fn $name(instance,
/// valueReferences, nValueReferences, <the arguments listed>) -> fmi3Status`, each a
/// `#[no_mangle] extern "C"` function with exactly that C signature, whose body is the
/// call after `=>` given the instance, the function's name and the value references
/// first, then the arguments written ([`with_values`] or [`refuse_type`]).
macro_rules! value_functions {
    ($(
        $(#[$attr:meta])*
        fn $name:ident($($arg:ident: $t:ty),* $(,)?) => $handler:ident($($extra:expr),* $(,)?);
    )*) => {
        $(
            $(#[$attr])*
            #[no_mangle]
            extern "C" fn $name(
                instance: Fmi3Instance,
                value_references: *const Fmi3ValueReference,
                n_value_references: usize,
                $($arg: $t),*
            ) -> Fmi3Status {
                // SAFETY: FMI: `valueReferences` holds nValueReferences elements, and the
                // other arguments are the arrays the standard declares for this function.
                unsafe {
                    $handler(
                        instance,
                        stringify!($name),
                        value_references,
                        n_value_references,
                        $($extra),*
                    )
                }
            }
        )*
    };
}

value_functions! {
    /// `fmi3GetFloat64`.
    fn fmi3GetFloat64(values: *mut f64, n_values: usize)
        => with_values(values, n_values, |inst, vrs, out| Ok(inst.slave.get_real(vrs, out)?));
    /// `fmi3SetFloat64`.
    fn fmi3SetFloat64(values: *const f64, n_values: usize)
        => with_values(values, n_values, |inst, vrs, vals| Ok(inst.slave.set_real(vrs, vals)?));
    /// `fmi3GetInt32`.
    fn fmi3GetInt32(values: *mut i32, n_values: usize)
        => with_values(values, n_values, |inst, vrs, out| Ok(inst.slave.get_integer(vrs, out)?));
    /// `fmi3SetInt32`.
    fn fmi3SetInt32(values: *const i32, n_values: usize)
        => with_values(values, n_values, |inst, vrs, vals| Ok(inst.slave.set_integer(vrs, vals)?));
    /// `fmi3GetString`: the pointers stay valid until the next `fmi3GetString`.
    fn fmi3GetString(values: *mut *const c_char, n_values: usize)
        => with_values(values, n_values, get_strings);
    /// `fmi3SetString`.
    fn fmi3SetString(values: *const *const c_char, n_values: usize)
        => with_values(values, n_values, set_strings);

    // The types this FMU has no variable of: any value reference is refused (unknown, or
    // of another type), an empty list is fine.
    /// `fmi3GetFloat32`: this FMU has no Float32 variables.
    fn fmi3GetFloat32(_values: *mut f32, _n_values: usize) => refuse_type("Float32");
    /// `fmi3SetFloat32`: this FMU has no Float32 variables.
    fn fmi3SetFloat32(_values: *const f32, _n_values: usize) => refuse_type("Float32");
    /// `fmi3GetInt8`: this FMU has no Int8 variables.
    fn fmi3GetInt8(_values: *mut i8, _n_values: usize) => refuse_type("Int8");
    /// `fmi3SetInt8`: this FMU has no Int8 variables.
    fn fmi3SetInt8(_values: *const i8, _n_values: usize) => refuse_type("Int8");
    /// `fmi3GetUInt8`: this FMU has no UInt8 variables.
    fn fmi3GetUInt8(_values: *mut u8, _n_values: usize) => refuse_type("UInt8");
    /// `fmi3SetUInt8`: this FMU has no UInt8 variables.
    fn fmi3SetUInt8(_values: *const u8, _n_values: usize) => refuse_type("UInt8");
    /// `fmi3GetInt16`: this FMU has no Int16 variables.
    fn fmi3GetInt16(_values: *mut i16, _n_values: usize) => refuse_type("Int16");
    /// `fmi3SetInt16`: this FMU has no Int16 variables.
    fn fmi3SetInt16(_values: *const i16, _n_values: usize) => refuse_type("Int16");
    /// `fmi3GetUInt16`: this FMU has no UInt16 variables.
    fn fmi3GetUInt16(_values: *mut u16, _n_values: usize) => refuse_type("UInt16");
    /// `fmi3SetUInt16`: this FMU has no UInt16 variables.
    fn fmi3SetUInt16(_values: *const u16, _n_values: usize) => refuse_type("UInt16");
    /// `fmi3GetUInt32`: this FMU has no UInt32 variables.
    fn fmi3GetUInt32(_values: *mut u32, _n_values: usize) => refuse_type("UInt32");
    /// `fmi3SetUInt32`: this FMU has no UInt32 variables.
    fn fmi3SetUInt32(_values: *const u32, _n_values: usize) => refuse_type("UInt32");
    /// `fmi3GetInt64`: this FMU has no Int64 variables.
    fn fmi3GetInt64(_values: *mut i64, _n_values: usize) => refuse_type("Int64");
    /// `fmi3SetInt64`: this FMU has no Int64 variables.
    fn fmi3SetInt64(_values: *const i64, _n_values: usize) => refuse_type("Int64");
    /// `fmi3GetUInt64`: this FMU has no UInt64 variables.
    fn fmi3GetUInt64(_values: *mut u64, _n_values: usize) => refuse_type("UInt64");
    /// `fmi3SetUInt64`: this FMU has no UInt64 variables.
    fn fmi3SetUInt64(_values: *const u64, _n_values: usize) => refuse_type("UInt64");
    /// `fmi3GetBoolean`: this FMU has no Boolean variables.
    fn fmi3GetBoolean(_values: *mut bool, _n_values: usize) => refuse_type("Boolean");
    /// `fmi3SetBoolean`: this FMU has no Boolean variables.
    fn fmi3SetBoolean(_values: *const bool, _n_values: usize) => refuse_type("Boolean");
    /// `fmi3GetBinary`: this FMU has no Binary variables.
    fn fmi3GetBinary(_value_sizes: *mut usize, _values: *mut *const u8, _n_values: usize)
        => refuse_type("Binary");
    /// `fmi3SetBinary`: this FMU has no Binary variables.
    fn fmi3SetBinary(_value_sizes: *const usize, _values: *const *const u8, _n_values: usize)
        => refuse_type("Binary");
    /// `fmi3GetClock`: this FMU has no clocks.
    fn fmi3GetClock(_values: *mut bool) => refuse_type("Clock");
    /// `fmi3SetClock`: this FMU has no clocks.
    fn fmi3SetClock(_values: *const bool) => refuse_type("Clock");
}

/// `fmi3GetString`'s part: the strings, kept by the instance until its next call.
fn get_strings(
    inst: &mut Instance,
    vrs: &[u32],
    out: &mut [*const c_char],
) -> Result<(), CallError> {
    for (o, s) in out.iter_mut().zip(inst.get_strings(vrs)?) {
        *o = s.as_ptr();
    }
    Ok(())
}

/// `fmi3SetString`'s part: each value a NUL-terminated UTF-8 string.
fn set_strings(inst: &mut Instance, vrs: &[u32], ptrs: &[*const c_char]) -> Result<(), CallError> {
    let vals = ptrs
        .iter()
        // SAFETY: FMI: each of `values` is a NUL-terminated string valid during the call.
        .map(|&p| unsafe { string(p, "values") })
        .collect::<Result<Vec<_>, CallError>>()?;
    Ok(inst.slave.set_string(vrs, &vals)?)
}

// ---------------------------------------------------------------- dependencies

unsupported_functions! {
    /// `fmi3GetNumberOfVariableDependencies`: not provided
    /// (`providesPerElementDependencies="false"`; the modelDescription lists them).
    fn fmi3GetNumberOfVariableDependencies(
        _value_reference: Fmi3ValueReference,
        _n_dependencies: *mut usize,
    ) => "per-element dependencies (providesPerElementDependencies is false; see ModelStructure)";

    /// `fmi3GetVariableDependencies`: not provided.
    fn fmi3GetVariableDependencies(
        _dependent: Fmi3ValueReference,
        _element_indices_of_dependent: *mut usize,
        _independents: *mut Fmi3ValueReference,
        _element_indices_of_independents: *mut usize,
        _dependency_kinds: *mut c_int,
        _n_dependencies: usize,
    ) => "per-element dependencies (providesPerElementDependencies is false; see ModelStructure)";
}

// ---------------------------------------------------------------- FMU states

/// `fmi3GetFMUState`.
#[no_mangle]
extern "C" fn fmi3GetFMUState(instance: Fmi3Instance, state: *mut Fmi3FmuState) -> Fmi3Status {
    // SAFETY: FMI: `state` is valid and `*state` null or a state of this FMU.
    guarded(instance, "fmi3GetFMUState", |inst| unsafe {
        states::get(inst, state)
    })
}

/// `fmi3SetFMUState`.
#[no_mangle]
extern "C" fn fmi3SetFMUState(instance: Fmi3Instance, state: Fmi3FmuState) -> Fmi3Status {
    // SAFETY: FMI: `state` is a state of this FMU, not yet freed.
    guarded(instance, "fmi3SetFMUState", |inst| unsafe {
        states::set(inst, state)
    })
}

/// `fmi3FreeFMUState`.
#[no_mangle]
extern "C" fn fmi3FreeFMUState(instance: Fmi3Instance, state: *mut Fmi3FmuState) -> Fmi3Status {
    // SAFETY: FMI: `state` is valid and `*state` null or a state of this FMU.
    guarded(instance, "fmi3FreeFMUState", |_| unsafe {
        states::free(state)
    })
}

/// `fmi3SerializedFMUStateSize` (the law FMUs; the plant's state is not serialisable).
#[no_mangle]
extern "C" fn fmi3SerializedFMUStateSize(
    instance: Fmi3Instance,
    state: Fmi3FmuState,
    size: *mut usize,
) -> Fmi3Status {
    // SAFETY: FMI: `state` is a state of this FMU, `size` writable.
    guarded(instance, "fmi3SerializedFMUStateSize", |inst| unsafe {
        states::size(inst, state, size)
    })
}

/// `fmi3SerializeFMUState`.
#[no_mangle]
extern "C" fn fmi3SerializeFMUState(
    instance: Fmi3Instance,
    state: Fmi3FmuState,
    serialized_state: *mut u8,
    size: usize,
) -> Fmi3Status {
    // SAFETY: FMI: `state` is a state of this FMU, the buffer holds `size` bytes.
    guarded(instance, "fmi3SerializeFMUState", |inst| unsafe {
        states::serialize(inst, state, serialized_state, size)
    })
}

/// `fmi3DeserializeFMUState`.
#[no_mangle]
extern "C" fn fmi3DeserializeFMUState(
    instance: Fmi3Instance,
    serialized_state: *const u8,
    size: usize,
    state: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: FMI: the buffer holds `size` bytes, `state` is writable.
    guarded(instance, "fmi3DeserializeFMUState", |inst| unsafe {
        states::deserialize(inst, serialized_state, size, state)
    })
}

// ---------------------------------------------------------------- derivatives

/// `fmi3GetDirectionalDerivative` and `fmi3GetAdjointDerivative`, which share one C
/// signature (the unknowns, the knowns, the seed and the sensitivity, each with its
/// length): [`unsupported_functions!`] with that parameter list for each name given.
macro_rules! derivative_functions {
    ($($(#[$attr:meta])* fn $name:ident => $what:expr;)*) => {
        unsupported_functions! {
            $(
                $(#[$attr])*
                fn $name(
                    _unknowns: *const Fmi3ValueReference,
                    _n_unknowns: usize,
                    _knowns: *const Fmi3ValueReference,
                    _n_knowns: usize,
                    _seed: *const f64,
                    _n_seed: usize,
                    _sensitivity: *mut f64,
                    _n_sensitivity: usize,
                ) => $what;
            )*
        }
    };
}

derivative_functions! {
    /// `fmi3GetDirectionalDerivative`: not provided.
    fn fmi3GetDirectionalDerivative
        => "directional derivatives (providesDirectionalDerivatives is false)";
    /// `fmi3GetAdjointDerivative`: not provided.
    fn fmi3GetAdjointDerivative => "adjoint derivatives (providesAdjointDerivatives is false)";
}

// ---------------------------------------------------------------- configuration, clocks

unsupported_functions! {
    /// `fmi3EnterConfigurationMode`: no structural parameters.
    fn fmi3EnterConfigurationMode() => NO_CONFIGURATION;

    /// `fmi3ExitConfigurationMode`: no structural parameters.
    fn fmi3ExitConfigurationMode() => NO_CONFIGURATION;

    /// `fmi3GetIntervalDecimal`: no clocks.
    fn fmi3GetIntervalDecimal(
        _value_references: *const Fmi3ValueReference,
        _n_value_references: usize,
        _intervals: *mut f64,
        _qualifiers: *mut c_int,
    ) => NO_CLOCKS;

    /// `fmi3GetIntervalFraction`: no clocks.
    fn fmi3GetIntervalFraction(
        _value_references: *const Fmi3ValueReference,
        _n_value_references: usize,
        _counters: *mut u64,
        _resolutions: *mut u64,
        _qualifiers: *mut c_int,
    ) => NO_CLOCKS;

    /// `fmi3GetShiftDecimal`: no clocks.
    fn fmi3GetShiftDecimal(
        _value_references: *const Fmi3ValueReference,
        _n_value_references: usize,
        _shifts: *mut f64,
    ) => NO_CLOCKS;

    /// `fmi3GetShiftFraction`: no clocks.
    fn fmi3GetShiftFraction(
        _value_references: *const Fmi3ValueReference,
        _n_value_references: usize,
        _counters: *mut u64,
        _resolutions: *mut u64,
    ) => NO_CLOCKS;

    /// `fmi3SetIntervalDecimal`: no clocks.
    fn fmi3SetIntervalDecimal(
        _value_references: *const Fmi3ValueReference,
        _n_value_references: usize,
        _intervals: *const f64,
    ) => NO_CLOCKS;

    /// `fmi3SetIntervalFraction`: no clocks.
    fn fmi3SetIntervalFraction(
        _value_references: *const Fmi3ValueReference,
        _n_value_references: usize,
        _counters: *const u64,
        _resolutions: *const u64,
    ) => NO_CLOCKS;

    /// `fmi3SetShiftDecimal`: no clocks.
    fn fmi3SetShiftDecimal(
        _value_references: *const Fmi3ValueReference,
        _n_value_references: usize,
        _shifts: *const f64,
    ) => NO_CLOCKS;

    /// `fmi3SetShiftFraction`: no clocks.
    fn fmi3SetShiftFraction(
        _value_references: *const Fmi3ValueReference,
        _n_value_references: usize,
        _counters: *const u64,
        _resolutions: *const u64,
    ) => NO_CLOCKS;

    /// `fmi3EvaluateDiscreteStates`: not provided (`providesEvaluateDiscreteStates="false"`).
    fn fmi3EvaluateDiscreteStates()
        => "fmi3EvaluateDiscreteStates (providesEvaluateDiscreteStates is false)";

    /// `fmi3UpdateDiscreteStates`: event mode only.
    fn fmi3UpdateDiscreteStates(
        _discrete_states_need_update: *mut bool,
        _terminate_simulation: *mut bool,
        _nominals_of_continuous_states_changed: *mut bool,
        _values_of_continuous_states_changed: *mut bool,
        _next_event_time_defined: *mut bool,
        _next_event_time: *mut f64,
    ) => NO_EVENT_MODE;
}

// ---------------------------------------------------------------- model exchange

unsupported_functions! {
    /// `fmi3EnterContinuousTimeMode`: model exchange only.
    fn fmi3EnterContinuousTimeMode() => MODEL_EXCHANGE;

    /// `fmi3CompletedIntegratorStep`: model exchange only.
    fn fmi3CompletedIntegratorStep(
        _no_set_fmu_state_prior_to_current_point: bool,
        _enter_event_mode: *mut bool,
        _terminate_simulation: *mut bool,
    ) => MODEL_EXCHANGE;

    /// `fmi3SetTime`: model exchange only.
    fn fmi3SetTime(_time: f64) => MODEL_EXCHANGE;

    /// `fmi3SetContinuousStates`: model exchange only.
    fn fmi3SetContinuousStates(_continuous_states: *const f64, _n_continuous_states: usize)
        => MODEL_EXCHANGE;

    /// `fmi3GetContinuousStateDerivatives`: model exchange only.
    fn fmi3GetContinuousStateDerivatives(_derivatives: *mut f64, _n_continuous_states: usize)
        => MODEL_EXCHANGE;

    /// `fmi3GetEventIndicators`: model exchange only.
    fn fmi3GetEventIndicators(_event_indicators: *mut f64, _n_event_indicators: usize)
        => MODEL_EXCHANGE;

    /// `fmi3GetContinuousStates`: model exchange only.
    fn fmi3GetContinuousStates(_continuous_states: *mut f64, _n_continuous_states: usize)
        => MODEL_EXCHANGE;

    /// `fmi3GetNominalsOfContinuousStates`: model exchange only.
    fn fmi3GetNominalsOfContinuousStates(_nominals: *mut f64, _n_continuous_states: usize)
        => MODEL_EXCHANGE;

    /// `fmi3GetNumberOfEventIndicators`: model exchange only.
    fn fmi3GetNumberOfEventIndicators(_n_event_indicators: *mut usize) => MODEL_EXCHANGE;

    /// `fmi3GetNumberOfContinuousStates`: model exchange only.
    fn fmi3GetNumberOfContinuousStates(_n_continuous_states: *mut usize) => MODEL_EXCHANGE;
}

// ---------------------------------------------------------------- co-simulation

unsupported_functions! {
    /// `fmi3EnterStepMode`: event mode only (without it the FMU is in step mode after
    /// initialization).
    fn fmi3EnterStepMode() => NO_EVENT_MODE;

    /// `fmi3GetOutputDerivatives`: not provided (`maxOutputDerivativeOrder="0"`).
    fn fmi3GetOutputDerivatives(
        _value_references: *const Fmi3ValueReference,
        _n_value_references: usize,
        _orders: *const i32,
        _values: *mut f64,
        _n_values: usize,
    ) => "output derivatives (maxOutputDerivativeOrder is 0)";
}

/// `fmi3DoStep`: n ticks for a step of n ticks from the present time; any other step is
/// refused with the reason logged. Never returns early, asks for no event handling and
/// never terminates the simulation.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
extern "C" fn fmi3DoStep(
    instance: Fmi3Instance,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Fmi3Status {
    guarded(instance, "fmi3DoStep", |inst| {
        let result = inst
            .slave
            .do_step(current_communication_point, communication_step_size);
        // SAFETY: FMI: the four out-arguments are writable (a null one is skipped).
        unsafe {
            write_out(event_handling_needed, false);
            write_out(terminate_simulation, false);
            write_out(early_return, false);
            write_out(last_successful_time, inst.slave.time_s());
        }
        Ok(result?)
    })
}

unsupported_functions! {
    /// `fmi3ActivateModelPartition`: scheduled execution only.
    fn fmi3ActivateModelPartition(_clock_reference: Fmi3ValueReference, _activation_time: f64)
        => "scheduled execution (this is a co-simulation FMU)";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_version_is_fmi3s_and_a_null_instance_is_an_error() {
        // SAFETY: a static NUL-terminated string.
        let v = unsafe { std::ffi::CStr::from_ptr(fmi3GetVersion()) };
        assert_eq!(v.to_str().unwrap(), "3.0");
        assert_eq!(fmi3EnterStepMode(std::ptr::null_mut()), ERROR);
        fmi3FreeInstance(std::ptr::null_mut());
    }
}
