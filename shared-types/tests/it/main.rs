//! The configuration crate's integration tests, one test binary: the errors a
//! configuration is refused with ([`config_errors`]) and the limits of every field
//! ([`config_limits`]).

mod config_errors;
mod config_limits;
