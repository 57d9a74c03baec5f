//! The configuration error and the validator that produces it.
//!
//! serde does not keep source positions, so semantic errors (a negative mass, a NaN) find
//! their line by looking the field path up in the source text ([`super::locate`]). Parse
//! errors come with ron's position; the field is recovered from the text at that position.
//! Whatever an error echoes (a file name, a token, a value) is cut to runs of at most 80
//! characters when it is shown ([`super::cut_long_runs`]).

use super::cut::{cut_long_runs, short_number as n};
use super::locate::{field_before, locate_field};

/// An error in a configuration file. Every variant names the file; all but `Read` name the
/// line and, where one is involved, the field.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: cannot read the file", cut_long_runs(.file))]
    Read {
        /// Path of the file.
        file: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A scenario name that is neither built in nor an existing file.
    #[error(
        "{}: not a built-in scenario ({}) and no such file",
        cut_long_runs(.name),
        cut_long_runs(.known)
    )]
    UnknownScenario {
        /// What was asked for.
        name: String,
        /// The built-in names, comma-separated.
        known: String,
    },
    /// The file is not valid RON for the schema: a syntax error, a missing or unknown
    /// field, or a value of the wrong type.
    #[error(
        "{}:{line}:{column}: {}{}",
        cut_long_runs(.file),
        field_prefix(.field),
        cut_long_runs(.message)
    )]
    Parse {
        /// Path of the file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The field involved, when one can be named.
        field: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// The file parsed but a value breaks a rule (range, finiteness, consistency).
    #[error(
        "{}:{line}: field `{}`: {}",
        cut_long_runs(.file),
        cut_long_runs(.field),
        cut_long_runs(.message)
    )]
    Invalid {
        /// Path of the file.
        file: String,
        /// 1-based line of the field (of the enclosing item if the field is absent).
        line: usize,
        /// Dotted path of the field, e.g. `body.sprung_mass_kg`.
        field: String,
        /// What is wrong.
        message: String,
    },
}

fn field_prefix(field: &Option<String>) -> String {
    match field {
        Some(f) => format!("field `{}`: ", cut_long_runs(f)),
        None => String::new(),
    }
}

impl ConfigError {
    /// The field named by the error, if any.
    pub fn field(&self) -> Option<&str> {
        match self {
            ConfigError::Read { .. } | ConfigError::UnknownScenario { .. } => None,
            ConfigError::Parse { field, .. } => field.as_deref(),
            ConfigError::Invalid { field, .. } => Some(field),
        }
    }

    /// The 1-based line named by the error, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            ConfigError::Read { .. } | ConfigError::UnknownScenario { .. } => None,
            ConfigError::Parse { line, .. } | ConfigError::Invalid { line, .. } => Some(*line),
        }
    }

    pub(super) fn from_ron(file: &str, source: &str, e: ron::error::SpannedError) -> Self {
        let line = e.span.end.line.max(1);
        let column = e.span.end.col.max(1);
        let field = match &e.code {
            // ron names the enclosing struct type in its message; the field is the key.
            ron::Error::MissingStructField { field, .. } => Some((*field).to_string()),
            ron::Error::NoSuchStructField { found, .. } => Some(found.clone()),
            _ => field_before(source, line, column),
        };
        // ron echoes identifiers and strings whole; keep no more than a message shows.
        ConfigError::Parse {
            file: file.to_string(),
            line,
            column,
            field: field.map(|f| cut_long_runs(&f).into_owned()),
            message: cut_long_runs(&e.code.to_string()).into_owned(),
        }
    }

    /// The error for the value at dotted field `path` of the configuration `source` read
    /// from `file`: its line is looked up in the text (the line of the deepest enclosing
    /// field found when the field itself is absent; 1 when nothing is found).
    pub(super) fn invalid_at(file: &str, source: &str, path: &str, message: String) -> Self {
        ConfigError::Invalid {
            file: file.to_string(),
            line: line_of_field(source, path).unwrap_or(1),
            field: path.to_string(),
            message,
        }
    }
}

/// 1-based line of the dotted field `path` (`road.amplitude_m`, `faults[1].until_s`) in
/// `source`, or of its deepest enclosing field that is present.
pub(super) fn line_of_field(source: &str, path: &str) -> Option<usize> {
    let parts: Vec<&str> = path.split('.').collect();
    locate_field(source, &parts)
}

/// Collects the first semantic error while a config walks its rules.
pub struct Validator<'a> {
    file: &'a str,
    source: &'a str,
    first_error: Option<ConfigError>,
}

impl<'a> Validator<'a> {
    pub(super) fn new(file: &'a str, source: &'a str) -> Self {
        Self {
            file,
            source,
            first_error: None,
        }
    }

    pub(super) fn finish(self) -> Result<(), ConfigError> {
        match self.first_error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Records an error at `path` (dotted field path) unless one was recorded already.
    pub fn fail(&mut self, path: &str, message: impl Into<String>) {
        if self.first_error.is_some() {
            return;
        }
        self.first_error = Some(ConfigError::invalid_at(
            self.file,
            self.source,
            path,
            message.into(),
        ));
    }

    /// `value` must be finite.
    pub fn finite(&mut self, path: &str, value: f64) -> bool {
        if !value.is_finite() {
            self.fail(path, format!("must be a finite number, got {}", n(value)));
            return false;
        }
        true
    }

    /// `value` must be finite and > 0.
    pub fn positive(&mut self, path: &str, value: f64) {
        if self.finite(path, value) && value <= 0.0 {
            self.fail(path, format!("must be positive, got {}", n(value)));
        }
    }

    /// `value` must be finite and ≥ 0.
    pub fn non_negative(&mut self, path: &str, value: f64) {
        if self.finite(path, value) && value < 0.0 {
            self.fail(path, format!("must not be negative, got {}", n(value)));
        }
    }

    /// `value` must be finite, > 0 and ≤ `max`; `why` says where the bound comes from.
    pub fn positive_up_to(&mut self, path: &str, value: f64, max: f64, why: &str) {
        if self.finite(path, value) && !(value > 0.0 && value <= max) {
            self.fail(
                path,
                format!("must be within (0, {}] ({why}), got {}", n(max), n(value)),
            );
        }
    }

    /// `value` must be finite and within `[lo, hi]`.
    pub fn within(&mut self, path: &str, value: f64, lo: f64, hi: f64) {
        if self.finite(path, value) && !(lo..=hi).contains(&value) {
            self.fail(
                path,
                format!("must be within [{}, {}], got {}", n(lo), n(hi), n(value)),
            );
        }
    }
}
