//! The limits of issue 12: values outside what the model and the hardware can mean are
//! refused with file:line:field (never clamped), the rules that span two files name the
//! file of the offending value and where the limit comes from, and long tokens are cut in
//! every message.

use skyloop_shared_types::config::cross::{
    check_observer_current, check_real_time_tick, check_safe_current, check_sensor_noise,
};
use skyloop_shared_types::config::{
    embedded, from_ron_file, from_ron_str, load_str, ConfigError, LoadableConfig, Loaded,
    LoopConfig, ObserverConfig, SensorConfig, VehicleConfig, DEFAULT_MAX_MISS_RATIO,
    DEFAULT_SETUP_TIMEOUT_S, MAX_RUN_CHARS,
};

/// `original` with the first `needle` replaced by `bad`, and the 1-based line of `bad`.
fn edit(original: &str, needle: &str, bad: &str) -> (String, usize) {
    assert!(original.contains(needle), "`{needle}` is not in the file");
    let source = original.replacen(needle, bad, 1);
    let line = source.lines().position(|l| l.contains(bad)).unwrap() + 1;
    (source, line)
}

/// `err` names `file`, `line` and `field`.
fn assert_names(err: &ConfigError, file: &str, line: usize, field: &str) {
    let text = err.to_string();
    assert!(
        text.starts_with(&format!("{file}:{line}:")),
        "file:line not named: {text}"
    );
    assert_eq!(err.line(), Some(line), "{text}");
    assert_eq!(err.field(), Some(field), "{text}");
    assert!(text.contains(&format!("`{field}`")), "{text}");
}

/// Loading `original` edited fails at the edit's line with `field`; the message says `says`.
fn assert_refused<T: LoadableConfig + std::fmt::Debug>(
    original: &str,
    needle: &str,
    bad: &str,
    field: &str,
    says: &str,
) {
    let (source, line) = edit(original, needle, bad);
    let err = from_ron_str::<T>(&source, "edited.ron").unwrap_err();
    assert_names(&err, "edited.ron", line, field);
    assert!(err.to_string().contains(says), "{err}");
}

/// `original` edited, loaded with its origin.
fn loaded<T: LoadableConfig>(original: &str, needle: &str, bad: &str, file: &str) -> Loaded<T> {
    load_str(&edit(original, needle, bad).0, file).expect("valid on its own")
}

fn embedded_vehicle() -> Loaded<VehicleConfig> {
    embedded::vehicle_loaded(None).unwrap()
}

// --- the loop file ---------------------------------------------------------------------

#[test]
fn miss_limit_ticks_outside_1_to_10000_is_refused() {
    for bad in ["0", "10001", "20000", "4294967295"] {
        assert_refused::<LoopConfig>(
            embedded::LOOP,
            "miss_limit_ticks: 20,",
            &format!("miss_limit_ticks: {bad},"),
            "miss_limit_ticks",
            "1..=10000",
        );
    }
    for good in ["1", "10000"] {
        let (source, _) = edit(
            embedded::LOOP,
            "miss_limit_ticks: 20,",
            &format!("miss_limit_ticks: {good},"),
        );
        from_ron_str::<LoopConfig>(&source, "edited.ron").unwrap();
    }
}

#[test]
fn loop_files_written_before_the_new_fields_still_load_with_their_defaults() {
    let old: String = embedded::LOOP
        .lines()
        .filter(|l| !l.contains("max_miss_ratio") && !l.contains("setup_timeout_s"))
        .collect::<Vec<_>>()
        .join("\n");
    let c = from_ron_str::<LoopConfig>(&old, "old-loop.ron").unwrap();
    assert_eq!(c.max_miss_ratio, DEFAULT_MAX_MISS_RATIO);
    let before_pacing: String = embedded::LOOP
        .lines()
        .filter(|l| !l.contains("poll_window_us") && !l.contains("poll_lead_us"))
        .collect::<Vec<_>>()
        .join("\n");
    let c = from_ron_str::<LoopConfig>(&before_pacing, "old-loop.ron").unwrap();
    assert_eq!((c.poll_window_us, c.poll_lead_us), (0, 0), "no polling");
    assert_eq!(c.setup_timeout_s, DEFAULT_SETUP_TIMEOUT_S);
    assert_eq!(
        (DEFAULT_MAX_MISS_RATIO, DEFAULT_SETUP_TIMEOUT_S),
        (0.01, 5.0)
    );
}

