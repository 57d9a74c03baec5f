//! What the law tests of the loop share: a recorder of every command, `skyloop law swap`
//! and `law status` as functions, and the system C compiler.

use super::{skyloop, text};
use serde_json::Value;
use skyloop_runtime::ports::Ipc;
use skyloop_shared_types::messages::{Command, Topic};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// What the recorder keeps of a command.
#[derive(Debug, Clone)]
pub struct Seen {
    /// The currents, A.
    pub current_a: [f64; 4],
    /// The law's name.
    pub law: String,
    /// The status flags.
    pub flags: u32,
}

/// Subscribes to the instance's commands and keeps every one, by tick.
pub struct Recorder {
    commands: Arc<Mutex<BTreeMap<u64, Seen>>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Recorder {
    /// Starts following the commands of `instance`.
    pub fn start(instance: &str) -> Self {
        let commands = Arc::new(Mutex::new(BTreeMap::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel();
        let thread = {
            let (commands, stop, instance) = (
                Arc::clone(&commands),
                Arc::clone(&stop),
                instance.to_string(),
            );
            std::thread::spawn(move || {
                let ipc = Ipc::new(&instance, "test-recorder").unwrap();
                let rx = ipc.receiver::<Command>(Topic::Command).unwrap();
                ready_tx.send(()).unwrap();
                while !stop.load(Ordering::Relaxed) {
                    let _ = rx.wait(Duration::from_millis(5));
                    while let Some(c) = rx.try_receive().unwrap() {
                        commands.lock().unwrap().insert(
                            c.header.tick,
                            Seen {
                                current_a: c.current_a,
                                law: c.law_name_str().to_string(),
                                flags: c.status.flags,
                            },
                        );
                    }
                }
            })
        };
        ready_rx.recv().unwrap();
        Self {
            commands,
            stop,
            thread: Some(thread),
        }
    }

    /// Stops and hands over every command seen, by tick.
    pub fn finish(mut self) -> BTreeMap<u64, Seen> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.take().unwrap().join().unwrap();
        std::mem::take(&mut *self.commands.lock().unwrap())
    }
}

/// `skyloop law status --json`, or its error.
pub fn try_status(instance: &str) -> Result<Value, String> {
    let o = skyloop(&["law", "status", "--instance", instance, "--json"]);
    if !o.status.success() {
        return Err(text(&o.stderr));
    }
    Ok(serde_json::from_str(&text(&o.stdout)).unwrap())
}

/// `skyloop law status --json`.
pub fn status(instance: &str) -> Value {
    try_status(instance).unwrap_or_else(|e| panic!("status: {e}"))
}

/// Polls the status until `ready` holds (or fails after 20 s); a controller that is not
/// up yet counts as not ready.
pub fn wait_status(instance: &str, what: &str, ready: impl Fn(&Value) -> bool) -> Value {
    let start = Instant::now();
    loop {
        let s = try_status(instance);
        if let Ok(s) = &s {
            if ready(s) {
                return s.clone();
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "waiting for {what}: {s:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The status's last tick.
pub fn last_tick(s: &Value) -> u64 {
    s["last_tick"].as_u64().unwrap_or(0)
}

/// `skyloop law swap`; Ok(tick) if accepted, Err(stderr) if refused.
pub fn swap(instance: &str, law: &str, params: Option<&Path>) -> Result<u64, String> {
    let mut args = vec!["law", "swap", "--instance", instance, "--law", law];
    let params_arg;
    if let Some(p) = params {
        params_arg = p.display().to_string();
        args.extend(["--params", params_arg.as_str()]);
    }
    let o = skyloop(&args);
    let out = text(&o.stdout);
    match o.status.code() {
        Some(0) => {
            let tick = out
                .rsplit("tick ")
                .next()
                .and_then(|t| t.trim().parse().ok())
                .unwrap_or_else(|| panic!("no tick in `{out}`"));
            Ok(tick)
        }
        Some(1) => Err(text(&o.stderr)),
        other => panic!("swap {law}: exit {other:?}: {out} {}", text(&o.stderr)),
    }
}

/// The system C compiler, or `None` (saying so) when there is none.
pub fn c_compiler() -> Option<String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    match std::process::Command::new(&cc).arg("--version").output() {
        Ok(o) if o.status.success() => Some(cc),
        _ => {
            eprintln!("SKIPPED: no C compiler (`{cc}`) on this machine");
            None
        }
    }
}

/// The loop of a law test: the observer on the true state, the controller with
/// `config_file` starting with `law`, a [`Recorder`] of every command, then the plant on
/// the iso8608 road for `duration_s` with no miss limit (the tests are about laws; a
/// loaded machine may miss ticks), its summary at `summary`. Every process is stopped
/// when dropped.
pub struct LawLoop {
    /// The observer.
    pub observer: super::Running,
    /// The controller.
    pub controller: super::Running,
    /// The command recorder.
    pub recorder: Recorder,
    /// The plant.
    pub plant: super::Running,
}

impl LawLoop {
    /// Starts it (see the type).
    pub fn start(
        instance: &str,
        config_file: &Path,
        law: &str,
        duration_s: u32,
        summary: &Path,
    ) -> Self {
        let observer = super::Running::spawn(
            "skyloop-observer",
            &["--instance", instance, "--observer", "truth"],
        );
        let controller = super::Running::spawn(
            "skyloop-controller",
            &[
                "--instance",
                instance,
                "--controller-config",
                &config_file.display().to_string(),
                "--law",
                law,
            ],
        );
        let recorder = Recorder::start(instance);
        let plant = super::Running::spawn(
            "skyloop-plant",
            &[
                "--instance",
                instance,
                "--max-miss-ratio",
                "1",
                "--scenario",
                "iso8608",
                "--duration",
                &duration_s.to_string(),
                "--summary",
                &summary.display().to_string(),
            ],
        );
        Self {
            observer,
            controller,
            recorder,
            plant,
        }
    }

    /// Waits for the plant to finish (it must succeed), stops the others and hands over
    /// every command seen, by tick.
    pub fn finish(mut self) -> BTreeMap<u64, Seen> {
        let status = self.plant.wait();
        let commands = self.recorder.finish();
        drop((self.observer, self.controller));
        assert!(status.success(), "the plant failed: {status}");
        commands
    }
}
