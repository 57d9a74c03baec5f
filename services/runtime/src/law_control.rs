//! The control-law service of one loop instance over iceoryx2 request-response: the
//! controller's law manager thread (not real-time) holds a [`LawControlServer`] and answers
//! every [`LawRequest`] with one [`LawReply`]; `skyloop law` holds a [`LawControlClient`].
//! It exists so that a running controller can report and replace its law without a
//! restart, and so that neither side has to know iceoryx2's request-response API.
//!
//! Both ports are bound to the [`Ipc`] node they were made from: iceoryx2's `ipc` service
//! ports are single-threaded, so the server is created on the thread that serves.
//!
//! Requests are not fire-and-forget: a request whose client gave up (timed out, exited)
//! before the server took it is skipped by the server, never executed late.
//!
//! [`operator`]: what `skyloop law swap|status` asks with the client, and how it reads the
//! answers.

pub mod operator;

use crate::ports::{Ipc, PortError};
use iceoryx2::port::client::Client;
use iceoryx2::port::server::Server;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::client::ClientCreateError;
use iceoryx2::service::port_factory::request_response::PortFactory as ReqResFactory;
use skyloop_shared_types::messages::{FixedText, LawOutcome, LawReply, LawRequest, LawRequestKind};
use std::fmt::Debug;
use std::time::{Duration, Instant};

/// Clients the service admits at once (`skyloop law` invocations, the zenoh bridge, the
/// harness's swapper). More callers than that wait for a free slot ([`LawControlClient::connect`]).
pub const MAX_CLIENTS: usize = 8;
/// How often a caller waiting for a free client slot looks again.
const SLOT_POLL_PERIOD: Duration = Duration::from_millis(5);
/// Servers the service admits: one, the controller's law manager (one writer per topic,
/// as for the loop's topics). A restarted controller gets its dead predecessor's slot,
/// which iceoryx2 reclaims when the new node opens the service.
const MAX_SERVERS: usize = 1;
/// A client waits for one reply at a time.
const ACTIVE_REQUESTS_PER_CLIENT: usize = 1;
/// Replies a client buffers per server (one is expected).
const RESPONSE_BUFFER: usize = 2;
/// How often a waiting client looks for its reply (a CLI, not a real-time path).
const POLL_PERIOD: Duration = Duration::from_millis(1);

/// The request-response port factory of the law-control service.
type LawFactory = ReqResFactory<ipc::Service, LawRequest, (), LawReply, ()>;

/// Errors of a law-control request, as seen by the client.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// No controller serves the instance (the service does not exist or has no server).
    #[error(
        "no controller serves instance `{instance}` (is `skyloop run` running with this instance?)"
    )]
    NoController {
        /// The instance asked.
        instance: String,
    },
    /// Every client slot stayed taken by other callers until the deadline.
    #[error(
        "the controller of instance `{instance}` is busy: its {slots} law-request slots were \
         taken by other `skyloop law` commands for {waited_ms} ms; try again"
    )]
    Busy {
        /// The instance asked.
        instance: String,
        /// The client slots of the service.
        slots: usize,
        /// How long the caller waited for one, ms.
        waited_ms: u64,
    },
    /// The controller did not answer in time.
    #[error("the controller of instance `{instance}` did not answer within {waited_ms} ms")]
    Timeout {
        /// The instance asked.
        instance: String,
        /// How long the client waited, ms.
        waited_ms: u64,
    },
    /// The controller dropped the request without answering (it stopped or restarted).
    #[error("the controller went away before answering")]
    Disconnected,
    /// Setting up or using the ports failed.
    #[error(transparent)]
    Port(#[from] PortError),
}

/// The service name of `ipc`'s instance as an iceoryx2 name, with the plain name.
fn service_name(ipc: &Ipc) -> Result<(ServiceName, String), PortError> {
    let name = ipc.names().law_control();
    let service_name = ServiceName::new(&name).map_err(|e| PortError::Service {
        service: name.clone(),
        detail: format!("{e:?}"),
    })?;
    Ok((service_name, name))
}

fn port_error(service: &str, e: impl Debug) -> PortError {
    PortError::Port {
        service: service.to_string(),
        detail: format!("{e:?}"),
    }
}

fn transfer_error(operation: &'static str, service: &str, e: impl Debug) -> PortError {
    PortError::Request {
        operation,
        service: service.to_string(),
        detail: format!("{e:?}"),
    }
}

/// The controller's side: answers law requests.
pub struct LawControlServer {
    server: Server<ipc::Service, LawRequest, (), LawReply, ()>,
    name: String,
}

