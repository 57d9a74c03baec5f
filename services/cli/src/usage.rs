//! Reading the command line: clap's parse, then the checks clap cannot express, so that
//! an option the command would silently ignore is an error instead (exit status 2, in
//! clap's words, naming the option and the subcommand): the global `--config` with a
//! subcommand that reads no vehicle configuration, `--speed`, `--frequency` or `--seed`
//! with a scenario that has no such thing, `bench observer --observer`. Help and the
//! version go to standard output through [`crate::output`], so that writing them fails
//! like any other output rather than silently.

use crate::args::{BenchCommand, Cli, Command, ScenarioArgs};
use crate::output::{flush_stdout, StdoutError};
use clap::error::ErrorKind;
use clap::{CommandFactory, Parser};
use skyloop_shared_types::config::{embedded, RoadConfig};

/// The command line to run, or `None` when it asked for help or the version (printed
/// here; the error is a failure to write them). A usage error exits here with clap's
/// message and status 2.
pub fn parse() -> Result<Option<Cli>, StdoutError> {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => e.exit(),
        Err(help_or_version) => {
            help_or_version.print()?;
            flush_stdout()?;
            return Ok(None);
        }
    };
    if let Err(e) = check(&cli) {
        e.exit();
    }
    Ok(Some(cli))
}

/// Refuses an option that `cli`'s subcommand would not use.
pub fn check(cli: &Cli) -> Result<(), clap::Error> {
    if cli.config.is_some() {
        if let Some(path) = reads_no_vehicle_config(&cli.command) {
            return Err(unused(
                path,
                "--config <FILE>",
                "it reads no vehicle configuration",
            ));
        }
    }
    match &cli.command {
        Command::Sim(a) => scenario_options(&["sim"], &a.run, a.frequency, a.seed),
        Command::Estimate(a) => scenario_options(&["estimate"], &a.run, None, None),
        Command::Run(a) => scenario_options(&["run"], &a.run, None, None),
        Command::ShowConfig {
            name,
            instance: Some(_),
        } if name != crate::commands::show_config::IOX2_NAME => Err(unused(
            &["show-config"],
            "--instance <INSTANCE>",
            "only `show-config iceoryx2` is of an instance",
        )),
        Command::Bench(BenchCommand::Observer(a)) if a.observer.observer.is_some() => Err(unused(
            &["bench", "observer"],
            "--observer <KIND>",
            "it measures every observer kind",
        )),
        _ => Ok(()),
    }
}

/// The subcommand path of a command that ignores `--config`.
fn reads_no_vehicle_config(command: &Command) -> Option<&'static [&'static str]> {
    use crate::args::LawCommand;
    match command {
        Command::ShowConfig { .. } => Some(&["show-config"]),
        Command::Cleanup(_) => Some(&["cleanup"]),
        Command::List(_) => Some(&["list"]),
        Command::Top(_) => Some(&["top"]),
        Command::BridgeListen(_) => Some(&["bridge-listen"]),
        Command::Law(LawCommand::Swap(_)) => Some(&["law", "swap"]),
        Command::Law(LawCommand::Status(_)) => Some(&["law", "status"]),
        Command::Bench(BenchCommand::Hog) => Some(&["bench", "hog"]),
        Command::Bench(BenchCommand::IpcPong { .. }) => Some(&["bench", "ipc-pong"]),
        _ => None,
    }
}

/// `--speed`, `--frequency` and `--seed` only with a scenario that has that quantity. A
/// scenario that does not load is left to the command, which reports the file, line and
/// field (exit status 1).
fn scenario_options(
    path: &[&str],
    run: &ScenarioArgs,
    frequency_hz: Option<f64>,
    seed: Option<u64>,
) -> Result<(), clap::Error> {
    let Ok(scenario) = embedded::scenario(&run.scenario) else {
        return Ok(());
    };
    let name = &scenario.name;
    if run.speed.is_some() && scenario.speed_m_s().is_none() {
        return Err(unused(
            path,
            "--speed <M_PER_S>",
            format!("scenario `{name}` has no vehicle speed (only bump and iso8608 roads do)"),
        ));
    }
    if frequency_hz.is_some() && !matches!(scenario.road, RoadConfig::Sine(_)) {
        return Err(unused(
            path,
            "--frequency <HZ>",
            format!("scenario `{name}` is not a sine road"),
        ));
    }
    if seed.is_some() && !matches!(scenario.road, RoadConfig::Iso8608(_)) {
        return Err(unused(
            path,
            "--seed <SEED>",
            format!("scenario `{name}` is not an iso8608 random road"),
        ));
    }
    Ok(())
}

