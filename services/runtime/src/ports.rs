//! iceoryx2 node and ports of one loop instance, with an explicit configuration: the
//! instance's file prefix isolates it from every other instance and test, no config file
//! is read, and dead nodes of crashed processes are reclaimed when a node is created or a
//! service opened.
//!
//! A [`Sender`] is a publisher plus the notifier of the paired event service; a
//! [`Receiver`] is a subscriber plus a listener, because a listener — not a subscriber — is
//! what a process can block on (docs/design.md §6). `send` publishes then notifies; `wait`
//! blocks until a notification or a timeout, without spinning.
//!
//! iceoryx2 keeps its node and service files under its root path (`/tmp/iceoryx2/` by
//! default) and the shared memory in /dev/shm. [`IPC_ROOT_ENV`] (`SKYLOOP_IPC_ROOT`)
//! moves the root path, for every process that goes through [`instance_config`] — the
//! services and the `skyloop` CLI — so that units with `PrivateTmp=yes` still meet.
//!
//! One writer per topic (issue 12): every data service admits one publisher and its event
//! service one notifier ([`MAX_WRITERS`]), and a service found with other limits is
//! refused. A [`Receiver`] also checks each sample's origin (iceoryx2's unique publisher
//! id in the sample header): it follows one writer, and a sample from another publisher
//! while that writer is still connected is dropped and counted ([`Receiver::foreign`]).
//! Before a node is created, the root and every file under the instance's names are
//! audited ([`crate::guard`]).

use crate::guard::file_audit;
use crate::guard::ipc_root::IpcRoot;
use crate::guard::GuardError;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use skyloop_shared_types::messages::{ServiceNames, Topic};
use std::cell::Cell;
use std::ffi::OsStr;
use std::fmt::Debug;
use std::path::PathBuf;
use std::time::Duration;

pub use crate::guard::ipc_root::IPC_ROOT_ENV;
pub use crate::transfer::{Cause, Operation, TransferError};

/// Publishers a data service admits, and notifiers its event service: one. Every topic
/// has exactly one writer; a second one fails at port creation. A restarted writer gets
/// the slot of its dead predecessor, whose port iceoryx2 reclaims when the successor's
/// node is created and when it opens the service.
pub const MAX_WRITERS: usize = 1;
/// Subscribers a data service admits, and listeners its event service: the loop's own
/// reader, the readers beside it (recorder, telemetry bridge, harness, tests) and one
/// restarting process whose predecessor is not yet reclaimed.
pub const MAX_READERS: usize = 8;
/// Samples a subscriber buffers; older ones are overwritten (safe overflow). 256 ms at
/// 1 kHz: the VM's stalls reach tens of milliseconds, and a stateful observer that lost a
/// measurement would no longer be replayed exactly by the in-process simulator.
pub const SUBSCRIBER_BUFFER: usize = 256;
/// Events an event-topic subscriber buffers, and the history a new one is handed (the
/// latest events): an event is rare and large (a [`ServiceEvent`](
/// skyloop_shared_types::messages::ServiceEvent) is ≈ 33 kB), so the data service of an
/// event topic stays a few MB ([`MAX_READERS`] × (buffer + borrowed) + history samples).
pub const EVENT_LOG_DEPTH: usize = 16;
/// Samples an event-topic subscriber may hold at once: it copies each one out.
const EVENT_LOG_BORROWED: usize = 1;

