//! `resources/skyloop-fmu.ron`, the configuration baked into an FMU: what the FMU is (the
//! plant or a law, by name), its FMI version and model identifier, the vehicle and sensor
//! configurations, and the token (FMI 2.0 `guid`, FMI 3.0 `instantiationToken`).
//!
//! The token is a digest of everything the binary must agree on with the
//! modelDescription: the kind, the version, the variable table (names, value references,
//! types, starts) and both configurations. The one binary serves every skyloop FMU, so at
//! instantiation it reads this file, recomputes the token from what it read with its own
//! variable table, and refuses an FMU whose token differs (an edited file, or a binary of
//! another skyloop version with other value references) as well as an importer whose
//! token differs from the file's.

use crate::error::ExportError;
use crate::fmi_version::FmiVersion;
use crate::kind::ExportKind;
use crate::variables::VariableTable;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use skyloop_model::LawKind;
use skyloop_shared_types::config::{from_ron_str, SensorConfig, VehicleConfig};
use skyloop_shared_types::ConfigError;
use std::fmt::Write as _;

/// The file's name inside `resources/`.
pub const RESOURCE_FILE: &str = "skyloop-fmu.ron";

/// The file format this crate writes and reads.
pub const FORMAT: u32 = 1;

/// What the FMU is, as the file names it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum BakedKind {
    /// The vehicle.
    Plant,
    /// The built-in law of this name ([`LawKind::name`]).
    Law(String),
}

/// The content of `resources/skyloop-fmu.ron`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BakedConfig {
    /// [`FORMAT`].
    pub format: u32,
    /// The FMI version of the archive.
    pub fmi: FmiVersion,
    /// The modelIdentifier.
    pub model_identifier: String,
    /// What the FMU is.
    pub what: BakedKind,
    /// The FMI 2.0 guid / FMI 3.0 instantiationToken.
    pub token: String,
    /// The vehicle (valid: checked when written and when read).
    pub vehicle: VehicleConfig,
    /// The sensors (valid: checked when written and when read).
    pub sensors: SensorConfig,
}

/// Why a baked configuration cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum BakedError {
    /// The file is not this format's RON.
    #[error("{file}: not a skyloop FMU configuration: {reason}")]
    Parse {
        /// The file.
        file: String,
        /// ron's message.
        reason: String,
    },
    /// A format this binary does not read.
    #[error("{file}: format {found}, this binary reads format {FORMAT}")]
    Format {
        /// The file.
        file: String,
        /// The format found.
        found: u32,
    },
    /// A configuration in the file breaks a rule.
    #[error("{file}: the {what} is invalid: {source}")]
    Config {
        /// The file.
        file: String,
        /// Which configuration.
        what: &'static str,
        /// The rule broken (boxed: it is large and errors are rare).
        source: Box<ConfigError>,
    },
    /// A law this binary does not have.
    #[error("{file}: unknown law `{name}`")]
    UnknownLaw {
        /// The file.
        file: String,
        /// The name found.
        name: String,
    },
    /// The token does not match the content.
    #[error(
        "{file}: its token {found} does not match its content ({expected}): the file was \
         edited, or the FMU's binary comes from another skyloop version than its \
         modelDescription"
    )]
    Token {
        /// The file.
        file: String,
        /// The token in the file.
        found: String,
        /// The token this binary computes from the content.
        expected: String,
    },
}

