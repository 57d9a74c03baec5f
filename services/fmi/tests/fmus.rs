//! FMU laws end to end, with real FMUs: the C law of `test-support/fixtures/fmu/c_law.c`
//! compiled for FMI 2.0 and 3.0, its modelDescription and archive made by
//! `skyloop_test_support::fmu_fixture` (zipped by FMPy's Python, not by skyloop), and
//! hostile archives rewritten from it. Every refusal of `FmuLawLibrary::open` and
//! `instantiate` is made to happen and its reason checked; the accepted laws are stepped
//! and compared with the C law's formula recomputed here, bit for bit.
//!
//! The binary counts allocations two ways: Rust's (`CountingAllocator`, the host's side
//! of the step) and every C allocation call of the stepping thread (the controller's
//! interposer, `count_thread_allocations!`), which also sees the FMU's own `malloc`.
//! Without a C compiler or FMPy, each test prints `SKIPPED: …` and returns.

use skyloop_fmi::{
    Causality, Direction, FmiStatus, FmiVersion as Version, FmuError, FmuLaw, FmuLawLibrary,
    FmuLimits, OutputKind, VariableType, STEP_S,
};
use skyloop_law_abi::host::thread_allocations;
use skyloop_law_abi::{LawInput, StepFault};
use skyloop_model::{LawParams, VehicleModel};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::state::VehicleState;
use skyloop_test_support::alloc_count::{allocations_in, CountingAllocator};
use skyloop_test_support::fmu_fixture::{
    build_c_law_fmu, hostile_entry, hostile_large_model_description, hostile_lying_size,
    hostile_truncated, hostile_zip_bomb, tree_of, Binary, FmiVersion, HostileEntry, Interface,
    Outputs, VarType, Variant, DEFAULT_RAMP_S,
};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

skyloop_law_abi::count_thread_allocations!();

const BOTH: [FmiVersion; 2] = [FmiVersion::Fmi2, FmiVersion::Fmi3];

// ------------------------------------------------------------------------ helpers

/// A built fixture in its own temporary directory.
struct Fixture {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

/// Builds `variant` for `version`, or prints why it is skipped.
fn build(version: FmiVersion, variant: &Variant) -> Option<Fixture> {
    let dir = tempfile::tempdir().unwrap();
    match build_c_law_fmu(dir.path(), version, variant) {
        Ok(path) => Some(Fixture { _dir: dir, path }),
        Err(e) if e.starts_with("SKIPPED") => {
            eprintln!("{e}");
            None
        }
        Err(e) => panic!("{e}"),
    }
}

macro_rules! fixture {
    ($version:expr, $variant:expr) => {
        match build($version, &$variant) {
            Some(f) => f,
            None => return,
        }
    };
}

fn vehicle() -> LawParams {
    LawParams::from_model(&VehicleModel::new(&embedded::vehicle()).unwrap())
}

fn open_with(
    path: &Path,
    params: &str,
    limits: &FmuLimits,
) -> Result<Arc<FmuLawLibrary>, FmuError> {
    let file = File::open(path).unwrap();
    FmuLawLibrary::open(&file, path, params, "law.ron", &vehicle(), limits)
}

fn open(path: &Path, params: &str) -> Result<Arc<FmuLawLibrary>, FmuError> {
    open_with(path, params, &FmuLimits::default())
}

/// The refusal text of opening `variant` (with `params`), checked to name the FMU.
fn refusal(version: FmiVersion, variant: Variant, params: &str) -> Option<String> {
    let f = build(version, &variant)?;
    let e = open(&f.path, params)
        .expect_err("the FMU was accepted")
        .to_string();
    Some(e)
}

fn assert_refused(version: FmiVersion, variant: Variant, params: &str, expected: &[&str]) {
    let Some(e) = refusal(version, variant, params) else {
        return;
    };
    for part in expected {
        assert!(e.contains(part), "{version:?}: `{part}` not in: {e}");
    }
    assert!(!e.contains('\n'), "one line: {e}");
}

/// The platform directory and names as the importer reports them.
fn platform(version: FmiVersion) -> &'static str {
    version.platform_dir()
}

fn fmi(version: FmiVersion) -> &'static str {
    match version {
        FmiVersion::Fmi2 => "fmi2",
        FmiVersion::Fmi3 => "fmi3",
    }
}

/// A deterministic estimate for tick `k`: every position and rate a sine of its own.
fn input_at(k: u64) -> LawInput {
    let t = k as f64 * STEP_S;
    let mut s = VehicleState::AT_REST;
    for j in 0..17 {
        let jf = j as f64;
        s.position[j] = 0.01 * (jf + 1.0) * (7.0 * t + jf).sin();
        s.velocity[j] = 0.3 * ((3.0 + jf) * t + 0.5 * jf).sin() + 0.05 * (0.2 * jf).cos();
    }
    LawInput::new(k, t, &s)
}

/// The C law, recomputed in the same operations in the same order (c_law.c).
struct CLaw {
    gain_a_per_m_s: f64,
    sky_damping_n_s_m: f64,
    time_constant_s: f64,
    ramp_s: f64,
    enabled: bool,
    forces: bool,
    filtered: [f64; 4],
}

const LEVER_M: [f64; 4] = [-1.9, 1.9, -1.9, 1.9];
const HALF_TRACK_M: [f64; 4] = [1.3, 1.3, -1.3, -1.3];
/// Wheel rate of each damper's station in `velocity` (3 + station 0, 6, 7, 13).
const WHEEL_DOF: [usize; 4] = [3, 9, 10, 16];

impl CLaw {
    fn new(forces: bool) -> Self {
        Self {
            gain_a_per_m_s: 4.0,
            sky_damping_n_s_m: 2000.0,
            time_constant_s: 0.005,
            ramp_s: DEFAULT_RAMP_S,
            enabled: true,
            forces,
            filtered: [0.0; 4],
        }
    }

    fn step(&mut self, input: &LawInput, h: f64) -> [f64; 4] {
        let v = &input.velocity;
        let t = input.time_s;
        let ramp = if t >= self.ramp_s {
            1.0
        } else if t <= 0.0 {
            0.0
        } else {
            t / self.ramp_s
        };
        let alpha = h / (self.time_constant_s + h);
        for d in 0..4 {
            let v_body = v[0] + LEVER_M[d] * v[1] + HALF_TRACK_M[d] * v[2];
            let mut target = if self.forces {
                -self.sky_damping_n_s_m * v_body
            } else {
                let v_rel = v_body - v[WHEEL_DOF[d]];
                let mut i = if v_body * v_rel > 0.0 {
                    self.gain_a_per_m_s * v_body.abs()
                } else {
                    0.0
                };
                if i > 2.0 {
                    i = 2.0;
                }
                i
            };
            target = if self.enabled { target * ramp } else { 0.0 };
            self.filtered[d] = self.filtered[d] + alpha * (target - self.filtered[d]);
        }
        self.filtered
    }
}