/// Errors setting up the ports (rich: they name files and give advice). A per-tick
/// transfer returns the small, copyable [`TransferError`] instead.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    /// The instance name is not usable.
    #[error("{0}")]
    InvalidInstance(String),
    /// The iceoryx2 root, a file under the instance's names or the instance's claim
    /// cannot be used.
    #[error(transparent)]
    Guard(#[from] GuardError),
    /// The node could not be created.
    #[error("cannot create the iceoryx2 node `{node}`: {detail}")]
    Node {
        /// Node name.
        node: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A service exists with another message type (a process from another build).
    #[error(
        "service `{service}` exists with a different message type than `{type_name}`: \
         the processes of this loop were built from different versions"
    )]
    IncompatibleTypes {
        /// Service name.
        service: String,
        /// Our type name.
        type_name: &'static str,
    },
    /// A service exists with limits other than the loop's (made by another program or an
    /// older skyloop), so that it would admit a second writer.
    #[error(
        "service `{service}` admits {found} {what} where the loop allows {allowed}: it was \
         created by another program or another skyloop version; stop every process of the \
         instance and run `skyloop cleanup --instance {instance}`"
    )]
    ForeignService {
        /// Service name.
        service: String,
        /// The instance.
        instance: String,
        /// What the limit counts (`publishers`, `notifiers`, `servers`).
        what: &'static str,
        /// The service's limit.
        found: usize,
        /// Ours.
        allowed: usize,
    },
    /// The topic already has its one writer.
    #[error(
        "`{service}` already has its writer (one publisher per topic): another process of \
         instance `{instance}` publishes it; refusing to become a second one"
    )]
    SecondWriter {
        /// Service name.
        service: String,
        /// The instance.
        instance: String,
    },
    /// A service could not be opened or created.
    #[error("cannot open service `{service}`: {detail}")]
    Service {
        /// Service name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A port could not be created.
    #[error("cannot create a port on `{service}`: {detail}")]
    Port {
        /// Service name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A law-control request or reply could not be sent or received (an ordinary
    /// thread's request-response, not the loop's per-tick transfer).
    #[error("{operation} on `{service}` failed: {detail}")]
    Request {
        /// What was attempted.
        operation: &'static str,
        /// Service name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
}

/// A message type of the loop.
pub trait Message: Debug + Copy + ZeroCopySend + 'static {}
impl<T: Debug + Copy + ZeroCopySend + 'static> Message for T {}

/// The node of one service process in one loop instance.
pub struct Ipc {
    node: Node<ipc::Service>,
    names: ServiceNames,
    root: IpcRoot,
}

/// The iceoryx2 configuration of `instance`: its own file prefix, dead-node cleanup on,
/// and the root directory of [`IPC_ROOT_ENV`] when it is set.
pub fn instance_config(names: &ServiceNames) -> Result<Config, PortError> {
    instance_config_for(names, &IpcRoot::from_env()?)
}

/// The iceoryx2 root directory that [`IPC_ROOT_ENV`] asks for, validated; `None` when the
/// variable is unset or empty.
pub fn ipc_root_from_env() -> Result<Option<PathBuf>, PortError> {
    ipc_root_from(std::env::var_os(IPC_ROOT_ENV).as_deref())
}

/// Validates a value of [`IPC_ROOT_ENV`]: `None` or empty is no override; anything else
/// must be an absolute path to an existing directory.
pub fn ipc_root_from(value: Option<&OsStr>) -> Result<Option<PathBuf>, PortError> {
    let root = IpcRoot::from_value(value)?;
    Ok(root.is_explicit().then(|| root.path().to_path_buf()))
}

/// [`instance_config`] with an explicit iceoryx2 root directory instead of the
/// environment's (`None`: iceoryx2's default, `/tmp/iceoryx2/`).
pub fn instance_config_in(
    names: &ServiceNames,
    root: Option<&std::path::Path>,
) -> Result<Config, PortError> {
    instance_config_for(names, &IpcRoot::at(root)?)
}

fn instance_config_for(names: &ServiceNames, root: &IpcRoot) -> Result<Config, PortError> {
    let mut config = Config::default();
    if root.is_explicit() {
        let text = root.iceoryx_text()?;
        let path = iceoryx2::prelude::Path::new(text.as_bytes()).map_err(|e| {
            GuardError::InvalidRootVariable {
                variable: IPC_ROOT_ENV,
                value: root.path().display().to_string(),
                reason: format!("not accepted by iceoryx2: {e:?}"),
            }
        })?;
        config.global.set_root_path(&path);
    }
    let prefix = names.iceoryx_prefix();
    config.global.prefix = FileName::new(prefix.as_bytes())
        .map_err(|e| PortError::InvalidInstance(format!("{prefix}: {e:?}")))?;
    config.global.node.cleanup_dead_nodes_on_creation = true;
    config.global.node.cleanup_dead_nodes_on_destruction = true;
    config.global.service.cleanup_dead_nodes_on_open = true;
    Ok(config)
}

impl Ipc {
    /// Creates the node `node_name` in `instance` (iceoryx2's root directory from
    /// [`IPC_ROOT_ENV`] when it is set).
    pub fn new(instance: &str, node_name: &str) -> Result<Self, PortError> {
        Self::new_at(instance, node_name, &IpcRoot::from_env()?)
    }

    /// Creates the node `node_name` in `instance` with an explicit iceoryx2 root directory
    /// (`None`: iceoryx2's default), whatever the environment says.
    pub fn new_in(
        instance: &str,
        node_name: &str,
        root: Option<&std::path::Path>,
    ) -> Result<Self, PortError> {
        Self::new_at(instance, node_name, &IpcRoot::at(root)?)
    }

    /// Creates the node under `root`, after the root's StrictModes check and the audit of
    /// every file under the instance's names ([`crate::guard`]).
    pub fn new_at(instance: &str, node_name: &str, root: &IpcRoot) -> Result<Self, PortError> {
        set_log_level_from_env_or(LogLevel::Warn);
        let names = ServiceNames::new(instance).map_err(PortError::InvalidInstance)?;
        root.prepare()?;
        file_audit::audit(instance, root.path(), &names.iceoryx_prefix())?;
        let config = instance_config_for(&names, root)?;
        let node_err = |detail: String| PortError::Node {
            node: node_name.to_string(),
            detail,
        };
        let name = NodeName::new(node_name).map_err(|e| node_err(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| node_err(format!("{e:?}")))?;
        file_audit::tighten_global_management(&names.iceoryx_prefix());
        Ok(Self {
            node,
            names,
            root: root.clone(),
        })
    }

    /// The instance's service names.
    pub fn names(&self) -> &ServiceNames {
        &self.names
    }

    /// The iceoryx2 node, for services beyond the loop's topics (the law-control
    /// request-response service of [`crate::law_control`]).
    pub(crate) fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// A [`PortError::ForeignService`] for `service`.
    pub(crate) fn foreign_service(
        &self,
        service: &str,
        what: &'static str,
        found: usize,
        allowed: usize,
    ) -> PortError {
        PortError::ForeignService {
            service: service.to_string(),
            instance: self.names.instance().to_string(),
            what,
            found,
            allowed,
        }
    }

    fn data_service<T: Message>(
        &self,
        topic: Topic,
        max_publishers: usize,
    ) -> Result<(PubSubFactory<ipc::Service, T, ()>, String), PortError> {
        let name = self.names.data(topic);
        let service_name = ServiceName::new(&name).map_err(|e| PortError::Service {
            service: name.clone(),
            detail: format!("{e:?}"),
        })?;
        let builder = self
            .node
            .service_builder(&service_name)
            .publish_subscribe::<T>()
            .max_publishers(max_publishers)
            .max_subscribers(MAX_READERS)
            .enable_safe_overflow(true);
        // A data topic keeps no history (a tick's message is stale at once); an event
        // topic hands a late reader the latest events.
        let builder = if topic.is_event_log() {
            builder
                .subscriber_max_buffer_size(EVENT_LOG_DEPTH)
                .subscriber_max_borrowed_samples(EVENT_LOG_BORROWED)
                .history_size(EVENT_LOG_DEPTH)
        } else {
            builder
                .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
                .history_size(0)
        };
        let factory = builder.open_or_create().map_err(|e| {
            let detail = format!("{e:?}");
            if detail.contains("IncompatibleTypes") {
                PortError::IncompatibleTypes {
                    service: name.clone(),
                    type_name: std::any::type_name::<T>(),
                }
            } else {
                self.unusable_service(&name, detail)
            }
        })?;
        let found = factory.static_config().max_publishers();
        if found != max_publishers {
            return Err(self.foreign_service(&name, "publishers", found, max_publishers));
        }
        Ok((factory, name))
    }

    fn event_service(
        &self,
        topic: Topic,
        max_notifiers: usize,
    ) -> Result<(EventFactory<ipc::Service>, String), PortError> {
        let name = self.names.event(topic);
        let service_name = ServiceName::new(&name).map_err(|e| PortError::Service {
            service: name.clone(),
            detail: format!("{e:?}"),
        })?;
        let factory = self
            .node
            .service_builder(&service_name)
            .event()
            .max_notifiers(max_notifiers)
            .max_listeners(MAX_READERS)
            .open_or_create()
            .map_err(|e| self.unusable_service(&name, format!("{e:?}")))?;
        let found = factory.static_config().max_notifiers();
        if found != max_notifiers {
            return Err(self.foreign_service(&name, "notifiers", found, max_notifiers));
        }
        Ok((factory, name))
    }

    /// An iceoryx2 error opening `service`, with the files that carry the instance's
    /// names (iceoryx2's corrupted-state and hangs-in-creation errors mean one of them is
    /// stale or foreign).
    pub(crate) fn unusable_service(&self, service: &str, detail: String) -> PortError {
        let stale = [
            "ServiceInCorruptedState",
            "HangsInCreation",
            "InsufficientPermissions",
        ]
        .iter()
        .any(|k| detail.contains(k));
        if !stale {
            return PortError::Service {
                service: service.to_string(),
                detail,
            };
        }
        let files = file_audit::instance_paths(self.root.path(), &self.names.iceoryx_prefix());
        PortError::Service {
            service: service.to_string(),
            detail: format!(
                "{detail}: a stale or foreign file under the instance's names ({} file(s), \
                 e.g. {}); stop every process of instance `{}` and run `skyloop cleanup \
                 --instance {}`",
                files.len(),
                files
                    .first()
                    .map(|p| p.display().to_string())
                    .unwrap_or_else(|| "none listed".into()),
                self.names.instance(),
                self.names.instance()
            ),
        }
    }

    /// The data and event services of `topic`, with the data service's name, with the
    /// loop's limits ([`MAX_WRITERS`], [`MAX_READERS`]).
    fn topic_services<T: Message>(&self, topic: Topic) -> Result<TopicServices<T>, PortError> {
        self.topic_services_with::<T>(topic, MAX_WRITERS)
    }

    fn topic_services_with<T: Message>(
        &self,
        topic: Topic,
        max_writers: usize,
    ) -> Result<TopicServices<T>, PortError> {
        let (data, name) = self.data_service::<T>(topic, max_writers)?;
        let (event, _) = self.event_service(topic, max_writers)?;
        Ok(TopicServices {
            data,
            event,
            name,
            topic,
        })
    }

    /// The sender of `T` on `topic`: the topic's one writer. Fails with
    /// [`PortError::SecondWriter`] while another process writes the topic.
    pub fn sender<T: Message>(&self, topic: Topic) -> Result<Sender<T>, PortError> {
        Sender::on(self.topic_services::<T>(topic)?, self.names.instance())
    }

    /// A receiver of `T` on `topic`.
    pub fn receiver<T: Message>(&self, topic: Topic) -> Result<Receiver<T>, PortError> {
        Receiver::on(self.topic_services::<T>(topic)?)
    }

    /// A receiver of `T` on `topic` without a listener, for a reader beside the loop (the
    /// flight recorder) that polls on its own clock: a listener would cost the topic's
    /// writer a notification — a system call on the loop's path — per message, and wake
    /// the reader as often. Its waits are sleeps.
    pub fn polling_receiver<T: Message>(&self, topic: Topic) -> Result<Receiver<T>, PortError> {
        Receiver::with_listener(self.topic_services::<T>(topic)?, false)
    }

    /// Test support: a receiver on a topic whose services admit `max_writers` writers,
    /// so that a test can make two publishers and see [`Receiver::foreign`] count the
    /// second one's samples. The loop's own ports never admit more than one.
    #[doc(hidden)]
    pub fn receiver_admitting_writers<T: Message>(
        &self,
        topic: Topic,
        max_writers: usize,
    ) -> Result<Receiver<T>, PortError> {
        Receiver::on(self.topic_services_with::<T>(topic, max_writers)?)
    }

    /// Test support: a sender on such a topic (see [`Ipc::receiver_admitting_writers`]).
    #[doc(hidden)]
    pub fn sender_admitting_writers<T: Message>(
        &self,
        topic: Topic,
        max_writers: usize,
    ) -> Result<Sender<T>, PortError> {
        Sender::on(
            self.topic_services_with::<T>(topic, max_writers)?,
            self.names.instance(),
        )
    }
}

/// The two services of one topic.
struct TopicServices<T: Message> {
    data: PubSubFactory<ipc::Service, T, ()>,
    event: EventFactory<ipc::Service>,
    name: String,
    topic: Topic,
}

impl<T: Message> TopicServices<T> {
    fn port_error(&self, detail: String) -> PortError {
        PortError::Port {
            service: self.name.clone(),
            detail,
        }
    }
}

/// Publishes `T` and notifies the paired event.
pub struct Sender<T: Message> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    data: PubSubFactory<ipc::Service, T, ()>,
    topic: Topic,
}

impl<T: Message> Sender<T> {
    /// The publisher and notifier on `t`; a writer beyond the services' limit is a
    /// [`PortError::SecondWriter`] of `instance`.
    fn on(t: TopicServices<T>, instance: &str) -> Result<Self, PortError> {
        let second = |e: &dyn Debug| {
            let detail = format!("{e:?}");
            if detail.contains("ExceedsMaxSupported") {
                PortError::SecondWriter {
                    service: t.name.clone(),
                    instance: instance.to_string(),
                }
            } else {
                t.port_error(detail)
            }
        };
        let publisher = t
            .data
            .publisher_builder()
            .create()
            .map_err(|e| second(&e))?;
        let notifier = t
            .event
            .notifier_builder()
            .create()
            .map_err(|e| second(&e))?;
        Ok(Self {
            publisher,
            notifier,
            data: t.data,
            topic: t.topic,
        })
    }

    /// Publishes `message` (zero-copy: written straight into shared memory) and wakes
    /// the listeners. Does not allocate, not even when it fails.
    pub fn send(&self, message: T) -> Result<(), TransferError> {
        let err = |operation, cause| TransferError::new(operation, self.topic, cause);
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(Operation::Loan, Cause::Loan(e)))?;
        sample
            .write_payload(message)
            .send()
            .map_err(|e| err(Operation::Send, Cause::Send(e)))?;
        // A missed deadline is reported although the event was delivered (docs/design.md §6);
        // no deadline is configured here, so any error is real.
        self.notifier
            .notify()
            .map_err(|e| err(Operation::Notify, Cause::Notify(e)))?;
        Ok(())
    }

    /// Connects the subscribers that joined since the last send and hands them the
    /// topic's history (iceoryx2 0.10 delivers it only on a send or on this call): the
    /// writer of an event topic calls it periodically, so that a late reader gets the
    /// latest events without waiting for the next one.
    pub fn update_connections(&self) -> Result<(), TransferError> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher
            .update_connections()
            .map_err(|e| TransferError::new(Operation::Connect, self.topic, Cause::Connect(e)))
    }

    /// Subscribers connected to the data service.
    pub fn subscribers(&self) -> usize {
        self.data.dynamic_config().number_of_subscribers()
    }
}

