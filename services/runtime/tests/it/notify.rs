//! The sd_notify side of the systemd deployment (issue 7) against a fake systemd: a
//! datagram socket bound in a temporary directory stands for `NOTIFY_SOCKET`, and the
//! tests read what the services would send. They prove that `READY=1`, `STATUS=` and
//! `STOPPING=1` arrive, that the watchdog pings only while the heartbeat advances (a hung
//! loop must make systemd restart the service), and that nothing is sent, and nothing
//! fails, without a socket. The socket is always passed explicitly: setting
//! `NOTIFY_SOCKET` in the process environment would race with the other tests' threads.
//!
//! Assertions are on counts of messages and of the watchdog thread's checks, never on how
//! long something took (the VM stalls for tens of milliseconds).

use skyloop_runtime::notify::{
    Heartbeat, NotifySocket, ServiceNotifier, Watchdog, WatchdogConfig, WatchdogStats,
};
use std::os::linux::net::SocketAddrExt;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// Longest a test waits for a message that must come (a liveness bound, not a timing
/// assertion: on a healthy machine it arrives within milliseconds).
const PATIENCE: Duration = Duration::from_secs(30);

/// What systemd's end of `NOTIFY_SOCKET` receives.
struct FakeSystemd {
    dir: PathBuf,
    socket: UnixDatagram,
}

impl FakeSystemd {
    fn new(test: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("skyloop-notify-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let socket = UnixDatagram::bind(dir.join("notify")).unwrap();
        Self { dir, socket }
    }

    fn address(&self) -> NotifySocket {
        NotifySocket::Path(self.dir.join("notify"))
    }

    fn notifier(&self) -> ServiceNotifier {
        ServiceNotifier::connect(&self.address()).unwrap()
    }

    /// The next datagram; panics if none comes within [`PATIENCE`].
    fn next(&self) -> String {
        self.socket.set_nonblocking(false).unwrap();
        self.socket.set_read_timeout(Some(PATIENCE)).unwrap();
        let mut buf = [0u8; 4096];
        let n = self
            .socket
            .recv(&mut buf)
            .expect("a notification within the patience bound");
        String::from_utf8(buf[..n].to_vec()).unwrap()
    }

    /// Every datagram already queued, without waiting.
    fn drain(&self) -> Vec<String> {
        self.socket.set_nonblocking(true).unwrap();
        let mut out = Vec::new();
        let mut buf = [0u8; 4096];
        while let Ok(n) = self.socket.recv(&mut buf) {
            out.push(String::from_utf8(buf[..n].to_vec()).unwrap());
        }
        out
    }
}

impl Drop for FakeSystemd {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn pings(messages: &[String]) -> usize {
    messages.iter().filter(|m| *m == "WATCHDOG=1\n").count()
}

/// A loop that makes progress: beats every millisecond until stopped.
struct Progress {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<()>,
}

impl Progress {
    fn start(heartbeat: &Heartbeat) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (stop, heartbeat) = (Arc::clone(&stop), heartbeat.clone());
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    heartbeat.beat();
                    std::thread::sleep(Duration::from_millis(1));
                }
            })
        };
        Self { stop, thread }
    }

    /// The loop hangs: no beat after this returns.
    fn hang(self) {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap();
    }
}

