//! systemd's service notification protocol (sd_notify(3)) for the three services: why it
//! exists is issue 7, the deployment under systemd. A unit of `Type=notify` learns that a
//! service is up from `READY=1`, shows its `STATUS=` line in `systemctl status`, and with
//! `WatchdogSec=` restarts a service that stops sending `WATCHDOG=1`.
//!
//! - [`ServiceNotifier`] sends `READY=1`, `STATUS=…` and `STOPPING=1` to the socket named by
//!   `NOTIFY_SOCKET` (a path, or `@name` for an abstract socket); outside systemd the
//!   variable is unset and every call is a no-op that succeeds. The messages are
//!   formatted by the `sd-notify` crate ([`NotifyState`]); the sending is done here over
//!   one connected datagram socket so that a test can name the socket explicitly instead
//!   of setting the process environment (racy across a test binary's threads).
//! - [`Watchdog`] is a **progress-gated** watchdog. The real-time loop never makes the
//!   notify system call: once per iteration it calls [`Heartbeat::beat`], one relaxed
//!   `fetch_add` on a shared `AtomicU64` (no allocation, no system call). A helper thread
//!   under the default scheduler wakes every `WATCHDOG_USEC/2` on an absolute
//!   CLOCK_MONOTONIC schedule and sends `WATCHDOG=1` **only if the heartbeat advanced
//!   since its previous wake**. A loop stuck in an endless loop or a deadlock while the
//!   helper still runs is therefore not petted, and systemd restarts the service; a
//!   stopped process (SIGSTOP) stops the helper too. The same thread sends `STATUS=` once
//!   a second from a caller's closure that reads the loop's atomic counters.

use crate::clock::now_ns;
pub use sd_notify::NotifyState;
use std::ffi::OsStr;
use std::io;
use std::os::linux::net::SocketAddrExt;
use std::os::unix::ffi::OsStrExt;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// The environment variable systemd sets to its notification socket.
pub const NOTIFY_SOCKET_ENV: &str = "NOTIFY_SOCKET";

/// Stack of the watchdog thread, bytes. Small, because under mlockall every thread's
/// stack is locked memory, but room for what a service's supervision thread also does
/// once: create an iceoryx2 node and publish its ≈ 33 kB start event (JSON; several
/// copies of the message on the stack in an unoptimised build).
const WATCHDOG_STACK_BYTES: usize = 1024 * 1024;

/// How often the watchdog thread sends `STATUS=` by default.
pub const STATUS_INTERVAL: Duration = Duration::from_secs(1);

/// Where notifications go: the value of `NOTIFY_SOCKET`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NotifySocket {
    /// A socket in the file system (`/run/systemd/notify`).
    Path(PathBuf),
    /// An abstract socket (`@name` in `NOTIFY_SOCKET`), given without the `@`.
    Abstract(Vec<u8>),
}

impl NotifySocket {
    /// Reads a `NOTIFY_SOCKET` value: `@name` is an abstract socket, anything else a path.
    /// An empty value means none.
    pub fn parse(value: &OsStr) -> Option<Self> {
        let bytes = value.as_bytes();
        match bytes.first() {
            None => None,
            Some(b'@') => Some(Self::Abstract(bytes[1..].to_vec())),
            Some(_) => Some(Self::Path(PathBuf::from(value))),
        }
    }

    /// The socket named by `NOTIFY_SOCKET`, if it is set.
    pub fn from_env() -> Option<Self> {
        std::env::var_os(NOTIFY_SOCKET_ENV).and_then(|v| Self::parse(&v))
    }

    fn connect(&self) -> io::Result<UnixDatagram> {
        let socket = UnixDatagram::unbound()?;
        match self {
            Self::Path(path) => socket.connect(path)?,
            Self::Abstract(name) => socket.connect_addr(&SocketAddr::from_abstract_name(name)?)?,
        }
        Ok(socket)
    }
}

impl std::fmt::Display for NotifySocket {
    /// As written in `NOTIFY_SOCKET`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Path(path) => write!(f, "{}", path.display()),
            Self::Abstract(name) => write!(f, "@{}", String::from_utf8_lossy(name)),
        }
    }
}

/// Sends sd_notify messages, or nothing when no socket is configured. Cheap to clone (the
/// clones share one connected socket).
#[derive(Debug, Clone, Default)]
pub struct ServiceNotifier {
    socket: Option<Arc<UnixDatagram>>,
}

