//! The `skyloop` binary as a user runs it: outputs, digests, exit codes and error messages.

use crate::common;

use common::{skyloop, stderr, stdout};

use std::path::{Path, PathBuf};
use std::process::Output;

/// A fresh temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("skyloop-cli-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn digest_of(o: &Output) -> String {
    let text = stdout(o);
    let line = text
        .lines()
        .find(|l| l.starts_with("digest "))
        .expect("a digest line");
    line["digest ".len()..].to_string()
}

#[test]
fn sim_digest_is_stable_and_sixty_four_hex_digits() {
    let a = skyloop(&[
        "sim",
        "--scenario",
        "bump",
        "--law",
        "skyhook-nonlinear",
        "--digest",
    ]);
    let b = skyloop(&[
        "sim",
        "--scenario",
        "bump",
        "--law",
        "skyhook-nonlinear",
        "--digest",
    ]);
    assert!(a.status.success(), "{}", stderr(&a));
    let (da, db) = (digest_of(&a), digest_of(&b));
    assert_eq!(da, db);
    assert_eq!(da.len(), 64);
    assert!(da.chars().all(|c| c.is_ascii_hexdigit()));
    let c = skyloop(&["sim", "--scenario", "bump", "--law", "passive", "--digest"]);
    assert_ne!(digest_of(&c), da);
}

