//! The paper's three laws loaded as real plugins: they compute bit-for-bit what the
//! in-process simulator's laws compute, take their parameters from RON with errors that
//! name origin, line and column, report their name and version, and several plugins can
//! be loaded side by side (as during a hot swap).

use crate::common;

use common::*;
use skyloop_law_abi::{LawInput, PluginError, PluginLibrary};
use skyloop_model::laws::{ControlLaw, LawKind};
use skyloop_model::{LawParams, VehicleModel};
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::state::VehicleState;

/// Every law has a plugin.
const PLUGIN_LAWS: [LawKind; 4] = LawKind::ALL;

fn in_process_params() -> LawParams {
    LawParams::from_model(&VehicleModel::new(&embedded::vehicle()).unwrap())
}

/// Steps the plugin and the in-process law on the same states; asserts identical bits and
/// returns the plugin's currents.
fn assert_bit_identical(
    plugin: &mut skyloop_law_abi::PluginLaw,
    reference: &mut dyn ControlLaw,
    states: &[VehicleState],
) -> Vec<[f64; 4]> {
    let mut outputs = Vec::new();
    for (tick, state) in states.iter().enumerate() {
        let input = LawInput::new(tick as u64, tick as f64 * 1e-3, state);
        let got = plugin.step(&input).unwrap();
        let want = reference.step(state).current_a;
        assert_eq!(
            got.map(f64::to_bits),
            want.map(f64::to_bits),
            "{} at tick {tick}: plugin {got:?}, in-process {want:?}",
            plugin.name()
        );
        outputs.push(got);
    }
    outputs
}

#[test]
fn every_law_matches_the_in_process_law_bit_for_bit() {
    let dir = TempDir::with_plugins(&[PASSIVE, SKYHOOK_LINEAR, SKYHOOK_NONLINEAR, HYBRID]);
    let states = states(500);
    let params = in_process_params();
    let mut all = Vec::new();
    for kind in PLUGIN_LAWS {
        let mut plugin = instantiate(&dir, kind.name(), "");
        assert_eq!(plugin.name(), kind.name());
        let mut reference = kind.instantiate(&params);
        all.push(assert_bit_identical(
            &mut plugin,
            reference.as_mut(),
            &states,
        ));
    }
    // The comparison is not between two constant or all-zero outputs: the skyhook laws
    // produce varying currents, and the nonlinear law differs from the linear one.
    let varying = |out: &Vec<[f64; 4]>| out.iter().any(|c| c != &out[0]);
    assert!(!varying(&all[0]), "passive is constant");
    assert!(varying(&all[1]) && varying(&all[2]));
    assert_ne!(all[1], all[2]);
    assert!(all[2].iter().flatten().any(|&c| c > 0.0));
}

#[test]
fn a_damping_ratio_from_the_parameters_changes_the_skyhook_output() {
    let dir = TempDir::with_plugins(&[SKYHOOK_NONLINEAR]);
    let states = states(200);
    let mut default = instantiate(&dir, "skyhook-nonlinear", "");
    let mut tuned = instantiate(&dir, "skyhook-nonlinear", "(zeta_heave: 0.5)");
    let mut reference_params = in_process_params();
    assert_ne!(
        reference_params.zeta_heave, 0.5,
        "the test needs another default"
    );
    reference_params.zeta_heave = 0.5;
    let mut reference = LawKind::SkyhookNonlinear.instantiate(&reference_params);
    let tuned_out = assert_bit_identical(&mut tuned, reference.as_mut(), &states);
    let mut differs = false;
    for (tick, state) in states.iter().enumerate() {
        let c = default
            .step(&LawInput::new(tick as u64, 0.0, state))
            .unwrap();
        differs |= c != tuned_out[tick];
    }
    assert!(differs, "zeta_heave 0.5 changed nothing");
}

#[test]
fn the_passive_current_comes_from_the_parameters() {
    let dir = TempDir::with_plugins(&[PASSIVE]);
    let mut law = instantiate(&dir, "passive", "(current_a: 1.25)");
    let input = LawInput::new(0, 0.0, &VehicleState::AT_REST);
    assert_eq!(law.step(&input), Ok([1.25; 4]));
}

fn create_error(dir: &TempDir, name: &str, params: &str, origin: &str) -> String {
    let library = PluginLibrary::open(name, &dir.policy()).unwrap();
    match library.instantiate(&vehicle_ron(), params, origin) {
        Err(PluginError::Create { law, message }) => {
            assert_eq!(law, name);
            message
        }
        other => panic!("{name} with {params:?}: expected a create error, got {other:?}"),
    }
}

#[test]
fn an_unknown_parameter_is_refused_with_origin_line_and_column() {
    let dir = TempDir::with_plugins(&[SKYHOOK_LINEAR]);
    let m = create_error(
        &dir,
        "skyhook-linear",
        "(\n    zeta_heave: 0.4,\n    zeta_heav: 0.5,\n)\n",
        "configs/laws/linear.ron",
    );
    assert!(m.starts_with("configs/laws/linear.ron:3:"), "{m}");
    let column: usize = m.split(':').nth(2).unwrap().parse().unwrap();
    assert!(column >= 1, "{m}");
    assert!(m.contains("zeta_heav"), "{m}");
}

