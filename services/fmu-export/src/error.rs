//! The errors of this crate: [`SlaveError`], why a slave refused a call (the binary logs
//! it through the importer's logger and returns an error status), and [`ExportError`],
//! why an FMU could not be written. A slave error carries numbers and static text only, so
//! that building one costs nothing on the real-time path; its message is formatted only
//! when it is logged.

use crate::state_machine::FmiState;
use std::path::PathBuf;

/// Why a slave refused a call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SlaveError {
    /// The call is not allowed in the present state.
    #[error("{call} is not allowed in {state}")]
    NotAllowed {
        /// What was called.
        call: &'static str,
        /// The state the FMU is in.
        state: FmiState,
    },
    /// No variable has this value reference.
    #[error("value reference {vr} is not a variable of this FMU")]
    UnknownValueReference {
        /// The value reference.
        vr: u32,
    },
    /// The variable exists but has another type.
    #[error(
        "value reference {vr} is not a{} {wanted} variable",
        if starts_with_vowel(.wanted) { "n" } else { "" }
    )]
    WrongType {
        /// The value reference.
        vr: u32,
        /// The type the call reads or writes.
        wanted: &'static str,
    },
    /// The variable cannot be set (an output, or a fixed parameter after initialization).
    #[error("value reference {vr} cannot be set: {why}")]
    NotSettable {
        /// The value reference.
        vr: u32,
        /// Why not.
        why: &'static str,
    },
    /// The communication step is not a positive whole number of ticks.
    #[error(
        "communication step {step_s} s is not a positive whole number of ticks of {tick_s} s \
         (the FMU steps its model tick by tick)"
    )]
    StepSize {
        /// The step asked for, s.
        step_s: f64,
        /// The tick, s.
        tick_s: f64,
    },
    /// The step does not start at the FMU's present time.
    #[error(
        "currentCommunicationPoint {given_s} s is not the FMU's present time {present_s} s \
         (restore an FMU state to go back)"
    )]
    CommunicationPoint {
        /// The time given, s.
        given_s: f64,
        /// The FMU's time, s.
        present_s: f64,
    },
    /// A start or stop time the FMU cannot run with.
    #[error("{what} {time_s} s refused: {why}")]
    Experiment {
        /// `startTime` or `stopTime`.
        what: &'static str,
        /// The time given, s.
        time_s: f64,
        /// Why.
        why: &'static str,
    },
    /// A parameter's value is refused.
    #[error("parameter `{name}`: {reason}")]
    Parameter {
        /// The parameter's name.
        name: &'static str,
        /// What is wrong with its value.
        reason: String,
    },
    /// A batch whose number of values differs from its number of value references.
    #[error("{vrs} value references but {values} values")]
    ValueCount {
        /// Value references given.
        vrs: usize,
        /// Values given.
        values: usize,
    },
    /// An FMU state that cannot be restored or read here.
    #[error("FMU state refused: {0}")]
    State(&'static str),
    /// What the FMU does not provide.
    #[error("not supported by this FMU: {0}")]
    NotSupported(&'static str),
}

fn starts_with_vowel(s: &str) -> bool {
    s.starts_with(['A', 'E', 'I', 'O', 'U'])
}

/// Why an FMU could not be exported. Each names the file or the configuration involved.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The vehicle or sensor configuration breaks a rule.
    #[error("the {what} cannot be exported: {source}")]
    Config {
        /// `vehicle configuration` or `sensor configuration`.
        what: &'static str,
        /// The rule broken (boxed: it is large and errors are rare).
        source: Box<skyloop_shared_types::ConfigError>,
    },
    /// The vehicle model cannot be built from the configuration.
    #[error("the vehicle model cannot be built: {0}")]
    Model(#[from] skyloop_model::ModelError),
    /// The sensors cannot be built from the configuration.
    #[error("the sensor configuration cannot be used: {0}")]
    Sensors(String),
    /// A configuration cannot be written as RON.
    #[error("cannot write the {what} as RON: {reason}")]
    Serialize {
        /// What was written.
        what: &'static str,
        /// ron's message.
        reason: String,
    },
    /// The FMU binary cannot be read.
    #[error("cannot read the FMU binary {}: {source}", path.display())]
    ReadBinary {
        /// The binary's path.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The FMU binary is not a Linux shared library.
    #[error(
        "{} is not an ELF shared library (build skyloop-fmu-binary: it is \
         target/<profile>/libskyloop_fmu.so)",
        path.display()
    )]
    NotSharedLibrary {
        /// The binary's path.
        path: PathBuf,
    },
    /// The FMU archive cannot be written.
    #[error("cannot write the FMU {}: {source}", path.display())]
    Write {
        /// The archive's path.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The archive could not be assembled.
    #[error("cannot write the FMU {}: {source}", path.display())]
    Zip {
        /// The archive's path.
        path: PathBuf,
        /// zip's error.
        source: zip::result::ZipError,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_read_as_sentences() {
        assert_eq!(
            SlaveError::WrongType {
                vr: 3,
                wanted: "Integer"
            }
            .to_string(),
            "value reference 3 is not an Integer variable"
        );
        assert_eq!(
            SlaveError::WrongType {
                vr: 3,
                wanted: "Real"
            }
            .to_string(),
            "value reference 3 is not a Real variable"
        );
        assert_eq!(
            SlaveError::NotSupported("model exchange").to_string(),
            "not supported by this FMU: model exchange"
        );
    }
}
