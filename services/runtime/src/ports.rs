//! iceoryx2 node and ports of one loop instance, with an explicit configuration: the
//! instance's file prefix isolates it from every other instance and test, no config file
//! is read, and dead nodes of crashed processes are reclaimed when a node is created or a
//! service opened.
//!
//! A [`Sender`] is a publisher plus the notifier of the paired event service; a
//! [`Receiver`] is a subscriber plus a listener, because a listener — not a subscriber — is
//! what a process can block on (DESIGN.md §6). `send` publishes then notifies; `wait`
//! blocks until a notification or a timeout, without spinning.
//!
//! iceoryx2 keeps its node and service files under its root path (`/tmp/iceoryx2/` by
//! default) and the shared memory in /dev/shm. [`IPC_ROOT_ENV`] (`SKYLOOP_IPC_ROOT`)
//! moves the root path, for every process that goes through [`instance_config`] — the
//! services and the `skyloop` CLI — so that units with `PrivateTmp=yes` still meet.

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use skyloop_shared_types::messages::{ServiceNames, Topic};
use std::ffi::OsStr;
use std::fmt::Debug;
use std::path::PathBuf;
use std::time::Duration;

/// Subscribers a data service admits (observer or controller or plant, harness,
/// recorders, and one restarting process whose predecessor is not yet reclaimed).
const MAX_SUBSCRIBERS: usize = 8;
/// Publishers a data service admits (the producer and one restarting successor).
const MAX_PUBLISHERS: usize = 2;
/// Samples a subscriber buffers; older ones are overwritten (safe overflow). 256 ms at
/// 1 kHz: the VM's stalls reach tens of milliseconds, and a stateful observer that lost a
/// measurement would no longer be replayed exactly by the in-process simulator.
const SUBSCRIBER_BUFFER: usize = 256;

/// Environment variable naming the directory that replaces iceoryx2's root path
/// (`/tmp/iceoryx2/`): an absolute path to an existing directory, e.g. `/run/skyloop`.
/// iceoryx2 then keeps its node files in `$SKYLOOP_IPC_ROOT/nodes/`, the static service
/// configurations in `$SKYLOOP_IPC_ROOT/services/` and the event services' sockets
/// (`*.event`) in `$SKYLOOP_IPC_ROOT` itself; shared memory stays in /dev/shm. Unset or
/// empty: iceoryx2's default. All processes of one loop must agree on it.
pub const IPC_ROOT_ENV: &str = "SKYLOOP_IPC_ROOT";

/// Errors setting up or using the ports.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    /// The instance name is not usable.
    #[error("{0}")]
    InvalidInstance(String),
    /// The iceoryx2 root directory (`SKYLOOP_IPC_ROOT`) is not usable.
    #[error("{variable}=`{value}`: {reason}")]
    InvalidIpcRoot {
        /// The environment variable, [`IPC_ROOT_ENV`].
        variable: &'static str,
        /// Its value.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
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
    /// Sending or receiving failed.
    #[error("{operation} on `{service}` failed: {detail}")]
    Transfer {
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
}

/// The iceoryx2 configuration of `instance`: its own file prefix, dead-node cleanup on,
/// and the root directory of [`IPC_ROOT_ENV`] when it is set.
pub fn instance_config(names: &ServiceNames) -> Result<Config, PortError> {
    instance_config_in(names, ipc_root_from_env()?.as_deref())
}

/// The iceoryx2 root directory that [`IPC_ROOT_ENV`] asks for, validated; `None` when the
/// variable is unset or empty.
pub fn ipc_root_from_env() -> Result<Option<PathBuf>, PortError> {
    ipc_root_from(std::env::var_os(IPC_ROOT_ENV).as_deref())
}

/// Validates a value of [`IPC_ROOT_ENV`]: `None` or empty is no override; anything else
/// must be an absolute path to an existing directory.
pub fn ipc_root_from(value: Option<&OsStr>) -> Result<Option<PathBuf>, PortError> {
    match value {
        None => Ok(None),
        Some(v) if v.is_empty() => Ok(None),
        Some(v) => {
            let root = PathBuf::from(v);
            check_ipc_root(&root)?;
            Ok(Some(root))
        }
    }
}

fn ipc_root_error(root: &std::path::Path, reason: impl Into<String>) -> PortError {
    PortError::InvalidIpcRoot {
        variable: IPC_ROOT_ENV,
        value: root.display().to_string(),
        reason: reason.into(),
    }
}

/// An iceoryx2 root must be absolute and an existing directory (iceoryx2 creates its
/// `nodes/` and `services/` inside it, not the directory itself).
fn check_ipc_root(root: &std::path::Path) -> Result<(), PortError> {
    if !root.is_absolute() {
        return Err(ipc_root_error(root, "must be an absolute path"));
    }
    match std::fs::metadata(root) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(ipc_root_error(root, "is not a directory")),
        Err(e) => Err(ipc_root_error(
            root,
            format!("must be an existing directory ({e})"),
        )),
    }
}

