//! The start-up deadline ends a process whose start-up really blocks: the test runs
//! itself again as a child that arms a deadline and then opens a FIFO for reading — an
//! `open` that blocks until a writer appears, as iceoryx2's did on a FIFO planted under a
//! loop's names — and checks that the child ends with exit status 1 and a message naming
//! what it was doing. No time is asserted; the test only needs the child to end.

use skyloop_runtime::guard::startup::{StartupDeadline, STARTUP_TIMEOUT_EXIT};
use std::process::Command;
use std::time::Duration;

const CHILD_ENV: &str = "SKYLOOP_TEST_BLOCKED_STARTUP_FIFO";

#[test]
fn a_start_up_blocked_in_open_ends_with_an_error_naming_its_stage() {
    if let Some(fifo) = std::env::var_os(CHILD_ENV) {
        // The child: block in the start-up, as a service would inside iceoryx2.
        skyloop_runtime::logging::init("blocked-child");
        let deadline = StartupDeadline::arm(
            "blocked-child",
            "deadline-test",
            Duration::from_millis(300),
            move || vec![std::path::PathBuf::from("/dev/shm/skyloop_deadline-test_x")],
        )
        .unwrap();
        deadline.stage("opening a planted FIFO");
        let _ = std::fs::File::open(&fifo);
        unreachable!("opening a FIFO without a writer blocks");
    }
    let dir = std::env::temp_dir().join(format!("skyloop-deadline-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("planted");
    nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
    let out = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "startup_deadline::a_start_up_blocked_in_open_ends_with_an_error_naming_its_stage",
            "--nocapture",
        ])
        .env(CHILD_ENV, &fifo)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(STARTUP_TIMEOUT_EXIT), "{stderr}");
    assert!(
        stderr.contains("the start-up of instance `deadline-test` did not finish within 0.3 s"),
        "{stderr}"
    );
    assert!(stderr.contains("while opening a planted FIFO"), "{stderr}");
    assert!(
        stderr.contains("skyloop cleanup --instance deadline-test"),
        "{stderr}"
    );
    assert!(
        stderr.contains("/dev/shm/skyloop_deadline-test_x"),
        "{stderr}"
    );
}
