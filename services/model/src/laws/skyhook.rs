//! The continuous skyhook law of Hyvärinen as written in the paper: three fictitious
//! dampers (heave, pitch, roll) at critical damping realised by the four MR dampers.
//!
//! The 4×4 system (18) — heave (9), pitch (13), roll (15) and no body torsion (17) — is
//! solved in closed form (docs/design.md §4, which confirms Eq. 19 and (A1)–(A4), (A6) and
//! corrects the misprints of (A5), (A7)–(A9)). The linear law uses the stiffness at the
//! static deflection in Eqs. (6), (7), (11), (12); the nonlinear law uses the tangent
//! stiffness of every package at its present deflection, Eqs. (20)–(24).

use super::{ControlLaw, LawParams};
use serde::Deserialize;
use skyloop_shared_types::state::{DamperCurrents, VehicleState};
use skyloop_shared_types::stations::{station_side, Side, NUM_DAMPERS, NUM_STATIONS};

/// Overrides of the damping ratios of the three fictitious skyhook dampers: the
/// parameters of the skyhook plugins (RON, each field optional).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkyhookGains {
    /// ζ_h; `None`: the vehicle's `zeta_heave`.
    #[serde(default)]
    pub zeta_heave: Option<f64>,
    /// ζ_p; `None`: the vehicle's `zeta_pitch`.
    #[serde(default)]
    pub zeta_pitch: Option<f64>,
    /// ζ_r; `None`: the vehicle's `zeta_roll`.
    #[serde(default)]
    pub zeta_roll: Option<f64>,
}

impl SkyhookGains {
    /// `vehicle` with the ratios that are set replaced; `Err` names a ratio that is
    /// negative or not finite.
    pub fn apply(&self, vehicle: &LawParams) -> Result<LawParams, String> {
        let mut p = *vehicle;
        for (field, value, target) in [
            ("zeta_heave", self.zeta_heave, &mut p.zeta_heave),
            ("zeta_pitch", self.zeta_pitch, &mut p.zeta_pitch),
            ("zeta_roll", self.zeta_roll, &mut p.zeta_roll),
        ] {
            if let Some(zeta) = value {
                if !zeta.is_finite() || zeta < 0.0 {
                    return Err(format!("{field}: {zeta} must be finite and ≥ 0"));
                }
                *target = zeta;
            }
        }
        Ok(p)
    }
}

/// Which stiffness the law assumes for each package.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StiffnessModel {
    /// Constant: the tangent at the static deflection (the linear law).
    ConstantAtStatic,
    /// The tangent at the present deflection and rate, Eq. (20) (the nonlinear law).
    Tangent,
}

/// Overall stiffnesses and moments of the two tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StiffnessSums {
    /// k̄_r, Eq. (6) or (21), N/m.
    pub right_n_m: f64,
    /// k̄_l, Eq. (7) or (22), N/m.
    pub left_n_m: f64,
    /// M̄_r, Eq. (11) or (23), N·m.
    pub right_moment_n_m: f64,
    /// M̄_l, Eq. (12) or (24), N·m.
    pub left_moment_n_m: f64,
}

impl StiffnessSums {
    /// Sums the per-station stiffness `k[j]` over each track, with lever arms `l_i² = x_i²`.
    pub fn from_stations(params: &LawParams, k_n_m: &[f64; NUM_STATIONS]) -> Self {
        let mut sums = Self {
            right_n_m: 0.0,
            left_n_m: 0.0,
            right_moment_n_m: 0.0,
            left_moment_n_m: 0.0,
        };
        for (j, &k) in k_n_m.iter().enumerate() {
            let x = params.geometry.x_m[j];
            match station_side(j) {
                Side::Right => {
                    sums.right_n_m += k;
                    sums.right_moment_n_m += k * x * x;
                }
                Side::Left => {
                    sums.left_n_m += k;
                    sums.left_moment_n_m += k * x * x;
                }
            }
        }
        sums
    }
}

/// Desired damper forces `[F_r1, F_r7, F_l1, F_l7]`, N, from the body rates: the closed
/// form of system (18), i.e. Eq. (19)/(25) and (A1)–(A6) with the misprints corrected.
pub fn skyhook_forces_n(
    params: &LawParams,
    sums: &StiffnessSums,
    heave_rate_m_s: f64,
    pitch_rate_rad_s: f64,
    roll_rate_rad_s: f64,
) -> [f64; NUM_DAMPERS] {
    let (dr, dl, l1, l7) = (params.d_right_m, params.d_left_m, params.l1_m, params.l7_m);
    // Eq. (8): H = 2ζ_h √(m_h (k̄_r + k̄_l)) ż.
    let h = 2.0
        * params.zeta_heave
        * (params.sprung_mass_kg * (sums.right_n_m + sums.left_n_m))
            .max(0.0)
            .sqrt()
        * heave_rate_m_s;
    // Eq. (10): P = 2ζ_p √(J_x (M̄_r + M̄_l)) φ̇.
    let p = 2.0
        * params.zeta_pitch
        * (params.pitch_inertia_kg_m2 * (sums.right_moment_n_m + sums.left_moment_n_m))
            .max(0.0)
            .sqrt()
        * pitch_rate_rad_s;
    // Eq. (14): R = 2ζ_r √(J_y (d_r² k̄_r + d_l² k̄_l)) θ̇.
    let r = 2.0
        * params.zeta_roll
        * (params.roll_inertia_kg_m2 * (dr * dr * sums.right_n_m + dl * dl * sums.left_n_m))
            .max(0.0)
            .sqrt()
        * roll_rate_rad_s;
    let track = dl + dr;
    let base = l1 + l7;
    let roll_share = r / (2.0 * track);
    [
        (dl * l7 * h - dl * p) / (track * base) + roll_share, // F_r1, Eq. (19)
        (dl * l1 * h + dl * p) / (track * base) + roll_share, // F_r7, Eq. (A1)
        (dr * l7 * h - dr * p) / (track * base) - roll_share, // F_l1, Eq. (A2)
        (dr * l1 * h + dr * p) / (track * base) - roll_share, // F_l7, Eq. (A3)
    ]
}