#[test]
fn the_shipped_loop_files_state_the_new_fields() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    for name in [
        "loop.ron",
        "loop-fifo.ron",
        "loop-one-core.ron",
        "loop-low-latency.ron",
    ] {
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        assert!(text.contains("max_miss_ratio: 0.01,"), "{name}");
        assert!(text.contains("setup_timeout_s: 5.0,"), "{name}");
        assert!(text.contains("poll_window_us: "), "{name}");
        assert!(text.contains("poll_lead_us: "), "{name}");
        from_ron_file::<LoopConfig>(&dir.join(name)).unwrap();
    }
}

#[test]
fn the_poll_window_is_bounded_and_the_lead_within_it() {
    let l = embedded::LOOP;
    for (needle, bad, field, says) in [
        (
            "poll_window_us: 0,",
            "poll_window_us: 501,",
            "poll_window_us",
            "[0, 500]",
        ),
        (
            "poll_lead_us: 0,",
            "poll_lead_us: 1,",
            "poll_lead_us",
            "poll_window_us = 0",
        ),
    ] {
        assert_refused::<LoopConfig>(l, needle, bad, field, says);
    }
    let (lead_above_window, _) = edit(l, "poll_window_us: 0,", "poll_window_us: 100,");
    assert_refused::<LoopConfig>(
        &lead_above_window,
        "poll_lead_us: 0,",
        "poll_lead_us: 101,",
        "poll_lead_us",
        "poll_window_us = 100",
    );
    let (ok, _) = edit(&lead_above_window, "poll_lead_us: 0,", "poll_lead_us: 100,");
    let c = from_ron_str::<LoopConfig>(&ok, "edited.ron").unwrap();
    assert_eq!((c.poll_window_us, c.poll_lead_us), (100, 100));
}

#[test]
fn max_miss_ratio_and_setup_timeout_are_bounded() {
    let l = embedded::LOOP;
    for (needle, bad, field) in [
        (
            "max_miss_ratio: 0.01,",
            "max_miss_ratio: 1.5,",
            "max_miss_ratio",
        ),
        (
            "max_miss_ratio: 0.01,",
            "max_miss_ratio: -0.01,",
            "max_miss_ratio",
        ),
        (
            "setup_timeout_s: 5.0,",
            "setup_timeout_s: 0.05,",
            "setup_timeout_s",
        ),
        (
            "setup_timeout_s: 5.0,",
            "setup_timeout_s: 601.0,",
            "setup_timeout_s",
        ),
        (
            "setup_timeout_s: 5.0,",
            "setup_timeout_s: NaN,",
            "setup_timeout_s",
        ),
    ] {
        assert_refused::<LoopConfig>(l, needle, bad, field, "");
    }
}

// --- loop vs vehicle -------------------------------------------------------------------

#[test]
fn safe_current_above_i_max_is_refused_not_clamped() {
    let vehicle = embedded_vehicle();
    for bad in ["50.0", "2.5", "-0.5"] {
        let needle = "safe_current_a: 1.0,";
        let replacement = format!("safe_current_a: {bad},");
        let (source, line) = edit(embedded::LOOP, needle, &replacement);
        match load_str::<LoopConfig>(&source, "loop.ron") {
            // Negative is refused on its own already.
            Err(err) => assert_names(&err, "loop.ron", line, "safe_current_a"),
            Ok(loop_config) => {
                let err = check_safe_current(&loop_config, &vehicle).unwrap_err();
                assert_names(&err, "loop.ron", line, "safe_current_a");
                let text = err.to_string();
                let i_max_line = vehicle.line_of("control.max_current_a").unwrap();
                assert!(text.contains("i_max"), "{text}");
                assert!(
                    text.contains(&format!("embedded:configs/vehicle-2s1.ron:{i_max_line}")),
                    "{text}"
                );
                assert!(text.contains("control.max_current_a"), "{text}");
            }
        }
    }
    let at_i_max = loaded::<LoopConfig>(
        embedded::LOOP,
        "safe_current_a: 1.0,",
        "safe_current_a: 2.0,",
        "loop.ron",
    );
    check_safe_current(&at_i_max, &vehicle).unwrap();
}

#[test]
fn the_limit_of_the_safe_current_is_the_vehicle_s_i_max() {
    let loop_config = embedded::loop_loaded(None).unwrap();
    check_safe_current(&loop_config, &embedded_vehicle()).unwrap();
    let vehicle = loaded::<VehicleConfig>(
        embedded::VEHICLE_2S1,
        "max_current_a: 2.0,",
        "max_current_a: 0.5,",
        "small-damper.ron",
    );
    let err = check_safe_current(&loop_config, &vehicle).unwrap_err();
    assert!(err.to_string().contains("small-damper.ron:"), "{err}");
    assert!(err.to_string().contains("[0, 0.5] A"), "{err}");
}

