//! Fault injection with the real binaries, part 1: one loop per instance and one writer
//! per topic (issue 12). Each test starts what a careless second user would — a second
//! `skyloop run`, a second copy of a service, a second publisher on a topic, a file
//! planted under the instance's names, a root another user owns — and asserts the clear
//! refusal and that the running loop is not disturbed (its lockstep digest equals the
//! in-process simulator's, no foreign sample). No wall-clock bound is asserted.

use crate::common;

use common::{bin_dir, skyloop, stderr, stdout, Instance};
use skyloop_runtime::guard::claim;
use skyloop_runtime::guard::ipc_root::DEFAULT_IPC_ROOT;
use skyloop_runtime::ports::{Ipc, PortError};
use skyloop_shared_types::messages::{Command, Estimate, Measurement, ServiceNames, Topic, Truth};
use std::path::{Path, PathBuf};
use std::process::{Command as Process, Output, Stdio};
use std::time::Duration;

fn prefix(instance: &str) -> String {
    ServiceNames::new(instance).unwrap().iceoryx_prefix()
}

/// Waits (bounded: 60 s of 10 ms polls) until some process holds `role` of `instance`.
fn wait_for_claim(instance: &str, role: &str) -> claim::Holder {
    for _ in 0..6000 {
        // Between taking the lock and writing its PID the holder's file is still empty
        // (read as PID 0): wait for the PID.
        if let Some(h) =
            claim::holder(Path::new(DEFAULT_IPC_ROOT), &prefix(instance), role).unwrap()
        {
            if h.pid != 0 {
                return h;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("nobody took the {role} claim of {instance}");
}

/// Runs a service binary that is expected to be refused; one that is not is killed after
/// a minute (bounded), so that a broken refusal fails the test instead of hanging it.
fn service(name: &str, args: &[&str]) -> Output {
    let mut child = Process::new(bin_dir().join(name))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    for _ in 0..6000 {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    panic!("{name} was not refused: it kept running");
}

fn sim_digest(args: &[&str]) -> String {
    let mut all = vec!["sim", "--digest"];
    all.extend_from_slice(args);
    let o = skyloop(&all);
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o)
        .lines()
        .find_map(|l| l.strip_prefix("digest ").map(str::to_string))
        .unwrap()
}

/// The message of a second writer on `topic`, from this test process.
fn second_writer<T: skyloop_runtime::ports::Message>(ipc: &Ipc, topic: Topic) -> String {
    match ipc.sender::<T>(topic) {
        Err(e @ PortError::SecondWriter { .. }) => e.to_string(),
        Err(e) => panic!("{topic:?}: another error: {e}"),
        Ok(_) => panic!("{topic:?}: a second writer was accepted"),
    }
}

#[test]
fn a_second_loop_service_or_writer_is_refused_and_the_running_loop_is_undisturbed() {
    let inst = Instance::new("dup");
    let out = inst.out();
    // Long enough (30 000 lockstep ticks, seconds) for the intruders below, which all
    // come once commands flow.
    let scenario = ["--scenario", "iso8608", "--duration", "30"];
    // The running loop: lockstep, so that its digest is exactly the simulator's.
    let mut first_args = vec!["run", "--lockstep", "--instance", &inst.name, "--out", &out];
    first_args.extend(scenario);
    let first = Process::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(&first_args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let supervisor = wait_for_claim(&inst.name, "run");
    let plant = wait_for_claim(&inst.name, "plant");
    assert_eq!(supervisor.pid, first.id());
    // Every writer of the loop exists once commands flow.
    common::wait_for_commands(&inst.name, 10);

    // A second `skyloop run` of the same instance.
    let second_out = inst.dir.join("second");
    let o = skyloop(&[
        "run",
        "--lockstep",
        "--instance",
        &inst.name,
        "--out",
        second_out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(&format!("instance `{}` is already in use", inst.name)),
        "{e}"
    );
    assert!(e.contains(&format!("PID {}", first.id())), "{e}");
    assert!(!second_out.join("run.json").exists());

    // A second copy of each service.
    for (binary, role) in [
        ("skyloop-plant", "plant"),
        ("skyloop-observer", "observer"),
        ("skyloop-controller", "controller"),
    ] {
        let holder = wait_for_claim(&inst.name, role);
        let o = service(binary, &["--instance", &inst.name]);
        assert_eq!(o.status.code(), Some(1), "{binary}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(&format!("its {role} is held by PID {}", holder.pid)),
            "{e}"
        );
    }
    assert_eq!(wait_for_claim(&inst.name, "plant").pid, plant.pid);

    // A second publisher on each topic, from another process (this test).
    {
        let intruder = Ipc::new(&inst.name, "intruder").unwrap();
        let texts = [
            second_writer::<Measurement>(&intruder, Topic::Measurement),
            second_writer::<Truth>(&intruder, Topic::Truth),
            second_writer::<Estimate>(&intruder, Topic::Estimate),
            second_writer::<Command>(&intruder, Topic::Command),
        ];
        for (text, leaf) in texts
            .iter()
            .zip(["measurement", "truth", "estimate", "command"])
        {
            assert!(
                text.contains(&format!("`{}/{leaf}` already has its writer", inst.name)),
                "{text}"
            );
        }
    }

    // A clean-up while the loop runs leaves everything alone, says why and exits 1.
    let o = skyloop(&["cleanup", "--instance", &inst.name]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stderr(&o).contains("is in use (its run is held by PID"),
        "{}",
        stderr(&o)
    );

    let o = first.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = inst.run_json();
    assert_eq!(run["outcome"], "completed");
    assert_eq!(run["foreign_commands"], 0);
    assert_eq!(
        run["services"]["skyloop-observer"]["foreign_measurements"],
        0
    );
    assert_eq!(
        run["services"]["skyloop-controller"]["foreign_estimates"],
        0
    );
    assert_eq!(
        run["trajectory_digest"].as_str().unwrap(),
        sim_digest(&scenario),
        "the running loop was disturbed"
    );
}

/// iceoryx2's global management segment of `instance`: a name anybody can compute.
fn global_management(instance: &str) -> PathBuf {
    PathBuf::from(format!(
        "/dev/shm/{}9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt",
        prefix(instance)
    ))
}

#[test]
fn a_fifo_planted_under_the_instances_names_is_refused_by_run_and_every_service() {
    let inst = Instance::new("fifo");
    let fifo = global_management(&inst.name);
    nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
    let o = inst.run(&["--lockstep"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains(&format!(
            "{}: is a FIFO, not a regular file",
            fifo.display()
        )),
        "{e}"
    );
    for binary in ["skyloop-plant", "skyloop-observer", "skyloop-controller"] {
        let o = service(binary, &["--instance", &inst.name]);
        assert_eq!(o.status.code(), Some(1), "{binary}");
        assert!(stderr(&o).contains("is a FIFO"), "{binary}: {}", stderr(&o));
    }
    std::fs::remove_file(&fifo).unwrap();
    // Once it is gone, the instance runs.
    let o = inst.run(&["--lockstep"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn another_users_file_under_the_instances_names_is_refused() {
    if nix::unistd::geteuid().as_raw() != 0 {
        eprintln!("skipped: needs root to make a file of another user");
        return;
    }
    let inst = Instance::new("squat");
    let squat = global_management(&inst.name);
    std::fs::write(&squat, [0u8; 16]).unwrap();
    nix::unistd::chown(&squat, Some(nix::unistd::Uid::from_raw(65534)), None).unwrap();
    let o = inst.run(&["--lockstep"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains(&squat.display().to_string()), "{e}");
    assert!(e.contains("(uid 65534), not by you"), "{e}");
    std::fs::remove_file(&squat).unwrap();
}

#[test]
fn a_root_writable_by_others_or_owned_by_another_user_is_refused() {
    let inst = Instance::new("root");
    let root = inst.dir.join("ipc");
    std::fs::create_dir(&root).unwrap();
    let run = |root: &Path| {
        Process::new(env!("CARGO_BIN_EXE_skyloop"))
            .args([
                "run",
                "--lockstep",
                "--instance",
                &inst.name,
                "--out",
                &inst.out(),
            ])
            .env("SKYLOOP_IPC_ROOT", root)
            .output()
            .unwrap()
    };
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o777)).unwrap();
    let o = run(&root);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("writable by other users (mode 0777)"), "{e}");
    if nix::unistd::geteuid().as_raw() == 0 {
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o700)).unwrap();
        nix::unistd::chown(&root, Some(nix::unistd::Uid::from_raw(65534)), None).unwrap();
        let o = run(&root);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(e.contains("owned by nobody (uid 65534), not by you"), "{e}");
        assert!(e.contains("SKYLOOP_IPC_ROOT"), "{e}");
    } else {
        eprintln!("skipped the foreign owner: needs root");
    }
    std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o700)).unwrap();
    nix::unistd::chown(&root, Some(nix::unistd::geteuid()), None).unwrap();
    let o = run(&root);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_claim_left_by_a_killed_service_is_taken_over() {
    let inst = Instance::new("takeover");
    // A plant waiting for peers that never come, killed with its claim held.
    let mut plant = Process::new(bin_dir().join("skyloop-plant"))
        .args(["--instance", &inst.name])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    assert_eq!(wait_for_claim(&inst.name, "plant").pid, plant.id());
    // Killed once its ports are up (its start event is out), not while it creates a
    // service: a creator killed mid-creation leaves that service hanging in creation
    // for the next one (iceoryx2's HangsInCreation), which is not what this is about.
    let ipc = Ipc::new(&inst.name, "probe").unwrap();
    let events = ipc
        .polling_receiver::<skyloop_shared_types::messages::ServiceEvent>(Topic::Events(
            skyloop_shared_types::messages::EventSource::Plant,
        ))
        .unwrap();
    let start = std::time::Instant::now();
    while events.try_receive().unwrap().is_none() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the plant never started"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    drop(events);
    drop(ipc);
    plant.kill().unwrap();
    plant.wait().unwrap();
    let o = inst.run(&["--lockstep"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(inst.run_json()["outcome"], "completed");
}
