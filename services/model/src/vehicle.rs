//! The 17-degree-of-freedom model of the 2S1: body heave, pitch and roll and 14 road
//! wheels; 14 spiral-spring packages, 4 MR dampers, and linear wheel-to-ground elements,
//! bilateral as in the paper or unilateral ([`GroundContact`]). Evaluates the equations of
//! motion and, alongside, the per-station stiffness and damping slopes and the per-wheel
//! contact slopes that the linearly implicit integrator needs.
//!
//! Coordinates are measured from the static equilibrium under gravity, which is solved for
//! at construction ([`VehicleModel::new`]); gravity and the static preloads stay in the
//! equations, so that "at rest stays at rest" is a property of the model, not of the
//! coordinates. A vehicle without a static equilibrium, or whose springs would be
//! deflected beyond a plausible travel to carry it ([`MAX_STATIC_DEFLECTION_M`]), is
//! refused, naming the file and the fields most likely at fault ([`ModelError`]).

use crate::damper::BinghamDamper;
use crate::kinematics::StationGeometry;
use crate::smooth::smooth_signs;
use crate::spring::SpiralSpring;
use crate::width::Width;
use nalgebra::{Matrix3, Vector3};
use skyloop_shared_types::config::{
    cut_long_runs, embedded, short_number, GroundContact, Loaded, VehicleConfig,
};
use skyloop_shared_types::state::{DamperCurrents, VehicleState, HEAVE, PITCH, ROLL, WHEEL0};
use skyloop_shared_types::stations::{
    station_axle, station_side, Side, DAMPER_STATIONS, NUM_DAMPERS, NUM_DOF, NUM_STATIONS,
};

/// Road height and vertical velocity under each of the 14 wheels.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RoadInput {
    /// Height of the road under each wheel, m (0 = the flat road of the equilibrium).
    pub height_m: [f64; NUM_STATIONS],
    /// Its rate of change, m/s.
    pub rate_m_s: [f64; NUM_STATIONS],
}

/// The equations of motion at one state: accelerations, element forces and the slopes
/// used by the integrator's Jacobian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// Generalised accelerations `[z̈ m/s², φ̈ rad/s², θ̈ rad/s², z̈_u m/s² × 14]`.
    pub acceleration: [f64; NUM_DOF],
    /// Spring force of each package, N.
    pub spring_force_n: [f64; NUM_STATIONS],
    /// Spring deflection of each package, m.
    pub spring_deflection_m: [f64; NUM_STATIONS],
    /// Wheel-to-ground force of each wheel (compression positive), N.
    pub ground_force_n: [f64; NUM_STATIONS],
    /// Force of each damper, N (extension positive).
    pub damper_force_n: [f64; NUM_DAMPERS],
    /// Relative velocity of each damper, m/s (extension positive).
    pub damper_velocity_m_s: [f64; NUM_DAMPERS],
    /// ∂(station element force)/∂(deflection), N/m: spring tangent stiffness.
    pub station_stiffness_n_m: [f64; NUM_STATIONS],
    /// ∂(station element force)/∂(deflection rate), N·s/m: friction and damper slopes.
    pub station_damping_n_s_m: [f64; NUM_STATIONS],
    /// ∂(ground force)/∂(road height − wheel position) of each wheel, N/m: k_t while the
    /// wheel is on the ground, 0 while a unilateral contact is open.
    pub contact_stiffness_n_m: [f64; NUM_STATIONS],
    /// ∂(ground force)/∂(road rate − wheel velocity) of each wheel, N·s/m: c_t on the
    /// ground, 0 while a unilateral contact is open.
    pub contact_damping_n_s_m: [f64; NUM_STATIONS],
}

impl Default for Evaluation {
    fn default() -> Self {
        Self {
            acceleration: [0.0; NUM_DOF],
            spring_force_n: [0.0; NUM_STATIONS],
            spring_deflection_m: [0.0; NUM_STATIONS],
            ground_force_n: [0.0; NUM_STATIONS],
            damper_force_n: [0.0; NUM_DAMPERS],
            damper_velocity_m_s: [0.0; NUM_DAMPERS],
            station_stiffness_n_m: [0.0; NUM_STATIONS],
            station_damping_n_s_m: [0.0; NUM_STATIONS],
            contact_stiffness_n_m: [0.0; NUM_STATIONS],
            contact_damping_n_s_m: [0.0; NUM_STATIONS],
        }
    }
}

