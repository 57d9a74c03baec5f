//! Issue 7: the systemd deployment, for real. The units of `configs/systemd/` run under a
//! real systemd, PID 1 of a private set of namespaces (`scripts/systemd-namespace.sh`:
//! the host's file system read-only in there, private tmpfs and overlays wherever systemd
//! or the installer writes), installed by `scripts/install-systemd.sh --bin-dir` from the
//! binaries and plugins cargo built. The test checks what a deployment relies on:
//!
//! - the units pass `systemd-analyze verify` without a word, and every service's
//!   `systemd-analyze security` verdict is OK or better (the scores are printed);
//! - `skyloop@t1.target` brings up observer, controller and plant (`Type=notify`: active
//!   only after READY=1), with SCHED_FIFO and mlockall granted under the hardening, their
//!   logs in the journal under their own identifiers as native entries (the events'
//!   fields, `SERVICE`, `INSTANCE`, info at priority 6), and the plant's STATUS= ticking;
//! - a swap the controller refuses is a warning (priority 4, with `SERVICE` and
//!   `INSTANCE`) that `journalctl -p warning` shows without the info entries, and the
//!   accepted swap's entry has its `TICK`;
//! - the CLI, as the `skyloop` user with `SKYLOOP_IPC_ROOT=/run/skyloop`, reaches the
//!   controller (`law status`) and swaps its law (a plugin dlopen'ed under
//!   `MemoryDenyWriteExecute=`); and as root without `SKYLOOP_IPC_ROOT`, as an operator
//!   types it, `skyloop top --once --json`, `list` and `law status` find `/run/skyloop`,
//!   become the `skyloop` user and reach the loop (issue 15);
//! - a `kill -9`ed controller is restarted by systemd (NRestarts + 1, a new MainPID), the
//!   plant goes to the safe state meanwhile and leaves it once the new controller runs;
//! - a SIGSTOPped plant stops its WATCHDOG=1, systemd kills and restarts it (result
//!   `watchdog` in the journal, NRestarts + 1) and the loop ticks again;
//! - stopping the target stops all three cleanly and leaves nothing of the instance in
//!   /dev/shm or in iceoryx2's root directory (the units' `ExecStopPost=skyloop cleanup`);
//! - `systemctl exit` ends the namespace with no process left (its cgroup is removed);
//! - (a second test, one namespace at a time) the flight recorder the target starts:
//!   `Type=notify` and active before the plant starts, STATUS= counting messages,
//!   SCHED_OTHER and never on the plant's CPU 0, its StateDirectory the `skyloop` user's;
//!   at the stop its segment is finished and replays bit for bit from tick 0, exports to
//!   CSV, and the next start goes on with the next segment.
//!
//! - (a third test, no systemd needed) the unit files themselves: the telemetry bridge is
//!   the only unit with a network, every other one keeps `PrivateNetwork=yes`,
//!   `IPAddressDeny=any` and `RestrictAddressFamilies=AF_UNIX`, and the installer installs
//!   every unit file there is.
//!
//! Needs root and systemd (installed with apt-get if missing); without them it says why
//! it skips. Everything waits on state with generous timeouts; nothing is timed.

use nix::unistd::geteuid;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// The loop instance (iceoryx2 namespace) the units run; private to the namespace.
const INSTANCE: &str = "t1";
/// Generous bound for anything to happen (a restart, a status update, a stop).
const PATIENCE: Duration = Duration::from_secs(120);
/// Between two looks at the state.
const POLL: Duration = Duration::from_millis(200);
const SYSTEMD: &str = "/lib/systemd/systemd";
/// The recorder's state directory (`StateDirectory=skyloop/recordings`).
const RECORDINGS: &str = "/var/lib/skyloop/recordings";

/// One namespace at a time: two real-time loops on the same CPU 0 would disturb each
/// other's timing, and the tests of this file run on parallel threads.
static ONE_NAMESPACE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Where cargo put the binaries and plugins (the installer's `--bin-dir`).
fn bin_dir() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_skyloop"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn unit(service: &str) -> String {
    format!("skyloop-{service}@{INSTANCE}.service")
}

fn target() -> String {
    format!("skyloop@{INSTANCE}.target")
}

const SERVICES: [&str; 3] = ["observer", "controller", "plant"];
/// The loop's three services and the flight recorder: what the target starts.
const ALL_UNITS: [&str; 4] = ["observer", "controller", "plant", "recorder"];

/// A line on stderr that the test harness does not capture (`eprintln!` output of a
/// passing test is swallowed): the skip reason, the scores and the duration are for the
/// CI log.
fn report(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "systemd_deploy: {line}");
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn describe(what: &str, o: &Output) -> String {
    format!(
        "{what}: {}\n--- stdout\n{}\n--- stderr\n{}",
        o.status,
        text(&o.stdout),
        text(&o.stderr)
    )
}

/// A systemd booted by `scripts/systemd-namespace.sh`; shut down (and its state removed
/// unless the test failed) on drop, whatever happened.
struct Namespace {
    script: PathBuf,
    state: PathBuf,
    pid1: u32,
    down: bool,
}

impl Namespace {
    fn boot(state: PathBuf) -> Self {
        let script = repo().join("scripts/systemd-namespace.sh");
        let owner = std::process::id().to_string();
        let o = Command::new(&script)
            .arg("boot")
            .arg(&state)
            .args(["--owner", &owner])
            .output()
            .expect("run scripts/systemd-namespace.sh");
        assert!(
            o.status.success(),
            "{}",
            describe("booting systemd in a namespace", &o)
        );
        let pid1 = text(&o.stdout)
            .trim()
            .parse()
            .expect("the namespace's PID 1");
        Self {
            script,
            state,
            pid1,
            down: false,
        }
    }