/// clap's error for `option` given to the subcommand at `path`, with its usage.
fn unused(path: &[&str], option: &str, why: impl std::fmt::Display) -> clap::Error {
    let mut root = Cli::command();
    root.build();
    let mut cmd = &mut root;
    for name in path {
        cmd = cmd
            .find_subcommand_mut(name)
            .expect("a subcommand path of the skyloop CLI");
    }
    let shown = format!("skyloop {}", path.join(" "));
    cmd.error(
        ErrorKind::ArgumentConflict,
        format!("the argument '{option}' cannot be used with '{shown}': {why}"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checked(args: &[&str]) -> Result<(), clap::Error> {
        let cli = Cli::try_parse_from(std::iter::once("skyloop").chain(args.iter().copied()))
            .expect("a command line clap accepts");
        check(&cli)
    }

    fn refused(args: &[&str]) -> String {
        let e = checked(args).expect_err("refused");
        assert_eq!(e.exit_code(), 2, "{args:?}");
        e.to_string()
    }

    #[test]
    fn the_command_line_is_consistent_and_its_defaults_pass_every_check() {
        Cli::command().debug_assert();
        // Defaults do not trigger `requires` (`--inject-every`, `--swap-laws` have one).
        for args in [
            &["sim"][..],
            &["estimate"],
            &["run"],
            &["demo"],
            &["paper"],
            &["bench", "latency"],
            &["bench", "sim"],
            &["bench", "observer"],
            &["bench", "accuracy"],
            &["law", "status"],
            &["show-config"],
        ] {
            assert!(checked(args).is_ok(), "{args:?}");
        }
    }

    #[test]
    fn config_is_refused_by_every_subcommand_that_reads_no_vehicle() {
        for args in [
            &["--config", "v.ron", "show-config"][..],
            &["cleanup", "--instance", "i", "--config", "v.ron"],
            &["--config", "v.ron", "law", "swap", "--law", "passive"],
            &["law", "status", "--config", "v.ron"],
            &["--config", "v.ron", "bench", "hog"],
            &[
                "--config",
                "v.ron",
                "bench",
                "ipc-pong",
                "--instance",
                "i",
                "--samples",
                "1",
                "--period-us",
                "1",
            ],
        ] {
            let text = refused(args);
            assert!(text.contains("'--config <FILE>'"), "{args:?}: {text}");
            let sub = args
                .iter()
                .find(|a| ["show-config", "cleanup", "law", "bench"].contains(a))
                .unwrap();
            assert!(text.contains(&format!("'skyloop {sub}")), "{text}");
            assert!(text.contains("Usage: skyloop "), "{text}");
        }
        // Those that read it keep it.
        for args in [
            &["--config", "v.ron", "sim"][..],
            &["bench", "accuracy", "--config", "v.ron"],
            &["--config", "v.ron", "run"],
        ] {
            assert!(checked(args).is_ok(), "{args:?}");
        }
    }

    #[test]
    fn scenario_options_need_a_scenario_that_has_them() {
        let text = refused(&["sim", "--scenario", "bump", "--frequency", "5"]);
        assert!(text.contains("'--frequency <HZ>'") && text.contains("'skyloop sim'"));
        assert!(text.contains("not a sine road"), "{text}");
        assert!(refused(&["sim", "--scenario", "sine", "--seed", "3"]).contains("--seed"));
        for command in ["sim", "estimate", "run"] {
            let text = refused(&[command, "--scenario", "step-roll", "--speed", "12"]);
            assert!(text.contains("no vehicle speed"), "{text}");
            assert!(text.contains(&format!("'skyloop {command}'")), "{text}");
        }
        assert!(checked(&["sim", "--scenario", "sine", "--frequency", "5"]).is_ok());
        assert!(checked(&[
            "sim",
            "--scenario",
            "iso8608",
            "--seed",
            "3",
            "--speed",
            "9"
        ])
        .is_ok());
        // A scenario that does not load is the command's to report.
        assert!(checked(&["sim", "--scenario", "no-such.ron", "--frequency", "5"]).is_ok());
    }

    #[test]
    fn bench_observer_refuses_an_observer_kind() {
        let text = refused(&["bench", "observer", "--observer", "fixed"]);
        assert!(text.contains("'skyloop bench observer'"), "{text}");
        assert!(checked(&["bench", "observer", "--seconds", "2"]).is_ok());
    }
}
