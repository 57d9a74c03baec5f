//! [`Cell`]: one drive of a campaign (a road class, speed, law, seed, vehicle and contact
//! model), what it is run from, and what is kept of it ([`CellMetrics`]).

use crate::spec::{CampaignSpec, EMBEDDED_VEHICLE};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use skyloop_model::metrics::RunMetrics;
use skyloop_shared_types::config::{
    embedded, GroundContact, RoadClass, RoadConfig, ScenarioConfig, VehicleConfig,
};

/// One drive of a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// ISO 8608 class of the road.
    pub class: RoadClass,
    /// Speed, m/s.
    pub speed_m_s: f64,
    /// The law's name.
    pub law: String,
    /// Seed of the road's random phases.
    pub seed: u64,
    /// The vehicle as the campaign lists it (`embedded` or a file).
    pub vehicle: String,
    /// The wheel-ground contact model.
    pub contact: GroundContact,
}

/// Every cell of `spec`, in a fixed order: vehicle, contact, class, speed, seed, law.
pub fn cells_of(spec: &CampaignSpec) -> Vec<Cell> {
    let mut cells = Vec::with_capacity(spec.cell_count());
    for vehicle in &spec.vehicles {
        for &contact in &spec.contacts {
            for &class in &spec.classes {
                for &speed_m_s in &spec.speeds_m_s {
                    for &seed in &spec.seeds {
                        for law in &spec.laws {
                            cells.push(Cell {
                                class,
                                speed_m_s,
                                law: law.clone(),
                                seed,
                                vehicle: vehicle.clone(),
                                contact,
                            });
                        }
                    }
                }
            }
        }
    }
    cells
}

impl Cell {
    /// A file-name-safe id, unique within a campaign:
    /// `embedded-bilateral-C-12-seed1-skyhook-nonlinear`.
    pub fn id(&self) -> String {
        let vehicle: String = vehicle_label(&self.vehicle)
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        format!(
            "{vehicle}-{}-{:?}-{}-seed{}-{}",
            self.contact.name(),
            self.class,
            speed_text(self.speed_m_s),
            self.seed,
            self.law
        )
    }

    /// The scenario it drives: the embedded ISO 8608 road with this cell's class, speed
    /// and seed, for `duration_s`.
    pub fn scenario(&self, duration_s: f64) -> ScenarioConfig {
        let mut scenario = embedded::scenario("iso8608")
            .expect("the embedded iso8608 scenario is validated by the test suite");
        let RoadConfig::Iso8608(road) = &mut scenario.road else {
            unreachable!("the embedded iso8608 scenario is an ISO 8608 road")
        };
        road.class = self.class;
        road.speed_m_s = self.speed_m_s;
        road.seed = self.seed;
        scenario.name = format!("iso8608-{:?}-{}", self.class, speed_text(self.speed_m_s));
        scenario.description = format!(
            "ISO 8608 class {:?} random road at {} m/s, seed {}",
            self.class,
            speed_text(self.speed_m_s),
            self.seed
        );
        scenario.duration_s = duration_s;
        scenario
    }

    /// A digest of everything the drive's result depends on: the vehicle (with this
    /// contact), the scenario, the law and skyloop's version. A stored result whose
    /// fingerprint differs is computed again.
    pub fn fingerprint(&self, vehicle: &VehicleConfig, scenario: &ScenarioConfig) -> String {
        let inputs = serde_json::json!({
            "vehicle": vehicle,
            "scenario": scenario,
            "law": self.law,
            "skyloop": env!("CARGO_PKG_VERSION"),
        });
        let digest = Sha256::digest(inputs.to_string().as_bytes());
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// The label of a listed vehicle: `embedded`, or a file's stem.
pub fn vehicle_label(vehicle: &str) -> &str {
    if vehicle == EMBEDDED_VEHICLE {
        return vehicle;
    }
    std::path::Path::new(vehicle)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(vehicle)
}

/// A speed as the ids and tables print it: `12`, `7.5`.
pub fn speed_text(speed_m_s: f64) -> String {
    format!("{speed_m_s}")
}

/// What a campaign keeps of one drive: comfort, suspension and road holding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellMetrics {
    /// ISO 2631-1 Wk-weighted RMS of the heave acceleration, m/s² (comfort).
    pub heave_wk_rms_m_s2: f64,
    /// Vibration dose value of the Wk-weighted heave acceleration, m/s^1.75.
    pub heave_vdv_m_s1_75: f64,
    /// Unweighted RMS of the heave, pitch and roll accelerations.
    pub heave_acc_rms_m_s2: f64,
    /// Pitch acceleration RMS, rad/s².
    pub pitch_acc_rms_rad_s2: f64,
    /// Roll acceleration RMS, rad/s².
    pub roll_acc_rms_rad_s2: f64,
    /// Largest spring deflection from static, m.
    pub suspension_travel_max_m: f64,
    /// Smallest ground force of any wheel, N (negative: bilateral tension).
    pub ground_force_min_n: f64,
    /// Largest dynamic load coefficient of a wheel (σ of its ground force ÷ static load).
    pub dlc_max: f64,
    /// Dynamic load coefficient averaged over the 14 wheels.
    pub dlc_mean: f64,
    /// Largest fraction of the drive one wheel spent off the ground (F ≤ 0).
    pub off_ground_max: f64,
    /// Lift-off events over the 14 wheels.
    pub lift_offs: u64,
    /// Mean power the dampers dissipate, W.
    pub damper_power_mean_w: f64,
}

impl From<&RunMetrics> for CellMetrics {
    fn from(m: &RunMetrics) -> Self {
        let dlc_mean = m
            .wheels
            .iter()
            .map(|w| w.dynamic_load_coefficient)
            .sum::<f64>()
            / m.wheels.len() as f64;
        Self {
            heave_wk_rms_m_s2: m.heave_acc_wk_rms_m_s2,
            heave_vdv_m_s1_75: m.heave_vdv_m_s1_75,
            heave_acc_rms_m_s2: m.heave_acc_rms,
            pitch_acc_rms_rad_s2: m.pitch_acc_rms,
            roll_acc_rms_rad_s2: m.roll_acc_rms,
            suspension_travel_max_m: m.suspension_travel_max_m,
            ground_force_min_n: m.ground_force_min_n,
            dlc_max: m.dynamic_load_coefficient_max,
            dlc_mean,
            off_ground_max: m.fraction_off_ground_max,
            lift_offs: m.lift_off_events_total,
            damper_power_mean_w: m.damper_power_mean_w,
        }
    }
}

/// A drive's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    /// The drive.
    pub cell: Cell,
    /// [`Cell::fingerprint`] of its inputs.
    pub fingerprint: String,
    /// The trajectory's digest (as `skyloop sim` prints it).
    pub digest: String,
    /// What is kept of it.
    pub metrics: CellMetrics,
}
