//! The subcommands. Each loads what it needs (the vehicle configuration, a scenario),
//! validates the command line against it, runs the model library and writes results.

mod bench;
mod bench_law;
mod bench_observer;
mod bridge;
mod bridge_listen;
mod campaign;
mod cleanup;
mod demo;
mod estimate;
mod export;
mod fmu;
pub mod latency;
pub mod law;
mod list;
mod paper;
pub mod record;
pub mod replay;
mod run;
pub mod show_config;
mod sim;
mod top;

use crate::args::{BenchCommand, Cli, Command, FmuCommand, LawCommand};
use anyhow::Result;
use skyloop_model::VehicleModel;
use skyloop_shared_types::config::embedded;
use std::path::Path;

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    crate::output::set_json_stdout(cli.command.json_stdout());
    match &cli.command {
        Command::Sim(args) => sim::run(&load_model(cli.config.as_deref())?, args),
        Command::Paper(args) => paper::run(&load_model(cli.config.as_deref())?, args),
        Command::Estimate(args) => {
            estimate::run(&load_model(cli.config.as_deref())?, args).map(|_| ())
        }
        Command::Run(args) => run::run(cli.config.as_deref(), args)
            .and_then(|result| {
                if args.json {
                    crate::output::print_document(&result.json)?;
                }
                Ok(result.into_checked()?)
            })
            .map(|_| ()),
        Command::Demo(args) => demo::run(cli.config.as_deref(), args),
        Command::Campaign(args) => campaign::run(cli.config.as_deref(), args),
        Command::Bench(BenchCommand::Sim(args)) => {
            bench::run_sim(&load_model(cli.config.as_deref())?, args)
        }
        Command::Bench(BenchCommand::Latency(args)) => {
            latency::run(cli.config.as_deref(), args).map_err(anyhow::Error::from)
        }
        Command::Bench(BenchCommand::Hog) => latency::hog(),
        Command::Bench(BenchCommand::IpcPong {
            instance,
            cpu,
            samples,
            period_us,
        }) => latency::ipc_pong(instance, *cpu, *samples, *period_us),
        Command::Bench(BenchCommand::Law(args)) => {
            bench_law::run(&load_model(cli.config.as_deref())?, args)
        }
        Command::Bench(BenchCommand::Observer(args)) => {
            bench_observer::run(&load_model(cli.config.as_deref())?, args)
        }
        Command::Bench(BenchCommand::Accuracy(args)) => {
            bench::run_accuracy(&embedded::vehicle_or_file(cli.config.as_deref())?, args)
        }
        Command::Fmu(FmuCommand::Export(args)) => fmu::run_export(cli.config.as_deref(), args),
        Command::Law(LawCommand::Swap(args)) => law::swap(args),
        Command::Law(LawCommand::Status(args)) => law::status(args),
        Command::Cleanup(args) => cleanup::run(args),
        Command::List(args) => list::run(args),
        Command::Top(args) => top::run(args),
        Command::Record(args) => record::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Export(args) => export::run_export(args),
        Command::Plot(args) => export::run_plot(args),
        Command::Bridge(args) => bridge::run(cli.config.as_deref(), args),
        Command::BridgeListen(args) => bridge_listen::run(args),
        Command::ShowConfig { name, instance } => show_config::run(name, instance.as_deref()),
    }
}

/// The vehicle model from `--config` or the embedded default.
fn load_model(config: Option<&Path>) -> Result<VehicleModel> {
    Ok(VehicleModel::load(config)?)
}
