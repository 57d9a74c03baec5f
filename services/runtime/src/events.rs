//! The writer of one service's event topic ([`Topic::Events`]): it exists so that every
//! service publishes its start (with the configuration it runs) and the controller its
//! law changes the same way — each event stamped with its publish time and the writer's
//! sequence number, its JSON text refused rather than cut when it does not fit — for the
//! flight recorder and the telemetry readers. It serialises JSON and copies ≈ 33 kB per
//! event: an ordinary thread's tool, never the loop thread's.
//!
//! iceoryx2 hands a late reader the topic's history only when the writer sends or
//! updates its connections, so the owning thread calls [`EventWriter::refresh`]
//! periodically (at most a second apart).

use crate::clock::now_ns;
use crate::ports::{Ipc, PortError, Sender, TransferError};
use crate::service::Role;
use skyloop_shared_types::messages::{
    EventSource, FixedText, ServiceEvent, ServiceEventKind, StartedInfo, TextTooLong, Topic,
};

/// Why an event was not published.
#[derive(Debug, thiserror::Error)]
pub enum EventError {
    /// Its text does not fit the message (it is never cut).
    #[error("the event's text does not fit: {0}")]
    TooLong(#[from] TextTooLong),
    /// Its details could not be encoded as JSON.
    #[error("cannot encode the event's details as JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// iceoryx2 refused it.
    #[error(transparent)]
    Transfer(#[from] TransferError),
}

/// A configuration could not be encoded as RON for the start event.
#[derive(Debug, thiserror::Error)]
#[error("cannot encode the {name} configuration as RON for the start event: {detail}")]
pub struct EncodeError {
    /// The configuration's name.
    pub name: String,
    /// ron's error.
    pub detail: String,
}

/// The one writer of an event topic: stamps and publishes [`ServiceEvent`]s.
pub struct EventWriter {
    sender: Sender<ServiceEvent>,
    next_sequence: u64,
}

impl EventWriter {
    /// The writer of `source`'s event topic on `ipc`'s node (fails with
    /// [`PortError::SecondWriter`] while another process writes it).
    pub fn open(ipc: &Ipc, source: EventSource) -> Result<Self, PortError> {
        Ok(Self {
            sender: ipc.sender(Topic::Events(source))?,
            next_sequence: 0,
        })
    }

    /// Publishes `event` with its `publish_ns` (now) and `sequence` (0, 1, 2, … per
    /// writer) set. A failed send does not use up a sequence number.
    pub fn publish(&mut self, mut event: ServiceEvent) -> Result<(), EventError> {
        event.publish_ns = now_ns();
        event.sequence = self.next_sequence;
        self.sender.send(event)?;
        self.next_sequence += 1;
        Ok(())
    }

    /// Publishes a [`ServiceEventKind::Started`] event whose text is `info` as JSON; a
    /// text that does not fit is refused ([`EventError::TooLong`]).
    pub fn started(&mut self, info: &StartedInfo) -> Result<(), EventError> {
        let mut event = ServiceEvent::new(ServiceEventKind::Started);
        event.text = FixedText::new(&serde_json::to_string(info)?, "start event")?;
        self.publish(event)
    }

    /// Hands readers that joined since the last call the topic's history.
    pub fn refresh(&self) -> Result<(), EventError> {
        Ok(self.sender.update_connections()?)
    }

    /// Events published so far.
    pub fn published(&self) -> u64 {
        self.next_sequence
    }
}

/// A [`StartedInfo`] built from the effective configurations (RON text) and options.
#[derive(Debug, Clone)]
pub struct StartedBuilder(StartedInfo);

impl StartedBuilder {
    /// The start of `role` at `version` (the caller's `CARGO_PKG_VERSION`).
    pub fn new(role: Role, version: &str) -> Self {
        Self(StartedInfo {
            service: role.claim().to_string(),
            version: version.to_string(),
            ..StartedInfo::default()
        })
    }

    /// Adds the configuration `name` (`vehicle`, `loop`, …) as RON text.
    pub fn config(
        mut self,
        name: &str,
        value: &impl serde::Serialize,
    ) -> Result<Self, EncodeError> {
        let text = ron::to_string(value).map_err(|e| EncodeError {
            name: name.to_string(),
            detail: e.to_string(),
        })?;
        self.0.configs.insert(name.to_string(), text);
        Ok(self)
    }

    /// Adds the option `name` (as its `Display` text).
    pub fn option(mut self, name: &str, value: impl std::fmt::Display) -> Self {
        self.0.options.insert(name.to_string(), value.to_string());
        self
    }

    /// Adds the option `name` when it is set.
    pub fn option_if(self, name: &str, value: Option<impl std::fmt::Display>) -> Self {
        match value {
            Some(v) => self.option(name, v),
            None => self,
        }
    }

    /// The info.
    pub fn build(self) -> StartedInfo {
        self.0
    }
}

/// A service's start event from its supervision thread: its own node (ports are not
/// `Send`, so they are made on the thread that uses them), one [`StartedInfo`]
/// published, then [`StartedEvents::refresh`] on every wake. Telemetry never stops a
/// service: a failure is logged once and the service carries on.
pub struct StartedEvents {
    // The writer before the node: ports go before their node.
    writer: Option<EventWriter>,
    _ipc: Option<Ipc>,
    warned: bool,
}

impl StartedEvents {
    /// Opens `role`'s event topic in `instance` (node `<role>-events`) and publishes
    /// `info`.
    pub fn start(instance: &str, role: Role, info: &StartedInfo) -> Self {
        let node = format!("{}-events", role.name());
        let opened = Ipc::new(instance, &node).and_then(|ipc| {
            let writer = EventWriter::open(&ipc, role.event_source())?;
            Ok((ipc, writer))
        });
        let mut events = match opened {
            Ok((ipc, writer)) => Self {
                writer: Some(writer),
                _ipc: Some(ipc),
                warned: false,
            },
            Err(e) => {
                tracing::warn!("no service events: {e}");
                Self {
                    writer: None,
                    _ipc: None,
                    warned: true,
                }
            }
        };
        if let Some(writer) = &mut events.writer {
            if let Err(e) = writer.started(info) {
                tracing::warn!("the start event was not published: {e}");
                events.warned = true;
            }
        }
        events
    }

    /// Hands late readers the history; a failure is logged once.
    pub fn refresh(&mut self) {
        if let Some(writer) = &self.writer {
            if let Err(e) = writer.refresh() {
                if !self.warned {
                    tracing::warn!("service events: {e}");
                    self.warned = true;
                }
            }
        }
    }
}