impl ServiceNotifier {
    /// A notifier that sends nothing (running outside systemd).
    pub fn disabled() -> Self {
        Self { socket: None }
    }

    /// A notifier connected to `socket`.
    pub fn connect(socket: &NotifySocket) -> io::Result<Self> {
        Ok(Self {
            socket: Some(Arc::new(socket.connect()?)),
        })
    }

    /// The notifier of `NOTIFY_SOCKET`: disabled when the variable is unset; an error when
    /// it is set but the socket cannot be connected.
    pub fn from_env() -> io::Result<Self> {
        match NotifySocket::from_env() {
            Some(socket) => Self::connect(&socket).map_err(|e| {
                io::Error::new(
                    e.kind(),
                    format!("{NOTIFY_SOCKET_ENV}={socket}: cannot connect: {e}"),
                )
            }),
            None => Ok(Self::disabled()),
        }
    }

    /// [`ServiceNotifier::from_env`] for a service's start-up: a `NOTIFY_SOCKET` that
    /// cannot be used is logged as a warning and ignored (the service still runs; a
    /// `Type=notify` unit then times out at start with this warning in its journal).
    pub fn from_env_or_disabled() -> Self {
        Self::from_env().unwrap_or_else(|e| {
            tracing::warn!("no systemd notifications: {e}");
            Self::disabled()
        })
    }

    /// True when messages go somewhere.
    pub fn is_enabled(&self) -> bool {
        self.socket.is_some()
    }

    /// Sends `states` as one datagram, one `KEY=VALUE` line each (allocates: not for a
    /// real-time loop body).
    pub fn send(&self, states: &[NotifyState<'_>]) -> io::Result<()> {
        let Some(socket) = &self.socket else {
            return Ok(());
        };
        let mut message = String::new();
        for state in states {
            message.push_str(&state.to_string());
            message.push('\n');
        }
        let sent = socket.send(message.as_bytes())?;
        if sent != message.len() {
            return Err(io::Error::new(
                io::ErrorKind::WriteZero,
                "incomplete notification",
            ));
        }
        Ok(())
    }

    /// `READY=1`: start-up finished.
    pub fn ready(&self) -> io::Result<()> {
        self.send(&[NotifyState::Ready])
    }

    /// `STATUS=text` (line breaks become spaces: the protocol is one line per key).
    pub fn status(&self, text: &str) -> io::Result<()> {
        if text.contains('\n') {
            self.send(&[NotifyState::Status(&text.replace('\n', " "))])
        } else {
            self.send(&[NotifyState::Status(text)])
        }
    }

    /// `STOPPING=1`: a clean shutdown began.
    pub fn stopping(&self) -> io::Result<()> {
        self.send(&[NotifyState::Stopping])
    }

    /// `WATCHDOG=1`: the service is alive (sent by [`Watchdog`], only on progress).
    pub fn watchdog(&self) -> io::Result<()> {
        self.send(&[NotifyState::Watchdog])
    }
}

/// The loop's progress counter: the real-time side beats, the watchdog thread reads.
#[derive(Debug, Clone, Default)]
pub struct Heartbeat(Arc<AtomicU64>);

impl Heartbeat {
    /// A counter at 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// One loop iteration done: a relaxed `fetch_add`, no allocation, no system call.
    #[inline]
    pub fn beat(&self) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }

