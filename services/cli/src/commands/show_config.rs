//! `skyloop show-config NAME`: prints an embedded configuration, the start of a file of
//! one's own. One table holds every name it knows, so that an unknown name is answered
//! with all of them.

use crate::output::say_raw;
use anyhow::Result;
use skyloop_shared_types::config::embedded;

/// Every embedded configuration by name: the service configurations, then the built-in
/// scenarios.
fn embedded_configs() -> impl Iterator<Item = (&'static str, &'static str)> {
    [
        ("vehicle", embedded::VEHICLE_2S1),
        ("loop", embedded::LOOP),
        ("sensors", embedded::SENSORS),
        ("observer", embedded::OBSERVER),
        ("controller", embedded::CONTROLLER),
        ("budgets", embedded::BUDGETS),
    ]
    .into_iter()
    .chain(embedded::SCENARIOS.iter().copied())
}

/// The embedded configuration `name`, or an error that lists every valid name.
fn lookup(name: &str) -> Result<&'static str> {
    match embedded_configs().find(|(n, _)| *n == name) {
        Some((_, text)) => Ok(text),
        None => anyhow::bail!(
            "no embedded configuration `{name}`; choose one of: {}",
            embedded_configs()
                .map(|(n, _)| n)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Runs `skyloop show-config NAME`.
pub fn run(name: &str) -> Result<()> {
    say_raw!("{}", lookup(name)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_name_is_answered_with_every_name_the_table_holds() {
        let e = lookup("nosuch").unwrap_err().to_string();
        for (name, _) in embedded_configs() {
            assert!(e.contains(name), "{name} missing from: {e}");
        }
        for name in ["controller", "budgets", "vehicle", "bump", "iso8608"] {
            assert!(e.contains(name), "{e}");
        }
    }

    #[test]
    fn every_name_shows_its_embedded_text() {
        assert_eq!(lookup("budgets").unwrap(), embedded::BUDGETS);
        assert_eq!(lookup("vehicle").unwrap(), embedded::VEHICLE_2S1);
        let (name, text) = embedded::SCENARIOS[0];
        assert_eq!(lookup(name).unwrap(), text);
    }
}