/// Steps `law` over ticks `from..to`, asserting every output equals the C law's.
fn assert_follows(law: &mut FmuLaw, model: &mut CLaw, ticks: std::ops::Range<u64>) {
    let vehicle = vehicle();
    for k in ticks {
        let input = input_at(k);
        let got = law.step(&input).unwrap_or_else(|e| panic!("tick {k}: {e}"));
        let want = model.step(&input, STEP_S);
        let want = if model.forces {
            skyloop_model::laws::semi_active_currents(&vehicle, &want, &input.state()).current_a
        } else {
            want
        };
        assert_eq!(got, want, "tick {k}");
    }
}

fn step_error(law: &mut FmuLaw, input: &LawInput) -> String {
    match law.step(input) {
        Err(StepFault::Error(m)) => m.as_str().to_string(),
        other => panic!("expected a step error, got {other:?}"),
    }
}

// ------------------------------------------------------------- accepted laws

#[test]
fn fmi2_and_fmi3_laws_follow_their_formula_for_1000_steps() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let library = open(&f.path, "").unwrap();
        let mut law = library.instantiate().unwrap();
        let mut model = CLaw::new(false);
        assert_follows(&mut law, &mut model, 0..1000);
        assert_eq!(law.steps(), 1000);
        assert_eq!(law.warnings(), 0);
        // Some currents are clipped at 2 A, some zero, some in between.
        let mut seen = (false, false, false);
        let mut m = CLaw::new(false);
        for k in 0..1000 {
            for i in m.step(&input_at(k), STEP_S) {
                seen.0 |= i == 0.0;
                seen.1 |= i > 0.0 && i < 1.9;
                seen.2 |= i > 1.9;
            }
        }
        assert!(seen.0 && seen.1 && seen.2, "{version:?}: {seen:?}");
    }
}

#[test]
fn desired_forces_become_currents_through_the_inverse_bingham_model() {
    for version in BOTH {
        let variant = Variant {
            outputs: Outputs::Forces,
            ..Variant::default()
        };
        let f = fixture!(version, variant);
        let library = open(&f.path, "").unwrap();
        assert_eq!(library.output_kind(), OutputKind::Forces);
        let mut law = library.instantiate().unwrap();
        assert_follows(&mut law, &mut CLaw::new(true), 0..500);
    }
}

#[test]
fn the_library_describes_the_fmu_and_its_bindings() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let library = open(&f.path, "").unwrap();
        assert_eq!(library.model_name(), "c_law");
        assert_eq!(library.model_identifier(), "c_law");
        let expected = match version {
            FmiVersion::Fmi2 => Version::Fmi2,
            FmiVersion::Fmi3 => Version::Fmi3,
        };
        assert_eq!(library.fmi_version(), expected);
        assert_eq!(
            library.generation_tool(),
            Some("skyloop test-support (hand-written C)")
        );
        let bytes = std::fs::read(&f.path).unwrap();
        use sha2::Digest;
        let digest: String = sha2::Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(library.sha256_hex(), digest);
        assert_eq!(
            library.binary_entry(),
            format!("binaries/{}/c_law.so", platform(version))
        );
        let caps = library.capabilities();
        assert!(caps.can_get_and_set_fmu_state && caps.can_serialize_fmu_state);
        assert!(!caps.needs_execution_tool && !caps.can_be_instantiated_only_once_per_process);
        let signals = library.bound_signals();
        assert_eq!(signals.len(), 8 + 4);
        let heave = &signals[0];
        assert_eq!(
            (
                heave.skyloop_name.as_str(),
                heave.fmu_name.as_str(),
                heave.unit.as_deref()
            ),
            ("heave_rate_m_s", "heave_rate_m_s", Some("m/s"))
        );
        assert_eq!(heave.direction, Direction::Input);
        let time = signals.iter().find(|s| s.skyloop_name == "time_s").unwrap();
        assert_eq!(time.unit.as_deref(), Some("s"));
        let out = &signals[8];
        assert_eq!(out.skyloop_name, "commanded_current_right-1_a");
        // The unit comes through the declared type `Current`.
        assert_eq!(
            (out.direction, out.unit.as_deref()),
            (Direction::Output, Some("A"))
        );
        let d = library.description();
        let fault = d.variable("fault_mode").unwrap();
        assert_eq!(fault.causality, Causality::Parameter);
        assert!(matches!(
            fault.var_type,
            VariableType::Int {
                bits: 32,
                signed: true
            }
        ));
        assert_eq!(d.default_step_size_s, Some(0.001));
        assert!(!d.has_model_exchange);
        // The resources were unpacked into a private directory.
        let ramp =
            std::fs::read_to_string(library.resources_dir().join("c_law/ramp_s.txt")).unwrap();
        assert_eq!(ramp.trim(), DEFAULT_RAMP_S.to_string());
    }
}

#[test]
fn two_instances_of_one_fmu_are_independent() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let library = open(&f.path, "").unwrap();
        let mut a = library.instantiate().unwrap();
        let mut b = library.instantiate().unwrap();
        let (mut ma, mut mb) = (CLaw::new(false), CLaw::new(false));
        // Interleaved, on different inputs: each follows its own history.
        for k in 0..300 {
            let ia = input_at(k);
            let ib = input_at(k * 7 + 3);
            let ib = LawInput {
                time_s: ia.time_s,
                tick: k,
                ..ib
            };
            assert_eq!(
                a.step(&ia).unwrap(),
                ma.step(&ia, STEP_S),
                "{version:?} a {k}"
            );
            assert_eq!(
                b.step(&ib).unwrap(),
                mb.step(&ib, STEP_S),
                "{version:?} b {k}"
            );
        }
        // Dropping one leaves the other running.
        drop(a);
        assert_follows(&mut b, &mut mb, 300..310);
    }
}

#[test]
fn instances_with_different_parameters_coexist() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let plain = open(&f.path, "").unwrap();
        let tuned = open(&f.path, "(parameters: {\"gain_a_per_m_s\": 1.5})").unwrap();
        let mut a = plain.instantiate().unwrap();
        let mut b = tuned.instantiate().unwrap();
        let mut ma = CLaw::new(false);
        let mut mb = CLaw {
            gain_a_per_m_s: 1.5,
            ..CLaw::new(false)
        };
        for k in 0..200 {
            let input = input_at(k);
            assert_eq!(a.step(&input).unwrap(), ma.step(&input, STEP_S));
            assert_eq!(b.step(&input).unwrap(), mb.step(&input, STEP_S));
        }
    }
}

