//! `skyloop bench law`: the step cost of laws as the controller pays it (loader, guard,
//! ABI or FMI calls, `skyloop_controller::law_bench`), side by side and in turns, on the
//! estimates of a closed-loop iso8608 run. Without laws given, skyhook-nonlinear as its
//! plugin and as FMI 2.0 and 3.0 FMUs, and the passive law as an FMU (the FMI calls
//! alone), exported into a scratch directory. The report gives p50, p99, p99.9, max and
//! the ratios to the first law; nothing is asserted.

use skyloop_controller::active_law::StepLimits;
use skyloop_controller::law_bench::{measure, LawCost, StepTimes};
use skyloop_controller::law_loader::LawLoader;
use skyloop_fmu_export::{export, ExportKind, ExportRequest, FmiVersion};
use skyloop_law_abi::LawInput;
use skyloop_model::sim::{simulate_observed, TrueState};
use skyloop_model::{LawKind, LawParams, VehicleModel};
use skyloop_shared_types::config::{embedded, ConfigError};
use std::fmt::Write as _;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

/// What `skyloop bench law` measures.
#[derive(Debug, Clone)]
pub struct LawCostOptions {
    /// The laws (names or files, as `--law` takes them); empty: the default comparison.
    pub laws: Vec<String>,
    /// Simulated time of the closed-loop run whose estimates the laws step on, s.
    pub seconds: f64,
    /// Rounds in turn over the estimates.
    pub rounds: u32,
    /// The directory of the skyloop executables (the plugins, `libskyloop_fmu.so`).
    pub exe_dir: PathBuf,
}

/// Why `skyloop bench law` could not run.
#[derive(Debug, thiserror::Error)]
pub enum LawCostError {
    /// A configuration could not be loaded.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The scratch directory or a law's path failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A law file's path has no directory.
    #[error("a law file without a directory")]
    LawWithoutDirectory,
    /// The vehicle configuration could not be written for the loader.
    #[error(transparent)]
    Ron(#[from] ron::Error),
    /// An FMU of the default comparison could not be exported.
    #[error("{0}")]
    Export(String),
    /// The measurement failed (a law could not be loaded).
    #[error("{0}")]
    Measure(String),
}

/// The laws, loaded by the controller's loader, and the estimates they step on.
pub struct LawCostBench {
    /// Holds the FMUs of the default comparison while the laws run.
    _scratch: Scratch,
    laws: Vec<String>,
    loader: LawLoader,
    inputs: Vec<LawInput>,
    rounds: u32,
}

impl LawCostBench {
    /// Exports the default comparison if no law is given, sets up the loader and records
    /// the estimates.
    pub fn new(model: &VehicleModel, options: &LawCostOptions) -> Result<Self, LawCostError> {
        let scratch = Scratch::new()?;
        let laws = if options.laws.is_empty() {
            default_laws(model, &options.exe_dir, &scratch.0)?
        } else {
            options.laws.clone()
        };
        let mut config = embedded::controller_or_file(None)?;
        for law in laws.iter().filter(|l| l.contains('/')) {
            let dir = std::path::absolute(Path::new(law))?
                .parent()
                .map(Path::to_path_buf)
                .ok_or(LawCostError::LawWithoutDirectory)?;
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
            &options.exe_dir,
            vehicle_ron,
            LawParams::from_model(model),
            limits,
        );
        let inputs = estimates(model, options.seconds)?;
        Ok(Self {
            _scratch: scratch,
            laws,
            loader,
            inputs,
            rounds: options.rounds,
        })
    }

    /// What is measured, as the first line says it.
    pub fn header(&self) -> String {
        format!(
            "law step cost as the controller pays it (guarded step, wall time), {} estimates \
             of iso8608 × {} rounds in turn",
            self.inputs.len(),
            self.rounds
        )
    }

    /// Steps every law over the estimates, in turns.
    pub fn measure(&self) -> Result<Vec<LawCost>, LawCostError> {
        measure(&self.loader, &self.laws, &self.inputs, self.rounds as usize)
            .map_err(LawCostError::Measure)
    }
}

/// The two tables of `costs` (the guarded step, the law's own step), each with the
/// ratios to the first law and the differences from it; one line each.
pub fn law_cost_report(costs: &[LawCost]) -> Vec<String> {
    let mut lines = Vec::new();
    let Some(first) = costs.first() else {
        return lines;
    };
    for (what, pick) in [
        (
            "guarded step (as the loop pays it)",
            guarded as fn(&LawCost) -> &StepTimes,
        ),
        ("the law's own step (ABI or FMI calls, no guard)", bare),
    ] {
        lines.push(format!("{what}:"));
        lines.push(format!(
            "  {:<36} {:>8} {:>8} {:>9} {:>8} {:>8} {:>9} {:>9}",
            "law", "p50 µs", "p99 µs", "p99.9 µs", "max µs", "mean µs", "p50 ×", "p99 ×"
        ));
        let reference = pick(first);
        let (p50_0, p99_0) = (reference.quantile_us(0.5), reference.quantile_us(0.99));
        for c in costs {
            let t = pick(c);
            let mut line = format!(
                "  {:<36} {:>8.2} {:>8.2} {:>9.2} {:>8.1} {:>8.2} {:>9.2} {:>9.2}",
                label(c),
                t.quantile_us(0.5),
                t.quantile_us(0.99),
                t.quantile_us(0.999),
                t.quantile_us(1.0),
                t.mean_us(),
                t.quantile_us(0.5) / p50_0,
                t.quantile_us(0.99) / p99_0,
            );
            if c.faults > 0 {
                let _ = write!(line, "  ({} faults)", c.faults);
            }
            lines.push(line);
        }
        for c in &costs[1..] {
            let t = pick(c);
            lines.push(format!(
                "  {} − {}: p50 {:+.2} µs, p99 {:+.2} µs",
                label(c),
                label(first),
                t.quantile_us(0.5) - p50_0,
                t.quantile_us(0.99) - p99_0
            ));
        }
    }
    lines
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
fn estimates(model: &VehicleModel, seconds: f64) -> Result<Vec<LawInput>, ConfigError> {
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
fn default_laws(
    model: &VehicleModel,
    exe_dir: &Path,
    dir: &Path,
) -> Result<Vec<String>, LawCostError> {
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
        .map_err(|e| LawCostError::Export(e.to_string()))?;
        laws.push(out.display().to_string());
    }
    Ok(laws)
}

/// A private scratch directory (0755, as the plugin policy wants), removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new() -> Result<Self, std::io::Error> {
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