    /// Runs `args` inside the namespace.
    fn run(&self, args: &[&str]) -> Output {
        Command::new(&self.script)
            .arg("run")
            .arg(&self.state)
            .arg("--")
            .args(args)
            .output()
            .expect("run a command in the namespace")
    }

    /// Runs the installed `skyloop ARGS` inside the namespace as the `skyloop` user,
    /// through the services' iceoryx2 root.
    fn as_skyloop(&self, args: &[&str]) -> Output {
        let mut cmd = vec![
            "setpriv",
            "--reuid=skyloop",
            "--regid=skyloop",
            "--init-groups",
            "env",
            "SKYLOOP_IPC_ROOT=/run/skyloop",
            "/usr/local/bin/skyloop",
        ];
        cmd.extend_from_slice(args);
        self.run(&cmd)
    }

    /// Runs `args` inside the namespace; it must succeed. Its standard output.
    fn ok(&self, args: &[&str]) -> String {
        let o = self.run(args);
        assert!(o.status.success(), "{}", describe(&args.join(" "), &o));
        text(&o.stdout)
    }

    /// One property of a unit (`systemctl show -P`).
    fn property(&self, unit: &str, name: &str) -> String {
        self.ok(&["systemctl", "show", "-P", name, unit])
            .trim()
            .to_string()
    }

    fn main_pid(&self, unit: &str) -> u32 {
        self.property(unit, "MainPID").parse().unwrap()
    }

    fn restarts(&self, unit: &str) -> u32 {
        self.property(unit, "NRestarts").parse().unwrap()
    }

    fn running(&self, unit: &str) -> bool {
        self.property(unit, "ActiveState") == "active"
            && self.property(unit, "SubState") == "running"
    }

    /// The unit's journal (its own lines and systemd's about it).
    fn journal(&self, unit: &str) -> String {
        self.ok(&["journalctl", "--no-pager", "-o", "cat", "-u", unit])
    }

    /// The journal entries `journalctl ARGS` selects, each as `-o json` gives it (one
    /// object per entry, every field a string).
    fn journal_entries(&self, args: &[&str]) -> Vec<serde_json::Value> {
        let mut cmd = vec!["journalctl", "--no-pager", "-o", "json"];
        cmd.extend_from_slice(args);
        self.ok(&cmd)
            .lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
            .collect()
    }

    /// The plant's STATUS= line, parsed.
    fn plant_status(&self) -> Option<PlantStatus> {
        PlantStatus::parse(&self.property(&unit("plant"), "StatusText"))
    }

    /// `systemctl exit`, then the script waits for PID 1 to end and removes the
    /// namespace's cgroup (which fails while any process is left in it).
    fn shutdown(&mut self) -> Result<(), String> {
        self.down = true;
        let o = Command::new(&self.script)
            .arg("shutdown")
            .arg(&self.state)
            .output()
            .map_err(|e| format!("cannot run the shutdown: {e}"))?;
        if !o.status.success() {
            return Err(describe("shutting the namespace down", &o));
        }
        Ok(())
    }
}

impl Drop for Namespace {
    fn drop(&mut self) {
        if !self.down {
            if let Err(e) = self.shutdown() {
                eprintln!("systemd_deploy: {e}");
            }
        }
        if std::thread::panicking() {
            eprintln!(
                "systemd_deploy: the namespace's logs are kept in {}",
                self.state.display()
            );
        } else {
            let _ = std::fs::remove_dir_all(&self.state);
        }
    }
}

/// `ticks N, misses M (x %), late L, safe-state ticks S` (the plant's STATUS=).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct PlantStatus {
    ticks: u64,
    safe_state_ticks: u64,
}

impl PlantStatus {
    fn parse(status: &str) -> Option<Self> {
        let number = |s: &str| -> Option<u64> {
            let digits: String = s.chars().take_while(char::is_ascii_digit).collect();
            digits.parse().ok()
        };
        const SAFE: &str = "safe-state ticks ";
        Some(Self {
            ticks: number(status.strip_prefix("ticks ")?)?,
            safe_state_ticks: number(&status[status.find(SAFE)? + SAFE.len()..])?,
        })
    }
}

/// Polls `probe` until it returns something, for at most [`PATIENCE`]; panics with `what`
/// and the last state seen (`state`) otherwise.
fn wait_for<T>(
    what: &str,
    mut probe: impl FnMut() -> Option<T>,
    mut state: impl FnMut() -> String,
) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = probe() {
            return v;
        }
        if start.elapsed() > PATIENCE {
            panic!(
                "gave up waiting for {what} after {} s; last state: {}",
                PATIENCE.as_secs(),
                state()
            );
        }
        std::thread::sleep(POLL);
    }
}