    /// Beats so far.
    pub fn count(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// What the watchdog thread does.
#[derive(Debug, Clone)]
pub struct WatchdogConfig {
    /// Where `WATCHDOG=1` and `STATUS=` go.
    pub notifier: ServiceNotifier,
    /// systemd's watchdog timeout (`WatchdogSec=` → `WATCHDOG_USEC`); the thread checks
    /// the heartbeat every half of it. `None`: no watchdog, status only.
    pub watchdog_timeout: Option<Duration>,
    /// How often `STATUS=` is sent; `None`: never.
    pub status_interval: Option<Duration>,
    /// Run the thread (and make the status line every interval) also when no socket is
    /// configured: the status closure is then the service's once-a-second look at its
    /// loop (warnings logged off the loop thread), whether or not systemd listens.
    pub status_without_socket: bool,
}

impl WatchdogConfig {
    /// systemd's settings for this process: the watchdog from `WATCHDOG_USEC` (honouring
    /// `WATCHDOG_PID`, through `sd_notify::watchdog_enabled`), status every second.
    pub fn from_env(notifier: &ServiceNotifier) -> Self {
        Self {
            notifier: notifier.clone(),
            watchdog_timeout: sd_notify::watchdog_enabled().filter(|d| !d.is_zero()),
            status_interval: Some(STATUS_INTERVAL),
            status_without_socket: false,
        }
    }

    /// The interval between two heartbeat checks: half the watchdog timeout (at least
    /// 1 µs), so that one missed check still leaves systemd a ping within the timeout.
    pub fn check_interval(&self) -> Option<Duration> {
        self.watchdog_timeout
            .map(|t| (t / 2).max(Duration::from_micros(1)))
    }
}

/// Counters of a watchdog thread.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WatchdogStats {
    /// Heartbeat checks made.
    pub checks: u64,
    /// `WATCHDOG=1` sent (the heartbeat had advanced).
    pub pets: u64,
    /// Checks that found no progress and sent nothing.
    pub withheld: u64,
    /// `STATUS=` sent.
    pub statuses: u64,
    /// Notifications that failed to send.
    pub send_errors: u64,
}

#[derive(Debug, Default)]
struct SharedStats {
    checks: AtomicU64,
    pets: AtomicU64,
    withheld: AtomicU64,
    statuses: AtomicU64,
    send_errors: AtomicU64,
}

impl SharedStats {
    fn snapshot(&self) -> WatchdogStats {
        WatchdogStats {
            checks: self.checks.load(Ordering::Acquire),
            pets: self.pets.load(Ordering::Acquire),
            withheld: self.withheld.load(Ordering::Acquire),
            statuses: self.statuses.load(Ordering::Acquire),
            send_errors: self.send_errors.load(Ordering::Acquire),
        }
    }
}

/// The stop request: a flag and the condition variable the thread sleeps on.
#[derive(Debug, Default)]
struct StopSignal {
    stopped: Mutex<bool>,
    wake: Condvar,
}

impl StopSignal {
    /// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` or a stop is requested; true on
    /// a stop. The deadline is absolute: each wait is recomputed from it, so a late wake
    /// never shifts the later ones.
    fn sleep_until_ns(&self, deadline_ns: u64) -> bool {
        let mut stopped = self.stopped.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if *stopped {
                return true;
            }
            let now = now_ns();
            if now >= deadline_ns {
                return false;
            }
            stopped = self
                .wake
                .wait_timeout(stopped, Duration::from_nanos(deadline_ns - now))
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }

    fn request(&self) {
        *self.stopped.lock().unwrap_or_else(|e| e.into_inner()) = true;
        self.wake.notify_all();
    }
}

/// The progress-gated watchdog and status thread of a service (see the module
/// documentation). Stopped and joined by [`Watchdog::stop`] or on drop.
pub struct Watchdog {
    stats: Arc<SharedStats>,
    stop: Arc<StopSignal>,
    thread: Option<JoinHandle<()>>,
}

impl Watchdog {
    /// Starts the thread for `config`, gated on `heartbeat`; `status` makes the `STATUS=`
    /// text (it runs on the watchdog thread: read atomics there, never lock the loop).
    /// Starts no thread when there is nothing to send, or when the notifier is disabled
    /// unless `status_without_socket` asks for the status closure anyway.
    pub fn start(
        config: WatchdogConfig,
        heartbeat: Heartbeat,
        status: impl FnMut() -> String + Send + 'static,
    ) -> io::Result<Self> {
        Self::start_with(config, heartbeat, move || status)
    }