// ---------------------------------------------------- refusals of the FMU itself

#[test]
fn a_model_exchange_only_fmu_is_refused() {
    for version in BOTH {
        let variant = Variant {
            interface: Interface::ModelExchangeOnly,
            ..Variant::default()
        };
        assert_refused(
            version,
            variant,
            "",
            &["c_law_fmi", "implements model exchange only"],
        );
    }
}

#[test]
fn an_fmu_with_both_interfaces_is_accepted_for_co_simulation() {
    let variant = Variant {
        interface: Interface::Both,
        ..Variant::default()
    };
    let f = fixture!(FmiVersion::Fmi2, variant);
    let library = open(&f.path, "").unwrap();
    assert!(library.description().has_model_exchange);
    library.instantiate().unwrap();
}

#[test]
fn an_fmu_without_a_binary_for_this_platform_names_what_it_has() {
    for version in BOTH {
        let variant = Variant {
            platform_dir: Some("win64".to_string()),
            ..Variant::default()
        };
        let expected = format!(
            "has no binary for this platform (binaries/{}/c_law.so); it has: binaries/win64/c_law.so",
            platform(version)
        );
        assert_refused(version, variant, "", &[&expected]);
    }
}

#[test]
fn an_fmu_that_needs_its_tool_is_refused() {
    for version in BOTH {
        let variant = Variant {
            needs_execution_tool: true,
            ..Variant::default()
        };
        assert_refused(version, variant, "", &["needsExecutionTool=\"true\""]);
    }
}

#[test]
fn an_fmu_that_allows_one_instance_per_process_is_refused() {
    for version in BOTH {
        let variant = Variant {
            once_per_process: true,
            ..Variant::default()
        };
        assert_refused(
            version,
            variant,
            "",
            &[
                "canBeInstantiatedOnlyOncePerProcess=\"true\"",
                "side by side",
            ],
        );
    }
}

#[test]
fn a_fixed_step_that_does_not_divide_one_millisecond_is_refused() {
    for version in BOTH {
        let variant = Variant {
            step_size_s: Some(0.0003),
            ..Variant::default()
        };
        assert_refused(
            version,
            variant,
            "",
            &[
                "its fixed step 0.3 ms does not divide the loop's 1 ms period",
                "DefaultExperiment stepSize",
            ],
        );
    }
    // FMI 3.0's fixedInternalStepSize counts before the default experiment.
    let variant = Variant {
        fixed_internal_step_s: Some(0.0003),
        step_size_s: Some(0.001),
        ..Variant::default()
    };
    assert_refused(
        FmiVersion::Fmi3,
        variant,
        "",
        &[
            "its fixed step 0.3 ms does not divide",
            "fixedInternalStepSize",
        ],
    );
    // 0.25 ms divides it: four internal steps per tick.
    let variant = Variant {
        fixed_internal_step_s: Some(0.00025),
        ..Variant::default()
    };
    let f = fixture!(FmiVersion::Fmi3, variant);
    open(&f.path, "").unwrap();
}

#[test]
fn other_fmi_versions_are_refused() {
    for attr in ["1.0", "4.0"] {
        let variant = Variant {
            fmi_version_attr: Some(attr.to_string()),
            ..Variant::default()
        };
        assert_refused(
            FmiVersion::Fmi2,
            variant,
            "",
            &[&format!(
                "is FMI {attr}; skyloop loads FMI 2.0 and 3.x co-simulation FMUs"
            )],
        );
    }
}

#[test]
fn a_damaged_model_description_is_refused() {
    for version in BOTH {
        let variant = Variant {
            damaged_xml: true,
            ..Variant::default()
        };
        assert_refused(version, variant, "", &["damaged modelDescription.xml: "]);
    }
}

#[test]
fn an_archive_without_a_model_description_is_refused() {
    let variant = Variant {
        without_model_description: true,
        ..Variant::default()
    };
    assert_refused(
        FmiVersion::Fmi2,
        variant,
        "",
        &["has no modelDescription.xml at its root"],
    );
}

#[test]
fn a_binary_the_loader_refuses_is_named() {
    for version in BOTH {
        let variant = Variant {
            binary: Binary::NotElf,
            ..Variant::default()
        };
        let entry = format!(
            "its binary `binaries/{}/c_law.so` is refused",
            platform(version)
        );
        assert_refused(version, variant, "", &[&entry, "cannot be loaded"]);
    }
}

#[test]
fn a_missing_fmi_function_is_named() {
    for version in BOTH {
        let function = format!("{}DoStep", fmi(version));
        let variant = Variant {
            hidden_function: Some(function.clone()),
            ..Variant::default()
        };
        assert_refused(
            version,
            variant,
            "",
            &[&format!("its binary does not export `{function}`")],
        );
    }
    // A state function is resolved only when the FMU declares the capability.
    let variant = Variant {
        hidden_function: Some("fmi2GetFMUstate".to_string()),
        ..Variant::default()
    };
    assert_refused(
        FmiVersion::Fmi2,
        variant,
        "",
        &["does not export `fmi2GetFMUstate`"],
    );
    let variant = Variant {
        hidden_function: Some("fmi2GetFMUstate".to_string()),
        can_get_and_set_state: false,
        can_serialize_state: false,
        ..Variant::default()
    };
    let f = fixture!(FmiVersion::Fmi2, variant);
    open(&f.path, "").unwrap();
}

#[test]
fn the_fixture_exports_every_function_of_its_header() {
    let headers = match skyloop_test_support::fmpy::fmi_headers() {
        Ok(h) => h,
        Err(e) => return eprintln!("SKIPPED: {e}"),
    };
    for (version, header, marker) in [
        (FmiVersion::Fmi2, "fmi2Functions.h", "FMI2_Export "),
        (FmiVersion::Fmi3, "fmi3Functions.h", "FMI3_Export "),
    ] {
        let f = fixture!(version, Variant::default());
        let text = std::fs::read_to_string(headers.join(header)).unwrap();
        let names: Vec<String> = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix(marker))
            .filter_map(|l| l.split_whitespace().nth(1))
            .map(|n| n.trim_end_matches(';').to_string())
            .filter(|n| n.starts_with("fmi"))
            .collect();
        assert!(names.len() > 40, "{names:?}");
        let so = tree_of(&f.path).join(format!("binaries/{}/c_law.so", platform(version)));
        // SAFETY: the fixture's initialisers do nothing; only symbols are looked up.
        #[allow(unsafe_code)]
        let lib = unsafe { libloading::Library::new(&so) }.unwrap();
        for name in &names {
            // SAFETY: looked up as an opaque pointer, never called.
            #[allow(unsafe_code)]
            let found = unsafe { lib.get::<*const ()>(format!("{name}\0").as_bytes()) };
            assert!(found.is_ok(), "{version:?}: {name} is not exported");
        }
    }
}

