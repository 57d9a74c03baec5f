//! One FMU instance as the C functions see it: the slave of its baked configuration, the
//! importer's logger, the strings a `GetString` last returned (valid until the next one),
//! and whether a panic has left it unusable. Instantiation reads and checks the baked
//! configuration and the importer's token; everything here is safe Rust — the pointers
//! are turned into slices and strings in `ffi.rs` before they reach it.

use crate::callbacks::{c_string, Logger};
use crate::ffi::{ERROR, OK};
use crate::resources::{read_baked, ResourceError};
use skyloop_fmu_export::model_description::LOG_CATEGORIES;
use skyloop_fmu_export::{instantiate, CoSimulationSlave, FmiVersion, SlaveError};
use std::ffi::{c_int, CString};
use std::path::PathBuf;

/// The category of errors (always reported when there is a logger).
const ERRORS: &str = LOG_CATEGORIES[0].0;
/// The category of life-cycle events (reported when logging is on).
const EVENTS: &str = LOG_CATEGORIES[1].0;

/// Why a call failed.
#[derive(Debug, thiserror::Error)]
pub enum CallError {
    /// The slave refused it.
    #[error(transparent)]
    Slave(#[from] SlaveError),
    /// A pointer argument that must not be null was.
    #[error("the argument `{0}` is a null pointer")]
    Null(&'static str),
    /// A string argument is not UTF-8.
    #[error("the argument `{0}` is not UTF-8")]
    NotUtf8(&'static str),
    /// FMI 3.0's `nValues` differs from the number of scalar variables asked for.
    #[error("nValues is {values} for {vrs} scalar variables (this FMU has no arrays)")]
    ValueCount {
        /// nValueReferences.
        vrs: usize,
        /// nValues.
        values: usize,
    },
    /// A serialisation buffer too small for the state.
    #[error("the buffer holds {have} bytes, the serialised state needs {need}")]
    BufferTooSmall {
        /// Bytes needed.
        need: usize,
        /// Bytes given.
        have: usize,
    },
    /// A category `fmi2SetDebugLogging` does not know.
    #[error("unknown log category `{0}` (this FMU has logStatusError and logEvents)")]
    UnknownCategory(String),
    /// An earlier call panicked.
    #[error("an earlier call failed with an internal error; reset or free the instance")]
    Poisoned,
}

/// A live FMU instance.
pub struct Instance {
    name: String,
    /// The slave.
    pub slave: Box<dyn CoSimulationSlave>,
    logger: Logger,
    events_on: bool,
    /// What the last `GetString` returned.
    strings: Vec<CString>,
    poisoned: bool,
}

/// What an importer passes to instantiate an FMU.
pub struct Instantiation<'a> {
    /// The FMI version of the entry point called.
    pub fmi: FmiVersion,
    /// instanceName.
    pub name: &'a str,
    /// fmuGUID / instantiationToken.
    pub token: &'a str,
    /// The resources directory, or why it is not known.
    pub resources: Result<PathBuf, ResourceError>,
    /// loggingOn.
    pub logging_on: bool,
}

/// Why an instance could not be created (logged; the importer gets NULL).
#[derive(Debug, thiserror::Error)]
enum InstantiateFailure {
    #[error(transparent)]
    Resources(#[from] ResourceError),
    #[error("this is an {baked} FMU, instantiated through the {called} functions")]
    Version {
        baked: FmiVersion,
        called: FmiVersion,
    },
    #[error(
        "the {what} `{given}` does not match this FMU's `{baked}` (resources/skyloop-fmu.ron)"
    )]
    Token {
        what: &'static str,
        given: String,
        baked: String,
    },
    #[error(transparent)]
    Slave(#[from] skyloop_fmu_export::InstantiateError),
}

/// A new instance for `request`, or `None` after logging why not through `logger`.
pub fn create(request: Instantiation<'_>, logger: Logger) -> Option<Box<Instance>> {
    crate::panics::install_quiet_hook();
    let Instantiation {
        fmi,
        name,
        token,
        resources,
        logging_on,
    } = request;
    match build(fmi, token, resources) {
        Ok(slave) => {
            let instance = Box::new(Instance {
                name: name.to_string(),
                slave,
                logger,
                events_on: logging_on,
                strings: Vec::new(),
                poisoned: false,
            });
            instance.event(&format!(
                "instantiated {} ({fmi}), token {token}",
                instance.slave.kind().model_identifier(),
            ));
            Some(instance)
        }
        Err(e) => {
            logger.log(ERROR, ERRORS, &format!("{name}: cannot instantiate: {e}"));
            None
        }
    }
}

/// The slave of the FMU whose resources are `resources`, checked against the entry
/// point's version and the importer's token.
fn build(
    fmi: FmiVersion,
    token: &str,
    resources: Result<PathBuf, ResourceError>,
) -> Result<Box<dyn CoSimulationSlave>, InstantiateFailure> {
    let baked = read_baked(&resources?)?;
    if baked.fmi != fmi {
        return Err(InstantiateFailure::Version {
            baked: baked.fmi,
            called: fmi,
        });
    }
    if token != baked.token {
        return Err(InstantiateFailure::Token {
            what: match fmi {
                FmiVersion::V2 => "GUID",
                FmiVersion::V3 => "instantiationToken",
            },
            given: token.to_string(),
            baked: baked.token.clone(),
        });
    }
    Ok(instantiate(&baked)?)
}

impl Instance {
    /// Runs `body` as call `call` ([`crate::ffi::guarded`]'s safe half): refused after a
    /// panic unless it is a reset; an error is logged. Allocates nothing when `body`
    /// succeeds without allocating.
    pub fn call(
        &mut self,
        call: &'static str,
        body: impl FnOnce(&mut Self) -> Result<(), CallError>,
    ) -> c_int {
        let result = if self.poisoned && !call.ends_with("Reset") {
            Err(CallError::Poisoned)
        } else {
            body(self)
        };
        match result {
            Ok(()) => OK,
            Err(e) => {
                self.error(call, &e);
                ERROR
            }
        }
    }

    /// Logs that `call` panicked with `message` and refuses further calls until a reset.
    pub fn poison(&mut self, call: &'static str, message: &str) {
        self.poisoned = true;
        self.logger
            .log(ERROR, ERRORS, &format!("{call}: {message}"));
    }

    /// Back to the instantiated state, usable again after a panic.
    pub fn reset(&mut self) {
        self.slave.reset();
        self.strings.clear();
        self.poisoned = false;
        self.event("reset");
    }

    /// Exit initialization mode (both versions): the slave checks its parameters and
    /// enters step mode, and the event is logged.
    pub fn exit_initialization_mode(&mut self) -> Result<(), CallError> {
        self.slave.exit_initialization_mode()?;
        self.event("initialized");
        Ok(())
    }

    /// Terminate (both versions), the event logged.
    pub fn terminate(&mut self) -> Result<(), CallError> {
        self.slave.terminate()?;
        self.event("terminated");
        Ok(())
    }

    /// Logs a refused call.
    pub fn error(&self, call: &'static str, e: &CallError) {
        self.logger.log(ERROR, ERRORS, &format!("{call}: {e}"));
    }

    /// Logs a life-cycle event when logging is on.
    pub fn event(&self, message: &str) {
        if self.events_on {
            self.logger
                .log(OK, EVENTS, &format!("{}: {message}", self.name));
        }
    }

    /// `fmi2SetDebugLogging` / `fmi3SetDebugLogging`: no categories sets all; errors are
    /// reported whatever is set (`logStatusError` is accepted and always on).
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<(), CallError> {
        for c in categories {
            if !LOG_CATEGORIES.iter().any(|(name, _)| name == c) {
                return Err(CallError::UnknownCategory(c.to_string()));
            }
        }
        if categories.is_empty() || categories.contains(&EVENTS) {
            self.events_on = on;
        }
        Ok(())
    }

    /// Reads String variables into strings kept until the next call of this.
    pub fn get_strings(&mut self, vrs: &[u32]) -> Result<&[CString], CallError> {
        self.strings.clear();
        for &vr in vrs {
            let s = c_string(self.slave.get_string(vr)?);
            self.strings.push(s);
        }
        Ok(&self.strings)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        self.event("freed");
    }
}
