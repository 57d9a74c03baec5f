//! The rules that need the vehicle model: a road that tears the wheels off the ground is
//! refused at the scenario's line and field, a vehicle too heavy for its springs (or with
//! no static equilibrium) names its file and the fields most likely at fault, and
//! `check_loop_setup` runs every rule that spans files.

use skyloop_model::checks::{
    check_loop_setup, check_scenario, check_simulation, road_drop, LoadedTravel, LoopSetup,
};
use skyloop_model::road::Road;
use skyloop_model::vehicle::{ModelError, MAX_STATIC_DEFLECTION_M};
use skyloop_model::VehicleModel;
use skyloop_shared_types::config::{
    embedded, load_file, load_str, ConfigError, Loaded, LoopConfig, ScenarioConfig, SensorConfig,
    VehicleConfig,
};

fn scenario_text(name: &str) -> &'static str {
    embedded::SCENARIOS
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap()
        .1
}

/// The built-in scenario `name` with the first `needle` replaced by `bad`, and the line
/// of `bad`.
fn scenario(name: &str, needle: &str, bad: &str) -> (Loaded<ScenarioConfig>, usize) {
    let text = scenario_text(name);
    assert!(text.contains(needle), "`{needle}` not in {name}");
    let source = text.replacen(needle, bad, 1);
    let line = source.lines().position(|l| l.contains(bad)).unwrap() + 1;
    (
        load_str(&source, "edited.ron").expect("valid on its own"),
        line,
    )
}

/// The embedded vehicle with the first `needle` replaced by `bad`.
fn edited_vehicle(needle: &str, bad: &str, file: &str) -> Loaded<VehicleConfig> {
    assert!(embedded::VEHICLE_2S1.contains(needle), "`{needle}`");
    load_str(&embedded::VEHICLE_2S1.replacen(needle, bad, 1), file).unwrap()
}

fn reference() -> VehicleModel {
    VehicleModel::load(None).unwrap()
}

fn assert_names(err: &ConfigError, file: &str, line: usize, field: &str) {
    let text = err.to_string();
    assert!(text.starts_with(&format!("{file}:{line}:")), "{text}");
    assert_eq!(err.field(), Some(field), "{text}");
}

#[test]
fn a_2s1_wheel_stays_loaded_over_0_138_m_of_road_drop() {
    let travel = LoadedTravel::of(&reference());
    assert!((travel.travel_m - 0.138).abs() < 0.001, "{travel:?}");
    assert!(
        (travel.spring_deflection_m - 0.120).abs() < 0.001,
        "{travel:?}"
    );
    assert!(
        (travel.tyre_compression_m - 0.0181).abs() < 0.0005,
        "{travel:?}"
    );
}

#[test]
fn every_shipped_scenario_passes_on_the_embedded_vehicle() {
    let model = reference();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
    let mut files = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let s: Loaded<ScenarioConfig> = load_file(&path).unwrap();
        check_scenario(&model, &s, None).unwrap_or_else(|e| panic!("{e}"));
        files += 1;
    }
    assert_eq!(files, embedded::SCENARIOS.len());
    // The paper's sweep runs the sine's amplitude, 0.1 m.
    let sine = embedded::scenario_loaded("sine").unwrap();
    assert_eq!(road_drop(&model, &sine, None).drop_m, 0.1);
}

#[test]
fn a_step_deeper_than_the_loaded_travel_is_refused_at_its_amplitude() {
    let model = reference();
    for (name, needle, bad, under) in [
        (
            "step-heave",
            "amplitude_m: 0.1,",
            "amplitude_m: -0.2,",
            "every wheel",
        ),
        (
            "step-pitch",
            "amplitude_m: 0.1,",
            "amplitude_m: 0.15,",
            "axle 7",
        ),
        (
            "step-pitch",
            "amplitude_m: 0.1,",
            "amplitude_m: -0.15,",
            "axle 1",
        ),
        (
            "step-roll",
            "amplitude_m: 0.1,",
            "amplitude_m: 0.15,",
            "the right track",
        ),
        ("sine", "amplitude_m: 0.1,", "amplitude_m: 0.15,", "sine"),
    ] {
        let (s, line) = scenario(name, needle, bad);
        let err = check_scenario(&model, &s, None).unwrap_err();
        assert_names(&err, "edited.ron", line, "road.amplitude_m");
        let text = err.to_string();
        assert!(text.contains(under), "{text}");
        assert!(text.contains("0.1381 m"), "the limit: {text}");
        assert!(text.contains("static tyre compression"), "{text}");
        assert!(text.contains("tears the wheel off"), "{text}");
    }
}

