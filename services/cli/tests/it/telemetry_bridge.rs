//! Live telemetry over zenoh with the real binaries, over loopback only: a real-time
//! `skyloop run`, `skyloop bridge --listen tcp/127.0.0.1:PORT` beside it and `skyloop
//! bridge-listen --connect …` as the remote subscriber. The subscriber receives every
//! service's stats as `StatsReport` JSON, estimates and commands on every 20th tick (50 Hz
//! of the 1 kHz loop), the bridge's info message, and the law status through the
//! queryable; the same bridge forwards a loop stopped and started again; bad endpoints,
//! host names and instances are refused with one error line and exit status 2.
//!
//! Waits are on what the processes print, each bounded by a guard against a dead process
//! (minutes), never a measurement of time.

use crate::common;

use common::{skyloop, stderr, stdout, Instance};
use serde_json::Value;
use skyloop_shared_types::telemetry::{StatsReport, STATS_SCHEMA};
use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// The host segment the tests give the bridge.
const HOST: &str = "testhost";
/// Every 20th tick: 50 Hz (the default `--rate-hz`) of the 1 kHz loop.
const EVERY_TICKS: u64 = 20;
/// The guard on every wait: a process that died or hangs fails the test after this.
const GUARD: Duration = Duration::from_secs(180);

/// One loop at a time: each test runs four processes of a real-time loop plus the
/// bridge and its subscriber on a 2-core machine.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

/// A free TCP port on loopback (bound, then released for the bridge to take).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A child process stopped (SIGINT, then SIGKILL) when dropped; its stderr goes to a
/// file that a failing assertion shows.
struct Proc {
    child: Option<Child>,
    name: String,
    log: std::path::PathBuf,
}

impl Proc {
    /// `skyloop ARGS`, each line of its stdout sent to the receiver.
    fn skyloop(inst: &Instance, name: &str, args: &[&str]) -> (Self, Receiver<String>) {
        let log = inst.dir.join(format!("{name}.stderr"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_skyloop"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap();
        let out = child.stdout.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            // Read to the end even when nobody listens, so that the child never writes
            // into a closed pipe.
            for line in BufReader::new(out).lines() {
                let Ok(line) = line else { break };
                let _ = tx.send(line);
            }
        });
        (
            Self {
                child: Some(child),
                name: name.to_string(),
                log,
            },
            rx,
        )
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    fn pid(&self) -> i32 {
        self.child.as_ref().unwrap().id() as i32
    }

    /// SIGINT, then waits (a guard of a minute) for it to exit; its status.
    fn interrupt(&mut self) -> ExitStatus {
        let mut child = self.child.take().expect("running");
        let pid = nix::unistd::Pid::from_raw(child.id() as i32);
        nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGINT).unwrap();
        let start = Instant::now();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                return status;
            }
            if start.elapsed() > Duration::from_secs(60) {
                let _ = child.kill();
                panic!("{} did not stop within a minute of SIGINT", self.name);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(child) = self.child.take() {
            common::stop(child);
        }
    }
}

/// `skyloop bridge` for `inst` listening on `port`.
fn bridge(inst: &Instance, port: u16) -> Proc {
    let listen = format!("tcp/127.0.0.1:{port}");
    let args = [
        "bridge",
        "--instance",
        &inst.name,
        "--listen",
        &listen,
        "--host",
        HOST,
    ];
    Proc::skyloop(inst, "bridge", &args).0
}

/// `skyloop bridge-listen` on `inst`'s keys, its samples parsed.
fn subscriber(inst: &Instance, port: u16) -> (Proc, Samples) {
    let connect = format!("tcp/127.0.0.1:{port}");
    let key = format!("skyloop/{HOST}/{}/**", inst.name);
    let (proc, rx) = Proc::skyloop(
        inst,
        "subscriber",
        &["bridge-listen", "--connect", &connect, "--key", &key],
    );
    (proc, Samples::new(rx, inst))
}

