//! Standard output and standard error of the skyloop binaries without the panics of
//! `println!` and `eprintln!`. `skyloop … > /dev/full` or `skyloop … | head -1` must not
//! abort with a panic: a write to standard output returns a typed [`StdoutError`] that the
//! binary turns into its exit status (a closed pipe: quietly 0, as ripgrep does; anything
//! else: one line on stderr and 1), and a write to standard error never fails at all.
//!
//! It lives here because this crate is the one both binaries that print reach: the
//! `skyloop-latency` binary is in it, and the `skyloop` CLI depends on it.

use std::fmt;
use std::io::{self, Write};

/// Why standard output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum StdoutError {
    /// The reader has gone (EPIPE, e.g. `skyloop … | head -1`): nobody reads what
    /// follows, so the program ends quietly (exit status 0).
    #[error("standard output is closed (its reader has gone)")]
    Closed,
    /// Any other failure (ENOSPC on /dev/full, EIO, a closed descriptor, …).
    #[error("cannot write to standard output: {0}")]
    Failed(io::Error),
}

impl From<io::Error> for StdoutError {
    fn from(e: io::Error) -> Self {
        if e.kind() == io::ErrorKind::BrokenPipe {
            Self::Closed
        } else {
            Self::Failed(e)
        }
    }
}

impl StdoutError {
    /// The `StdoutError` somewhere in `error`'s chain of causes, if any.
    pub fn find<'e>(error: &'e (dyn std::error::Error + 'static)) -> Option<&'e StdoutError> {
        std::iter::successors(Some(error), |e| e.source()).find_map(|e| e.downcast_ref())
    }
}

/// Writes `args` to standard output and flushes it, so that a failure is seen here and
/// not lost at exit. Use it through [`say!`](crate::say) and [`say_raw!`](crate::say_raw).
pub fn stdout_fmt(args: fmt::Arguments<'_>) -> Result<(), StdoutError> {
    let mut out = io::stdout().lock();
    out.write_fmt(args)?;
    out.flush()?;
    Ok(())
}

/// Flushes standard output (what another writer, such as clap's help, left buffered).
pub fn flush_stdout() -> Result<(), StdoutError> {
    io::stdout().lock().flush()?;
    Ok(())
}

/// Writes `args` to standard error and flushes it; a failure (stderr closed or full) is
/// ignored, since there is nowhere left to report it. Use it through
/// [`say_err!`](crate::say_err).
pub fn stderr_fmt(args: fmt::Arguments<'_>) {
    let mut err = io::stderr().lock();
    let _ = err.write_fmt(args);
    let _ = err.flush();
}

/// `println!` that returns `Result<(), StdoutError>` instead of panicking:
/// `say!("wrote {}", path.display())?;`.
#[macro_export]
macro_rules! say {
    () => {
        $crate::console::stdout_fmt(::std::format_args!("\n"))
    };
    ($($arg:tt)+) => {
        $crate::console::stdout_fmt(::std::format_args!(
            "{}\n",
            ::std::format_args!($($arg)+)
        ))
    };
}

/// `print!` that returns `Result<(), StdoutError>` instead of panicking (no newline added):
/// `say_raw!("{report}")?;`.
#[macro_export]
macro_rules! say_raw {
    ($($arg:tt)+) => {
        $crate::console::stdout_fmt(::std::format_args!($($arg)+))
    };
}

/// `eprintln!` that never panics: a failure to write standard error is ignored.
#[macro_export]
macro_rules! say_err {
    ($($arg:tt)+) => {
        $crate::console::stderr_fmt(::std::format_args!(
            "{}\n",
            ::std::format_args!($($arg)+)
        ))
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_broken_pipe_is_a_closed_output_and_anything_else_a_failure() {
        let closed = StdoutError::from(io::Error::from(io::ErrorKind::BrokenPipe));
        assert!(matches!(closed, StdoutError::Closed));
        let full = StdoutError::from(io::Error::from_raw_os_error(28));
        assert!(matches!(full, StdoutError::Failed(_)));
        let text = full.to_string();
        assert!(
            text.starts_with("cannot write to standard output: "),
            "{text}"
        );
    }

    #[test]
    fn the_error_is_found_behind_the_errors_that_wrap_it() {
        #[derive(Debug, thiserror::Error)]
        #[error("writing the summary")]
        struct Wrapper(#[source] StdoutError);
        #[derive(Debug, thiserror::Error)]
        #[error("unrelated")]
        struct Unrelated;

        let wrapped = Wrapper(StdoutError::Closed);
        assert!(matches!(
            StdoutError::find(&wrapped),
            Some(StdoutError::Closed)
        ));
        assert!(StdoutError::find(&Unrelated).is_none());
    }
}
