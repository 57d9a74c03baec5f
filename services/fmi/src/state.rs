//! Saving and restoring an FMU law's state, off the loop, for keyframes: where the FMU
//! declares `canGetAndSetFMUstate`, [`FmuLaw::save_state`] / [`FmuLaw::restore_state`]
//! through Get/Set/FreeFMUstate; where it also declares `canSerializeFMUstate`,
//! [`FmuLaw::serialize_state`] / [`FmuLaw::deserialize_state`] to bytes and back.
//!
//! The FMU's clock is part of what is restored: a saved state remembers how many steps
//! the instance had made, so the next DoStep after a restore starts where the saved one
//! would have, and the continuation is the same bit for bit. Serialised bytes carry the
//! same count and the SHA-256 of the FMU archive they came from, so bytes from another
//! FMU are refused before the FMU sees them.

use crate::law::{FmuLaw, Health};
use crate::{FmiStatus, FmiVersion, FmuError};

/// A state saved by [`FmuLaw::save_state`], valid for that instance until freed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FmuStateId(u64);

impl std::fmt::Display for FmuStateId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "#{}", self.0)
    }
}

/// Magic of skyloop's serialised FMU state (version 1).
const MAGIC: &[u8; 8] = b"SKYFMUS1";
/// Header: magic, steps (u64 LE), the archive's SHA-256 (32 bytes).
const HEADER_BYTES: usize = 8 + 8 + 32;

impl FmuLaw {
    fn require(&self, capability: bool, name: &'static str) -> Result<(), FmuError> {
        if let Some(reason) = self.failure() {
            return Err(FmuError::Failed {
                fmu: self.library.path().to_path_buf(),
                reason,
            });
        }
        if !capability {
            return Err(FmuError::NotCapable {
                fmu: self.library.path().to_path_buf(),
                capability: name,
            });
        }
        Ok(())
    }

    fn can_get_and_set(&self) -> Result<(), FmuError> {
        let caps = self.library.capabilities();
        let name = match self.library.fmi_version() {
            FmiVersion::Fmi2 => "canGetAndSetFMUstate=\"true\"",
            FmiVersion::Fmi3 => "canGetAndSetFMUState=\"true\"",
        };
        self.require(caps.can_get_and_set_fmu_state, name)
    }

    fn can_serialize(&self) -> Result<(), FmuError> {
        let caps = self.library.capabilities();
        self.can_get_and_set()?;
        let name = match self.library.fmi_version() {
            FmiVersion::Fmi2 => "canSerializeFMUstate=\"true\"",
            FmiVersion::Fmi3 => "canSerializeFMUState=\"true\"",
        };
        self.require(caps.can_serialize_fmu_state, name)
    }

