//! The cyclictest baseline for the latency harness.
//!
//! skyloop's control loop runs at 1 kHz, and its jitter only means something next to what
//! the machine itself can do: `cyclictest` (Debian package `rt-tests`, installed by
//! `scripts/install-rt-tests.sh`) measures the wake-up latency of a plain SCHED_FIFO thread
//! sleeping on a 1 ms period, on the same CPU, in the same invocation as the harness. This
//! module builds the cyclictest command line, runs it, and parses its histogram output
//! (`-h`) into an [`hdrhistogram::Histogram`] so that the full latency distribution
//! (p50 / p99 / p99.9 / max) is available, not just cyclictest's min/avg/max summary.
//!
//! Format notes, checked against rt-tests 2.4 on Debian 12:
//! - with `-q -h N -t 1` cyclictest prints `# Histogram`, then one `<latency_us> <count>`
//!   line per microsecond bucket `0..N` (zero buckets included), then `# Total:`,
//!   `# Min Latencies:`, `# Avg Latencies:`, `# Max Latencies:`, `# Histogram Overflows:`
//!   and the overflow cycle numbers;
//! - `# Total:` counts only the samples inside the histogram range, *not* the overflows
//!   (a real run with `-h 40` printed `Total: 248`, `Overflows: 750`);
//! - it may print other `#` lines first (e.g. `# /dev/cpu_dma_latency set to 0us`);
//! - it refuses to start at all (exit status 1, "Unable to change scheduling policy!")
//!   when the user can neither get SCHED_FIFO nor has RLIMIT_RTPRIO, even without `-p`.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// The default measuring period, in microseconds: the control loop's 1 kHz.
pub const DEFAULT_INTERVAL_US: u64 = 1000;

/// The histogram range passed as `-h`, in microseconds (20 ms). Samples above it are
/// reported by cyclictest as "Histogram Overflows".
pub const HISTOGRAM_MAX_US: u64 = 20_000;

/// Directories searched for `cyclictest` after `PATH`.
pub const SEARCH_DIRS: &[&str] = &["/usr/bin", "/usr/sbin", "/usr/local/bin"];

/// Significant digits of the parsed histogram: 4 keeps every microsecond value below
/// 32768 exact, which covers the whole `-h` range.
const HISTOGRAM_SIGFIG: u8 = 4;

/// One cyclictest run: a single measuring thread, optionally pinned and at a SCHED_FIFO
/// priority, sleeping `interval_us` per cycle for `duration_s` seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CyclictestRun {
    /// CPU to pin the measuring thread to (`-a CPU`); `None` leaves it unpinned.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority of the measuring thread (`-p PRIO`); `None` omits `-p`.
    pub priority: Option<u8>,
    /// Duration in seconds (`-D <seconds>s`). cyclictest only takes whole seconds, so
    /// this is rounded up, with a minimum of one second.
    pub duration_s: f64,
    /// Period of the measuring thread in microseconds (`-i`); normally
    /// [`DEFAULT_INTERVAL_US`].
    pub interval_us: u64,
}

impl Default for CyclictestRun {
    /// Unpinned, no explicit priority, 10 s at [`DEFAULT_INTERVAL_US`].
    fn default() -> Self {
        Self {
            cpu: None,
            priority: None,
            duration_s: 10.0,
            interval_us: DEFAULT_INTERVAL_US,
        }
    }
}

/// The parsed outcome of a cyclictest run.
#[derive(Debug, Clone, PartialEq)]
pub struct CyclictestResult {
    /// Wake-up latency in microseconds, one count per sample, overflows included (recorded
    /// at `max_us`).
    pub histogram: Histogram<u64>,
    /// Samples above the histogram range ("Histogram Overflows").
    pub overflows: u64,
    /// Largest latency in microseconds (cyclictest's "Max Latencies").
    pub max_us: u64,
    /// Smallest latency in microseconds (cyclictest's "Min Latencies").
    pub min_us: u64,
    /// Mean latency in microseconds (cyclictest's "Avg Latencies", which it truncates to
    /// an integer; the histogram mean when that line is missing).
    pub avg_us: f64,
    /// Number of samples, in range plus overflows (equals `histogram.len()`).
    pub samples: u64,
}