/// [`instance_config`] with an explicit iceoryx2 root directory instead of the
/// environment's (`None`: iceoryx2's default, `/tmp/iceoryx2/`).
pub fn instance_config_in(
    names: &ServiceNames,
    root: Option<&std::path::Path>,
) -> Result<Config, PortError> {
    let mut config = Config::default();
    if let Some(root) = root {
        check_ipc_root(root)?;
        let text = root
            .to_str()
            .ok_or_else(|| ipc_root_error(root, "is not UTF-8"))?;
        // With the trailing separator, as iceoryx2's own default is written.
        let text = format!("{}/", text.trim_end_matches('/'));
        let path = iceoryx2::prelude::Path::new(text.as_bytes())
            .map_err(|e| ipc_root_error(root, format!("not accepted by iceoryx2: {e:?}")))?;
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
        Self::new_in(instance, node_name, ipc_root_from_env()?.as_deref())
    }

    /// Creates the node `node_name` in `instance` with an explicit iceoryx2 root directory
    /// (`None`: iceoryx2's default), whatever the environment says.
    pub fn new_in(
        instance: &str,
        node_name: &str,
        root: Option<&std::path::Path>,
    ) -> Result<Self, PortError> {
        set_log_level_from_env_or(LogLevel::Warn);
        let names = ServiceNames::new(instance).map_err(PortError::InvalidInstance)?;
        let config = instance_config_in(&names, root)?;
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
        Ok(Self { node, names })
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

    fn data_service<T: Message>(
        &self,
        topic: Topic,
    ) -> Result<(PubSubFactory<ipc::Service, T, ()>, String), PortError> {
        let name = self.names.data(topic);
        let service_name = ServiceName::new(&name).map_err(|e| PortError::Service {
            service: name.clone(),
            detail: format!("{e:?}"),
        })?;
        let factory = self
            .node
            .service_builder(&service_name)
            .publish_subscribe::<T>()
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
            .history_size(0)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| {
                let detail = format!("{e:?}");
                if detail.contains("IncompatibleTypes") {
                    PortError::IncompatibleTypes {
                        service: name.clone(),
                        type_name: std::any::type_name::<T>(),
                    }
                } else {
                    PortError::Service {
                        service: name.clone(),
                        detail,
                    }
                }
            })?;
        Ok((factory, name))
    }

    fn event_service(
        &self,
        topic: Topic,
    ) -> Result<
        (
            iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
            String,
        ),
        PortError,
    > {
        let name = self.names.event(topic);
        let service_name = ServiceName::new(&name).map_err(|e| PortError::Service {
            service: name.clone(),
            detail: format!("{e:?}"),
        })?;
        let factory = self
            .node
            .service_builder(&service_name)
            .event()
            .open_or_create()
            .map_err(|e| PortError::Service {
                service: name.clone(),
                detail: format!("{e:?}"),
            })?;
        Ok((factory, name))
    }

    /// The data and event services of `topic`, with the data service's name.
    fn topic_services<T: Message>(&self, topic: Topic) -> Result<TopicServices<T>, PortError> {
        let (data, name) = self.data_service::<T>(topic)?;
        let (event, _) = self.event_service(topic)?;
        Ok(TopicServices { data, event, name })
    }

    /// A sender of `T` on `topic`.
    pub fn sender<T: Message>(&self, topic: Topic) -> Result<Sender<T>, PortError> {
        let t = self.topic_services::<T>(topic)?;
        let publisher = t
            .data
            .publisher_builder()
            .create()
            .map_err(|e| t.port_error(e))?;
        let notifier = t
            .event
            .notifier_builder()
            .create()
            .map_err(|e| t.port_error(e))?;
        Ok(Sender {
            publisher,
            notifier,
            data: t.data,
            name: t.name,
        })
    }

    /// A receiver of `T` on `topic`.
    pub fn receiver<T: Message>(&self, topic: Topic) -> Result<Receiver<T>, PortError> {
        let t = self.topic_services::<T>(topic)?;
        let subscriber = t
            .data
            .subscriber_builder()
            .create()
            .map_err(|e| t.port_error(e))?;
        let listener = t
            .event
            .listener_builder()
            .create()
            .map_err(|e| t.port_error(e))?;
        Ok(Receiver {
            subscriber,
            listener,
            data: t.data,
            name: t.name,
        })
    }
}

/// The two services of one topic.
struct TopicServices<T: Message> {
    data: PubSubFactory<ipc::Service, T, ()>,
    event: iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
    name: String,
}

impl<T: Message> TopicServices<T> {
    fn port_error(&self, e: impl Debug) -> PortError {
        PortError::Port {
            service: self.name.clone(),
            detail: format!("{e:?}"),
        }
    }
}