/// Root, systemd (installed if missing), util-linux's unshare and nsenter; otherwise the
/// reason to skip.
fn missing_prerequisite() -> Option<String> {
    if !geteuid().is_root() {
        return Some("not running as root (booting systemd in namespaces needs root)".into());
    }
    if !Path::new(SYSTEMD).exists() {
        report(&format!("{SYSTEMD} is missing; apt-get install -y systemd"));
        let installed = Command::new("apt-get")
            .args(["install", "-y", "-qq", "systemd"])
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if !installed || !Path::new(SYSTEMD).exists() {
            return Some(format!(
                "{SYSTEMD} is missing and `apt-get install -y systemd` did not provide it"
            ));
        }
    }
    // The units pin observer, controller and recorder to CPU 1 (CPUAffinity=1), off the
    // plant's CPU 0: with no CPU 1 they cannot start.
    let online = std::fs::read_to_string("/sys/devices/system/cpu/online").unwrap_or_default();
    let has_cpu1 = online.trim().split(',').any(|part| {
        let mut ends = part.split('-').map(|n| n.parse::<u32>().ok());
        match (ends.next().flatten(), ends.next().flatten()) {
            (Some(a), Some(b)) => a <= 1 && 1 <= b,
            (Some(a), None) => a == 1,
            _ => false,
        }
    });
    if !has_cpu1 {
        return Some(format!(
            "CPU 1 is not online (online: {:?}); the units' CPUAffinity=1 needs it",
            online.trim()
        ));
    }
    for tool in ["unshare", "nsenter"] {
        let found = Command::new("sh")
            .args(["-c", &format!("command -v {tool}")])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        if !found {
            return Some(format!("`{tool}` (util-linux) is not installed"));
        }
    }
    None
}

/// `systemctl stop` the target: the three services and the recorder become inactive with
/// result `success`, and nothing of the instance is left in /dev/shm or /run/skyloop.
fn stop_target_without_leftovers(ns: &Namespace) {
    ns.ok(&["systemctl", "stop", &target()]);
    wait_for(
        "the three services and the recorder to stop",
        || {
            ALL_UNITS
                .iter()
                .all(|s| ns.property(&unit(s), "ActiveState") == "inactive")
                .then_some(())
        },
        || ns.ok(&["systemctl", "list-units", "--all", "--no-pager", "skyloop*"]),
    );
    for s in ALL_UNITS {
        assert_eq!(
            ns.property(&unit(s), "Result"),
            "success",
            "{}:\n{}",
            unit(s),
            ns.journal(&unit(s))
        );
    }
    let prefix = format!("skyloop_{INSTANCE}_");
    let shm = ns.ok(&["ls", "-a", "/dev/shm"]);
    assert!(!shm.contains(&prefix), "left in /dev/shm:\n{shm}");
    let root = ns.ok(&["find", "/run/skyloop"]);
    assert!(
        !root.contains(&prefix),
        "left in iceoryx2's root /run/skyloop:\n{root}"
    );
}

/// A swap the controller refuses is a warning in its journal: priority 4, with the
/// service, the instance and its syslog identifier, and `-p warning` shows it without
/// the info entries, which `journalctl -u` alone has too (`started`, and the accepted
/// swap at its tick, `TICK`, the tick `law swap` reported: `swap_tick`).
fn journal_priorities_and_fields(ns: &Namespace, swap_tick: &str) {
    let refused = ns.as_skyloop(&[
        "law",
        "swap",
        "--instance",
        INSTANCE,
        "--law",
        "no-such-law",
    ]);
    assert_eq!(
        refused.status.code(),
        Some(1),
        "{}",
        describe("law swap --law no-such-law", &refused)
    );
    let controller = unit("controller");
    let is_refusal = |e: &serde_json::Value| {
        e["MESSAGE"]
            .as_str()
            .is_some_and(|m| m.starts_with("swap refused: ") && m.contains("no-such-law"))
    };
    let warnings = wait_for(
        "the refused swap's warning in the controller's journal",
        || {
            let w = ns.journal_entries(&["-p", "warning", "-u", &controller]);
            w.iter().any(is_refusal).then_some(w)
        },
        || ns.journal(&controller),
    );
    let refusal = warnings.iter().find(|e| is_refusal(e)).unwrap();
    for (field, value) in [
        ("PRIORITY", "4"),
        ("SERVICE", "skyloop-controller"),
        ("INSTANCE", INSTANCE),
        ("SYSLOG_IDENTIFIER", "skyloop-controller"),
    ] {
        assert_eq!(refusal[field], value, "{field} of {refusal:#}");
    }
    let messages = |entries: &[serde_json::Value]| -> Vec<String> {
        entries
            .iter()
            .filter_map(|e| e["MESSAGE"].as_str().map(str::to_string))
            .collect()
    };
    let warned = messages(&warnings);
    assert!(
        !warned
            .iter()
            .any(|m| m == "started" || m.starts_with("law swapped")),
        "info entries among the warnings: {warned:#?}"
    );

    let everything = ns.journal_entries(&["-u", &controller]);
    let started = everything
        .iter()
        .find(|e| e["MESSAGE"] == "started")
        .unwrap_or_else(|| panic!("no `started`: {:#?}", messages(&everything)));
    assert_eq!(started["PRIORITY"], "6", "{started:#}");
    let swapped = everything
        .iter()
        .find(|e| {
            e["MESSAGE"]
                .as_str()
                .is_some_and(|m| m.starts_with("law swapped: skyhook-linear"))
        })
        .unwrap_or_else(|| panic!("no accepted swap: {:#?}", messages(&everything)));
    assert_eq!(swapped["TICK"], swap_tick, "{swapped:#}");
    assert_eq!(swapped["INSTANCE"], INSTANCE, "{swapped:#}");
    report(&format!(
        "journal: {} warning entr(ies) of {} for {controller}; refusal: {}",
        warnings.len(),
        everything.len(),
        refusal["MESSAGE"]
    ));
}

