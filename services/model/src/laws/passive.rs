//! The passive law: every damper at one constant current (0 A in the paper's comparison).

use super::{ControlLaw, LawParams};
use skyloop_shared_types::state::{DamperCurrents, VehicleState};

/// Constant current.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Passive {
    currents: DamperCurrents,
}

impl Passive {
    /// At the configured passive current.
    pub fn new(params: &LawParams) -> Self {
        Self {
            currents: DamperCurrents::uniform(params.passive_current_a),
        }
    }
}

impl ControlLaw for Passive {
    fn name(&self) -> &str {
        "passive"
    }

    fn step(&mut self, _state: &VehicleState) -> DamperCurrents {
        self.currents
    }
}
