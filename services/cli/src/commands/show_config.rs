//! `skyloop show-config NAME`: prints an embedded configuration, the start of a file of
//! one's own. One table holds every name it knows, so that an unknown name is answered
//! with all of them. `show-config iceoryx2 [--instance I]` prints the instance's
//! iceoryx2.toml instead, for the stock `iox2` CLI.

use crate::output::say_raw;
use anyhow::{Context, Result};
use skyloop_runtime::iox2_config::instance_config_toml;
use skyloop_shared_types::config::embedded;

/// The name that asks for an instance's iceoryx2 configuration file.
pub const IOX2_NAME: &str = "iceoryx2";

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
            "no embedded configuration `{name}`; choose one of: {}, {IOX2_NAME}",
            embedded_configs()
                .map(|(n, _)| n)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Runs `skyloop show-config NAME [--instance I]` (`--instance` only with
/// [`IOX2_NAME`]: the usage check refuses it otherwise).
pub fn run(name: &str, instance: Option<&str>) -> Result<()> {
    if name == IOX2_NAME {
        let instance = match instance {
            Some(instance) => instance.to_string(),
            None => embedded::loop_or_file(None)?.instance,
        };
        let text = instance_config_toml(&instance)
            .with_context(|| format!("cannot write the iceoryx2 configuration of `{instance}`"))?;
        say_raw!("{text}")?;
        return Ok(());
    }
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
        for name in [
            "controller",
            "budgets",
            "vehicle",
            "bump",
            "iso8608",
            IOX2_NAME,
        ] {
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