/// A real-time loop of `inst` that runs until interrupted.
fn run_loop(inst: &Instance, name: &str) -> Proc {
    let out = inst.dir.join(name).display().to_string();
    let args = [
        "run",
        "--instance",
        &inst.name,
        "--out",
        &out,
        "--scenario",
        "sine",
        "--duration",
        "3600",
        // Not what this test is about: a loaded machine may miss commands.
        "--max-miss-ratio",
        "1",
    ];
    Proc::skyloop(inst, name, &args).0
}

/// Stops a loop of [`run_loop`] with SIGINT: `skyloop run` then says the run was
/// interrupted and exits 1, its run.json written.
fn stop_loop(run: &mut Proc) {
    let status = run.interrupt();
    let err = run.stderr();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(
        err.contains("the run did not complete: interrupted"),
        "{err}"
    );
}

/// What the subscriber printed, by kind.
#[derive(Default)]
struct Seen {
    /// Per service: (pid, sequence) of each stats report, in order.
    stats: BTreeMap<String, Vec<(u32, u64)>>,
    estimates: Vec<Value>,
    commands: Vec<Value>,
    infos: Vec<Value>,
}

struct Samples {
    rx: Receiver<String>,
    prefix: String,
    instance: String,
    seen: Seen,
}

impl Samples {
    fn new(rx: Receiver<String>, inst: &Instance) -> Self {
        Self {
            rx,
            prefix: format!("skyloop/{HOST}/{}/", inst.name),
            instance: inst.name.clone(),
            seen: Seen::default(),
        }
    }

    /// Takes lines until `done(seen)`; panics (with what was seen) after the guard or if
    /// the subscriber exits.
    fn until(&mut self, what: &str, sub: &Proc, done: impl Fn(&Seen) -> bool) {
        let start = Instant::now();
        while !done(&self.seen) {
            let left = GUARD.checked_sub(start.elapsed()).unwrap_or_default();
            match self.rx.recv_timeout(left.min(Duration::from_secs(1))) {
                Ok(line) => self.take(&line),
                Err(RecvTimeoutError::Timeout) if start.elapsed() < GUARD => {}
                Err(e) => panic!(
                    "waiting for {what}: {e:?}; stats {:?}, {} estimates, {} commands\n\
                     subscriber stderr: {}",
                    self.seen.stats,
                    self.seen.estimates.len(),
                    self.seen.commands.len(),
                    sub.stderr()
                ),
            }
        }
    }

    fn take(&mut self, line: &str) {
        let v: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"));
        let key = v["key"].as_str().expect("a key").to_string();
        let leaf = key
            .strip_prefix(&self.prefix)
            .unwrap_or_else(|| panic!("a key outside the subscription: {key}"));
        let payload = v["payload"].clone();
        if let Some(service) = leaf.strip_prefix("stats/") {
            let report: StatsReport = serde_json::from_value(payload.clone())
                .unwrap_or_else(|e| panic!("not a StatsReport ({e}): {payload}"));
            assert_eq!(report.schema, STATS_SCHEMA);
            assert_eq!(report.instance, self.instance, "{payload}");
            assert_eq!(report.service, service, "{payload}");
            self.seen
                .stats
                .entry(service.to_string())
                .or_default()
                .push((report.pid, report.sequence));
        } else if leaf == "estimate" {
            assert_eq!(payload["schema"], "skyloop.estimate.v1", "{payload}");
            self.seen.estimates.push(payload);
        } else if leaf == "command" {
            assert_eq!(payload["schema"], "skyloop.command.v1", "{payload}");
            self.seen.commands.push(payload);
        } else if leaf == "bridge" {
            assert_eq!(payload["schema"], "skyloop.bridge.v1", "{payload}");
            self.seen.infos.push(payload);
        } else {
            panic!("an unexpected key {key}");
        }
    }
}

const SERVICES: [&str; 3] = ["plant", "observer", "controller"];

fn ticks(samples: &[Value]) -> Vec<u64> {
    samples
        .iter()
        .map(|s| s["tick"].as_u64().unwrap())
        .collect()
}

