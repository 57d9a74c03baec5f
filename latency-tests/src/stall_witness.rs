//! The stall witness: cyclictest running *beside* the loop, so that each missed command
//! can be set against what the machine did at that moment.
//!
//! The baseline in [`crate::cyclictest`] runs before the loop and gives the machine's
//! wake-up distribution; it cannot say whether a particular miss happened during a VM
//! stall. The witness is a second cyclictest, started before the loop and stopped (SIGINT)
//! after it, with one measuring thread on each CPU the loop uses, one priority below the
//! loop's (so it never delays the loop's threads; under SCHED_OTHER it shares the CPU
//! fairly), and `--spike`: every wake-up later than [`DEFAULT_TRIGGER_US`] is printed with
//! its CLOCK_MONOTONIC time stamp — the same clock as the loop's step stamps.
//!
//! A witness sample that woke `L` µs late at time `TS` says its CPU could not run a thread
//! of its priority during `[TS − L, TS]` (a lower bound of the stall: a sample scheduled
//! in the middle of a stall sees only its rest). A miss of tick k (Command{k} not applied
//! at t_{k+1}) is **explained** when such a blocked interval of any witnessed CPU overlaps
//! the tick's period `[t_k, t_{k+1}]`; the others are the loop's own. [`attribute`] does
//! that; it also counts the witness samples later than the loop's slack (period − end-to-end
//! p50), the coarser figure the issue asked for at least.
//!
//! `--default-system` keeps cyclictest from writing `/dev/cpu_dma_latency`, which would
//! change how the loop's own idle CPUs wake up while it runs.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Child, Command, Stdio};

use serde::Serialize;

use crate::cyclictest::{find_cyclictest, CyclictestError};

/// Wake-ups later than this are recorded by the witness (µs). Far above a quiet wake-up
/// here (median ≈ 15–80 µs, SCHED_OTHER beside an EKF step ≈ 100 µs) and below the loop's
/// slack (≈ 700 µs at an end-to-end p50 of ≈ 300 µs), so that a stall that can make the
/// loop miss is never below it.
pub const DEFAULT_TRIGGER_US: u64 = 250;

/// The witness's longest run (s) when it is not stopped: the loop's duration plus this
/// margin, so that a harness that dies never leaves cyclictest running for long.
const SAFETY_MARGIN_S: f64 = 120.0;

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct WitnessRun {
    /// CPUs to watch, one measuring thread each (deduplicated and sorted by [`Self::new`]).
    pub cpus: Vec<usize>,
    /// SCHED_FIFO priority of the measuring threads; `None` runs them SCHED_OTHER.
    pub priority: Option<u8>,
    /// The loop's duration (s); the witness stops itself after it plus a safety margin.
    pub duration_s: f64,
    /// Period of the measuring threads (µs).
    pub interval_us: u64,
    /// Record every wake-up later than this (µs).
    pub trigger_us: u64,
}

impl WitnessRun {
    /// A witness of `cpus` one priority below `loop_fifo` (SCHED_OTHER when the loop is not
    /// SCHED_FIFO or is at priority 1), at the loop's 1 ms period.
    pub fn new(cpus: &[usize], loop_fifo: Option<u8>, duration_s: f64, trigger_us: u64) -> Self {
        let cpus: BTreeSet<usize> = cpus.iter().copied().collect();
        Self {
            cpus: cpus.into_iter().collect(),
            priority: loop_fifo.and_then(|p| p.checked_sub(1)).filter(|&p| p >= 1),
            duration_s,
            interval_us: 1000,
            trigger_us,
        }
    }

    /// Samples the witness may record at most: every sample of every thread, capped.
    fn spike_nodes(&self) -> u64 {
        let samples = (self.duration_s.max(0.0) + SAFETY_MARGIN_S) * 1e6
            / self.interval_us.max(1) as f64
            * self.cpus.len().max(1) as f64;
        (samples as u64).clamp(1024, 4_000_000)
    }
}

