//! One child process of a run (a service or the flight recorder): started with the
//! supervisor's pid in its environment and its output forwarded
//! ([`crate::child_output`]), polled, and stopped with SIGTERM, then SIGKILL after a
//! grace period.

use crate::binaries::service_binary;
use crate::child_output::{self, Forwarder};
use crate::InstanceError;
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use skyloop_runtime::service::SUPERVISED_ENV;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How long a service gets to stop after SIGTERM before SIGKILL.
pub const STOP_GRACE: Duration = Duration::from_secs(3);

/// A started child.
pub(crate) struct Service {
    pub(crate) name: &'static str,
    child: Child,
    pub(crate) status: Option<ExitStatus>,
    /// Forwards its stdout and stderr to ours, each line prefixed with its label; taken
    /// by [`Service::finish_output`].
    output: Option<Forwarder>,
}

impl Service {
    /// Starts the binary `name` with `args`, its output forwarded under `label`.
    pub(crate) fn spawn(
        name: &'static str,
        label: &'static str,
        args: &[String],
    ) -> Result<Self, InstanceError> {
        let mut command = Command::new(service_binary(name)?);
        command
            .args(args)
            .env(SUPERVISED_ENV, std::process::id().to_string())
            .stdin(Stdio::null());
        let output = child_output::forward(&mut command, label)
            .map_err(|source| InstanceError::Forward { name, source })?;
        let child = command
            .spawn()
            .map_err(|source| InstanceError::Spawn { name, source })?;
        // Its copies of the pipe's write end: the child's exit must be the pipe's end.
        drop(command);
        Ok(Self {
            name,
            child,
            status: None,
            output: Some(output),
        })
    }

    /// Its process id.
    pub(crate) fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Once the child has exited: waits until its last line is out.
    pub(crate) fn finish_output(&mut self) {
        if let Some(output) = self.output.take() {
            output.finish();
        }
    }

    /// Its exit status, once it has exited.
    pub(crate) fn poll(&mut self) -> Result<Option<ExitStatus>, InstanceError> {
        if self.status.is_none() {
            self.status = self.child.try_wait().map_err(InstanceError::Wait)?;
        }
        Ok(self.status)
    }

    /// Sends SIGTERM unless it has exited.
    pub(crate) fn terminate(&mut self) {
        if self.poll().ok().flatten().is_none() {
            let _ = kill(Pid::from_raw(self.child.id() as i32), Signal::SIGTERM);
        }
    }

    /// Stops it within [`STOP_GRACE`].
    pub(crate) fn stop(&mut self) {
        self.stop_within(STOP_GRACE);
    }

    /// SIGTERM, then SIGKILL if it has not exited within `grace`.
    pub(crate) fn stop_within(&mut self, grace: Duration) {
        if self.poll().ok().flatten().is_some() {
            return;
        }
        self.terminate();
        let start = Instant::now();
        while start.elapsed() < grace {
            if self.poll().ok().flatten().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        self.status = self.child.wait().ok();
    }
}