/// Why a cyclictest baseline could not be obtained.
#[derive(Debug, thiserror::Error)]
pub enum CyclictestError {
    /// No `cyclictest` executable on `PATH` or in [`SEARCH_DIRS`].
    #[error(
        "cyclictest is not installed (not on PATH nor in /usr/bin, /usr/sbin, /usr/local/bin); \
         run scripts/install-rt-tests.sh to install Debian's rt-tests package"
    )]
    NotInstalled,
    /// cyclictest ran but exited unsuccessfully, typically because SCHED_FIFO / mlockall is
    /// not permitted for this user (run as root or raise RLIMIT_RTPRIO / RLIMIT_MEMLOCK).
    #[error("cyclictest refused to run: {stderr}")]
    Refused {
        /// cyclictest's standard error (or the exit status when it wrote nothing there).
        stderr: String,
    },
    /// cyclictest's output is not the expected histogram format, or is inconsistent.
    #[error("cannot parse cyclictest output: {reason}")]
    Parse {
        /// What was wrong, with the offending line where there is one.
        reason: String,
    },
    /// Spawning cyclictest or reading its output failed.
    #[error("I/O error running cyclictest: {0}")]
    Io(#[from] std::io::Error),
}

/// The cyclictest arguments (without the program name) for `run`:
/// `[-a CPU] -t 1 [-p PRIO] -i INTERVAL -D <secs>s -m -q -h 20000`.
pub fn command_line(run: &CyclictestRun) -> Vec<String> {
    let mut args = Vec::with_capacity(14);
    if let Some(cpu) = run.cpu {
        args.push("-a".to_owned());
        args.push(cpu.to_string());
    }
    args.push("-t".to_owned());
    args.push("1".to_owned());
    if let Some(priority) = run.priority {
        args.push("-p".to_owned());
        args.push(priority.to_string());
    }
    args.push("-i".to_owned());
    args.push(run.interval_us.to_string());
    args.push("-D".to_owned());
    args.push(format!("{}s", whole_seconds(run.duration_s)));
    args.push("-m".to_owned());
    args.push("-q".to_owned());
    args.push("-h".to_owned());
    args.push(HISTOGRAM_MAX_US.to_string());
    args
}

/// `duration_s` rounded up to whole seconds, at least 1 (NaN and negatives give 1).
fn whole_seconds(duration_s: f64) -> u64 {
    // `f64::max` ignores NaN; the cast saturates for huge values.
    duration_s.ceil().max(1.0) as u64
}

/// Locates the `cyclictest` executable: first on `PATH`, then in [`SEARCH_DIRS`].
pub fn find_cyclictest() -> Option<PathBuf> {
    let dirs: Vec<&Path> = SEARCH_DIRS.iter().map(Path::new).collect();
    find_in(std::env::var_os("PATH").as_deref(), &dirs)
}

/// `cyclictest` in the directories of `path_var` (a `PATH`-style list), then in `extra`.
fn find_in(path_var: Option<&OsStr>, extra: &[&Path]) -> Option<PathBuf> {
    let from_path = path_var
        .map(|p| std::env::split_paths(p).collect::<Vec<_>>())
        .unwrap_or_default();
    from_path
        .iter()
        .map(PathBuf::as_path)
        .chain(extra.iter().copied())
        .filter(|dir| !dir.as_os_str().is_empty())
        .map(|dir| dir.join("cyclictest"))
        .find(|candidate| is_executable(candidate))
}

fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(path)
        .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        .unwrap_or(false)
}

/// Runs cyclictest as described by `run` (blocking for its duration) and parses its
/// histogram output.
pub fn run(run: &CyclictestRun) -> Result<CyclictestResult, CyclictestError> {
    let program = find_cyclictest().ok_or(CyclictestError::NotInstalled)?;
    execute(&program, &command_line(run))
}