/// cyclictest's arguments for `run`: `-t N -a CPUS -d 0 -i INTERVAL -D SECONDS -m -q
/// --default-system (-p PRIO | --policy=other) --spike=TRIGGER --spike-nodes=N`.
pub fn command_line(run: &WitnessRun) -> Vec<String> {
    let cpus: Vec<String> = run.cpus.iter().map(usize::to_string).collect();
    let mut args = vec![
        "-t".to_owned(),
        run.cpus.len().max(1).to_string(),
        "-a".to_owned(),
        cpus.join(","),
        // Every thread at the same period (cyclictest's default spreads them by 500 µs).
        "-d".to_owned(),
        "0".to_owned(),
        "-i".to_owned(),
        run.interval_us.to_string(),
        "-D".to_owned(),
        format!(
            "{}s",
            (run.duration_s.max(0.0) + SAFETY_MARGIN_S).ceil() as u64
        ),
        "-m".to_owned(),
        "-q".to_owned(),
        "--default-system".to_owned(),
    ];
    match run.priority {
        Some(p) => {
            args.push("-p".to_owned());
            args.push(p.to_string());
        }
        None => args.push("--policy=other".to_owned()),
    }
    args.push(format!("--spike={}", run.trigger_us));
    args.push(format!("--spike-nodes={}", run.spike_nodes()));
    args
}

/// A running witness.
#[derive(Debug)]
pub struct Witness {
    /// `None` once [`Witness::finish`] has taken it.
    child: Option<Child>,
    run: WitnessRun,
}

impl Drop for Witness {
    /// A witness dropped unfinished (the harness's run failed) is stopped, not left
    /// running for its safety limit.
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Witness {
    /// Starts cyclictest as described by `run` (it runs until [`Witness::finish`]).
    pub fn start(run: WitnessRun) -> Result<Self, CyclictestError> {
        let program = find_cyclictest().ok_or(CyclictestError::NotInstalled)?;
        Self::start_program(&program, run)
    }

    fn start_program(program: &Path, run: WitnessRun) -> Result<Self, CyclictestError> {
        let child = Command::new(program)
            .args(command_line(&run))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::NotFound => CyclictestError::NotInstalled,
                _ => CyclictestError::Io(e),
            })?;
        Ok(Self {
            child: Some(child),
            run,
        })
    }

    /// Stops the witness (SIGINT: cyclictest then prints its summary and spikes) and
    /// parses what it saw.
    pub fn finish(mut self) -> Result<WitnessResult, CyclictestError> {
        use nix::sys::signal::{kill, Signal};
        use nix::unistd::Pid;
        let child = self.child.take().expect("a witness is finished once");
        let pid = Pid::from_raw(child.id() as i32);
        // It may have ended by itself (refused to start, or its safety limit).
        let _ = kill(pid, Signal::SIGINT);
        let output = child.wait_with_output()?;
        let stdout = String::from_utf8_lossy(&output.stdout);
        // Killed by our SIGINT before it installed its handler, or refused to start.
        if !output.status.success() && !stdout.contains("spikes = ") {
            let stderr = String::from_utf8_lossy(&output.stderr).trim().to_owned();
            return Err(CyclictestError::Refused {
                stderr: if stderr.is_empty() {
                    format!("(nothing on stderr; {})", output.status)
                } else {
                    stderr
                },
            });
        }
        parse_output(&stdout, &self.run)
    }
}

/// One late wake-up of a witness thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Spike {
    /// The CPU of the thread that saw it.
    pub cpu: usize,
    /// How late it woke (µs).
    pub latency_us: u64,
    /// When it woke, CLOCK_MONOTONIC (µs).
    pub wake_us: u64,
}

impl Spike {
    /// The interval its CPU was blocked for a thread of the witness's priority, ns.
    pub fn blocked_ns(&self) -> (u64, u64) {
        let end = self.wake_us.saturating_mul(1000);
        (
            end.saturating_sub(self.latency_us.saturating_mul(1000)),
            end,
        )
    }
}

/// What the witness saw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WitnessResult {
    /// The CPUs watched.
    pub cpus: Vec<usize>,
    /// Its threads' priority (`None`: SCHED_OTHER).
    pub priority: Option<u8>,
    /// The trigger (µs).
    pub trigger_us: u64,
    /// Samples taken, per watched CPU (cyclictest's `C:`).
    pub samples: Vec<u64>,
    /// Largest latency per watched CPU (µs, cyclictest's `Max:`).
    pub max_us: Vec<u64>,
    /// Every wake-up later than the trigger that cyclictest kept, in time order.
    pub spikes: Vec<Spike>,
    /// Wake-ups later than the trigger cyclictest counted (more than `spikes` holds when
    /// its list was full).
    pub spikes_counted: u64,
}

fn parse_error(reason: String) -> CyclictestError {
    CyclictestError::Parse { reason }
}

