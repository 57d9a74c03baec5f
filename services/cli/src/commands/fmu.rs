//! `skyloop fmu export`: glue over `skyloop_fmu_export::export` — the 2S1 model (or a
//! built-in law with `--law`) as a co-simulation FMU for FMI 2.0 or 3.0, with the vehicle
//! and sensor configurations baked in. The FMU's binary is the `libskyloop_fmu.so` cargo
//! builds beside this executable.

use crate::args::FmuExportArgs;
use crate::output::say;
use anyhow::{bail, Context, Result};
use skyloop_fmu_export::{export, ExportKind, ExportRequest, FmiVersion};
use skyloop_shared_types::config::embedded;
use std::path::Path;

/// The FMU binary's file name beside the executable.
const BINARY: &str = "libskyloop_fmu.so";

/// Runs `skyloop fmu export`.
pub fn run_export(vehicle_config: Option<&Path>, args: &FmuExportArgs) -> Result<()> {
    let vehicle = embedded::vehicle_or_file(vehicle_config)?;
    let sensors = embedded::sensors_or_file(args.sensors.as_deref())?;
    let exe = std::env::current_exe().context("cannot locate the skyloop executable")?;
    let binary = exe
        .parent()
        .map(|d| d.join(BINARY))
        .context("the skyloop executable has no directory")?;
    if !binary.is_file() {
        bail!(
            "{} is missing: the FMU's binary is built with the workspace \
             (cargo build --release --workspace)",
            binary.display()
        );
    }
    let kind = args.law.map_or(ExportKind::Plant, ExportKind::Law);
    let fmi = match args.fmi {
        2 => FmiVersion::V2,
        _ => FmiVersion::V3,
    };
    let report = export(&ExportRequest {
        kind,
        fmi,
        vehicle,
        sensors,
        binary,
        out: args.out.clone(),
    })
    // The error names the file and carries its cause in its own text.
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    say!(
        "wrote {} ({fmi} co-simulation, {}, modelIdentifier {}, {} bytes): {} inputs, {} \
         parameters, {} outputs",
        report.path.display(),
        kind.model_name(),
        report.model_identifier,
        report.bytes,
        report.variables.inputs,
        report.variables.parameters,
        report.variables.outputs
    )?;
    Ok(())
}
