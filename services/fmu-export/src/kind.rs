//! What an FMU holds: the plant (the 2S1 on its road, with its sensors) or one built-in
//! control law; and the names that follow from it (modelIdentifier, model name).

use skyloop_model::LawKind;

/// What an FMU is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportKind {
    /// The vehicle: road, spring packages, MR dampers, sensors.
    Plant,
    /// A built-in law, the code the native plugins step.
    Law(LawKind),
}

impl ExportKind {
    /// `skyloop_2s1` for the plant, `skyloop_law_<name with - as _>` for a law: the
    /// binary's file name in the archive and the FMI function prefix's namesake.
    pub fn model_identifier(self) -> String {
        match self {
            ExportKind::Plant => "skyloop_2s1".to_string(),
            ExportKind::Law(k) => format!("skyloop_law_{}", k.name().replace('-', "_")),
        }
    }

    /// The model name shown by importers.
    pub fn model_name(self) -> String {
        match self {
            ExportKind::Plant => "skyloop 2S1 tracked vehicle".to_string(),
            ExportKind::Law(k) => format!("skyloop {} control law", k.name()),
        }
    }

    /// `plant` or the law's name.
    pub fn name(self) -> &'static str {
        match self {
            ExportKind::Plant => "plant",
            ExportKind::Law(k) => k.name(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_are_c_names() {
        assert_eq!(ExportKind::Plant.model_identifier(), "skyloop_2s1");
        assert_eq!(
            ExportKind::Law(LawKind::SkyhookNonlinear).model_identifier(),
            "skyloop_law_skyhook_nonlinear"
        );
        for k in LawKind::ALL {
            let id = ExportKind::Law(k).model_identifier();
            assert!(
                id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
                "{id}"
            );
        }
    }
}