#[test]
fn bad_parameter_values_are_refused_by_create() {
    let dir = TempDir::with_plugins(&[PASSIVE, SKYHOOK_NONLINEAR]);
    let m = create_error(&dir, "skyhook-nonlinear", "(zeta_roll: -0.2)", "p.ron");
    assert!(m.starts_with("p.ron: zeta_roll:"), "{m}");
    let m = create_error(&dir, "passive", "(current_a: 7)", "p.ron");
    assert!(m.contains("current_a"), "{m}");
    let m = create_error(&dir, "passive", "(current_a: 7.0)", "p.ron");
    assert!(m.starts_with("p.ron: current_a: 7 A"), "{m}");
}

#[test]
fn a_bad_vehicle_text_is_refused_by_create() {
    let dir = TempDir::with_plugins(&[PASSIVE]);
    let library = PluginLibrary::open("passive", &dir.policy()).unwrap();
    let e = library
        .instantiate("(sprung_mass_kg: 1.0)", "", "p.ron")
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("vehicle configuration (from the host)"),
        "{e}"
    );
}

#[test]
fn name_version_path_and_digest_are_reported() {
    let dir = TempDir::with_plugins(&[SKYHOOK_NONLINEAR]);
    let library = PluginLibrary::open("skyhook-nonlinear", &dir.policy()).unwrap();
    assert_eq!(library.name(), "skyhook-nonlinear");
    assert_eq!(library.version(), env!("CARGO_PKG_VERSION"));
    let expected_path = std::fs::canonicalize(dir.join(SKYHOOK_NONLINEAR)).unwrap();
    assert_eq!(library.path(), expected_path);
    use sha2::Digest;
    let digest = sha2::Sha256::digest(std::fs::read(&expected_path).unwrap());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(library.sha256_hex(), hex);
}

#[test]
fn plugins_loaded_side_by_side_stay_distinct() {
    // While one plugin is loaded, the next one is opened on the descriptor number the
    // first one was loaded through; each must still be itself.
    let dir = TempDir::with_plugins(&[PASSIVE, SKYHOOK_LINEAR, SKYHOOK_NONLINEAR, HYBRID]);
    let mut kept = Vec::new();
    for round in 0..3 {
        for kind in PLUGIN_LAWS {
            let library = PluginLibrary::open(kind.name(), &dir.policy()).unwrap();
            assert_eq!(library.name(), kind.name(), "round {round}");
            kept.push(library);
        }
    }
    // The same file opened twice is one object, and the instances of both work.
    let a = kept[0].instantiate(&vehicle_ron(), "(current_a: 0.5)", "a");
    let b = kept[PLUGIN_LAWS.len()].instantiate(&vehicle_ron(), "(current_a: 1.0)", "b");
    let input = LawInput::new(0, 0.0, &VehicleState::AT_REST);
    assert_eq!(a.unwrap().step(&input), Ok([0.5; 4]));
    assert_eq!(b.unwrap().step(&input), Ok([1.0; 4]));
}

#[test]
fn a_library_outlives_its_handle_while_an_instance_lives() {
    let dir = TempDir::with_plugins(&[SKYHOOK_LINEAR]);
    let mut law = {
        let library = PluginLibrary::open("skyhook-linear", &dir.policy()).unwrap();
        library.instantiate(&vehicle_ron(), "", "p").unwrap()
    };
    let mut reference = LawKind::SkyhookLinear.instantiate(&in_process_params());
    assert_bit_identical(&mut law, reference.as_mut(), &states(20));
    assert_eq!(law.library().name(), "skyhook-linear");
}

#[test]
fn the_instance_can_move_to_another_thread() {
    let dir = TempDir::with_plugins(&[PASSIVE]);
    let mut law = instantiate(&dir, "passive", "(current_a: 0.3)");
    let out = std::thread::spawn(move || {
        law.step(&LawInput::new(0, 0.0, &VehicleState::AT_REST))
            .unwrap()
    })
    .join()
    .unwrap();
    assert_eq!(out, [0.3; 4]);
}

#[test]
fn a_relative_path_is_resolved_against_the_current_directory() {
    let dir = TempDir::with_plugins(&[PASSIVE]);
    let cwd = std::env::current_dir().unwrap();
    let ups = "../".repeat(cwd.components().count() - 1);
    let absolute = dir.join(PASSIVE);
    let relative = format!("{ups}{}", absolute.strip_prefix("/").unwrap().display());
    assert!(!relative.starts_with('/'));
    let library = PluginLibrary::open(&relative, &dir.policy()).unwrap();
    assert_eq!(library.name(), "passive");
}
