//! The passive law (every damper at one constant current, 0 A in the paper's comparison)
//! as a control-law plugin: a thin wrapper around [`skyloop_model::laws::Passive`], the
//! same code the in-process simulator runs, so both give the same bits.
//!
//! Parameters (RON, all optional): `(current_a: 0.4)` replaces the vehicle
//! configuration's `passive_current_a`; it must be finite and within `0..=max_current_a`.

use serde::Deserialize;
use skyloop_law_abi::{export_law, Law, LawInput};
use skyloop_model::laws::{ControlLaw, Passive};
use skyloop_model::LawParams;

/// The plugin's parameters.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassiveParams {
    /// The constant current, A; `None`: the vehicle's `passive_current_a`.
    #[serde(default)]
    pub current_a: Option<f64>,
}

/// The passive law behind the plugin ABI.
pub struct PassivePlugin(Passive);

impl Law for PassivePlugin {
    const NAME: &'static str = "passive";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    type Params = PassiveParams;

    fn new(vehicle: &LawParams, params: PassiveParams) -> Result<Self, String> {
        let mut law_params = *vehicle;
        if let Some(current_a) = params.current_a {
            if !current_a.is_finite() || !(0.0..=vehicle.max_current_a).contains(&current_a) {
                return Err(format!(
                    "current_a: {current_a} A is not within 0..={} A (the vehicle's max_current_a)",
                    vehicle.max_current_a
                ));
            }
            law_params.passive_current_a = current_a;
        }
        Ok(Self(Passive::new(&law_params)))
    }

    fn step(&mut self, input: &LawInput) -> Result<[f64; 4], &'static str> {
        Ok(self.0.step(&input.state()).current_a)
    }
}

// The law has no memory: a constant current.
export_law!(PassivePlugin, stateless);

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_model::VehicleModel;
    use skyloop_shared_types::config::embedded;
    use skyloop_shared_types::state::VehicleState;

    fn vehicle() -> LawParams {
        LawParams::from_model(&VehicleModel::new(&embedded::vehicle()).unwrap())
    }

    #[test]
    fn the_current_can_be_overridden_within_range() {
        let v = vehicle();
        let mut law = PassivePlugin::new(
            &v,
            PassiveParams {
                current_a: Some(0.75),
            },
        )
        .unwrap();
        let input = LawInput::new(0, 0.0, &VehicleState::AT_REST);
        assert_eq!(law.step(&input), Ok([0.75; 4]));
        let mut default = PassivePlugin::new(&v, PassiveParams::default()).unwrap();
        assert_eq!(default.step(&input), Ok([v.passive_current_a; 4]));
    }

    #[test]
    fn a_current_out_of_range_names_the_field() {
        let v = vehicle();
        for bad in [-0.1, v.max_current_a + 0.01, f64::NAN, f64::INFINITY] {
            let e = PassivePlugin::new(
                &v,
                PassiveParams {
                    current_a: Some(bad),
                },
            )
            .err()
            .unwrap();
            assert!(e.starts_with("current_a:"), "{e}");
        }
    }
}
