//! The importer's callbacks: FMI 2.0's `fmi2CallbackFunctions` (whose `logger` is a C
//! variadic function: the message always goes through a `"%s"` format, never as the
//! format itself, so a `%` in a message cannot make the importer read arguments that are
//! not there) and FMI 3.0's `fmi3LogMessageCallback`. [`Logger`] keeps what instantiation
//! was given and calls it.
// Calling the importer's function pointers is unsafe; each call says why it is sound.
#![allow(unsafe_code)]

use std::ffi::{c_char, c_int, c_void, CString};

/// `fmi2CallbackLogger`: (componentEnvironment, instanceName, status, category,
/// message, ...).
pub type Fmi2Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

/// `fmi3LogMessageCallback`: (instanceEnvironment, status, category, message).
pub type Fmi3LogMessage = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

/// `fmi2CallbackFunctions` (fmi2FunctionTypes.h; packed to 8, which is natural alignment
/// here).
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    /// `logger`.
    pub logger: Option<Fmi2Logger>,
    /// `allocateMemory` (not used: `canNotUseMemoryManagementFunctions="true"`).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory` (not used).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished` (not used: no asynchronous steps).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    /// `componentEnvironment`, passed back to the logger.
    pub component_environment: *mut c_void,
}

/// How an instance reports to its importer.
#[derive(Debug)]
pub enum Logger {
    /// FMI 2.0's logger, with the environment and the instance's name it is called with.
    Fmi2 {
        /// The callback (may be absent).
        callback: Option<Fmi2Logger>,
        /// `componentEnvironment`.
        environment: *mut c_void,
        /// The instance's name.
        instance_name: CString,
    },
    /// FMI 3.0's log message callback and its environment.
    Fmi3 {
        /// The callback (may be absent).
        callback: Option<Fmi3LogMessage>,
        /// `instanceEnvironment`.
        environment: *mut c_void,
    },
}

/// `text` as a C string: an interior NUL becomes a space.
pub fn c_string(text: &str) -> CString {
    CString::new(text.replace('\0', " ")).expect("no NUL left")
}

impl Logger {
    /// Reports `message` with `status` (an FMI status code) under `category`.
    pub fn log(&self, status: c_int, category: &str, message: &str) {
        let category = c_string(category);
        let message = c_string(message);
        match self {
            Logger::Fmi2 {
                callback: Some(logger),
                environment,
                instance_name,
            } => {
                // SAFETY: the importer gave this logger at fmi2Instantiate for the life of
                // the instance; every pointer argument is a live NUL-terminated string or
                // the importer's own environment, and the one variadic argument is the
                // `char*` the "%s" format asks for.
                unsafe {
                    logger(
                        *environment,
                        instance_name.as_ptr(),
                        status,
                        category.as_ptr(),
                        c"%s".as_ptr(),
                        message.as_ptr(),
                    )
                }
            }
            Logger::Fmi3 {
                callback: Some(log),
                environment,
            } => {
                // SAFETY: the importer gave this callback at instantiation for the life of
                // the instance; the strings are live and NUL-terminated.
                unsafe { log(*environment, status, category.as_ptr(), message.as_ptr()) }
            }
            Logger::Fmi2 { callback: None, .. } | Logger::Fmi3 { callback: None, .. } => {}
        }
    }
}
