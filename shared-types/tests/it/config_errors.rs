//! Every bad configuration gives an error that names the file, the line and the field —
//! never a panic. Each case edits one line of the reference file.

use skyloop_shared_types::config::{
    embedded, from_ron_file, from_ron_str, ConfigError, GroundContact, ScenarioConfig,
    VehicleConfig,
};

const FILE: &str = "test-vehicle.ron";

/// The reference vehicle file with the first line containing `needle` replaced.
fn edited(needle: &str, replacement: &str) -> (String, usize) {
    let mut line_no = 0;
    let text: Vec<String> = embedded::VEHICLE_2S1
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if line_no == 0 && l.contains(needle) {
                line_no = i + 1;
                replacement.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(line_no > 0, "`{needle}` is not in the reference file");
    (text.join("\n"), line_no)
}

fn vehicle_error(source: &str) -> ConfigError {
    from_ron_str::<VehicleConfig>(source, FILE).expect_err("the configuration must be refused")
}

fn assert_names(err: &ConfigError, line: usize, field: &str) {
    let text = err.to_string();
    assert!(text.starts_with(FILE), "file not named: {text}");
    assert_eq!(err.line(), Some(line), "{text}");
    assert!(
        err.field().is_some_and(|f| f.ends_with(field)),
        "field `{field}` not named: {text}"
    );
    assert!(text.contains(field), "{text}");
}

#[test]
fn the_embedded_configurations_are_valid() {
    let v = from_ron_str::<VehicleConfig>(embedded::VEHICLE_2S1, "embedded").unwrap();
    assert_eq!(v.body.sprung_mass_kg, 13600.0);
    embedded::sensors_or_file(None).unwrap();
    embedded::loop_or_file(None).unwrap();
    for (name, text) in embedded::SCENARIOS {
        let s = from_ron_str::<ScenarioConfig>(text, name).unwrap();
        assert_eq!(&s.name, name);
    }
}

#[test]
fn missing_field_is_named() {
    let (source, _) = edited("roll_inertia_kg_m2", "");
    let err = vehicle_error(&source);
    assert!(matches!(err, ConfigError::Parse { .. }), "{err}");
    assert!(
        err.field()
            .is_some_and(|f| f.contains("roll_inertia_kg_m2")),
        "{err}"
    );
    assert!(
        err.to_string().starts_with(FILE) && err.line().is_some(),
        "{err}"
    );
}

#[test]
fn negative_mass_is_refused_at_its_line() {
    let (source, line) = edited("sprung_mass_kg", "        sprung_mass_kg: -13600.0,");
    assert_names(&vehicle_error(&source), line, "body.sprung_mass_kg");
}

#[test]
fn nan_is_refused_at_its_line() {
    let (source, line) = edited("ground_stiffness_n_m", "        ground_stiffness_n_m: NaN,");
    let err = vehicle_error(&source);
    assert_names(&err, line, "wheel.ground_stiffness_n_m");
    assert!(err.to_string().contains("finite"), "{err}");
}

#[test]
fn zero_track_width_is_refused_at_its_line() {
    let (source, line) = edited("half_track_left_m", "        half_track_left_m: 0.0,");
    assert_names(&vehicle_error(&source), line, "geometry.half_track_left_m");
}

#[test]
fn inverted_current_range_is_refused_at_its_line() {
    let (source, line) = edited("current_range_a", "        current_range_a: (2.0, 0.0),");
    let err = vehicle_error(&source);
    assert_names(&err, line, "damper.current_range_a");
    assert!(err.to_string().contains("inverted"), "{err}");
}

#[test]
fn unknown_field_is_named() {
    let (source, line) = edited("gravity_m_s2", "    gravity_m_s2: 9.81, gravity_typo: 1.0,");
    let err = vehicle_error(&source);
    assert_eq!(err.line(), Some(line), "{err}");
    assert_eq!(err.field(), Some("gravity_typo"), "{err}");
}

#[test]
fn ground_contact_defaults_to_bilateral_and_parses_unilateral() {
    let v = from_ron_str::<VehicleConfig>(embedded::VEHICLE_2S1, FILE).unwrap();
    assert_eq!(v.wheel.ground_contact, GroundContact::Bilateral);
    let (source, _) = edited(
        "ground_damping_n_s_m",
        "        ground_damping_n_s_m: 2000.0, ground_contact: Unilateral,",
    );
    let v = from_ron_str::<VehicleConfig>(&source, FILE).unwrap();
    assert_eq!(v.wheel.ground_contact, GroundContact::Unilateral);
}

#[test]
fn unknown_ground_contact_names_file_line_and_field() {
    let (source, line) = edited(
        "ground_damping_n_s_m",
        "        ground_damping_n_s_m: 2000.0,\n        ground_contact: Sticky,",
    );
    let err = vehicle_error(&source);
    assert!(matches!(err, ConfigError::Parse { .. }), "{err}");
    assert_names(&err, line + 1, "ground_contact");
    assert!(err.to_string().contains("Sticky"), "{err}");
}

#[test]
fn wrong_type_names_the_field_and_line() {
    let (source, line) = edited("a3_n", "        a3_n: \"many\",");
    let err = vehicle_error(&source);
    assert!(matches!(err, ConfigError::Parse { .. }), "{err}");
    assert_eq!(err.line(), Some(line), "{err}");
    assert_eq!(err.field(), Some("a3_n"), "{err}");
}

#[test]
fn law_current_outside_the_damper_range_is_refused() {
    let (source, line) = edited("max_current_a", "        max_current_a: 3.5,");
    assert_names(&vehicle_error(&source), line, "control.max_current_a");
}

#[test]
fn syntax_error_gives_position() {
    let (source, line) = edited("p3_n_m", "        p3_n_m: 7.42e4 oops,");
    let err = vehicle_error(&source);
    assert!(matches!(err, ConfigError::Parse { .. }), "{err}");
    assert_eq!(err.line(), Some(line), "{err}");
}

#[test]
fn unreadable_file_is_named() {
    let err = from_ron_file::<VehicleConfig>(std::path::Path::new("/nonexistent/skyloop.ron"))
        .unwrap_err();
    assert!(
        err.to_string().contains("/nonexistent/skyloop.ron"),
        "{err}"
    );
}

#[test]
fn file_errors_carry_the_path() {
    let dir = std::env::temp_dir().join(format!("skyloop-config-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.ron");
    let (source, line) = edited("unsprung_mass_kg", "        unsprung_mass_kg: -1.0,");
    std::fs::write(&path, source).unwrap();
    let err = from_ron_file::<VehicleConfig>(&path).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
    let text = err.to_string();
    assert!(text.starts_with(&path.display().to_string()), "{text}");
    assert!(
        text.contains(&format!(":{line}:")) && text.contains("wheel.unsprung_mass_kg"),
        "{text}"
    );
}

#[test]
fn bad_scenario_values_are_named() {
    let bump = embedded::SCENARIOS
        .iter()
        .find(|(n, _)| *n == "bump")
        .unwrap()
        .1;
    let source = bump.replace("speed_m_s: 12.0", "speed_m_s: -3.0");
    let err = from_ron_str::<ScenarioConfig>(&source, "bump.ron").unwrap_err();
    let line = source
        .lines()
        .position(|l| l.contains("speed_m_s: -3.0"))
        .unwrap()
        + 1;
    assert_eq!(err.line(), Some(line), "{err}");
    assert_eq!(err.field(), Some("road.speed_m_s"), "{err}");
}

#[test]
fn unknown_scenario_lists_the_built_in_ones() {
    let err = embedded::scenario("no-such-scenario").unwrap_err();
    assert!(
        err.to_string().contains("step-heave") && err.to_string().contains("iso8608"),
        "{err}"
    );
}

#[test]
fn speed_cannot_be_set_on_a_step() {
    let mut s = embedded::scenario("step-heave").unwrap();
    assert!(s
        .set_speed_m_s(12.0)
        .unwrap_err()
        .contains("no vehicle speed"));
    let mut b = embedded::scenario("bump").unwrap();
    assert!(b.set_speed_m_s(f64::NAN).is_err());
    b.set_speed_m_s(15.0).unwrap();
    assert_eq!(b.speed_m_s(), Some(15.0));
}

/// `original` with `needle` replaced by `bad` fails to load as `T`, naming the line of
/// `bad` and `field`.
fn assert_edit_is_named<T: skyloop_shared_types::config::LoadableConfig + std::fmt::Debug>(
    original: &str,
    needle: &str,
    bad: &str,
    field: &str,
) {
    assert!(original.contains(needle), "{needle} not in the file");
    let source = original.replacen(needle, bad, 1);
    let err = from_ron_str::<T>(&source, "edited.ron").unwrap_err();
    let line = source.lines().position(|l| l.contains(bad)).unwrap() + 1;
    assert_eq!(err.line(), Some(line), "{err}");
    assert_eq!(err.field(), Some(field), "{err}");
    assert!(err.to_string().contains("edited.ron"), "{err}");
}

#[test]
fn bad_sensor_values_are_named() {
    use skyloop_shared_types::config::SensorConfig;
    assert_edit_is_named::<SensorConfig>(
        embedded::SENSORS,
        "lsb: 7.3e-5",
        "lsb: -7.3e-5",
        "deflection_m.lsb",
    );
}

#[test]
fn bad_observer_values_are_named() {
    use skyloop_shared_types::config::ObserverConfig;
    let o = embedded::OBSERVER;
    assert_edit_is_named::<ObserverConfig>(
        o,
        "roughness_m3: 64e-6",
        "roughness_m3: -64e-6",
        "road.roughness_m3",
    );
    assert_edit_is_named::<ObserverConfig>(
        o,
        "prediction_substeps: (1, 1)",
        "prediction_substeps: (0, 1)",
        "prediction_substeps",
    );
    assert_edit_is_named::<ObserverConfig>(
        o,
        "sign_smoothing_m_s: 0.1,",
        "sign_smoothing_m_s: 2.0,",
        "sign_smoothing_m_s",
    );
    assert_edit_is_named::<ObserverConfig>(
        o,
        "frozen_after_samples: 25",
        "frozen_after_samples: 1",
        "frozen_after_samples",
    );
    // An unknown estimator is a parse error that names the line.
    let source = o.replacen("kind: Ekf", "kind: Luenberger", 1);
    let err = from_ron_str::<ObserverConfig>(&source, "edited.ron").unwrap_err();
    let line = source
        .lines()
        .position(|l| l.contains("Luenberger"))
        .unwrap()
        + 1;
    assert_eq!(err.line(), Some(line), "{err}");
    assert!(err.to_string().contains("Luenberger"), "{err}");
}

#[test]
fn bad_budgets_are_named() {
    use skyloop_shared_types::config::BudgetConfig;
    let b = embedded::BUDGETS;
    assert_edit_is_named::<BudgetConfig>(
        b,
        "percentile: 99.0, limit_us: 800.0",
        "percentile: 99.0, limit_us: -8.0",
        "latency[0].limit_us",
    );
    // The second budget's percentile: the error points at its own line.
    assert_edit_is_named::<BudgetConfig>(
        b,
        "percentile: 99.99,",
        "percentile: 199.99,",
        "latency[1].percentile",
    );
    assert_edit_is_named::<BudgetConfig>(
        b,
        "max_miss_ratio: 0.001",
        "max_miss_ratio: 1.5",
        "max_miss_ratio",
    );
    // An unknown stage is a parse error naming its line.
    let source = b.replacen("stage: EndToEnd", "stage: Somewhere", 1);
    let err = from_ron_str::<BudgetConfig>(&source, "edited.ron").unwrap_err();
    let line = source
        .lines()
        .position(|l| l.contains("Somewhere"))
        .unwrap()
        + 1;
    assert_eq!(err.line(), Some(line), "{err}");
}

#[test]
fn observer_kind_parses_from_the_command_line_names() {
    use skyloop_shared_types::config::ObserverKind;
    for kind in [ObserverKind::Ekf, ObserverKind::Fixed, ObserverKind::Truth] {
        assert_eq!(kind.name().parse::<ObserverKind>(), Ok(kind));
    }
    let err = "kalman".parse::<ObserverKind>().unwrap_err();
    assert!(err.contains("ekf, fixed or truth"), "{err}");
}

#[test]
fn every_shipped_configuration_file_is_valid() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    for name in [
        "loop.ron",
        "loop-one-core.ron",
        "loop-fifo.ron",
        "loop-low-latency.ron",
    ] {
        from_ron_file::<skyloop_shared_types::config::LoopConfig>(&dir.join(name)).unwrap();
    }
    from_ron_file::<VehicleConfig>(&dir.join("vehicle-2s1.ron")).unwrap();
    from_ron_file::<skyloop_shared_types::config::SensorConfig>(&dir.join("sensors.ron")).unwrap();
    from_ron_file::<skyloop_shared_types::config::ObserverConfig>(&dir.join("observer.ron"))
        .unwrap();
    from_ron_file::<skyloop_shared_types::config::BudgetConfig>(&dir.join("budgets.ron")).unwrap();
}
