//! The paper's nonlinear skyhook law (Eqs. 20–25, the tangent stiffness of every package at its present deflection)
//! as a control-law plugin: a thin wrapper around [`skyloop_model::laws::Skyhook`] with
//! [`StiffnessModel::Tangent`], the same code the in-process simulator runs, so both give
//! the same bits.
//!
//! Parameters (RON, all optional): `(zeta_heave: 0.5, zeta_pitch: 0.3, zeta_roll: 0.3)`
//! replace the vehicle configuration's damping ratios; each must be finite and ≥ 0
//! ([`SkyhookGains`], shared with the other skyhook plugin).

use skyloop_law_abi::{export_law, Law, LawInput};
use skyloop_model::laws::{ControlLaw, Skyhook, SkyhookGains, StiffnessModel};
use skyloop_model::LawParams;

/// The skyhook law with [`StiffnessModel::Tangent`] behind the plugin ABI.
pub struct SkyhookNonlinearPlugin(Skyhook);

impl Law for SkyhookNonlinearPlugin {
    const NAME: &'static str = "skyhook-nonlinear";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    type Params = SkyhookGains;

    fn new(vehicle: &LawParams, gains: SkyhookGains) -> Result<Self, String> {
        Ok(Self(Skyhook::new(
            &gains.apply(vehicle)?,
            StiffnessModel::Tangent,
        )))
    }

    fn step(&mut self, input: &LawInput) -> Result<[f64; 4], &'static str> {
        Ok(self.0.step(&input.state()).current_a)
    }
}

export_law!(SkyhookNonlinearPlugin);