/// What a wait returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// A notification arrived (a message is probably waiting).
    Notified,
    /// The timeout passed with no notification.
    TimedOut,
    /// A signal interrupted the wait (check the shutdown flag).
    Interrupted,
}

/// Receives `T` and waits on the paired event. It follows one writer: the publisher of the
/// first sample it takes, and after that publisher has gone (a restarted process), the
/// next one's. A sample from another publisher while the followed one is still connected
/// is dropped and counted.
pub struct Receiver<T: Message> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    /// `None` for a polling reader ([`Ipc::polling_receiver`]).
    listener: Option<Listener<ipc::Service>>,
    data: PubSubFactory<ipc::Service, T, ()>,
    topic: Topic,
    /// The publisher followed (iceoryx2's unique publisher id).
    writer: Cell<Option<u128>>,
    /// Samples dropped because another publisher sent them.
    foreign: Cell<u64>,
    /// Times the followed writer was replaced by a successor after it had gone.
    writer_changes: Cell<u64>,
}

impl<T: Message> Receiver<T> {
    fn on(t: TopicServices<T>) -> Result<Self, PortError> {
        Self::with_listener(t, true)
    }

    fn with_listener(t: TopicServices<T>, listening: bool) -> Result<Self, PortError> {
        let subscriber = t
            .data
            .subscriber_builder()
            .create()
            .map_err(|e| t.port_error(format!("{e:?}")))?;
        let listener = if listening {
            Some(
                t.event
                    .listener_builder()
                    .create()
                    .map_err(|e| t.port_error(format!("{e:?}")))?,
            )
        } else {
            None
        };
        Ok(Self {
            subscriber,
            listener,
            data: t.data,
            topic: t.topic,
            writer: Cell::new(None),
            foreign: Cell::new(0),
            writer_changes: Cell::new(0),
        })
    }