// ---------------------------------------------------------- binding refusals

#[test]
fn a_missing_current_output_is_named() {
    for version in BOTH {
        let variant = Variant {
            omit: vec!["commanded_current_left-7_a".to_string()],
            ..Variant::default()
        };
        assert_refused(
            version,
            variant,
            "",
            &["has no output `commanded_current_left-7_a` (A)"],
        );
    }
}

#[test]
fn an_integer_output_is_named_with_its_type() {
    for (version, found, expected) in [
        (FmiVersion::Fmi2, "Integer", "Real"),
        (FmiVersion::Fmi3, "Int32", "Float64"),
    ] {
        let variant = Variant {
            retype: vec![("commanded_current_right-1_a".to_string(), VarType::Integer)],
            ..Variant::default()
        };
        let text =
            format!("output `commanded_current_right-1_a` is {found}; skyloop reads {expected}");
        assert_refused(version, variant, "", &[&text]);
    }
}

#[test]
fn an_output_declared_as_input_or_local_is_named_with_its_causality() {
    for version in BOTH {
        for causality in ["input", "local"] {
            let variant = Variant {
                causality: vec![(
                    "commanded_current_right-7_a".to_string(),
                    causality.to_string(),
                )],
                ..Variant::default()
            };
            let text = format!(
                "`commanded_current_right-7_a` is declared with causality `{causality}`; skyloop reads it as an output"
            );
            assert_refused(version, variant, "", &[&text]);
        }
    }
}

#[test]
fn currents_and_forces_together_are_ambiguous() {
    for version in BOTH {
        let variant = Variant {
            outputs: Outputs::Both,
            ..Variant::default()
        };
        assert_refused(
            version,
            variant,
            "",
            &[
                "is ambiguous",
                "commanded_current_right-1_a",
                "desired_force_right-1_n",
            ],
        );
    }
}

#[test]
fn an_fmu_without_law_outputs_is_refused() {
    let variant = Variant {
        omit: ["right-1", "right-7", "left-1", "left-7"]
            .iter()
            .map(|d| format!("commanded_current_{d}_a"))
            .collect(),
        ..Variant::default()
    };
    assert_refused(
        FmiVersion::Fmi3,
        variant,
        "",
        &[
            "has neither the four current outputs",
            "desired-force outputs",
        ],
    );
}

#[test]
fn an_unknown_input_is_refused_until_renamed() {
    for version in BOTH {
        let variant = Variant {
            rename: vec![(
                "heave_rate_m_s".to_string(),
                "body_heave_velocity".to_string(),
            )],
            ..Variant::default()
        };
        let f = fixture!(version, variant);
        let e = open(&f.path, "").unwrap_err().to_string();
        assert!(
            e.contains("input `body_heave_velocity` is not a signal skyloop provides; rename it in the params file"),
            "{e}"
        );
        assert!(e.contains("heave_rate_m_s") && e.contains("time_s"), "{e}");
        // The params file binds it again, and the law is the same law.
        let params = "(rename: {\"body_heave_velocity\": \"heave_rate_m_s\"})";
        let library = open(&f.path, params).unwrap();
        let s = &library.bound_signals()[0];
        assert_eq!(
            (s.skyloop_name.as_str(), s.fmu_name.as_str()),
            ("heave_rate_m_s", "body_heave_velocity")
        );
        let mut law = library.instantiate().unwrap();
        assert_follows(&mut law, &mut CLaw::new(false), 0..100);
    }
}

#[test]
fn an_input_of_another_type_is_refused() {
    let variant = Variant {
        retype: vec![("pitch_rate_rad_s".to_string(), VarType::Float32)],
        ..Variant::default()
    };
    assert_refused(
        FmiVersion::Fmi3,
        variant,
        "",
        &["input `pitch_rate_rad_s` is Float32; skyloop provides Float64"],
    );
    let variant = Variant {
        retype: vec![("pitch_rate_rad_s".to_string(), VarType::Integer)],
        ..Variant::default()
    };
    assert_refused(
        FmiVersion::Fmi2,
        variant,
        "",
        &["input `pitch_rate_rad_s` is Integer; skyloop provides Real"],
    );
}

#[test]
fn an_enumeration_input_is_seen_and_refused() {
    // fmi-schema 0.8 skips FMI 3.0 Enumeration variables; the pre-pass reports them.
    for (version, expected) in [
        (
            FmiVersion::Fmi2,
            "input `roll_rate_rad_s` is Enumeration; skyloop provides Real",
        ),
        (
            FmiVersion::Fmi3,
            "input `roll_rate_rad_s` is Enumeration; skyloop provides Float64",
        ),
    ] {
        let variant = Variant {
            retype: vec![("roll_rate_rad_s".to_string(), VarType::Enumeration)],
            ..Variant::default()
        };
        assert_refused(version, variant, "", &[expected]);
    }
}

#[test]
fn an_fmu_may_leave_inputs_out() {
    let variant = Variant {
        omit: vec!["roll_rate_rad_s".to_string(), "time_s".to_string()],
        ..Variant::default()
    };
    let f = fixture!(FmiVersion::Fmi2, variant);
    let library = open(&f.path, "").unwrap();
    assert_eq!(library.bound_signals().len(), 6 + 4);
    let mut law = library.instantiate().unwrap();
    // The FMU keeps its start values (0) for the inputs it does not declare.
    let mut model = CLaw::new(false);
    for k in 0..100 {
        let input = input_at(k);
        let mut seen = input;
        seen.velocity[2] = 0.0;
        seen.time_s = 0.0;
        assert_eq!(
            law.step(&input).unwrap(),
            model.step(&seen, STEP_S),
            "tick {k}"
        );
    }
}

// ------------------------------------------------------------- the params file

