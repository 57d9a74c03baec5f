//! Schema of the vehicle configuration (`configs/vehicle-2s1.ron`): the 2S1 parameters of
//! docs/design.md §5, the integrator and the control-law gains. SI units throughout; every
//! field name carries its unit.

use super::error::Validator;
use super::LoadableConfig;
use crate::stations::NUM_AXLES;
use serde::{Deserialize, Serialize};

/// The whole vehicle configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// Sprung body.
    pub body: BodyConfig,
    /// Station layout.
    pub geometry: GeometryConfig,
    /// Road wheels and their contact with the ground.
    pub wheel: WheelConfig,
    /// Spiral-spring package, Eq. (1); the same for all 14 stations.
    pub spring: SpringConfig,
    /// MR damper, Bingham model Eqs. (2)–(4) and Table 1; the same for all four.
    pub damper: BinghamConfig,
    /// Gravitational acceleration, m/s², in (0, 100].
    pub gravity_m_s2: f64,
    /// ε of the smooth sign `tanh(v/ε)` used by the plant and the laws, m/s, in (0, 1].
    pub sign_smoothing_m_s: f64,
    /// Control period (the tick), s, within [[`MIN_TICK_PERIOD_S`], [`MAX_TICK_PERIOD_S`]]
    /// = [1e-5, 0.1] for the offline simulator and within
    /// [[`super::cross::MIN_REAL_TIME_TICK_PERIOD_S`], 0.1] = [0.0005, 0.1] for the
    /// three-process loop in real time; 0.001 for the 1 kHz loop.
    pub tick_period_s: f64,
    /// Numerical integration of the plant.
    pub integrator: IntegratorConfig,
    /// Control-law parameters.
    pub control: ControlConfig,
}

/// Shortest tick the offline simulator accepts, s.
pub const MIN_TICK_PERIOD_S: f64 = 1e-5;

/// Longest tick, s (10 Hz: slower than the body's own modes, ≈ 1–2 Hz, can be controlled).
pub const MAX_TICK_PERIOD_S: f64 = 0.1;

/// Sprung mass and inertias about the centre of gravity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyConfig {
    /// Sprung mass m_h, kg, > 0.
    pub sprung_mass_kg: f64,
    /// Pitch inertia J_x (about the lateral axis), kg·m², > 0.
    pub pitch_inertia_kg_m2: f64,
    /// Roll inertia J_y (about the longitudinal axis), kg·m², > 0.
    pub roll_inertia_kg_m2: f64,
}

/// Where the stations are, relative to the centre of gravity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryConfig {
    /// Longitudinal coordinate x of axles 1…7, m, positive toward axle 7; strictly
    /// increasing, axle 1 ahead of the centre of gravity (x < 0) and axle 7 behind (x > 0).
    pub axle_x_m: [f64; NUM_AXLES],
    /// Half track width to the right track d_r, m, > 0.
    pub half_track_right_m: f64,
    /// Half track width to the left track d_l, m, > 0.
    pub half_track_left_m: f64,
}

/// Road wheel (unsprung mass) and wheel-to-ground element (a preloaded linear spring
/// k_t and damper c_t; bilateral as in the paper, or unilateral, see [`GroundContact`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelConfig {
    /// Unsprung mass per station m_u, kg, > 0.
    pub unsprung_mass_kg: f64,
    /// Wheel-to-ground stiffness k_t, N/m, > 0.
    pub ground_stiffness_n_m: f64,
    /// Wheel-to-ground damping c_t, N·s/m, ≥ 0.
    pub ground_damping_n_s_m: f64,
    /// Whether the ground can pull a wheel down (`Bilateral`, the paper's, the default
    /// when the field is absent) or only push it up (`Unilateral`).
    #[serde(default, skip_serializing_if = "GroundContact::is_bilateral")]
    pub ground_contact: GroundContact,
}

/// The wheel-to-ground contact law. With F_b = F_pre − k_t (z_u − w) − c_t (ż_u − ẇ)
/// the bilateral force (compression positive, F_pre the static preload):
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum GroundContact {
    /// F = F_b: the wheel is tied to the ground and the tyre may carry tension (the
    /// paper's simplification; every reproduction of its tables uses it).
    #[default]
    Bilateral,
    /// F = max(0, F_b): the ground pushes and never pulls; the wheel leaves the ground
    /// while F_b ≤ 0 and carries nothing until F_b turns positive again.
    Unilateral,
}

impl GroundContact {
    /// The paper's bilateral contact.
    pub fn is_bilateral(&self) -> bool {
        *self == GroundContact::Bilateral
    }

    /// `bilateral` or `unilateral`, as summaries print it.
    pub fn name(self) -> &'static str {
        match self {
            GroundContact::Bilateral => "bilateral",
            GroundContact::Unilateral => "unilateral",
        }
    }
}

