//! A law beyond the paper: hybrid skyhook–groundhook control (Ahmadian; Koo, Goncalves &
//! Ahmadian 2004). The paper's skyhook damps the body only; near the 10.9 Hz wheel hop the
//! body hardly moves, so the skyhook leaves the dampers near 0 A just where the road wheels
//! ring. The hybrid law blends in a groundhook that damps the absolute vertical velocity of
//! the road wheel each damper sits on, trading a little body isolation for wheel control.
//!
//! Per damper d at station j(d) (axles 1 and 7 of each track):
//!
//! ```text
//! F_d     = α·F_sky,d + (1 − α)·F_gnd,d          (Koo, Goncalves & Ahmadian 2004)
//! F_sky,d = the nonlinear skyhook force, Eqs. (20)–(25) and (A1)–(A6) as corrected
//! F_gnd,d = −c_gnd·ż_u,j(d),   c_gnd = 2·ζ_g·√(k_t·m_u)
//! ```
//!
//! then the corrected inverse Bingham model and the semi-active clipping of docs/design.md §4,
//! exactly as the skyhook laws end.

use super::{semi_active_currents, ControlLaw, LawParams, Skyhook, StiffnessModel};
use serde::Deserialize;
use skyloop_shared_types::state::{DamperCurrents, VehicleState};
use skyloop_shared_types::stations::{DAMPER_STATIONS, NUM_DAMPERS};

/// The two gains of the hybrid law. A plugin takes these as its parameters; fields left
/// out of a serialised form take their defaults, unknown fields are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HybridGains {
    /// α, the skyhook share of the blend, within [0, 1]: 1 is the nonlinear skyhook,
    /// 0 a pure groundhook.
    pub skyhook_share: f64,
    /// ζ_g, the damping ratio of the groundhook on one road wheel against its tyre,
    /// finite and ≥ 0.
    pub groundhook_zeta: f64,
}

impl HybridGains {
    /// Default α. With [`Self::DEFAULT_GROUNDHOOK_ZETA`] the blend carries an effective
    /// groundhook of `(1 − α)·ζ_g = 0.04` of the wheel's critical damping: chosen by a sweep
    /// of α and ζ_g over the bump at 12–16 m/s and the sine excitation near both resonances
    /// (docs/results.md, "The hybrid law").
    pub const DEFAULT_SKYHOOK_SHARE: f64 = 0.9;
    /// Default ζ_g; see [`Self::DEFAULT_SKYHOOK_SHARE`]. The 0 A damper already gives
    /// c_3 ≈ 0.047 of the wheel's critical damping, and `(1 − α)·ζ_g` above that makes the
    /// groundhook stiffen the damper against the strike of a bump (heave peak +15 % at
    /// 0.075); 0.04 keeps a margin below that edge.
    pub const DEFAULT_GROUNDHOOK_ZETA: f64 = 0.4;

    /// Checks the gains; the error names the offending field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.skyhook_share.is_finite() && (0.0..=1.0).contains(&self.skyhook_share)) {
            return Err(format!(
                "skyhook_share must be within [0, 1], got {}",
                self.skyhook_share
            ));
        }
        if !(self.groundhook_zeta.is_finite() && self.groundhook_zeta >= 0.0) {
            return Err(format!(
                "groundhook_zeta must be finite and >= 0, got {}",
                self.groundhook_zeta
            ));
        }
        Ok(())
    }
}

impl Default for HybridGains {
    fn default() -> Self {
        Self {
            skyhook_share: Self::DEFAULT_SKYHOOK_SHARE,
            groundhook_zeta: Self::DEFAULT_GROUNDHOOK_ZETA,
        }
    }
}

/// The groundhook damping coefficient per damper, `c_gnd = 2·ζ_g·√(k_t·m_u)`, N·s/m: ζ_g
/// of critical damping for one road wheel of mass m_u on its tyre k_t.
pub fn groundhook_damping_n_s_m(params: &LawParams, groundhook_zeta: f64) -> f64 {
    2.0 * groundhook_zeta * (params.tyre_stiffness_n_m * params.unsprung_mass_kg).sqrt()
}

/// Groundhook forces `[F_r1, F_r7, F_l1, F_l7]`, N, of damping `damping_n_s_m` on the
/// absolute vertical velocity of each damper's road wheel.
///
/// Sign (docs/design.md §3): the damper force F_t acts `+F_t` on the wheel, so a force on the
/// wheel of `−c·ż_u` needs `F_t = −c·ż_u`. With the body still, the damper velocity is
/// `ż_wz = ż_b − ż_u = −ż_u` and `F_t·ż_wz = c·ż_u² ≥ 0`: the demand dissipates and the
/// semi-active clipping lets it through.
pub fn groundhook_forces_n(damping_n_s_m: f64, state: &VehicleState) -> [f64; NUM_DAMPERS] {
    DAMPER_STATIONS.map(|j| -damping_n_s_m * state.wheel_heave_rate_m_s(j))
}

/// Hybrid skyhook–groundhook law on the four MR dampers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridSkyhookGroundhook {
    params: LawParams,
    skyhook: Skyhook,
    gains: HybridGains,
    groundhook_damping_n_s_m: f64,
}

impl HybridSkyhookGroundhook {
    /// The law on `params` with `gains`. Gains are used as given: check them with
    /// [`HybridGains::validate`] first. (Out-of-range gains cannot make a damper push —
    /// the clipping still allows only dissipative forces, and a non-finite demand gets
    /// 0 A — but they no longer describe a blend.)
    pub fn new(params: &LawParams, gains: HybridGains) -> Self {
        Self {
            params: *params,
            skyhook: Skyhook::new(params, StiffnessModel::Tangent),
            gains,
            groundhook_damping_n_s_m: groundhook_damping_n_s_m(params, gains.groundhook_zeta),
        }
    }

    /// The gains the law runs with.
    pub fn gains(&self) -> HybridGains {
        self.gains
    }

    /// The groundhook damping coefficient c_gnd per damper, N·s/m.
    pub fn groundhook_damping_n_s_m(&self) -> f64 {
        self.groundhook_damping_n_s_m
    }

    /// Desired forces at `state`, before the inverse damper model, N.
    pub fn desired_forces_n(&self, state: &VehicleState) -> [f64; NUM_DAMPERS] {
        let sky = self.skyhook.desired_forces_n(state);
        let gnd = groundhook_forces_n(self.groundhook_damping_n_s_m, state);
        let alpha = self.gains.skyhook_share;
        // F = α·F_sky + (1 − α)·F_gnd (Koo, Goncalves & Ahmadian 2004).
        std::array::from_fn(|d| alpha * sky[d] + (1.0 - alpha) * gnd[d])
    }
}

impl ControlLaw for HybridSkyhookGroundhook {
    fn name(&self) -> &str {
        "hybrid"
    }

    fn step(&mut self, state: &VehicleState) -> DamperCurrents {
        semi_active_currents(&self.params, &self.desired_forces_n(state), state)
    }
}