/// The overall exposure of `systemd-analyze security UNIT`: (score, verdict).
fn security(ns: &Namespace, unit: &str) -> (String, String) {
    let report = ns.ok(&["systemd-analyze", "security", "--no-pager", unit]);
    let line = report
        .lines()
        .find(|l| l.contains("Overall exposure level"))
        .unwrap_or_else(|| panic!("no overall exposure in:\n{report}"));
    let mut words = line.rsplit(": ").next().unwrap().split_whitespace();
    (
        words.next().unwrap().to_string(),
        words.next().unwrap_or("").to_string(),
    )
}

/// Boots a namespace (its state under `name`) and installs skyloop into it (its
/// /usr/local, /etc and user database are private); the installer's log.
fn boot_and_install(name: &str) -> (Namespace, String) {
    let state =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let ns = Namespace::boot(state);
    let log = install(&ns);
    assert!(log.contains("created the system user 'skyloop'"), "{log}");
    assert!(log.contains("systemctl daemon-reload done"), "{log}");
    (ns, log)
}

/// `scripts/install-systemd.sh --bin-dir` (cargo's binaries) in the namespace; its log.
fn install(ns: &Namespace) -> String {
    let installer = repo().join("scripts/install-systemd.sh");
    let bins = bin_dir();
    ns.ok(&[
        installer.to_str().unwrap(),
        "--bin-dir",
        bins.to_str().unwrap(),
    ])
}

/// Takes the file's lock (a failed test before does not poison it for the next).
fn one_namespace_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_NAMESPACE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

