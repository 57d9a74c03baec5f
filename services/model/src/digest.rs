//! A stable digest of a sampled trajectory, for comparing runs bit for bit across
//! processes and clock modes.
//!
//! Definition (version 1): SHA-256 over, for every tick sample k in order, the tick number
//! (u64, little-endian), then the 34 state values of x_k (positions then velocities), then
//! the 4 currents applied over `[t_k, t_{k+1})`, each f64 as its IEEE-754 bits in
//! little-endian order. Printed as 64 lower-case hex digits.

use sha2::{Digest, Sha256};
use skyloop_shared_types::state::{DamperCurrents, VehicleState};

/// Streaming trajectory digest.
#[derive(Debug, Clone, Default)]
pub struct TrajectoryDigest {
    hasher: Sha256,
}

impl TrajectoryDigest {
    /// An empty digest.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the sample of tick `k`.
    pub fn push(&mut self, tick: u64, state: &VehicleState, applied: &DamperCurrents) {
        self.hasher.update(tick.to_le_bytes());
        for v in state
            .position
            .iter()
            .chain(&state.velocity)
            .chain(&applied.current_a)
        {
            self.hasher.update(v.to_bits().to_le_bytes());
        }
    }

    /// The hex digest.
    pub fn finish_hex(self) -> String {
        self.hasher
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}
