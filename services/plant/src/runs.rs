//! The plant's two tick loops over [`PlantLoop::tick`]: [`PlantLoop::run_realtime`]
//! releases tick k at an absolute CLOCK_MONOTONIC time and takes Command{k} the moment
//! it arrives (docs/design.md §2); [`PlantLoop::run_lockstep`] runs as fast as the
//! controller answers, waiting for Command{k} before tick k+1. Before either, the plant
//! waits for its peers ([`PlantLoop::wait_for_peers`]). The loops report their progress
//! through [`Progress`] (counters, heartbeat, `READY=1`), so that a test can drive them in
//! process without systemd or a service context.

use crate::PlantLoop;
use skyloop_runtime::clock::{now_ns, sleep_until_ns, TickSchedule};
use skyloop_runtime::ports::TransferError;
use skyloop_runtime::shutdown::Shutdown;
use std::time::{Duration, Instant};

/// Why the tick loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// Every tick of the scenario ran.
    Completed,
    /// SIGINT or SIGTERM stopped it (or the wait for the peers, before any tick).
    Interrupted,
}

impl Ending {
    /// `completed` or `interrupted`, as the summary's `outcome` says.
    pub fn name(self) -> &'static str {
        match self {
            Ending::Completed => "completed",
            Ending::Interrupted => "interrupted",
        }
    }
}

/// Why a plant run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A port failed during a tick.
    #[error(transparent)]
    Transfer(#[from] TransferError),
    /// Lockstep: the controller did not answer a tick in time.
    #[error("lockstep: no Command{{{tick}}} within {timeout_s} s; is the controller running?")]
    LockstepTimeout {
        /// The tick whose command did not come.
        tick: u64,
        /// The timeout, s.
        timeout_s: f64,
    },
    /// The observer, the recorder or the controller did not connect.
    #[error(
        "observer{recorder} or controller did not connect within {timeout_s} s (measurement \
         subscribers {subscribers} of {readers}, command publishers {publishers} of 1)",
        recorder = if *readers > 1 { ", recorder" } else { "" }
    )]
    PeersMissing {
        /// The start timeout, s.
        timeout_s: f64,
        /// Measurement readers waited for.
        readers: usize,
        /// Measurement subscribers seen at the end.
        subscribers: usize,
        /// Command publishers seen at the end.
        publishers: usize,
    },
}

/// What the loops tell the rest of the process as they go. `()` tells nothing.
pub trait Progress {
    /// Tick k ran (or, before the first tick, the loop is still alive): store the
    /// counters and beat the heartbeat. Must not allocate, lock or log.
    fn ticked(&self, lp: &PlantLoop);
    /// Tick 0 ran and the wait for Command{0} ended: the service is up.
    fn first_tick_done(&self);
}

impl Progress for () {
    fn ticked(&self, _: &PlantLoop) {}
    fn first_tick_done(&self) {}
}

impl PlantLoop {
    /// Waits until `readers` processes read the measurements (the observer, and the flight
    /// recorder when one must see tick 0) and the controller publishes; `Ok(false)` when a
    /// stop was requested first. Bounded by `timeout_s` (loop.ron's `start_timeout_s`).
    pub fn wait_for_peers(
        &self,
        readers: usize,
        shutdown: &Shutdown,
        timeout_s: f64,
        progress: &impl Progress,
    ) -> Result<bool, RunError> {
        let waited = Instant::now();
        while self.peers().0 < readers.max(1) || self.peers().1 < 1 {
            progress.ticked(self);
            if shutdown.requested() {
                return Ok(false);
            }
            if waited.elapsed().as_secs_f64() > timeout_s {
                let (subscribers, publishers) = self.peers();
                return Err(RunError::PeersMissing {
                    timeout_s,
                    readers: readers.max(1),
                    subscribers,
                    publishers,
                });
            }
            sleep_until_ns(now_ns() + 1_000_000);
        }
        Ok(true)
    }

    /// Lockstep: runs `ticks` ticks, each after the previous one's command arrived; fails
    /// when a command does not come within `timeout` (unless a stop was requested).
    pub fn run_lockstep(
        &mut self,
        ticks: u64,
        timeout: Duration,
        shutdown: &Shutdown,
        progress: &impl Progress,
    ) -> Result<Ending, RunError> {
        for k in 0..ticks {
            if shutdown.requested() {
                return Ok(Ending::Interrupted);
            }
            self.tick(0, now_ns())?;
            progress.ticked(self);
            if k + 1 < ticks && !self.wait_for_command(timeout, shutdown)? {
                if shutdown.requested() {
                    return Ok(Ending::Interrupted);
                }
                return Err(RunError::LockstepTimeout {
                    tick: k,
                    timeout_s: timeout.as_secs_f64(),
                });
            }
            if k == 0 {
                progress.first_tick_done();
            }
        }
        Ok(Ending::Completed)
    }

    /// Real time: releases tick k at `start + k · tick` (20 ms from now), spinning the
    /// last `spin_ns` before each release, and takes Command{k} event-driven until the
    /// next release begins (after polling for it in the pacer's window, when paced). A command that has not come by then is the next tick's miss.
    pub fn run_realtime(
        &mut self,
        ticks: u64,
        spin_ns: u64,
        shutdown: &Shutdown,
        progress: &impl Progress,
    ) -> Result<Ending, RunError> {
        let schedule = TickSchedule::new(now_ns() + 20_000_000, self.tick_ns());
        for k in 0..ticks {
            if shutdown.requested() {
                return Ok(Ending::Interrupted);
            }
            let wake = schedule.wait_for_tick_spinning(k, spin_ns);
            self.tick(schedule.release_ns(k), wake)?;
            progress.ticked(self);
            if k + 1 < ticks {
                let deadline = schedule.release_ns(k + 1).saturating_sub(spin_ns);
                self.poll_for_command(schedule.release_ns(k), deadline)?;
                self.await_command(deadline)?;
            }
            if k == 0 {
                // Once, after Measurement{0} is out and the wait for Command{0} ended: no
                // system call between the publication and the command's arrival stamp.
                progress.first_tick_done();
            }
        }
        Ok(Ending::Completed)
    }
}