#[test]
fn units_start_restart_on_kill_and_watchdog_and_stop_without_leftovers() {
    let _one = one_namespace_at_a_time();
    let started = Instant::now();
    if let Some(reason) = missing_prerequisite() {
        report(&format!("skipping: {reason}"));
        return;
    }
    let (mut ns, _) = boot_and_install("systemd-deploy");
    // Again: idempotent, and the configuration it wrote is kept as it is.
    let again = install(&ns);
    assert!(
        !again.contains("created") && !again.contains(".ron.new"),
        "{again}"
    );

    // Clean verification: not a word from systemd-analyze.
    let mut names: Vec<String> = ALL_UNITS.iter().map(|s| unit(s)).collect();
    names.push(target());
    // The telemetry bridge too (installed, not started by the target unless enabled).
    names.push(unit("bridge"));
    let mut verify = vec!["systemd-analyze", "verify"];
    verify.extend(names.iter().map(String::as_str));
    let o = ns.run(&verify);
    assert!(
        o.status.success() && o.stdout.is_empty() && o.stderr.is_empty(),
        "{}",
        describe("systemd-analyze verify", &o)
    );

    // Start: active only once all three have sent READY=1.
    ns.ok(&["systemctl", "start", &target()]);
    wait_for(
        "the three services to run",
        || SERVICES.iter().all(|s| ns.running(&unit(s))).then_some(()),
        || ns.ok(&["systemctl", "list-units", "--all", "--no-pager", "skyloop*"]),
    );
    let first = wait_for("a plant STATUS=", || ns.plant_status(), String::new);
    wait_for(
        "the plant's ticks to advance",
        || ns.plant_status().filter(|s| s.ticks > first.ticks),
        || ns.property(&unit("plant"), "StatusText"),
    );
    // Native journal entries: the event's fields by their own names, the service and
    // the instance, info at priority 6.
    for s in SERVICES {
        let service = format!("skyloop-{s}");
        let entries = ns.journal_entries(&["-t", &service]);
        let all = || format!("{entries:#?}");
        let messages: Vec<&str> = entries
            .iter()
            .filter_map(|e| e["MESSAGE"].as_str())
            .collect();
        assert!(messages.contains(&"ready (notified systemd)"), "{}", all());
        assert!(!messages.iter().any(|m| m.contains("refused")), "{}", all());
        let started = entries
            .iter()
            .find(|e| e["MESSAGE"] == "started")
            .unwrap_or_else(|| panic!("no `started` entry of {service}: {}", all()));
        for (field, value) in [
            ("FIFO", "Some(80)"),
            ("MLOCK", "true"),
            ("SERVICE", service.as_str()),
            ("INSTANCE", INSTANCE),
            ("SYSLOG_IDENTIFIER", service.as_str()),
            ("PRIORITY", "6"),
        ] {
            assert_eq!(started[field], value, "{field} of {started:#}");
        }
    }
    let mut scores = Vec::new();
    for s in SERVICES {
        let (score, verdict) = security(&ns, &unit(s));
        assert!(
            ["PERFECT", "SAFE", "OK"].contains(&verdict.as_str()),
            "{} exposure {score} {verdict}",
            unit(s)
        );
        scores.push(format!("{} {score} {verdict}", unit(s)));
    }

    // The CLI as the service user, through the shared iceoryx2 root.
    let as_skyloop = |args: &[&str]| -> String {
        let o = ns.as_skyloop(args);
        assert!(o.status.success(), "{}", describe(&args.join(" "), &o));
        text(&o.stdout)
    };
    let status = as_skyloop(&["law", "status", "--instance", INSTANCE]);
    assert!(
        status.contains("/usr/local/lib/skyloop/laws/libskyloop_law_skyhook_nonlinear.so"),
        "{status}"
    );
    let swap = as_skyloop(&[
        "law",
        "swap",
        "--instance",
        INSTANCE,
        "--law",
        "skyhook-linear",
    ]);
    assert!(swap.starts_with("accepted: skyhook-linear"), "{swap}");
    let swap_tick = swap.rsplit("tick ").next().unwrap().trim().to_string();
    journal_priorities_and_fields(&ns, &swap_tick);

    // The CLI as root, typed as an operator types it (no SKYLOOP_IPC_ROOT): it finds the
    // units' root and becomes their user, says both on stderr, and reaches the loop.
    let as_root = |args: &[&str]| -> (String, String) {
        let mut cmd = vec!["/usr/local/bin/skyloop"];
        cmd.extend_from_slice(args);
        let o = ns.run(&cmd);
        assert!(o.status.success(), "{}", describe(&cmd.join(" "), &o));
        (text(&o.stdout), text(&o.stderr))
    };
    let (top, said) = as_root(&["top", "--once", "--json", "--instance", INSTANCE]);
    assert!(
        said.contains("using /run/skyloop") && said.contains("running as skyloop"),
        "{said}"
    );
    let top: serde_json::Value = serde_json::from_str(&top).unwrap();
    let plant = &top["instances"][0]["services"]["plant"];
    assert!(plant["handled"].as_u64() > Some(0), "{top}");
    assert!(plant["rate_hz"].as_f64() > Some(0.0), "{top}");
    assert_eq!(
        top["instances"][0]["services"]["controller"]["law"]["name"], "skyhook-linear",
        "{top}"
    );
    let (list, _) = as_root(&["list"]);
    assert!(list.contains("t1 (under /run/skyloop)"), "{list}");
    let (status, _) = as_root(&["law", "status", "--instance", INSTANCE]);
    assert!(status.contains("skyhook_linear"), "{status}");

    // kill -9 the controller: systemd restarts it; the plant holds the safe state meanwhile.
    let controller = unit("controller");
    let (old_pid, restarts) = (ns.main_pid(&controller), ns.restarts(&controller));
    let before = ns.plant_status().unwrap();
    ns.ok(&["kill", "-KILL", &old_pid.to_string()]);
    wait_for_restart(&ns, &controller, old_pid, restarts, "the killed controller");
    safe_state_and_back(&ns, &before, "the controller's restart");

    native_crash_in_an_fmu_law(&ns);

    // SIGSTOP the plant: no more WATCHDOG=1; systemd kills and restarts it.
    let plant = unit("plant");
    let (old_pid, restarts) = (ns.main_pid(&plant), ns.restarts(&plant));
    ns.ok(&["kill", "-STOP", &old_pid.to_string()]);
    wait_for_restart(&ns, &plant, old_pid, restarts, "the stopped plant");
    let journal = ns.journal(&plant);
    assert!(
        journal.contains("Failed with result 'watchdog'"),
        "{journal}"
    );
    let restarted = wait_for("the new plant's STATUS=", || ns.plant_status(), String::new);
    wait_for(
        "the restarted plant to tick",
        || ns.plant_status().filter(|s| s.ticks > restarted.ticks),
        || ns.property(&plant, "StatusText"),
    );
    assert_eq!(ns.restarts(&unit("observer")), 0);

    // Stop: all three and the recorder inactive, cleanly, and nothing of the instance
    // left.
    stop_target_without_leftovers(&ns);

    // Exit: PID 1 ends, and with it every process of the namespace (its cgroup is gone).
    let cgroup = std::fs::read_to_string(ns.state.join("cgroup")).unwrap();
    let pid1 = ns.pid1;
    ns.shutdown().unwrap_or_else(|e| panic!("{e}"));
    assert!(!Path::new(cgroup.trim()).exists(), "{cgroup} is left");
    // (The PID may already belong to an unrelated process; it is not systemd.)
    let exe = std::fs::read_link(format!("/proc/{pid1}/exe")).unwrap_or_default();
    assert!(
        !exe.to_string_lossy().ends_with("/systemd/systemd"),
        "the namespace's systemd (PID {pid1}) still runs"
    );
    drop(ns);

    report(&format!("systemd-analyze security: {}", scores.join("; ")));
    report(&format!(
        "the deployment test took {:.1} s",
        started.elapsed().as_secs_f64()
    ));
}

/// Waits until systemd has restarted `unit` once (NRestarts + 1, a new running MainPID
/// other than `old_pid`).
fn wait_for_restart(ns: &Namespace, unit: &str, old_pid: u32, restarts: u32, what: &str) {
    wait_for(
        &format!("systemd to restart {what}"),
        || {
            (ns.restarts(unit) == restarts + 1
                && ![0, old_pid].contains(&ns.main_pid(unit))
                && ns.running(unit))
            .then_some(())
        },
        || ns.ok(&["systemctl", "status", "--no-pager", unit]),
    );
}

/// Waits until the plant has counted safe-state ticks since `before` (after `why`), then
/// until it has left the safe state: its ticks advance between two STATUS= lines, its
/// safe-state ticks do not.
fn safe_state_and_back(ns: &Namespace, before: &PlantStatus, why: &str) {
    wait_for(
        &format!("the plant to report safe-state ticks after {why}"),
        || {
            ns.plant_status()
                .filter(|s| s.safe_state_ticks > before.safe_state_ticks)
        },
        || ns.property(&unit("plant"), "StatusText"),
    );
    let mut last = ns.plant_status().unwrap();
    wait_for(
        &format!("the plant to leave the safe state after {why}"),
        || {
            let now = ns.plant_status()?;
            let left = now.ticks > last.ticks && now.safe_state_ticks == last.safe_state_ticks;
            last = now;
            left.then_some(())
        },
        || ns.property(&unit("plant"), "StatusText"),
    );
}

