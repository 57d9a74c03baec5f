//! The law-status queryable (`skyloop/<host>/<instance>/law/status`): one thread that
//! takes zenoh queries from a channel and answers each with the controller's law status —
//! the document `skyloop law status --json` prints (compact), asked over the same iceoryx2
//! request-response client ([`skyloop_runtime::law_control`]) — or with an error reply
//! ([`QueryError`]) naming why there is none (no controller serves the instance, it did
//! not answer in time). Its own thread, so that a controller slow to answer never holds
//! up the forwarding of telemetry; its iceoryx2 node is made on it (iceoryx2's ports are
//! single-threaded).

use crate::counters::BridgeCounters;
use crate::error::BridgeError;
use crate::payload::QueryError;
use skyloop_runtime::law_control::{parse_status, status_request, LawControlClient};
use skyloop_runtime::ports::Ipc;
use skyloop_runtime::shutdown::Shutdown;
use std::sync::Arc;
use std::time::Duration;
use zenoh::handlers::FifoChannelHandler;
use zenoh::query::{Query, Queryable};
use zenoh::Wait;

/// The iceoryx2 node name of the bridge's law-status client.
pub const NODE_NAME: &str = "skyloop-bridge-law";
/// How long a query waits for the controller's reply.
pub const CONTROLLER_TIMEOUT: Duration = Duration::from_secs(2);
/// How often the thread looks at the stop flag while no query comes.
const TURN: Duration = Duration::from_millis(100);

/// Serves `queryable` until `stop`.
pub fn serve(
    instance: String,
    queryable: Queryable<FifoChannelHandler<Query>>,
    counters: Arc<BridgeCounters>,
    stop: Shutdown,
) -> Result<(), BridgeError> {
    let ipc = Ipc::new(&instance, NODE_NAME)?;
    while !stop.requested() {
        let query = match queryable.recv_timeout(TURN) {
            Ok(Some(query)) => query,
            Ok(None) => continue,
            // The queryable was undeclared (the session is closing).
            Err(_) => break,
        };
        let answer = ask(&ipc, &instance);
        let sent = match &answer {
            Ok(document) => query
                .reply(query.key_expr().clone(), document.clone())
                .wait(),
            Err(error) => {
                let reply = serde_json::to_string(&QueryError::new(&instance, error))
                    .expect("an error reply is JSON");
                query.reply_err(reply).wait()
            }
        };
        if let Err(e) = sent {
            tracing::warn!("cannot reply to a law-status query: {e}");
        }
        counters.answered(answer.is_ok());
    }
    Ok(())
}

/// The controller's status document as compact JSON, or why there is none.
fn ask(ipc: &Ipc, instance: &str) -> Result<String, String> {
    let client = LawControlClient::new(ipc).map_err(|e| e.to_string())?;
    let reply = client
        .request(&status_request(), CONTROLLER_TIMEOUT)
        .map_err(|e| e.to_string())?;
    let mut document = parse_status(instance, &reply)
        .map_err(|e| e.to_string())?
        .document;
    // As `skyloop law status --json` prints it: `schema_version` with the document.
    if let Some(fields) = document.as_object_mut() {
        fields.insert(
            "schema_version".into(),
            skyloop_runtime::results::SCHEMA_VERSION.into(),
        );
    }
    Ok(document.to_string())
}
