//! `skyloop law` as a user runs it: exit codes and error messages that name the instance
//! or the file at fault, and the output of each reply, against a fake controller (a
//! [`LawControlServer`] in this process) or none. (Against a real controller: the
//! controller's end-to-end tests.)

use crate::common;

use common::{skyloop, skyloop_in, stderr, stdout};

use skyloop_runtime::law_control::LawControlServer;
use skyloop_runtime::ports::{instance_files, remove_instance_leftovers, Ipc};
use skyloop_shared_types::messages::{
    FixedText, LawOutcome, LawReply, LawRequest, LawRequestKind, LAW_PARAMS_BYTES,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

/// An instance no loop uses; its leftovers are removed on drop.
struct Instance(String);

impl Instance {
    fn new(test: &str) -> Self {
        Self(format!("lawcli{}{test}", std::process::id()))
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        let _ = remove_instance_leftovers(&self.0);
    }
}

/// A temporary file, removed on drop.
struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str, content: &str) -> Self {
        let path = std::env::temp_dir().join(format!("skyloop-law-{}-{name}", std::process::id()));
        std::fs::write(&path, content).unwrap();
        Self(path)
    }
    fn path(&self) -> &str {
        self.0.to_str().unwrap()
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[test]
fn status_without_a_controller_exits_1_naming_the_instance() {
    let instance = Instance::new("status");
    for json in [false, true] {
        let mut args = vec!["law", "status", "--instance", &instance.0];
        if json {
            args.push("--json");
        }
        let o = skyloop(&args);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains("no controller"), "{err}");
        assert!(err.contains(&format!("`{}`", instance.0)), "{err}");
        assert!(o.stdout.is_empty());
        // Asking a dead instance leaves nothing behind in /dev/shm.
        assert_eq!(instance_files(&instance.0), Vec::<String>::new());
    }
}

