//! [`CampaignSpec`]: what a campaign runs, read from RON like every other skyloop
//! configuration (errors name the file, line and field), with the default campaign
//! compiled in (`configs/campaign.ron`).

use crate::cell::vehicle_label;
use serde::{Deserialize, Serialize};
use skyloop_model::LawKind;
use skyloop_shared_types::config::{
    from_ron_file, from_ron_str, ConfigError, GroundContact, LoadableConfig, RoadClass, Validator,
};
use std::path::Path;

/// The default campaign's text.
pub const DEFAULT_SPEC: &str = include_str!("../../../configs/campaign.ron");

/// The name standing for the embedded 2S1 in [`CampaignSpec::vehicles`].
pub const EMBEDDED_VEHICLE: &str = "embedded";

/// Most runs one campaign may hold (a typo such as 1000 speeds should not start a day's
/// work without being asked for).
pub const MAX_CELLS: usize = 100_000;

/// A campaign: the product of its lists, each combination one simulated drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSpec {
    /// ISO 8608 roughness classes.
    pub classes: Vec<RoadClass>,
    /// Vehicle speeds, m/s, each in (0, 50].
    pub speeds_m_s: Vec<f64>,
    /// Control laws by name (`passive`, `skyhook-linear`, `skyhook-nonlinear`,
    /// `hybrid`); `passive` must be one of them, being what the others are compared to.
    pub laws: Vec<String>,
    /// Seeds of the road's random phases.
    pub seeds: Vec<u64>,
    /// Vehicle configurations: `embedded` (the 2S1 built in) or a path to a vehicle RON
    /// file (relative paths from the campaign file's directory).
    pub vehicles: Vec<String>,
    /// Wheel-ground contact models, each applied to every vehicle.
    pub contacts: Vec<GroundContact>,
    /// Length of each drive, s, in (0, 600].
    pub duration_s: f64,
}

impl CampaignSpec {
    /// The default campaign.
    pub fn embedded() -> Self {
        from_ron_str(DEFAULT_SPEC, "embedded:campaign.ron")
            .expect("the embedded campaign is validated by the test suite")
    }

    /// The campaign in `path`.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        from_ron_file(path)
    }

    /// The laws, parsed (validation has checked every name).
    pub fn law_kinds(&self) -> Vec<LawKind> {
        self.laws
            .iter()
            .map(|name| LawKind::from_name(name).expect("validated"))
            .collect()
    }

    /// Number of runs.
    pub fn cell_count(&self) -> usize {
        [
            self.classes.len(),
            self.speeds_m_s.len(),
            self.laws.len(),
            self.seeds.len(),
            self.vehicles.len(),
            self.contacts.len(),
        ]
        .iter()
        .fold(1usize, |n, &k| n.saturating_mul(k))
    }
}

impl LoadableConfig for CampaignSpec {
    fn validate(&self, v: &mut Validator<'_>) {
        let lists = [
            ("classes", self.classes.len()),
            ("speeds_m_s", self.speeds_m_s.len()),
            ("laws", self.laws.len()),
            ("seeds", self.seeds.len()),
            ("vehicles", self.vehicles.len()),
            ("contacts", self.contacts.len()),
        ];
        for (field, len) in lists {
            if len == 0 {
                v.fail(field, "must name at least one");
            }
        }
        for (i, &speed) in self.speeds_m_s.iter().enumerate() {
            v.positive_up_to(&format!("speeds_m_s.{i}"), speed, 50.0, "ISO 8608 roads");
        }
        for (i, name) in self.laws.iter().enumerate() {
            if LawKind::from_name(name).is_none() {
                let known: Vec<&str> = LawKind::ALL.iter().map(|k| k.name()).collect();
                v.fail(
                    &format!("laws.{i}"),
                    format!("unknown law {name:?} (one of {})", known.join(", ")),
                );
            }
        }
        if !self.laws.iter().any(|l| l == LawKind::Passive.name()) {
            v.fail(
                "laws",
                "must include \"passive\": every law is compared to it",
            );
        }
        no_repeats(v, "classes", &self.classes);
        no_repeats(v, "laws", &self.laws);
        no_repeats(v, "seeds", &self.seeds);
        no_repeats(v, "vehicles", &self.vehicles);
        no_repeats(v, "contacts", &self.contacts);
        let bits: Vec<u64> = self.speeds_m_s.iter().map(|s| s.to_bits()).collect();
        no_repeats(v, "speeds_m_s", &bits);
        for (i, vehicle) in self.vehicles.iter().enumerate() {
            if vehicle.trim().is_empty() {
                v.fail(&format!("vehicles.{i}"), "must not be empty");
            }
            // Cells and tables name a vehicle by its label (a file's stem).
            let label = vehicle_label(vehicle);
            if let Some(other) = self.vehicles[..i]
                .iter()
                .find(|o| vehicle_label(o) == label)
            {
                v.fail(
                    &format!("vehicles.{i}"),
                    format!(
                        "{vehicle:?} and {other:?} would both be called {label:?}: rename one file"
                    ),
                );
            }
        }
        v.positive_up_to("duration_s", self.duration_s, 600.0, "one drive");
        if self.cell_count() > MAX_CELLS {
            v.fail(
                "classes",
                format!(
                    "the lists make {} runs, more than {MAX_CELLS}",
                    self.cell_count()
                ),
            );
        }
    }
}

/// A list must not name one thing twice (it would be run and counted twice).
fn no_repeats<T: PartialEq + std::fmt::Debug>(v: &mut Validator<'_>, field: &str, items: &[T]) {
    for (i, item) in items.iter().enumerate() {
        if items[..i].contains(item) {
            v.fail(&format!("{field}.{i}"), format!("{item:?} is listed twice"));
        }
    }
}