/// Parses the witness's output: `T: N Spike: L: TS: T` lines, `spikes = N`, and the
/// per-thread `T: N ( pid) P:.. I:.. C: count Min: .. Act: .. Avg: .. Max: max` lines.
pub fn parse_output(text: &str, run: &WitnessRun) -> Result<WitnessResult, CyclictestError> {
    let threads = run.cpus.len();
    let mut samples = vec![0; threads];
    let mut max_us = vec![0; threads];
    let mut seen_threads = vec![false; threads];
    let mut spikes = Vec::new();
    let mut spikes_counted = None;
    let thread_cpu = |t: usize, line_no: usize| {
        run.cpus.get(t).copied().ok_or_else(|| {
            parse_error(format!(
                "line {line_no}: thread {t}, but the witness ran {threads} thread(s)"
            ))
        })
    };
    for (index, raw) in text.lines().enumerate() {
        let line_no = index + 1;
        let line = raw.trim();
        if let Some(n) = line.strip_prefix("spikes =") {
            spikes_counted = Some(
                n.trim()
                    .parse::<u64>()
                    .map_err(|_| parse_error(format!("line {line_no}: `{line}`: not a count")))?,
            );
            continue;
        }
        let Some(rest) = line.strip_prefix("T:") else {
            continue;
        };
        let numbers = numbers_of(rest);
        if rest.contains("Spike:") {
            let [thread, latency_us, wake_us] = numbers[..] else {
                return Err(parse_error(format!(
                    "line {line_no}: `{line}` should be `T: N Spike: LATENCY: TS: TIME`"
                )));
            };
            spikes.push(Spike {
                cpu: thread_cpu(thread as usize, line_no)?,
                latency_us,
                wake_us,
            });
        } else if rest.contains("C:") && rest.contains("Max:") {
            // T, pid, P, I, C, Min, Act, Avg, Max.
            let [thread, _pid, _prio, _interval, count, _min, _act, _avg, max] = numbers[..] else {
                return Err(parse_error(format!(
                    "line {line_no}: `{line}` is not cyclictest's thread summary"
                )));
            };
            let t = thread as usize;
            thread_cpu(t, line_no)?;
            samples[t] = count;
            max_us[t] = max;
            seen_threads[t] = true;
        }
    }
    let Some(spikes_counted) = spikes_counted else {
        return Err(parse_error(
            "no `spikes = N` line: cyclictest did not run with --spike, or was killed before \
             it reported"
                .to_owned(),
        ));
    };
    if let Some(t) = seen_threads.iter().position(|seen| !seen) {
        return Err(parse_error(format!(
            "no summary line of thread {t} (CPU {})",
            run.cpus[t]
        )));
    }
    if (spikes.len() as u64) > spikes_counted {
        return Err(parse_error(format!(
            "{} spike lines but `spikes = {spikes_counted}`",
            spikes.len()
        )));
    }
    spikes.sort_by_key(|s| (s.wake_us, s.cpu));
    Ok(WitnessResult {
        cpus: run.cpus.clone(),
        priority: run.priority,
        trigger_us: run.trigger_us,
        samples,
        max_us,
        spikes,
        spikes_counted,
    })
}

/// The unsigned numbers of a line, in order (`( 7756)` and `P:79` give 7756 and 79).
fn numbers_of(text: &str) -> Vec<u64> {
    text.split(|c: char| !c.is_ascii_digit())
        .filter(|s| !s.is_empty())
        .filter_map(|s| s.parse().ok())
        .collect()
}

/// The loop's missed ticks: every tick of `0..ticks − 1` (the last tick's command is never
/// applied) without an applied step, in order.
pub fn missed_ticks(ticks: u64, applied: impl IntoIterator<Item = u64>) -> Vec<u64> {
    let applied: BTreeSet<u64> = applied.into_iter().collect();
    (0..ticks.saturating_sub(1))
        .filter(|k| !applied.contains(k))
        .collect()
}

/// Which misses fell in a stall the witness saw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Attribution {
    /// Missed ticks considered.
    pub misses: u64,
    /// Of them, those whose period overlaps a witnessed blocked interval.
    pub explained: u64,
    /// `explained / misses` (1 when nothing was missed).
    pub explained_ratio: f64,
    /// The first unexplained missed ticks (at most [`LISTED_TICKS`]).
    pub unexplained_ticks: Vec<u64>,
    /// The loop's slack (µs): period − end-to-end p50.
    pub slack_us: f64,
    /// Witness samples later than the slack (each of them alone could make a miss).
    pub samples_over_slack: u64,
    /// Witness samples later than the trigger.
    pub samples_over_trigger: u64,
    /// The longest witnessed wake-up delay (µs).
    pub longest_us: u64,
}

/// Unexplained ticks listed in an [`Attribution`].
pub const LISTED_TICKS: usize = 20;

