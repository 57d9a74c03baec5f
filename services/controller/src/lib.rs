//! The controller's loop body, as a library so that tests can drive it over real ports:
//! every pending Estimate{k} becomes Command{k} from the configured law, with the tick
//! and stamps carried forward; a non-finite law output is replaced by the safe current
//! and flagged. [`ControllerLoop::serve_pending`] does not allocate.

use skyloop_model::ControlLaw;
use skyloop_runtime::clock::{now_ns, sleep_until_ns};
use skyloop_runtime::ports::{PortError, Receiver, Sender};
use skyloop_shared_types::messages::{
    Command, CommandStatus, Estimate, EstimateStatus, MessageHeader, StepStamps, LAW_NAME_BYTES,
};

/// A delay injected into some commands (test hook).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InjectedDelay {
    /// Delay, µs.
    pub delay_us: u64,
    /// Delay the commands of ticks divisible by this.
    pub every: u64,
}

/// The controller's ports, law and counters.
pub struct ControllerLoop {
    estimates: Receiver<Estimate>,
    commands: Sender<Command>,
    law: Box<dyn ControlLaw>,
    law_name: [u8; LAW_NAME_BYTES],
    safe_current_a: f64,
    inject: Option<InjectedDelay>,
    /// Commands published.
    pub handled: u64,
    /// Law outputs that were not finite.
    pub law_faults: u64,
}

impl ControllerLoop {
    /// Over the given ports, with `law`.
    pub fn new(
        estimates: Receiver<Estimate>,
        commands: Sender<Command>,
        law: Box<dyn ControlLaw>,
        safe_current_a: f64,
        inject: Option<InjectedDelay>,
    ) -> Self {
        let law_name = Command::encode_law_name(law.name());
        Self {
            estimates,
            commands,
            law,
            law_name,
            safe_current_a,
            inject,
            handled: 0,
            law_faults: 0,
        }
    }

    /// The estimate receiver (to block on).
    pub fn input(&self) -> &Receiver<Estimate> {
        &self.estimates
    }

    /// The law's name.
    pub fn law_name(&self) -> &'static str {
        self.law.name()
    }

    /// Turns every pending estimate into a command; returns how many.
    pub fn serve_pending(&mut self) -> Result<usize, PortError> {
        let mut n = 0;
        while let Some(estimate) = self.estimates.try_receive()? {
            let arrival_ns = now_ns();
            let mut flags = 0;
            if estimate.status.flags & EstimateStatus::BAD_INPUT != 0 {
                flags |= CommandStatus::BAD_ESTIMATE;
            }
            let mut currents = self.law.step(&estimate.state);
            if !currents.current_a.iter().all(|c| c.is_finite()) {
                currents.current_a = [self.safe_current_a; 4];
                flags |= CommandStatus::LAW_FAULT;
                self.law_faults += 1;
            }
            if let Some(inject) = self.inject {
                if estimate.header.tick % inject.every.max(1) == 0 {
                    sleep_until_ns(now_ns() + inject.delay_us * 1000);
                }
            }
            let mut header = MessageHeader::following(&estimate.header, arrival_ns);
            header.publish_ns = now_ns();
            self.commands.send(Command {
                header,
                current_a: currents.current_a,
                law_name: self.law_name,
                status: CommandStatus { flags },
                stamps: StepStamps {
                    controller_input_ns: arrival_ns,
                    command_publish_ns: header.publish_ns,
                    ..estimate.stamps
                },
            })?;
            self.handled += 1;
            n += 1;
        }
        Ok(n)
    }
}
