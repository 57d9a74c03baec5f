//! Fault injection with the real binaries, part 2: nothing is lost (issue 12). A
//! read-only or full output directory is refused before any process starts; a disk that
//! fills during the work gives a clear error and leaves no temporary file; a child killed
//! mid-run, SIGTERM and Ctrl-C still leave a run.json with its outcome and what the run
//! had; a run above its miss ratio writes its results and exits 1; a run of 0 ticks is
//! refused. No wall-clock bound is asserted.

use crate::common;

use common::{skyloop, stderr, Instance};
use skyloop_runtime::guard::claim;
use skyloop_runtime::guard::ipc_root::DEFAULT_IPC_ROOT;
use skyloop_shared_types::messages::ServiceNames;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A small tmpfs mounted for a test (root only), unmounted on drop.
struct SmallDisk(PathBuf);

impl SmallDisk {
    /// `options` e.g. `size=64k` or `ro,size=64k`; `None` when mounting is not possible.
    fn mount(dir: &Path, options: &str) -> Option<Self> {
        std::fs::create_dir_all(dir).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(dir)
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        ok.then(|| Self(dir.to_path_buf()))
    }

    /// Fills the disk to the last byte.
    fn fill(&self) {
        let _ = Command::new("dd")
            .args(["if=/dev/zero", "bs=4k", "status=none"])
            .arg(format!("of={}", self.0.join("filler").display()))
            .status();
    }

