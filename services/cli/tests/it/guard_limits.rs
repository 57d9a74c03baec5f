//! The configuration limits of issue 12 through the real `skyloop` binary: a bad vehicle,
//! scenario, sensor or observer file given to `sim` or `estimate` (each made by editing
//! what `show-config` prints) exits 1 with file:line:field on stderr; a 50 MB token gives
//! a short error; `skyloop run` refuses a bad miss limit before any process starts.

use crate::common;

use common::{skyloop, stderr, stdout, Instance};
use std::path::{Path, PathBuf};
use std::process::Output;

/// What `skyloop show-config name` prints, with the first `needle` replaced by `bad`,
/// written to `dir/file`; the path and the line of `bad`.
fn edited(dir: &Path, name: &str, needle: &str, bad: &str, file: &str) -> (PathBuf, usize) {
    let shown = skyloop(&["show-config", name]);
    assert!(shown.status.success(), "{}", stderr(&shown));
    let text = stdout(&shown);
    assert!(text.contains(needle), "`{needle}` is not in {name}");
    let text = text.replacen(needle, bad, 1);
    let line = text.lines().position(|l| l.contains(bad)).unwrap() + 1;
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    (path, line)
}

/// Exit status 1 and stderr naming `path:line:` and `field`; returns stderr.
fn assert_refused(o: &Output, path: &Path, line: usize, field: &str) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!("{}:{line}:", path.display())),
        "file:line not named: {err}"
    );
    assert!(
        err.contains(&format!("`{field}`")),
        "field not named: {err}"
    );
    err
}