/// Ticks all multiples of the decimation, and increasing.
fn assert_decimated_and_increasing(what: &str, ticks: &[u64]) {
    assert!(!ticks.is_empty(), "no {what}");
    for t in ticks {
        assert_eq!(
            t % EVERY_TICKS,
            0,
            "{what} tick {t} is not a multiple of {EVERY_TICKS}: {ticks:?}"
        );
    }
    for w in ticks.windows(2) {
        assert!(w[0] < w[1], "{what} ticks not increasing: {ticks:?}");
    }
}

/// `skyloop bridge-listen --query KEY` against `port`: exit status, stdout lines.
fn query(port: u16, key: &str) -> (Option<i32>, Vec<Value>, String) {
    let connect = format!("tcp/127.0.0.1:{port}");
    let o = skyloop(&[
        "bridge-listen",
        "--connect",
        &connect,
        "--query",
        key,
        "--timeout-s",
        "60",
    ]);
    let lines = stdout(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    (o.status.code(), lines, stderr(&o))
}

#[test]
fn a_remote_subscriber_gets_stats_decimated_estimates_and_commands_and_the_law_status() {
    let _serial = serial();
    let inst = Instance::new("zenoh-rt");
    let port = free_port();
    // The bridge first: it waits for a loop that is not there yet.
    let mut bridge = bridge(&inst, port);
    let (sub, mut samples) = subscriber(&inst, port);
    let mut run = run_loop(&inst, "run");

    samples.until(
        "stats of every service, estimates, commands and info",
        &sub,
        |s| {
            SERVICES
                .iter()
                .all(|svc| s.stats.get(*svc).is_some_and(|v| !v.is_empty()))
                && s.estimates.len() >= 25
                && s.commands.len() >= 25
                && !s.infos.is_empty()
        },
    );
    let seen = &samples.seen;
    assert_decimated_and_increasing("estimate", &ticks(&seen.estimates));
    assert_decimated_and_increasing("command", &ticks(&seen.commands));
    for e in &seen.estimates {
        assert_eq!(e["instance"], inst.name.as_str());
        for field in [
            "heave_m",
            "pitch_rad",
            "roll_rad",
            "heave_rate_m_s",
            "pitch_rate_rad_s",
            "roll_rate_rad_s",
            "sim_time_s",
        ] {
            assert!(
                e[field].as_f64().is_some_and(f64::is_finite),
                "{field}: {e}"
            );
        }
        assert_eq!(e["wheel_heave_m"].as_array().unwrap().len(), 14, "{e}");
        assert!(
            e["stamps"]["estimate_publish_mono_ns"].as_u64().unwrap() > 0,
            "{e}"
        );
    }
    let law = seen.commands[0]["law"].as_str().unwrap().to_string();
    for c in &seen.commands {
        for damper in ["right_1", "right_7", "left_1", "left_7"] {
            assert!(
                c["currents_a"][damper].as_f64().is_some_and(f64::is_finite),
                "{c}"
            );
        }
        assert!(c["release_to_command_us"].as_f64().unwrap() > 0.0, "{c}");
    }
    let info = &seen.infos[0];
    assert_eq!(info["host"], HOST);
    assert_eq!(info["instance"], inst.name.as_str());
    assert_eq!(info["rates"]["every_ticks"], EVERY_TICKS);
    assert_eq!(info["pid"], bridge.pid());

    // The queryable answers with the controller's status, as `skyloop law status --json`.
    let status_key = format!("skyloop/{HOST}/{}/law/status", inst.name);
    let (code, lines, err) = query(port, &status_key);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(lines.len(), 1, "{lines:?}");
    let reply = &lines[0]["reply"];
    assert_eq!(lines[0]["key"], status_key.as_str());
    assert_eq!(reply["law"]["name"], law.as_str(), "{reply}");
    assert_eq!(reply["instance"], inst.name.as_str(), "{reply}");
    let direct = skyloop(&["law", "status", "--json", "--instance", &inst.name]);
    assert!(direct.status.success(), "{}", stderr(&direct));
    let direct: Value = serde_json::from_str(&stdout(&direct)).unwrap();
    assert_eq!(reply["law"], direct["law"]);
    assert_eq!(reply["schema_version"], direct["schema_version"]);

    // The bridge is listed by its liveliness token.
    let connect = format!("tcp/127.0.0.1:{port}");
    let o = skyloop(&[
        "bridge-listen",
        "--connect",
        &connect,
        "--bridges",
        "--timeout-s",
        "60",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bridge_key = format!("skyloop/{HOST}/{}/bridge", inst.name);
    assert!(stdout(&o).contains(&bridge_key), "{}", stdout(&o));

    // `skyloop top --zenoh` sees the instance by its host, with every service's stats.
    let o = skyloop(&["top", "--zenoh", &connect, "--once", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let top: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(top["schema"], "skyloop.top.v1", "{top}");
    let remote = top["instances"]
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["instance"] == inst.name.as_str())
        .unwrap_or_else(|| panic!("{top}"));
    assert_eq!(remote["host"], HOST, "{top}");
    for svc in SERVICES {
        let report: StatsReport = serde_json::from_value(remote["services"][svc].clone())
            .unwrap_or_else(|e| panic!("{svc}: {e}: {top}"));
        assert_eq!(report.service, svc);
        assert!(report.handled > 0, "{top}");
    }
    // Another instance's name: nothing of it comes, and top says so (exit 1, one line).
    let o = skyloop(&[
        "top",
        "--zenoh",
        &connect,
        "--instance",
        "absent",
        "--once",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stdout(&o).is_empty(), "{}", stdout(&o));
    let err = stderr(&o);
    assert!(
        err.contains("no stats from any skyloop bridge at zenoh tcp/127.0.0.1"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    // No controller: an error reply that says so.
    stop_loop(&mut run);
    let (code, lines, err) = query(port, &status_key);
    assert_eq!(code, Some(1), "{lines:?}");
    let error = lines[0]["error"]["error"].as_str().unwrap_or_default();
    assert!(error.contains("no controller serves instance"), "{lines:?}");
    assert!(err.contains("answered with an error"), "{err}");

    let status = bridge.interrupt();
    assert!(status.success(), "bridge: {status}: {}", bridge.stderr());
    assert!(
        bridge.stderr().contains("stopped; forwarded"),
        "{}",
        bridge.stderr()
    );
    drop(sub);
}

#[test]
fn the_same_bridge_forwards_a_loop_that_was_stopped_and_started_again() {
    let _serial = serial();
    let inst = Instance::new("zenoh-restart");
    let port = free_port();
    let mut bridge = bridge(&inst, port);
    let (sub, mut samples) = subscriber(&inst, port);

    let mut first = run_loop(&inst, "first");
    samples.until(
        "the first loop's stats (three each) and estimates",
        &sub,
        |s| {
            SERVICES
                .iter()
                .all(|svc| s.stats.get(*svc).is_some_and(|v| v.len() >= 3))
                && s.estimates.len() >= 10
        },
    );
    stop_loop(&mut first);
    // Whatever was still on its way from the first loop.
    std::thread::sleep(Duration::from_millis(500));
    while let Ok(line) = samples.rx.try_recv() {
        samples.take(&line);
    }
    let old_pids: BTreeMap<String, BTreeSet<u32>> = samples
        .seen
        .stats
        .iter()
        .map(|(svc, v)| (svc.clone(), v.iter().map(|(p, _)| *p).collect()))
        .collect();
    let last_old_estimate = *ticks(&samples.seen.estimates).last().unwrap();
    let (old_stats, old_estimates) = (samples.seen.stats.clone(), samples.seen.estimates.len());

    let mut second = run_loop(&inst, "second");
    samples.until(
        "the second loop's stats of every service and estimates",
        &sub,
        |s| {
            SERVICES.iter().all(|svc| {
                s.stats[*svc]
                    .iter()
                    .filter(|(pid, _)| !old_pids[*svc].contains(pid))
                    .count()
                    >= 2
            }) && s.estimates.len() >= old_estimates + 10
        },
    );
    for svc in SERVICES {
        let new: Vec<(u32, u64)> = samples.seen.stats[svc]
            .iter()
            .copied()
            .filter(|(pid, _)| !old_pids[svc].contains(pid))
            .collect();
        let old_last = old_stats[svc].last().unwrap().1;
        assert!(old_last >= 2, "{svc}: {:?}", old_stats[svc]);
        // A new process: its sequence starts again (the bridge subscribed before it
        // published anything, so its first report is forwarded).
        assert_eq!(new[0].1, 0, "{svc}: old {:?}, new {new:?}", old_stats[svc]);
        for w in new.windows(2) {
            assert!(w[0].1 < w[1].1, "{svc}: {new:?}");
        }
    }
    let new_ticks = ticks(&samples.seen.estimates[old_estimates..]);
    assert!(
        new_ticks[0] < last_old_estimate,
        "the ticks start again: {new_ticks:?} after {last_old_estimate}"
    );
    assert_decimated_and_increasing("second loop's estimate", &new_ticks);

    stop_loop(&mut second);
    let status = bridge.interrupt();
    assert!(status.success(), "bridge: {status}: {}", bridge.stderr());
    drop(sub);
}

/// Exit status 2 and exactly one `error:` line naming `needle`.
fn refused(args: &[&str], needle: &str) {
    let o = skyloop(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.contains("error:")).collect();
    assert_eq!(errors.len(), 1, "{args:?}: {err}");
    assert!(errors[0].contains(needle), "{args:?}: {err}");
    assert!(stdout(&o).is_empty(), "{args:?}: {}", stdout(&o));
}

#[test]
fn bad_endpoints_hosts_instances_and_keys_are_refused_with_one_line_and_status_2() {
    refused(
        &["bridge", "--instance", "i", "--connect", "localhost:7447"],
        "PROTOCOL/HOST:PORT",
    );
    refused(
        &[
            "bridge",
            "--instance",
            "i",
            "--listen",
            "quic/127.0.0.1:7447",
        ],
        "protocol `quic` is not built in",
    );
    refused(
        &["bridge", "--instance", "i", "--listen", "tcp/127.0.0.1"],
        "is not HOST:PORT",
    );
    refused(
        &["bridge", "--instance", "i", "--host", "a/b"],
        "key segment",
    );
    refused(&["bridge", "--instance", "i", "--host", "*"], "key segment");
    refused(&["bridge", "--instance", "a b"], "invalid instance name");
    refused(
        &["bridge", "--instance", "i", "--rate-hz", "0"],
        "--rate-hz",
    );
    refused(
        &["bridge-listen", "--connect", "tcp/127.0.0.1:99999"],
        "is not HOST:PORT",
    );
    refused(&["bridge-listen"], "required arguments were not provided");
    refused(&["top", "--zenoh", "localhost:7447"], "PROTOCOL/HOST:PORT");
    refused(
        &[
            "bridge-listen",
            "--connect",
            "tcp/127.0.0.1:9",
            "--key",
            "skyloop//x",
            "--timeout-s",
            "1",
        ],
        "invalid key expression",
    );
}

#[test]
fn the_help_documents_every_key_expression() {
    let o = skyloop(&["bridge", "--help"]);
    assert!(o.status.success());
    let help = stdout(&o);
    for key in [
        "skyloop/<host>/<instance>/stats/<service>",
        "skyloop/<host>/<instance>/estimate",
        "skyloop/<host>/<instance>/command",
        "skyloop/<host>/<instance>/law/status",
        "skyloop/<host>/<instance>/bridge",
        "skyloop/*/*/stats/*",
    ] {
        assert!(help.contains(key), "{key} missing from:\n{help}");
    }
}