    /// [`Watchdog::start`] with the status closure made on the thread by `make_status`
    /// (before its first wake), so that it may own what cannot move between threads
    /// (iceoryx2 ports).
    pub fn start_with<S: FnMut() -> String>(
        config: WatchdogConfig,
        heartbeat: Heartbeat,
        make_status: impl FnOnce() -> S + Send + 'static,
    ) -> io::Result<Self> {
        let stats = Arc::new(SharedStats::default());
        let stop = Arc::new(StopSignal::default());
        let idle = config.check_interval().is_none() && config.status_interval.is_none();
        let wanted = config.notifier.is_enabled() || config.status_without_socket;
        let thread = if wanted && !idle {
            if let (true, Some(timeout), Some(check)) = (
                config.notifier.is_enabled(),
                config.watchdog_timeout,
                config.check_interval(),
            ) {
                tracing::info!(
                    "systemd watchdog {timeout:?}: checking the loop's progress every {check:?}"
                );
            }
            let (stats, stop) = (Arc::clone(&stats), Arc::clone(&stop));
            Some(
                std::thread::Builder::new()
                    .name("sd-watchdog".into())
                    .stack_size(WATCHDOG_STACK_BYTES)
                    .spawn(move || run(config, heartbeat, make_status, &stats, &stop))?,
            )
        } else {
            None
        };
        Ok(Self {
            stats,
            stop,
            thread,
        })
    }

    /// True while the thread runs (false when nothing is configured).
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// The thread's counters so far.
    pub fn stats(&self) -> WatchdogStats {
        self.stats.snapshot()
    }

    /// Stops the thread (at once, it does not wait for its next wake) and returns its
    /// final counters.
    pub fn stop(mut self) -> WatchdogStats {
        self.shut_down();
        self.stats()
    }

    fn shut_down(&mut self) {
        self.stop.request();
        if let Some(thread) = self.thread.take() {
            if thread.join().is_err() {
                tracing::error!("the watchdog thread panicked");
            }
        }
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.shut_down();
    }
}

/// The next slot of a periodic schedule after `now`: `next + n·interval`, the first one
/// in the future (missed slots are skipped, not sent in a burst).
fn next_slot(mut next: u64, interval: u64, now: u64) -> u64 {
    if next <= now {
        next += (now - next) / interval * interval + interval;
    }
    next
}

/// The watchdog thread's body.
fn run<S: FnMut() -> String>(
    config: WatchdogConfig,
    heartbeat: Heartbeat,
    make_status: impl FnOnce() -> S,
    stats: &SharedStats,
    stop: &StopSignal,
) {
    // A thread spawned by a SCHED_FIFO thread inherits its policy; this one must never
    // compete with the loop.
    if let Err(e) = crate::realtime::demote_to_default_scheduler() {
        tracing::warn!("watchdog thread: {e}");
    }
    let mut status = make_status();
    let notifier = &config.notifier;
    let as_ns = |d: Duration| (d.as_nanos() as u64).max(1);
    let check_ns = config.check_interval().map(as_ns);
    let status_ns = config.status_interval.map(as_ns);
    let start = now_ns();
    let mut next_check = check_ns.map(|i| start + i);
    // The first status goes out at once, so that `systemctl status` shows one early.
    let mut next_status = status_ns.map(|_| start);
    let mut last_beat = heartbeat.count();
    let mut stalled = false;
    let mut send_failed = false;
    let mut report = |result: io::Result<()>, what: &str| match result {
        Ok(()) => true,
        Err(e) => {
            stats.send_errors.fetch_add(1, Ordering::AcqRel);
            if !send_failed {
                tracing::warn!("cannot send {what} to systemd: {e}");
                send_failed = true;
            }
            false
        }
    };
    loop {
        let deadline = match (next_check, next_status) {
            (Some(c), Some(s)) => c.min(s),
            (Some(c), None) => c,
            (None, Some(s)) => s,
            (None, None) => return,
        };
        if stop.sleep_until_ns(deadline) {
            // One last turn of the closure (its text unsent): its side work — the start
            // event's history handed to readers that joined since the last second —
            // also reaches a run shorter than a second.
            let _ = status();
            return;
        }
        let now = now_ns();
        if let (Some(at), Some(interval)) = (next_check, check_ns) {
            if now >= at {
                let beat = heartbeat.count();
                if beat != last_beat {
                    if report(notifier.watchdog(), "WATCHDOG=1") {
                        stats.pets.fetch_add(1, Ordering::AcqRel);
                    }
                    if stalled {
                        tracing::info!("the loop progresses again; watchdog pings resumed");
                        stalled = false;
                    }
                } else {
                    stats.withheld.fetch_add(1, Ordering::AcqRel);
                    if !stalled {
                        tracing::warn!(
                            heartbeat = beat,
                            "the loop made no progress since the last check; withholding \
                             WATCHDOG=1 (systemd restarts the service if this lasts)"
                        );
                        stalled = true;
                    }
                }
                last_beat = beat;
                // Counted after the send: a reader that sees the check sees its datagram.
                stats.checks.fetch_add(1, Ordering::AcqRel);
                next_check = Some(next_slot(at, interval, now));
            }
        }
        if let (Some(at), Some(interval)) = (next_status, status_ns) {
            if now >= at {
                if report(notifier.status(&status()), "STATUS=") {
                    stats.statuses.fetch_add(1, Ordering::AcqRel);
                }
                next_status = Some(next_slot(at, interval, now));
            }
        }
    }
}

/// The systemd side of one service in one place: the notifier from the environment, the
/// heartbeat its loop beats, and the watchdog thread gated on that heartbeat (with
/// `status` for the `STATUS=` line). What every service's `main` does with systemd.
pub struct Supervision {
    notifier: ServiceNotifier,
    heartbeat: Heartbeat,
    watchdog: Watchdog,
}

impl Supervision {
    /// Connects to systemd if it started us (otherwise the notifications are no-ops) and
    /// starts the supervision thread: the watchdog under systemd, and in every case the
    /// once-a-second `status` closure (which may log what the loop counted).
    pub fn start(status: impl FnMut() -> String + Send + 'static) -> io::Result<Self> {
        Self::start_with(move || status)
    }

