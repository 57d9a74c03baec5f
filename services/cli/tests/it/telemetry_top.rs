//! Issue 15, live telemetry, against the real binaries: `skyloop top --json` beside a
//! real-time `skyloop run` ends when the loop does, with the plant's last stats equal to
//! run.json's counters; `top --once --json` beside services started as a deployment starts
//! them (`--forever`) shows the plant's latency and a growing tick count; with nothing
//! running it exits 1 in one line and `list` says so; a user who does not own the loop's
//! IPC root is refused at once, and root reaches a loop of another user (as it reaches the
//! systemd units' `skyloop` user); and the screen itself, in a real terminal (tmux),
//! shows the instance, its three services, the law and the plant's rate, and quits on `q`.
//!
//! Nothing here is timed: every wait is on what the loop or the screen did, bounded by a
//! minute only so that a broken build fails instead of hanging.

use crate::common;

use common::{bin_dir, stderr, stdout, wait_for_commands, Instance, Running};
use serde_json::Value;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A guard against a hang, not a measurement.
const PATIENCE: Duration = Duration::from_secs(60);
/// The unprivileged user of the ownership tests.
const NOBODY: u32 = 65534;

fn skyloop() -> Command {
    Command::new(env!("CARGO_BIN_EXE_skyloop"))
}

/// Runs `skyloop args` with `SKYLOOP_IPC_ROOT=root` (unset for `None`).
fn skyloop_at(root: Option<&Path>, args: &[&str]) -> Output {
    let mut cmd = skyloop();
    cmd.args(args);
    match root {
        Some(r) => cmd.env("SKYLOOP_IPC_ROOT", r),
        None => cmd.env_remove("SKYLOOP_IPC_ROOT"),
    };
    cmd.output().unwrap()
}

/// The `top --once --json` document of `instance`.
fn top_once(instance: &str) -> Value {
    let o = skyloop_at(None, &["top", "--once", "--json", "--instance", instance]);
    assert!(o.status.success(), "{}\n{}", stdout(&o), stderr(&o));
    let doc: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(doc["schema"], "skyloop.top.v1", "{doc}");
    assert_eq!(doc["instances"][0]["instance"], instance, "{doc}");
    doc
}

/// Every stage of a report: p50 ≤ p99 ≤ max over the window and since start.
fn assert_stages_ordered(report: &Value) {
    for (name, stage) in report["stages"].as_object().unwrap() {
        for span in ["window", "total"] {
            let p = &stage[span];
            let (p50, p99, max) = (
                p["p50_us"].as_f64().unwrap(),
                p["p99_us"].as_f64().unwrap(),
                p["max_us"].as_f64().unwrap(),
            );
            assert!(
                p50 <= p99 && p99 <= max,
                "{} {name} {span}: p50 {p50} p99 {p99} max {max}",
                report["service"]
            );
        }
    }
}