/// Runs `program args...`, capturing its output, and parses stdout on success.
fn execute(program: &Path, args: &[String]) -> Result<CyclictestResult, CyclictestError> {
    let output = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| match e.kind() {
            // Removed between `find_cyclictest` and the spawn.
            std::io::ErrorKind::NotFound => CyclictestError::NotInstalled,
            _ => CyclictestError::Io(e),
        })?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr).trim().to_owned();
        let stderr = if stderr.is_empty() {
            format!("(nothing on stderr; {})", output.status)
        } else {
            stderr
        };
        return Err(CyclictestError::Refused { stderr });
    }
    parse_output(&String::from_utf8_lossy(&output.stdout))
}

fn parse_error(reason: impl Into<String>) -> CyclictestError {
    CyclictestError::Parse {
        reason: reason.into(),
    }
}

/// The single number after a `# Key:` line (single-thread runs have one column).
fn summary_value(key: &str, value: &str, line_no: usize) -> Result<u64, CyclictestError> {
    let mut fields = value.split_whitespace();
    let (Some(first), None) = (fields.next(), fields.next()) else {
        return Err(parse_error(format!(
            "line {line_no}: `# {key}:` should hold exactly one value (one thread), got `{}`",
            value.trim()
        )));
    };
    first.parse().map_err(|_| {
        parse_error(format!(
            "line {line_no}: `# {key}:` value `{first}` is not a number"
        ))
    })
}