/// A native crash inside third-party code (issue 22): an FMU law whose DoStep writes
/// through a null pointer from its 1500th step on is swapped in (its 500-step shadow run
/// passes). The segmentation fault kills the controller's process — nothing in a process
/// survives that —, the plant's miss counter drives the dampers to the safe current, and
/// systemd restarts the controller, which starts again with its configured law.
fn native_crash_in_an_fmu_law(ns: &Namespace) {
    use skyloop_test_support::fmu_fixture::{build_c_law_fmu, FmiVersion, Variant};
    let dir = ns.state.join("fmu-crash");
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = match build_c_law_fmu(&dir, FmiVersion::Fmi2, &Variant::default()) {
        Ok(fmu) => fmu,
        Err(skip) => {
            report(&format!("the native-crash case is skipped: {skip}"));
            return;
        }
    };
    let params = dir.join("crash.ron");
    std::fs::write(
        &params,
        "(parameters: {\"fault_mode\": 5, \"fault_after_steps\": 1500})\n",
    )
    .unwrap();
    let laws = "/usr/local/lib/skyloop/laws";
    let (installed_fmu, installed_params) = (
        format!("{laws}/c_law_crash.fmu"),
        format!("{laws}/c_law_crash.ron"),
    );
    for (from, to) in [(&fmu, &installed_fmu), (&params, &installed_params)] {
        ns.ok(&["install", "-m", "0644", from.to_str().unwrap(), to]);
    }
    let controller = unit("controller");
    let (old_pid, restarts) = (ns.main_pid(&controller), ns.restarts(&controller));
    let before = ns.plant_status().unwrap();
    let o = ns.as_skyloop(&[
        "law",
        "swap",
        "--instance",
        INSTANCE,
        "--law",
        &installed_fmu,
        "--params",
        &installed_params,
    ]);
    let swap = text(&o.stdout);
    assert!(
        o.status.success() && swap.starts_with("accepted: c_law"),
        "{}",
        describe("law swap of the crashing FMU", &o)
    );
    wait_for_restart(
        ns,
        &controller,
        old_pid,
        restarts,
        "the controller the FMU crashed",
    );
    let journal = ns.journal(&controller);
    assert!(
        journal.contains("SEGV"),
        "the controller's journal does not name the segmentation fault: {journal}"
    );
    safe_state_and_back(ns, &before, "the FMU's crash");
    let o = ns.as_skyloop(&["law", "status", "--instance", INSTANCE]);
    let status = text(&o.stdout);
    assert!(
        status.contains("libskyloop_law_skyhook_nonlinear.so"),
        "the restarted controller runs its configured law: {status}"
    );
    report(&format!(
        "native crash in an FMU law: controller restarted (NRestarts {}), the plant held \
         the safe current meanwhile",
        ns.restarts(&controller)
    ));
}

/// One thread of a process in the namespace: its name, scheduling policy (0 is
/// SCHED_OTHER, 1 SCHED_FIFO), nice value and allowed CPUs (`Cpus_allowed_list`).
#[derive(Debug)]
struct ThreadSched {
    name: String,
    policy: u32,
    nice: i32,
    cpus: String,
}

/// Every thread of `pid` (a PID of the namespace), from its /proc there.
fn threads(ns: &Namespace, pid: u32) -> Vec<ThreadSched> {
    // stat's fields after `(comm) `: policy is field 41, nice 19 (counting from 1).
    let script = format!(
        "for t in /proc/{pid}/task/*; do \
           echo \"$(sed 's/.*) //' $t/stat | awk '{{print $39, $17}}') \
           $(awk '/^Cpus_allowed_list/ {{print $2}}' $t/status) $(cat $t/comm)\"; \
         done"
    );
    ns.ok(&["sh", "-c", &script])
        .lines()
        .map(|l| {
            let mut w = l.split_whitespace();
            let mut next = || w.next().unwrap_or_else(|| panic!("thread line {l:?}"));
            ThreadSched {
                policy: next().parse().unwrap(),
                nice: next().parse().unwrap(),
                cpus: next().to_string(),
                name: w.collect::<Vec<_>>().join(" "),
            }
        })
        .collect()
}

/// The files of the recorder's state directory: `name owner group mode` each, sorted.
fn recordings(ns: &Namespace) -> Vec<String> {
    let mut files: Vec<String> = ns
        .ok(&[
            "find",
            RECORDINGS,
            "-mindepth",
            "1",
            "-printf",
            "%f %u %g %m\n",
        ])
        .lines()
        .map(str::to_string)
        .collect();
    files.sort();
    files
}