#[test]
fn sim_writes_csv_json_and_svg() {
    let dir = TempDir::new("sim");
    let out = dir.path().join("run");
    let o = skyloop(&[
        "sim",
        "--scenario",
        "step-heave",
        "--law",
        "skyhook-linear",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "tick");
    assert!(header.contains(&"heave_acc_m_s2") && header.contains(&"applied_current_left-7_a"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 5000);
    assert!(rows.iter().all(|r| r.split(',').count() == header.len()));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["law"], "skyhook-linear");
    assert_eq!(summary["ticks"], 5000);
    assert!(summary["metrics"]["heave_acc_rms_m_s2"].as_f64().unwrap() > 0.0);
    let svg = std::fs::read_to_string(out.join("plot.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("skyhook-linear"));
    // No temporary files are left behind.
    assert!(std::fs::read_dir(&out).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".tmp")));
}

#[test]
fn bump_summary_reports_the_papers_exposure_time() {
    let dir = TempDir::new("bump");
    let o = skyloop(&[
        "sim",
        "--scenario",
        "bump",
        "--speed",
        "13",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["speed_m_s"], 13.0);
    assert!((summary["exposure_time_s"].as_f64().unwrap() - 0.46).abs() < 0.005);
    assert!((summary["wheel_exposure_time_s"].as_f64().unwrap() - 0.0765).abs() < 0.0005);
}

#[test]
fn bad_config_file_exits_1_naming_file_line_and_field() {
    let dir = TempDir::new("badcfg");
    let shown = skyloop(&["show-config"]);
    assert!(shown.status.success());
    let text = stdout(&shown).replace("half_track_right_m: 1.225", "half_track_right_m: 0.0");
    let line = text
        .lines()
        .position(|l| l.contains("half_track_right_m: 0.0"))
        .unwrap()
        + 1;
    let path = dir.path().join("vehicle.ron");
    std::fs::write(&path, text).unwrap();
    let o = skyloop(&[
        "sim",
        "--config",
        path.to_str().unwrap(),
        "--scenario",
        "bump",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains(&format!("{}:{line}:", path.display())),
        "{err}"
    );
    assert!(err.contains("geometry.half_track_right_m"), "{err}");
}

#[test]
fn estimate_writes_scores_time_series_and_plot() {
    let dir = TempDir::new("estimate");
    let out = dir.path().join("ekf");
    let o = skyloop(&[
        "estimate",
        "--scenario",
        "bump",
        "--duration",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("fed by ekf"), "{}", stdout(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("estimate.json")).unwrap()).unwrap();
    assert_eq!(json["observer"], "ekf");
    let a = &json["accuracy"];
    assert_eq!(a["ticks"], 2000);
    assert_eq!(a["nis"]["mean_dof"], 17.0);
    for key in ["heave_rate_m_s", "pitch_rate_rad_s", "roll_rate_rad_s"] {
        let e = a["rmse"][key].as_f64().unwrap();
        assert!(e > 0.0 && e < 0.01, "{key}: {e}");
    }
    assert_eq!(
        a["rmse"]["damper_velocity_m_s"].as_array().unwrap().len(),
        4
    );
    assert!(json["metrics"]["heave_acc_rms_m_s2"].as_f64().unwrap() > 0.0);
    let csv = std::fs::read_to_string(out.join("estimate.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2001);
    assert!(csv.starts_with("time_s,heave_rate_m_s,est_heave_rate_m_s"));
    assert!(std::fs::read_to_string(out.join("estimate.svg"))
        .unwrap()
        .contains("<svg"));

    // The truth observer has no error and no NIS.
    let truth = dir.path().join("truth");
    let o = skyloop(&[
        "estimate",
        "--scenario",
        "bump",
        "--duration",
        "1",
        "--observer",
        "truth",
        "--out",
        truth.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(truth.join("estimate.json")).unwrap())
            .unwrap();
    assert_eq!(json["accuracy"]["rmse"]["heave_rate_m_s"], 0.0);
    assert_eq!(json["accuracy"]["nis"]["ticks"], 0);
}

#[test]
fn unknown_observer_is_a_usage_error_and_a_bad_observer_file_names_its_field() {
    let o = skyloop(&["estimate", "--observer", "kalman"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("ekf, fixed or truth"), "{}", stderr(&o));

    let dir = TempDir::new("badobserver");
    let shown = skyloop(&["show-config", "observer"]);
    assert!(shown.status.success());
    let text = stdout(&shown).replace("frozen_after_samples: 25", "frozen_after_samples: 0");
    let line = text
        .lines()
        .position(|l| l.contains("frozen_after_samples: 0"))
        .unwrap()
        + 1;
    let path = dir.path().join("observer.ron");
    std::fs::write(&path, text).unwrap();
    for command in ["estimate", "sim", "run"] {
        let o = skyloop(&[
            command,
            "--observer-config",
            path.to_str().unwrap(),
            "--duration",
            "0.1",
            "--out",
            dir.path().join(command).to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{command}");
        let err = stderr(&o);
        assert!(
            err.contains(&format!("{}:{line}:", path.display())),
            "{command}: {err}"
        );
        assert!(err.contains("frozen_after_samples"), "{command}: {err}");
    }
}

#[test]
fn unknown_law_is_a_usage_error_listing_the_laws() {
    let o = skyloop(&["sim", "--law", "groundhook"]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("passive") && err.contains("skyhook-nonlinear"),
        "{err}"
    );
}

/// `skyloop fmu export`: an FMU of the vehicle that is given (`--config` is baked into
/// its resources), a law FMU, and the refusals: a version that does not exist and an
/// unknown law are usage errors (2), a directory that does not exist a failure naming the
/// file (1). A law file that is not a law (the plant FMU as a law) is refused in `sim`
/// with the variable that does not fit.
#[test]
fn fmu_export_writes_the_vehicle_given_and_refuses_bad_arguments() {
    let dir = TempDir::new("fmu-export");
    std::fs::set_permissions(
        dir.path(),
        std::os::unix::fs::PermissionsExt::from_mode(0o755),
    )
    .unwrap();
    let vehicle = dir.path().join("heavy.ron");
    let heavier = skyloop_shared_types::config::embedded::VEHICLE_2S1
        .replace("sprung_mass_kg: 13600.0", "sprung_mass_kg: 14600.0");
    assert_ne!(heavier, skyloop_shared_types::config::embedded::VEHICLE_2S1);
    std::fs::write(&vehicle, heavier).unwrap();
    let plant = dir.path().join("2S1.fmu");
    let plant_arg = plant.display().to_string();
    let o = skyloop(&[
        "fmu",
        "export",
        "--config",
        &vehicle.display().to_string(),
        "--out",
        &plant_arg,
        "--fmi",
        "3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("FMI 3.0 co-simulation"),
        "{}",
        stdout(&o)
    );
    let listing = std::process::Command::new("unzip")
        .args(["-p", &plant_arg, "resources/skyloop-fmu.ron"])
        .output();
    match listing.ok().filter(|l| l.status.success()) {
        Some(l) => assert!(
            String::from_utf8_lossy(&l.stdout).contains("14600"),
            "the vehicle is baked in"
        ),
        None => eprintln!("SKIPPED: no `unzip` to read the FMU's resources"),
    }
    let law = dir.path().join("law.fmu");
    let o = skyloop(&[
        "fmu",
        "export",
        "--law",
        "passive",
        "--out",
        &law.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("35 inputs, 0 parameters, 4 outputs"),
        "{}",
        stdout(&o)
    );

    let o = skyloop(&["fmu", "export", "--fmi", "4", "--out", &plant_arg]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = skyloop(&["fmu", "export", "--law", "groundhook", "--out", &plant_arg]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let nowhere = dir.path().join("no/such/dir/x.fmu");
    let o = skyloop(&["fmu", "export", "--out", &nowhere.display().to_string()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains(&nowhere.display().to_string()) && stderr(&o).lines().count() == 1,
        "{}",
        stderr(&o)
    );
    let o = skyloop(&["sim", "--duration", "0.1", "--law", &plant_arg]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("causality"), "{}", stderr(&o));
}

/// A law file or a built-in law's plugin in process, with its parameter file: the
/// plugin of `passive` at 0.5 A commands 0.5 A; a parameter it does not know is refused
/// naming the file, line and field.
#[test]
fn sim_runs_a_law_with_its_parameter_file() {
    let dir = TempDir::new("law-params");
    let params = dir.path().join("half.ron");
    std::fs::write(&params, "(current_a: 0.5)\n").unwrap();
    let o = skyloop(&[
        "sim",
        "--scenario",
        "flat",
        "--duration",
        "0.2",
        "--law",
        "passive",
        "--law-params",
        &params.display().to_string(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let mean = summary["metrics"]["current_mean_a"].as_f64().unwrap();
    // Every tick but the first (the initial 0 A) at 0.5 A.
    assert!((mean - 0.5 * 199.0 / 200.0).abs() < 1e-12, "{summary}");
    std::fs::write(&params, "(current: 0.5)\n").unwrap();
    let o = skyloop(&[
        "sim",
        "--duration",
        "0.2",
        "--law",
        "passive",
        "--law-params",
        &params.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("half.ron:1:") && stderr(&o).contains("current_a"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn options_that_do_not_fit_the_scenario_are_refused() {
    // Usage errors (exit 2), as clap's own; a missing scenario file is a failed run (1).
    let o = skyloop(&["sim", "--scenario", "step-roll", "--speed", "12"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no vehicle speed"), "{}", stderr(&o));
    let o = skyloop(&["sim", "--scenario", "bump", "--frequency", "3"]);
    assert_eq!(o.status.code(), Some(2));
    let o = skyloop(&["sim", "--scenario", "bump", "--duration=-1"]);
    assert_eq!(o.status.code(), Some(2));
    let o = skyloop(&["sim", "--scenario", "no-such-file.ron"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("not a built-in scenario"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn scenario_file_by_path_runs() {
    let dir = TempDir::new("scen");
    let shown = skyloop(&["show-config", "iso8608"]);
    let path = dir.path().join("rough.ron");
    std::fs::write(
        &path,
        stdout(&shown)
            .replace("class: C", "class: D")
            .replace("duration_s: 20.0", "duration_s: 2.0"),
    )
    .unwrap();
    let o = skyloop(&[
        "sim",
        "--scenario",
        path.to_str().unwrap(),
        "--seed",
        "7",
        "--digest",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("2000 ticks"), "{}", stdout(&o));
}

#[test]
fn paper_reproduces_the_experiments_with_the_required_json() {
    let dir = TempDir::new("paper");
    let o = skyloop(&["paper", "--out", dir.path().to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let paper: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("paper.json")).unwrap())
            .unwrap();
    let modes = paper["modes_hz"].as_array().unwrap();
    assert_eq!(modes.len(), 17);
    let bump = paper["bump"].as_array().unwrap();
    assert_eq!(bump.len(), 15, "5 speeds × 3 laws");
    for row in bump {
        for key in [
            "speed_m_s",
            "law",
            "heave_acc_rms_m_s2",
            "heave_acc_max_m_s2",
            "pitch_acc_rms_rad_s2",
            "pitch_acc_max_rad_s2",
            "roll_acc_rms_rad_s2",
            "roll_acc_max_rad_s2",
            "exposure_time_s",
        ] {
            assert!(!row[key].is_null(), "bump row lacks {key}: {row}");
        }
    }
    let curves = paper["transmissibility"].as_array().unwrap();
    assert_eq!(curves.len(), 5 * 3 * 3, "cases × laws × outputs");
    for c in curves {
        let f = c["freq_hz"].as_array().unwrap();
        assert!(f.len() >= 60);
        assert_eq!(c["db"].as_array().unwrap().len(), f.len());
        assert!(
            (f[0].as_f64().unwrap() - 0.25).abs() < 1e-9
                && (f[f.len() - 1].as_f64().unwrap() - 15.0).abs() < 1e-9
        );
        assert!(["z", "pitch", "roll"].contains(&c["output"].as_str().unwrap()));
    }
    let tables = std::fs::read_to_string(dir.path().join("tables.md")).unwrap();
    assert!(tables.contains("Table 2") && tables.contains("Table 3") && tables.contains("Table 4"));
    for fig in [
        "fig08-step-heave.svg",
        "fig11-front-axle.svg",
        "fig15-front-rear-quarter.svg",
        "bump-12m_s.svg",
    ] {
        assert!(
            std::fs::read_to_string(dir.path().join(fig))
                .unwrap()
                .starts_with("<svg"),
            "{fig}"
        );
    }
}

#[test]
fn bench_prints_numbers_and_refuses_bad_input() {
    let o = skyloop(&["bench", "sim", "--seconds", "1", "--repeats", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("sim s / wall s") && stdout(&o).contains("iso8608"));
    let o = skyloop(&["bench", "sim", "--seconds", "0"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_bad_controller_configuration_is_refused_before_the_loop_starts() {
    let dir = TempDir::new("badcontroller");
    let shown = skyloop(&["show-config", "controller"]);
    assert!(shown.status.success());
    let text = stdout(&shown).replace("step_budget_overruns: 3", "step_budget_overruns: 40");
    let line = text
        .lines()
        .position(|l| l.contains("step_budget_overruns: 40"))
        .unwrap()
        + 1;
    let path = dir.path().join("controller.ron");
    std::fs::write(&path, text).unwrap();
    let o = skyloop(&[
        "run",
        "--controller-config",
        path.to_str().unwrap(),
        "--instance",
        &format!("badctl{}", std::process::id()),
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(&format!(
            "controller.ron:{line}: field `step_budget_overruns`"
        )),
        "{e}"
    );
    assert!(!dir.path().join("run.json").exists(), "nothing ran");
}
