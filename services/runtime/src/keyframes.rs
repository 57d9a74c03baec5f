//! The keyframe services: one publish-subscribe service per producer
//! (`<instance>/keyframe/observer`, `<instance>/keyframe/controller`), on which the
//! producer's loop thread publishes a snapshot of its state at every keyframe tick, after
//! its output for that tick, for the recorder beside the loop.
//!
//! A keyframe is large (tens of kB) and rare (every `keyframe_every_s`), so it is not
//! one of the loop's [`Topic`](skyloop_shared_types::messages::Topic)s: it has no event
//! service (its reader polls: no notification, no system call on the loop's path), a
//! short subscriber buffer and no history. It is written in place into the loaned
//! sample — zeroed, then filled by the producer ([`KeyframePublisher::publish_with`]) —
//! so that neither a copy nor a heap allocation of the snapshot is made; what iceoryx2
//! itself allocates per loan is what every send pays. Like a topic, a keyframe service
//! admits one writer ([`MAX_WRITERS`]) and [`MAX_READERS`] readers.

use crate::ports::{Ipc, Message, PortError, MAX_READERS, MAX_WRITERS};
use crate::transfer::{Cause, Operation};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use skyloop_shared_types::messages::{ObserverKeyframe, ServiceNames};
use std::fmt::Debug;

/// Keyframes a subscriber buffers (older ones are overwritten): a reader polls far more
/// often than keyframes come, and each one is tens of kB in every reader's buffer.
pub const KEYFRAME_BUFFER: usize = 2;

/// A keyframe message: a loop message of which all-zero bytes are a valid value, so that
/// a loaned sample can be zeroed and then filled in place.
///
/// # Safety
///
/// Every field (recursively) must be an integer, a float or an array of them: no `bool`,
/// no enum, no reference or pointer, nothing with a niche.
#[allow(unsafe_code)]
pub unsafe trait Keyframe: Message {}

// SAFETY: ObserverKeyframe is `#[repr(C)]` of u32, u64, f64 and arrays of them only
// (shared-types/src/messages/observer_keyframe.rs); all zeros is a valid value of each.
#[allow(unsafe_code)]
unsafe impl Keyframe for ObserverKeyframe {}

/// The keyframe service of `producer` (`observer`, `controller`) in `names`' instance.
pub fn keyframe_service_name(names: &ServiceNames, producer: &str) -> String {
    format!("{}/keyframe/{producer}", names.instance())
}

/// A keyframe that could not be published or received: `operation` on `producer`'s
/// keyframe service, because of `cause`. Small and `Copy`: made on the loop thread
/// without allocating, formatted only where it is reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{} of a keyframe of the {producer} failed: {cause}", operation.name())]
pub struct KeyframeTransferError {
    /// What was attempted.
    pub operation: Operation,
    /// The producer of the keyframes.
    pub producer: &'static str,
    /// Why it failed.
    pub cause: Cause,
}

pub(crate) type KeyframeFactory<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;

/// Opens (or creates) `producer`'s keyframe service of `T` on `ipc`'s node.
fn keyframe_service<T: Keyframe>(
    ipc: &Ipc,
    producer: &str,
) -> Result<(KeyframeFactory<T>, String), PortError> {
    let name = keyframe_service_name(ipc.names(), producer);
    let factory = open_keyframe_factory::<T>(ipc, &name, KEYFRAME_BUFFER, 0)?;
    Ok((factory, name))
}

/// Opens (or creates) the keyframe service `name` of `T`: one writer, the loop's readers,
/// `buffer` keyframes per subscriber (the oldest overwritten), `history` of them handed to
/// a late subscriber. A service of another type, or opened by something else with other
/// limits, is refused naming it.
pub(crate) fn open_keyframe_factory<T: Message>(
    ipc: &Ipc,
    name: &str,
    buffer: usize,
    history: usize,
) -> Result<KeyframeFactory<T>, PortError> {
    let service_name = ServiceName::new(name).map_err(|e| PortError::Service {
        service: name.to_string(),
        detail: format!("{e:?}"),
    })?;
    let factory = ipc
        .node()
        .service_builder(&service_name)
        .publish_subscribe::<T>()
        .max_publishers(MAX_WRITERS)
        .max_subscribers(MAX_READERS)
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(buffer)
        .subscriber_max_borrowed_samples(1)
        .history_size(history)
        .open_or_create()
        .map_err(|e| {
            let detail = format!("{e:?}");
            if detail.contains("IncompatibleTypes") {
                PortError::IncompatibleTypes {
                    service: name.to_string(),
                    type_name: std::any::type_name::<T>(),
                }
            } else {
                ipc.unusable_service(name, detail)
            }
        })?;
    let found = factory.static_config().max_publishers();
    if found != MAX_WRITERS {
        return Err(ipc.foreign_service(name, "publishers", found, MAX_WRITERS));
    }
    Ok(factory)
}

/// The one publisher of the keyframe service `name` (a second one is a
/// [`PortError::SecondWriter`]).
pub(crate) fn create_keyframe_publisher<T: Message>(
    ipc: &Ipc,
    factory: &KeyframeFactory<T>,
    name: &str,
) -> Result<Publisher<ipc::Service, T, ()>, PortError> {
    factory.publisher_builder().create().map_err(|e| {
        let detail = format!("{e:?}");
        if detail.contains("ExceedsMaxSupported") {
            PortError::SecondWriter {
                service: name.to_string(),
                instance: ipc.names().instance().to_string(),
            }
        } else {
            PortError::Port {
                service: name.to_string(),
                detail,
            }
        }
    })
}