#[test]
fn recorder_unit_records_the_target_from_tick_0_and_finishes_its_segment_at_stop() {
    let _one = one_namespace_at_a_time();
    if let Some(reason) = missing_prerequisite() {
        report(&format!("recorder: skipping: {reason}"));
        return;
    }
    let (mut ns, _) = boot_and_install("systemd-recorder");
    let recorder = unit("recorder");
    let plant = unit("plant");
    let o = ns.run(&["systemd-analyze", "verify", &recorder]);
    assert!(
        o.status.success() && o.stdout.is_empty() && o.stderr.is_empty(),
        "{}",
        describe("systemd-analyze verify", &o)
    );

    // The target starts the recorder too; Type=notify: active once subscribed (READY=1),
    // and the plant (After= it) starts only then, so the recording has the loop's tick 0.
    ns.ok(&["systemctl", "start", &target()]);
    wait_for(
        "the three services and the recorder to run",
        || ALL_UNITS.iter().all(|s| ns.running(&unit(s))).then_some(()),
        || ns.ok(&["systemctl", "list-units", "--all", "--no-pager", "skyloop*"]),
    );
    assert_eq!(ns.property(&recorder, "Type"), "notify");
    let ready_at: u64 = ns
        .property(&recorder, "ActiveEnterTimestampMonotonic")
        .parse()
        .unwrap();
    let plant_exec: u64 = ns
        .property(&plant, "ExecMainStartTimestampMonotonic")
        .parse()
        .unwrap();
    assert!(
        ready_at > 0 && ready_at <= plant_exec,
        "the plant started (at {plant_exec} µs) before the recorder was ready (at {ready_at} µs)"
    );
    let journal = ns.journal(&recorder);
    assert!(journal.contains("recording"), "{journal}");

    // Its STATUS= counts messages, and they grow while the loop ticks.
    let count = |status: &str| -> Option<u64> {
        let tail = status.rsplit(": ").next()?;
        tail.strip_suffix(" messages")?.parse().ok()
    };
    let first = wait_for(
        "a recorder STATUS= with messages",
        || count(&ns.property(&recorder, "StatusText")).filter(|&n| n > 0),
        || ns.property(&recorder, "StatusText"),
    );
    wait_for(
        "the recorder's count to grow",
        || count(&ns.property(&recorder, "StatusText")).filter(|&n| n > first),
        || ns.property(&recorder, "StatusText"),
    );
    let status = ns.property(&recorder, "StatusText");
    report(&format!("recorder STATUS=\"{status}\""));

    // An ordinary process: every thread SCHED_OTHER at nice 10 or lower priority (the
    // sd-watchdog thread lowers itself to 19), none allowed on CPU 0 (the plant's core;
    // the plant itself is FIFO there).
    let recorder_threads = threads(&ns, ns.main_pid(&recorder));
    assert!(!recorder_threads.is_empty());
    for t in &recorder_threads {
        assert!(
            t.policy == 0 && t.nice >= 10 && !t.cpus.split([',', '-']).any(|c| c == "0"),
            "recorder thread {t:?} (want policy 0 = SCHED_OTHER, nice >= 10, not on CPU 0): \
             {recorder_threads:?}"
        );
    }
    let plant_main = &threads(&ns, ns.main_pid(&plant))[0];
    assert!(
        plant_main.policy == 1 && plant_main.cpus == "0",
        "{plant_main:?}"
    );
    report(&format!(
        "recorder threads: {}",
        recorder_threads
            .iter()
            .map(|t| format!("{} SCHED_OTHER nice {} CPUs {}", t.name, t.nice, t.cpus))
            .collect::<Vec<_>>()
            .join("; ")
    ));

    // Its state directory: the skyloop user's, 0750 (in /var/lib/skyloop, root's), and the
    // open segment in it as `.part`, 0640 (UMask=0027).
    let dir = ns.ok(&["stat", "-c", "%U %G %a", RECORDINGS]);
    assert_eq!(dir.trim(), "skyloop skyloop 750", "{RECORDINGS}");
    let parent = ns.ok(&["stat", "-c", "%U %G %a", "/var/lib/skyloop"]);
    assert_eq!(parent.trim(), "root root 755", "/var/lib/skyloop");
    let open = format!("{INSTANCE}-0001.mcap.part skyloop skyloop 640");
    wait_for(
        "the recorder's open segment",
        || recordings(&ns).contains(&open).then_some(()),
        || recordings(&ns).join(", "),
    );

    // Hardened like the three services or better.
    let score = |u: &str| -> (f64, String) {
        let (score, verdict) = security(&ns, u);
        (score.parse().unwrap(), format!("{u} {score} {verdict}"))
    };
    let (recorder_score, recorder_line) = score(&recorder);
    let (worst_service, _) = SERVICES
        .iter()
        .map(|s| score(&unit(s)))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap();
    assert!(
        recorder_score <= worst_service,
        "{recorder_line}: worse than the services' {worst_service}"
    );
    report(&format!("systemd-analyze security: {recorder_line}"));

    // A few seconds of the loop, then the stop: the plant stops first (the reverse of the
    // start order), the recorder last of the two finishes its segment.
    let ticks = ns.plant_status().map_or(0, |s| s.ticks);
    wait_for(
        "the plant to tick for two more seconds",
        || ns.plant_status().filter(|s| s.ticks >= ticks + 2000),
        || ns.property(&plant, "StatusText"),
    );
    stop_target_without_leftovers(&ns);
    let files = recordings(&ns);
    let done = format!("{INSTANCE}-0001.mcap skyloop skyloop 640");
    assert_eq!(files, vec![done], "{RECORDINGS} after the stop");
    let journal = ns.journal(&recorder);
    let said = journal
        .lines()
        .find(|l| l.starts_with("recorded "))
        .unwrap_or_else(|| panic!("no `recorded …` line in the recorder's journal:\n{journal}"))
        .to_string();
    assert!(said.contains("into 1 file(s)"), "{said}");
    report(&format!("recorder journal: {said}"));

    // The finished segment is a recording: replayed bit for bit from tick 0, and exported.
    let file = format!("{RECORDINGS}/{INSTANCE}-0001.mcap");
    let as_skyloop = |args: &[&str]| -> Output {
        let mut cmd = vec![
            "setpriv",
            "--reuid=skyloop",
            "--regid=skyloop",
            "--init-groups",
            "/usr/local/bin/skyloop",
        ];
        cmd.extend_from_slice(args);
        ns.run(&cmd)
    };
    let replay = as_skyloop(&["replay", &file]);
    let out = text(&replay.stdout);
    assert!(
        replay.status.success() && out.contains("identical over"),
        "{}",
        describe(&format!("skyloop replay {file}"), &replay)
    );
    let identical = out.lines().find(|l| l.contains("identical over")).unwrap();
    assert!(identical.contains("(0..="), "{identical}");
    report(&format!("replay: {identical}"));
    let csv = format!("/tmp/skyloop-export-{INSTANCE}");
    let export = as_skyloop(&["export", &file, "--csv", &csv]);
    assert!(
        export.status.success(),
        "{}",
        describe("skyloop export", &export)
    );
    let tables = text(&export.stdout);
    let truth = tables
        .lines()
        .find(|l| l.contains("truth") && l.ends_with("columns"))
        .unwrap_or_else(|| panic!("no truth table in:\n{tables}"));
    let rows: u64 = truth
        .rsplit(": ")
        .next()
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    assert!(rows >= 2000, "{truth}");
    report(&format!(
        "export: {} table(s); {truth}",
        tables.lines().count()
    ));

    // The target once more (the next boot): the new recorder goes on with the next
    // segment and leaves the first as it was.
    let first_size = ns.ok(&["stat", "-c", "%s", &file]);
    ns.ok(&["systemctl", "start", &target()]);
    wait_for(
        "the second recorder's open segment",
        || {
            let files = recordings(&ns);
            files
                .iter()
                .any(|f| f.starts_with(&format!("{INSTANCE}-0002.mcap.part ")))
                .then_some(())
        },
        || recordings(&ns).join(", "),
    );
    stop_target_without_leftovers(&ns);
    assert_eq!(
        recordings(&ns),
        vec![
            format!("{INSTANCE}-0001.mcap skyloop skyloop 640"),
            format!("{INSTANCE}-0002.mcap skyloop skyloop 640"),
        ],
        "{RECORDINGS} after the second run"
    );
    assert_eq!(ns.ok(&["stat", "-c", "%s", &file]), first_size, "{file}");

    ns.shutdown().unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn plant_status_line_is_parsed() {
    let s = PlantStatus::parse("ticks 20981, misses 722 (3.44 %), late 107, safe-state ticks 598");
    assert_eq!(
        s,
        Some(PlantStatus {
            ticks: 20981,
            safe_state_ticks: 598
        })
    );
    assert_eq!(
        PlantStatus::parse("waiting for the observer and the controller"),
        None
    );
}

/// `key=value` lines of a unit file (continuation lines joined), in order.
fn directives(file: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(file).unwrap();
    let joined = text.replace("\\\n", " ");
    joined
        .lines()
        .map(str::trim)
        .filter(|l| !l.starts_with('#') && !l.starts_with('['))
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect()
}

#[test]
fn only_the_bridge_unit_has_a_network_and_the_installer_installs_every_unit() {
    let dir = repo().join("configs/systemd");
    let mut services = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".service") {
            services.push(name);
        }
    }
    services.sort();
    assert!(services.len() >= 5, "{services:?}");
    let value = |d: &[(String, String)], key: &str| -> Vec<String> {
        d.iter()
            .filter(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
            .collect()
    };
    for name in &services {
        let d = directives(&dir.join(name));
        let families = value(&d, "RestrictAddressFamilies");
        if name == "skyloop-bridge@.service" {
            assert!(value(&d, "PrivateNetwork").is_empty(), "{name}");
            assert!(value(&d, "IPAddressDeny").is_empty(), "{name}");
            assert_eq!(families, ["AF_UNIX AF_INET AF_INET6 AF_NETLINK"], "{name}");
            assert!(
                value(&d, "ExecStart")[0].contains("bridge --instance %i"),
                "{name}"
            );
            assert_eq!(value(&d, "PartOf"), ["skyloop@%i.target"], "{name}");
            assert_eq!(value(&d, "WantedBy"), ["skyloop@%i.target"], "{name}");
            for (key, v) in [
                ("NoNewPrivileges", "yes"),
                ("ProtectSystem", "strict"),
                ("CapabilityBoundingSet", ""),
                ("MemoryDenyWriteExecute", "yes"),
                ("RestrictRealtime", "yes"),
                ("Type", "notify"),
                ("RestartPreventExitStatus", "2"),
            ] {
                assert_eq!(value(&d, key), [v], "{name}: {key}");
            }
        } else {
            assert_eq!(
                value(&d, "PrivateNetwork"),
                ["yes"],
                "{name} lost PrivateNetwork=yes"
            );
            assert_eq!(
                value(&d, "IPAddressDeny"),
                ["any"],
                "{name} lost IPAddressDeny=any"
            );
            assert_eq!(families, ["AF_UNIX"], "{name}: RestrictAddressFamilies");
        }
    }
    let installer = std::fs::read_to_string(repo().join("scripts/install-systemd.sh")).unwrap();
    let units = installer
        .lines()
        .find(|l| l.starts_with("UNITS=("))
        .expect("the installer's UNITS=( line");
    for name in &services {
        assert!(
            units.contains(name.as_str()),
            "the installer does not install {name}: {units}"
        );
    }
    assert!(units.contains("skyloop@.target"), "{units}");
}
