//! A validated configuration together with where it came from and its text.
//!
//! A rule that spans two files (the loop's safe current against the vehicle's i_max, a
//! scenario's road against the vehicle's static equilibrium) is checked after both are
//! loaded, and its error must still name the file, the line and the field of the
//! offending value. [`Loaded`] keeps what that needs: the origin and the source text.

use super::error::{line_of_field, ConfigError};
use std::ops::{Deref, DerefMut};
use std::sync::Arc;

/// A configuration value that passed its own rules, with the file (or `embedded:` name)
/// it was read from and that file's text. Dereferences to the value.
#[derive(Debug, Clone)]
pub struct Loaded<T> {
    /// The configuration.
    pub value: T,
    origin: String,
    source: Arc<str>,
}

impl<T> Loaded<T> {
    /// `value`, which was parsed from `source` read from `origin`.
    pub fn new(value: T, origin: impl Into<String>, source: impl Into<Arc<str>>) -> Self {
        Self {
            value,
            origin: origin.into(),
            source: source.into(),
        }
    }

    /// The path or `embedded:` name it was read from.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The text it was parsed from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// 1-based line of the dotted field `field` in the source (or of its deepest
    /// enclosing field present), if any is found.
    pub fn line_of(&self, field: &str) -> Option<usize> {
        line_of_field(&self.source, field)
    }

    /// The error for the value at dotted field `field` (`safe_current_a`,
    /// `road.amplitude_m`): names this file, the field's line and the field.
    pub fn invalid(&self, field: &str, message: impl Into<String>) -> ConfigError {
        ConfigError::invalid_at(&self.origin, &self.source, field, message.into())
    }

    /// The configuration without its origin.
    pub fn into_inner(self) -> T {
        self.value
    }
}

impl<T> Deref for Loaded<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.value
    }
}

impl<T> DerefMut for Loaded<T> {
    /// A command-line override changes the value; errors still point at the field's line.
    fn deref_mut(&mut self) -> &mut T {
        &mut self.value
    }
}