    /// The oldest waiting message of the followed writer, copied out, if any. Samples of
    /// another publisher on the way are dropped and counted (at most one buffer's worth
    /// per call). Does not allocate, not even when it fails.
    pub fn try_receive(&self) -> Result<Option<T>, TransferError> {
        for _ in 0..=SUBSCRIBER_BUFFER {
            let sample = match self.subscriber.receive() {
                Ok(Some(sample)) => sample,
                Ok(None) => return Ok(None),
                Err(e) => return Err(self.error(Operation::Receive, Cause::Receive(e))),
            };
            let origin = sample.header().publisher_id().value();
            match self.writer.get() {
                Some(w) if w == origin => return Ok(Some(*sample)),
                Some(w) if self.is_connected(w) => {
                    self.foreign.set(self.foreign.get() + 1);
                }
                followed => {
                    if followed.is_some() {
                        self.writer_changes.set(self.writer_changes.get() + 1);
                    }
                    self.writer.set(Some(origin));
                    return Ok(Some(*sample));
                }
            }
        }
        Ok(None)
    }

    /// True when a sample waits (of any publisher; [`Self::try_receive`] sorts them), without
    /// taking it or touching the event: what a paced receiver polls
    /// ([`crate::pacing::poll_within`]). Does not allocate.
    pub fn has_pending(&self) -> Result<bool, TransferError> {
        self.subscriber
            .has_samples()
            .map_err(|e| self.error(Operation::Receive, Cause::Connect(e)))
    }