/// Spiral-spring package, Eq. (1):
/// `F_s = p1·z⁵ + p2·z³ + p3·z + tanh(ż/ε)·(q1·P + q2)·|z|`, z the deflection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringConfig {
    /// p̂1, N/m⁵, ≥ 0.
    pub p1_n_m5: f64,
    /// p̂2, N/m³, ≥ 0.
    pub p2_n_m3: f64,
    /// p̂3, N/m, > 0.
    pub p3_n_m: f64,
    /// q̂1, N/(m·bar).
    pub q1_n_m_bar: f64,
    /// q̂2, N/m.
    pub q2_n_m: f64,
    /// Oil pressure P in the package, bar, ≥ 0 (the paper simulates 0).
    pub oil_pressure_bar: f64,
}

impl SpringConfig {
    /// The friction coefficient `q1·P + q2`, N/m.
    pub fn friction_n_m(&self) -> f64 {
        self.q1_n_m_bar * self.oil_pressure_bar + self.q2_n_m
    }
}

/// MR damper, Bingham model: `F = f_a(i)·sign(v) + f_c(i)·v`, `f_a = a1 i² + a2 i + a3`,
/// `f_c = c1 i² + c2 i + c3` (Eqs. 2–4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinghamConfig {
    /// a1, N/A².
    pub a1_n_a2: f64,
    /// a2, N/A.
    pub a2_n_a: f64,
    /// a3, N.
    pub a3_n: f64,
    /// c1, N·s/(m·A²).
    pub c1_n_s_m_a2: f64,
    /// c2, N·s/(m·A).
    pub c2_n_s_m_a: f64,
    /// c3, N·s/m.
    pub c3_n_s_m: f64,
    /// Current range the coil driver can deliver `(min, max)`, A, 0 ≤ min < max.
    pub current_range_a: (f64, f64),
}

/// Integration of the plant over one tick: error-controlled ROS2 sub-steps.
/// `min_substeps == max_substeps` gives fixed steps (the tolerances are then unused).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorConfig {
    /// Fewest sub-steps per tick (the first trial step is tick/min), in [1, 4096].
    pub min_substeps: u32,
    /// Most sub-steps per tick (bounds the work of a tick), in [min_substeps, 4096].
    pub max_substeps: u32,
    /// Local error allowed per step on positions, m, > 0.
    pub position_tolerance_m: f64,
    /// Local error allowed per step on velocities, m/s, > 0.
    pub velocity_tolerance_m_s: f64,
    /// Local velocity error allowed per step relative to each velocity's size, in [0, 1]
    /// (the allowed velocity error is `velocity_tolerance_m_s + relative·|v|`).
    pub relative_tolerance: f64,
}

/// Parameters of the control laws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlConfig {
    /// Skyhook heave damping ratio ζ_h, ≥ 0 (1 = critical).
    pub zeta_heave: f64,
    /// Skyhook pitch damping ratio ζ_p, ≥ 0.
    pub zeta_pitch: f64,
    /// Skyhook roll damping ratio ζ_r, ≥ 0.
    pub zeta_roll: f64,
    /// Largest current a law may command, i_max, A, within the damper's current range.
    pub max_current_a: f64,
    /// Constant current of the `passive` law, A, within the damper's current range.
    pub passive_current_a: f64,
    /// Current applied during the first tick, before any command exists, A.
    pub initial_current_a: f64,
}

