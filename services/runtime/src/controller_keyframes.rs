//! The controller's keyframe service (`<instance>/keyframe/controller`): a publish-
//! subscribe service of [`ControllerKeyframe`] with one publisher (the controller's loop
//! thread) and the loop's readers (the recorder), opened like the loop's topics
//! ([`crate::ports`]) but without a paired event service: the recorder polls, and a
//! notification would cost the loop a system call.
//!
//! A keyframe is ≈ 150 kB, so it is never built on the stack and copied: the publisher
//! loans a sample, zeroes it (all-zero bytes are a valid keyframe) and hands it to the
//! caller to fill in place ([`ControllerKeyframePublisher::publish_with`]), which
//! allocates nothing on the host's side. The subscriber buffers two keyframes and a late
//! one is handed the latest (history 1).
//!
//! The service is opened by the same opener as the observer's
//! ([`crate::keyframes::open_keyframe_factory`]), with history 1.
// The loaned sample is zeroed through a raw pointer and then declared initialised: the
// one unsafe step, sound because every bit pattern of zeros is a valid `ControllerKeyframe`
// (its module documents it and tests it).
#![allow(unsafe_code)]

use crate::keyframes::{create_keyframe_publisher, open_keyframe_factory, KeyframeFactory};
use crate::ports::{Ipc, PortError};
use crate::transfer::{Cause, Operation, TransferError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use skyloop_shared_types::messages::{ControllerKeyframe, Topic};

/// The service's name under `instance`.
pub fn controller_keyframe_service(instance: &str) -> String {
    format!("{instance}/keyframe/controller")
}

/// Keyframes a subscriber buffers (one every 10 s by default; the recorder polls often).
const SUBSCRIBER_KEYFRAMES: usize = 2;

/// Topic reported in transfer errors (the keyframe is the command's companion).
const ERROR_TOPIC: Topic = Topic::Command;

fn open_service(ipc: &Ipc) -> Result<KeyframeFactory<ControllerKeyframe>, PortError> {
    let name = controller_keyframe_service(ipc.names().instance());
    open_keyframe_factory(ipc, &name, SUBSCRIBER_KEYFRAMES, 1)
}

/// The controller's keyframe publisher.
pub struct ControllerKeyframePublisher {
    publisher: Publisher<ipc::Service, ControllerKeyframe, ()>,
    _service: KeyframeFactory<ControllerKeyframe>,
}

impl ControllerKeyframePublisher {
    /// Opens (or creates) the service and its one publisher.
    pub fn open(ipc: &Ipc) -> Result<Self, PortError> {
        let service = open_service(ipc)?;
        let name = controller_keyframe_service(ipc.names().instance());
        let publisher = create_keyframe_publisher(ipc, &service, &name)?;
        Ok(Self {
            publisher,
            _service: service,
        })
    }

    /// Loans a sample, zeroes it, lets `fill` write the keyframe in place and publishes
    /// it. Allocates nothing; `fill` runs on the caller's thread.
    pub fn publish_with(
        &self,
        fill: impl FnOnce(&mut ControllerKeyframe),
    ) -> Result<(), TransferError> {
        let err = |operation, cause| TransferError::new(operation, ERROR_TOPIC, cause);
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(Operation::Loan, Cause::Loan(e)))?;
        let slot = sample.payload_mut();
        // SAFETY: `slot` is valid for writes of one `ControllerKeyframe`; all-zero bytes
        // are a valid `ControllerKeyframe` (see the module's documentation), so the sample
        // is initialised once zeroed.
        let mut sample = unsafe {
            slot.as_mut_ptr().write_bytes(0, 1);
            sample.assume_init()
        };
        fill(sample.payload_mut());
        sample
            .send()
            .map_err(|e| err(Operation::Send, Cause::Send(e)))?;
        Ok(())
    }
}

/// A reader of the controller's keyframes (the recorder, tests).
pub struct ControllerKeyframeSubscriber {
    subscriber: Subscriber<ipc::Service, ControllerKeyframe, ()>,
    _service: KeyframeFactory<ControllerKeyframe>,
}

impl ControllerKeyframeSubscriber {
    /// Opens (or creates) the service and a subscriber.
    pub fn open(ipc: &Ipc) -> Result<Self, PortError> {
        let service = open_service(ipc)?;
        let subscriber = service
            .subscriber_builder()
            .create()
            .map_err(|e| PortError::Port {
                service: controller_keyframe_service(ipc.names().instance()),
                detail: format!("{e:?}"),
            })?;
        Ok(Self {
            subscriber,
            _service: service,
        })
    }

    /// Copies the next keyframe into `out`; false when none is waiting.
    pub fn try_receive_into(&self, out: &mut ControllerKeyframe) -> Result<bool, TransferError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => {
                *out = *sample.payload();
                Ok(true)
            }
            Ok(None) => Ok(false),
            Err(e) => Err(TransferError::new(
                Operation::Receive,
                ERROR_TOPIC,
                Cause::Receive(e),
            )),
        }
    }
}