/// Sets `missed` ticks (scheduled at `t0_ns + k·period_ns`) against the witness's
/// spikes. `slack_us` is the loop's slack (period − end-to-end p50).
pub fn attribute(
    missed: &[u64],
    t0_ns: u64,
    period_ns: u64,
    witness: &WitnessResult,
    slack_us: f64,
) -> Attribution {
    // Blocked intervals sorted by start; the longest end so far makes the overlap test
    // a binary search (intervals may nest).
    let mut blocked: Vec<(u64, u64)> = witness.spikes.iter().map(Spike::blocked_ns).collect();
    blocked.sort_unstable();
    let mut reach = Vec::with_capacity(blocked.len());
    let mut furthest = 0;
    for &(_, end) in &blocked {
        furthest = furthest.max(end);
        reach.push(furthest);
    }
    let overlaps = |from: u64, to: u64| {
        // Intervals starting at or before `to`; one of them ends at or after `from`?
        let n = blocked.partition_point(|&(start, _)| start <= to);
        n > 0 && reach[n - 1] >= from
    };
    let mut explained = 0;
    let mut unexplained_ticks = Vec::new();
    for &k in missed {
        let start = t0_ns.saturating_add(k.saturating_mul(period_ns));
        if overlaps(start, start.saturating_add(period_ns)) {
            explained += 1;
        } else if unexplained_ticks.len() < LISTED_TICKS {
            unexplained_ticks.push(k);
        }
    }
    let misses = missed.len() as u64;
    Attribution {
        misses,
        explained,
        explained_ratio: if misses == 0 {
            1.0
        } else {
            explained as f64 / misses as f64
        },
        unexplained_ticks,
        slack_us,
        samples_over_slack: witness
            .spikes
            .iter()
            .filter(|s| s.latency_us as f64 > slack_us)
            .count() as u64,
        samples_over_trigger: witness.spikes_counted,
        longest_us: witness.max_us.iter().copied().max().unwrap_or(0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "\
# /dev/cpu_dma_latency set to 0us
T: 0 ( 8456) P: 0 I:1000 C:   1964 Min:     13 Act:   64 Avg:   85 Max:    3680
T: 1 ( 8457) P: 0 I:1000 C:   1978 Min:     15 Act:   60 Avg:   74 Max:    3800

spikes = 3

T: 1 Spike:     364: TS:    269623290
T: 0 Spike:    3680: TS:    269630000
T: 1 Spike:     263: TS:    269624289
";

    fn run() -> WitnessRun {
        WitnessRun::new(&[1, 0, 1], None, 2.0, 250)
    }

    #[test]
    fn the_witness_watches_each_loop_cpu_once_one_priority_below_the_loop() {
        let r = WitnessRun::new(&[1, 0, 1], Some(80), 20.0, 250);
        assert_eq!(r.cpus, vec![0, 1]);
        assert_eq!(r.priority, Some(79));
        assert_eq!(WitnessRun::new(&[0], Some(1), 1.0, 250).priority, None);
        assert_eq!(WitnessRun::new(&[0], None, 1.0, 250).priority, None);
        let args = command_line(&r);
        let text = args.join(" ");
        assert!(
            text.starts_with("-t 2 -a 0,1 -d 0 -i 1000 -D 140s -m -q --default-system -p 79"),
            "{text}"
        );
        assert!(text.contains("--spike=250"), "{text}");
        // Every sample of two threads for 140 s fits.
        assert!(text.ends_with("--spike-nodes=280000"), "{text}");
        assert!(command_line(&run()).contains(&"--policy=other".to_owned()));
    }

    #[test]
    fn spikes_map_threads_to_cpus_and_come_out_in_time_order() {
        let r = parse_output(SAMPLE, &run()).unwrap();
        assert_eq!(r.samples, vec![1964, 1978]);
        assert_eq!(r.max_us, vec![3680, 3800]);
        assert_eq!(r.spikes_counted, 3);
        assert_eq!(
            r.spikes,
            vec![
                Spike {
                    cpu: 1,
                    latency_us: 364,
                    wake_us: 269_623_290
                },
                Spike {
                    cpu: 1,
                    latency_us: 263,
                    wake_us: 269_624_289
                },
                Spike {
                    cpu: 0,
                    latency_us: 3680,
                    wake_us: 269_630_000
                },
            ]
        );
        assert_eq!(r.spikes[2].blocked_ns(), (269_626_320_000, 269_630_000_000));
    }

    #[test]
    fn output_without_the_spike_count_or_a_thread_summary_is_refused() {
        let no_count = SAMPLE.replace("spikes = 3", "");
        assert!(parse_output(&no_count, &run())
            .unwrap_err()
            .to_string()
            .contains("spikes = N"));
        let one_thread = SAMPLE
            .lines()
            .filter(|l| !l.starts_with("T: 1 ("))
            .collect::<Vec<_>>();
        let e = parse_output(&one_thread.join("\n"), &run())
            .unwrap_err()
            .to_string();
        assert!(e.contains("thread 1 (CPU 1)"), "{e}");
        let foreign = SAMPLE.replace("T: 0 Spike", "T: 7 Spike");
        let e = parse_output(&foreign, &run()).unwrap_err().to_string();
        assert!(e.contains("line 8: thread 7"), "{e}");
        let garbled = SAMPLE.replace("TS:    269630000", "TS:");
        assert!(parse_output(&garbled, &run()).is_err());
    }

    #[test]
    fn missed_ticks_are_those_without_an_applied_step_before_the_last() {
        assert_eq!(missed_ticks(8, [0, 1, 3, 4, 6]), vec![2, 5]);
        assert_eq!(missed_ticks(1, []), Vec::<u64>::new());
        assert_eq!(missed_ticks(0, []), Vec::<u64>::new());
    }

    fn witness(spikes: Vec<Spike>) -> WitnessResult {
        WitnessResult {
            cpus: vec![0, 1],
            priority: None,
            trigger_us: 250,
            samples: vec![10_000, 10_000],
            max_us: vec![spikes.iter().map(|s| s.latency_us).max().unwrap_or(0), 0],
            spikes_counted: spikes.len() as u64,
            spikes,
        }
    }

    #[test]
    fn a_miss_is_explained_only_by_a_blocked_interval_overlapping_its_period() {
        let ms = 1_000_000;
        let t0 = 5_000 * ms;
        // A 30 ms stall blocking ticks 100..130, seen as a sample woken at t0 + 130 ms,
        // nested inside it a short one, and one 300 µs blip at tick 500.
        let w = witness(vec![
            Spike {
                cpu: 0,
                latency_us: 30_000,
                wake_us: (t0 + 130 * ms) / 1000,
            },
            Spike {
                cpu: 1,
                latency_us: 400,
                wake_us: (t0 + 110 * ms) / 1000,
            },
            Spike {
                cpu: 1,
                latency_us: 300,
                wake_us: (t0 + 500 * ms + 500_000) / 1000,
            },
        ]);
        let missed = [99, 100, 115, 129, 130, 131, 500, 501, 900];
        let a = attribute(&missed, t0, ms, &w, 700.0);
        // 99 ends where the stall starts (touching counts); 130 starts where it ends.
        assert_eq!(a.explained, 6, "{a:?}");
        assert_eq!(a.unexplained_ticks, vec![131, 501, 900]);
        assert_eq!(a.misses, 9);
        assert!((a.explained_ratio - 6.0 / 9.0).abs() < 1e-12);
        assert_eq!(a.samples_over_slack, 1);
        assert_eq!(a.samples_over_trigger, 3);
        assert_eq!(a.longest_us, 30_000);
    }

    #[test]
    fn without_misses_everything_is_explained_and_without_spikes_nothing_is() {
        let quiet = witness(vec![]);
        let a = attribute(&[], 0, 1_000_000, &quiet, 700.0);
        assert_eq!((a.misses, a.explained, a.explained_ratio), (0, 0, 1.0));
        let a = attribute(&[3, 4], 0, 1_000_000, &quiet, 700.0);
        assert_eq!((a.explained, a.unexplained_ticks.clone()), (0, vec![3, 4]));
        assert_eq!(a.explained_ratio, 0.0);
    }

    #[test]
    fn a_witness_that_is_not_installed_says_so() {
        let e = Witness::start_program(Path::new("/nonexistent/cyclictest"), run()).unwrap_err();
        assert!(matches!(e, CyclictestError::NotInstalled), "{e}");
    }

    #[test]
    fn a_witness_dropped_unfinished_is_stopped() {
        let w = Witness::start_program(Path::new("/bin/sleep"), run()).unwrap();
        let pid = w.child.as_ref().unwrap().id();
        drop(w);
        assert!(
            !Path::new(&format!("/proc/{pid}")).exists(),
            "the witness {pid} outlived its drop"
        );
    }

    #[test]
    fn a_witness_that_refuses_to_start_reports_its_stderr() {
        let w = Witness::start_program(Path::new("/bin/false"), run()).unwrap();
        let e = w.finish().unwrap_err().to_string();
        assert!(e.contains("refused"), "{e}");
    }
}