/// Errors building the model from a configuration.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The vehicle configuration could not be loaded.
    #[error(transparent)]
    Config(#[from] skyloop_shared_types::ConfigError),
    /// The static equilibrium could not be found (the springs cannot carry the body, or
    /// the numbers overflow).
    #[error(
        "{}: no static equilibrium ({reason}); the fields most likely at fault: {suspects}",
        cut_long_runs(&.suspects.file)
    )]
    NoEquilibrium {
        /// What failed.
        reason: String,
        /// The file and the fields that set the equilibrium.
        suspects: Suspects,
    },
    /// The equilibrium was found but a spring package carries the body at rest with a
    /// deflection no package has: outside (0, [`MAX_STATIC_DEFLECTION_M`]].
    #[error(
        "{}: the springs cannot carry the body at rest: the spring package of station {} \
         would be deflected {deflection_m:.4} m, outside (0, {max_m}] m (a road-arm \
         suspension travels ≈ 0.3 m in all; the 2S1's deflection sensors span 0.3 m); the \
         fields most likely at fault: {suspects}",
        cut_long_runs(&.suspects.file),
        station_name(*.station)
    )]
    StaticDeflection {
        /// Station index `0..14`.
        station: usize,
        /// Its static spring deflection, m.
        deflection_m: f64,
        /// The plausible limit, m ([`MAX_STATIC_DEFLECTION_M`]).
        max_m: f64,
        /// The file and the fields that set the equilibrium.
        suspects: Suspects,
    },
}

/// Largest static spring deflection a vehicle may have at rest, m. A road-arm suspension
/// of a tracked vehicle travels about 0.3 m in all (the 2S1's deflection sensors span
/// 0.3 m, `configs/sensors.ron`); a package that needs more than that just to carry the
/// body at rest has bottomed out, even where the polynomial of Eq. (1) still balances.
pub const MAX_STATIC_DEFLECTION_M: f64 = 0.3;

/// A configuration field that sets the static equilibrium, with its value and line.
#[derive(Debug, Clone, PartialEq)]
pub struct Suspect {
    /// Dotted field path, e.g. `body.sprung_mass_kg`.
    pub field: &'static str,
    /// Its value in the configuration.
    pub value: f64,
    /// Its 1-based line in the file, when the text is known.
    pub line: Option<usize>,
}

/// The fields most likely at fault when a vehicle has no (plausible) static equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct Suspects {
    /// The vehicle file (or `embedded:` name; `vehicle configuration` when unknown).
    pub file: String,
    /// Sprung mass, spring polynomial, tyre stiffness and gravity, in that order.
    pub fields: Vec<Suspect>,
}

impl Suspects {
    /// The six fields of `config` that set the static equilibrium, their lines looked up
    /// by `line_of`.
    fn of(config: &VehicleConfig, file: &str, line_of: &dyn Fn(&str) -> Option<usize>) -> Self {
        let fields = [
            ("body.sprung_mass_kg", config.body.sprung_mass_kg),
            ("spring.p1_n_m5", config.spring.p1_n_m5),
            ("spring.p2_n_m3", config.spring.p2_n_m3),
            ("spring.p3_n_m", config.spring.p3_n_m),
            (
                "wheel.ground_stiffness_n_m",
                config.wheel.ground_stiffness_n_m,
            ),
            ("gravity_m_s2", config.gravity_m_s2),
        ]
        .into_iter()
        .map(|(field, value)| Suspect {
            field,
            value,
            line: line_of(field),
        })
        .collect();
        Self {
            file: file.to_string(),
            fields,
        }
    }
}