/// Waits for `child` to exit (a minute at most, else it is killed and the test fails).
fn wait_exit(child: &mut std::process::Child, what: &str) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > PATIENCE {
            let _ = child.kill();
            panic!("{what} did not end within a minute");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn top_json_streams_until_the_run_ends_and_its_last_plant_stats_are_run_json_s_counters() {
    let inst = Instance::new("topstream");
    let out = inst.out();
    let mut run = skyloop()
        .args(["run", "--instance", &inst.name, "--out", &out])
        .args(["--duration", "3", "--max-miss-ratio", "1"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_commands(&inst.name, 10);
    let mut top = skyloop()
        .args(["top", "--json", "--instance", &inst.name])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let run_status = wait_exit(&mut run, "skyloop run");
    assert!(run_status.success(), "skyloop run: {run_status}");
    // It ends by itself once the loop's claims are gone.
    let top_status = wait_exit(&mut top, "skyloop top --json after the run ended");
    let o = top.wait_with_output().unwrap();
    assert!(
        top_status.success(),
        "top --json: {top_status}\n{}",
        stderr(&o)
    );

    let reports: Vec<Value> = stdout(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    for r in &reports {
        assert_eq!(r["schema"], "skyloop.stats.v1");
        assert_eq!(r["instance"], inst.name.as_str());
        assert_stages_ordered(r);
    }
    for service in ["observer", "controller"] {
        assert!(
            reports.iter().any(|r| r["service"] == service),
            "no {service} stats in the stream"
        );
    }
    let plant = reports
        .iter()
        .rfind(|r| r["service"] == "plant")
        .expect("plant stats in the stream");
    let j = inst.run_json();
    for (report, run_json) in [
        ("handled", "ticks"),
        ("misses", "misses"),
        ("late", "late"),
        ("safe_state_ticks", "safe_state_ticks"),
    ] {
        assert_eq!(
            plant[report], j[run_json],
            "the plant's last stats `{report}` against run.json `{run_json}`\n{plant}"
        );
    }
    assert!(j["ticks"].as_u64().unwrap() > 0, "{j}");
    let e2e = &plant["stages"]["end_to_end"]["total"];
    assert!(
        e2e["count"].as_u64().unwrap() <= plant["handled"].as_u64().unwrap(),
        "{plant}"
    );
    assert!(e2e["count"].as_u64().unwrap() > 0, "{plant}");
}

/// Observer, controller and a `--forever` plant, started by hand as the units start them.
fn forever_loop(inst: &Instance) -> [Running; 3] {
    let name = inst.name.as_str();
    let observer = Running::spawn("skyloop-observer", &["--instance", name]);
    let controller = Running::spawn("skyloop-controller", &["--instance", name]);
    let plant = Running::spawn(
        "skyloop-plant",
        &["--instance", name, "--forever", "--scenario", "sine"],
    );
    wait_for_commands(name, 10);
    [observer, controller, plant]
}

#[test]
fn top_once_shows_a_forever_loop_s_latency_rate_and_growing_ticks() {
    let inst = Instance::new("toponce");
    let services = forever_loop(&inst);
    let first = top_once(&inst.name);
    let plant = &first["instances"][0]["services"]["plant"];
    let e2e = &plant["stages"]["end_to_end"]["window"];
    assert!(e2e["count"].as_u64().unwrap() > 0, "{plant}");
    assert!(e2e["p99_us"].as_f64().unwrap() > 0.0, "{plant}");
    assert!(plant["rate_hz"].as_f64().unwrap() > 0.0, "{plant}");
    for service in ["observer", "controller"] {
        let s = &first["instances"][0]["services"][service];
        assert_eq!(s["service"], service, "{first}");
        assert_stages_ordered(s);
    }
    assert_eq!(
        first["instances"][0]["services"]["controller"]["law"]["name"],
        "skyhook-nonlinear"
    );
    std::thread::sleep(Duration::from_secs(1));
    let second = top_once(&inst.name);
    let handled = |doc: &Value| doc["instances"][0]["services"]["plant"]["handled"].as_u64();
    assert!(
        handled(&second).unwrap() > handled(&first).unwrap(),
        "{first}\n{second}"
    );
    drop(services); // SIGTERM
}

/// A private, empty directory (mode `mode`, owner `uid`) under /tmp: an IPC root.
struct Dir(PathBuf);

impl Dir {
    fn new(test: &str, mode: u32, uid: Option<u32>) -> Self {
        let path =
            std::env::temp_dir().join(format!("skyloop-top-root-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir(&path).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).unwrap();
        if let Some(uid) = uid {
            nix::unistd::chown(
                &path,
                Some(nix::unistd::Uid::from_raw(uid)),
                Some(nix::unistd::Gid::from_raw(uid)),
            )
            .unwrap();
        }
        Self(path)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Exactly one line on stderr; it.
fn one_line(o: &Output) -> String {
    let err = stderr(o);
    assert_eq!(err.lines().count(), 1, "not one line:\n{err}");
    err.trim_end().to_string()
}

#[test]
fn with_nothing_running_top_once_exits_1_in_one_line_and_list_says_so() {
    let root = Dir::new("empty", 0o700, None);
    let shown = root.0.display().to_string();
    let o = skyloop_at(Some(&root.0), &["top", "--once", "--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stdout(&o).is_empty(), "{}", stdout(&o));
    assert_eq!(
        one_line(&o),
        format!("skyloop: error: no skyloop instance is running under {shown}")
    );
    let o = skyloop_at(Some(&root.0), &["top", "--json", "--instance", "gone"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(one_line(&o).contains("instance `gone` is not running under"));

    let o = skyloop_at(Some(&root.0), &["list"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stdout(&o),
        format!("no skyloop instance is running under {shown}\n")
    );
    let o = skyloop_at(Some(&root.0), &["list", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(doc["schema"], "skyloop.list.v1");
    assert_eq!(doc["instances"], Value::Array(Vec::new()));
}

#[test]
fn list_shows_each_service_with_its_pid_and_the_plant_s_rate() {
    let inst = Instance::new("toplist");
    let services = forever_loop(&inst);
    let o = skyloop_at(None, &["list", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let ours = doc["instances"]
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["instance"] == inst.name.as_str())
        .unwrap_or_else(|| panic!("{} not listed: {doc}", inst.name))
        .clone();
    let roles: Vec<&str> = ours["services"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["role"].as_str().unwrap())
        .collect();
    assert_eq!(roles, ["plant", "observer", "controller"], "{ours}");
    let plant = &ours["services"][0];
    assert!(plant["pid"].as_u64().unwrap() > 0, "{plant}");
    assert!(plant["rate_hz"].as_f64().unwrap() > 0.0, "{plant}");
    assert!(plant["misses"].is_u64(), "{plant}");
    let text = stdout(&skyloop_at(None, &["list"]));
    assert!(
        text.contains(&format!("{} (under /tmp/iceoryx2)", inst.name)),
        "{text}"
    );
    drop(services);
}

/// True when this test runs as root and `NOBODY` can run the built binaries (CI runs as
/// root; a checkout in a private home directory is not reachable by other users).
fn can_run_as_nobody() -> bool {
    if !nix::unistd::geteuid().is_root() {
        eprintln!("telemetry_top: skipped: needs root to run a command as another user");
        return false;
    }
    let ok = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .arg("--version")
        .uid(NOBODY)
        .gid(NOBODY)
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        eprintln!(
            "telemetry_top: skipped: uid {NOBODY} cannot run {}",
            env!("CARGO_BIN_EXE_skyloop")
        );
    }
    ok
}

#[test]
fn a_user_who_does_not_own_the_ipc_root_is_refused_at_once_in_one_line() {
    if !can_run_as_nobody() {
        return;
    }
    // Root's root directory, as /run/skyloop is the skyloop user's.
    let root = Dir::new("foreign", 0o755, None);
    let as_nobody = |args: &[&str]| {
        skyloop()
            .args(args)
            .env("SKYLOOP_IPC_ROOT", &root.0)
            .uid(NOBODY)
            .gid(NOBODY)
            .output()
            .unwrap()
    };
    for args in [
        &["list"][..],
        &["top", "--once", "--json"],
        &["top", "--json"],
        &["top"],
        // A timeout would say "did not answer within"; the refusal comes first.
        &["law", "status", "--instance", "x", "--timeout-ms", "600000"],
        &["law", "swap", "--instance", "x", "--law", "passive"],
    ] {
        let o = as_nobody(args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        let line = one_line(&o);
        assert!(
            line.contains(&format!(
                "iceoryx2 root {} belongs to root",
                root.0.display()
            )) && line.contains("sudo skyloop"),
            "{args:?}: {line}"
        );
    }
}

#[test]
fn root_reaches_a_loop_of_another_user_as_that_user() {
    if !can_run_as_nobody() {
        return;
    }
    let root = Dir::new("theirs", 0o700, Some(NOBODY));
    let inst = Instance::new("topnobody");
    let name = inst.name.as_str();
    let spawn = |bin: &str, args: &[&str]| {
        Running::from_command(
            Command::new(bin_dir().join(bin))
                .args(args)
                .env("SKYLOOP_IPC_ROOT", &root.0)
                .uid(NOBODY)
                .gid(NOBODY),
        )
    };
    let _observer = spawn("skyloop-observer", &["--instance", name]);
    let _controller = spawn("skyloop-controller", &["--instance", name]);
    let _plant = spawn(
        "skyloop-plant",
        &["--instance", name, "--forever", "--scenario", "flat"],
    );
    // As root, with the root given: it becomes nobody and reads the stats.
    let start = Instant::now();
    let doc = loop {
        let o = skyloop_at(
            Some(&root.0),
            &["top", "--once", "--json", "--instance", name],
        );
        let err = stderr(&o);
        assert!(
            err.contains(&format!("running as nobody (uid {NOBODY})")),
            "{err}"
        );
        if o.status.success() {
            let doc: Value = serde_json::from_str(&stdout(&o)).unwrap();
            if doc["instances"][0]["services"]["plant"]["handled"].as_u64() > Some(0) {
                break doc;
            }
        }
        assert!(start.elapsed() < PATIENCE, "no stats of {name}: {err}");
        std::thread::sleep(Duration::from_millis(200));
    };
    assert!(doc["instances"][0]["services"]["controller"]["law"]["name"].is_string());
    // `law status` the same way.
    let o = skyloop_at(Some(&root.0), &["law", "status", "--instance", name]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("skyhook"), "{}", stdout(&o));
}

/// A tmux server on a private socket (`-L`), killed on drop, so that the test never
/// touches a user's tmux.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn cmd(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .args(["-L", &self.socket, "-f", "/dev/null"])
            .args(args)
            .output()
            .unwrap()
    }

    fn pane(&self) -> Option<String> {
        let o = self.cmd(&["capture-pane", "-p", "-t", "top"]);
        o.status.success().then(|| stdout(&o))
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.cmd(&["kill-server"]);
    }
}

/// True when tmux is installed (scripts/test.sh installs it; otherwise the test says so).
fn have_tmux() -> bool {
    let found = Command::new("tmux").arg("-V").output().is_ok();
    if !found {
        eprintln!(
            "telemetry_top: skipped: tmux is not installed (scripts/install-tmux.sh installs it)"
        );
    }
    found
}

#[test]
fn the_screen_in_a_real_terminal_shows_the_loop_and_quits_on_q() {
    if !have_tmux() {
        return;
    }
    let inst = Instance::new("toptui");
    let services = forever_loop(&inst);
    let tmux = Tmux {
        socket: format!("skyloop-test-{}", std::process::id()),
    };
    let command = format!(
        "exec env -u SKYLOOP_IPC_ROOT {} top --instance {}",
        env!("CARGO_BIN_EXE_skyloop"),
        inst.name
    );
    let o = tmux.cmd(&[
        "new-session",
        "-d",
        "-s",
        "top",
        "-x",
        "120",
        "-y",
        "40",
        &command,
    ]);
    assert!(o.status.success(), "tmux: {}", stderr(&o));

    // The rate column of a service's row, once its stats have come (`–` before).
    let rate = |screen: &str, service: &str| -> Option<f64> {
        let row = screen
            .lines()
            .find(|l| l.starts_with(&format!("{service} ")))?;
        row.split_whitespace().nth(2)?.parse().ok()
    };
    let names = ["plant", "observer", "controller"];
    let start = Instant::now();
    let screen = loop {
        let screen = tmux.pane().unwrap_or_default();
        if screen.contains(&inst.name) && names.iter().all(|s| rate(&screen, s).is_some()) {
            break screen;
        }
        assert!(
            start.elapsed() < PATIENCE,
            "the screen never showed {} and the rate of its three services:\n{screen}",
            inst.name
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    assert!(
        screen.starts_with(&format!(
            "skyloop top  instance {} (this host)  [1/1]",
            inst.name
        )),
        "{screen}"
    );
    for service in names {
        let row = screen.lines().find(|l| l.starts_with(service)).unwrap();
        assert_eq!(row.split_whitespace().nth(1), Some("up"), "{screen}");
    }
    assert!(rate(&screen, "plant").unwrap() > 0.0, "{screen}");
    assert!(screen.contains("law skyhook-nonlinear"), "{screen}");
    assert!(screen.contains("end_to_end"), "{screen}");

    let o = tmux.cmd(&["send-keys", "-t", "top", "q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let start = Instant::now();
    while tmux.cmd(&["has-session", "-t", "top"]).status.success() {
        assert!(
            start.elapsed() < PATIENCE,
            "`q` did not end skyloop top:\n{}",
            tmux.pane().unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(services);
}