    /// Consumes the notifications pending on the listener, so that a sample taken by
    /// polling does not wake the next event wait for nothing.
    pub fn discard_wakes(&self) -> Result<(), TransferError> {
        self.drain().map(|_| ())
    }

    /// True while the publisher `id` is connected to the data service.
    fn is_connected(&self, id: u128) -> bool {
        let mut connected = false;
        self.data.dynamic_config().list_publishers(|p| {
            if p.publisher_id.value() == id {
                connected = true;
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        connected
    }

    /// Samples dropped so far because they came from a publisher other than the followed
    /// writer while it was connected.
    pub fn foreign(&self) -> u64 {
        self.foreign.get()
    }

    /// Times the followed writer was replaced by a successor after it had gone.
    pub fn writer_changes(&self) -> u64 {
        self.writer_changes.get()
    }

    /// The error of `operation` on this receiver's topic (allocates nothing).
    fn error(&self, operation: Operation, cause: Cause) -> TransferError {
        TransferError::new(operation, self.topic, cause)
    }

    /// Blocks until a notification or `timeout` (no busy polling); a polling receiver
    /// sleeps for `timeout`.
    pub fn wait(&self, timeout: Duration) -> Result<Wake, TransferError> {
        let Some(listener) = &self.listener else {
            std::thread::sleep(timeout);
            return Ok(Wake::TimedOut);
        };
        let mut notified = false;
        match listener.timed_wait(|_| notified = true, timeout) {
            Ok(_) => Ok(if notified {
                Wake::Notified
            } else {
                Wake::TimedOut
            }),
            Err(ListenerWaitError::InterruptSignal) => Ok(Wake::Interrupted),
            Err(e) => Err(self.error(Operation::Wait, Cause::Wait(e))),
        }
    }

    /// Blocks until a notification or the absolute CLOCK_MONOTONIC time `deadline_ns`, to
    /// the nanosecond (`ppoll` on the listener's file descriptor; iceoryx2's own timed
    /// wait rounds to ≈ 8 ms here). Pending notifications are consumed, so the next wait
    /// blocks again. No busy polling, no allocation. A polling receiver sleeps until
    /// `deadline_ns`.
    pub fn wait_until_ns(&self, deadline_ns: u64) -> Result<Wake, TransferError> {
        if self.listener.is_none() {
            // Slept or already due: either way the deadline has passed.
            let _ = crate::clock::sleep_until_ns(deadline_ns);
            return Ok(Wake::TimedOut);
        }
        if self.drain()? {
            return Ok(Wake::Notified);
        }
        let now = crate::clock::now_ns();
        if now >= deadline_ns {
            return Ok(Wake::TimedOut);
        }
        let left = deadline_ns - now;
        let timeout = nix::sys::time::TimeSpec::new(
            (left / 1_000_000_000) as i64,
            (left % 1_000_000_000) as i64,
        );
        let fd = self.listener_fd();
        let mut fds = [nix::poll::PollFd::new(fd, nix::poll::PollFlags::POLLIN)];
        match nix::poll::ppoll(&mut fds, Some(timeout), None) {
            Ok(0) => Ok(Wake::TimedOut),
            Ok(_) => {
                self.drain()?;
                Ok(Wake::Notified)
            }
            Err(nix::errno::Errno::EINTR) => Ok(Wake::Interrupted),
            Err(e) => Err(self.error(Operation::Poll, Cause::Os(e))),
        }
    }

    /// Consumes pending notifications; true if there were any.
    fn drain(&self) -> Result<bool, TransferError> {
        let Some(listener) = &self.listener else {
            return Ok(false);
        };
        let mut notified = false;
        listener
            .try_wait(|_| notified = true)
            .map_err(|e| self.error(Operation::Wait, Cause::Wait(e)))?;
        Ok(notified)
    }

    /// The listener's file descriptor, borrowed for as long as `self` lives.
    #[allow(unsafe_code)]
    fn listener_fd(&self) -> std::os::fd::BorrowedFd<'_> {
        use iceoryx2::prelude::FileDescriptorBased;
        let listener = self
            .listener
            .as_ref()
            .expect("only a listening receiver has a file descriptor to wait on");
        // SAFETY: iceoryx2 documents that a listener's file descriptor never changes during
        // the lifetime of the port (`impl FileDescriptorBased for Listener`); the borrow is
        // tied to `&self`, so the descriptor outlives it.
        unsafe { std::os::fd::BorrowedFd::borrow_raw(listener.file_descriptor().native_handle()) }
    }

    /// Publishers connected to the data service.
    pub fn publishers(&self) -> usize {
        self.data.dynamic_config().number_of_publishers()
    }
}

/// The names of the files in /dev/shm that carry `instance`'s iceoryx2 prefix (what a
/// clean shutdown must leave none of). An invalid instance name has none.
pub fn instance_files(instance: &str) -> Vec<String> {
    let Ok(names) = ServiceNames::new(instance) else {
        return Vec::new();
    };
    file_audit::shm_names(&names.iceoryx_prefix())
}

/// What [`clean_instance`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Cleanup {
    /// Files and directories removed.
    pub removed: usize,
    /// Why nothing was removed: a process of the instance holds a claim or has a live
    /// node (each named by PID and command line).
    pub busy: Option<String>,
    /// Files under the instance's names that belong to another user (left in place).
    pub foreign: Vec<PathBuf>,
}

/// Removes what an instance leaves behind once none of its processes is alive: the
/// resources of dead nodes, the instance's files in /dev/shm (iceoryx2 keeps one global
/// management file per prefix there) and under the root, and the lock files of its
/// claims. Only files of ours are removed. Returns the number of files removed; does
/// nothing (returns 0) while a process of the instance is alive or holds a claim.
pub fn remove_instance_leftovers(instance: &str) -> Result<usize, PortError> {
    Ok(clean_instance(instance)?.removed)
}

/// [`remove_instance_leftovers`], saying why it left something.
pub fn clean_instance(instance: &str) -> Result<Cleanup, PortError> {
    let names = ServiceNames::new(instance).map_err(PortError::InvalidInstance)?;
    let root = IpcRoot::from_env()?;
    let prefix = names.iceoryx_prefix();
    if let Some((role, holder)) = crate::guard::claim::any_holder(root.path(), &prefix)? {
        return Ok(Cleanup {
            busy: Some(format!(
                "its {role} is held by PID {} ({})",
                holder.pid,
                holder.describe()
            )),
            ..Cleanup::default()
        });
    }
    let config = instance_config_for(&names, &root)?;
    let mut alive = Vec::new();
    let listed = Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(view) => alive.push(view.details().clone()),
            NodeState::Dead(view) => {
                let _ = view.try_remove_stale_resources();
            }
            _ => {}
        }
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        return Ok(Cleanup {
            busy: Some(format!("its nodes cannot be listed: {e:?}")),
            ..Cleanup::default()
        });
    }
    if !alive.is_empty() {
        return Ok(Cleanup {
            busy: Some(format!(
                "{} of its iceoryx2 nodes are alive: {}",
                alive.len(),
                crate::guard::live_nodes::describe(&alive)
            )),
            ..Cleanup::default()
        });
    }
    let mut done = Cleanup {
        removed: crate::guard::claim::remove_unheld(root.path(), &prefix),
        ..Cleanup::default()
    };
    let us = crate::guard::our_uid();
    let mut paths = file_audit::instance_paths(root.path(), &prefix);
    // Files before the directories that hold them.
    paths.sort_by_key(|p| std::cmp::Reverse(p.components().count()));
    for path in paths {
        use std::os::unix::fs::MetadataExt;
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        if meta.uid() != us {
            done.foreign.push(path);
            continue;
        }
        let gone = if meta.file_type().is_dir() {
            std::fs::remove_dir(&path)
        } else {
            std::fs::remove_file(&path)
        };
        if gone.is_ok() {
            done.removed += 1;
        }
    }
    Ok(done)
}