impl std::fmt::Display for Suspects {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let file = cut_long_runs(&self.file);
        for (i, s) in self.fields.iter().enumerate() {
            let sep = if i == 0 { "" } else { ", " };
            match s.line {
                Some(line) => write!(
                    f,
                    "{sep}{file}:{line}: `{}` = {}",
                    s.field,
                    short_number(s.value)
                )?,
                None => write!(f, "{sep}`{}` = {}", s.field, short_number(s.value))?,
            }
        }
        Ok(())
    }
}

/// `right-1` … `left-7`.
pub fn station_name(station: usize) -> String {
    let side = match station_side(station) {
        Side::Right => "right",
        Side::Left => "left",
    };
    format!("{side}-{}", station_axle(station) + 1)
}

/// The vehicle model with its static equilibrium.
#[derive(Debug, Clone)]
pub struct VehicleModel {
    /// The configuration it was built from.
    pub config: VehicleConfig,
    /// Station coordinates.
    pub geometry: StationGeometry,
    /// Spring package.
    pub spring: SpiralSpring,
    /// MR damper.
    pub damper: BinghamDamper,
    /// Generalised masses `[m_h, J_x, J_y, m_u × 14]`.
    pub mass: [f64; NUM_DOF],
    /// Static spring deflection of each package z_0,j, m.
    pub static_deflection_m: [f64; NUM_STATIONS],
    /// Static spring force of each package, N.
    pub static_spring_force_n: [f64; NUM_STATIONS],
    /// Static wheel-to-ground force (the preload), N.
    pub ground_preload_n: [f64; NUM_STATIONS],
    /// k_t, N/m.
    pub ground_stiffness_n_m: f64,
    /// c_t, N·s/m.
    pub ground_damping_n_s_m: f64,
    /// Bilateral (the paper's) or unilateral wheel-to-ground contact.
    pub ground_contact: GroundContact,
    /// g, m/s².
    pub gravity_m_s2: f64,
    /// The instructions [`VehicleModel::evaluate`] runs with.
    width: Width,
}

/// The smooth signs of one evaluation: a package's friction on each of the 14 stations,
/// then each of the 4 dampers' Coulomb term.
const SMOOTH_LANES: usize = NUM_STATIONS + NUM_DAMPERS;

impl VehicleModel {
    /// The model of the vehicle configuration at `path`, or of the embedded default. An
    /// error names the file (and the lines of the fields most likely at fault).
    pub fn load(path: Option<&std::path::Path>) -> Result<Self, ModelError> {
        Self::from_loaded(&embedded::vehicle_loaded(path)?)
    }

    /// The model of a loaded vehicle configuration; an error names its file and the lines
    /// of the fields most likely at fault.
    pub fn from_loaded(vehicle: &Loaded<VehicleConfig>) -> Result<Self, ModelError> {
        Self::build(vehicle, &|| {
            Suspects::of(vehicle, vehicle.origin(), &|f| vehicle.line_of(f))
        })
    }

    /// Builds the model and solves its static equilibrium (an error names the fields
    /// most likely at fault, without a file).
    pub fn new(config: &VehicleConfig) -> Result<Self, ModelError> {
        Self::build(config, &|| {
            Suspects::of(config, "vehicle configuration", &|_| None)
        })
    }

    /// `suspects` names the file and fields for an error.
    fn build(config: &VehicleConfig, suspects: &dyn Fn() -> Suspects) -> Result<Self, ModelError> {
        let eps = config.sign_smoothing_m_s;
        let geometry = StationGeometry::new(config);
        let spring = SpiralSpring::new(&config.spring, eps);
        let damper = BinghamDamper::new(&config.damper, eps);
        let mut mass = [config.wheel.unsprung_mass_kg; NUM_DOF];
        mass[HEAVE] = config.body.sprung_mass_kg;
        mass[PITCH] = config.body.pitch_inertia_kg_m2;
        mass[ROLL] = config.body.roll_inertia_kg_m2;
        let mut model = Self {
            config: config.clone(),
            geometry,
            spring,
            damper,
            mass,
            static_deflection_m: [0.0; NUM_STATIONS],
            static_spring_force_n: [0.0; NUM_STATIONS],
            ground_preload_n: [0.0; NUM_STATIONS],
            ground_stiffness_n_m: config.wheel.ground_stiffness_n_m,
            ground_damping_n_s_m: config.wheel.ground_damping_n_s_m,
            ground_contact: config.wheel.ground_contact,
            gravity_m_s2: config.gravity_m_s2,
            width: Width::detected(),
        };
        if let Err(reason) = model.solve_static_equilibrium() {
            return Err(ModelError::NoEquilibrium {
                reason: reason.into(),
                suspects: suspects(),
            });
        }
        model.check_static_deflection(suspects)?;
        Ok(model)
    }

