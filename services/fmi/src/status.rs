//! The status an FMI function returns, for both standards (FMI 2.0's six values include
//! FMI 3.0's five), and how a step judges it.

use std::fmt;

/// An FMI status code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiStatus {
    /// `fmi2OK` / `fmi3OK`.
    Ok,
    /// `fmi2Warning` / `fmi3Warning`: counts as OK, but is noted.
    Warning,
    /// `fmi2Discard` / `fmi3Discard`.
    Discard,
    /// `fmi2Error` / `fmi3Error`: the instance may only be freed (or reset).
    Error,
    /// `fmi2Fatal` / `fmi3Fatal`: every instance of the FMU is corrupted; the standard
    /// forbids any further call into any of them.
    Fatal,
    /// `fmi2Pending` (FMI 2.0 asynchronous steps, which skyloop never requests).
    Pending,
    /// A value outside the standard's enumeration.
    Unknown(i32),
}

impl FmiStatus {
    /// The status of FMI 2.0's `fmi2Status` value `code`.
    pub fn from_fmi2(code: i32) -> Self {
        match code {
            0 => Self::Ok,
            1 => Self::Warning,
            2 => Self::Discard,
            3 => Self::Error,
            4 => Self::Fatal,
            5 => Self::Pending,
            other => Self::Unknown(other),
        }
    }

    /// The status of FMI 3.0's `fmi3Status` value `code` (no Pending in FMI 3.0).
    pub fn from_fmi3(code: i32) -> Self {
        match code {
            5 => Self::Unknown(5),
            other => Self::from_fmi2(other),
        }
    }

    /// OK or Warning: the call did what was asked.
    pub fn is_ok(self) -> bool {
        matches!(self, Self::Ok | Self::Warning)
    }
}

impl fmt::Display for FmiStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Ok => f.write_str("OK"),
            Self::Warning => f.write_str("Warning"),
            Self::Discard => f.write_str("Discard"),
            Self::Error => f.write_str("Error"),
            Self::Fatal => f.write_str("Fatal"),
            Self::Pending => f.write_str("Pending"),
            Self::Unknown(code) => write!(f, "the unknown status {code}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_map_per_standard() {
        assert_eq!(FmiStatus::from_fmi2(3), FmiStatus::Error);
        assert_eq!(FmiStatus::from_fmi2(5), FmiStatus::Pending);
        assert_eq!(FmiStatus::from_fmi3(5), FmiStatus::Unknown(5));
        assert_eq!(FmiStatus::from_fmi3(4), FmiStatus::Fatal);
        assert!(FmiStatus::Warning.is_ok());
        assert!(!FmiStatus::Discard.is_ok());
        assert_eq!(FmiStatus::Unknown(9).to_string(), "the unknown status 9");
    }
}
