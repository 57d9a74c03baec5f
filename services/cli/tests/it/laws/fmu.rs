//! FMU laws in the real three-process loop (issue 22): the built-in `skyhook-nonlinear`
//! exported as an FMU by `skyloop fmu export` (FMI 2.0 and 3.0) runs as the law of a
//! lockstep loop and gives the native plugin's digest; hot swaps native → FMU → native
//! during a real-time run change nothing in the trajectory (the run replays in process,
//! with its misses, to its own digest under the native law); and a law FMU that no skyloop
//! code produced — C against the official FMI headers, zipped by Python — is swapped in,
//! refused with the reason when it misbehaves in its shadow run, and taken out within the
//! tick, the warm previous law computing that very tick, when its DoStep fails.

use crate::common::laws::{last_tick, status, swap, wait_status, LawLoop};
use crate::common::{skyloop, stderr, stdout, Instance, Running};
use serde_json::Value;
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::CommandStatus;
use skyloop_test_support::fmu_fixture::{self, FmiVersion, Interface, Variant};
use std::path::{Path, PathBuf};

/// `skyloop fmu export` of the built-in `law` into `dir` for FMI `fmi`.
fn export_law(dir: &Path, law: &str, fmi: u8) -> PathBuf {
    let out = dir.join(format!("{law}-fmi{fmi}.fmu"));
    let o = skyloop(&[
        "fmu",
        "export",
        "--law",
        law,
        "--fmi",
        &fmi.to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "fmu export: {}", stderr(&o));
    out
}

/// The digest `skyloop sim` prints for `args`.
fn sim_digest(args: &[&str]) -> String {
    let mut all = vec!["sim", "--digest"];
    all.extend_from_slice(args);
    let o = skyloop(&all);
    assert!(o.status.success(), "sim {args:?}: {}", stderr(&o));
    stdout(&o)
        .lines()
        .find_map(|l| l.strip_prefix("digest "))
        .unwrap_or_else(|| panic!("no digest in {}", stdout(&o)))
        .to_string()
}

#[test]
fn an_exported_law_fmu_in_the_lockstep_loop_gives_the_native_plugins_digest() {
    let inst = Instance::new("fmulock");
    let native = sim_digest(&[
        "--scenario",
        "bump",
        "--duration",
        "2",
        "--law",
        "skyhook-nonlinear",
    ]);
    for fmi in [2u8, 3] {
        let fmu = export_law(&inst.dir, "skyhook-nonlinear", fmi);
        let fmu_arg = fmu.display().to_string();
        // In process, the FMU is the law's bits.
        assert_eq!(
            sim_digest(&["--scenario", "bump", "--duration", "2", "--law", &fmu_arg]),
            native,
            "FMI {fmi} in process"
        );
        // In the three processes, in lockstep.
        let o = inst.run(&[
            "--lockstep",
            "--scenario",
            "bump",
            "--duration",
            "2",
            "--law",
            &fmu_arg,
        ]);
        assert!(o.status.success(), "FMI {fmi}: {}", stderr(&o));
        let run = inst.run_json();
        assert_eq!(
            run["trajectory_digest"],
            native.as_str(),
            "FMI {fmi}: {run}"
        );
        assert_eq!(run["misses"], 0);
        assert_eq!(
            run["final_law"], "skyloop skyhook-nonlinear control law",
            "{run}"
        );
    }
}

#[test]
fn native_fmu_native_hot_swaps_in_a_real_time_run_change_no_command() {
    let inst = Instance::new("fmuswap");
    let fmu = export_law(&inst.dir, "skyhook-nonlinear", 3);
    // The slew limit off: a hand-over of identical currents must then leave every command
    // as the native law computes it, which the in-process replay below checks bit for bit.
    let config = embedded::CONTROLLER.replace(
        "slew_limit_a_per_tick: 0.05",
        "slew_limit_a_per_tick: 100.0",
    );
    let config_file = inst.dir.join("controller.ron");
    std::fs::write(&config_file, config).unwrap();
    let out = inst.dir.join("run");
    let mut run = Running::spawn_skyloop(&[
        "run",
        "--instance",
        &inst.name,
        "--out",
        &out.display().to_string(),
        "--scenario",
        "bump",
        "--duration",
        "6",
        "--law",
        "skyhook-nonlinear",
        "--plugin-dir",
        &inst.dir.display().to_string(),
        "--controller-config",
        &config_file.display().to_string(),
        "--max-miss-ratio",
        "1",
    ]);
    wait_status(&inst.name, "the loop to run", |s| last_tick(s) >= 300);
    let to_fmu = swap(&inst.name, &fmu.display().to_string(), None).expect("native → FMU");
    wait_status(&inst.name, "the FMU law to run", |s| {
        last_tick(s) >= to_fmu + 1500
    });
    let s = status(&inst.name);
    assert_eq!(
        s["law"]["name"], "skyloop skyhook-nonlinear control law",
        "{s}"
    );
    let signals = s["law"]["fmu"]["signals"]
        .as_array()
        .expect("the FMU's binding");
    assert!(signals
        .iter()
        .any(|x| x["signal"] == "heave_rate_m_s" && x["unit"] == "m/s"));
    assert!(signals
        .iter()
        .any(|x| x["signal"] == "commanded_current_left-7_a" && x["direction"] == "output"));
    let back = swap(&inst.name, "skyhook-nonlinear", None).expect("FMU → native");
    assert!(back > to_fmu + 1500);
    assert!(run.wait().success());
    let run_json: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    let history = run_json["law_history"]["entries"].as_array().unwrap();
    let took_over: Vec<(u64, String)> = history
        .iter()
        .filter(|e| e["event"] == "took-over")
        .map(|e| {
            (
                e["tick"].as_u64().unwrap(),
                e["to"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(
        took_over,
        vec![
            (0, "skyhook-nonlinear".to_string()),
            (to_fmu, "skyloop skyhook-nonlinear control law".to_string()),
            (back, "skyhook-nonlinear".to_string()),
        ],
        "{run_json}"
    );
    assert!(history.iter().all(|e| e["event"] != "fault"), "{run_json}");
    // The run, with whatever ticks it missed, is the native law's trajectory.
    let run_file = out.join("run.json").display().to_string();
    let replayed = sim_digest(&[
        "--scenario",
        "bump",
        "--duration",
        "6",
        "--law",
        "skyhook-nonlinear",
        "--misses-from",
        &run_file,
    ]);
    assert_eq!(
        run_json["trajectory_digest"],
        replayed.as_str(),
        "the swaps changed a command (misses {})",
        run_json["misses"]
    );
}

/// Builds the hand-made C law FMU of `version` as `variant` into `dir` (0644).
fn third_party(dir: &Path, version: FmiVersion, variant: &Variant) -> Option<PathBuf> {
    match fmu_fixture::build_c_law_fmu(dir, version, variant) {
        Ok(path) => Some(path),
        Err(skip) if skip.starts_with("SKIPPED") => {
            eprintln!("{skip}");
            None
        }
        Err(e) => panic!("the fixture FMU: {e}"),
    }
}

#[test]
fn a_third_party_fmu_law_runs_is_refused_when_it_misbehaves_and_is_taken_out_within_the_tick() {
    let inst = Instance::new("fmu3rd");
    let laws = inst.dir.join("laws");
    std::fs::create_dir(&laws).unwrap();
    let Some(fmi2) = third_party(&laws, FmiVersion::Fmi2, &Variant::default()) else {
        return;
    };
    let fmi3 = third_party(&laws, FmiVersion::Fmi3, &Variant::default()).unwrap();
    let model_exchange = third_party(
        &laws,
        FmiVersion::Fmi2,
        &Variant {
            file_name: Some("me_only.fmu".into()),
            interface: Interface::ModelExchangeOnly,
            ..Variant::default()
        },
    )
    .unwrap();
    let once = third_party(
        &laws,
        FmiVersion::Fmi3,
        &Variant {
            file_name: Some("once.fmu".into()),
            once_per_process: true,
            ..Variant::default()
        },
    )
    .unwrap();
    let bomb = laws.join("bomb.fmu");
    fmu_fixture::hostile_zip_bomb(&fmi2, &bomb, 600 * 1024 * 1024).unwrap();
    let write = |name: &str, body: &str| {
        let p = inst.dir.join(name);
        std::fs::write(&p, body).unwrap();
        p
    };

    // In process first: the third-party law drives `skyloop sim`.
    let o = skyloop(&[
        "sim",
        "--scenario",
        "bump",
        "--duration",
        "1",
        "--law",
        &fmi3.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("law c_law"), "{}", stdout(&o));

    let config = embedded::CONTROLLER.replace(
        "plugin_dirs: [\"@exe\"]",
        &format!("plugin_dirs: [\"@exe\", \"{}\"]", laws.display()),
    );
    let config_file = inst.dir.join("controller.ron");
    std::fs::write(&config_file, config).unwrap();
    let lp = LawLoop::start(
        &inst.name,
        &config_file,
        "skyhook-nonlinear",
        16,
        &inst.dir.join("plant.json"),
    );
    wait_status(&inst.name, "the loop to run", |s| last_tick(s) >= 600);

    let t3 = swap(&inst.name, &fmi3.display().to_string(), None).expect("the FMI 3.0 law");
    let s = wait_status(&inst.name, "the FMU law to run", |s| {
        s["law"]["name"] == "c_law" && last_tick(s) >= t3 + 300
    });
    assert_eq!(s["law"]["fmu"]["fmi_version"], "3.0", "{s}");

    // Refused before they touch the loop, each with its reason; c_law keeps running.
    let nan = write(
        "nan.ron",
        "(parameters: {\"fault_mode\": 1, \"fault_after_steps\": 0})\n",
    );
    let slow = write(
        "slow.ron",
        "(parameters: {\"fault_mode\": 4, \"fault_after_steps\": 0})\n",
    );
    let big = write(
        "big.ron",
        "(parameters: {\"fault_mode\": 3, \"fault_after_steps\": 0})\n",
    );
    let unknown = write("unknown.ron", "(parameters: {\"no_such_gain\": 1.0})\n");
    let refusals: Vec<(&Path, Option<&Path>, &str)> = vec![
        (&fmi2, Some(&nan), "non-finite current"),
        (&fmi2, Some(&slow), "over the budget"),
        (&fmi2, Some(&big), "outside [0, 2]"),
        (&fmi2, Some(&unknown), "no_such_gain"),
        (&model_exchange, None, "model exchange"),
        (&once, None, "canBeInstantiatedOnlyOncePerProcess"),
        (&bomb, None, "bomb.bin"),
    ];
    for (fmu, params, reason) in &refusals {
        let e = swap(&inst.name, &fmu.display().to_string(), *params)
            .expect_err(&fmu.display().to_string());
        assert!(
            e.contains(reason),
            "{}: expected `{reason}` in: {e}",
            fmu.display()
        );
        println!("refused as expected: {}", e.trim());
    }
    assert_eq!(status(&inst.name)["law"]["name"], "c_law");

    // A DoStep that fails while it runs: taken out at that tick, c_law (warm) takes it.
    let fails = write(
        "fails.ron",
        "(parameters: {\"fault_mode\": 2, \"fault_after_steps\": 900})\n",
    );
    let t2 = swap(&inst.name, &fmi2.display().to_string(), Some(&fails)).expect("FMI 2.0");
    let s = wait_status(&inst.name, "the DoStep fault", |s| {
        s["faults"].as_u64() == Some(1) && last_tick(s) >= t2 + 1200
    });
    let fault = s["recent_faults"][0].clone();
    assert_eq!(fault["kind"], "error", "{fault}");
    assert!(
        fault["detail"].as_str().unwrap().contains("fmi2DoStep"),
        "{fault}"
    );
    let fault_tick = fault["tick"].as_u64().unwrap();
    assert_eq!(s["law"]["name"], "c_law", "the warm previous law runs: {s}");
    assert_eq!(
        s["law"]["fmu"]["fmi_version"], "3.0",
        "the FMI 3.0 one: {s}"
    );

    let commands = lp.finish();
    let at = &commands[&fault_tick];
    assert!(
        at.flags & CommandStatus::LAW_FAULT != 0,
        "tick {fault_tick}"
    );
    assert_eq!(at.law, "c_law", "the warm law computed the faulty tick");
    assert!(at
        .current_a
        .iter()
        .all(|c| c.is_finite() && (0.0..=2.0).contains(c)));
    assert_eq!(
        commands[&(fault_tick - 1)].law,
        "c_law",
        "the failing FMU ran until then"
    );
    assert_eq!(commands[&t3].law, "c_law");
}