/// Parses cyclictest's `-h` histogram output (one thread) into a [`CyclictestResult`].
///
/// Histogram lines are `<latency_us> <count>`; each bucket is recorded at its latency.
/// Overflows are recorded at the reported maximum so that high quantiles stay honest.
/// `#` lines other than the summary keys and lines that do not start with a number (such
/// as a trailing `T: 0 (...)` status line) are ignored. The histogram must be non-empty,
/// and its in-range count must match `# Total:` when present (rt-tests counts only
/// in-range samples there; a total that also includes the overflows is accepted too).
pub fn parse_output(text: &str) -> Result<CyclictestResult, CyclictestError> {
    let mut buckets: Vec<(u64, u64)> = Vec::new();
    let mut total = None;
    let mut min = None;
    let mut avg = None;
    let mut max = None;
    let mut overflows = None;

    for (index, raw) in text.lines().enumerate() {
        let line_no = index + 1;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            let Some((key, value)) = comment.split_once(':') else {
                continue;
            };
            let key = key.trim();
            let slot = match key {
                "Total" => &mut total,
                "Min Latencies" => &mut min,
                "Avg Latencies" => &mut avg,
                "Max Latencies" => &mut max,
                "Histogram Overflows" => &mut overflows,
                _ => continue,
            };
            if slot.is_some() {
                return Err(parse_error(format!(
                    "line {line_no}: `# {key}:` appears twice (more than one run in the text?)"
                )));
            }
            *slot = Some(summary_value(key, value, line_no)?);
            continue;
        }
        let mut fields = line.split_whitespace();
        let Some(first) = fields.next() else {
            continue;
        };
        if !first.bytes().all(|b| b.is_ascii_digit()) {
            // e.g. the `T: 0 (1234) P:80 I:1000 C: ...` status line.
            continue;
        }
        let (Some(count), None) = (fields.next(), fields.next()) else {
            return Err(parse_error(format!(
                "line {line_no}: histogram line `{line}` should be `<latency_us> <count>` \
                 (one thread)"
            )));
        };
        let latency: u64 = first.parse().map_err(|_| {
            parse_error(format!("line {line_no}: latency `{first}` is out of range"))
        })?;
        let count: u64 = count.parse().map_err(|_| {
            parse_error(format!(
                "line {line_no}: count `{count}` in `{line}` is not a number"
            ))
        })?;
        if let Some(&(previous, _)) = buckets.last() {
            if latency <= previous {
                return Err(parse_error(format!(
                    "line {line_no}: latency bucket {latency} follows {previous}; buckets must \
                     increase (more than one histogram in the text?)"
                )));
            }
        }
        buckets.push((latency, count));
    }

    let Some(&(last_bucket, _)) = buckets.last() else {
        return Err(parse_error(
            "no histogram lines (`<latency_us> <count>`) found; was cyclictest run with -h?",
        ));
    };

    let mut histogram = Histogram::<u64>::new(HISTOGRAM_SIGFIG)
        .map_err(|e| parse_error(format!("cannot create histogram: {e}")))?;
    let mut in_range: u64 = 0;
    for &(latency, count) in buckets.iter().filter(|&&(_, count)| count > 0) {
        histogram
            .record_n(latency, count)
            .map_err(|e| parse_error(format!("cannot record bucket {latency}: {e:?}")))?;
        in_range = in_range
            .checked_add(count)
            .ok_or_else(|| parse_error("histogram counts overflow u64"))?;
    }

    let overflows = overflows.unwrap_or(0);
    let samples = in_range
        .checked_add(overflows)
        .ok_or_else(|| parse_error("histogram counts overflow u64"))?;
    if let Some(total) = total {
        if total != in_range && total != samples {
            return Err(parse_error(format!(
                "histogram buckets hold {in_range} samples (plus {overflows} overflows) but \
                 `# Total:` says {total}"
            )));
        }
    }
    if samples == 0 {
        return Err(parse_error("the histogram holds no samples"));
    }

    if overflows > 0 {
        let Some(max) = max else {
            return Err(parse_error(format!(
                "{overflows} histogram overflows but no `# Max Latencies:` line to place them at"
            )));
        };
        if max <= last_bucket {
            return Err(parse_error(format!(
                "{overflows} histogram overflows but `# Max Latencies:` {max} is within the \
                 histogram range (last bucket {last_bucket})"
            )));
        }
        histogram
            .record_n(max, overflows)
            .map_err(|e| parse_error(format!("cannot record overflows at {max}: {e:?}")))?;
    }

    let min_us = match min {
        Some(min) if in_range > 0 && min > histogram.min() => {
            return Err(parse_error(format!(
                "`# Min Latencies:` {min} is above the lowest histogram bucket {}",
                histogram.min()
            )));
        }
        Some(min) => min,
        None => histogram.min(),
    };
    let max_us = match max {
        Some(max) if max < histogram.max() => {
            return Err(parse_error(format!(
                "`# Max Latencies:` {max} is below the highest histogram bucket {}",
                histogram.max()
            )));
        }
        Some(max) => max,
        None => histogram.max(),
    };
    let avg_us = avg.map_or_else(|| histogram.mean(), |avg| avg as f64);

    Ok(CyclictestResult {
        histogram,
        overflows,
        max_us,
        min_us,
        avg_us,
        samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-written `-h 20` output: 10 000 samples, 3 of them overflows at 1534 us, plus the
    /// trailing status line cyclictest prints without `-q`.
    const SAMPLE: &str = "\
# /dev/cpu_dma_latency set to 0us
policy: fifo: loadavg: 0.12 0.08 0.02 1/123 4242
# Histogram
000000 000000
000001 000000
000002 000000
000003 000005
000004 000120
000005 002875
000006 004000
000007 002000
000008 000800
000009 000150
000010 000030
000011 000000
000012 000000
000013 000000
000014 000000
000015 000012
000016 000000
000017 000000
000018 000005
000019 000000
# Total: 000009997
# Min Latencies: 00003
# Avg Latencies: 00006
# Max Latencies: 01534
# Histogram Overflows: 00003
# Histogram Overflow at cycle number:
# Thread 0: 01234 05678 09001

T: 0 ( 4242) P:80 I:1000 C:  10000 Min:      3 Act:    5 Avg:    6 Max:    1534
";

    /// Real rt-tests 2.4 output of `cyclictest -a 1 -t 1 -p 80 -i 1000 -D 2s -m -q -h 20000`
    /// on this project's Debian 12 VM, trimmed: most all-zero buckets are left out.
    const REAL_2S: &str = "\
# /dev/cpu_dma_latency set to 0us
# Histogram
000000 000000
000001 000000
000002 000000
000015 000000
000016 000001
000017 000001
000018 000001
000019 000002
000020 000010
000021 000012
000022 000010
000023 000014
000024 000014
000025 000020
000026 000024
000027 000027
000028 000039
000029 000037
000030 000044
000031 000043
000032 000040
000033 000049
000034 000044
000035 000061
000036 000056
000037 000060
000038 000049
000039 000068
000040 000043
000041 000057
000042 000063
000043 000059
000044 000036
000045 000048
000046 000048
000047 000033
000048 000056
000049 000042
000050 000041
000051 000048
000052 000035
000053 000043
000054 000053
000055 000050
000056 000051
000057 000056
000058 000062
000059 000050
000060 000069
000061 000067
000062 000038
000063 000033
000064 000019
000065 000025
000066 000012
000067 000006
000068 000003
000069 000003
000070 000001
000071 000001
000072 000001
000073 000002
000075 000001
000077 000001
000078 000001
000079 000001
000081 000001
000082 000001
000086 000001
000100 000001
000148 000001
000150 000001
000183 000001
000214 000001
000304 000001
000332 000001
005899 000001
019998 000000
019999 000000
# Total: 000001995
# Min Latencies: 00016
# Avg Latencies: 00048
# Max Latencies: 05899
# Histogram Overflows: 00000
# Histogram Overflow at cycle number:
# Thread 0:

";

    /// Real rt-tests 2.4 output of the same command with `-D 1s -h 40`, so that most
    /// samples overflow; shows that `# Total:` excludes the overflows. Zero buckets 0..19
    /// trimmed.
    const REAL_OVERFLOWS: &str = "\
# /dev/cpu_dma_latency set to 0us
# Histogram
000019 000000
000020 000003
000021 000001
000022 000005
000023 000011
000024 000004
000025 000004
000026 000007
000027 000004
000028 000009
000029 000008
000030 000015
000031 000016
000032 000016
000033 000024
000034 000023
000035 000021
000036 000016
000037 000027
000038 000016
000039 000018
# Total: 000000248
# Min Latencies: 00020
# Avg Latencies: 00051
# Max Latencies: 02833
# Histogram Overflows: 00750
# Histogram Overflow at cycle number:
# Thread 0: 00000 00001 00002 00003 00004 00007 00008 00009 00011 00012 00013 00015 00018 00020 00021 00022 00023 00024 00025 00026 00027 00028 00029 00031 00032 00033 00034 00035 00036 00037 00038 00039 00041 00042 00043 00044 00045 00047 00057 00058 # 00710 others

";

    fn parse_reason(text: &str) -> String {
        match parse_output(text) {
            Err(CyclictestError::Parse { reason }) => reason,
            other => panic!("expected a Parse error, got {other:?}"),
        }
    }

    fn args(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| (*s).to_owned()).collect()
    }

    #[test]
    fn parses_hand_written_sample_with_overflows_and_status_line() {
        let r = parse_output(SAMPLE).expect("sample parses");
        assert_eq!(r.samples, 10_000);
        assert_eq!(r.histogram.len(), 10_000);
        assert_eq!(r.overflows, 3);
        assert_eq!(r.min_us, 3);
        assert_eq!(r.max_us, 1534);
        assert_eq!(r.avg_us, 6.0);
        assert_eq!(r.histogram.count_at(5), 2875);
        assert_eq!(r.histogram.count_at(15), 12);
        assert_eq!(r.histogram.count_at(1534), 3);
        assert_eq!(r.histogram.min(), 3);
        assert_eq!(r.histogram.max(), 1534);
    }

    #[test]
    fn percentiles_of_sample_match_known_buckets() {
        let h = parse_output(SAMPLE).unwrap().histogram;
        // Cumulative counts: 3->5, 4->125, 5->3000, 6->7000, 7->9000, 8->9800, 9->9950,
        // 10->9980, 15->9992, 18->9997, 1534->10000.
        assert_eq!(h.value_at_quantile(0.0), 3);
        assert_eq!(h.value_at_quantile(0.25), 5);
        assert_eq!(h.value_at_quantile(0.5), 6);
        assert_eq!(h.value_at_quantile(0.9), 7);
        assert_eq!(h.value_at_quantile(0.99), 9);
        assert_eq!(h.value_at_quantile(0.999), 15);
        // The overflows, 3 samples in 10 000, own the top 0.03 %.
        assert_eq!(h.value_at_quantile(0.9996), 18);
        assert_eq!(h.value_at_quantile(0.9999), 1534);
        assert_eq!(h.value_at_quantile(1.0), 1534);
        let exact_mean = 65_792.0 / 10_000.0;
        assert!((h.mean() - exact_mean).abs() < 1e-9, "mean {}", h.mean());
    }

    #[test]
    fn parses_real_rt_tests_output() {
        let r = parse_output(REAL_2S).expect("real output parses");
        assert_eq!(r.samples, 1995);
        assert_eq!(r.overflows, 0);
        assert_eq!(r.min_us, 16);
        assert_eq!(r.max_us, 5899);
        assert_eq!(r.avg_us, 48.0);
        assert_eq!(r.histogram.value_at_quantile(0.5), 45);
        assert_eq!(r.histogram.value_at_quantile(0.9), 61);
        assert_eq!(r.histogram.value_at_quantile(0.99), 70);
        assert_eq!(r.histogram.value_at_quantile(0.999), 332);
        assert_eq!(r.histogram.max(), 5899);
        // cyclictest truncates its average; the histogram has the exact one.
        assert!((r.histogram.mean() - 97_015.0 / 1995.0).abs() < 1e-9);
    }

    #[test]
    fn real_overflows_are_recorded_at_max_and_total_excludes_them() {
        let r = parse_output(REAL_OVERFLOWS).expect("real overflow output parses");
        assert_eq!(r.overflows, 750);
        assert_eq!(r.samples, 248 + 750);
        assert_eq!(r.histogram.len(), 998);
        assert_eq!(r.histogram.count_at(2833), 750);
        assert_eq!(r.min_us, 20);
        assert_eq!(r.max_us, 2833);
        assert_eq!(r.avg_us, 51.0);
        // 0.2 * 998 -> the 200th sample; 187 samples are at or below 36 us.
        assert_eq!(r.histogram.value_at_quantile(0.2), 37);
        assert_eq!(r.histogram.value_at_quantile(0.5), 2833);
    }

    #[test]
    fn total_including_overflows_is_accepted() {
        let text = SAMPLE.replace("# Total: 000009997", "# Total: 000010000");
        assert_eq!(parse_output(&text).unwrap().samples, 10_000);
    }

    #[test]
    fn overflows_never_dropped_without_total_or_status_line() {
        let text = "# Histogram\n0 0\n1 4\n2 6\n# Max Latencies: 20500\n# Histogram Overflows: 2\n";
        let r = parse_output(text).unwrap();
        assert_eq!(r.samples, 12);
        assert_eq!(r.overflows, 2);
        assert_eq!(r.max_us, 20_500);
        assert_eq!(r.histogram.max(), 20_500);
        assert_eq!(r.histogram.count_at(20_500), 2);
        assert_eq!(r.histogram.value_at_quantile(0.9), 20_500);
        // No Avg line: the histogram mean (overflows at max included).
        assert!((r.avg_us - (4.0 + 12.0 + 41_000.0) / 12.0).abs() < 1e-9);
        assert_eq!(r.min_us, 1);
    }

    #[test]
    fn overflows_without_a_max_are_rejected() {
        let text = "# Histogram\n0 0\n1 4\n# Histogram Overflows: 2\n";
        assert!(parse_reason(text).contains("Max Latencies"));
    }

    #[test]
    fn overflows_with_max_inside_the_range_are_rejected() {
        let text = SAMPLE.replace("# Max Latencies: 01534", "# Max Latencies: 00018");
        assert!(parse_reason(&text).contains("within the histogram range"));
    }

    #[test]
    fn tolerates_extra_whitespace_and_other_comment_lines() {
        let text = "  # Histogram  \n\t000003   000002  \r\n\n 4\t1\n#   Total :  3 \n# Some other note: x y\n";
        let r = parse_output(text).unwrap();
        assert_eq!(r.samples, 3);
        assert_eq!(r.min_us, 3);
        assert_eq!(r.max_us, 4);
    }

    #[test]
    fn rejects_text_without_histogram_lines() {
        assert!(parse_reason("").contains("no histogram lines"));
        let summary_only = "T: 0 ( 4242) P:80 I:1000 C:  10000 Min: 3 Act: 5 Avg: 6 Max: 1534\n\
                            # Min Latencies: 00003\n# Max Latencies: 01534\n";
        assert!(parse_reason(summary_only).contains("no histogram lines"));
        assert!(parse_reason("Unable to change scheduling policy!\n").contains("no histogram"));
    }

    #[test]
    fn rejects_total_mismatch() {
        let text = SAMPLE.replace("# Total: 000009997", "# Total: 000009000");
        assert!(parse_reason(&text).contains("`# Total:` says 9000"));
    }

    #[test]
    fn rejects_malformed_histogram_lines() {
        assert!(parse_reason("# Histogram\n000001 abc\n").contains("not a number"));
        assert!(parse_reason("# Histogram\n000001\n").contains("<latency_us> <count>"));
        // Two threads' columns: not the single-thread format this module asks for.
        assert!(parse_reason("# Histogram\n000001 000002 000003\n").contains("one thread"));
        assert!(parse_reason("# Histogram\n1 1\n# Total: 1 1\n").contains("one value"));
        assert!(parse_reason("# Histogram\n1 1\n# Max Latencies: x\n").contains("not a number"));
        // Two runs concatenated.
        assert!(parse_reason("1 1\n2 1\n1 1\n").contains("must increase"));
        let twice = format!("{SAMPLE}{SAMPLE}");
        assert!(parse_reason(&twice).contains("must increase"));
        assert!(parse_reason("1 1\n# Total: 1\n# Total: 1\n").contains("appears twice"));
    }

    #[test]
    fn rejects_empty_histogram_and_inconsistent_summary() {
        assert!(parse_reason("# Histogram\n0 0\n1 0\n# Total: 0\n").contains("no samples"));
        assert!(parse_reason("1 1\n5 1\n# Min Latencies: 2\n").contains("Min Latencies"));
        assert!(parse_reason("1 1\n5 1\n# Max Latencies: 4\n").contains("Max Latencies"));
    }

    #[test]
    fn command_line_pinned_with_priority() {
        let run = CyclictestRun {
            cpu: Some(1),
            priority: Some(80),
            duration_s: 60.0,
            interval_us: 1000,
        };
        assert_eq!(
            command_line(&run),
            args(&[
                "-a", "1", "-t", "1", "-p", "80", "-i", "1000", "-D", "60s", "-m", "-q", "-h",
                "20000"
            ])
        );
    }

    #[test]
    fn command_line_without_cpu_or_priority() {
        let run = CyclictestRun {
            duration_s: 2.0,
            interval_us: 500,
            ..CyclictestRun::default()
        };
        assert_eq!(
            command_line(&run),
            args(&["-t", "1", "-i", "500", "-D", "2s", "-m", "-q", "-h", "20000"])
        );
        let default = CyclictestRun::default();
        assert_eq!(default.interval_us, DEFAULT_INTERVAL_US);
        assert!(command_line(&default).contains(&"1000".to_owned()));
    }

    #[test]
    fn command_line_cpu_zero_and_whole_second_duration() {
        let run = CyclictestRun {
            cpu: Some(0),
            priority: None,
            duration_s: 1.2,
            interval_us: 1000,
        };
        assert_eq!(
            command_line(&run),
            args(&["-a", "0", "-t", "1", "-i", "1000", "-D", "2s", "-m", "-q", "-h", "20000"])
        );
        assert_eq!(whole_seconds(0.0), 1);
        assert_eq!(whole_seconds(-3.0), 1);
        assert_eq!(whole_seconds(f64::NAN), 1);
        assert_eq!(whole_seconds(3.0), 3);
    }

    #[test]
    fn find_in_searches_path_then_extra_dirs_and_needs_exec_bit() {
        use std::os::unix::fs::PermissionsExt;
        let root =
            std::env::temp_dir().join(format!("skyloop-cyclictest-find-{}", std::process::id()));
        let (on_path, extra, not_exec) = (root.join("a"), root.join("b"), root.join("c"));
        for dir in [&on_path, &extra, &not_exec] {
            std::fs::create_dir_all(dir).unwrap();
        }
        let install = |dir: &Path, mode: u32| {
            let file = dir.join("cyclictest");
            std::fs::write(&file, "#!/bin/sh\n").unwrap();
            std::fs::set_permissions(&file, std::fs::Permissions::from_mode(mode)).unwrap();
            file
        };
        install(&not_exec, 0o644);
        let in_extra = install(&extra, 0o755);
        let path_var = std::env::join_paths([&not_exec]).unwrap();
        assert_eq!(find_in(Some(&path_var), &[extra.as_path()]), Some(in_extra));
        assert_eq!(find_in(Some(&path_var), &[]), None);
        assert_eq!(find_in(None, &[]), None);
        let in_path = install(&on_path, 0o755);
        let path_var = std::env::join_paths([&not_exec, &on_path]).unwrap();
        assert_eq!(find_in(Some(&path_var), &[extra.as_path()]), Some(in_path));
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn execute_reports_refusal_with_stderr() {
        // A stand-in for cyclictest as a non-root user (rt-tests 2.4's actual message).
        let script = "echo 'Unable to change scheduling policy!' >&2; \
                      echo 'Probably missing capabilities, either run as root or increase \
                      RLIMIT_RTPRIO limits.' >&2; exit 1";
        let err = execute(Path::new("/bin/sh"), &args(&["-c", script])).unwrap_err();
        match &err {
            CyclictestError::Refused { stderr } => {
                assert!(stderr.starts_with("Unable to change scheduling policy!"));
                assert!(stderr.contains("RLIMIT_RTPRIO"));
            }
            other => panic!("expected Refused, got {other:?}"),
        }
        assert!(err
            .to_string()
            .contains("Unable to change scheduling policy!"));

        let silent = execute(Path::new("/bin/sh"), &args(&["-c", "exit 3"])).unwrap_err();
        match silent {
            CyclictestError::Refused { stderr } => assert!(stderr.contains('3'), "{stderr}"),
            other => panic!("expected Refused, got {other:?}"),
        }
    }

    #[test]
    fn execute_parses_stdout_of_a_successful_run() {
        let script = "printf '# Histogram\\n000003 000002\\n000004 000001\\n# Total: 000000003\\n'";
        let r = execute(Path::new("/bin/sh"), &args(&["-c", script])).unwrap();
        assert_eq!(r.samples, 3);
        let garbage = execute(Path::new("/bin/sh"), &args(&["-c", "echo hello"])).unwrap_err();
        assert!(matches!(garbage, CyclictestError::Parse { .. }));
    }

    #[test]
    fn execute_of_missing_program_is_not_installed() {
        let missing = Path::new("/nonexistent/skyloop/cyclictest");
        let err = execute(missing, &[]).unwrap_err();
        assert!(matches!(err, CyclictestError::NotInstalled), "{err:?}");
    }

    #[test]
    fn run_without_cyclictest_is_not_installed() {
        if let Some(path) = find_cyclictest() {
            println!(
                "note: cyclictest is installed at {}; not running it in a unit test",
                path.display()
            );
            return;
        }
        let err = run(&CyclictestRun::default()).unwrap_err();
        assert!(matches!(err, CyclictestError::NotInstalled), "{err:?}");
    }

    #[test]
    fn not_installed_message_points_at_the_installer() {
        let message = CyclictestError::NotInstalled.to_string();
        assert!(message.contains("scripts/install-rt-tests.sh"), "{message}");
    }
}
