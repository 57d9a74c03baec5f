//! What differs between FMI 2.0 and FMI 3.0 for the code written once for both
//! ([`super::instance`], [`super::states`]): the names of the functions both versions
//! have, side by side in one table ([`NAMES`]), and, per version, the types of the
//! functions whose C types differ and the status codes ([`Version`], implemented by
//! [`super::fmi2`] and [`super::fmi3`]).

use super::{symbol_name, Missing, Wants};
use crate::{FmiStatus, FmiVersion};
use libloading::os::unix::Library;
use std::ffi::{c_int, CStr};
use std::fmt::Debug;

/// One function's exported name in FMI 2.0 and in FMI 3.0.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Name(&'static CStr, &'static CStr);

impl Name {
    fn of<V: Version>(self) -> &'static CStr {
        match V::FMI {
            FmiVersion::Fmi2 => self.0,
            FmiVersion::Fmi3 => self.1,
        }
    }

    /// The symbol to resolve in version `V` (NUL-terminated).
    pub(super) fn symbol<V: Version>(self) -> &'static [u8] {
        self.of::<V>().to_bytes_with_nul()
    }

    /// The name in version `V`, for messages.
    pub(super) fn text<V: Version>(self) -> &'static str {
        symbol_name(self.symbol::<V>())
    }
}

/// The functions both versions have whose C types are the same but for the version's
/// own types ([`Version`]).
pub(crate) struct Names {
    pub instantiate: Name,
    pub free_instance: Name,
    pub exit_initialization_mode: Name,
    pub terminate: Name,
    pub get_f64: Name,
    pub set_f64: Name,
    pub do_step: Name,
    pub get_state: Name,
    pub set_state: Name,
    pub free_state: Name,
    pub serialized_state_size: Name,
    pub serialize_state: Name,
    pub deserialize_state: Name,
}

/// Their names, FMI 2.0's first.
pub(crate) const NAMES: Names = Names {
    instantiate: Name(c"fmi2Instantiate", c"fmi3InstantiateCoSimulation"),
    free_instance: Name(c"fmi2FreeInstance", c"fmi3FreeInstance"),
    exit_initialization_mode: Name(c"fmi2ExitInitializationMode", c"fmi3ExitInitializationMode"),
    terminate: Name(c"fmi2Terminate", c"fmi3Terminate"),
    get_f64: Name(c"fmi2GetReal", c"fmi3GetFloat64"),
    set_f64: Name(c"fmi2SetReal", c"fmi3SetFloat64"),
    do_step: Name(c"fmi2DoStep", c"fmi3DoStep"),
    get_state: Name(c"fmi2GetFMUstate", c"fmi3GetFMUState"),
    set_state: Name(c"fmi2SetFMUstate", c"fmi3SetFMUState"),
    free_state: Name(c"fmi2FreeFMUstate", c"fmi3FreeFMUState"),
    serialized_state_size: Name(c"fmi2SerializedFMUstateSize", c"fmi3SerializedFMUStateSize"),
    serialize_state: Name(c"fmi2SerializeFMUstate", c"fmi3SerializeFMUState"),
    deserialize_state: Name(c"fmi2DeSerializeFMUstate", c"fmi3DeserializeFMUState"),
};

/// One FMI version, as far as it differs from the other.
///
/// # Safety
/// Each associated function-pointer type must be the type the version's header declares
/// for the function of that name in [`NAMES`], and `resolve_initialization` and
/// `resolve_setters` must resolve each symbol as its header type.
pub(crate) unsafe trait Version: Debug + Clone + Copy + 'static {
    /// Which it is.
    const FMI: FmiVersion;
    /// `fmi2Instantiate` / `fmi3InstantiateCoSimulation`.
    type Instantiate: Copy + Debug;
    /// What entering initialization mode calls.
    type Initialization: Copy + Debug;
    /// GetReal / GetFloat64.
    type GetF64: Copy + Debug;
    /// SetReal / SetFloat64.
    type SetF64: Copy + Debug;
    /// DoStep.
    type DoStep: Copy + Debug;
    /// The optional setters of the other parameter types.
    type Setters: Copy + Debug;
    /// What else the instance was given and must outlive it (FMI 2.0's callback table).
    type Kept;
    /// The status a function returned.
    fn status(code: c_int) -> FmiStatus;
    /// Resolves [`Version::Initialization`] (after FreeInstance, before
    /// ExitInitializationMode).
    fn resolve_initialization(lib: &Library) -> Result<Self::Initialization, Missing>;
    /// Resolves the setters `wants` asks for (after DoStep).
    fn resolve_setters(lib: &Library, wants: Wants) -> Result<Self::Setters, Missing>;
}

#[cfg(test)]
mod tests {
    use super::super::{fmi2::Fmi2, fmi3::Fmi3};
    use super::*;

    #[test]
    fn each_version_resolves_its_own_spelling() {
        assert_eq!(NAMES.get_state.text::<Fmi2>(), "fmi2GetFMUstate");
        assert_eq!(NAMES.get_state.text::<Fmi3>(), "fmi3GetFMUState");
        assert_eq!(
            NAMES.deserialize_state.text::<Fmi2>(),
            "fmi2DeSerializeFMUstate"
        );
        assert_eq!(
            NAMES.instantiate.symbol::<Fmi3>(),
            b"fmi3InstantiateCoSimulation\0"
        );
        assert_eq!(NAMES.get_f64.text::<Fmi2>(), "fmi2GetReal");
    }
}