impl LoadableConfig for VehicleConfig {
    fn validate(&self, v: &mut Validator<'_>) {
        let b = &self.body;
        v.positive("body.sprung_mass_kg", b.sprung_mass_kg);
        v.positive("body.pitch_inertia_kg_m2", b.pitch_inertia_kg_m2);
        v.positive("body.roll_inertia_kg_m2", b.roll_inertia_kg_m2);

        let g = &self.geometry;
        for x in g.axle_x_m {
            v.finite("geometry.axle_x_m", x);
        }
        if g.axle_x_m.windows(2).any(|w| w[1] <= w[0]) {
            v.fail(
                "geometry.axle_x_m",
                "axle coordinates must increase strictly from axle 1 to axle 7",
            );
        }
        if g.axle_x_m[0] >= 0.0 || g.axle_x_m[NUM_AXLES - 1] <= 0.0 {
            v.fail(
                "geometry.axle_x_m",
                "axle 1 must be ahead of the centre of gravity (x < 0) and axle 7 behind it (x > 0)",
            );
        }
        v.positive("geometry.half_track_right_m", g.half_track_right_m);
        v.positive("geometry.half_track_left_m", g.half_track_left_m);

        let w = &self.wheel;
        v.positive("wheel.unsprung_mass_kg", w.unsprung_mass_kg);
        v.positive("wheel.ground_stiffness_n_m", w.ground_stiffness_n_m);
        v.non_negative("wheel.ground_damping_n_s_m", w.ground_damping_n_s_m);

        let s = &self.spring;
        v.non_negative("spring.p1_n_m5", s.p1_n_m5);
        v.non_negative("spring.p2_n_m3", s.p2_n_m3);
        v.positive("spring.p3_n_m", s.p3_n_m);
        v.finite("spring.q1_n_m_bar", s.q1_n_m_bar);
        v.finite("spring.q2_n_m", s.q2_n_m);
        v.non_negative("spring.oil_pressure_bar", s.oil_pressure_bar);
        if s.friction_n_m().abs() >= s.p3_n_m {
            v.fail(
                "spring.q2_n_m",
                format!(
                    "friction coefficient |q1·P + q2| = {} N/m must stay below p3 = {} N/m, \
                     or the tangent stiffness of Eq. (20) can turn negative",
                    s.friction_n_m().abs(),
                    s.p3_n_m
                ),
            );
        }

        let d = &self.damper;
        for (name, value) in [
            ("damper.a1_n_a2", d.a1_n_a2),
            ("damper.a2_n_a", d.a2_n_a),
            ("damper.a3_n", d.a3_n),
            ("damper.c1_n_s_m_a2", d.c1_n_s_m_a2),
            ("damper.c2_n_s_m_a", d.c2_n_s_m_a),
            ("damper.c3_n_s_m", d.c3_n_s_m),
        ] {
            v.finite(name, value);
        }
        v.non_negative("damper.a1_n_a2", d.a1_n_a2);
        v.non_negative("damper.c1_n_s_m_a2", d.c1_n_s_m_a2);
        if d.a1_n_a2 == 0.0 && d.c1_n_s_m_a2 == 0.0 && (d.a2_n_a != 0.0 || d.c2_n_s_m_a != 0.0) {
            v.fail(
                "damper.a1_n_a2",
                "the inverse model needs a1 > 0 or c1 > 0 (a quadratic in i)",
            );
        }
        let (lo, hi) = d.current_range_a;
        v.finite("damper.current_range_a", lo);
        v.finite("damper.current_range_a", hi);
        if lo < 0.0 {
            v.fail(
                "damper.current_range_a",
                format!("minimum current must not be negative, got {lo}"),
            );
        }
        if hi <= lo {
            v.fail(
                "damper.current_range_a",
                format!("current range is inverted or empty: ({lo}, {hi}); write (min, max) with min < max"),
            );
        }

        v.within("gravity_m_s2", self.gravity_m_s2, f64::MIN_POSITIVE, 100.0);
        v.within(
            "sign_smoothing_m_s",
            self.sign_smoothing_m_s,
            f64::MIN_POSITIVE,
            1.0,
        );
        v.within(
            "tick_period_s",
            self.tick_period_s,
            MIN_TICK_PERIOD_S,
            MAX_TICK_PERIOD_S,
        );
        let i = &self.integrator;
        if !(1..=4096).contains(&i.min_substeps) {
            v.fail(
                "integrator.min_substeps",
                format!("must be within [1, 4096], got {}", i.min_substeps),
            );
        }
        if !(i.min_substeps..=4096).contains(&i.max_substeps) {
            v.fail(
                "integrator.max_substeps",
                format!(
                    "must be within [min_substeps = {}, 4096], got {}",
                    i.min_substeps, i.max_substeps
                ),
            );
        }
        v.positive("integrator.position_tolerance_m", i.position_tolerance_m);
        v.positive(
            "integrator.velocity_tolerance_m_s",
            i.velocity_tolerance_m_s,
        );
        v.within(
            "integrator.relative_tolerance",
            i.relative_tolerance,
            0.0,
            1.0,
        );

        let c = &self.control;
        v.non_negative("control.zeta_heave", c.zeta_heave);
        v.non_negative("control.zeta_pitch", c.zeta_pitch);
        v.non_negative("control.zeta_roll", c.zeta_roll);
        for (name, value) in [
            ("control.max_current_a", c.max_current_a),
            ("control.passive_current_a", c.passive_current_a),
            ("control.initial_current_a", c.initial_current_a),
        ] {
            if v.finite(name, value) && lo <= hi && !(lo..=hi).contains(&value) {
                v.fail(
                    name,
                    format!(
                        "{} A is outside the damper's current range [{lo}, {hi}] A",
                        super::cut::short_number(value)
                    ),
                );
            }
        }
    }
}

impl VehicleConfig {
    /// Pitch lever arm to axle 1, l_1 = −x_1, m.
    pub fn l1_m(&self) -> f64 {
        -self.geometry.axle_x_m[0]
    }
    /// Pitch lever arm to axle 7, l_7 = x_7, m.
    pub fn l7_m(&self) -> f64 {
        self.geometry.axle_x_m[NUM_AXLES - 1]
    }
}