impl LawControlServer {
    /// Opens or creates the law-control service of `ipc`'s instance and its server port.
    /// The payload sizes are those of the fixed-size [`LawRequest`] and [`LawReply`], so a
    /// reply with a full 16 KiB text fits.
    pub fn new(ipc: &Ipc) -> Result<Self, PortError> {
        let (service_name, name) = service_name(ipc)?;
        let factory: LawFactory = ipc
            .node()
            .service_builder(&service_name)
            .request_response::<LawRequest, LawReply>()
            .max_clients(MAX_CLIENTS)
            .max_servers(MAX_SERVERS)
            .max_active_requests_per_client(ACTIVE_REQUESTS_PER_CLIENT)
            .max_loaned_requests(ACTIVE_REQUESTS_PER_CLIENT)
            .max_response_buffer_size(RESPONSE_BUFFER)
            .enable_fire_and_forget_requests(false)
            .open_or_create()
            .map_err(|e| {
                let detail = format!("{e:?}");
                if detail.contains("Incompatible") {
                    PortError::IncompatibleTypes {
                        service: name.clone(),
                        type_name: std::any::type_name::<LawRequest>(),
                    }
                } else {
                    ipc.unusable_service(&name, detail)
                }
            })?;
        let found = factory.static_config().max_servers();
        if found != MAX_SERVERS {
            return Err(ipc.foreign_service(&name, "servers", found, MAX_SERVERS));
        }
        let server = factory
            .server_builder()
            // A client that stopped reading must never stall the law manager.
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|e| port_error(&name, e))?;
        Ok(Self { server, name })
    }

    /// Serves every pending request: `handle` computes the reply (it may block, e.g. up
    /// to a second while a swap waits for the next tick); returns how many were served.
    /// A reply whose client has meanwhile gone is dropped (the request still counts as
    /// served: `handle` ran). Never blocks except inside `handle`.
    pub fn serve_pending(
        &self,
        mut handle: impl FnMut(&LawRequest) -> LawReply,
    ) -> Result<usize, PortError> {
        let mut served = 0;
        while let Some(active) = self
            .server
            .receive()
            .map_err(|e| transfer_error("receive", &self.name, e))?
        {
            let reply = handle(active.payload());
            served += 1;
            if !active.is_connected() {
                continue;
            }
            let response = active
                .loan_uninit()
                .map_err(|e| transfer_error("loan", &self.name, e))?;
            response
                .write_payload(reply)
                .send()
                .map_err(|e| transfer_error("send", &self.name, e))?;
        }
        Ok(served)
    }
}

/// `skyloop law`'s side: sends one request at a time and waits for its reply.
pub struct LawControlClient {
    client: Client<ipc::Service, LawRequest, (), LawReply, ()>,
    factory: LawFactory,
    name: String,
    instance: String,
}

impl LawControlClient {
    /// Opens (never creates) the law-control service of `ipc`'s instance and a client
    /// port on it. No such service, or one without a server: [`ControlError::NoController`];
    /// every client slot taken: [`ControlError::Busy`] at once (see [`Self::connect`]).
    pub fn new(ipc: &Ipc) -> Result<Self, ControlError> {
        Self::connect(ipc, Instant::now())
    }

    /// [`Self::new`], waiting until `deadline` for a client slot while all
    /// [`MAX_CLIENTS`] are taken (callers queue instead of failing), then
    /// [`ControlError::Busy`].
    pub fn connect(ipc: &Ipc, deadline: Instant) -> Result<Self, ControlError> {
        let instance = ipc.names().instance().to_string();
        let (service_name, name) = service_name(ipc)?;
        let factory: LawFactory = ipc
            .node()
            .service_builder(&service_name)
            .request_response::<LawRequest, LawReply>()
            .open()
            .map_err(|e| match e {
                RequestResponseOpenError::DoesNotExist
                | RequestResponseOpenError::IsMarkedForDestruction => ControlError::NoController {
                    instance: instance.clone(),
                },
                RequestResponseOpenError::IncompatibleRequestOrResponseType => {
                    ControlError::Port(PortError::IncompatibleTypes {
                        service: name.clone(),
                        type_name: std::any::type_name::<LawRequest>(),
                    })
                }
                e => ControlError::Port(PortError::Service {
                    service: name.clone(),
                    detail: format!("{e:?}"),
                }),
            })?;
        if factory.dynamic_config().number_of_servers() == 0 {
            return Err(ControlError::NoController { instance });
        }
        let start = Instant::now();
        let client = loop {
            match factory.client_builder().create() {
                Ok(client) => break client,
                Err(ClientCreateError::ExceedsMaxSupportedClients) => {
                    let now = Instant::now();
                    if now >= deadline {
                        return Err(ControlError::Busy {
                            instance,
                            slots: factory.static_config().max_clients(),
                            waited_ms: u64::try_from(start.elapsed().as_millis())
                                .unwrap_or(u64::MAX),
                        });
                    }
                    std::thread::sleep(SLOT_POLL_PERIOD.min(deadline - now));
                }
                Err(e) => return Err(port_error(&name, e).into()),
            }
        };
        Ok(Self {
            client,
            factory,
            name,
            instance,
        })
    }

