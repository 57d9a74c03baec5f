//! The process's resident memory and CPU time, read by the stats thread from `/proc` and
//! the process CPU clock (never by a loop thread: these are system calls and file reads).

use nix::time::{clock_gettime, ClockId};
use skyloop_shared_types::messages::ProcessStats;

/// RSS, process CPU time and the CPU time of thread `loop_tid` (0 where unknown).
pub fn process_stats(loop_tid: i32) -> ProcessStats {
    ProcessStats {
        rss_bytes: rss_bytes().unwrap_or(0),
        cpu_ns: clock_gettime(ClockId::CLOCK_PROCESS_CPUTIME_ID)
            .map(|t| t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64)
            .unwrap_or(0),
        loop_cpu_ns: thread_cpu_ns(loop_tid).unwrap_or(0),
    }
}

/// Resident set size from `/proc/self/statm` (its second field, in pages).
fn rss_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * page_size())
}

fn page_size() -> u64 {
    nix::unistd::sysconf(nix::unistd::SysconfVar::PAGE_SIZE)
        .ok()
        .flatten()
        .map_or(4096, |v| v as u64)
}

/// User + system time of thread `tid` of this process from `/proc/self/task/TID/stat`
/// (fields 14 and 15, in clock ticks).
fn thread_cpu_ns(tid: i32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/self/task/{tid}/stat")).ok()?;
    parse_stat_cpu_ticks(&stat).map(|ticks| ticks * 1_000_000_000 / clock_ticks_per_s())
}

fn clock_ticks_per_s() -> u64 {
    nix::unistd::sysconf(nix::unistd::SysconfVar::CLK_TCK)
        .ok()
        .flatten()
        .map_or(100, |v| v.max(1) as u64)
}

/// utime + stime of a `stat` line. The command name (field 2) is in parentheses and may
/// hold spaces and parentheses itself, so the fields are counted after its last `)`.
fn parse_stat_cpu_ticks(stat: &str) -> Option<u64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut fields = rest.split_whitespace();
    // After the name: state (3), ppid (4), … utime is field 14, stime 15.
    let utime: u64 = fields.nth(11)?.parse().ok()?;
    let stime: u64 = fields.next()?.parse().ok()?;
    Some(utime + stime)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_ticks_are_read_after_a_name_with_spaces_and_parentheses() {
        let line = "4242 (skyloop (x) y) S 1 2 3 4 5 6 7 8 9 10 17 25 0 0 20 0 1 0";
        assert_eq!(parse_stat_cpu_ticks(line), Some(42));
        assert_eq!(parse_stat_cpu_ticks("garbage"), None);
    }

    #[test]
    fn this_process_has_memory_and_a_cpu_time_that_grows() {
        let tid = nix::unistd::gettid().as_raw();
        let before = process_stats(tid);
        let mut x = 0u64;
        for i in 0..20_000_000u64 {
            x = x.wrapping_mul(31).wrapping_add(i);
        }
        std::hint::black_box(x);
        let after = process_stats(tid);
        assert!(before.rss_bytes > 0);
        assert!(after.cpu_ns > before.cpu_ns, "{before:?} {after:?}");
        assert!(after.loop_cpu_ns >= before.loop_cpu_ns);
    }
}