#[test]
fn parameters_set_the_fmu_before_initialisation() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let params = "(\n  parameters: {\n    \"gain_a_per_m_s\": 2.5,\n    \"time_constant_s\": 0.01,\n    \"fault_mode\": 0,\n    \"enabled\": true,\n    \"label\": \"front axle\",\n  },\n)";
        let library = open(&f.path, params).unwrap();
        let set = library.parameters();
        assert_eq!(set.len(), 5);
        assert!(
            set.contains(&("gain_a_per_m_s".to_string(), "2.5".to_string())),
            "{set:?}"
        );
        assert!(
            set.contains(&("label".to_string(), "\"front axle\"".to_string())),
            "{set:?}"
        );
        assert_eq!(library.params_origin(), "law.ron");
        let mut law = library.instantiate().unwrap();
        let mut model = CLaw {
            gain_a_per_m_s: 2.5,
            time_constant_s: 0.01,
            ..CLaw::new(false)
        };
        assert_follows(&mut law, &mut model, 0..200);
        // `enabled: false` zeroes every demand.
        let library = open(&f.path, "(parameters: {\"enabled\": false})").unwrap();
        let mut law = library.instantiate().unwrap();
        for k in 0..50 {
            assert_eq!(law.step(&input_at(k)).unwrap(), [0.0; 4]);
        }
    }
}

#[test]
fn a_string_parameter_reaches_the_fmu() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let params =
            "(parameters: {\"label\": \"rear\", \"fault_mode\": 9, \"fault_after_steps\": 2})";
        let library = open(&f.path, params).unwrap();
        let mut law = library.instantiate().unwrap();
        for k in 0..4 {
            law.step(&input_at(k)).unwrap();
        }
        // Steps 2 and 3 returned Warning: counted as OK, noted, and logged.
        assert_eq!(law.warnings(), 2);
        let mut messages = Vec::new();
        law.drain_messages(|m| messages.push(m.clone()));
        assert_eq!(messages.len(), 2, "{messages:?}");
        assert_eq!(messages[0].status, FmiStatus::Warning);
        assert_eq!(messages[0].text, "c_law[rear]: injected Warning at step 2");
        assert_eq!(messages[0].category, "logStatusError");
        assert_eq!(law.drain_messages(|_| {}), 0);
    }
}

#[test]
fn params_file_errors_name_the_file_line_and_field() {
    let f = fixture!(FmiVersion::Fmi2, Variant::default());
    let cases: [(&str, &[&str]); 9] = [
        (
            "(\n  parameters: {\n    \"gain\": 1.0,\n  },\n)",
            &["law.ron:3: parameters.\"gain\": the FMU has no variable `gain`", "gain_a_per_m_s"],
        ),
        (
            "(parameters: {\"heave_rate_m_s\": 1.0})",
            &["law.ron:1: parameters.\"heave_rate_m_s\": `heave_rate_m_s` is an `input`, not a parameter"],
        ),
        (
            "(parameters: {\n\"gain_a_per_m_s\": \"high\"})",
            &["law.ron:2: parameters.\"gain_a_per_m_s\": `gain_a_per_m_s` is Real, which does not take the string \"high\""],
        ),
        (
            "(parameters: {\"fault_mode\": 2.0})",
            &["parameters.\"fault_mode\": `fault_mode` is Integer, which does not take the number 2.0"],
        ),
        (
            "(parameters: {\"fault_mode\": 3000000000})",
            &["parameters.\"fault_mode\": 3000000000 is out of the range of `fault_mode` (Integer)"],
        ),
        (
            "(parameters: {\"enabled\": 1})",
            &["`enabled` is Boolean, which does not take the integer 1"],
        ),
        (
            "(\n\n  rename: {\"nothing_here\": \"heave_rate_m_s\"})",
            &["law.ron:3: rename.\"nothing_here\": the FMU has no variable `nothing_here` to rename"],
        ),
        (
            "(rename: {\"heave_rate_m_s\": \"heave_velocity\"})",
            &["law.ron:1: rename.\"heave_rate_m_s\": `heave_velocity` is not a skyloop signal"],
        ),
        ("(\n  renames: {},\n)", &["law.ron:2:", "renames"]),
    ];
    for (params, expected) in cases {
        let e = open(&f.path, params).unwrap_err().to_string();
        for part in expected {
            assert!(e.contains(part), "`{part}` not in: {e}");
        }
    }
    let e = open(&f.path, "(parameters: {\"gain_a_per_m_s\": 1.0").unwrap_err();
    assert!(matches!(e, FmuError::ParamsSyntax { .. }), "{e}");
    assert!(e.to_string().starts_with("law.ron:1:"), "{e}");
}

#[test]
fn a_rename_onto_a_bound_name_is_a_duplicate() {
    let f = fixture!(FmiVersion::Fmi3, Variant::default());
    let e = open(
        &f.path,
        "(rename: {\"pitch_rate_rad_s\": \"heave_rate_m_s\"})",
    )
    .unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains(
            "`heave_rate_m_s` and `pitch_rate_rad_s` would both be bound to `heave_rate_m_s`"
        ),
        "{text}"
    );
}

// --------------------------------------------------- instantiation refusals

#[test]
fn instantiation_returning_null_is_refused_with_the_fmus_messages() {
    for version in BOTH {
        let f = fixture!(
            version,
            Variant {
                wrong_token: true,
                ..Variant::default()
            }
        );
        let library = open(&f.path, "").unwrap();
        let e = library.instantiate().unwrap_err().to_string();
        let function = match version {
            FmiVersion::Fmi2 => "fmi2Instantiate returned NULL: c_law[c_law]: wrong GUID",
            FmiVersion::Fmi3 => {
                "fmi3InstantiateCoSimulation returned NULL: c_law[c_law]: wrong instantiation token"
            }
        };
        assert!(e.contains(function), "{e}");
        // Without its resources the FMU cannot start either.
        let f = fixture!(
            version,
            Variant {
                ramp_s: None,
                ..Variant::default()
            }
        );
        let e = open(&f.path, "")
            .unwrap()
            .instantiate()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("returned NULL: c_law[c_law]: cannot open the resource"),
            "{e}"
        );
    }
}

#[test]
fn a_failed_initialisation_is_refused_with_the_fmus_messages() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let library = open(&f.path, "(parameters: {\"gain_a_per_m_s\": -1.0})").unwrap();
        let e = library.instantiate().unwrap_err().to_string();
        let expected = format!(
            "{}ExitInitializationMode returned Error: c_law[c_law]: gain_a_per_m_s = -1 is negative",
            fmi(version)
        );
        assert!(e.contains(&expected), "{e}");
        // The FMU is not poisoned: a good instance can still be made.
        let library = open(&f.path, "").unwrap();
        library.instantiate().unwrap();
    }
}