// --- the real-time tick ----------------------------------------------------------------

#[test]
fn a_tick_the_real_time_loop_cannot_hold_is_refused_there_only() {
    let fast = loaded::<VehicleConfig>(
        embedded::VEHICLE_2S1,
        "tick_period_s: 0.001,",
        "tick_period_s: 0.0002,",
        "fast.ron",
    );
    let line = fast.line_of("tick_period_s").unwrap();
    let err = check_real_time_tick(&fast).unwrap_err();
    assert_names(&err, "fast.ron", line, "tick_period_s");
    assert!(err.to_string().contains("[0.0005, 0.1] s"), "{err}");
    assert!(err.to_string().contains("three process"), "{err}");
    for good in ["0.0005", "0.001", "0.1"] {
        let v = loaded::<VehicleConfig>(
            embedded::VEHICLE_2S1,
            "tick_period_s: 0.001,",
            &format!("tick_period_s: {good},"),
            "v.ron",
        );
        check_real_time_tick(&v).unwrap();
    }
    // The offline simulator's own range is unchanged.
    assert_refused::<VehicleConfig>(
        embedded::VEHICLE_2S1,
        "tick_period_s: 0.001,",
        "tick_period_s: 0.000001,",
        "tick_period_s",
        "[0.00001, 0.1]",
    );
}

// --- sensors ---------------------------------------------------------------------------

#[test]
fn a_noise_wider_than_the_range_at_the_tick_is_not_a_sensor() {
    let s = embedded::SENSORS;
    let huge = loaded::<SensorConfig>(
        s,
        "noise_density_per_sqrt_hz: 1.5e-3,",
        "noise_density_per_sqrt_hz: 1e308,",
        "noisy.ron",
    );
    let line = huge
        .line_of("heave_acceleration_m_s2.noise_density_per_sqrt_hz")
        .unwrap();
    let err = check_sensor_noise(&huge, 0.001).unwrap_err();
    assert_names(
        &err,
        "noisy.ron",
        line,
        "heave_acceleration_m_s2.noise_density_per_sqrt_hz",
    );
    assert!(err.to_string().contains("range"), "{err}");
    // The deflection sensor spans 0.3 m: 5 mm/√Hz is σ = 0.11 m at 1 kHz, 1.1 m at
    // 100 kHz; the limit depends on the tick.
    let marginal = loaded::<SensorConfig>(
        s,
        "noise_density_per_sqrt_hz: 4.5e-6,",
        "noise_density_per_sqrt_hz: 5e-3,",
        "marginal.ron",
    );
    check_sensor_noise(&marginal, 0.001).unwrap();
    let err = check_sensor_noise(&marginal, 1e-5).unwrap_err();
    assert_eq!(
        err.field(),
        Some("deflection_m.noise_density_per_sqrt_hz"),
        "{err}"
    );
    check_sensor_noise(&embedded::sensors_loaded(None).unwrap(), 0.001).unwrap();
}

#[test]
fn a_bias_or_step_wider_than_the_range_is_refused() {
    let s = embedded::SENSORS;
    assert_refused::<SensorConfig>(
        s,
        "bias: 8.7e-4,",
        "bias: 100.0,",
        "pitch_rate_rad_s.bias",
        "wider than the channel's range",
    );
    assert_refused::<SensorConfig>(
        s,
        "lsb: 7.3e-5,",
        "lsb: 0.5,",
        "deflection_m.lsb",
        "wider than the channel's range",
    );
    assert_refused::<SensorConfig>(
        s,
        "range: (-392.0, 392.0),",
        "range: (-1e308, 1e308),",
        "heave_acceleration_m_s2.range",
        "finite width",
    );
}

// --- the observer ----------------------------------------------------------------------