#[test]
fn swap_without_a_controller_exits_1_naming_the_instance() {
    let instance = Instance::new("swap");
    let params = TempFile::new("ok.ron", "(gain: 2500.0)");
    let o = skyloop(&[
        "law",
        "swap",
        "--instance",
        &instance.0,
        "--law",
        "passive",
        "--params",
        params.path(),
        "--timeout-ms",
        "100",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("no controller"), "{err}");
    assert!(err.contains(&format!("`{}`", instance.0)), "{err}");
}

#[test]
fn an_unreadable_params_file_exits_1_naming_it() {
    let instance = Instance::new("noparams");
    let missing = format!("/nonexistent/skyloop-{}/params.ron", std::process::id());
    let o = skyloop(&[
        "law",
        "swap",
        "--instance",
        &instance.0,
        "--law",
        "passive",
        "--params",
        &missing,
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains(&missing), "{err}");
    // Refused before asking any controller.
    assert!(!err.contains("no controller"), "{err}");
}

#[test]
fn a_params_file_too_large_to_send_is_refused_naming_it_and_both_sizes() {
    let instance = Instance::new("bigparams");
    let size = LAW_PARAMS_BYTES + 1;
    let big = TempFile::new("big.ron", &"x".repeat(size));
    let o = skyloop(&[
        "law",
        "swap",
        "--instance",
        &instance.0,
        "--law",
        "passive",
        "--params",
        big.path(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains(big.path()), "{err}");
    assert!(err.contains(&format!("{size} bytes")), "{err}");
    assert!(
        err.contains(&format!("at most {LAW_PARAMS_BYTES}")),
        "{err}"
    );
    assert!(!err.contains("no controller"), "{err}");
}

#[test]
fn a_params_file_that_just_fits_is_sent() {
    // Exactly the buffer's size passes the local checks and reaches the (absent)
    // controller: the limit is not off by one.
    let instance = Instance::new("fitparams");
    let fits = TempFile::new("fits.ron", &"x".repeat(LAW_PARAMS_BYTES));
    let o = skyloop(&[
        "law",
        "swap",
        "--instance",
        &instance.0,
        "--law",
        "passive",
        "--params",
        fits.path(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no controller"), "{}", stderr(&o));
}

#[test]
fn usage_errors_exit_2() {
    // No --law.
    let o = skyloop(&["law", "swap", "--instance", "x"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--law"), "{}", stderr(&o));
    // No verb, an unknown verb, a timeout that is not a number.
    for args in [
        &["law"][..],
        &["law", "reload"],
        &["law", "status", "--timeout-ms", "soon"],
    ] {
        let o = skyloop(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn an_invalid_instance_name_exits_1_naming_it() {
    let o = skyloop(&["law", "status", "--instance", "no/such"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no/such"), "{}", stderr(&o));
}

/// The fake controller's status (JSON, as the real one's reply text).
const STATUS: &str = r#"{"law": "passive", "swaps": 1, "params": {"gain": 2.0, "on": true}}"#;

/// What the fake controller answers: the status; a swap to `reject-me` rejected; any
/// other swap accepted, echoing what arrived.
fn fake_answer(request: &LawRequest) -> LawReply {
    let law = request.law.as_str().unwrap();
    match request.kind {
        LawRequestKind::Status => LawReply {
            outcome: LawOutcome::Status,
            tick: 17,
            text: FixedText::new(STATUS, "status").unwrap(),
        },
        LawRequestKind::Swap if law == "reject-me" => LawReply {
            outcome: LawOutcome::Rejected,
            tick: 0,
            text: FixedText::new("no law plugin `reject-me`", "reason").unwrap(),
        },
        LawRequestKind::Swap => LawReply {
            outcome: LawOutcome::Accepted,
            tick: 1234,
            text: FixedText::truncated(&format!(
                "{law} [{}: {}]",
                request.params_origin.as_str().unwrap(),
                request.params.as_str().unwrap()
            )),
        },
    }
}

/// A fake controller serving `instance` on its own thread until dropped.
struct FakeController {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl FakeController {
    fn start(instance: &str) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel();
        let (instance, flag) = (instance.to_string(), stop.clone());
        let thread = std::thread::spawn(move || {
            let ipc = Ipc::new(&instance, "fake-controller").unwrap();
            let server = LawControlServer::new(&ipc).unwrap();
            ready_tx.send(()).unwrap();
            while !flag.load(Ordering::Relaxed) {
                server.serve_pending(fake_answer).unwrap();
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        ready_rx.recv().expect("the fake controller started");
        Self {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for FakeController {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[test]
fn replies_of_a_controller_are_printed_with_their_exit_codes() {
    let instance = Instance::new("fake");
    let controller = FakeController::start(&instance.0);
    let i = instance.0.as_str();

    // Status: one line per top-level field, nested values compact, the reply's tick.
    let o = skyloop(&["law", "status", "--instance", i]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines.contains(&"tick: 17"), "{out}");
    assert!(lines.contains(&"law: passive"), "{out}");
    assert!(lines.contains(&"swaps: 1"), "{out}");
    assert!(
        lines.contains(&r#"params: {"gain":2.0,"on":true}"#),
        "{out}"
    );
    assert_eq!(lines.len(), 4, "{out}");

    // Status as JSON: the controller's JSON, indented, a document like every other
    // (schema_version first).
    let o = skyloop(&["law", "status", "--instance", i, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut shown: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(
        stdout(&o)
            .lines()
            .nth(1)
            .unwrap()
            .contains("\"schema_version\""),
        "{}",
        stdout(&o)
    );
    assert_eq!(
        shown.as_object_mut().unwrap().remove("schema_version"),
        Some(skyloop_runtime::results::SCHEMA_VERSION.into())
    );
    assert_eq!(
        shown,
        serde_json::from_str::<serde_json::Value>(STATUS).unwrap()
    );
    assert!(
        stdout(&o).lines().count() > 1,
        "not indented: {}",
        stdout(&o)
    );

    // Accepted: one line; the parameter file's content and name (as given) arrive.
    let params = TempFile::new("fake.ron", "(gain: 3.0)");
    let o = skyloop(&[
        "law",
        "swap",
        "--instance",
        i,
        "--law",
        "passive",
        "--params",
        params.path(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        stdout(&o),
        format!(
            "accepted: passive [{}: (gain: 3.0)] took over at tick 1234\n",
            params.path()
        )
    );

    // A relative path is sent absolute, against the CLI's directory.
    let dir = std::env::temp_dir();
    let o = skyloop_in(
        &dir,
        &["law", "swap", "--instance", i, "--law", "laws/libx.so"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let cwd = std::fs::canonicalize(&dir).unwrap();
    assert_eq!(
        stdout(&o),
        format!(
            "accepted: {} [: ] took over at tick 1234\n",
            cwd.join("laws/libx.so").display()
        )
    );

    // Rejected: the reason on stderr, exit 1, nothing on stdout.
    let o = skyloop(&["law", "swap", "--instance", i, "--law", "reject-me"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(stderr(&o), "rejected: no law plugin `reject-me`\n");
    assert!(o.stdout.is_empty());

    drop(controller);
}

#[test]
fn a_controller_that_does_not_answer_is_a_timeout_naming_the_instance() {
    let instance = Instance::new("silent");
    {
        let ipc = Ipc::new(&instance.0, "silent-controller").unwrap();
        let _server = LawControlServer::new(&ipc).unwrap();
        let o = skyloop(&[
            "law",
            "status",
            "--instance",
            &instance.0,
            "--timeout-ms",
            "200",
        ]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains("did not answer"), "{err}");
        assert!(err.contains(&format!("`{}`", instance.0)), "{err}");
    }
}