impl BakedConfig {
    /// The configuration of an FMU of `kind` for `fmi`, with its token. The vehicle and
    /// sensor configurations are checked by their own rules.
    pub fn new(
        kind: ExportKind,
        fmi: FmiVersion,
        vehicle: &VehicleConfig,
        sensors: &SensorConfig,
    ) -> Result<Self, ExportError> {
        let config = |what: &'static str| {
            move |source| ExportError::Config {
                what,
                source: Box::new(source),
            }
        };
        validated_vehicle_ron(vehicle, "vehicle configuration")
            .map_err(config("vehicle configuration"))?;
        validated_sensors_ron(sensors, "sensor configuration")
            .map_err(config("sensor configuration"))?;
        let mut baked = Self {
            format: FORMAT,
            fmi,
            model_identifier: kind.model_identifier(),
            what: match kind {
                ExportKind::Plant => BakedKind::Plant,
                ExportKind::Law(k) => BakedKind::Law(k.name().to_string()),
            },
            token: String::new(),
            vehicle: vehicle.clone(),
            sensors: sensors.clone(),
        };
        baked.token = baked.expected_token();
        Ok(baked)
    }

    /// Reads the file's `text` (`file` names it in errors): parses it, checks the format,
    /// both configurations, the law's name and the token.
    pub fn from_ron(text: &str, file: &str) -> Result<Self, BakedError> {
        let baked: Self = ron::from_str(text).map_err(|e| BakedError::Parse {
            file: file.to_string(),
            reason: e.to_string(),
        })?;
        if baked.format != FORMAT {
            return Err(BakedError::Format {
                file: file.to_string(),
                found: baked.format,
            });
        }
        let config = |what: &'static str| {
            move |source| BakedError::Config {
                file: file.to_string(),
                what,
                source: Box::new(source),
            }
        };
        validated_vehicle_ron(&baked.vehicle, file).map_err(config("vehicle configuration"))?;
        validated_sensors_ron(&baked.sensors, file).map_err(config("sensor configuration"))?;
        baked.kind().map_err(|name| BakedError::UnknownLaw {
            file: file.to_string(),
            name,
        })?;
        let expected = baked.expected_token();
        if baked.token != expected {
            return Err(BakedError::Token {
                file: file.to_string(),
                found: baked.token,
                expected,
            });
        }
        Ok(baked)
    }

    /// The file's text.
    pub fn to_ron(&self) -> Result<String, ExportError> {
        let body =
            ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default()).map_err(|e| {
                ExportError::Serialize {
                    what: "FMU configuration",
                    reason: e.to_string(),
                }
            })?;
        Ok(format!(
            "// The configuration baked into this skyloop FMU (read by its binary at \
             instantiation).\n// Do not edit: the token is a digest of this content and \
             of the modelDescription's variables.\n{body}\n"
        ))
    }

    /// What the FMU is; `Err` with the name of a law this crate does not have.
    pub fn kind(&self) -> Result<ExportKind, String> {
        match &self.what {
            BakedKind::Plant => Ok(ExportKind::Plant),
            BakedKind::Law(name) => LawKind::from_name(name)
                .map(ExportKind::Law)
                .ok_or_else(|| name.clone()),
        }
    }

    /// The FMU's variables.
    pub fn variables(&self) -> VariableTable {
        match self.kind() {
            Ok(ExportKind::Law(k)) => VariableTable::law(k),
            // An unknown law is refused by `from_ron`; the plant's table is the fallback of
            // a configuration built in code.
            _ => VariableTable::plant(&self.vehicle),
        }
    }

    /// The token of this content (everything but the `token` field).
    pub fn expected_token(&self) -> String {
        let mut text = String::new();
        let _ = writeln!(text, "skyloop-fmu token, format {}", self.format);
        let _ = writeln!(text, "fmi {}", self.fmi.as_str());
        let _ = writeln!(text, "model_identifier {}", self.model_identifier);
        let _ = writeln!(text, "what {:?}", self.what);
        for v in &self.variables().variables {
            let _ = writeln!(
                text,
                "{} {} {} {} {:?} {} {}",
                v.value_reference,
                v.name,
                v.causality.as_str(),
                v.variability.as_str(),
                v.var_type,
                v.unit.unwrap_or("-"),
                v.start.as_ref().map(|s| s.to_string()).unwrap_or_default()
            );
        }
        let _ = writeln!(text, "vehicle\n{}", compact_ron(&self.vehicle));
        let _ = writeln!(text, "sensors\n{}", compact_ron(&self.sensors));
        let digest = Sha256::digest(text.as_bytes());
        let hex: String = digest[..16].iter().map(|b| format!("{b:02x}")).collect();
        format!(
            "{{{}-{}-{}-{}-{}}}",
            &hex[0..8],
            &hex[8..12],
            &hex[12..16],
            &hex[16..20],
            &hex[20..32]
        )
    }
}

/// A configuration's compact RON text (what the token digests; the configurations are
/// plain data, which RON always writes).
fn compact_ron<T: Serialize>(value: &T) -> String {
    ron::to_string(value).unwrap_or_default()
}

/// Checks `vehicle` by the vehicle file's rules (it is written as RON and read back, as a
/// file would be), naming `origin` in errors.
fn validated_vehicle_ron(vehicle: &VehicleConfig, origin: &str) -> Result<(), ConfigError> {
    check_by_file_rules::<VehicleConfig>(vehicle, origin)
}

/// Checks `sensors` by the sensor file's rules.
fn validated_sensors_ron(sensors: &SensorConfig, origin: &str) -> Result<(), ConfigError> {
    check_by_file_rules::<SensorConfig>(sensors, origin)
}