    /// [`Supervision::start`] with the status closure made on the supervision thread by
    /// `make_status` ([`Watchdog::start_with`]).
    pub fn start_with<S: FnMut() -> String>(
        make_status: impl FnOnce() -> S + Send + 'static,
    ) -> io::Result<Self> {
        let notifier = ServiceNotifier::from_env_or_disabled();
        let heartbeat = Heartbeat::new();
        let config = WatchdogConfig {
            status_without_socket: true,
            ..WatchdogConfig::from_env(&notifier)
        };
        let watchdog = Watchdog::start_with(config, heartbeat.clone(), make_status)?;
        Ok(Self {
            notifier,
            heartbeat,
            watchdog,
        })
    }

    /// The heartbeat the loop beats once per iteration.
    pub fn heartbeat(&self) -> &Heartbeat {
        &self.heartbeat
    }

    /// Sends `READY=1`; a failure is logged, not fatal.
    pub fn ready(&self) {
        match self.notifier.ready() {
            Ok(()) if self.notifier.is_enabled() => tracing::info!("ready (notified systemd)"),
            Ok(()) => {}
            Err(e) => tracing::warn!("cannot send READY=1 to systemd: {e}"),
        }
    }

    /// Sends `STOPPING=1` (a clean stop); a failure is logged.
    pub fn stopping(&self) {
        if let Err(e) = self.notifier.stopping() {
            tracing::warn!("cannot send STOPPING=1 to systemd: {e}");
        }
    }

    /// Stops the watchdog thread; returns what it did.
    pub fn stop(self) -> WatchdogStats {
        self.watchdog.stop()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notify_socket_values() {
        assert_eq!(NotifySocket::parse(OsStr::new("")), None);
        assert_eq!(
            NotifySocket::parse(OsStr::new("/run/systemd/notify")),
            Some(NotifySocket::Path("/run/systemd/notify".into()))
        );
        assert_eq!(
            NotifySocket::parse(OsStr::new("@/org/freedesktop/systemd1/notify/1")),
            Some(NotifySocket::Abstract(
                b"/org/freedesktop/systemd1/notify/1".to_vec()
            ))
        );
    }

    #[test]
    fn notify_sockets_print_as_written() {
        for value in ["/run/systemd/notify", "@/org/freedesktop/systemd1/notify/1"] {
            let socket = NotifySocket::parse(OsStr::new(value)).unwrap();
            assert_eq!(socket.to_string(), value);
        }
    }

    #[test]
    fn slots_skip_what_was_missed() {
        assert_eq!(next_slot(100, 10, 50), 100);
        assert_eq!(next_slot(100, 10, 100), 110);
        assert_eq!(next_slot(100, 10, 135), 140);
    }

    #[test]
    fn the_check_interval_is_half_the_timeout() {
        let config = WatchdogConfig {
            notifier: ServiceNotifier::disabled(),
            watchdog_timeout: Some(Duration::from_secs(3)),
            status_interval: None,
            status_without_socket: false,
        };
        assert_eq!(config.check_interval(), Some(Duration::from_millis(1500)));
    }
}