    fn entries(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

fn no_processes_started(instance: &str) -> bool {
    skyloop_runtime::ports::instance_files(instance).is_empty()
}

#[test]
fn a_read_only_output_directory_is_refused_before_any_process_starts() {
    let inst = Instance::new("readonly");
    let dir = inst.dir.join("out");
    // Root writes through permissions: a read-only mount is read-only for root too.
    let disk = SmallDisk::mount(&dir, "ro,size=64k");
    if disk.is_none() {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o555)).unwrap();
        eprintln!("no tmpfs (not root): a mode-0555 directory instead");
    }
    let o = skyloop(&[
        "run",
        "--instance",
        &inst.name,
        "--out",
        dir.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("cannot take the run's results"), "{e}");
    let why = if disk.is_some() {
        "Read-only file system"
    } else {
        "Permission denied"
    };
    assert!(e.contains(why), "{e}");
    assert!(no_processes_started(&inst.name));
}

#[test]
fn a_full_output_directory_is_refused_before_any_process_starts() {
    let inst = Instance::new("full");
    let dir = inst.dir.join("out");
    let Some(disk) = SmallDisk::mount(&dir, "size=64k") else {
        eprintln!("skipped: needs root to mount a small tmpfs");
        return;
    };
    disk.fill();
    let o = skyloop(&[
        "run",
        "--instance",
        &inst.name,
        "--out",
        dir.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("No space left on device"), "{e}");
    assert!(no_processes_started(&inst.name));
    assert_eq!(
        disk.entries(),
        vec!["filler".to_string()],
        "no temporary file"
    );
}

#[test]
fn a_disk_that_fills_during_the_work_gives_a_clear_error_and_no_temporary_file() {
    let inst = Instance::new("fills");
    let dir = inst.dir.join("out");
    // Room for the small files, not for the time series of a 10 s run (≈ 2 MB).
    let Some(disk) = SmallDisk::mount(&dir, "size=256k") else {
        eprintln!("skipped: needs root to mount a small tmpfs");
        return;
    };
    let o = skyloop(&[
        "sim",
        "--scenario",
        "bump",
        "--duration",
        "10",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("No space left on device"), "{e}");
    assert!(e.contains("timeseries.csv"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    let left = disk.entries();
    assert!(
        left.iter().all(|n| !n.contains(".tmp")),
        "temporary files left: {left:?}"
    );
}

/// Starts `skyloop run` of `instance` in its own process group (as a shell job is).
fn start_run(inst: &Instance, extra: &[&str]) -> Child {
    let out = inst.out();
    let mut args = vec![
        "run",
        "--scenario",
        "flat",
        "--duration",
        "60",
        "--max-miss-ratio",
        "1",
        "--instance",
        &inst.name,
        "--out",
        &out,
    ];
    args.extend_from_slice(extra);
    Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap()
}

/// The PIDs of the plant, observer and controller of `instance` once the loop ticks:
/// waits (bounded) for their claims, then for a command of tick 100 or later.
fn wait_running(instance: &str) -> [u32; 3] {
    let prefix = ServiceNames::new(instance).unwrap().iceoryx_prefix();
    let mut pids = [0u32; 3];
    for (i, role) in ["plant", "observer", "controller"].iter().enumerate() {
        for _ in 0..6000 {
            if let Some(h) = claim::holder(Path::new(DEFAULT_IPC_ROOT), &prefix, role).unwrap() {
                if h.pid != 0 {
                    pids[i] = h.pid;
                    break;
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        assert_ne!(pids[i], 0, "no {role}");
    }
    common::wait_for_commands(instance, 100);
    pids
}

fn finish(child: Child) -> (Option<i32>, String) {
    let o = child.wait_with_output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_killed_child_still_leaves_run_json_with_its_outcome_and_the_plants_summary() {
    let inst = Instance::new("killed");
    let run = start_run(&inst, &[]);
    let [_, _, controller] = wait_running(&inst.name);
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(controller as i32),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let (code, e) = finish(run);
    assert_eq!(code, Some(1), "{e}");
    assert!(
        e.contains("child-died: skyloop-controller (SIGKILL)"),
        "{e}"
    );
    let json = inst.run_json();
    assert_eq!(json["outcome"], "child-died: skyloop-controller (SIGKILL)");
    assert!(json["ticks"].as_u64().unwrap() > 0, "{json}");
    assert!(
        json["services"]["skyloop-observer"]["estimates"]
            .as_u64()
            .unwrap()
            > 0
    );
    assert!(
        json["services"]["skyloop-controller"].is_null(),
        "it died unwritten"
    );
}

#[test]
fn sigterm_and_ctrl_c_leave_run_json_with_outcome_interrupted() {
    for (signal, to_group) in [
        (nix::sys::signal::Signal::SIGTERM, false),
        (nix::sys::signal::Signal::SIGINT, true),
    ] {
        let inst = Instance::new(&format!("stop-{}", signal.as_str()));
        let run = start_run(&inst, &[]);
        wait_running(&inst.name);
        // Ctrl-C reaches the whole foreground process group; SIGTERM only the supervisor.
        let pid = run.id() as i32;
        let target = nix::unistd::Pid::from_raw(if to_group { -pid } else { pid });
        nix::sys::signal::kill(target, signal).unwrap();
        let (code, e) = finish(run);
        assert_eq!(code, Some(1), "{signal}: {e}");
        let json = inst.run_json();
        assert_eq!(json["outcome"], "interrupted", "{signal}");
        let ticks = json["ticks"].as_u64().unwrap();
        assert!(ticks > 0 && ticks < 60_000, "{signal}: {ticks}");
        for service in ["skyloop-observer", "skyloop-controller"] {
            assert!(json["services"][service].is_object(), "{signal}: {service}");
        }
        assert!(
            skyloop_runtime::ports::instance_files(&inst.name).is_empty(),
            "{signal}: leftovers"
        );
    }
}

#[test]
fn a_run_above_its_miss_ratio_writes_its_results_and_exits_1() {
    let inst = Instance::new("missratio");
    // Every second command delayed past its deadline: half the ticks miss.
    let o = inst.run(&[
        "--scenario",
        "bump",
        "--duration",
        "1",
        "--inject-delay-us",
        "2500",
        "--inject-every",
        "2",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("more than max_miss_ratio 0.01"), "{e}");
    let json = inst.run_json();
    assert_eq!(json["outcome"], "completed");
    assert!(json["failure"].as_str().unwrap().contains("max_miss_ratio"));
    assert!(json["misses"].as_u64().unwrap() > 10);
}

#[test]
fn a_run_of_zero_ticks_is_refused_before_any_process_starts() {
    let inst = Instance::new("zeroticks");
    let o = inst.run(&["--duration", "0.0004"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("a run of 0 ticks"), "{e}");
    assert!(no_processes_started(&inst.name));
    assert!(!inst.dir.join("run.json").exists());
}

#[test]
fn the_plants_summary_to_a_full_stdout_is_an_error_not_a_panic() {
    let inst = Instance::new("plantfull");
    let observer = common::Running::spawn("skyloop-observer", &["--instance", &inst.name]);
    let controller = common::Running::spawn("skyloop-controller", &["--instance", &inst.name]);
    let o = Command::new(common::bin_dir().join("skyloop-plant"))
        .args(["--instance", &inst.name, "--lockstep", "--duration", "0.2"])
        .stdout(std::fs::File::create("/dev/full").unwrap())
        .output()
        .unwrap();
    drop((observer, controller));
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("cannot write the summary to standard output"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
}
