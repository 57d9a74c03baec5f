//! A deadline for a service's start-up. iceoryx2 opens files whose names anybody can
//! guess; the audit ([`super::file_audit`]) refuses every file we know to be unsafe, but a
//! start-up that still blocks — on a file that appears after the audit, on a peer that
//! holds a segment half-made — must not hang for ever with nothing logged. A
//! [`StartupDeadline`] is armed before the first iceoryx2 call and finished once the ports
//! exist; if the deadline passes first, a watcher thread logs what the start-up was doing
//! and which files carry the instance's names, and ends the process with exit status 1
//! (`_exit`: the blocked thread holds iceoryx2's locks, so no destructor may run).

use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Exit status of a process whose start-up missed its deadline.
pub const STARTUP_TIMEOUT_EXIT: i32 = 1;

#[derive(Debug, Default)]
struct State {
    finished: bool,
    stage: String,
}

/// An armed start-up deadline (see the module documentation).
pub struct StartupDeadline {
    shared: Arc<(Mutex<State>, Condvar)>,
    watcher: Option<JoinHandle<()>>,
}

impl StartupDeadline {
    /// Arms the deadline: `timeout` from now. `service` and `instance` name the process in
    /// the message; `files` lists the instance's files for it (called only on expiry).
    pub fn arm(
        service: &'static str,
        instance: &str,
        timeout: Duration,
        files: impl FnOnce() -> Vec<std::path::PathBuf> + Send + 'static,
    ) -> std::io::Result<Self> {
        let shared = Arc::new((Mutex::new(State::default()), Condvar::new()));
        let watched = Arc::clone(&shared);
        let instance = instance.to_string();
        let watcher = std::thread::Builder::new()
            .name("startup-deadline".into())
            .stack_size(128 * 1024)
            .spawn(move || {
                let _ = crate::realtime::demote_to_default_scheduler();
                let deadline = Instant::now() + timeout;
                let (lock, wake) = &*watched;
                let mut state = lock.lock().unwrap_or_else(|e| e.into_inner());
                while !state.finished {
                    let now = Instant::now();
                    if now >= deadline {
                        let stage = state.stage.clone();
                        drop(state);
                        expire(service, &instance, timeout, &stage, files());
                    }
                    state = wake
                        .wait_timeout(state, deadline - now)
                        .unwrap_or_else(|e| e.into_inner())
                        .0;
                }
            })?;
        Ok(Self {
            shared,
            watcher: Some(watcher),
        })
    }

    /// Records what the start-up does now (named in the message if the deadline passes).
    pub fn stage(&self, what: impl Into<String>) {
        let mut state = self.shared.0.lock().unwrap_or_else(|e| e.into_inner());
        state.stage = what.into();
    }

    /// The start-up is over: disarms the deadline and joins the watcher.
    pub fn finish(mut self) {
        self.disarm();
    }

    fn disarm(&mut self) {
        {
            let mut state = self.shared.0.lock().unwrap_or_else(|e| e.into_inner());
            state.finished = true;
        }
        self.shared.1.notify_all();
        if let Some(w) = self.watcher.take() {
            let _ = w.join();
        }
    }
}

impl Drop for StartupDeadline {
    fn drop(&mut self) {
        self.disarm();
    }
}

/// Reports the missed deadline and ends the process.
fn expire(
    service: &str,
    instance: &str,
    timeout: Duration,
    stage: &str,
    files: Vec<std::path::PathBuf>,
) -> ! {
    let mut listed: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    let more = listed.len().saturating_sub(12);
    listed.truncate(12);
    if more > 0 {
        listed.push(format!("… and {more} more"));
    }
    let files = if listed.is_empty() {
        "none".to_string()
    } else {
        listed.join(", ")
    };
    let message = format!(
        "{service}: the start-up of instance `{instance}` did not finish within {:.1} s \
         (setup_timeout_s in loop.ron) while {}; files under the instance's names: {files}. \
         A stale or foreign file there can block iceoryx2: stop every process of the \
         instance, then run `skyloop cleanup --instance {instance}`",
        timeout.as_secs_f64(),
        if stage.is_empty() { "starting" } else { stage },
    );
    tracing::error!("{message}");
    // The log line above is written synchronously to stderr by the fmt subscriber.
    end_process()
}

#[allow(unsafe_code)]
fn end_process() -> ! {
    // SAFETY: `_exit` is async-signal-safe and ends the process at once; it is used here
    // precisely because the main thread may be blocked inside iceoryx2 with its locks
    // held, where running exit handlers or destructors could block too.
    unsafe { nix::libc::_exit(STARTUP_TIMEOUT_EXIT) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finished_start_up_disarms_the_deadline() {
        let d = StartupDeadline::arm("test", "i", Duration::from_millis(50), Vec::new).unwrap();
        d.stage("creating the node");
        d.finish();
        // Past the deadline: the process is still alive, which is the assertion.
        std::thread::sleep(Duration::from_millis(100));
    }
}
