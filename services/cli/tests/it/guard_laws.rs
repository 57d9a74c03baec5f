//! The run-time guards of issue 12 with the real processes: plant, observer and
//! controller run the real-time loop (the controller on `passive` at 0.3 A, slew limit
//! off), `skyloop law swap` installs the `faulty` fixture set to misbehave from its
//! 701st step — after its 500-step shadow run, which it therefore passes — and a
//! recorder subscribed to the command topic keeps every command. For a step that
//! allocates, one that blocks (sleeps) and one that panics under `RUST_BACKTRACE=full`:
//! the swap is accepted; the command of the fault's tick carries `LAW_FAULT` and is the
//! warm previous law's (passive's 0.3 A, the faulty law commands 0.5 A); the one before
//! it is still the faulty law's; `skyloop law status --json` names the fault kind; the
//! plant ran every tick. The panic leaves no backtrace in the controller's stderr.

use crate::common;

use common::{bin_dir, skyloop, stop, text, Instance, Running};

use serde_json::Value;
use skyloop_law_abi::PluginLibrary;
use skyloop_runtime::ports::Ipc;
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::{Command, CommandStatus, Topic};
use std::collections::BTreeMap;
use std::os::unix::fs::PermissionsExt;
use std::process::{Child, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// Seconds the plant runs.
const DURATION_S: u64 = 6;
/// The step from which the faulty law misbehaves (its shadow run is 500 steps).
const AFTER_STEPS: u64 = 700;
/// The embedded configuration's shadow run.
const SHADOW_ESTIMATES: u64 = 500;
/// The previous law's current, A.
const PASSIVE_A: f64 = 0.3;

/// A command as the recorder keeps it.
#[derive(Debug, Clone)]
struct Recorded {
    law: String,
    flags: u32,
    current_a: [f64; 4],
}

/// A thread that receives every command of an instance until told to stop.
struct CommandRecorder {
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<BTreeMap<u64, Recorded>>,
}

impl CommandRecorder {
    fn start(instance: &str) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let (subscribed, is_subscribed) = mpsc::channel();
        let (flag, instance) = (Arc::clone(&stop), instance.to_string());
        let thread = std::thread::spawn(move || {
            let ipc = Ipc::new(&instance, "test-guard-recorder").unwrap();
            let commands = ipc.receiver::<Command>(Topic::Command).unwrap();
            subscribed.send(()).unwrap();
            let mut seen = BTreeMap::new();
            while !flag.load(Ordering::Relaxed) {
                let _ = commands.wait(Duration::from_millis(5));
                while let Some(c) = commands.try_receive().unwrap() {
                    let law = c.law_name_str().to_string();
                    let (flags, current_a) = (c.status.flags, c.current_a);
                    seen.insert(
                        c.header.tick,
                        Recorded {
                            law,
                            flags,
                            current_a,
                        },
                    );
                }
            }
            seen
        });
        is_subscribed.recv().unwrap();
        Self { stop, thread }
    }

    fn finish(self) -> BTreeMap<u64, Recorded> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap()
    }
}

/// The controller, its stderr in a file; stopped (SIGTERM, then SIGKILL) when dropped.
struct Controller(Option<Child>);

impl Drop for Controller {
    fn drop(&mut self) {
        if let Some(child) = self.0.take() {
            stop(child);
        }
    }
}

fn law_status(instance: &str) -> Option<Value> {
    let o = skyloop(&["law", "status", "--instance", instance, "--json"]);
    o.status
        .success()
        .then(|| serde_json::from_str(&text(&o.stdout)).unwrap())
}

