//! The co-simulation state machine both slaves share: instantiated → initialization mode →
//! step mode → terminated, and `reset` back to instantiated. Each call names itself and
//! the states it is allowed in; a call in any other state is refused with both named and
//! leaves the state as it was. (FMI lets an FMU enter an error state after a refused call;
//! these slaves stay usable instead, which no importer can tell from the stricter
//! behaviour.)

use crate::error::SlaveError;

/// Where an FMU instance is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiState {
    /// After instantiation or reset: parameters, inputs and the experiment can be set.
    Instantiated,
    /// Between enter and exit of initialization mode: parameters and inputs can be set,
    /// outputs read.
    InitializationMode,
    /// After initialization: `doStep`, inputs set, outputs read.
    StepMode,
    /// After `terminate`: outputs can still be read.
    Terminated,
}

impl FmiState {
    /// Its position in a serialised state.
    pub fn code(self) -> u8 {
        match self {
            FmiState::Instantiated => 0,
            FmiState::InitializationMode => 1,
            FmiState::StepMode => 2,
            FmiState::Terminated => 3,
        }
    }

    /// The state of code `c` ([`FmiState::code`]).
    pub fn from_code(c: u8) -> Option<Self> {
        [
            FmiState::Instantiated,
            FmiState::InitializationMode,
            FmiState::StepMode,
            FmiState::Terminated,
        ]
        .into_iter()
        .find(|s| s.code() == c)
    }
}

impl std::fmt::Display for FmiState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FmiState::Instantiated => "the instantiated state",
            FmiState::InitializationMode => "initialization mode",
            FmiState::StepMode => "step mode",
            FmiState::Terminated => "the terminated state",
        })
    }
}

/// A call of the FMI interface that depends on the state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Call {
    /// `fmi2SetupExperiment` (FMI 3.0 passes the same in `fmi3EnterInitializationMode`).
    SetupExperiment,
    /// Enter initialization mode.
    EnterInitializationMode,
    /// Exit initialization mode.
    ExitInitializationMode,
    /// Set an input.
    SetInput,
    /// Set a fixed parameter.
    SetParameter,
    /// Read any variable.
    Get,
    /// `doStep`.
    DoStep,
    /// `terminate`.
    Terminate,
}

impl Call {
    /// The call's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Call::SetupExperiment => "setting up the experiment",
            Call::EnterInitializationMode => "entering initialization mode",
            Call::ExitInitializationMode => "exiting initialization mode",
            Call::SetInput => "setting an input",
            Call::SetParameter => "setting a fixed parameter",
            Call::Get => "reading a variable",
            Call::DoStep => "doStep",
            Call::Terminate => "terminate",
        }
    }

    /// The state the call leaves the instance in, for the calls that move it on.
    fn leads_to(self) -> Option<FmiState> {
        match self {
            Call::EnterInitializationMode => Some(FmiState::InitializationMode),
            Call::ExitInitializationMode => Some(FmiState::StepMode),
            Call::Terminate => Some(FmiState::Terminated),
            Call::SetupExperiment
            | Call::SetInput
            | Call::SetParameter
            | Call::Get
            | Call::DoStep => None,
        }
    }

    fn allowed_in(self, s: FmiState) -> bool {
        use FmiState::*;
        match self {
            Call::SetupExperiment | Call::EnterInitializationMode => s == Instantiated,
            Call::ExitInitializationMode => s == InitializationMode,
            Call::SetInput => matches!(s, Instantiated | InitializationMode | StepMode),
            Call::SetParameter => matches!(s, Instantiated | InitializationMode),
            Call::Get => matches!(s, InitializationMode | StepMode | Terminated),
            Call::DoStep | Call::Terminate => s == StepMode,
        }
    }
}

/// Checks that `call` is allowed in state `s`.
pub fn check(call: Call, s: FmiState) -> Result<(), SlaveError> {
    if call.allowed_in(s) {
        Ok(())
    } else {
        Err(SlaveError::NotAllowed {
            call: call.name(),
            state: s,
        })
    }
}

/// Makes `call` in `*state`: refused (the state unchanged) unless [`check`] allows it,
/// else `*state` is moved on to where the call leads (enter and exit initialization mode,
/// terminate).
pub fn advance(call: Call, state: &mut FmiState) -> Result<(), SlaveError> {
    check(call, *state)?;
    if let Some(next) = call.leads_to() {
        *state = next;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_life_cycle_allows_what_fmi_allows() {
        use FmiState::*;
        assert!(check(Call::DoStep, StepMode).is_ok());
        assert!(check(Call::DoStep, InitializationMode).is_err());
        assert!(check(Call::SetParameter, StepMode).is_err());
        assert!(check(Call::SetInput, StepMode).is_ok());
        assert!(check(Call::Get, Instantiated).is_err());
        assert!(check(Call::Get, Terminated).is_ok());
        let e = check(Call::Terminate, Instantiated)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "terminate is not allowed in the instantiated state");
    }

    #[test]
    fn advance_moves_on_only_when_allowed() {
        use FmiState::*;
        let mut s = Instantiated;
        advance(Call::EnterInitializationMode, &mut s).unwrap();
        assert_eq!(s, InitializationMode);
        assert!(advance(Call::Terminate, &mut s).is_err());
        assert_eq!(s, InitializationMode);
        advance(Call::ExitInitializationMode, &mut s).unwrap();
        assert_eq!(s, StepMode);
        advance(Call::SetInput, &mut s).unwrap();
        assert_eq!(s, StepMode);
        advance(Call::Terminate, &mut s).unwrap();
        assert_eq!(s, Terminated);
    }

    #[test]
    fn codes_round_trip() {
        for s in [
            FmiState::Instantiated,
            FmiState::InitializationMode,
            FmiState::StepMode,
            FmiState::Terminated,
        ] {
            assert_eq!(FmiState::from_code(s.code()), Some(s));
        }
        assert_eq!(FmiState::from_code(9), None);
    }
}
