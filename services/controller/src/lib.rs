//! The controller: turns every Estimate{k} into Command{k} with the running control law,
//! a plugin that can be replaced while the loop runs (issue 6).
//!
//! - [`ControllerLoop`] is the real-time body (as a library, so that tests drive it over
//!   real ports): estimate in, [`LawRunner::step`], command out, with the tick and stamps
//!   carried forward. It does not allocate.
//! - [`law_runner`] installs swapped laws at tick boundaries, keeps the previous law warm,
//!   falls back on faults within the same tick, and limits the slew after a change.
//! - [`keyframe`] captures the runner's state at keyframe ticks (after the command was
//!   sent; published on the controller's keyframe service) and restores a runner from one
//!   ([`law_state`]: a law's own state; [`law_identity`]: which law it is).
//! - [`manager`] (an ordinary thread) serves `skyloop law`, loads and validates laws
//!   ([`law_loader`]), and destroys retired instances; it publishes the law history as
//!   events ([`law_events`]); [`swap_channels`] (with
//!   [`atomic_slot`]) are the wait-free channels between the two.

pub mod active_law;
pub mod args;
pub mod atomic_slot;
pub mod in_process;
pub mod keyframe;
pub mod law_bench;
pub mod law_events;
pub mod law_history;
pub mod law_identity;
pub mod law_loader;
pub mod law_runner;
pub mod law_spec;
pub mod law_state;
pub mod manager;
pub mod service;
pub mod swap_channels;

pub use law_runner::{ForcedFault, LawRunner};

use skyloop_law_abi::LawInput;
use skyloop_runtime::clock::{now_ns, sleep_until_ns};
use skyloop_runtime::controller_keyframes::ControllerKeyframePublisher;
use skyloop_runtime::ports::{Receiver, Sender, TransferError};
use skyloop_runtime::skeleton::InputStamps;
use skyloop_runtime::stats::{LoopSample, StatsFeed};
use skyloop_shared_types::messages::{
    Command, CommandStatus, Estimate, EstimateStatus, MessageHeader, StepStamps,
};
use skyloop_shared_types::timing::StepTiming;

/// A delay injected into some commands (test hook).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InjectedDelay {
    /// Delay, µs.
    pub delay_us: u64,
    /// Delay the commands of ticks divisible by this.
    pub every: u64,
}

/// The controller's ports, law runner and counters.
pub struct ControllerLoop {
    estimates: Receiver<Estimate>,
    commands: Sender<Command>,
    laws: LawRunner,
    inject: Option<InjectedDelay>,
    /// Where each command's stamps and law go for the stats thread (none in tests).
    stats: Option<StatsFeed>,
    /// Where keyframes go, and every how many ticks (none in tests).
    keyframes: Option<(ControllerKeyframePublisher, u64)>,
    /// Keyframes published.
    pub keyframes_published: u64,
    /// Keyframes that could not be published (no sample to loan): the recording has a
    /// longer span without one; the loop goes on.
    pub keyframes_lost: u64,
    /// Commands published.
    pub handled: u64,
    /// The tick of the latest command published.
    pub last_tick: Option<u64>,
    /// Release and publish stamps of the latest estimate served (for the pacer).
    pub last_input: Option<InputStamps>,
}

impl ControllerLoop {
    /// Over the given ports, with `laws`.
    pub fn new(
        estimates: Receiver<Estimate>,
        commands: Sender<Command>,
        laws: LawRunner,
        inject: Option<InjectedDelay>,
    ) -> Self {
        Self {
            estimates,
            commands,
            laws,
            inject,
            stats: None,
            keyframes: None,
            keyframes_published: 0,
            keyframes_lost: 0,
            handled: 0,
            last_tick: None,
            last_input: None,
        }
    }

    /// Hands every published command's stamps and law to `feed` (wait-free, no
    /// allocation).
    pub fn with_stats_feed(mut self, feed: StatsFeed) -> Self {
        self.stats = Some(feed);
        self
    }

    /// Publishes a keyframe ([`keyframe::capture`]) on `publisher` after the command of
    /// every tick divisible by `every_ticks` (0: none).
    pub fn with_keyframes(
        mut self,
        publisher: ControllerKeyframePublisher,
        every_ticks: u64,
    ) -> Self {
        self.keyframes = Some((publisher, every_ticks));
        self
    }

    /// The estimate receiver (to block on).
    pub fn input(&self) -> &Receiver<Estimate> {
        &self.estimates
    }

    /// The law runner (counters).
    pub fn laws(&self) -> &LawRunner {
        &self.laws
    }

    /// Turns every pending estimate into a command; returns how many.
    pub fn serve_pending(&mut self) -> Result<usize, TransferError> {
        let mut n = 0;
        while let Some(estimate) = self.estimates.try_receive()? {
            let arrival_ns = now_ns();
            let mut command = command_for(&mut self.laws, &estimate, arrival_ns, None);
            if let Some(inject) = self.inject {
                if estimate.header.tick % inject.every.max(1) == 0 {
                    sleep_until_ns(now_ns() + inject.delay_us * 1000);
                }
            }
            command.header.publish_ns = now_ns();
            command.stamps.command_publish_ns = command.header.publish_ns;
            self.commands.send(command)?;
            let tick = command.header.tick;
            if let Some((publisher, every_ticks)) = &self.keyframes {
                if keyframe::is_keyframe_tick(tick, *every_ticks) {
                    let laws = &mut self.laws;
                    match publisher.publish_with(|k| keyframe::capture(laws, tick, k)) {
                        Ok(()) => self.keyframes_published += 1,
                        Err(_) => self.keyframes_lost += 1,
                    }
                }
            }
            if let Some(feed) = &mut self.stats {
                feed.push(LoopSample {
                    law_name: command.law_name,
                    law_generation: self.laws.current_generation(),
                    ..LoopSample::timing(StepTiming {
                        tick: command.header.tick,
                        stamps: command.stamps,
                        command_arrival_ns: 0,
                    })
                });
            }
            self.handled += 1;
            self.last_tick = Some(command.header.tick);
            self.last_input = Some(InputStamps {
                release_ns: estimate.header.release_ns,
                publish_ns: estimate.header.publish_ns,
            });
            n += 1;
        }
        Ok(n)
    }
}

/// Command{k} for Estimate{k}, taken at `arrival_ns`, with its publish stamps still 0:
/// what the loop publishes, and what `skyloop replay` recomputes from a recording
/// (`forced`: a recorded timing fault to re-enact, see [`LawRunner::step_with`]).
pub fn command_for(
    laws: &mut LawRunner,
    estimate: &Estimate,
    arrival_ns: u64,
    forced: Option<ForcedFault>,
) -> Command {
    let input = LawInput::new(
        estimate.header.tick,
        estimate.header.sim_time_ns as f64 * 1e-9,
        &estimate.state,
    );
    let step = laws.step_with(&input, forced);
    let mut flags = step.flags;
    if estimate.status.flags & EstimateStatus::BAD_INPUT != 0 {
        flags |= CommandStatus::BAD_ESTIMATE;
    }
    Command {
        header: MessageHeader::following(&estimate.header, arrival_ns),
        current_a: step.current_a,
        law_name: step.law_name,
        status: CommandStatus { flags },
        stamps: StepStamps {
            controller_input_ns: arrival_ns,
            ..estimate.stamps
        },
    }
}
