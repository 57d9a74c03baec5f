//! The harness's helper processes — CPU hogs (`--load`) and the IPC floor's ping-pong
//! partner — started as `PROGRAM bench hog` and `PROGRAM bench ipc-pong …`, killed when
//! dropped, and what those subcommands run ([`hog`], [`ipc_pong`]). A helper stops when
//! the harness dies, even by SIGKILL.

use super::HarnessError;
use crate::ipc_floor::{self, FloorConfig, FloorError};
use skyloop_runtime::service::SUPERVISED_ENV;
use std::path::Path;
use std::process::{Child, Command, Stdio};

/// A helper child process, killed when dropped.
pub(crate) struct Helper(Child);

impl Helper {
    /// Starts `program` with `args`, told that the harness supervises it.
    pub(crate) fn spawn(program: &Path, args: &[&str]) -> Result<Self, HarnessError> {
        let child = Command::new(program)
            .args(args)
            .env(SUPERVISED_ENV, std::process::id().to_string())
            .stdin(Stdio::null())
            .spawn()
            .map_err(HarnessError::Helper)?;
        Ok(Self(child))
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `skyloop bench hog`: spins on one CPU until killed.
pub fn hog() -> ! {
    follow_parent();
    let mut x = 0u64;
    loop {
        x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
    }
}

/// `skyloop bench ipc-pong`: the partner process of the IPC floor.
pub fn ipc_pong(
    instance: &str,
    cpu: Option<usize>,
    samples: u64,
    period_us: u64,
) -> Result<(), FloorError> {
    follow_parent();
    let config = FloorConfig {
        pong_cpu: cpu,
        samples,
        period_ns: period_us * 1000,
        ..FloorConfig::new(instance)
    };
    ipc_floor::run_pong(&config, ipc_floor::DEFAULT_PONG_STOP_AFTER)?;
    Ok(())
}

/// A helper stops when the harness dies, even by SIGKILL.
fn follow_parent() {
    if std::env::var_os(SUPERVISED_ENV).is_some() {
        let _ = nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGKILL);
    }
}