/// Publishes `T` and notifies the paired event.
pub struct Sender<T: Message> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    data: PubSubFactory<ipc::Service, T, ()>,
    name: String,
}

impl<T: Message> Sender<T> {
    /// Publishes `message` (zero-copy: written straight into shared memory) and wakes
    /// the listeners. Does not allocate.
    pub fn send(&self, message: T) -> Result<(), PortError> {
        let err = |operation: &'static str, detail: String| PortError::Transfer {
            operation,
            service: self.name.clone(),
            detail,
        };
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err("loan", format!("{e:?}")))?;
        sample
            .write_payload(message)
            .send()
            .map_err(|e| err("send", format!("{e:?}")))?;
        // A missed deadline is reported although the event was delivered (DESIGN.md §6);
        // no deadline is configured here, so any error is real.
        self.notifier
            .notify()
            .map_err(|e| err("notify", format!("{e:?}")))?;
        Ok(())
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

/// Receives `T` and waits on the paired event.
pub struct Receiver<T: Message> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener<ipc::Service>,
    data: PubSubFactory<ipc::Service, T, ()>,
    name: String,
}

impl<T: Message> Receiver<T> {
    /// The oldest waiting message, copied out, if any.
    pub fn try_receive(&self) -> Result<Option<T>, PortError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample)),
            Ok(None) => Ok(None),
            Err(e) => Err(PortError::Transfer {
                operation: "receive",
                service: self.name.clone(),
                detail: format!("{e:?}"),
            }),
        }
    }

    /// Blocks until a notification or `timeout` (no busy polling).
    pub fn wait(&self, timeout: Duration) -> Result<Wake, PortError> {
        let mut notified = false;
        match self.listener.timed_wait(|_| notified = true, timeout) {
            Ok(_) => Ok(if notified {
                Wake::Notified
            } else {
                Wake::TimedOut
            }),
            Err(ListenerWaitError::InterruptSignal) => Ok(Wake::Interrupted),
            Err(e) => Err(PortError::Transfer {
                operation: "wait",
                service: self.name.clone(),
                detail: format!("{e:?}"),
            }),
        }
    }

    /// Blocks until a notification or the absolute CLOCK_MONOTONIC time `deadline_ns`, to
    /// the nanosecond (`ppoll` on the listener's file descriptor; iceoryx2's own timed
    /// wait rounds to ≈ 8 ms here). Pending notifications are consumed, so the next wait
    /// blocks again. No busy polling, no allocation.
    pub fn wait_until_ns(&self, deadline_ns: u64) -> Result<Wake, PortError> {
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
            Err(e) => Err(PortError::Transfer {
                operation: "ppoll",
                service: self.name.clone(),
                detail: e.to_string(),
            }),
        }
    }

    /// Consumes pending notifications; true if there were any.
    fn drain(&self) -> Result<bool, PortError> {
        let mut notified = false;
        self.listener
            .try_wait(|_| notified = true)
            .map_err(|e| PortError::Transfer {
                operation: "try_wait",
                service: self.name.clone(),
                detail: format!("{e:?}"),
            })?;
        Ok(notified)
    }

    /// The listener's file descriptor, borrowed for as long as `self` lives.
    #[allow(unsafe_code)]
    fn listener_fd(&self) -> std::os::fd::BorrowedFd<'_> {
        use iceoryx2::prelude::FileDescriptorBased;
        // SAFETY: iceoryx2 documents that a listener's file descriptor never changes during
        // the lifetime of the port (`impl FileDescriptorBased for Listener`); the borrow is
        // tied to `&self`, so the descriptor outlives it.
        unsafe {
            std::os::fd::BorrowedFd::borrow_raw(self.listener.file_descriptor().native_handle())
        }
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
    let prefix = names.iceoryx_prefix();
    std::fs::read_dir("/dev/shm")
        .map(|dir| {
            dir.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// Removes what an instance leaves behind once none of its processes is alive: the
/// resources of dead nodes, and the one global-management file that iceoryx2 keeps per
/// prefix in /dev/shm. Returns the number of files removed; does nothing (returns 0) while
/// a process of the instance is alive.
pub fn remove_instance_leftovers(instance: &str) -> Result<usize, PortError> {
    let names = ServiceNames::new(instance).map_err(PortError::InvalidInstance)?;
    let config = instance_config(&names)?;
    let mut alive = 0usize;
    let listed = Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => alive += 1,
            NodeState::Dead(view) => {
                let _ = view.try_remove_stale_resources();
            }
            _ => {}
        }
        CallbackProgression::Continue
    });
    if listed.is_err() || alive > 0 {
        return Ok(0);
    }
    let prefix = names.iceoryx_prefix();
    let mut removed = 0;
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for entry in entries.flatten() {
            let name = entry.file_name();
            if name.to_string_lossy().starts_with(&prefix)
                && std::fs::remove_file(entry.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    Ok(removed)
}