    /// Every station's static spring deflection within (0, [`MAX_STATIC_DEFLECTION_M`]].
    fn check_static_deflection(&self, suspects: &dyn Fn() -> Suspects) -> Result<(), ModelError> {
        let plausible = |z: f64| z > 0.0 && z <= MAX_STATIC_DEFLECTION_M;
        match (0..NUM_STATIONS).find(|&j| !plausible(self.static_deflection_m[j])) {
            None => Ok(()),
            Some(station) => Err(ModelError::StaticDeflection {
                station,
                deflection_m: self.static_deflection_m[station],
                max_m: MAX_STATIC_DEFLECTION_M,
                suspects: suspects(),
            }),
        }
    }

    /// Static equilibrium of a rigid body on 14 series (spring + ground) elements whose
    /// unloaded geometry is level. The load sharing depends only on the stiffnesses, so a
    /// body pose `q = (z, φ, θ)` gives each station a series compression `−(z + xφ + yθ)`;
    /// Newton's method on `q` balances gravity, and each station's compression is split
    /// into spring deflection and ground compression by a 1-D Newton solve.
    /// Fails with the reason.
    fn solve_static_equilibrium(&mut self) -> Result<(), &'static str> {
        let g = self.gravity_m_s2;
        let m_u = self.config.wheel.unsprung_mass_kg;
        let k_t = self.ground_stiffness_n_m;
        let weight = self.mass[HEAVE] * g;
        // Series compression c(z_w) = z_w + (F_s(z_w) + m_u g)/k_t of one station.
        let split = |spring: &SpiralSpring, compression: f64| -> (f64, f64) {
            let mut z = spring.deflection_for_force_m(weight / NUM_STATIONS as f64);
            for _ in 0..100 {
                let f = spring.elastic_force_n(z);
                let r = z + (f + m_u * g) / k_t - compression;
                let dr = 1.0 + spring.elastic_stiffness_n_m(z) / k_t;
                z -= r / dr;
                if (r / dr).abs() < 1e-16 {
                    break;
                }
            }
            (
                z,
                spring.elastic_stiffness_n_m(z) * k_t / (spring.elastic_stiffness_n_m(z) + k_t),
            )
        };
        let z_sym = self
            .spring
            .deflection_for_force_m(weight / NUM_STATIONS as f64);
        let c_sym = z_sym + (self.spring.elastic_force_n(z_sym) + m_u * g) / k_t;
        let mut q = Vector3::new(-c_sym, 0.0, 0.0);
        let mut converged = false;
        for _ in 0..100 {
            let mut residual = Vector3::new(-weight, 0.0, 0.0);
            let mut jac = Matrix3::zeros();
            for j in 0..NUM_STATIONS {
                let lever = Vector3::from(self.geometry.lever(j));
                let (z, k_series) = split(&self.spring, -lever.dot(&q));
                residual += lever * self.spring.elastic_force_n(z);
                jac -= lever * lever.transpose() * k_series;
            }
            let Some(inv) = jac.try_inverse() else {
                return Err("singular support stiffness");
            };
            let dq = inv * residual;
            q -= dq;
            if residual.norm() <= 1e-9 * weight {
                converged = true;
                break;
            }
        }
        if !converged || !q.iter().all(|v| v.is_finite()) {
            return Err("Newton's iteration on the body pose did not converge");
        }
        for j in 0..NUM_STATIONS {
            let lever = Vector3::from(self.geometry.lever(j));
            let (z, _) = split(&self.spring, -lever.dot(&q));
            self.static_deflection_m[j] = z;
            self.static_spring_force_n[j] = self.spring.elastic_force_n(z);
            self.ground_preload_n[j] = self.static_spring_force_n[j] + m_u * g;
        }
        Ok(())
    }

    /// The equations of motion at `state` with `road` under the wheels and `currents` in
    /// the dampers; fills `out` (no allocation).
    pub fn evaluate(
        &self,
        state: &VehicleState,
        road: &RoadInput,
        currents: &DamperCurrents,
        out: &mut Evaluation,
    ) {
        self.width
            .run(|| self.equations_of_motion::<true>(state, road, currents, out));
    }

    /// The accelerations alone of [`VehicleModel::evaluate`], bit for bit the same: fills
    /// `out.acceleration` and leaves every other field of `out` as it was. The integrator's
    /// second stage needs nothing else, so it skips the slopes and the records.
    pub fn evaluate_accelerations(
        &self,
        state: &VehicleState,
        road: &RoadInput,
        currents: &DamperCurrents,
        out: &mut Evaluation,
    ) {
        self.width
            .run(|| self.equations_of_motion::<false>(state, road, currents, out));
    }

    /// The width the equations of motion run at ([`Width::detected`] unless set; every
    /// width gives the same bits).
    pub fn width(&self) -> Width {
        self.width
    }

    /// Runs the equations of motion at `width` (one the CPU lacks runs at the
    /// baseline); the results are the same to the bit.
    pub fn set_width(&mut self, width: Width) {
        self.width = width;
    }

    /// The stations' elements (the 14 packages, then the 4 dampers on their stations),
    /// then the ground contacts and the body. With `FULL` it also records the element
    /// forces and the Jacobian's slopes. Every force is summed in the same order as a
    /// station-by-station pass would, so the bits do not depend on the grouping.
    #[inline(always)]
    fn equations_of_motion<const FULL: bool>(
        &self,
        state: &VehicleState,
        road: &RoadInput,
        currents: &DamperCurrents,
        out: &mut Evaluation,
    ) {
        let geo = &self.geometry;
        // The smooth signs' lanes: the 14 packages' deflection rates, then the 4
        // dampers' velocities, computed in one batch (four lanes an instruction at AVX2).
        let mut deflection_m = [0.0; NUM_STATIONS];
        let mut smooth_velocity_m_s = [0.0; SMOOTH_LANES];
        for j in 0..NUM_STATIONS {
            deflection_m[j] = geo.deflection_m(state, j, self.static_deflection_m[j]);
            smooth_velocity_m_s[j] = geo.deflection_rate_m_s(state, j);
        }
        for (slot, &j) in DAMPER_STATIONS.iter().enumerate() {
            smooth_velocity_m_s[NUM_STATIONS + slot] = -smooth_velocity_m_s[j];
        }
        let mut smoothing_m_s = [self.spring.smoothing_m_s; SMOOTH_LANES];
        smoothing_m_s[NUM_STATIONS..].fill(self.damper.smoothing_m_s);
        let mut sign = [0.0; SMOOTH_LANES];
        let mut sign_slope_s_m = [0.0; SMOOTH_LANES];
        smooth_signs(
            &smooth_velocity_m_s,
            &smoothing_m_s,
            &mut sign,
            FULL.then_some(&mut sign_slope_s_m),
        );
        // Element force pushing body up and wheel down: spring minus damper (Eqs. 1, 2).
        let mut element_force_n = [0.0; NUM_STATIONS];
        for j in 0..NUM_STATIONS {
            let deflection = deflection_m[j];
            if FULL {
                let spring = self
                    .spring
                    .response_at_sign(deflection, sign[j], sign_slope_s_m[j]);
                element_force_n[j] = spring.force_n;
                out.spring_force_n[j] = spring.force_n;
                out.spring_deflection_m[j] = deflection;
                out.station_stiffness_n_m[j] = spring.stiffness_n_m;
                out.station_damping_n_s_m[j] = spring.damping_n_s_m;
            } else {
                element_force_n[j] = self.spring.force_at_sign_n(deflection, sign[j]);
            }
        }
        for (slot, &j) in DAMPER_STATIONS.iter().enumerate() {
            let lane = NUM_STATIONS + slot;
            let velocity = smooth_velocity_m_s[lane];
            let current_a = currents.current_a[slot];
            if FULL {
                let d = self.damper.response_at_sign(
                    current_a,
                    velocity,
                    sign[lane],
                    sign_slope_s_m[lane],
                );
                element_force_n[j] -= d.force_n;
                out.station_damping_n_s_m[j] += d.damping_n_s_m;
                out.damper_force_n[slot] = d.force_n;
                out.damper_velocity_m_s[slot] = velocity;
            } else {
                element_force_n[j] -= self.damper.force_at_sign_n(current_a, velocity, sign[lane]);
            }
        }
        let unilateral = self.ground_contact == GroundContact::Unilateral;
        let mut body_force = [-self.mass[HEAVE] * self.gravity_m_s2, 0.0, 0.0];
        for (j, &element_force) in element_force_n.iter().enumerate() {
            // F_b = F_pre + k_t (w − z_u) + c_t (ẇ − ż_u), compression positive.
            let bilateral = self.ground_preload_n[j]
                + self.ground_stiffness_n_m * (road.height_m[j] - state.position[WHEEL0 + j])
                + self.ground_damping_n_s_m * (road.rate_m_s[j] - state.velocity[WHEEL0 + j]);
            // Unilateral: F = max(0, F_b), an exact clip; its slopes are 0 off the ground.
            let off_ground = unilateral && bilateral <= 0.0;
            let ground = if off_ground { 0.0 } else { bilateral };
            body_force[0] += element_force;
            body_force[1] += geo.x_m[j] * element_force;
            body_force[2] += geo.y_m[j] * element_force;
            let m_u = self.mass[WHEEL0 + j];
            out.acceleration[WHEEL0 + j] = (ground - element_force) / m_u - self.gravity_m_s2;
            if FULL {
                out.ground_force_n[j] = ground;
                let (k, c) = if off_ground {
                    (0.0, 0.0)
                } else {
                    (self.ground_stiffness_n_m, self.ground_damping_n_s_m)
                };
                out.contact_stiffness_n_m[j] = k;
                out.contact_damping_n_s_m[j] = c;
            }
        }
        for (i, f) in body_force.iter().enumerate() {
            out.acceleration[i] = f / self.mass[i];
        }
    }

    /// Total mechanical energy relative to the static equilibrium, J: kinetic, elastic
    /// (springs and ground) and gravitational. Conserved when all damping and friction
    /// are off and the road is flat.
    pub fn mechanical_energy_j(&self, state: &VehicleState) -> f64 {
        let mut energy = 0.0;
        for i in 0..NUM_DOF {
            energy += 0.5 * self.mass[i] * state.velocity[i] * state.velocity[i];
        }
        energy += self.mass[HEAVE] * self.gravity_m_s2 * state.position[HEAVE];
        for j in 0..NUM_STATIONS {
            let z = self
                .geometry
                .deflection_m(state, j, self.static_deflection_m[j]);
            energy += self.spring.elastic_energy_j(z)
                - self.spring.elastic_energy_j(self.static_deflection_m[j]);
            let u = state.position[WHEEL0 + j];
            // Ground element: preload·(−u) + ½ k_t u²; a unilateral one stores nothing
            // beyond its release height u = F_pre/k_t (flat road). Wheel weight m_u g u.
            let u_ground = match self.ground_contact {
                GroundContact::Bilateral => u,
                GroundContact::Unilateral => {
                    u.min(self.ground_preload_n[j] / self.ground_stiffness_n_m)
                }
            };
            energy += -self.ground_preload_n[j] * u_ground
                + 0.5 * self.ground_stiffness_n_m * u_ground * u_ground;
            energy += self.mass[WHEEL0 + j] * self.gravity_m_s2 * u;
        }
        energy
    }

    /// Distance between the first and last axle, m.
    pub fn wheelbase_m(&self) -> f64 {
        let x = &self.config.geometry.axle_x_m;
        x[x.len() - 1] - x[0]
    }
}
