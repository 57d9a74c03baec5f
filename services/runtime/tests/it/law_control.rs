//! The law-control request-response service end to end over iceoryx2: a server thread of
//! a fake controller answers status and swap, a client gets the matching reply; no
//! controller, a silent one and one that dies mid-request are reported as such.

use skyloop_runtime::law_control::{ControlError, LawControlClient, LawControlServer};
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_shared_types::messages::{
    FixedText, LawOutcome, LawReply, LawRequest, LawRequestKind, LAW_REPLY_BYTES,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

/// A unique instance per test (tests of one binary run in parallel).
fn instance(test: &str) -> String {
    format!("lawctl{}{test}", std::process::id())
}

fn request(kind: LawRequestKind, law: &str, params: &str, origin: &str) -> LawRequest {
    LawRequest {
        kind,
        law: FixedText::new(law, "law").unwrap(),
        params: FixedText::new(params, "params").unwrap(),
        params_origin: FixedText::new(origin, "params origin").unwrap(),
    }
}

/// A status text that fills the reply buffer exactly: the largest reply must travel.
fn full_status_text() -> String {
    let text = format!("{{\"pad\":\"{}\"}}", "x".repeat(LAW_REPLY_BYTES - 10));
    assert_eq!(text.len(), LAW_REPLY_BYTES);
    text
}

/// What the fake controller answers.
fn answer(request: &LawRequest) -> LawReply {
    match request.kind {
        LawRequestKind::Status => LawReply {
            outcome: LawOutcome::Status,
            tick: 7,
            text: FixedText::new(&full_status_text(), "status").unwrap(),
        },
        LawRequestKind::Swap => LawReply {
            outcome: LawOutcome::Accepted,
            tick: 42,
            text: FixedText::truncated(&format!(
                "{} with {} ({} bytes)",
                request.law.as_str().unwrap(),
                request.params_origin.as_str().unwrap(),
                request.params.as_str().unwrap().len()
            )),
        },
    }
}

/// A controller's law manager thread: serves with `answer` until `stop`.
fn spawn_server(
    instance: String,
    stop: Arc<AtomicBool>,
) -> (std::thread::JoinHandle<usize>, mpsc::Receiver<()>) {
    let (ready_tx, ready_rx) = mpsc::channel();
    let handle = std::thread::spawn(move || {
        let ipc = Ipc::new(&instance, "controller").unwrap();
        let server = LawControlServer::new(&ipc).unwrap();
        ready_tx.send(()).unwrap();
        let mut served = 0;
        while !stop.load(Ordering::Relaxed) {
            served += server.serve_pending(answer).unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
        served
    });
    (handle, ready_rx)
}

#[test]
fn status_and_swap_round_trip_with_their_own_replies() {
    let instance = instance("rt");
    let stop = Arc::new(AtomicBool::new(false));
    let (server, ready) = spawn_server(instance.clone(), stop.clone());
    ready.recv().unwrap();
    {
        let ipc = Ipc::new(&instance, "law-cli").unwrap();
        let client = LawControlClient::new(&ipc).unwrap();
        assert_eq!(client.servers(), 1);
        let timeout = Duration::from_secs(10);

        let status = client
            .request(&request(LawRequestKind::Status, "", "", ""), timeout)
            .unwrap();
        assert_eq!(status.outcome, LawOutcome::Status);
        assert_eq!(status.tick, 7);
        assert_eq!(status.text.as_str().unwrap(), full_status_text());

        let params = "(gain: 2500.0)";
        let swap = client
            .request(
                &request(LawRequestKind::Swap, "passive", params, "p.ron"),
                timeout,
            )
            .unwrap();
        assert_eq!(swap.outcome, LawOutcome::Accepted);
        assert_eq!(swap.tick, 42);
        assert_eq!(
            swap.text.as_str().unwrap(),
            format!("passive with p.ron ({} bytes)", params.len())
        );
    }
    stop.store(true, Ordering::Relaxed);
    assert_eq!(server.join().unwrap(), 2);
    remove_instance_leftovers(&instance).unwrap();
}

#[test]
fn no_server_is_no_controller_naming_the_instance() {
    let instance = instance("none");
    {
        let ipc = Ipc::new(&instance, "law-cli").unwrap();
        match LawControlClient::new(&ipc) {
            Err(ControlError::NoController { instance: i }) => assert_eq!(i, instance),
            Err(e) => panic!("expected NoController, got {e}"),
            Ok(_) => panic!("expected NoController, got a client"),
        }
    }
    remove_instance_leftovers(&instance).unwrap();
}

#[test]
fn a_server_gone_after_creating_the_service_is_no_controller() {
    let instance = instance("gone");
    {
        let ipc = Ipc::new(&instance, "law-cli").unwrap();
        // The service outlives the server port while this node holds it open.
        let server = LawControlServer::new(&ipc).unwrap();
        drop(server);
        match LawControlClient::new(&ipc) {
            Err(ControlError::NoController { instance: i }) => assert_eq!(i, instance),
            Err(e) => panic!("expected NoController, got {e}"),
            Ok(_) => panic!("expected NoController, got a client"),
        }
    }
    remove_instance_leftovers(&instance).unwrap();
}

#[test]
fn a_server_that_never_answers_is_a_timeout() {
    let instance = instance("silent");
    {
        let server_ipc = Ipc::new(&instance, "controller").unwrap();
        let server = LawControlServer::new(&server_ipc).unwrap();
        let ipc = Ipc::new(&instance, "law-cli").unwrap();
        let client = LawControlClient::new(&ipc).unwrap();
        let status = request(LawRequestKind::Status, "", "", "");
        match client.request(&status, Duration::from_millis(200)) {
            Err(ControlError::Timeout { instance: i, .. }) => assert_eq!(i, instance),
            Err(e) => panic!("expected Timeout, got {e}"),
            Ok(r) => panic!("expected Timeout, got {r:?}"),
        }
        // The withdrawn request is not served late; the next one is.
        let mut served = 0;
        server
            .serve_pending(|r| {
                served += 1;
                answer(r)
            })
            .unwrap();
        assert_eq!(served, 0, "a request the client gave up on was served");
    }
    remove_instance_leftovers(&instance).unwrap();
}

#[test]
fn a_controller_dying_mid_request_is_disconnected() {
    let instance = instance("dies");
    let (ready_tx, ready_rx) = mpsc::channel();
    let server_instance = instance.clone();
    let server = std::thread::spawn(move || {
        let ipc = Ipc::new(&server_instance, "controller").unwrap();
        let server = LawControlServer::new(&ipc).unwrap();
        ready_tx.send(()).unwrap();
        loop {
            // The law manager fails while handling: the request is dropped unanswered.
            server
                .serve_pending(|_| panic!("law manager failed"))
                .unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    ready_rx.recv().unwrap();
    {
        let ipc = Ipc::new(&instance, "law-cli").unwrap();
        let client = LawControlClient::new(&ipc).unwrap();
        let swap = request(LawRequestKind::Swap, "passive", "", "");
        match client.request(&swap, Duration::from_secs(30)) {
            Err(ControlError::Disconnected) => {}
            Err(e) => panic!("expected Disconnected, got {e}"),
            Ok(r) => panic!("expected Disconnected, got {r:?}"),
        }
    }
    assert!(
        server.join().is_err(),
        "the server thread should have failed"
    );
    remove_instance_leftovers(&instance).unwrap();
}

/// Found by a user: twelve `skyloop law swap` at once, and seven failed with a raw
/// iceoryx2 `ExceedsMaxSupportedClients`. Callers beyond the client slots now wait for
/// one and are served in turn; one that cannot get a slot before its deadline is told
/// the controller is busy, in one line.
#[test]
fn more_callers_than_client_slots_are_queued_and_a_hopeless_one_is_told_busy() {
    use skyloop_runtime::law_control::MAX_CLIENTS;
    use std::time::Instant;
    let instance = instance("queue");
    let stop = Arc::new(AtomicBool::new(false));
    let (server, ready) = spawn_server(instance.clone(), stop.clone());
    ready.recv().unwrap();
    let callers = 12;
    assert!(callers > MAX_CLIENTS);
    let threads: Vec<_> = (0..callers)
        .map(|i| {
            let instance = instance.clone();
            std::thread::spawn(move || {
                let ipc = Ipc::new(&instance, &format!("law-cli-{i}")).unwrap();
                let deadline = Instant::now() + Duration::from_secs(30);
                let client = LawControlClient::connect(&ipc, deadline).unwrap();
                let law = format!("law-{i}");
                let reply = client
                    .request(
                        &request(LawRequestKind::Swap, &law, "", "p.ron"),
                        Duration::from_secs(30),
                    )
                    .unwrap();
                // Hold the slot a while, so that the others must wait for it.
                std::thread::sleep(Duration::from_millis(50));
                (law, reply)
            })
        })
        .collect();
    for t in threads {
        let (law, reply) = t.join().unwrap();
        assert_eq!(reply.outcome, LawOutcome::Accepted);
        assert!(reply
            .text
            .as_str()
            .unwrap()
            .starts_with(&format!("{law} with")));
    }
    {
        // Every slot held: a caller with a short deadline is told so, naming the slots.
        let holders: Vec<_> = (0..MAX_CLIENTS)
            .map(|i| Ipc::new(&instance, &format!("holder-{i}")).unwrap())
            .collect();
        let _clients: Vec<_> = holders
            .iter()
            .map(|ipc| LawControlClient::new(ipc).unwrap())
            .collect();
        let ipc = Ipc::new(&instance, "law-cli-late").unwrap();
        let deadline = Instant::now() + Duration::from_millis(100);
        match LawControlClient::connect(&ipc, deadline) {
            Err(e @ ControlError::Busy { .. }) => {
                let text = e.to_string();
                assert!(text.contains(&instance), "{text}");
                assert!(
                    text.contains(&format!("{MAX_CLIENTS} law-request slots")),
                    "{text}"
                );
            }
            Err(e) => panic!("expected Busy, got {e}"),
            Ok(_) => panic!("expected Busy, got a client"),
        }
    }
    stop.store(true, Ordering::Relaxed);
    assert_eq!(server.join().unwrap(), callers);
    remove_instance_leftovers(&instance).unwrap();
}
