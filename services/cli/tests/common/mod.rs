//! What the `skyloop` binary's integration tests share: running the CLI, starting and
//! stopping the service binaries that cargo built beside it, and reading their output.

#![allow(dead_code)] // Each test file uses its own subset.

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
