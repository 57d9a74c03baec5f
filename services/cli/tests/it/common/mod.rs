//! What the `skyloop` binary's integration tests share: running the CLI, starting and
//! stopping the service binaries that cargo built beside it, and reading their output.

#![allow(dead_code)] // Each test file uses its own subset.

pub mod laws;

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The directory of the built binaries (and plugins).
pub fn bin_dir() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_skyloop"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// Runs `skyloop` with `args` and waits for it.
pub fn skyloop(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(args)
        .output()
        .expect("run skyloop")
}

/// Runs `skyloop` in `dir`.
pub fn skyloop_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run skyloop")
}

/// Bytes as (lossy) text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A command's standard output.
pub fn stdout(o: &Output) -> String {
    text(&o.stdout)
}

/// A command's standard error.
pub fn stderr(o: &Output) -> String {
    text(&o.stderr)
}

/// Starts the service binary `name` with `args`, its output discarded.
pub fn spawn(name: &str, args: &[&str]) -> Child {
    Command::new(bin_dir().join(name))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// SIGTERM, then SIGKILL after 3 s.
pub fn stop(mut child: Child) {
    let _ = nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    );
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(3) {
        if child.try_wait().unwrap().is_some() {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
}

/// A unique instance name and scratch directory (0755) per test; on drop the directory
/// and every shared-memory file of the instance are removed.
pub struct Instance {
    /// The instance name.
    pub name: String,
    /// The scratch directory.
    pub dir: PathBuf,
}

impl Instance {
    /// For the test called `test`.
    pub fn new(test: &str) -> Self {
        let name = format!("t{}-{test}", std::process::id());
        let dir = std::env::temp_dir().join(format!("skyloop-loop-{name}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        Self { name, dir }
    }

    /// The scratch directory as an argument.
    pub fn out(&self) -> String {
        self.dir.display().to_string()
    }

    /// Runs `skyloop run --instance NAME --out DIR` with `extra` arguments and waits.
    pub fn run(&self, extra: &[&str]) -> Output {
        let out = self.out();
        let mut args = vec![
            "run",
            "--instance",
            self.name.as_str(),
            "--out",
            out.as_str(),
        ];
        args.extend_from_slice(extra);
        skyloop(&args)
    }

    /// The run.json a `skyloop run --out` wrote there.
    pub fn run_json(&self) -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(self.dir.join("run.json")).unwrap()).unwrap()
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
        let _ = skyloop_runtime::ports::remove_instance_leftovers(&self.name);
        // Whatever a killed process left behind (its files are not reclaimable by node).
        let prefix = format!("skyloop_{}_", self.name);
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

/// A started service binary that is stopped (SIGTERM, then SIGKILL) when dropped, so that
/// a failing test leaves no process of its loop behind.
pub struct Running(Option<Child>);

impl Running {
    /// Starts the service binary `name` with `args`.
    pub fn spawn(name: &str, args: &[&str]) -> Self {
        Self(Some(spawn(name, args)))
    }

    /// Starts `command` (another user, another environment), its output discarded.
    pub fn from_command(command: &mut Command) -> Self {
        Self(Some(
            command
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        ))
    }

    /// Starts `skyloop` itself with `args` (e.g. `record`), its output discarded.
    pub fn spawn_skyloop(args: &[&str]) -> Self {
        Self(Some(
            Command::new(env!("CARGO_BIN_EXE_skyloop"))
                .args(args)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        ))
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.0.as_ref().expect("running").id()
    }

    /// SIGINT, then waits (a minute at most) for it to exit; its status.
    pub fn interrupt(&mut self) -> std::process::ExitStatus {
        let child = self.0.as_mut().expect("running");
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(child.id() as i32),
            nix::sys::signal::Signal::SIGINT,
        )
        .unwrap();
        let start = Instant::now();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                self.0 = None;
                return status;
            }
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "did not stop within a minute of SIGINT"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits for it to exit by itself.
    pub fn wait(&mut self) -> std::process::ExitStatus {
        let status = self.0.as_mut().expect("running").wait().unwrap();
        self.0 = None;
        status
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(child) = self.0.take() {
            stop(child);
        }
    }
}

/// Starts `skyloop record --instance INSTANCE --out OUT` with `extra` arguments and waits
/// (a minute at most) until it has subscribed to every topic (its `--ready-file`,
/// `OUT.ready`, exists).
pub fn record_subscribed(instance: &str, out: &Path, extra: &[&str]) -> Running {
    let out_arg = out.display().to_string();
    let ready = PathBuf::from(format!("{out_arg}.ready"));
    let ready_arg = ready.display().to_string();
    let mut args = vec!["record", "--instance", instance, "--out", &out_arg];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--ready-file", &ready_arg]);
    let recorder = Running::spawn_skyloop(&args);
    let start = Instant::now();
    while !ready.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the recorder did not subscribe"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    recorder
}

/// Waits (bounded: a minute) until the loop of `instance` has published a command for
/// tick `tick` or later: then every port of the loop exists and it ticks.
pub fn wait_for_commands(instance: &str, tick: u64) {
    TickProbe::commands(instance).wait_for(tick, "a command");
}

/// A reader beside the loop of one topic: the newest tick published on it so far, read
/// from the messages themselves, so that a test waits on what the loop did, not on time.
pub struct TickProbe<T: skyloop_runtime::ports::Message> {
    receiver: skyloop_runtime::ports::Receiver<T>,
    tick_of: fn(&T) -> u64,
    newest: Option<u64>,
    instance: String,
    _node: skyloop_runtime::ports::Ipc,
}

impl TickProbe<skyloop_shared_types::messages::Command> {
    /// Follows the controller's commands of `instance`.
    pub fn commands(instance: &str) -> Self {
        use skyloop_shared_types::messages::Topic;
        Self::on(instance, Topic::Command, |c| c.header.tick)
    }
}

impl TickProbe<skyloop_shared_types::messages::Measurement> {
    /// Follows the plant's measurements of `instance`: one per tick the plant runs,
    /// whether or not its peers are alive.
    pub fn measurements(instance: &str) -> Self {
        use skyloop_shared_types::messages::Topic;
        Self::on(instance, Topic::Measurement, |m| m.header.tick)
    }
}

impl<T: skyloop_runtime::ports::Message> TickProbe<T> {
    fn on(
        instance: &str,
        topic: skyloop_shared_types::messages::Topic,
        tick_of: fn(&T) -> u64,
    ) -> Self {
        let node = skyloop_runtime::ports::Ipc::new(instance, "probe").unwrap();
        Self {
            receiver: node.receiver::<T>(topic).unwrap(),
            tick_of,
            newest: None,
            instance: instance.to_string(),
            _node: node,
        }
    }

    /// The newest tick published up to now (every message so far taken), if any was.
    pub fn newest(&mut self) -> Option<u64> {
        while let Some(m) = self.receiver.try_receive().unwrap() {
            self.newest = Some((self.tick_of)(&m));
        }
        self.newest
    }

    /// Waits until `what` for tick `tick` or later has been published; returns the newest
    /// tick then. The minute's bound is a guard against a dead loop, not a measurement.
    pub fn wait_for(&mut self, tick: u64, what: &str) -> u64 {
        let start = Instant::now();
        loop {
            if let Some(newest) = self.newest().filter(|k| *k >= tick) {
                return newest;
            }
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "the loop of {} did not publish {what} for tick {tick} within a minute (newest {:?})",
                self.instance,
                self.newest
            );
            self.receiver.wait(Duration::from_millis(100)).unwrap();
        }
    }
}
