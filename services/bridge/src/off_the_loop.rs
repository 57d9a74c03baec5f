//! Keeping a tool beside the loop out of its way: the default scheduler at the lowest
//! priority (SCHED_OTHER, nice 19) and every CPU but the plant's. Done first thing on the
//! main thread, so that every thread made later — the tool's own and a library's (zenoh's
//! runtime) — inherits both.

use std::io::Write;

/// Puts the calling thread (and so the threads it starts) under SCHED_OTHER at nice 19,
/// off `plant_cpu` when another CPU is allowed. Failures are warnings, on `diagnostics`:
/// the tool still works, only less politely.
pub fn keep_off(plant_cpu: Option<usize>, diagnostics: &mut dyn Write) {
    if let Err(e) = skyloop_runtime::realtime::demote_to_default_scheduler() {
        warn(diagnostics, format_args!("{e}"));
    }
    let Some(cpu) = plant_cpu else {
        return;
    };
    use nix::sched::{sched_getaffinity, sched_setaffinity, CpuSet};
    use nix::unistd::Pid;
    let Ok(mut set) = sched_getaffinity(Pid::from_raw(0)) else {
        return;
    };
    let others = (0..CpuSet::count()).any(|c| c != cpu && set.is_set(c).unwrap_or(false));
    if !others || !set.is_set(cpu).unwrap_or(false) {
        return;
    }
    if set.unset(cpu).is_ok() {
        if let Err(e) = sched_setaffinity(Pid::from_raw(0), &set) {
            warn(
                diagnostics,
                format_args!("cannot keep off the plant's CPU {cpu}: {e}"),
            );
        }
    }
}

/// `skyloop: warning: …` on `diagnostics` (a failure to write it is ignored).
fn warn(diagnostics: &mut dyn Write, what: std::fmt::Arguments<'_>) {
    let _ = writeln!(diagnostics, "skyloop: warning: {what}");
    let _ = diagnostics.flush();
}
