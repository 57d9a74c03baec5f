//! The hybrid skyhook–groundhook law (beyond the paper; see
//! [`skyloop_model::laws::HybridSkyhookGroundhook`]) as a control-law plugin: a thin
//! wrapper around the same code the in-process simulator runs, so both give the same bits.
//!
//! Parameters (RON, all optional): `(skyhook_share: 0.9, groundhook_zeta: 0.4)` — α, the
//! skyhook share of the blend within [0, 1], and ζ_g, the groundhook's damping ratio
//! against the tyre, finite and ≥ 0. Left out: the law's defaults.

use skyloop_law_abi::{export_law, Law, LawInput};
use skyloop_model::laws::{ControlLaw, HybridGains, HybridSkyhookGroundhook};
use skyloop_model::LawParams;

/// The hybrid law behind the plugin ABI.
pub struct HybridPlugin(HybridSkyhookGroundhook);

impl Law for HybridPlugin {
    const NAME: &'static str = "hybrid";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    type Params = HybridGains;

    fn new(vehicle: &LawParams, gains: HybridGains) -> Result<Self, String> {
        gains.validate()?;
        Ok(Self(HybridSkyhookGroundhook::new(vehicle, gains)))
    }

    fn step(&mut self, input: &LawInput) -> Result<[f64; 4], &'static str> {
        Ok(self.0.step(&input.state()).current_a)
    }
}

// The law has no memory: the blend of two memoryless laws (neither the skyhook nor the
// groundhook part filters or integrates anything), so its currents depend on the tick's
// estimate alone.
export_law!(HybridPlugin, stateless);

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_model::{LawKind, VehicleModel};
    use skyloop_shared_types::config::embedded;
    use skyloop_shared_types::VehicleState;

    fn vehicle() -> LawParams {
        LawParams::from_model(&VehicleModel::new(&embedded::vehicle()).unwrap())
    }

    #[test]
    fn with_default_gains_it_is_the_simulators_hybrid_law() {
        let v = vehicle();
        let mut plugin = HybridPlugin::new(&v, HybridGains::default()).unwrap();
        let mut reference = LawKind::HybridSkyhookGroundhook.instantiate(&v);
        let mut state = VehicleState::AT_REST;
        for k in 0..200 {
            let t = k as f64 * 1e-3;
            state.velocity[0] = 0.05 * (9.0 * t).sin();
            state.velocity[3] = 0.2 * (68.0 * t).sin();
            state.velocity[9] = -0.15 * (68.0 * t).cos();
            let input = LawInput::new(k, t, &state);
            assert_eq!(
                plugin.step(&input).unwrap(),
                reference.step(&state).current_a
            );
        }
    }

    #[test]
    fn bad_gains_are_refused_naming_the_field() {
        let gains = HybridGains {
            skyhook_share: 1.5,
            ..HybridGains::default()
        };
        let e = HybridPlugin::new(&vehicle(), gains).err().unwrap();
        assert!(e.contains("skyhook_share"), "{e}");
    }
}
