//! The taps of the keyframe topics (`/keyframe/observer`, `/keyframe/controller`): the
//! snapshots the observer and the controller publish at keyframe ticks, which a replay
//! starts from. A keyframe of tick k (the state after tick k) is written with the ticks
//! of its tick, so a segment cut at k starts with the measurement of tick k and the
//! keyframe of tick k: a replay of the segment alone starts after that keyframe, and the
//! replay counts tick k as the keyframe's context, not as a tick it left out. Keyframes
//! come every `keyframe_every_ticks` ticks, not every tick, so the writer does not follow
//! their ticks for gaps.

use crate::taps::{DataMessage, Outlet, Tap, TappedMessage};
use skyloop_recording::{Recordable, RecordingError, RecordingWriter};
use skyloop_runtime::controller_keyframes::ControllerKeyframeSubscriber;
use skyloop_runtime::keyframes::{open_keyframe_subscriber, KeyframeSubscriber};
use skyloop_runtime::ports::{Ipc, PortError};
use skyloop_runtime::transfer::{Operation, TransferError};
use skyloop_shared_types::messages::{ControllerKeyframe, ObserverKeyframe, Topic};

/// A keyframe as the writer sees it (boxed: 38 kB and 150 kB).
struct KeyframeMessage<M>(Box<M>);

impl<M: Recordable + Send> DataMessage for KeyframeMessage<M> {
    fn tick(&self) -> u64 {
        Recordable::tick(&*self.0)
    }

    fn every_tick(&self) -> bool {
        false
    }

    fn topic(&self) -> &'static str {
        M::TOPIC
    }

    fn write(&self, writer: &mut RecordingWriter, log_time_ns: u64) -> Result<(), RecordingError> {
        writer.write(&*self.0, log_time_ns)
    }

    fn json_bytes(&self) -> u64 {
        crate::taps::json_bytes(&self.0.to_record())
    }

    fn schema_bytes(&self) -> u64 {
        crate::taps::json_bytes(&skyloop_recording::records::json_schema::<M>())
    }
}

/// Hands keyframe `k` to the writer (a writer that has gone takes nothing: the drain goes
/// on emptying the subscriber).
fn hand_over<M: Recordable + Send + 'static>(outlet: &Outlet<'_>, k: Box<M>) {
    let message: Box<dyn DataMessage> = Box::new(KeyframeMessage(k));
    outlet.hand_over(TappedMessage::Data(message));
}

struct ObserverKeyframeTap {
    rx: KeyframeSubscriber<ObserverKeyframe>,
}

/// The tap of the observer's keyframes.
pub fn observer_keyframe_tap(ipc: &Ipc) -> Result<Box<dyn Tap>, PortError> {
    Ok(Box::new(ObserverKeyframeTap {
        rx: open_keyframe_subscriber::<ObserverKeyframe>(ipc, "observer")?,
    }))
}

impl Tap for ObserverKeyframeTap {
    fn drain(&self, outlet: &Outlet<'_>) -> Result<(), TransferError> {
        loop {
            let taken = self
                .rx
                .take_with(|k| Box::new(*k))
                .map_err(|e| TransferError::new(Operation::Receive, Topic::Estimate, e.cause))?;
            match taken {
                Some(k) => hand_over(outlet, k),
                None => return Ok(()),
            }
        }
    }
}

struct ControllerKeyframeTap {
    rx: ControllerKeyframeSubscriber,
}

/// The tap of the controller's keyframes.
pub fn controller_keyframe_tap(ipc: &Ipc) -> Result<Box<dyn Tap>, PortError> {
    Ok(Box::new(ControllerKeyframeTap {
        rx: ControllerKeyframeSubscriber::open(ipc)?,
    }))
}

impl Tap for ControllerKeyframeTap {
    fn drain(&self, outlet: &Outlet<'_>) -> Result<(), TransferError> {
        loop {
            // Received straight into the heap: 150 kB does not go on the stack.
            let mut k: Box<ControllerKeyframe> = Box::new(ControllerKeyframe::EMPTY);
            if !self.rx.try_receive_into(&mut k)? {
                return Ok(());
            }
            hand_over(outlet, k);
        }
    }
}