    /// Sends `request`, waits (polling the pending response every ~1 ms: this is a CLI,
    /// not a real-time path) up to `timeout` for the reply. On a timeout the request is
    /// withdrawn: a controller that has not taken it yet will skip it.
    pub fn request(
        &self,
        request: &LawRequest,
        timeout: Duration,
    ) -> Result<LawReply, ControlError> {
        let start = Instant::now();
        let pending = self
            .client
            .loan_uninit()
            .map_err(|e| transfer_error("loan", &self.name, e))?
            .write_payload(*request)
            .send()
            .map_err(|e| transfer_error("send", &self.name, e))?;
        if pending.number_of_server_connections() == 0 {
            return Err(ControlError::NoController {
                instance: self.instance.clone(),
            });
        }
        loop {
            if let Some(reply) = self.take_reply(&pending)? {
                return Ok(reply);
            }
            if !pending.is_connected() {
                // The server may have answered and closed between the two looks.
                return match self.take_reply(&pending)? {
                    Some(reply) => Ok(reply),
                    None => Err(ControlError::Disconnected),
                };
            }
            let waited = start.elapsed();
            if waited >= timeout {
                return Err(ControlError::Timeout {
                    instance: self.instance.clone(),
                    waited_ms: u64::try_from(waited.as_millis()).unwrap_or(u64::MAX),
                });
            }
            std::thread::sleep(POLL_PERIOD.min(timeout - waited));
        }
    }

    /// Servers currently connected to the service (0: the controller is gone).
    pub fn servers(&self) -> usize {
        self.factory.dynamic_config().number_of_servers()
    }

    fn take_reply(
        &self,
        pending: &iceoryx2::pending_response::PendingResponse<
            ipc::Service,
            LawRequest,
            (),
            LawReply,
            (),
        >,
    ) -> Result<Option<LawReply>, ControlError> {
        match pending.receive() {
            Ok(Some(response)) => Ok(Some(*response.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(transfer_error("receive", &self.name, e).into()),
        }
    }
}

/// The request of a law status (`skyloop law status`, the zenoh bridge's queryable).
pub fn status_request() -> LawRequest {
    LawRequest {
        kind: LawRequestKind::Status,
        law: FixedText::EMPTY,
        params: FixedText::EMPTY,
        params_origin: FixedText::EMPTY,
    }
}

/// A controller's law status: the JSON document `skyloop law status --json` prints, and
/// the tick of the reply.
#[derive(Debug, Clone, PartialEq)]
pub struct LawStatus {
    /// The controller's status document.
    pub document: serde_json::Value,
    /// The tick the controller answered at.
    pub tick: u64,
}

/// Why a status reply holds no status.
#[derive(Debug, thiserror::Error)]
pub enum StatusError {
    /// The reply's text cannot be read.
    #[error("the controller's reply is unreadable: {0}")]
    Unreadable(&'static str),
    /// The controller could not read the request.
    #[error("the controller of instance `{instance}` could not read the request: {text}")]
    BadRequest {
        /// The instance asked.
        instance: String,
        /// The controller's reason.
        text: String,
    },
    /// The controller answered with something else than a status.
    #[error("the controller of instance `{instance}` answered a status request with {outcome:?}: {text}")]
    Unexpected {
        /// The instance asked.
        instance: String,
        /// What it answered.
        outcome: LawOutcome,
        /// Its text.
        text: String,
    },
    /// The status is not JSON.
    #[error("the status of instance `{instance}` is not JSON; it reads: {text}")]
    NotJson {
        /// The instance asked.
        instance: String,
        /// The reply's text.
        text: String,
    },
}

/// The status in `reply`, the controller of `instance`'s answer to [`status_request`].
pub fn parse_status(instance: &str, reply: &LawReply) -> Result<LawStatus, StatusError> {
    let text = reply.text.as_str().map_err(StatusError::Unreadable)?;
    match reply.outcome {
        LawOutcome::Status => {}
        LawOutcome::BadRequest => {
            return Err(StatusError::BadRequest {
                instance: instance.to_string(),
                text: text.to_string(),
            })
        }
        outcome => {
            return Err(StatusError::Unexpected {
                instance: instance.to_string(),
                outcome,
                text: text.to_string(),
            })
        }
    }
    let document = serde_json::from_str(text).map_err(|_| StatusError::NotJson {
        instance: instance.to_string(),
        text: text.to_string(),
    })?;
    Ok(LawStatus {
        document,
        tick: reply.tick,
    })
}