/// The writer of `producer`'s keyframes of `T` (the service's one publisher: a second
/// one is a [`PortError::SecondWriter`]).
pub fn open_keyframe_publisher<T: Keyframe>(
    ipc: &Ipc,
    producer: &'static str,
) -> Result<KeyframePublisher<T>, PortError> {
    let (factory, name) = keyframe_service::<T>(ipc, producer)?;
    let publisher = create_keyframe_publisher(ipc, &factory, &name)?;
    Ok(KeyframePublisher {
        publisher,
        factory,
        producer,
    })
}

/// A reader of `producer`'s keyframes of `T` (polling: keyframe services have no event).
pub fn open_keyframe_subscriber<T: Keyframe>(
    ipc: &Ipc,
    producer: &'static str,
) -> Result<KeyframeSubscriber<T>, PortError> {
    let (factory, name) = keyframe_service::<T>(ipc, producer)?;
    let subscriber = factory
        .subscriber_builder()
        .create()
        .map_err(|e| PortError::Port {
            service: name,
            detail: format!("{e:?}"),
        })?;
    Ok(KeyframeSubscriber {
        subscriber,
        producer,
    })
}

/// Publishes keyframes of `T`, written in place.
pub struct KeyframePublisher<T: Keyframe> {
    publisher: Publisher<ipc::Service, T, ()>,
    factory: KeyframeFactory<T>,
    producer: &'static str,
}

impl<T: Keyframe> KeyframePublisher<T> {
    /// Loans a sample, zeroes it, lets `fill` write the keyframe into it and publishes it.
    /// No copy of the keyframe and no allocation beyond iceoryx2's own per loan, not even
    /// when it fails.
    #[allow(unsafe_code)]
    pub fn publish_with(&self, fill: impl FnOnce(&mut T)) -> Result<(), KeyframeTransferError> {
        let err = |operation, cause| KeyframeTransferError {
            operation,
            producer: self.producer,
            cause,
        };
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(Operation::Loan, Cause::Loan(e)))?;
        let slot = sample.payload_mut();
        // SAFETY: `slot` is valid for writes of one T (the loaned payload); `T: Keyframe`
        // promises that all-zero bytes are a valid T, so after the write it is initialised.
        let keyframe = unsafe {
            slot.as_mut_ptr().write_bytes(0, 1);
            slot.assume_init_mut()
        };
        fill(keyframe);
        // SAFETY: the payload was initialised above (zeroed, then written by `fill`).
        let sample = unsafe { sample.assume_init() };
        sample
            .send()
            .map_err(|e| err(Operation::Send, Cause::Send(e)))?;
        Ok(())
    }

    /// Readers connected to the service.
    pub fn subscribers(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }
}

/// Reads keyframes of `T` by polling.
pub struct KeyframeSubscriber<T: Keyframe> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    producer: &'static str,
}

impl<T: Keyframe> KeyframeSubscriber<T> {
    /// The oldest waiting keyframe handed to `read` in place (no copy), and what `read`
    /// returned; `None` when none waits.
    pub fn take_with<R>(
        &self,
        read: impl FnOnce(&T) -> R,
    ) -> Result<Option<R>, KeyframeTransferError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(read(&sample))),
            Ok(None) => Ok(None),
            Err(e) => Err(KeyframeTransferError {
                operation: Operation::Receive,
                producer: self.producer,
                cause: Cause::Receive(e),
            }),
        }
    }
}

impl<T: Keyframe> Debug for KeyframeSubscriber<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "KeyframeSubscriber({})", self.producer)
    }
}

impl<T: Keyframe> Debug for KeyframePublisher<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "KeyframePublisher({})", self.producer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ports::remove_instance_leftovers;
    use skyloop_shared_types::messages::{KeyframeEstimator, OBSERVER_KEYFRAME_FORMAT};

    #[test]
    fn a_keyframe_written_in_place_reaches_a_reader_whole_and_a_second_writer_is_refused() {
        let instance = format!("kfsvc{}", std::process::id());
        {
            let writer = Ipc::new(&instance, "kf-writer").unwrap();
            let reader = Ipc::new(&instance, "kf-reader").unwrap();
            let publisher = open_keyframe_publisher::<ObserverKeyframe>(&writer, "observer")
                .expect("the publisher");
            let subscriber = open_keyframe_subscriber::<ObserverKeyframe>(&reader, "observer")
                .expect("the subscriber");
            assert_eq!(publisher.subscribers(), 1);
            assert!(subscriber.take_with(|_| ()).unwrap().is_none());
            for tick in [0u64, 10_000] {
                publisher
                    .publish_with(|k| {
                        k.format = OBSERVER_KEYFRAME_FORMAT;
                        k.kind = KeyframeEstimator::Ekf.code();
                        k.tick = tick;
                        k.kalman.state[67] = 1.5 + tick as f64;
                        k.covariance.upper[2345] = -2.0;
                    })
                    .unwrap();
            }
            for tick in [0u64, 10_000] {
                let got = subscriber
                    .take_with(|k| (k.tick, k.kind, k.kalman.state, k.covariance.upper[2345]))
                    .unwrap()
                    .expect("a keyframe");
                assert_eq!(got.0, tick);
                assert_eq!(got.1, KeyframeEstimator::Ekf.code());
                assert_eq!(got.2[67], 1.5 + tick as f64);
                assert!(got.2[..67].iter().all(|&v| v == 0.0), "zeroed");
                assert_eq!(got.3, -2.0);
            }
            let other = Ipc::new(&instance, "kf-second").unwrap();
            match open_keyframe_publisher::<ObserverKeyframe>(&other, "observer") {
                Err(PortError::SecondWriter { service, .. }) => {
                    assert_eq!(service, format!("{instance}/keyframe/observer"));
                }
                other => panic!("a second writer: {other:?}"),
            }
        }
        remove_instance_leftovers(&instance).unwrap();
    }
}