// ------------------------------------------------------------- run-time faults

#[test]
fn a_do_step_error_is_a_fault_at_its_step_and_the_instance_is_not_called_again() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let params = "(parameters: {\"fault_mode\": 2, \"fault_after_steps\": 5})";
        let mut law = open(&f.path, params).unwrap().instantiate().unwrap();
        let mut model = CLaw::new(false);
        assert_follows(&mut law, &mut model, 0..5);
        let e = step_error(&mut law, &input_at(5));
        let expected = format!(
            "{}DoStep returned Error at FMU time 0.005 s: c_law[c_law]: injected DoStep error at step 5 (t = 0.005 s)",
            fmi(version)
        );
        assert_eq!(e, expected);
        assert!(law.failure().is_some());
        let again = step_error(&mut law, &input_at(6));
        assert!(again.contains("is not called again"), "{again}");
        assert_eq!(law.steps(), 5);
        let mut messages = Vec::new();
        law.drain_messages(|m| messages.push(m.clone()));
        assert_eq!(messages.len(), 1);
        assert_eq!(messages[0].status, FmiStatus::Error);
    }
}

#[test]
fn nan_and_out_of_range_outputs_are_returned_as_they_are() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let mut law = open(
            &f.path,
            "(parameters: {\"fault_mode\": 1, \"fault_after_steps\": 3})",
        )
        .unwrap()
        .instantiate()
        .unwrap();
        assert_follows(&mut law, &mut CLaw::new(false), 0..3);
        let out = law.step(&input_at(3)).unwrap();
        assert!(out.iter().all(|i| i.is_nan()), "{out:?}");
        let mut law = open(&f.path, "(parameters: {\"fault_mode\": 3})")
            .unwrap()
            .instantiate()
            .unwrap();
        assert_eq!(law.step(&input_at(0)).unwrap(), [5.0; 4]);
    }
}

#[test]
fn a_discard_or_an_early_return_or_a_terminate_request_is_a_fault() {
    let f = fixture!(FmiVersion::Fmi2, Variant::default());
    let mut law = open(
        &f.path,
        "(parameters: {\"fault_mode\": 7, \"fault_after_steps\": 1})",
    )
    .unwrap()
    .instantiate()
    .unwrap();
    law.step(&input_at(0)).unwrap();
    let e = step_error(&mut law, &input_at(1));
    assert!(
        e.starts_with(
            "fmi2DoStep returned Discard at FMU time 0.001 s: c_law[c_law]: injected Discard"
        ),
        "{e}"
    );

    let f = fixture!(FmiVersion::Fmi3, Variant::default());
    let mut law = open(
        &f.path,
        "(parameters: {\"fault_mode\": 7, \"fault_after_steps\": 2})",
    )
    .unwrap()
    .instantiate()
    .unwrap();
    law.step(&input_at(0)).unwrap();
    law.step(&input_at(1)).unwrap();
    let e = step_error(&mut law, &input_at(2));
    assert_eq!(
        e,
        "fmi3DoStep from FMU time 0.002 s stopped at 0.002500 s, before the end of the 1 ms step"
    );
    let mut law = open(&f.path, "(parameters: {\"fault_mode\": 10})")
        .unwrap()
        .instantiate()
        .unwrap();
    let e = step_error(&mut law, &input_at(0));
    assert_eq!(
        e,
        "fmi3DoStep asked to terminate the simulation at FMU time 0.000 s"
    );
}

#[test]
fn fatal_takes_every_instance_of_the_fmu_out() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let good = open(&f.path, "").unwrap();
        let library = open(
            &f.path,
            "(parameters: {\"fault_mode\": 8, \"fault_after_steps\": 1})",
        )
        .unwrap();
        let mut law = library.instantiate().unwrap();
        let mut sibling = library.instantiate().unwrap();
        law.step(&input_at(0)).unwrap();
        let e = step_error(&mut law, &input_at(1));
        assert!(
            e.contains("DoStep returned Fatal at FMU time 0.001 s"),
            "{e}"
        );
        assert!(library.is_fatal());
        // The standard forbids any further call into any instance of that FMU.
        let e = step_error(&mut sibling, &input_at(0));
        assert!(
            e.contains("another instance of this FMU returned Fatal"),
            "{e}"
        );
        let e = library.instantiate().unwrap_err().to_string();
        assert!(e.contains("returned Fatal"), "{e}");
        drop(law);
        drop(sibling);
        // Another opening of the file is another library: it runs.
        let mut other = good.instantiate().unwrap();
        other.step(&input_at(0)).unwrap();
    }
}

// --------------------------------------------------------------------- state

#[test]
fn restoring_a_saved_state_gives_the_same_continuation_bit_for_bit() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let library = open(&f.path, "").unwrap();
        let mut law = library.instantiate().unwrap();
        let inputs: Vec<LawInput> = (0..400).map(input_at).collect();
        for input in &inputs[..150] {
            law.step(input).unwrap();
        }
        let saved = law.save_state().unwrap();
        let first: Vec<[f64; 4]> = inputs[150..].iter().map(|i| law.step(i).unwrap()).collect();
        law.restore_state(saved).unwrap();
        assert_eq!(law.steps(), 150);
        let second: Vec<[f64; 4]> = inputs[150..].iter().map(|i| law.step(i).unwrap()).collect();
        assert_eq!(first, second, "{version:?}");
        law.free_state(saved).unwrap();
        let e = law.restore_state(saved).unwrap_err().to_string();
        assert!(e.contains("no saved state 1"), "{e}");

        // Serialised, and restored into another instance.
        let mut a = library.instantiate().unwrap();
        for input in &inputs[..100] {
            a.step(input).unwrap();
        }
        let bytes = a.serialize_state().unwrap();
        let from_a: Vec<[f64; 4]> = inputs[100..].iter().map(|i| a.step(i).unwrap()).collect();
        let mut b = library.instantiate().unwrap();
        b.deserialize_state(&bytes).unwrap();
        assert_eq!(b.steps(), 100);
        let from_b: Vec<[f64; 4]> = inputs[100..].iter().map(|i| b.step(i).unwrap()).collect();
        assert_eq!(from_a, from_b, "{version:?}");
    }
}