#[test]
fn rises_are_not_drops() {
    let model = reference();
    let (up, _) = scenario("step-heave", "amplitude_m: 0.1,", "amplitude_m: 0.9,");
    check_scenario(&model, &up, None).unwrap();
    let (bump, _) = scenario("bump", "height_m: 0.071,", "height_m: 0.9,");
    check_scenario(&model, &bump, None).unwrap();
    assert_eq!(road_drop(&model, &bump, None).drop_m, 0.0);
}

#[test]
fn a_rough_random_road_is_refused_at_its_class() {
    let model = reference();
    let source = scenario_text("iso8608")
        .replacen("class: C,", "class: E,", 1)
        .replacen("seed: 1,", "seed: 7,", 1);
    let line = source.lines().position(|l| l.contains("class: E")).unwrap() + 1;
    let rough: Loaded<ScenarioConfig> = load_str(&source, "edited.ron").unwrap();
    let drop = road_drop(&model, &rough, None);
    assert!(drop.drop_m > 0.2, "{drop:?}");
    let err = check_scenario(&model, &rough, None).unwrap_err();
    assert_names(&err, "edited.ron", line, "road.class");
    assert!(err.to_string().contains("class E"), "{err}");
    // The road the plant built gives the same answer.
    let road = Road::new(&rough, &model);
    assert_eq!(road_drop(&model, &rough, Some(&road)), drop);
    // Class C, the embedded road, stays well inside.
    let c = embedded::scenario_loaded("iso8608").unwrap();
    assert!(road_drop(&model, &c, None).drop_m < 0.05);
}

#[test]
fn the_limit_comes_from_the_vehicle() {
    // A light body deflects its springs less: 0.1 m steps that the 2S1 carries lift its
    // wheels.
    let light = edited_vehicle(
        "sprung_mass_kg: 13600.0,",
        "sprung_mass_kg: 3000.0,",
        "light.ron",
    );
    let model = VehicleModel::from_loaded(&light).unwrap();
    assert!(LoadedTravel::of(&model).travel_m < 0.05);
    let pitch = embedded::scenario_loaded("step-pitch").unwrap();
    let err = check_scenario(&model, &pitch, None).unwrap_err();
    assert_eq!(err.field(), Some("road.amplitude_m"), "{err}");
    assert!(err
        .to_string()
        .starts_with("embedded:configs/scenarios/step-pitch.ron:"));
}

#[test]
fn a_vehicle_too_heavy_for_its_springs_names_the_fields_at_fault() {
    let heavy = edited_vehicle(
        "sprung_mass_kg: 13600.0,",
        "sprung_mass_kg: 136000.0,",
        "heavy.ron",
    );
    let err = VehicleModel::from_loaded(&heavy).unwrap_err();
    let ModelError::StaticDeflection {
        deflection_m,
        max_m,
        suspects,
        ..
    } = &err
    else {
        panic!("{err}");
    };
    assert!(*deflection_m > MAX_STATIC_DEFLECTION_M, "{err}");
    assert_eq!(*max_m, 0.3);
    assert_eq!(suspects.file, "heavy.ron");
    let mass = &suspects.fields[0];
    assert_eq!(mass.field, "body.sprung_mass_kg");
    assert_eq!(mass.value, 136000.0);
    let line = heavy.line_of("body.sprung_mass_kg").unwrap();
    assert_eq!(mass.line, Some(line));
    let text = err.to_string();
    assert!(text.starts_with("heavy.ron: "), "{text}");
    assert!(
        text.contains(&format!("heavy.ron:{line}: `body.sprung_mass_kg` = 136000")),
        "{text}"
    );
    for field in [
        "spring.p1_n_m5",
        "spring.p2_n_m3",
        "spring.p3_n_m",
        "wheel.ground_stiffness_n_m",
        "gravity_m_s2",
    ] {
        assert!(text.contains(&format!("`{field}` = ")), "{field}: {text}");
    }
    // Without a file, the fields are still named.
    let err = VehicleModel::new(&heavy.value).unwrap_err();
    assert!(
        err.to_string().contains("`body.sprung_mass_kg` = 136000"),
        "{err}"
    );
}