fn check_by_file_rules<T>(value: &T, origin: &str) -> Result<(), ConfigError>
where
    T: skyloop_shared_types::config::LoadableConfig + Serialize,
{
    let text =
        ron::ser::to_string_pretty(value, ron::ser::PrettyConfig::default()).map_err(|e| {
            ConfigError::Parse {
                file: origin.to_string(),
                line: 1,
                column: 1,
                field: None,
                message: e.to_string(),
            }
        })?;
    from_ron_str::<T>(&text, origin).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::config::{embedded, GroundContact};

    fn plant() -> BakedConfig {
        BakedConfig::new(
            ExportKind::Plant,
            FmiVersion::V2,
            &embedded::vehicle(),
            &embedded::sensors_or_file(None).unwrap(),
        )
        .unwrap()
    }

    #[test]
    fn the_file_reads_back_bit_for_bit_with_its_token() {
        let baked = plant();
        let text = baked.to_ron().unwrap();
        let back = BakedConfig::from_ron(&text, "skyloop-fmu.ron").unwrap();
        assert_eq!(back, baked);
        assert!(
            baked.token.starts_with('{') && baked.token.len() == 38,
            "{}",
            baked.token
        );
    }

    #[test]
    fn a_unilateral_vehicle_is_baked_and_read_back_with_its_contact() {
        let mut vehicle = embedded::vehicle();
        vehicle.wheel.ground_contact = GroundContact::Unilateral;
        let sensors = embedded::sensors_or_file(None).unwrap();
        let baked =
            BakedConfig::new(ExportKind::Plant, FmiVersion::V2, &vehicle, &sensors).unwrap();
        let text = baked.to_ron().unwrap();
        assert!(text.contains("Unilateral"), "{text}");
        let back = BakedConfig::from_ron(&text, "skyloop-fmu.ron").unwrap();
        assert_eq!(back.vehicle.wheel.ground_contact, GroundContact::Unilateral);
        // The bilateral default bakes as before: the field is left out.
        assert!(!plant().to_ron().unwrap().contains("ground_contact"));
        assert_ne!(baked.token, plant().token);
    }

    #[test]
    fn the_token_depends_on_kind_version_and_configuration() {
        let sensors = embedded::sensors_or_file(None).unwrap();
        let vehicle = embedded::vehicle();
        let token =
            |kind, fmi, v: &VehicleConfig| BakedConfig::new(kind, fmi, v, &sensors).unwrap().token;
        let base = token(ExportKind::Plant, FmiVersion::V2, &vehicle);
        assert_eq!(base, token(ExportKind::Plant, FmiVersion::V2, &vehicle));
        assert_ne!(base, token(ExportKind::Plant, FmiVersion::V3, &vehicle));
        assert_ne!(
            base,
            token(ExportKind::Law(LawKind::Passive), FmiVersion::V2, &vehicle)
        );
        let mut heavier = vehicle.clone();
        heavier.body.sprung_mass_kg += 1.0;
        assert_ne!(base, token(ExportKind::Plant, FmiVersion::V2, &heavier));
    }

    #[test]
    fn an_edited_file_is_refused_naming_the_token() {
        let text = plant().to_ron().unwrap().replace("13600.0", "13601.0");
        let e = BakedConfig::from_ron(&text, "skyloop-fmu.ron").unwrap_err();
        assert!(matches!(e, BakedError::Token { .. }), "{e}");
    }

    #[test]
    fn an_invalid_vehicle_is_refused_when_exported() {
        let mut v = embedded::vehicle();
        v.body.sprung_mass_kg = -1.0;
        let e = BakedConfig::new(
            ExportKind::Plant,
            FmiVersion::V3,
            &v,
            &embedded::sensors_or_file(None).unwrap(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("vehicle configuration") && e.contains("body.sprung_mass_kg"),
            "{e}"
        );
    }

    #[test]
    fn an_unknown_law_is_refused_when_read() {
        let mut b = BakedConfig::new(
            ExportKind::Law(LawKind::Passive),
            FmiVersion::V3,
            &embedded::vehicle(),
            &embedded::sensors_or_file(None).unwrap(),
        )
        .unwrap();
        b.what = BakedKind::Law("magic".into());
        b.token = b.expected_token();
        let e = BakedConfig::from_ron(&b.to_ron().unwrap(), "f.ron").unwrap_err();
        assert_eq!(e.to_string(), "f.ron: unknown law `magic`");
    }
}
