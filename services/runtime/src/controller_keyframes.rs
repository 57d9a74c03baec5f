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
//! This is the controller side's own minimal opener; the observer side opens its keyframe
//! service the same way (one generic opener will replace both).
// The loaned sample is zeroed through a raw pointer and then declared initialised: the
// one unsafe step, sound because every bit pattern of zeros is a valid `ControllerKeyframe`
// (its module documents it and tests it).
#![allow(unsafe_code)]

use crate::ports::{Ipc, PortError, MAX_READERS, MAX_WRITERS};
use crate::transfer::{Cause, Operation, TransferError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use skyloop_shared_types::messages::{ControllerKeyframe, Topic};

/// The service's name under `instance`.
pub fn controller_keyframe_service(instance: &str) -> String {
    format!("{instance}/keyframe/controller")
}

/// Keyframes a subscriber buffers (one every 10 s by default; the recorder polls often).
const SUBSCRIBER_KEYFRAMES: usize = 2;

/// Topic reported in transfer errors (the keyframe is the command's companion).
const ERROR_TOPIC: Topic = Topic::Command;

fn open_service(
    ipc: &Ipc,
) -> Result<PubSubFactory<ipc::Service, ControllerKeyframe, ()>, PortError> {
    let name = controller_keyframe_service(ipc.names().instance());
    let service_name = ServiceName::new(&name).map_err(|e| PortError::Service {
        service: name.clone(),
        detail: format!("{e:?}"),
    })?;
    let factory = ipc
        .node()
        .service_builder(&service_name)
        .publish_subscribe::<ControllerKeyframe>()
        .max_publishers(MAX_WRITERS)
        .max_subscribers(MAX_READERS)
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(SUBSCRIBER_KEYFRAMES)
        .subscriber_max_borrowed_samples(1)
        .history_size(1)
        .open_or_create()
        .map_err(|e| {
            let detail = format!("{e:?}");
            if detail.contains("IncompatibleTypes") {
                PortError::IncompatibleTypes {
                    service: name.clone(),
                    type_name: std::any::type_name::<ControllerKeyframe>(),
                }
            } else {
                ipc.unusable_service(&name, detail)
            }
        })?;
    let found = factory.static_config().max_publishers();
    if found != MAX_WRITERS {
        return Err(ipc.foreign_service(&name, "publishers", found, MAX_WRITERS));
    }
    Ok(factory)
}

/// The controller's keyframe publisher.
pub struct ControllerKeyframePublisher {
    publisher: Publisher<ipc::Service, ControllerKeyframe, ()>,
    _service: PubSubFactory<ipc::Service, ControllerKeyframe, ()>,
}

impl ControllerKeyframePublisher {
    /// Opens (or creates) the service and its one publisher.
    pub fn open(ipc: &Ipc) -> Result<Self, PortError> {
        let service = open_service(ipc)?;
        let name = controller_keyframe_service(ipc.names().instance());
        let publisher = service.publisher_builder().create().map_err(|e| {
            let detail = format!("{e:?}");
            if detail.contains("ExceedsMaxSupported") {
                PortError::SecondWriter {
                    service: name.clone(),
                    instance: ipc.names().instance().to_string(),
                }
            } else {
                PortError::Port {
                    service: name.clone(),
                    detail,
                }
            }
        })?;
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
    _service: PubSubFactory<ipc::Service, ControllerKeyframe, ()>,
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
