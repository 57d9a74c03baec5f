//! The two FMI versions an FMU can be exported for, and what differs between them in the
//! archive: the version string and the platform directory of the binary.

use serde::{Deserialize, Serialize};

/// FMI 2.0 or FMI 3.0 (co-simulation in both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum FmiVersion {
    /// FMI 2.0 (`fmi2*` functions, `guid`).
    V2,
    /// FMI 3.0 (`fmi3*` functions, `instantiationToken`, the independent `time`).
    V3,
}

impl FmiVersion {
    /// `fmiVersion` as the modelDescription writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            FmiVersion::V2 => "2.0",
            FmiVersion::V3 => "3.0",
        }
    }

    /// The directory of the Linux x86-64 binary inside the archive.
    pub fn binary_dir(self) -> &'static str {
        match self {
            FmiVersion::V2 => "binaries/linux64",
            FmiVersion::V3 => "binaries/x86_64-linux",
        }
    }
}

impl std::fmt::Display for FmiVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FMI {}", self.as_str())
    }
}
