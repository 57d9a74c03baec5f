//! `skyloop bench law`: glue over `skyloop_controller::law_bench` — the step cost of laws
//! as the controller pays it (loader, guard, ABI or FMI calls), side by side and in turns,
//! on the estimates of a closed-loop iso8608 run. Without `--law`, skyhook-nonlinear as
//! its plugin and as FMI 2.0 and 3.0 FMUs, and the passive law as an FMU (the FMI calls
//! alone). Prints p50, p99, p99.9, max and the ratios to the first law; asserts nothing.

use super::bench::pin_benchmark;
use crate::args::BenchLawArgs;
use crate::output::say;
use anyhow::{anyhow, Context, Result};
use skyloop_controller::active_law::StepLimits;
use skyloop_controller::law_bench::{measure, LawCost, StepTimes};
use skyloop_controller::law_loader::LawLoader;
use skyloop_fmu_export::{export, ExportKind, ExportRequest, FmiVersion};
use skyloop_law_abi::LawInput;
use skyloop_model::sim::{simulate_observed, TrueState};
use skyloop_model::{LawKind, LawParams, VehicleModel};
use skyloop_shared_types::config::embedded;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

/// Runs `skyloop bench law`.
pub fn run(model: &VehicleModel, args: &BenchLawArgs) -> Result<()> {
    pin_benchmark(args.cpu)?;
    let exe = std::env::current_exe().context("cannot locate the skyloop executable")?;
    let exe_dir = exe.parent().context("the executable has no directory")?;
    let scratch = Scratch::new()?;
    let laws = if args.laws.is_empty() {
        default_laws(model, exe_dir, &scratch.0)?
    } else {
        args.laws.clone()
    };
    let mut config = embedded::controller_or_file(None)?;
    for law in laws.iter().filter(|l| l.contains('/')) {
        let dir = std::path::absolute(Path::new(law))?
            .parent()
            .map(Path::to_path_buf)
            .context("a law file without a directory")?;
        config.plugin_dirs.push(dir.display().to_string());
    }
    let vehicle_ron = ron::to_string(&model.config)?;
    let limits = StepLimits {
        max_current_a: model.config.control.max_current_a,
        budget_ns: u64::from(config.step_budget_us) * 1000,
        overruns: config.step_budget_overruns,
    };
    let loader = LawLoader::new(
        &config,
        exe_dir,
        vehicle_ron,
        LawParams::from_model(model),
        limits,
    );
    let inputs = estimates(model, args.seconds)?;
    say!(
        "law step cost as the controller pays it (guarded step, wall time), {} estimates \
         of iso8608 × {} rounds in turn",
        inputs.len(),
        args.rounds
    )?;
    let costs = measure(&loader, &laws, &inputs, args.rounds as usize).map_err(|e| anyhow!(e))?;
    for (what, pick) in [
        (
            "guarded step (as the loop pays it)",
            guarded as fn(&LawCost) -> &StepTimes,
        ),
        ("the law's own step (ABI or FMI calls, no guard)", bare),
    ] {
        say!("{what}:")?;
        say!(
            "  {:<36} {:>8} {:>8} {:>9} {:>8} {:>8} {:>9} {:>9}",
            "law",
            "p50 µs",
            "p99 µs",
            "p99.9 µs",
            "max µs",
            "mean µs",
            "p50 ×",
            "p99 ×"
        )?;
        let reference = pick(&costs[0]);
        let (p50_0, p99_0) = (reference.quantile_us(0.5), reference.quantile_us(0.99));
        for c in &costs {
            let t = pick(c);
            say!(
                "  {:<36} {:>8.2} {:>8.2} {:>9.2} {:>8.1} {:>8.2} {:>9.2} {:>9.2}{}",
                label(c),
                t.quantile_us(0.5),
                t.quantile_us(0.99),
                t.quantile_us(0.999),
                t.quantile_us(1.0),
                t.mean_us(),
                t.quantile_us(0.5) / p50_0,
                t.quantile_us(0.99) / p99_0,
                if c.faults > 0 {
                    format!("  ({} faults)", c.faults)
                } else {
                    String::new()
                }
            )?;
        }
        for c in &costs[1..] {
            let t = pick(c);
            say!(
                "  {} − {}: p50 {:+.2} µs, p99 {:+.2} µs",
                label(c),
                label(&costs[0]),
                t.quantile_us(0.5) - p50_0,
                t.quantile_us(0.99) - p99_0
            )?;
        }
    }
    Ok(())
}

fn guarded(c: &LawCost) -> &StepTimes {
    &c.guarded
}

fn bare(c: &LawCost) -> &StepTimes {
    &c.bare
}

/// A law's short label: its file's name, or its name.
fn label(c: &LawCost) -> String {
    match Path::new(&c.spec).file_name() {
        Some(f) if c.spec.contains('/') => f.to_string_lossy().into_owned(),
        _ => c.name.clone(),
    }
}

/// The estimates of a closed-loop iso8608 run (skyhook-nonlinear on the true state), as
/// the controller's law reads them.
fn estimates(model: &VehicleModel, seconds: f64) -> Result<Vec<LawInput>> {
    let mut scenario = embedded::scenario("iso8608")?;
    scenario.duration_s = seconds;
    let mut inputs = Vec::new();
    simulate_observed(
        model,
        &scenario,
        LawKind::SkyhookNonlinear,
        None,
        &mut TrueState,
        None,
        |_, e| {
            inputs.push(LawInput::new(
                e.header.tick,
                e.header.sim_time_ns as f64 * 1e-9,
                &e.state,
            ))
        },
    );
    Ok(inputs)
}

/// The default comparison: the plugin, the same law as FMI 2.0 and 3.0 FMUs, and the
/// passive law as an FMU, exported into `dir`.
fn default_laws(model: &VehicleModel, exe_dir: &Path, dir: &Path) -> Result<Vec<String>> {
    let sensors = embedded::sensors_or_file(None)?;
    let mut laws = vec!["skyhook-nonlinear".to_string()];
    for (law, fmi) in [
        (LawKind::SkyhookNonlinear, FmiVersion::V2),
        (LawKind::SkyhookNonlinear, FmiVersion::V3),
        (LawKind::Passive, FmiVersion::V2),
    ] {
        let out = dir.join(format!("{}-fmi{}.fmu", law.name(), fmi.as_str()));
        export(&ExportRequest {
            kind: ExportKind::Law(law),
            fmi,
            vehicle: model.config.clone(),
            sensors: sensors.clone(),
            binary: exe_dir.join("libskyloop_fmu.so"),
            out: out.clone(),
        })
        .map_err(|e| anyhow!("{e}"))?;
        laws.push(out.display().to_string());
    }
    Ok(laws)
}

/// A private scratch directory (0755, as the plugin policy wants), removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new() -> Result<Self> {
        let dir = std::env::temp_dir().join(format!("skyloop-bench-law-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755))?;
        Ok(Self(dir))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
