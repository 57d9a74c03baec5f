//! What the FMU tests share: `skyloop sim`'s reference run with its sensors recorded, a law
//! that holds its command over several ticks (so that a 5 ms communication step can
//! reproduce it), the outputs a sample of that run should read as, the built binary, and
//! scratch directories that leave nothing behind.
#![allow(dead_code)] // each test binary uses its own part

use skyloop_fmu_export::layout::{PlantVar, PLANT};
use skyloop_fmu_export::{export, ExportKind, ExportReport, ExportRequest, FmiVersion};
use skyloop_model::sensors::{Sensors, NUM_CHANNELS};
use skyloop_model::sim::{run_loop, Observe, TrueState};
use skyloop_model::{ControlLaw, LawKind, LawParams, Plant, Road, TickSample, VehicleModel};
use skyloop_shared_types::config::{embedded, RoadConfig, ScenarioConfig};
use skyloop_shared_types::messages::{Estimate, Measurement};
use skyloop_shared_types::state::{DamperCurrents, VehicleState};
use std::path::{Path, PathBuf};

/// The embedded 2S1.
pub fn model() -> VehicleModel {
    VehicleModel::new(&embedded::vehicle()).unwrap()
}

/// A built-in scenario with `skyloop sim`'s overrides.
pub fn scenario(
    name: &str,
    speed_m_s: Option<f64>,
    seed: Option<u64>,
    duration_s: Option<f64>,
) -> ScenarioConfig {
    let mut s = embedded::scenario(name).unwrap();
    s.apply_overrides(speed_m_s, duration_s).unwrap();
    if let (RoadConfig::Iso8608(r), Some(seed)) = (&mut s.road, seed) {
        r.seed = seed;
    }
    s
}

/// The true state to the law (`TrueState`), keeping every Measurement's sensor values.
struct Recording(Vec<[f64; NUM_CHANNELS]>);

impl Observe for Recording {
    fn observe(&mut self, m: &Measurement) -> Estimate {
        self.0.push(m.sensors);
        TrueState.observe(m)
    }
}

/// `skyloop sim`'s loop (`run_loop`, with the embedded sensors, the law reading the true
/// state): every sample and every Measurement's sensor values.
pub fn sim_run(
    model: &VehicleModel,
    scenario: &ScenarioConfig,
    law: &mut dyn ControlLaw,
) -> (Vec<TickSample>, Vec<[f64; NUM_CHANNELS]>) {
    let ticks = skyloop_model::sim::tick_count(scenario.duration_s, model.config.tick_period_s);
    let mut plant = Plant::new(model.clone(), Road::new(scenario, model));
    let mut sensors = Sensors::new(&embedded::sensors_or_file(None).unwrap(), model).unwrap();
    let mut observer = Recording(Vec::new());
    let mut samples = Vec::new();
    run_loop(
        &mut plant,
        Some(&mut sensors),
        &mut observer,
        law,
        ticks,
        None,
        |s, _| samples.push(*s),
    );
    (samples, observer.0)
}

/// `sim_run` of a built-in law, checked to be `skyloop_model::sim::simulate_observed`'s
/// run (what `skyloop sim` runs) sample for sample.
pub fn sim_run_of(
    model: &VehicleModel,
    scenario: &ScenarioConfig,
    law: LawKind,
) -> (Vec<TickSample>, Vec<[f64; NUM_CHANNELS]>) {
    let run = sim_run(
        model,
        scenario,
        law.instantiate(&LawParams::from_model(model)).as_mut(),
    );
    let mut sensors = Sensors::new(&embedded::sensors_or_file(None).unwrap(), model).unwrap();
    let reference = skyloop_model::sim::simulate_observed(
        model,
        scenario,
        law,
        Some(&mut sensors),
        &mut TrueState,
        None,
        |_, _| {},
    );
    assert_eq!(run.0, reference.samples, "sim_run is skyloop sim's loop");
    run
}

/// A law that steps `inner` only every `every` ticks and holds its command in between,
/// so that the currents `skyloop sim` applies change only at ticks k ≡ 0 (mod `every`):
/// what an FMU fed at communication points `every` ticks apart can reproduce.
pub struct Held {
    inner: Box<dyn ControlLaw>,
    every: u64,
    count: u64,
    held: DamperCurrents,
}