#[test]
fn observer_noises_and_priors_have_physical_upper_bounds() {
    let o = embedded::OBSERVER;
    for (needle, bad, field) in [
        (
            "body_velocity_noise_m_s: 2.0e-4,",
            "body_velocity_noise_m_s: 1e308,",
            "body_velocity_noise_m_s",
        ),
        (
            "wheel_velocity_noise_m_s: 5.0e-3,",
            "wheel_velocity_noise_m_s: 2.0,",
            "wheel_velocity_noise_m_s",
        ),
        (
            "body_disturbance_sigma: (0.05, 0.01, 0.02),",
            "body_disturbance_sigma: (0.05, 1000.0, 0.02),",
            "body_disturbance_sigma.pitch",
        ),
        (
            "body_disturbance_correlation_time_s: 0.1,",
            "body_disturbance_correlation_time_s: 1e6,",
            "body_disturbance_correlation_time_s",
        ),
        (
            "acceleration_m_s2: 0.02,",
            "acceleration_m_s2: 5.0,",
            "imu_bias_sigma.acceleration_m_s2",
        ),
        (
            "rate_rad_s: 2.0e-3,",
            "rate_rad_s: 1.0,",
            "imu_bias_sigma.rate_rad_s",
        ),
        (
            "rate_drift_rad_s_per_sqrt_s: 1.0e-5,",
            "rate_drift_rad_s_per_sqrt_s: 1.0,",
            "imu_bias_sigma.rate_drift_rad_s_per_sqrt_s",
        ),
        (
            "position_m: 1.0e-3,",
            "position_m: 2.0,",
            "initial_sigma.position_m",
        ),
        (
            "velocity_m_s: 1.0e-2,",
            "velocity_m_s: 11.0,",
            "initial_sigma.velocity_m_s",
        ),
        ("road_m: 1.0e-3)", "road_m: 1.5)", "initial_sigma.road_m"),
        (
            "roughness_m3: 64e-6,",
            "roughness_m3: 0.3,",
            "road.roughness_m3",
        ),
        ("speed_m_s: 14.0,", "speed_m_s: 60.0,", "road.speed_m_s"),
        (
            "correlation_length_m: 30.0,",
            "correlation_length_m: 5000.0,",
            "road.correlation_length_m",
        ),
        (
            "max_cycles_per_m: 3.0,",
            "max_cycles_per_m: 20.0,",
            "road.max_cycles_per_m",
        ),
        (
            "fixed_gain_linearisation_velocity_m_s: 0.3,",
            "fixed_gain_linearisation_velocity_m_s: 20.0,",
            "fixed_gain_linearisation_velocity_m_s",
        ),
        (
            "fixed_gain_current_a: 1.0,",
            "fixed_gain_current_a: 1e9,",
            "fixed_gain_current_a",
        ),
        (
            "fixed_gain_max_iterations: 20000,",
            "fixed_gain_max_iterations: 2000000,",
            "fixed_gain_max_iterations",
        ),
    ] {
        assert_refused::<ObserverConfig>(o, needle, bad, field, "");
    }
    // At the bound itself: class H, 50 m/s.
    let (source, _) = edit(o, "roughness_m3: 64e-6,", "roughness_m3: 0.262144,");
    let (source, _) = edit(&source, "speed_m_s: 14.0,", "speed_m_s: 50.0,");
    from_ron_str::<ObserverConfig>(&source, "edited.ron").unwrap();
}

#[test]
fn the_fixed_gain_is_linearised_at_a_current_the_dampers_have() {
    let observer = loaded::<ObserverConfig>(
        embedded::OBSERVER,
        "fixed_gain_current_a: 1.0,",
        "fixed_gain_current_a: 3.0,",
        "observer.ron",
    );
    let line = observer.line_of("fixed_gain_current_a").unwrap();
    let err = check_observer_current(&observer, &embedded_vehicle()).unwrap_err();
    assert_names(&err, "observer.ron", line, "fixed_gain_current_a");
    assert!(err.to_string().contains("damper.current_range_a"), "{err}");
    check_observer_current(
        &embedded::observer_loaded(None).unwrap(),
        &embedded_vehicle(),
    )
    .unwrap();
}

// --- long tokens -----------------------------------------------------------------------

/// Every run of non-whitespace characters in `text` is at most 80 characters.
fn assert_runs_are_cut(text: &str) {
    for run in text.split_whitespace() {
        assert!(
            run.chars().count() <= MAX_RUN_CHARS,
            "a run of {} characters: {}…",
            run.chars().count(),
            run.chars().take(100).collect::<String>()
        );
    }
}