/// The currents that realise the desired damper `forces_n` at `state`: the corrected
/// inverse Bingham model, Eqs. (26)–(27) (docs/design.md §4), with the semi-active clipping.
/// Every force-based law ends here.
pub fn semi_active_currents(
    params: &LawParams,
    forces_n: &[f64; NUM_DAMPERS],
    state: &VehicleState,
) -> DamperCurrents {
    let velocities = params.geometry.damper_velocities_m_s(state);
    DamperCurrents {
        current_a: std::array::from_fn(|d| {
            params
                .damper
                .current_for_force_a(forces_n[d], velocities[d], params.max_current_a)
        }),
    }
}

/// The continuous skyhook law with a chosen stiffness model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Skyhook {
    params: LawParams,
    model: StiffnessModel,
    constant_sums: StiffnessSums,
}

impl Skyhook {
    /// A skyhook law on `params` with the stiffness `model`.
    pub fn new(params: &LawParams, model: StiffnessModel) -> Self {
        let static_k = params
            .static_deflection_m
            .map(|z0| params.spring.elastic_stiffness_n_m(z0));
        Self {
            params: *params,
            model,
            constant_sums: StiffnessSums::from_stations(params, &static_k),
        }
    }

    /// The stiffness sums the law uses at `state`.
    pub fn stiffness_sums(&self, state: &VehicleState) -> StiffnessSums {
        match self.model {
            StiffnessModel::ConstantAtStatic => self.constant_sums,
            StiffnessModel::Tangent => {
                let p = &self.params;
                let mut k = [0.0; NUM_STATIONS];
                for (j, kj) in k.iter_mut().enumerate() {
                    let z = p.geometry.deflection_m(state, j, p.static_deflection_m[j]);
                    let zdot = p.geometry.deflection_rate_m_s(state, j);
                    *kj = p.spring.tangent_stiffness_n_m(z, zdot); // Eq. (20)
                }
                StiffnessSums::from_stations(p, &k) // Eqs. (21)–(24)
            }
        }
    }

    /// Desired forces at `state`, before the inverse damper model.
    pub fn desired_forces_n(&self, state: &VehicleState) -> [f64; NUM_DAMPERS] {
        let sums = self.stiffness_sums(state);
        skyhook_forces_n(
            &self.params,
            &sums,
            state.heave_rate_m_s(),
            state.pitch_rate_rad_s(),
            state.roll_rate_rad_s(),
        )
    }
}

impl ControlLaw for Skyhook {
    fn name(&self) -> &str {
        match self.model {
            StiffnessModel::ConstantAtStatic => "skyhook-linear",
            StiffnessModel::Tangent => "skyhook-nonlinear",
        }
    }

    fn step(&mut self, state: &VehicleState) -> DamperCurrents {
        semi_active_currents(&self.params, &self.desired_forces_n(state), state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VehicleModel;
    use skyloop_shared_types::config::embedded;

    fn vehicle() -> LawParams {
        LawParams::from_model(&VehicleModel::new(&embedded::vehicle()).unwrap())
    }

    #[test]
    fn set_ratios_replace_the_vehicle_gains() {
        let v = vehicle();
        let p = SkyhookGains {
            zeta_heave: Some(0.5),
            zeta_pitch: None,
            zeta_roll: Some(0.0),
        }
        .apply(&v)
        .unwrap();
        assert_eq!(p.zeta_heave, 0.5);
        assert_eq!(p.zeta_pitch, v.zeta_pitch);
        assert_eq!(p.zeta_roll, 0.0);
        assert_eq!(SkyhookGains::default().apply(&v).unwrap(), v);
    }

    #[test]
    fn a_bad_ratio_names_the_field() {
        let v = vehicle();
        for (params, field) in [
            (
                SkyhookGains {
                    zeta_heave: Some(-0.1),
                    ..Default::default()
                },
                "zeta_heave",
            ),
            (
                SkyhookGains {
                    zeta_pitch: Some(f64::NAN),
                    ..Default::default()
                },
                "zeta_pitch",
            ),
            (
                SkyhookGains {
                    zeta_roll: Some(f64::INFINITY),
                    ..Default::default()
                },
                "zeta_roll",
            ),
        ] {
            let e = params.apply(&v).unwrap_err();
            assert!(e.starts_with(field), "{e}");
        }
    }
}