impl Held {
    /// `kind` held over `every` ticks; the first block keeps the vehicle's initial current.
    pub fn new(model: &VehicleModel, kind: LawKind, every: u64) -> Self {
        Self {
            inner: kind.instantiate(&LawParams::from_model(model)),
            every,
            count: 0,
            held: DamperCurrents::uniform(model.config.control.initial_current_a),
        }
    }
}

impl ControlLaw for Held {
    fn name(&self) -> &'static str {
        "held"
    }
    fn step(&mut self, state: &VehicleState) -> DamperCurrents {
        // Command{j} is applied from tick j + 1: commanding anew at j ≡ every − 1 changes
        // the applied currents at the ticks ≡ 0.
        if self.count % self.every == self.every - 1 {
            self.held = self.inner.step(state);
        }
        self.count += 1;
        self.held
    }
}

/// The plant FMU's output value references, in table order.
pub fn output_vrs() -> Vec<u32> {
    PLANT
        .iter()
        .filter(|(k, _, _)| {
            !matches!(
                k,
                PlantVar::Time
                    | PlantVar::Current
                    | PlantVar::Scenario
                    | PlantVar::Speed
                    | PlantVar::Seed
            )
        })
        .map(|(_, _, vr)| vr)
        .collect()
}

/// The input value references (the four currents).
pub fn current_vrs() -> [u32; 4] {
    std::array::from_fn(|d| PLANT.value_reference(PlantVar::Current, d))
}

/// What each output of [`output_vrs`] must read at sample `s` with sensor values `m`.
pub fn expected_outputs(s: &TickSample, m: &[f64; NUM_CHANNELS]) -> Vec<f64> {
    output_vrs()
        .iter()
        .map(|&vr| {
            let (kind, i) = PLANT.decode(vr).unwrap();
            match kind {
                PlantVar::BodyAcceleration => s.body_acceleration[i],
                PlantVar::Position => s.state.position[i],
                PlantVar::Rate => s.state.velocity[i],
                PlantVar::Sensor => m[i],
                PlantVar::DamperVelocity => s.damper_velocity_m_s[i],
                PlantVar::DamperForce => s.damper_force_n[i],
                PlantVar::GroundForce => s.ground_force_n[i],
                PlantVar::SpringDeflection => s.spring_deflection_m[i],
                PlantVar::RoadHeight => s.road_height_m[i],
                _ => unreachable!(),
            }
        })
        .collect()
}

/// Bit-for-bit comparison of one communication point: the names of the outputs that
/// differ, with both values.
pub fn differences(k: usize, got: &[f64], want: &[f64]) -> Vec<String> {
    let table = skyloop_fmu_export::VariableTable::plant(&embedded::vehicle());
    output_vrs()
        .iter()
        .zip(got.iter().zip(want))
        .filter(|(_, (g, w))| g.to_bits() != w.to_bits())
        .map(|(&vr, (g, w))| {
            let name = &table
                .variables
                .iter()
                .find(|v| v.value_reference == vr)
                .unwrap()
                .name;
            format!("tick {k}: {name} = {g:e}, skyloop sim {w:e}")
        })
        .collect()
}

/// Exports an FMU of `kind` for `fmi` of the embedded 2S1 and sensors to `out`.
pub fn export_default(kind: ExportKind, fmi: FmiVersion, out: &Path) -> ExportReport {
    export(&ExportRequest {
        kind,
        fmi,
        vehicle: embedded::vehicle(),
        sensors: embedded::sensors_or_file(None).unwrap(),
        binary: built_binary(),
        out: out.to_path_buf(),
    })
    .unwrap()
}

/// The built FMU binary beside this test executable (`target/<profile>/deps/x` →
/// `target/<profile>/libskyloop_fmu.so`); the panic says how to build it.
pub fn built_binary() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("the test runs from target/<profile>/deps");
    let so = profile_dir.join("libskyloop_fmu.so");
    assert!(
        so.exists(),
        "{} is missing: build the workspace first: cargo build --workspace --profile test --lib \
         (or just the FMU binary: cargo build -p skyloop-fmu-binary --profile test)",
        so.display()
    );
    so
}

/// A fresh directory under the system's temporary directory, removed with everything in
/// it on drop.
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// A new, empty directory named after `tag`, this process and a counter.
    pub fn new(tag: &str) -> Self {
        use std::sync::atomic::{AtomicU32, Ordering};
        static N: AtomicU32 = AtomicU32::new(0);
        let p = std::env::temp_dir().join(format!(
            "skyloop-fmu-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }

    /// `name` inside the directory.
    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
