//! The three-process loop with the real binaries: determinism against the in-process
//! simulator (lockstep, real time, real time with misses), fault handling (a killed and
//! restarted controller), and the refusal of a mismatched message type.

use crate::common;

use common::{bin_dir, skyloop, spawn, stop, text, wait_for_commands, Instance, TickProbe};

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn sim_digest(extra: &[&str]) -> String {
    let mut args = vec!["sim", "--digest"];
    args.extend_from_slice(extra);
    let o = skyloop(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    out.lines()
        .find_map(|l| l.strip_prefix("digest "))
        .expect("digest line")
        .to_string()
}

use skyloop_runtime::ports::instance_files as leftovers;

#[test]
fn lockstep_run_reproduces_the_in_process_digest() {
    // Every observer: the EKF (the default), the fixed gain, the truth.
    for (scenario, law, extra, observer) in [
        ("bump", "skyhook-nonlinear", vec![], "ekf"),
        ("iso8608", "skyhook-linear", vec!["--duration", "2"], "ekf"),
        (
            "bump",
            "skyhook-nonlinear",
            vec!["--observer", "fixed"],
            "fixed",
        ),
        (
            "bump",
            "skyhook-nonlinear",
            vec!["--observer", "truth"],
            "truth",
        ),
    ] {
        let inst = Instance::new(&format!("lockstep-{scenario}-{observer}"));
        let mut args = vec![
            "run",
            "--lockstep",
            "--scenario",
            scenario,
            "--law",
            law,
            "--instance",
            &inst.name,
            "--out",
        ];
        let out = inst.out();
        args.push(&out);
        args.extend(extra.iter().copied());
        let o = skyloop(&args);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let run = inst.run_json();
        assert_eq!(run["clock"], "lockstep");
        assert_eq!(run["misses"], 0);
        assert_eq!(run["observer"], observer);
        let mut sim_args = vec!["--scenario", scenario, "--law", law];
        sim_args.extend(extra.iter().copied());
        let digest = run["trajectory_digest"].as_str().unwrap();
        assert_eq!(digest, sim_digest(&sim_args), "{scenario} {observer}");
        if observer != "truth" {
            // The estimate is what the law reads: another observer, another trajectory.
            let mut truth_args = vec!["--scenario", scenario, "--law", law];
            let mut rest = extra.iter().copied();
            while let Some(a) = rest.next() {
                if a == "--observer" {
                    rest.next();
                } else {
                    truth_args.push(a);
                }
            }
            truth_args.extend(["--observer", "truth"]);
            assert_ne!(digest, sim_digest(&truth_args), "{scenario} {observer}");
        }
        assert!(
            leftovers(&inst.name).is_empty(),
            "stale shared memory: {:?}",
            leftovers(&inst.name)
        );
    }
}

/// The lockstep loop honours the vehicle file's unilateral contact in all three processes:
/// it gives the simulator's digest with the same file, which differs from the bilateral
/// default's, and the wheels lift off on the bump instead of pulling.
#[test]
fn lockstep_run_with_unilateral_contact_reproduces_the_in_process_digest() {
    let inst = Instance::new("lockstep-unilateral");
    let vehicle = std::env::temp_dir().join(format!(
        "skyloop-vehicle-unilateral-{}.ron",
        std::process::id()
    ));
    let needle = "ground_damping_n_s_m: 2000.0,";
    let source = skyloop_shared_types::config::embedded::VEHICLE_2S1;
    assert!(source.contains(needle));
    let edited = source.replacen(needle, &format!("{needle} ground_contact: Unilateral,"), 1);
    std::fs::write(&vehicle, edited).unwrap();
    let config = vehicle.display().to_string();
    let out = inst.out();
    let common = [
        "--scenario",
        "bump",
        "--law",
        "skyhook-nonlinear",
        "--duration",
        "2",
    ];
    let mut args = vec![
        "--config",
        &config,
        "run",
        "--lockstep",
        "--instance",
        &inst.name,
    ];
    args.extend(["--out", &out]);
    args.extend(common);
    let o = skyloop(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let run = inst.run_json();
    assert_eq!(run["clock"], "lockstep");
    assert_eq!(run["misses"], 0);
    let digest = run["trajectory_digest"].as_str().unwrap();
    let mut sim_args = vec!["--config", config.as_str(), "sim", "--digest"];
    sim_args.extend(common);
    let o = skyloop(&sim_args);
    std::fs::remove_file(&vehicle).unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let sim = text(&o.stdout);
    let sim_digest_unilateral = sim.lines().find_map(|l| l.strip_prefix("digest ")).unwrap();
    assert_eq!(digest, sim_digest_unilateral);
    assert_ne!(digest, sim_digest(&common), "the bilateral default differs");
    assert!(sim.contains("unilateral contact"), "{sim}");
    let metrics = &run["metrics"];
    assert!(
        metrics["lift_off_events_total"].as_u64().unwrap() > 0,
        "{metrics}"
    );
    assert!(
        metrics["ground_force_min_n"].as_f64().unwrap() >= 0.0,
        "{metrics}"
    );
}

/// A 2 s real-time run of the bump with `extra` arguments, checked against the digest
/// contract: the run, misses and all, is reproduced bit for bit by the in-process replay
/// of its misses, and equals the simulator when it missed nothing. Returns run.json.
fn real_time_run_keeps_the_digest_contract(name: &str, extra: &[&str]) -> serde_json::Value {
    let inst = Instance::new(name);
    let out = inst.out();
    let mut args = vec![
        "run",
        // A stall of the shared VM must not fail the run: this test is about exactness.
        "--max-miss-ratio",
        "1",
        "--scenario",
        "bump",
        "--duration",
        "2",
        "--instance",
        &inst.name,
        "--out",
        &out,
    ];
    args.extend_from_slice(extra);
    let o = skyloop(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let run = inst.run_json();
    assert_eq!(run["clock"], "real-time");
    assert_eq!(run["ticks"], 2000);
    let misses = run["misses"].as_u64().unwrap();
    let digest = run["trajectory_digest"].as_str().unwrap().to_string();
    let run_json = inst.dir.join("run.json").display().to_string();
    assert_eq!(
        digest,
        sim_digest(&["--duration", "2", "--misses-from", &run_json])
    );
    if misses == 0 {
        assert_eq!(digest, sim_digest(&["--duration", "2"]));
    }
    run
}

#[test]
fn real_time_run_equals_the_simulator_when_nothing_was_missed_and_its_replay_always() {
    let run = real_time_run_keeps_the_digest_contract("realtime", &[]);
    let misses = run["misses"].as_u64().unwrap();
    // One end-to-end sample per applied command: at every tick but tick 0 (no command is
    // due there) that did not miss. A loaded machine misses more, so the count is
    // checked against the misses, never against a fixed number.
    assert_eq!(
        run["end_to_end_us"]["count"].as_u64().unwrap(),
        2000 - 1 - misses,
        "{run}"
    );
}

/// A shipped loop configuration, by file name.
fn shipped_loop(name: &str) -> String {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn the_low_latency_layout_keeps_the_digest_contract() {
    // Real time, every receiver polling for its input: a run without misses is the
    // simulator's trajectory, and every run is its own misses' replay.
    let config = shipped_loop("loop-low-latency.ron");
    real_time_run_keeps_the_digest_contract("lowlat", &["--loop-config", &config]);
    // Lockstep with the polled hand-overs: exactly the simulator's trajectory.
    let inst = Instance::new("lowlat-lockstep");
    let out = inst.out();
    let o = skyloop(&[
        "run",
        "--lockstep",
        "--scenario",
        "bump",
        "--loop-config",
        &config,
        "--instance",
        &inst.name,
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let run = inst.run_json();
    assert_eq!(run["misses"], 0);
    assert_eq!(
        run["trajectory_digest"].as_str().unwrap(),
        sim_digest(&["--scenario", "bump"])
    );
}

#[test]
fn every_applied_command_carries_the_timing_of_its_whole_step() {
    use skyloop_shared_types::timing::{StepTiming, CSV_HEADER};
    let inst = Instance::new("timing");
    let out = inst.out();
    let o = skyloop(&[
        "run",
        // A stall of the shared VM must not fail the run: this test is about exactness.
        "--max-miss-ratio",
        "1",
        "--scenario",
        "bump",
        "--duration",
        "1",
        "--instance",
        &inst.name,
        "--out",
        &out,
        "--timing",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let run = inst.run_json();
    let csv = std::fs::read_to_string(inst.dir.join("timing.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    let steps: Vec<StepTiming> = lines.map(|l| StepTiming::from_csv(l).unwrap()).collect();
    // One row per applied command: every tick but the first and the missed ones.
    let applied = run["ticks"].as_u64().unwrap() - 1 - run["misses"].as_u64().unwrap();
    assert_eq!(steps.len() as u64, applied);
    for t in &steps {
        let v = t.values();
        // release ≤ wake ≤ measurement published ≤ observer input ≤ … ≤ arrival, and the
        // release is the tick's own (t_0 + k·1 ms).
        assert!(
            v[1..].windows(2).all(|w| w[0] <= w[1]),
            "tick {}: {v:?}",
            t.tick
        );
        assert!(v[1] > 0);
        assert_eq!(
            t.stamps.release_ns - steps[0].stamps.release_ns,
            (t.tick - steps[0].tick) * 1_000_000
        );
    }
}

#[test]
fn injected_controller_delays_are_counted_as_misses_and_change_the_digest() {
    let inst = Instance::new("inject");
    let out = inst.out();
    let o = skyloop(&[
        "run",
        // A stall of the shared VM must not fail the run: this test is about exactness.
        "--max-miss-ratio",
        "1",
        "--scenario",
        "bump",
        "--duration",
        "2",
        "--instance",
        &inst.name,
        "--out",
        &out,
        "--inject-delay-us",
        "2500",
        "--inject-every",
        "5",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let run = inst.run_json();
    let misses = run["misses"].as_u64().unwrap();
    assert!(
        misses >= 300,
        "every 5th of 2000 commands was 2.5 ms late: {misses} misses"
    );
    assert!(run["late"].as_u64().unwrap() >= 300);
    let digest = run["trajectory_digest"].as_str().unwrap().to_string();
    assert_ne!(digest, sim_digest(&["--duration", "2"]));
    let run_json = inst.dir.join("run.json").display().to_string();
    assert_eq!(
        digest,
        sim_digest(&["--duration", "2", "--misses-from", &run_json])
    );
}

/// Ticks of the kill-and-restart run (5 s at 1 kHz).
const KILL_RUN_TICKS: u64 = 5000;
/// The victim is killed once commands for this tick have flowed.
const KILL_AT_TICK: u64 = 1500;
/// Ticks the plant runs without the victim before it is restarted.
const OUTAGE_TICKS: u64 = 800;

/// Runs a 5 s real-time loop on a flat road, SIGKILLs `victim` once the loop runs, restarts
/// it after the plant has run [`OUTAGE_TICKS`] ticks without it, and checks, against the
/// ticks the plant published around the kill and the restart, that the plant kept
/// ticking, went to the safe state within its miss limit of the kill, stayed there until
/// the victim was back, and left it.
fn kill_and_restart(victim: &str) {
    let inst = Instance::new(&format!("kill-{victim}"));
    let summary = inst.dir.join("plant.json");
    let summary_arg = summary.display().to_string();
    let common = ["--instance", inst.name.as_str()];
    let mut observer = Some(spawn("skyloop-observer", &common));
    let mut controller = Some(spawn("skyloop-controller", &common));
    let mut plant_args = common.to_vec();
    plant_args.extend([
        // The outage misses ~1000 ticks on purpose.
        "--max-miss-ratio",
        "1",
        "--scenario",
        "flat",
        "--duration",
        "5",
        "--summary",
        &summary_arg,
    ]);
    let mut plant = spawn("skyloop-plant", &plant_args);
    let mut plant_ticks = TickProbe::measurements(&inst.name);
    wait_for_commands(&inst.name, KILL_AT_TICK);
    let slot = if victim == "skyloop-observer" {
        &mut observer
    } else {
        &mut controller
    };
    let mut dead = slot.take().unwrap();
    dead.kill().unwrap(); // SIGKILL: the victim cleans nothing up
    dead.wait().unwrap();
    // Read after the victim is gone: no command can be for a later tick than this one.
    let dead_by = plant_ticks.wait_for(KILL_AT_TICK, "a measurement");
    // Read before the restart: every command of the restarted victim is for a later one.
    let restarted_after = plant_ticks.wait_for(dead_by + OUTAGE_TICKS, "a measurement");
    *slot = Some(spawn(victim, &common));
    let status = plant.wait().unwrap();
    for child in [observer, controller].into_iter().flatten() {
        stop(child);
    }
    assert!(status.success());
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(run["ticks"], KILL_RUN_TICKS, "the plant kept ticking");
    assert!(
        restarted_after < KILL_RUN_TICKS,
        "the plant ended before the restart"
    );
    // The outage's safe state: the first one not over before the victim died (a stall of
    // the shared VM may have caused an earlier one).
    let intervals = run["safe_state_intervals"].as_array().unwrap();
    let outage = intervals
        .iter()
        .map(|i| (i[0].as_u64().unwrap(), i[1].as_u64()))
        .find(|(_, left)| left.is_none_or(|l| l > dead_by))
        .unwrap_or_else(|| panic!("no safe state after the kill at tick {dead_by}: {run}"));
    let (entered, left) = outage;
    let limit = run["miss_limit_ticks"].as_u64().unwrap();
    // Commands stopped by tick `dead_by`: Command{dead_by} is the last that can arrive,
    // tick dead_by + 2 the first that misses one, and the limit-th miss in a row sends
    // the plant to the safe state.
    assert!(
        entered <= dead_by + 1 + limit,
        "safe state entered at tick {entered}, later than {limit} misses after the kill by tick {dead_by}"
    );
    let left = left.unwrap_or_else(|| panic!("the loop never left the safe state: {run}"));
    assert!(
        left > restarted_after,
        "the safe state ended at tick {left}, before the restart after tick {restarted_after}"
    );
    assert!(
        run["safe_state_ticks"].as_u64().unwrap() >= left - entered,
        "{run}"
    );
    // After the restart the commands flow again: most ticks after the safe state ended
    // got a fresh command (a dead service would miss them all; the margin is for the
    // other tests loading both cores meanwhile).
    let missed_after = run["missed_ticks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t.as_u64().unwrap() > left)
        .count() as u64;
    assert!(
        missed_after * 2 < KILL_RUN_TICKS - left,
        "{missed_after} misses in the {} ticks after recovery",
        KILL_RUN_TICKS - left
    );
}

#[test]
fn a_killed_controller_sends_the_plant_to_the_safe_state_and_a_restart_brings_it_back() {
    kill_and_restart("skyloop-controller");
}

#[test]
fn a_killed_observer_sends_the_plant_to_the_safe_state_and_a_restart_brings_it_back() {
    kill_and_restart("skyloop-observer");
}

/// CPU time (user + system) of a process so far, in clock ticks.
fn cpu_ticks(pid: u32) -> u64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    let after_name = &stat[stat.rfind(')').unwrap() + 2..];
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap()
}

#[test]
fn observer_and_controller_wait_without_spinning_and_serve_a_new_plant_after_one_died() {
    let inst = Instance::new("plantdies");
    let common = ["--instance", inst.name.as_str()];
    let observer = spawn("skyloop-observer", &common);
    let controller = spawn("skyloop-controller", &common);
    // A plant that dies in the middle of a run.
    let mut first = spawn(
        "skyloop-plant",
        &["--instance", inst.name.as_str(), "--duration", "30"],
    );
    wait_for_commands(&inst.name, 500);
    first.kill().unwrap();
    first.wait().unwrap();
    // With no plant, observer and controller block: (almost) no CPU time in one second
    // (the second is the window of the CPU-time measurement, not a wait for a state).
    let before = (cpu_ticks(observer.id()), cpu_ticks(controller.id()));
    std::thread::sleep(Duration::from_millis(1000));
    let after = (cpu_ticks(observer.id()), cpu_ticks(controller.id()));
    assert!(
        after.0 - before.0 <= 5 && after.1 - before.1 <= 5,
        "CPU ticks in 1 s idle: {before:?} → {after:?}"
    );
    // A new plant is served, and gives the simulator's trajectory in lockstep.
    let summary = inst.dir.join("second.json");
    let summary_arg = summary.display().to_string();
    let o = Command::new(bin_dir().join("skyloop-plant"))
        .args([
            "--instance",
            inst.name.as_str(),
            "--lockstep",
            "--summary",
            &summary_arg,
        ])
        .output()
        .unwrap();
    stop(controller);
    stop(observer);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(run["trajectory_digest"].as_str().unwrap(), sim_digest(&[]));
}

#[test]
fn a_process_with_another_message_version_is_refused() {
    use iceoryx2::prelude::*;
    #[repr(C)]
    #[derive(Debug, Clone, Copy, ZeroCopySend)]
    #[type_name("skyloop::Command::v0")]
    struct OldCommand {
        tick: u64,
        current_a: [f64; 4],
    }
    let inst = Instance::new("version");
    let names = skyloop_shared_types::messages::ServiceNames::new(&inst.name).unwrap();
    let config = skyloop_runtime::ports::instance_config(&names).unwrap();
    let node = NodeBuilder::new()
        .config(&config)
        .create::<ipc::Service>()
        .unwrap();
    let _old = node
        .service_builder(
            &ServiceName::new(&names.data(skyloop_shared_types::messages::Topic::Command)).unwrap(),
        )
        .publish_subscribe::<OldCommand>()
        .open_or_create()
        .unwrap();
    let o = Command::new(bin_dir().join("skyloop-plant"))
        .args(["--instance", &inst.name, "--lockstep"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(
        err.contains("different message type") && err.contains("command"),
        "{err}"
    );
}

#[test]
fn demo_runs_both_laws_in_the_loop_and_writes_the_report() {
    let inst = Instance::new("demo");
    let out = inst.out();
    let o = skyloop(&[
        "demo",
        "--out",
        &out,
        "--instance",
        &inst.name,
        // A stall of the shared VM must not fail the demo here: it is about the report.
        "--max-miss-ratio",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let report = std::fs::read_to_string(inst.dir.join("report.md")).unwrap();
    assert!(
        report.contains("| passive |") && report.contains("| skyhook-nonlinear |"),
        "{report}"
    );
    assert!(report.contains("release lateness"));
    // The bump, then the ISO 8608 drive, comfort beside road holding for each.
    assert!(report.contains("## bump at 12 m/s"), "{report}");
    assert!(
        report.contains("## ISO 8608 class C road at 12 m/s, 10 s"),
        "{report}"
    );
    assert_eq!(report.matches("| largest DLC |").count(), 2, "{report}");
    assert_eq!(
        report
            .matches("skyhook-nonlinear vs passive: heave RMS")
            .count(),
        2,
        "{report}"
    );
    for svg in ["demo-bump.svg", "demo-iso8608.svg"] {
        assert!(std::fs::read_to_string(inst.dir.join(svg))
            .unwrap()
            .starts_with("<svg"));
    }
    for (dir, ticks) in [("demo", 5000), ("demo-iso8608", 10_000)] {
        for law in ["passive", "skyhook-nonlinear"] {
            let run: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(inst.dir.join(dir).join(law).join("run.json")).unwrap(),
            )
            .unwrap();
            assert_eq!(run["ticks"], ticks, "{dir} {law}");
            assert_eq!(run["law"], law);
        }
    }
}

/// PIDs of running processes whose command line mentions `needle`.
fn processes_mentioning(needle: &str) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_string_lossy().parse::<u32>().ok())
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .map(|c| String::from_utf8_lossy(&c).contains(needle))
                .unwrap_or(false)
        })
        .filter(|pid| {
            // Zombies have exited already.
            std::fs::read_to_string(format!("/proc/{pid}/stat"))
                .map(|s| !s.contains(") Z "))
                .unwrap_or(false)
        })
        .collect()
}

#[test]
fn services_do_not_outlive_a_killed_supervisor() {
    let inst = Instance::new("orphans");
    let out = inst.out();
    let mut run = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args([
            "run",
            "--scenario",
            "flat",
            "--duration",
            "30",
            "--instance",
            &inst.name,
            "--out",
            &out,
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while processes_mentioning(&inst.name).len() < 4 {
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "the services did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    wait_for_commands(&inst.name, 500); // the loop is running
    run.kill().unwrap(); // SIGKILL: the supervisor cannot stop its children itself
    run.wait().unwrap();
    let killed = Instant::now();
    while !processes_mentioning(&inst.name).is_empty() {
        assert!(
            killed.elapsed() < Duration::from_secs(5),
            "orphans left: {:?}",
            processes_mentioning(&inst.name)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}