fn arg(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn sim_refuses_a_road_deeper_than_the_wheels_can_follow() {
    let t = Instance::new("deep-road");
    let (path, line) = edited(
        &t.dir,
        "step-heave",
        "amplitude_m: 0.1,",
        "amplitude_m: -0.2,",
        "deep.ron",
    );
    let o = skyloop(&["sim", "--scenario", arg(&path)]);
    let err = assert_refused(&o, &path, line, "road.amplitude_m");
    assert!(err.contains("0.1381 m"), "the limit is not said: {err}");
    // Rising by as much is fine.
    let (up, _) = edited(
        &t.dir,
        "step-heave",
        "amplitude_m: 0.1,",
        "amplitude_m: 0.2,",
        "up.ron",
    );
    let o = skyloop(&["sim", "--scenario", arg(&up), "--duration", "0.2"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn estimate_refuses_sensors_noisier_than_their_range() {
    let t = Instance::new("noisy-sensors");
    let (path, line) = edited(
        &t.dir,
        "sensors",
        "noise_density_per_sqrt_hz: 1.5e-3,",
        "noise_density_per_sqrt_hz: 1e308,",
        "noisy.ron",
    );
    let o = skyloop(&["estimate", "--scenario", "bump", "--sensors", arg(&path)]);
    let err = assert_refused(
        &o,
        &path,
        line,
        "heave_acceleration_m_s2.noise_density_per_sqrt_hz",
    );
    assert!(err.contains("range"), "{err}");
    let o = skyloop(&["sim", "--scenario", "bump", "--sensors", arg(&path)]);
    assert_refused(
        &o,
        &path,
        line,
        "heave_acceleration_m_s2.noise_density_per_sqrt_hz",
    );
}

#[test]
fn estimate_refuses_an_observer_beyond_physical_bounds() {
    let t = Instance::new("bad-observer");
    let (path, line) = edited(
        &t.dir,
        "observer",
        "body_velocity_noise_m_s: 2.0e-4,",
        "body_velocity_noise_m_s: 5.0,",
        "observer.ron",
    );
    let o = skyloop(&[
        "estimate",
        "--scenario",
        "bump",
        "--observer-config",
        arg(&path),
    ]);
    assert_refused(&o, &path, line, "body_velocity_noise_m_s");
}

/// `skyloop --config FILE sim --scenario flat` with the embedded vehicle's `needle`
/// replaced by `bad`: refused at that line with `field`; returns stderr.
fn refused_vehicle(test: &str, needle: &str, bad: &str, field: &str) -> String {
    let t = Instance::new(test);
    let (path, line) = edited(&t.dir, "vehicle", needle, bad, "vehicle.ron");
    let o = skyloop(&["--config", arg(&path), "sim", "--scenario", "flat"]);
    assert_refused(&o, &path, line, field)
}

#[test]
fn sim_refuses_a_vehicle_too_heavy_for_its_springs() {
    let err = refused_vehicle(
        "heavy-vehicle",
        "sprung_mass_kg: 13600.0,",
        "sprung_mass_kg: 136000.0,",
        "body.sprung_mass_kg",
    );
    assert!(err.contains("`body.sprung_mass_kg` = 136000"), "{err}");
    assert!(err.contains("(0, 0.3] m"), "the limit is not said: {err}");
}

#[test]
fn sim_refuses_a_vehicle_with_no_static_equilibrium() {
    let err = refused_vehicle(
        "no-equilibrium",
        "sprung_mass_kg: 13600.0,",
        "sprung_mass_kg: 1e308,",
        "body.sprung_mass_kg",
    );
    assert!(err.contains("no static equilibrium"), "{err}");
    assert!(err.contains("`spring.p3_n_m` = 74200"), "{err}");
}

#[test]
fn a_vehicle_value_out_of_range_names_its_line() {
    refused_vehicle(
        "bad-tick",
        "tick_period_s: 0.001,",
        "tick_period_s: 1e-7,",
        "tick_period_s",
    );
}

#[test]
fn a_50_mb_single_token_gives_a_short_error() {
    let t = Instance::new("huge-token");
    let path = t.dir.join("token.ron");
    std::fs::write(&path, "x".repeat(50 * 1024 * 1024)).unwrap();
    let o = skyloop(&["--config", arg(&path), "sim", "--scenario", "flat"]);
    let err = stderr(&o);
    let head: String = err.chars().take(400).collect();
    assert_eq!(o.status.code(), Some(1), "{head}");
    assert!(err.len() <= 300, "{} bytes: {head}", err.len());
    assert!(err.contains(&format!("{}:1:", path.display())), "{err}");
    // A long scenario name is cut too.
    let name = "s".repeat(20_000);
    let o = skyloop(&["sim", "--scenario", &name]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).len() <= 300, "{}", stderr(&o).len());
}

#[test]
fn run_refuses_a_miss_limit_before_any_process_starts() {
    for (bad, test) in [("0", "miss-limit-zero"), ("20000", "miss-limit-huge")] {
        let t = Instance::new(test);
        let (path, line) = edited(
            &t.dir,
            "loop",
            "miss_limit_ticks: 20,",
            &format!("miss_limit_ticks: {bad},"),
            "loop.ron",
        );
        let out = t.dir.join("out");
        let o = skyloop(&[
            "run",
            "--loop-config",
            arg(&path),
            "--instance",
            &t.name,
            "--out",
            arg(&out),
            "--duration",
            "1",
        ]);
        let err = assert_refused(&o, &path, line, "miss_limit_ticks");
        assert!(err.contains("1..=10000"), "{err}");
        let left: Vec<String> = std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(&t.name))
            .collect();
        assert!(left.is_empty(), "files of the instance: {left:?}");
        assert!(!out.join("plant.json").exists() && !out.join("run.json").exists());
    }
}

/// `skyloop run` with a file edited from `show-config name`; refused before any process
/// starts, naming the file, line and field; returns stderr.
fn run_refused(test: &str, name: &str, needle: &str, bad: &str, flag: &str, field: &str) -> String {
    let t = Instance::new(test);
    let (path, line) = edited(&t.dir, name, needle, bad, &format!("{name}.ron"));
    let o = t.run(&[flag, arg(&path), "--duration", "1"]);
    let err = assert_refused(&o, &path, line, field);
    assert!(
        skyloop_runtime::ports::instance_files(&t.name).is_empty(),
        "a process of {test} started"
    );
    assert!(!t.dir.join("run.json").exists());
    err
}

#[test]
fn run_refuses_a_safe_current_beyond_the_dampers_i_max_instead_of_clamping_it() {
    let err = run_refused(
        "safe50",
        "loop",
        "safe_current_a: 1.0,",
        "safe_current_a: 50.0,",
        "--loop-config",
        "safe_current_a",
    );
    assert!(
        err.contains("50 A is outside [0, i_max] = [0, 2] A"),
        "{err}"
    );
    assert!(err.contains("control.max_current_a"), "{err}");
}

#[test]
fn run_refuses_a_tick_the_real_time_loop_cannot_hold_and_lockstep_takes_it() {
    let err = run_refused(
        "fasttick",
        "vehicle",
        "tick_period_s: 0.001,",
        "tick_period_s: 0.0001,",
        "--config",
        "tick_period_s",
    );
    assert!(err.contains("0.5 ms") || err.contains("0.0005"), "{err}");
    // The same vehicle in lockstep: no wall-clock deadline, so the loop accepts it.
    let t = Instance::new("fasttick-lockstep");
    let (path, _) = edited(
        &t.dir,
        "vehicle",
        "tick_period_s: 0.001,",
        "tick_period_s: 0.0001,",
        "vehicle.ron",
    );
    let o = skyloop(&[
        "--config",
        arg(&path),
        "run",
        "--lockstep",
        "--duration",
        "0.05",
        "--instance",
        &t.name,
        "--out",
        &t.out(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(t.run_json()["ticks"], 500);
}

#[test]
fn run_honours_the_controller_configurations_law_unless_law_is_given() {
    let t = Instance::new("ctllaw");
    let (path, _) = edited(
        &t.dir,
        "controller",
        "law: \"skyhook-nonlinear\",",
        "law: \"passive\",",
        "controller.ron",
    );
    let o = t.run(&["--lockstep", "--controller-config", arg(&path)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = t.run_json();
    assert_eq!(run["law"], "passive");
    let sim = skyloop(&["sim", "--law", "passive", "--digest"]);
    let digest = stdout(&sim)
        .lines()
        .find_map(|l| l.strip_prefix("digest ").map(str::to_string))
        .unwrap();
    assert_eq!(run["trajectory_digest"].as_str().unwrap(), digest);
    // --law wins over the configuration.
    let o = t.run(&[
        "--lockstep",
        "--controller-config",
        arg(&path),
        "--law",
        "skyhook-linear",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(t.run_json()["law"], "skyhook-linear");
}
