//! The live telemetry of running skyloop loops, as `skyloop top` and `skyloop list` show
//! it: every service of a loop publishes its stats once a second (iceoryx2), and this
//! crate reads them — from this machine ([`source::LocalSource`]) or from other hosts'
//! bridges over zenoh ([`remote::ZenohSource`]) — keeps what they mean
//! ([`model::Model`]: staleness, restarts, CPU share, the end-to-end p99 history) and
//! shows it: a ratatui screen ([`view`], driven by [`screen`], chosen by [`top()`]), NDJSON or one document
//! ([`json`]), or the operator's first look ([`list`]).
//!
//! The CLI maps its command line onto [`TopOptions`] or [`ListOptions`] and calls [`top`]
//! or [`list()`]; results go to the `out` writer (standard output), diagnostics — why an
//! instance cannot be read, which root was chosen — to `diagnostics` (standard error).

pub mod error;
pub mod json;
pub mod list;
pub mod model;
pub mod remote;
pub mod screen;
pub mod source;
pub mod top;
pub mod view;

pub use error::TelemetryError;
pub use list::{list, ListOptions};
pub use top::{top, TopOptions, TopOutput};

use std::io::Write;

/// Writes `args` to `out` and flushes it, so that a failure is seen here (a closed pipe).
pub(crate) fn write_out(
    out: &mut dyn Write,
    args: std::fmt::Arguments<'_>,
) -> Result<(), TelemetryError> {
    out.write_fmt(args).map_err(TelemetryError::Output)?;
    out.flush().map_err(TelemetryError::Output)
}

/// One line on `diagnostics`; a failure to write it is ignored (nowhere left to say it).
pub(crate) fn say_diagnostic(diagnostics: &mut dyn Write, args: std::fmt::Arguments<'_>) {
    let _ = writeln!(diagnostics, "{args}");
    let _ = diagnostics.flush();
}