    /// The error of a failed state call; an Error or Fatal status takes the instance out
    /// as in the step.
    fn state_failed(&mut self, (function, status): (&'static str, FmiStatus)) -> FmuError {
        match status {
            FmiStatus::Fatal => {
                self.health = Health::Fatal;
                self.library_fatal();
            }
            FmiStatus::Error => self.health = Health::Failed("a state call returned Error"),
            _ => {}
        }
        let messages = self
            .instance
            .as_ref()
            .map(|i| i.env().ring.drain_to_suffix())
            .unwrap_or_default();
        FmuError::State {
            fmu: self.library.path().to_path_buf(),
            function,
            status,
            messages,
        }
    }

    fn library_fatal(&self) {
        // The flag lives in the library; `FmuLawLibrary::is_fatal` reads it.
        crate::law::mark_fatal(&self.library);
    }

    /// Saves the current state (GetFMUstate) and the FMU's clock.
    pub fn save_state(&mut self) -> Result<FmuStateId, FmuError> {
        self.can_get_and_set()?;
        let Some(instance) = self.instance.as_mut() else {
            return Err(self.no_instance());
        };
        match instance.get_state() {
            Ok(state) => {
                let id = self.next_state_id;
                self.next_state_id += 1;
                self.states.push((id, state, self.steps));
                Ok(FmuStateId(id))
            }
            Err(e) => Err(self.state_failed(e)),
        }
    }

    /// Restores a state saved by this instance (SetFMUstate) and its clock: the steps
    /// that follow are those that followed the save.
    pub fn restore_state(&mut self, id: FmuStateId) -> Result<(), FmuError> {
        self.can_get_and_set()?;
        let Some(index) = self.states.iter().position(|(i, _, _)| *i == id.0) else {
            return Err(self.unknown(id));
        };
        let Some(instance) = self.instance.as_mut() else {
            return Err(self.no_instance());
        };
        let (_, state, steps) = &self.states[index];
        match instance.set_state(state) {
            Ok(()) => {
                self.steps = *steps;
                Ok(())
            }
            Err(e) => Err(self.state_failed(e)),
        }
    }

    /// Frees a saved state (FreeFMUstate). States not freed are freed with the instance.
    pub fn free_state(&mut self, id: FmuStateId) -> Result<(), FmuError> {
        self.can_get_and_set()?;
        let Some(index) = self.states.iter().position(|(i, _, _)| *i == id.0) else {
            return Err(self.unknown(id));
        };
        let (_, state, _) = self.states.remove(index);
        let Some(instance) = self.instance.as_mut() else {
            return Err(self.no_instance());
        };
        instance.free_state(state).map_err(|e| self.state_failed(e))
    }

    /// The current state as bytes: skyloop's header (the steps made, the archive's
    /// SHA-256) and the FMU's own serialisation (Get, SerializedSize, Serialize, Free).
    pub fn serialize_state(&mut self) -> Result<Vec<u8>, FmuError> {
        self.can_serialize()?;
        let Some(instance) = self.instance.as_mut() else {
            return Err(self.no_instance());
        };
        let state = match instance.get_state() {
            Ok(s) => s,
            Err(e) => return Err(self.state_failed(e)),
        };
        let bytes = instance.serialize_state(&state);
        let freed = instance.free_state(state);
        let fmu_bytes = bytes.map_err(|e| self.state_failed(e))?;
        freed.map_err(|e| self.state_failed(e))?;
        let mut out = Vec::with_capacity(HEADER_BYTES + fmu_bytes.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&self.steps.to_le_bytes());
        out.extend_from_slice(&sha256_bytes(self.library.sha256_hex()));
        out.extend_from_slice(&fmu_bytes);
        Ok(out)
    }

    /// Sets the state (and clock) from bytes [`Self::serialize_state`] wrote for this FMU
    /// (DeSerialize, Set, Free).
    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<(), FmuError> {
        self.can_serialize()?;
        let bad = |reason| FmuError::BadSerializedState {
            fmu: self.library.path().to_path_buf(),
            reason,
        };
        if bytes.len() < HEADER_BYTES || &bytes[..8] != MAGIC {
            return Err(bad("it does not start with skyloop's header"));
        }
        if bytes[16..48] != sha256_bytes(self.library.sha256_hex()) {
            return Err(bad(
                "it was saved by another FMU (its archive's SHA-256 differs)",
            ));
        }
        let mut steps = [0u8; 8];
        steps.copy_from_slice(&bytes[8..16]);
        let steps = u64::from_le_bytes(steps);
        let Some(instance) = self.instance.as_mut() else {
            return Err(self.no_instance());
        };
        let state = match instance.deserialize_state(&bytes[HEADER_BYTES..]) {
            Ok(s) => s,
            Err(e) => return Err(self.state_failed(e)),
        };
        let set = instance.set_state(&state);
        let freed = instance.free_state(state);
        set.map_err(|e| self.state_failed(e))?;
        freed.map_err(|e| self.state_failed(e))?;
        self.steps = steps;
        Ok(())
    }

    fn unknown(&self, id: FmuStateId) -> FmuError {
        FmuError::UnknownState {
            fmu: self.library.path().to_path_buf(),
            id: id.0,
        }
    }

    fn no_instance(&self) -> FmuError {
        FmuError::Failed {
            fmu: self.library.path().to_path_buf(),
            reason: "it has no instance",
        }
    }
}

/// The 32 bytes of a lowercase-hex SHA-256.
fn sha256_bytes(hex: &str) -> [u8; 32] {
    let mut out = [0u8; 32];
    for (i, byte) in out.iter_mut().enumerate() {
        *byte = hex
            .get(2 * i..2 * i + 2)
            .and_then(|h| u8::from_str_radix(h, 16).ok())
            .unwrap_or(0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_digests_turn_into_bytes() {
        let hex = "00ff10".to_string() + &"a".repeat(58);
        let b = sha256_bytes(&hex);
        assert_eq!(&b[..3], &[0x00, 0xff, 0x10]);
        assert_eq!(b[31], 0xaa);
    }
}