/// Waits until the watchdog thread has made `n` more heartbeat checks.
fn wait_for_checks(watchdog: &Watchdog, n: u64) -> WatchdogStats {
    let target = watchdog.stats().checks + n;
    let polls = PATIENCE.as_millis() as u64 / 5;
    for _ in 0..polls {
        let stats = watchdog.stats();
        if stats.checks >= target {
            return stats;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!(
        "the watchdog thread stopped checking: {:?}",
        watchdog.stats()
    );
}

#[test]
fn ready_status_and_stopping_arrive_as_sent() {
    let systemd = FakeSystemd::new("states");
    let notifier = systemd.notifier();
    assert!(notifier.is_enabled());
    notifier.ready().unwrap();
    assert_eq!(systemd.next(), "READY=1\n");
    notifier.status("ticks 5\nmisses 0").unwrap();
    assert_eq!(
        systemd.next(),
        "STATUS=ticks 5 misses 0\n",
        "one line per key"
    );
    notifier.stopping().unwrap();
    assert_eq!(systemd.next(), "STOPPING=1\n");
    assert!(systemd.drain().is_empty());
}

#[test]
fn an_abstract_notify_socket_is_reached() {
    let name = format!("skyloop-notify-test-{}", std::process::id());
    let listener =
        UnixDatagram::bind_addr(&SocketAddr::from_abstract_name(name.as_bytes()).unwrap()).unwrap();
    listener.set_read_timeout(Some(PATIENCE)).unwrap();
    let socket = NotifySocket::parse(format!("@{name}").as_ref()).unwrap();
    ServiceNotifier::connect(&socket).unwrap().ready().unwrap();
    let mut buf = [0u8; 64];
    let n = listener.recv(&mut buf).unwrap();
    assert_eq!(&buf[..n], b"READY=1\n");
}

#[test]
fn the_watchdog_pings_only_while_the_loop_progresses() {
    let systemd = FakeSystemd::new("gate");
    let heartbeat = Heartbeat::new();
    let config = WatchdogConfig {
        notifier: systemd.notifier(),
        // A check every 20 ms.
        watchdog_timeout: Some(Duration::from_millis(40)),
        status_interval: None,
        status_without_socket: false,
    };
    let watchdog = Watchdog::start(config, heartbeat.clone(), String::new).unwrap();
    assert!(watchdog.is_running());

    // A progressing loop is pinged, again and again.
    let progress = Progress::start(&heartbeat);
    let mut received = 0;
    while received < 3 {
        let message = systemd.next();
        assert_eq!(message, "WATCHDOG=1\n", "only pings are configured");
        received += 1;
    }

    // The loop hangs while the watchdog thread runs on. The first check that reads the
    // final heartbeat may still see the last beats; two checks later that one is past,
    // and every check after it must withhold the ping.
    progress.hang();
    wait_for_checks(&watchdog, 2);
    received += pings(&systemd.drain());
    let before = watchdog.stats();
    let after = wait_for_checks(&watchdog, 5);
    let during_hang = systemd.drain();
    assert_eq!(
        pings(&during_hang),
        0,
        "a hung loop was pinged: {during_hang:?}"
    );
    assert_eq!(after.pets, before.pets);
    assert!(
        after.withheld >= before.withheld + 5,
        "{before:?} → {after:?}"
    );

    // Progress again: pings again.
    let progress = Progress::start(&heartbeat);
    assert_eq!(systemd.next(), "WATCHDOG=1\n");
    received += 1;
    progress.hang();

    let stats = watchdog.stop();
    received += pings(&systemd.drain());
    assert_eq!(stats.pets, received as u64, "every ping sent arrived");
    assert_eq!(stats.send_errors, 0);
    assert_eq!(stats.statuses, 0);
}

#[test]
fn status_lines_carry_the_counters() {
    let systemd = FakeSystemd::new("status");
    let ticks = Arc::new(AtomicU64::new(1234));
    let misses = Arc::new(AtomicU64::new(5));
    let config = WatchdogConfig {
        notifier: systemd.notifier(),
        watchdog_timeout: None,
        status_interval: Some(Duration::from_millis(10)),
        status_without_socket: false,
    };
    let watchdog = {
        let (ticks, misses) = (Arc::clone(&ticks), Arc::clone(&misses));
        Watchdog::start(config, Heartbeat::new(), move || {
            format!(
                "ticks {}, misses {}",
                ticks.load(Ordering::Relaxed),
                misses.load(Ordering::Relaxed)
            )
        })
        .unwrap()
    };
    // The first status goes out at once.
    assert_eq!(systemd.next(), "STATUS=ticks 1234, misses 5\n");
    ticks.store(2000, Ordering::Relaxed);
    misses.store(6, Ordering::Relaxed);
    let wanted = "STATUS=ticks 2000, misses 6\n";
    let mut seen = Vec::new();
    // Each status is one of the two texts; the new one comes within a few.
    for _ in 0..1000 {
        let message = systemd.next();
        assert!(message.starts_with("STATUS=ticks "), "{message:?}");
        let done = message == wanted;
        seen.push(message);
        if done {
            break;
        }
    }
    assert_eq!(seen.last().map(String::as_str), Some(wanted), "{seen:?}");
    let stats = watchdog.stop();
    assert_eq!(stats.pets + stats.withheld, 0, "no watchdog was configured");
    assert!(stats.statuses >= 2);
}

#[test]
fn without_a_socket_nothing_is_sent_and_nothing_fails() {
    let notifier = ServiceNotifier::disabled();
    assert!(!notifier.is_enabled());
    notifier.ready().unwrap();
    notifier.status("anything").unwrap();
    notifier.stopping().unwrap();
    notifier.watchdog().unwrap();

    let heartbeat = Heartbeat::new();
    let config = WatchdogConfig {
        notifier,
        watchdog_timeout: Some(Duration::from_millis(2)),
        status_interval: Some(Duration::from_millis(2)),
        status_without_socket: false,
    };
    let watchdog = Watchdog::start(config, heartbeat.clone(), || unreachable!()).unwrap();
    assert!(!watchdog.is_running(), "no thread without a socket");
    heartbeat.beat();
    assert_eq!(heartbeat.count(), 1);
    assert_eq!(watchdog.stop(), WatchdogStats::default());

    // A socket with nothing to send (no watchdog, no status) starts no thread either.
    let systemd = FakeSystemd::new("idle");
    let config = WatchdogConfig {
        notifier: systemd.notifier(),
        watchdog_timeout: None,
        status_interval: None,
        status_without_socket: false,
    };
    let watchdog = Watchdog::start(config, heartbeat.clone(), || unreachable!()).unwrap();
    assert!(!watchdog.is_running());
    heartbeat.beat();
    assert_eq!(watchdog.stop(), WatchdogStats::default());
    assert!(systemd.drain().is_empty());
}

#[test]
fn a_vanished_systemd_is_an_error_not_a_panic() {
    let systemd = FakeSystemd::new("gone");
    let notifier = systemd.notifier();
    let heartbeat = Heartbeat::new();
    let config = WatchdogConfig {
        notifier: notifier.clone(),
        watchdog_timeout: None,
        status_interval: Some(Duration::from_millis(5)),
        status_without_socket: false,
    };
    drop(systemd);
    assert!(notifier.ready().is_err());
    let watchdog = Watchdog::start(config, heartbeat, String::new).unwrap();
    for _ in 0..PATIENCE.as_millis() / 5 {
        if watchdog.stats().send_errors >= 2 {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(watchdog.is_running(), "the thread survives failed sends");
    let stats = watchdog.stop();
    assert!(stats.send_errors >= 2, "{stats:?}");
    assert_eq!(stats.statuses, 0);
    assert!(ServiceNotifier::connect(&NotifySocket::Path("/nonexistent/notify".into())).is_err());
}
