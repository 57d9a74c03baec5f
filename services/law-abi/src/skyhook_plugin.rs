//! The adapter both skyhook plugins export. The linear law (Eq. 19, every package's
//! stiffness constant at its static deflection) and the paper's nonlinear law (Eqs. 20–25,
//! the tangent stiffness at the present deflection) are one [`Skyhook`] with a different
//! [`StiffnessModel`], so their plugins differ only in a name and that choice: a plugin
//! crate names a [`SkyhookVariant`] and exports `SkyhookPlugin<ItsVariant>`. The code the
//! plugin steps is the code the in-process simulator steps, so both give the same bits.

use crate::abi::LawInput;
use crate::export::Law;
use skyloop_model::laws::{ControlLaw, Skyhook, SkyhookGains, StiffnessModel};
use skyloop_model::LawParams;
use std::marker::PhantomData;

/// What distinguishes one skyhook plugin from the other.
pub trait SkyhookVariant: 'static {
    /// The plugin's law name, e.g. `skyhook-nonlinear`.
    const NAME: &'static str;
    /// The stiffness the law assumes for each package.
    const STIFFNESS: StiffnessModel;
}

/// A [`Skyhook`] law of variant `V` behind the plugin ABI. Parameters (RON, all optional):
/// `(zeta_heave: 0.5, zeta_pitch: 0.3, zeta_roll: 0.3)` replace the vehicle
/// configuration's damping ratios; each must be finite and ≥ 0 ([`SkyhookGains`]).
pub struct SkyhookPlugin<V> {
    law: Skyhook,
    // `fn() -> V`: the variant is a name only, so the plugin is `Send` whatever `V` is.
    variant: PhantomData<fn() -> V>,
}

impl<V: SkyhookVariant> Law for SkyhookPlugin<V> {
    const NAME: &'static str = V::NAME;
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    type Params = SkyhookGains;

    fn new(vehicle: &LawParams, gains: SkyhookGains) -> Result<Self, String> {
        Ok(Self {
            law: Skyhook::new(&gains.apply(vehicle)?, V::STIFFNESS),
            variant: PhantomData,
        })
    }

    fn step(&mut self, input: &LawInput) -> Result<[f64; 4], &'static str> {
        Ok(self.law.step(&input.state()).current_a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_model::{LawKind, VehicleModel};
    use skyloop_shared_types::config::embedded;
    use skyloop_shared_types::VehicleState;

    struct Tangent;
    impl SkyhookVariant for Tangent {
        const NAME: &'static str = "skyhook-nonlinear";
        const STIFFNESS: StiffnessModel = StiffnessModel::Tangent;
    }
    struct Constant;
    impl SkyhookVariant for Constant {
        const NAME: &'static str = "skyhook-linear";
        const STIFFNESS: StiffnessModel = StiffnessModel::ConstantAtStatic;
    }

    /// Steps the plugin and the simulator's law of `kind` on the same moving state.
    fn assert_same_bits<V: SkyhookVariant>(kind: LawKind) {
        let vehicle = LawParams::from_model(&VehicleModel::new(&embedded::vehicle()).unwrap());
        let mut plugin = SkyhookPlugin::<V>::new(&vehicle, SkyhookGains::default()).unwrap();
        let mut reference = kind.instantiate(&vehicle);
        let mut state = VehicleState::AT_REST;
        for k in 0..200 {
            let t = k as f64 * 1e-3;
            state.velocity[0] = 0.05 * (9.0 * t).sin();
            state.velocity[1] = 0.02 * (7.0 * t).cos();
            state.position[4] = 0.01 * (68.0 * t).sin();
            let input = LawInput::new(k, t, &state);
            assert_eq!(
                plugin.step(&input).unwrap(),
                reference.step(&state).current_a,
                "{} at tick {k}",
                V::NAME
            );
        }
    }

    #[test]
    fn each_variant_is_the_simulators_law_of_that_stiffness() {
        assert_same_bits::<Tangent>(LawKind::SkyhookNonlinear);
        assert_same_bits::<Constant>(LawKind::SkyhookLinear);
    }
}
