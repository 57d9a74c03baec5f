//! The real-time settings of a service: CPU pinning (core_affinity), SCHED_FIFO priority
//! (thread-priority) and locked memory (mlockall). Each is optional; each that the OS
//! refuses degrades to a clear warning — a service on a developer laptop still runs.

use nix::sys::mman::{mlockall, MlockAllFlags};
use thread_priority::{
    set_thread_priority_and_policy, thread_native_id, NormalThreadSchedulePolicy,
    RealtimeThreadSchedulePolicy, ThreadPriority, ThreadSchedulePolicy,
};

/// What to ask of the OS.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RealtimeSettings {
    /// Pin the calling thread to this CPU.
    pub cpu: Option<usize>,
    /// Run the calling thread under SCHED_FIFO at this priority (1–99).
    pub fifo_priority: Option<u8>,
    /// Lock all current and future pages in memory.
    pub lock_memory: bool,
}

/// What the OS granted; `warnings` says what it refused and why.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RealtimeOutcome {
    /// The CPU the thread is pinned to.
    pub pinned_cpu: Option<usize>,
    /// The SCHED_FIFO priority in force.
    pub fifo_priority: Option<u8>,
    /// Whether memory is locked.
    pub memory_locked: bool,
    /// One line per refused request.
    pub warnings: Vec<String>,
}

/// Applies `settings` to the calling thread (and process, for mlockall).
pub fn apply(settings: &RealtimeSettings) -> RealtimeOutcome {
    let mut out = RealtimeOutcome::default();
    if let Some(cpu) = settings.cpu {
        let ids = core_affinity::get_core_ids().unwrap_or_default();
        match ids.into_iter().find(|c| c.id == cpu) {
            Some(id) if core_affinity::set_for_current(id) => out.pinned_cpu = Some(cpu),
            Some(_) => out
                .warnings
                .push(format!("could not pin to CPU {cpu}: the OS refused")),
            None => out
                .warnings
                .push(format!("could not pin to CPU {cpu}: no such CPU")),
        }
    }
    if let Some(prio) = settings.fifo_priority {
        let result = ThreadPriority::try_from(prio)
            .map_err(|e| format!("{e:?}"))
            .and_then(|p| {
                set_thread_priority_and_policy(
                    thread_native_id(),
                    p,
                    ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
                )
                .map_err(|e| format!("{e:?}"))
            });
        match result {
            Ok(()) => out.fifo_priority = Some(prio),
            Err(e) => out.warnings.push(format!(
                "SCHED_FIFO priority {prio} refused ({e}); running under the default scheduler (needs CAP_SYS_NICE or root)"
            )),
        }
    }
    if settings.lock_memory {
        match mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE) {
            Ok(()) => out.memory_locked = true,
            Err(e) => out.warnings.push(format!(
                "mlockall refused ({e}); pages may be swapped or faulted in (raise RLIMIT_MEMLOCK or LimitMEMLOCK=infinity)"
            )),
        }
    }
    out
}

/// Puts the calling thread under the default scheduler (SCHED_OTHER). A thread spawned by
/// a SCHED_FIFO thread inherits its policy; a helper thread that must never compete with
/// the real-time loop calls this first.
pub fn demote_to_default_scheduler() -> Result<(), String> {
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(0u8.try_into().map_err(|e| format!("{e:?}"))?),
        ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other),
    )
    .map_err(|e| format!("cannot return to SCHED_OTHER: {e:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_requested_nothing_changed() {
        assert_eq!(
            apply(&RealtimeSettings::default()),
            RealtimeOutcome::default()
        );
    }

    #[test]
    fn a_cpu_that_does_not_exist_is_a_warning_not_a_failure() {
        let out = apply(&RealtimeSettings {
            cpu: Some(4096),
            ..Default::default()
        });
        assert_eq!(out.pinned_cpu, None);
        assert!(
            out.warnings[0].contains("no such CPU"),
            "{:?}",
            out.warnings
        );
    }

    #[test]
    fn an_invalid_priority_is_a_warning() {
        let out = apply(&RealtimeSettings {
            fifo_priority: Some(200),
            ..Default::default()
        });
        assert_eq!(out.fifo_priority, None);
        assert_eq!(out.warnings.len(), 1);
    }
}