#[test]
fn a_vehicle_with_no_static_equilibrium_names_its_file_and_fields() {
    let v = edited_vehicle(
        "sprung_mass_kg: 13600.0,",
        "sprung_mass_kg: 1e308,",
        "overflow.ron",
    );
    let err = VehicleModel::from_loaded(&v).unwrap_err();
    assert!(matches!(err, ModelError::NoEquilibrium { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.starts_with("overflow.ron: no static equilibrium"),
        "{text}"
    );
    let line = v.line_of("body.sprung_mass_kg").unwrap();
    assert!(
        text.contains(&format!(
            "overflow.ron:{line}: `body.sprung_mass_kg` = 1e308"
        )),
        "{text}"
    );
}

#[test]
fn the_loop_setup_of_the_embedded_files_passes() {
    let vehicle = embedded::vehicle_loaded(None).unwrap();
    let loop_config = embedded::loop_loaded(None).unwrap();
    let sensors = embedded::sensors_loaded(None).unwrap();
    let observer = embedded::observer_loaded(None).unwrap();
    for (name, _) in embedded::SCENARIOS {
        let scenario = embedded::scenario_loaded(name).unwrap();
        check_loop_setup(&LoopSetup {
            vehicle: &vehicle,
            loop_config: Some(&loop_config),
            scenario: Some(&scenario),
            sensors: Some(&sensors),
            observer: Some(&observer),
            road: None,
            real_time: true,
        })
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn the_loop_setup_refuses_each_rule_with_the_offending_file() {
    let vehicle = embedded::vehicle_loaded(None).unwrap();
    let base = LoopSetup {
        vehicle: &vehicle,
        loop_config: None,
        scenario: None,
        sensors: None,
        observer: None,
        road: None,
        real_time: false,
    };
    let config_error = |setup: LoopSetup<'_>| match check_loop_setup(&setup) {
        Err(ModelError::Config(e)) => e,
        other => panic!("expected a configuration error, got {other:?}"),
    };

    let loop_config: Loaded<LoopConfig> = load_str(
        &embedded::LOOP.replacen("safe_current_a: 1.0,", "safe_current_a: 50.0,", 1),
        "loop.ron",
    )
    .unwrap();
    let err = config_error(LoopSetup {
        loop_config: Some(&loop_config),
        ..base
    });
    assert_eq!(err.field(), Some("safe_current_a"), "{err}");

    let fast = embedded::VEHICLE_2S1.replacen("tick_period_s: 0.001,", "tick_period_s: 0.0002,", 1);
    let fast: Loaded<VehicleConfig> = load_str(&fast, "fast.ron").unwrap();
    let offline = LoopSetup {
        vehicle: &fast,
        ..base
    };
    check_loop_setup(&offline).unwrap();
    let err = config_error(LoopSetup {
        real_time: true,
        ..offline
    });
    assert_eq!(err.field(), Some("tick_period_s"), "{err}");

    let noisy: Loaded<SensorConfig> = load_str(
        &embedded::SENSORS.replacen(
            "noise_density_per_sqrt_hz: 4.5e-6,",
            "noise_density_per_sqrt_hz: 1e308,",
            1,
        ),
        "noisy.ron",
    )
    .unwrap();
    let err = config_error(LoopSetup {
        sensors: Some(&noisy),
        ..base
    });
    assert!(err.to_string().starts_with("noisy.ron:"), "{err}");

    let (deep, line) = scenario("step-heave", "amplitude_m: 0.1,", "amplitude_m: -0.3,");
    let err = config_error(LoopSetup {
        scenario: Some(&deep),
        ..base
    });
    assert_names(&err, "edited.ron", line, "road.amplitude_m");

    let heavy = edited_vehicle(
        "sprung_mass_kg: 13600.0,",
        "sprung_mass_kg: 136000.0,",
        "heavy.ron",
    );
    let err = check_loop_setup(&LoopSetup {
        vehicle: &heavy,
        ..base
    })
    .unwrap_err();
    assert!(matches!(err, ModelError::StaticDeflection { .. }), "{err}");
}

#[test]
fn an_in_process_run_checks_its_road_and_sensors() {
    let model = reference();
    let bump = embedded::scenario_loaded("bump").unwrap();
    let sensors = embedded::sensors_loaded(None).unwrap();
    check_simulation(&model, &bump, Some(&sensors)).unwrap();
    let (deep, _) = scenario("sine", "amplitude_m: 0.1,", "amplitude_m: 0.5,");
    assert!(check_simulation(&model, &deep, Some(&sensors)).is_err());
    let noisy: Loaded<SensorConfig> = load_str(
        &embedded::SENSORS.replacen(
            "noise_density_per_sqrt_hz: 1.4e-4,",
            "noise_density_per_sqrt_hz: 10.0,",
            1,
        ),
        "noisy.ron",
    )
    .unwrap();
    let err = check_simulation(&model, &bump, Some(&noisy)).unwrap_err();
    assert_eq!(
        err.field(),
        Some("pitch_rate_rad_s.noise_density_per_sqrt_hz"),
        "{err}"
    );
}