/// Polls `skyloop law status` until `ready` holds (20 s at most).
fn await_status(instance: &str, what: &str, ready: impl Fn(&Value) -> bool) -> Value {
    let start = Instant::now();
    loop {
        if let Some(s) = law_status(instance).filter(|s| ready(s)) {
            return s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// What one guarded run showed.
struct GuardedRun {
    /// The controller's stderr.
    controller_log: String,
    /// The fault's record in the status.
    record: Value,
}

/// Runs the loop, swaps to `faulty` with `(fault: FAULT, after_steps: 700, …)` and checks
/// everything the cases share; `controller_env` is added to the controller's environment.
fn guarded_run(test: &str, fault: &str, kind: &str, controller_env: &[(&str, &str)]) -> GuardedRun {
    let inst = Instance::new(test);
    let plugins = inst.dir.join("plugins");
    std::fs::create_dir(&plugins).unwrap();
    std::fs::set_permissions(&plugins, std::fs::Permissions::from_mode(0o755)).unwrap();
    for law in ["passive", "faulty"] {
        let file = PluginLibrary::file_for_name(law);
        let to = plugins.join(&file);
        std::fs::copy(bin_dir().join(&file), &to).unwrap();
        std::fs::set_permissions(&to, std::fs::Permissions::from_mode(0o644)).unwrap();
    }
    let config = embedded::CONTROLLER
        .replace(
            "plugin_dirs: [\"@exe\"]",
            &format!("plugin_dirs: [\"{}\"]", plugins.display()),
        )
        .replace("slew_ticks: 100", "slew_ticks: 0");
    let write = |name: &str, body: &str| {
        let p = inst.dir.join(name);
        std::fs::write(&p, body).unwrap();
        p.display().to_string()
    };
    let config_file = write("controller.ron", &config);
    let passive = write("passive.ron", &format!("(current_a: {PASSIVE_A})\n"));
    let faulty = write(
        "faulty.ron",
        &format!("(fault: {fault}, after_steps: {AFTER_STEPS}, block_us: 500)\n"),
    );
    let log_path = inst.dir.join("controller.log");

    let _observer = Running::spawn(
        "skyloop-observer",
        &["--instance", &inst.name, "--observer", "truth"],
    );
    let controller = std::process::Command::new(bin_dir().join("skyloop-controller"))
        .args([
            "--instance",
            &inst.name,
            "--controller-config",
            &config_file,
        ])
        .args(["--law", "passive", "--law-params", &passive])
        .envs(controller_env.iter().copied())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log_path).unwrap())
        .spawn()
        .unwrap();
    let controller = Controller(Some(controller));
    let recorder = CommandRecorder::start(&inst.name);
    let summary = inst.dir.join("plant.json").display().to_string();
    let duration = DURATION_S.to_string();
    let mut plant = Running::spawn(
        "skyloop-plant",
        &[
            "--instance",
            &inst.name,
            // Three such loops share two cores here: this test is about the fault tick.
            "--max-miss-ratio",
            "1",
            "--scenario",
            "iso8608",
            "--duration",
            &duration,
            "--summary",
            &summary,
        ],
    );
    // The shadow run needs its 500 estimates.
    await_status(&inst.name, "the loop to run", |s| {
        s["last_tick"].as_u64().unwrap_or(0) >= 600
    });
    let swap = skyloop(&[
        "law",
        "swap",
        "--instance",
        &inst.name,
        "--law",
        "faulty",
        "--params",
        &faulty,
    ]);
    let reply = text(&swap.stdout);
    assert!(swap.status.success(), "{reply} {}", text(&swap.stderr));
    let swap_tick: u64 = reply
        .rsplit("tick ")
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    let status = await_status(&inst.name, "the fault", |s| s["faults"].as_u64() == Some(1));
    let record = status["recent_faults"][0].clone();
    assert!(plant.wait().success());
    let commands = recorder.finish();
    drop(controller);
    let controller_log = std::fs::read_to_string(&log_path).unwrap();

    assert_eq!(record["law"], "faulty", "{record}");
    assert_eq!(record["kind"], kind, "{record}");
    assert_eq!(status["law"]["name"], "passive", "{status}");
    let fault_tick = record["tick"].as_u64().unwrap();
    let at = &commands[&fault_tick];
    assert!(at.flags & CommandStatus::LAW_FAULT != 0, "{kind}: {at:?}");
    assert_eq!(
        at.law, "passive",
        "{kind}: the warm previous law computed the tick"
    );
    assert_eq!(
        at.current_a, [PASSIVE_A; 4],
        "{kind}: the previous law's currents"
    );
    let before = &commands[&(fault_tick - 1)];
    assert_eq!(
        (before.law.as_str(), before.current_a),
        ("faulty", [0.5; 4])
    );
    assert_eq!(commands[&swap_tick].law, "faulty");
    // The faulty law was stepped once per tick from the swap on: at most one step per
    // tick, so the fault came no earlier than its 701st step; and exactly then when no
    // tick in between went uncomputed (the recorder saw them all).
    let steps_in_loop = AFTER_STEPS - SHADOW_ESTIMATES;
    assert!(
        fault_tick >= swap_tick + steps_in_loop,
        "{swap_tick} → {fault_tick}"
    );
    if (swap_tick..fault_tick).all(|k| commands.contains_key(&k)) {
        assert_eq!(
            fault_tick,
            swap_tick + steps_in_loop,
            "taken out at that tick"
        );
    }
    let run: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(run["ticks"], DURATION_S * 1000, "the plant ran every tick");
    println!(
        "{kind}: swap at {swap_tick}, fault at {fault_tick}; plant misses {}; {}",
        run["misses"], record["detail"]
    );
    GuardedRun {
        controller_log,
        record,
    }
}

fn assert_no_backtrace(log: &str) {
    assert!(!log.contains("stack backtrace"), "{log}");
    assert!(!log.contains("thread '"), "std's panic message: {log}");
}

#[test]
fn a_law_that_allocates_after_its_shadow_run_is_taken_out_at_that_tick() {
    let run = guarded_run("guard-alloc", "Allocate", "allocation", &[]);
    assert!(run.record["detail"]
        .as_str()
        .unwrap()
        .contains("allocated on the heap"));
}

#[test]
fn a_law_that_blocks_after_its_shadow_run_is_taken_out_at_that_tick() {
    let run = guarded_run("guard-block", "Block", "blocked", &[]);
    assert!(run.record["detail"]
        .as_str()
        .unwrap()
        .contains("voluntary context switch"));
}

#[test]
fn a_law_that_panics_under_rust_backtrace_full_is_taken_out_quietly() {
    let run = guarded_run(
        "guard-panic",
        "Panic",
        "panic",
        &[("RUST_BACKTRACE", "full")],
    );
    let detail = run.record["detail"].as_str().unwrap();
    assert!(
        detail.contains("panicked at ") && detail.contains("faulty/src/lib.rs:"),
        "{detail}"
    );
    assert!(
        run.controller_log.contains("law taken out"),
        "{}",
        run.controller_log
    );
    assert_no_backtrace(&run.controller_log);
}
