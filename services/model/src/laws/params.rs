//! The numbers a control law is given: geometry, inertias (body and road wheel), the
//! spring, tyre and damper models, the static deflections and the gains. Plain `Copy`
//! data, so that it can later cross a plugin boundary.

use crate::damper::BinghamDamper;
use crate::kinematics::StationGeometry;
use crate::spring::SpiralSpring;
use crate::vehicle::VehicleModel;
use skyloop_shared_types::stations::NUM_STATIONS;

/// Parameters of every law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawParams {
    /// Station coordinates.
    pub geometry: StationGeometry,
    /// Spring package model (Eq. 1).
    pub spring: SpiralSpring,
    /// Damper model (Eqs. 2–4).
    pub damper: BinghamDamper,
    /// Static deflection of each package, m.
    pub static_deflection_m: [f64; NUM_STATIONS],
    /// Sprung mass m_h, kg.
    pub sprung_mass_kg: f64,
    /// Pitch inertia J_x, kg·m².
    pub pitch_inertia_kg_m2: f64,
    /// Roll inertia J_y, kg·m².
    pub roll_inertia_kg_m2: f64,
    /// Unsprung mass m_u of one road-wheel station, kg.
    pub unsprung_mass_kg: f64,
    /// Tyre (wheel-to-ground) stiffness k_t of one station, N/m.
    pub tyre_stiffness_n_m: f64,
    /// Lever arm to axle 1, l_1, m.
    pub l1_m: f64,
    /// Lever arm to axle 7, l_7, m.
    pub l7_m: f64,
    /// Half track right d_r, m.
    pub d_right_m: f64,
    /// Half track left d_l, m.
    pub d_left_m: f64,
    /// ζ_h.
    pub zeta_heave: f64,
    /// ζ_p.
    pub zeta_pitch: f64,
    /// ζ_r.
    pub zeta_roll: f64,
    /// i_max, A.
    pub max_current_a: f64,
    /// Current of the passive law, A.
    pub passive_current_a: f64,
}

impl LawParams {
    /// The parameters for `model` with the gains of its configuration.
    pub fn from_model(model: &VehicleModel) -> Self {
        let c = &model.config;
        Self {
            geometry: model.geometry,
            spring: model.spring,
            damper: model.damper,
            static_deflection_m: model.static_deflection_m,
            sprung_mass_kg: c.body.sprung_mass_kg,
            pitch_inertia_kg_m2: c.body.pitch_inertia_kg_m2,
            roll_inertia_kg_m2: c.body.roll_inertia_kg_m2,
            unsprung_mass_kg: c.wheel.unsprung_mass_kg,
            tyre_stiffness_n_m: model.ground_stiffness_n_m,
            l1_m: c.l1_m(),
            l7_m: c.l7_m(),
            d_right_m: c.geometry.half_track_right_m,
            d_left_m: c.geometry.half_track_left_m,
            zeta_heave: c.control.zeta_heave,
            zeta_pitch: c.control.zeta_pitch,
            zeta_roll: c.control.zeta_roll,
            max_current_a: c.control.max_current_a,
            passive_current_a: c.control.passive_current_a,
        }
    }
}