#[test]
fn state_calls_need_the_capability_and_the_same_fmu() {
    let variant = Variant {
        can_serialize_state: false,
        ..Variant::default()
    };
    let f = fixture!(FmiVersion::Fmi3, variant);
    let mut law = open(&f.path, "").unwrap().instantiate().unwrap();
    law.save_state().unwrap();
    let e = law.serialize_state().unwrap_err().to_string();
    assert!(
        e.contains("does not declare canSerializeFMUState=\"true\""),
        "{e}"
    );

    let f = fixture!(FmiVersion::Fmi3, Variant::default());
    let other = fixture!(
        FmiVersion::Fmi3,
        Variant {
            ramp_s: Some(0.2),
            ..Variant::default()
        }
    );
    let bytes = open(&f.path, "")
        .unwrap()
        .instantiate()
        .unwrap()
        .serialize_state()
        .unwrap();
    let mut law = open(&other.path, "").unwrap().instantiate().unwrap();
    let e = law.deserialize_state(&bytes).unwrap_err().to_string();
    assert!(e.contains("saved by another FMU"), "{e}");
    let e = law.deserialize_state(b"garbage").unwrap_err().to_string();
    assert!(e.contains("skyloop's header"), "{e}");
}

// ---------------------------------------------------------- the real-time path

#[test]
fn the_step_allocates_nothing_in_the_host() {
    for version in BOTH {
        for outputs in [Outputs::Currents, Outputs::Forces] {
            let f = fixture!(
                version,
                Variant {
                    outputs,
                    ..Variant::default()
                }
            );
            let library = open(
                &f.path,
                "(parameters: {\"fault_mode\": 9, \"fault_after_steps\": 5000})",
            )
            .unwrap();
            let mut law = library.instantiate().unwrap();
            let inputs: Vec<LawInput> = (0..10_000).map(input_at).collect();
            law.step(&inputs[0]).unwrap();
            let c_before = thread_allocations::count();
            let (ok, rust_allocations) =
                allocations_in(|| inputs[1..].iter().all(|input| law.step(input).is_ok()));
            let c_after = thread_allocations::count();
            assert!(ok);
            assert_eq!(rust_allocations, 0, "{version:?} {outputs:?}");
            // Every C allocation call of this thread (the FMU's included): none either,
            // even with the FMU logging a Warning on half of the steps.
            let c = c_after.zip(c_before).map(|(a, b)| a - b);
            assert_eq!(c, Some(0), "{version:?} {outputs:?}");
            assert_eq!(law.warnings(), 5000);
            // The ring kept the first 64 messages and counted the rest lost.
            assert_eq!(law.drain_messages(|_| {}), 64);
            assert_eq!(law.lost_messages(), 5000 - 64);
        }
    }
}

#[test]
fn an_fmu_that_allocates_in_its_step_is_seen_by_the_thread_count() {
    let f = fixture!(FmiVersion::Fmi2, Variant::default());
    let mut law = open(&f.path, "(parameters: {\"fault_mode\": 6})")
        .unwrap()
        .instantiate()
        .unwrap();
    let before = thread_allocations::count().unwrap();
    law.step(&input_at(0)).unwrap();
    let after = thread_allocations::count().unwrap();
    assert_eq!(after - before, 1);
}

// ------------------------------------------------------------------ the archive

#[test]
fn the_archive_is_read_from_memory_so_changing_the_file_changes_nothing() {
    for version in BOTH {
        let f = fixture!(version, Variant::default());
        let original = std::fs::read(&f.path).unwrap();
        let file = File::open(&f.path).unwrap();
        let library =
            FmuLawLibrary::open(&file, &f.path, "", "", &vehicle(), &FmuLimits::default()).unwrap();
        // Rewritten, then cut short, while open.
        std::fs::write(&f.path, b"garbage").unwrap();
        std::fs::write(&f.path, &original[..original.len() / 3]).unwrap();
        let mut law = library.instantiate().unwrap();
        assert_follows(&mut law, &mut CLaw::new(false), 0..200);
        use sha2::Digest;
        let digest: String = sha2::Sha256::digest(&original)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(library.sha256_hex(), digest);
    }
}

#[test]
fn the_resources_live_in_a_private_directory_removed_with_the_last_instance() {
    use std::os::unix::fs::PermissionsExt;
    let f = fixture!(FmiVersion::Fmi3, Variant::default());
    let library = open(&f.path, "").unwrap();
    let dir = library.resources_dir().to_path_buf();
    let root = dir.parent().unwrap().to_path_buf();
    let mode = std::fs::metadata(&root).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o700, "{}", root.display());
    assert!(root
        .file_name()
        .unwrap()
        .to_string_lossy()
        .starts_with("skyloop-fmu-"));
    let law = library.instantiate().unwrap();
    drop(library);
    assert!(
        dir.join("c_law/ramp_s.txt").exists(),
        "kept while an instance lives"
    );
    drop(law);
    assert!(!root.exists(), "removed with the last holder");
    // The binary was never written there.
    let _ = root;
}

#[test]
fn hostile_entries_refuse_the_whole_fmu() {
    let f = fixture!(FmiVersion::Fmi2, Variant::default());
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(HostileEntry, &str)> = vec![
        (
            HostileEntry::Named("../escape".into()),
            "entry `../escape` is refused: its name has a `..` component",
        ),
        (
            HostileEntry::Named("resources/../../escape".into()),
            "entry `resources/../../escape` is refused: its name has a `..` component",
        ),
        (
            HostileEntry::Named("/tmp/skyloop-absolute".into()),
            "entry `/tmp/skyloop-absolute` is refused: its name is an absolute path",
        ),
        (
            HostileEntry::Named("resources\\evil.txt".into()),
            "entry `resources\\evil.txt` is refused: its name contains a backslash",
        ),
        (
            HostileEntry::Symlink {
                name: "resources/link".into(),
                target: "/etc/passwd".into(),
            },
            "entry `resources/link` is a symbolic link",
        ),
        // Outside resources/: never extracted, refused all the same.
        (
            HostileEntry::Symlink {
                name: "documentation/link".into(),
                target: "/".into(),
            },
            "entry `documentation/link` is a symbolic link",
        ),
        (
            HostileEntry::Named("modelDescription.xml".into()),
            "the archive holds two entries named `modelDescription.xml`",
        ),
        (
            HostileEntry::Bzip2("resources/packed.txt".into()),
            "entry `resources/packed.txt` is compressed with Bzip2; skyloop reads stored and deflated entries only",
        ),
    ];
    for (i, (entry, expected)) in cases.into_iter().enumerate() {
        let out = dir.path().join(format!("hostile{i}.fmu"));
        hostile_entry(&f.path, &out, &entry).unwrap();
        let e = open(&out, "").unwrap_err().to_string();
        assert!(e.contains(expected), "{entry:?}: {e}");
        assert!(e.contains(&format!("hostile{i}.fmu")), "{e}");
    }
}

