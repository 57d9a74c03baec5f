//! The supervisor's own warnings (a child that ended early, a pipe left open, a clean-up
//! that failed): one line each on standard error, where the children's lines go too. A
//! failure to write standard error is ignored: there is nowhere left to say it.

use std::fmt;
use std::io::{self, Write};

/// Writes `message` and a newline to standard error, in one write under its lock.
pub(crate) fn warn(message: fmt::Arguments<'_>) {
    let line = format!("{message}\n");
    let mut err = io::stderr().lock();
    let _ = err.write_all(line.as_bytes());
    let _ = err.flush();
}
