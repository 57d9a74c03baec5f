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
//!   logs in the journal under their own identifiers, and the plant's STATUS= ticking;
//! - the CLI, as the `skyloop` user with `SKYLOOP_IPC_ROOT=/run/skyloop`, reaches the
//!   controller (`law status`) and swaps its law (a plugin dlopen'ed under
//!   `MemoryDenyWriteExecute=`);
//! - a `kill -9`ed controller is restarted by systemd (NRestarts + 1, a new MainPID), the
//!   plant goes to the safe state meanwhile and leaves it once the new controller runs;
//! - a SIGSTOPped plant stops its WATCHDOG=1, systemd kills and restarts it (result
//!   `watchdog` in the journal, NRestarts + 1) and the loop ticks again;
//! - stopping the target stops all three cleanly and leaves nothing of the instance in
//!   /dev/shm or in iceoryx2's root directory (the units' `ExecStopPost=skyloop cleanup`);
//! - `systemctl exit` ends the namespace with no process left (its cgroup is removed).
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

#[test]
fn units_start_restart_on_kill_and_watchdog_and_stop_without_leftovers() {
    let started = Instant::now();
    if let Some(reason) = missing_prerequisite() {
        report(&format!("skipping: {reason}"));
        return;
    }
    let state = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("systemd-deploy-{}", std::process::id()));
    let mut ns = Namespace::boot(state);

    // Install into the namespace (its /usr/local, /etc and user database are private).
    let installer = repo().join("scripts/install-systemd.sh");
    let bins = bin_dir();
    let log = ns.ok(&[
        installer.to_str().unwrap(),
        "--bin-dir",
        bins.to_str().unwrap(),
    ]);
    assert!(log.contains("created the system user 'skyloop'"), "{log}");
    assert!(log.contains("systemctl daemon-reload done"), "{log}");
    // Again: idempotent, and the configuration it wrote is kept as it is.
    let again = ns.ok(&[
        installer.to_str().unwrap(),
        "--bin-dir",
        bins.to_str().unwrap(),
    ]);
    assert!(
        !again.contains("created") && !again.contains(".ron.new"),
        "{again}"
    );

    // Clean verification: not a word from systemd-analyze.
    let mut names: Vec<String> = SERVICES.iter().map(|s| unit(s)).collect();
    names.push(target());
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
    for s in SERVICES {
        let journal = ns.ok(&[
            "journalctl",
            "--no-pager",
            "-o",
            "cat",
            "-t",
            &format!("skyloop-{s}"),
        ]);
        assert!(journal.contains("ready (notified systemd)"), "{journal}");
        assert!(journal.contains("fifo=Some(80) mlock=true"), "{journal}");
        assert!(!journal.contains("refused"), "{journal}");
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
        ns.ok(&cmd)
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

    // kill -9 the controller: systemd restarts it; the plant holds the safe state meanwhile.
    let controller = unit("controller");
    let (old_pid, restarts) = (ns.main_pid(&controller), ns.restarts(&controller));
    let before = ns.plant_status().unwrap();
    ns.ok(&["kill", "-KILL", &old_pid.to_string()]);
    wait_for(
        "systemd to restart the killed controller",
        || {
            (ns.restarts(&controller) == restarts + 1
                && ![0, old_pid].contains(&ns.main_pid(&controller))
                && ns.running(&controller))
            .then_some(())
        },
        || ns.ok(&["systemctl", "status", "--no-pager", &controller]),
    );
    wait_for(
        "the plant to report safe-state ticks",
        || {
            ns.plant_status()
                .filter(|s| s.safe_state_ticks > before.safe_state_ticks)
        },
        || ns.property(&unit("plant"), "StatusText"),
    );
    // Out of the safe state: the ticks advance between two STATUS= lines, the
    // safe-state ticks do not.
    let mut last = ns.plant_status().unwrap();
    wait_for(
        "the plant to leave the safe state",
        || {
            let now = ns.plant_status()?;
            let left = now.ticks > last.ticks && now.safe_state_ticks == last.safe_state_ticks;
            last = now;
            left.then_some(())
        },
        || ns.property(&unit("plant"), "StatusText"),
    );

    // SIGSTOP the plant: no more WATCHDOG=1; systemd kills and restarts it.
    let plant = unit("plant");
    let (old_pid, restarts) = (ns.main_pid(&plant), ns.restarts(&plant));
    ns.ok(&["kill", "-STOP", &old_pid.to_string()]);
    wait_for(
        "systemd to restart the stopped plant",
        || {
            (ns.restarts(&plant) == restarts + 1
                && ![0, old_pid].contains(&ns.main_pid(&plant))
                && ns.running(&plant))
            .then_some(())
        },
        || ns.ok(&["systemctl", "status", "--no-pager", &plant]),
    );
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

    // Stop: all three inactive, cleanly, and nothing of the instance left.
    ns.ok(&["systemctl", "stop", &target()]);
    wait_for(
        "the three services to stop",
        || {
            SERVICES
                .iter()
                .all(|s| ns.property(&unit(s), "ActiveState") == "inactive")
                .then_some(())
        },
        || ns.ok(&["systemctl", "list-units", "--all", "--no-pager", "skyloop*"]),
    );
    for s in SERVICES {
        assert_eq!(ns.property(&unit(s), "Result"), "success", "{}", unit(s));
    }
    let prefix = format!("skyloop_{INSTANCE}_");
    let shm = ns.ok(&["ls", "-a", "/dev/shm"]);
    assert!(!shm.contains(&prefix), "left in /dev/shm:\n{shm}");
    let root = ns.ok(&["find", "/run/skyloop"]);
    assert!(
        !root.contains(&prefix),
        "left in iceoryx2's root /run/skyloop:\n{root}"
    );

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