#[test]
fn a_50_mb_single_token_file_gives_a_short_error() {
    let dir = std::env::temp_dir().join(format!("skyloop-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("token.ron");
    std::fs::write(&path, "A".repeat(50 * 1024 * 1024)).unwrap();
    let err = from_ron_file::<VehicleConfig>(&path).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
    let text = err.to_string();
    assert!(text.len() <= 300, "{} bytes: {text}", text.len());
    assert!(text.starts_with(&path.display().to_string()), "{text}");
    assert!(
        text.contains("…(5242880"),
        "the cut run says its size: {text}"
    );
    assert_runs_are_cut(&text);
}

#[test]
fn echoed_identifiers_strings_names_and_files_are_cut() {
    let long = "x".repeat(10_000);
    // An unknown field: ron echoes its name, the field is named too.
    let (source, _) = edit(
        embedded::VEHICLE_2S1,
        "gravity_m_s2: 9.81,",
        &format!("{long}: 1.0,"),
    );
    let err = from_ron_str::<VehicleConfig>(&source, "v.ron").unwrap_err();
    assert_runs_are_cut(&err.to_string());
    assert!(err.field().unwrap().len() < 100, "{err}");
    // A string value that a rule quotes.
    let (source, line) = edit(
        embedded::LOOP,
        "instance: \"skyloop\",",
        &format!("instance: \"{long}\","),
    );
    let err = from_ron_str::<LoopConfig>(&source, "loop.ron").unwrap_err();
    assert_names(&err, "loop.ron", line, "instance");
    assert!(err.to_string().len() <= 300, "{err}");
    assert_runs_are_cut(&err.to_string());
    // An unknown scenario name.
    let err = embedded::scenario(&long).unwrap_err();
    assert!(err.to_string().len() <= 300, "{err}");
    assert_runs_are_cut(&err.to_string());
    // A file name.
    let err = from_ron_str::<VehicleConfig>("oops", &format!("/{long}.ron")).unwrap_err();
    assert!(err.to_string().len() <= 300, "{err}");
}

// --- Loaded ----------------------------------------------------------------------------

#[test]
fn a_loaded_configuration_names_its_origin_and_lines() {
    let vehicle = embedded_vehicle();
    assert_eq!(vehicle.origin(), "embedded:configs/vehicle-2s1.ron");
    assert_eq!(vehicle.source(), embedded::VEHICLE_2S1);
    assert_eq!(vehicle.body.sprung_mass_kg, 13600.0);
    let line = embedded::VEHICLE_2S1
        .lines()
        .position(|l| l.contains("sprung_mass_kg"))
        .unwrap()
        + 1;
    assert_eq!(vehicle.line_of("body.sprung_mass_kg"), Some(line));
    let err = vehicle.invalid("body.sprung_mass_kg", "too heavy");
    assert_names(
        &err,
        "embedded:configs/vehicle-2s1.ron",
        line,
        "body.sprung_mass_kg",
    );
    assert_eq!(vehicle.clone().into_inner(), embedded::vehicle());
    // The thin wrappers load the same values.
    assert_eq!(embedded::vehicle_or_file(None).unwrap(), vehicle.value);
    assert_eq!(
        embedded::loop_or_file(None).unwrap(),
        embedded::loop_loaded(None).unwrap().value
    );
    let bump = embedded::scenario_loaded("bump").unwrap();
    assert_eq!(bump.origin(), "embedded:configs/scenarios/bump.ron");
    for loaded in [
        embedded::sensors_loaded(None).map(|l| l.origin().to_string()),
        embedded::observer_loaded(None).map(|l| l.origin().to_string()),
        embedded::controller_loaded(None).map(|l| l.origin().to_string()),
        embedded::budgets_loaded(None).map(|l| l.origin().to_string()),
    ] {
        assert!(loaded.unwrap().starts_with("embedded:configs/"));
    }
}

#[test]
fn every_file_in_configs_loads_as_its_kind() {
    use skyloop_shared_types::config::{BudgetConfig, ControllerConfig, ScenarioConfig};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut loaded = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let result = match name.as_str() {
            "vehicle-2s1.ron" => from_ron_file::<VehicleConfig>(&path).map(drop),
            "sensors.ron" => from_ron_file::<SensorConfig>(&path).map(drop),
            "observer.ron" => from_ron_file::<ObserverConfig>(&path).map(drop),
            "controller.ron" => from_ron_file::<ControllerConfig>(&path).map(drop),
            "budgets.ron" => from_ron_file::<BudgetConfig>(&path).map(drop),
            n if n.starts_with("loop") => from_ron_file::<LoopConfig>(&path).map(drop),
            // CampaignSpec is skyloop-campaign's; its tests load these files.
            n if n.starts_with("campaign") => continue,
            other => panic!("configs/{other}: name its kind in this test"),
        };
        result.unwrap_or_else(|e| panic!("{e}"));
        loaded += 1;
    }
    for entry in std::fs::read_dir(dir.join("scenarios")).unwrap() {
        from_ron_file::<ScenarioConfig>(&entry.unwrap().path()).unwrap();
        loaded += 1;
    }
    // The vehicle variants of the campaigns.
    for entry in std::fs::read_dir(dir.join("vehicles")).unwrap() {
        let path = entry.unwrap().path();
        from_ron_file::<VehicleConfig>(&path).unwrap_or_else(|e| panic!("{e}"));
        loaded += 1;
    }
    assert_eq!(loaded, 9 + embedded::SCENARIOS.len() + 3);
}