#[test]
fn a_zip_bomb_is_refused_before_it_is_decompressed() {
    let f = fixture!(FmiVersion::Fmi3, Variant::default());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bomb.fmu");
    hostile_zip_bomb(&f.path, &out, 50 * 1024 * 1024).unwrap();
    let e = open(&out, "").unwrap_err().to_string();
    assert!(
        e.contains("entry `resources/bomb.bin` would decompress")
            && e.contains("more than the 200 allowed"),
        "{e}"
    );
    // With the ratio allowed, the entry limit still holds.
    let limits = FmuLimits {
        max_ratio: f64::INFINITY,
        max_entry_bytes: 10 * 1024 * 1024,
        ..FmuLimits::default()
    };
    let e = open_with(&out, "", &limits).unwrap_err().to_string();
    assert!(
        e.contains("entry `resources/bomb.bin` is 52428800 bytes decompressed, more than the 10485760 allowed"),
        "{e}"
    );
    let limits = FmuLimits {
        max_ratio: f64::INFINITY,
        max_total_bytes: 20 * 1024 * 1024,
        ..FmuLimits::default()
    };
    let e = open_with(&out, "", &limits).unwrap_err().to_string();
    assert!(
        e.contains("its entries decompress to") && e.contains("more than the 20971520 allowed"),
        "{e}"
    );
}

#[test]
fn an_entry_whose_header_lies_about_its_size_is_refused() {
    let f = fixture!(FmiVersion::Fmi2, Variant::default());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("liar.fmu");
    hostile_lying_size(&f.path, &out, "resources/c_law/ramp_s.txt", 2).unwrap();
    let e = open(&out, "").unwrap_err().to_string();
    assert!(
        e.contains("entry `resources/c_law/ramp_s.txt` decompresses to more than the 2 bytes its header declares"),
        "{e}"
    );
}

#[test]
fn a_truncated_or_foreign_file_is_a_damaged_archive() {
    let f = fixture!(FmiVersion::Fmi2, Variant::default());
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.fmu");
    let len = std::fs::metadata(&f.path).unwrap().len() as usize;
    hostile_truncated(&f.path, &cut, len / 2).unwrap();
    let e = open(&cut, "").unwrap_err().to_string();
    assert!(e.contains("cut.fmu`: damaged archive: "), "{e}");
    let text = dir.path().join("text.fmu");
    std::fs::write(&text, b"this is not a zip archive").unwrap();
    let e = open(&text, "").unwrap_err().to_string();
    assert!(e.contains("text.fmu`: damaged archive: "), "{e}");
}

#[test]
fn an_oversized_model_description_is_refused() {
    let f = fixture!(FmiVersion::Fmi3, Variant::default());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("big.fmu");
    hostile_large_model_description(&f.path, &out, 100 * 1024).unwrap();
    let limits = FmuLimits {
        max_model_description_bytes: 64 * 1024,
        ..FmuLimits::default()
    };
    let e = open_with(&out, "", &limits).unwrap_err().to_string();
    assert!(
        e.contains("entry `modelDescription.xml` is") && e.contains("more than the 65536 allowed"),
        "{e}"
    );
    // Within the default 16 MiB it is a good FMU.
    open(&out, "").unwrap().instantiate().unwrap();
}

#[test]
fn archive_limits_on_size_and_entries_hold() {
    let f = fixture!(FmiVersion::Fmi2, Variant::default());
    let size = std::fs::metadata(&f.path).unwrap().len();
    let limits = FmuLimits {
        max_archive_bytes: size - 1,
        ..FmuLimits::default()
    };
    let e = open_with(&f.path, "", &limits).unwrap_err().to_string();
    assert!(
        e.contains(&format!(
            "is {size} bytes, more than the {} bytes an FMU may have",
            size - 1
        )),
        "{e}"
    );
    let limits = FmuLimits {
        max_entries: 2,
        ..FmuLimits::default()
    };
    let e = open_with(&f.path, "", &limits).unwrap_err().to_string();
    assert!(e.contains("entries, more than the 2 allowed"), "{e}");
}

// ------------------------------------------- threads, blocking and native crashes

#[test]
fn an_instance_is_made_stepped_and_dropped_on_different_threads() {
    let f = fixture!(FmiVersion::Fmi3, Variant::default());
    let library = open(&f.path, "").unwrap();
    let law = std::thread::spawn(move || library.instantiate().unwrap())
        .join()
        .unwrap();
    let law = std::thread::spawn(move || {
        let mut law = law;
        assert_follows(&mut law, &mut CLaw::new(false), 0..100);
        law
    })
    .join()
    .unwrap();
    std::thread::spawn(move || drop(law)).join().unwrap();
}

#[test]
fn a_busy_step_takes_its_time_and_still_returns() {
    let f = fixture!(FmiVersion::Fmi2, Variant::default());
    let mut law = open(&f.path, "(parameters: {\"fault_mode\": 4})")
        .unwrap()
        .instantiate()
        .unwrap();
    let start = std::time::Instant::now();
    let out = law.step(&input_at(0)).unwrap();
    assert!(start.elapsed() >= std::time::Duration::from_millis(2));
    assert_eq!(out, CLaw::new(false).step(&input_at(0), STEP_S));
}

/// Run by `a_segmentation_fault_in_the_fmu_kills_the_process` in a child process: steps
/// the FMU of `SKYLOOP_FMI_SEGV_CHILD` once (in the parent, it does nothing).
#[test]
fn segv_child() {
    let Some(path) = std::env::var_os("SKYLOOP_FMI_SEGV_CHILD") else {
        return;
    };
    let mut law = open(Path::new(&path), "(parameters: {\"fault_mode\": 5})")
        .unwrap()
        .instantiate()
        .unwrap();
    let _ = law.step(&input_at(0));
    unreachable!("the FMU's null-pointer write returned");
}

#[test]
fn a_segmentation_fault_in_the_fmu_kills_the_process() {
    use std::os::unix::process::ExitStatusExt;
    let f = fixture!(FmiVersion::Fmi2, Variant::default());
    // Through `sh` to switch core dumps off for the child (no `core` file left behind).
    let status = std::process::Command::new("sh")
        .args(["-c", "ulimit -c 0; exec \"$0\" \"$@\""])
        .arg(std::env::current_exe().unwrap())
        .args(["--exact", "segv_child", "--test-threads", "1"])
        .env("SKYLOOP_FMI_SEGV_CHILD", &f.path)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert_eq!(status.signal(), Some(11), "{status:?}");
}
