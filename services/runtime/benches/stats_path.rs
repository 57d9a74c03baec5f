//! What the stats path costs (issue 15), printed, never asserted: the loop thread's push
//! of one sample into the ring, and the supervision thread's once-a-second work on a
//! window of 1000 samples (drain, two HdrHistogram records per stage, percentiles, the
//! process's /proc reads). Run: `cargo bench -p skyloop-runtime --bench stats_path`.

use skyloop_runtime::clock::{now_ns, thread_cpu_ns};
use skyloop_runtime::stats::{stats_feed, LoopSample, StatsCollector};
use skyloop_shared_types::messages::{StatsSource, StepStamps};
use skyloop_shared_types::timing::StepTiming;

fn sample(k: u64) -> LoopSample {
    let t0 = 1_000_000 * (k + 1);
    LoopSample::timing(StepTiming {
        tick: k,
        stamps: StepStamps {
            release_ns: t0,
            plant_wake_ns: t0 + 40_000 + (k % 97) * 300,
            measurement_publish_ns: t0 + 60_000,
            observer_input_ns: t0 + 90_000,
            estimate_publish_ns: t0 + 180_000 + (k % 13) * 1000,
            controller_input_ns: t0 + 210_000,
            command_publish_ns: t0 + 230_000,
        },
        command_arrival_ns: t0 + 260_000 + (k % 31) * 2000,
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let (mut feed, drain) = stats_feed(4096);
    let mut collector = StatsCollector::new(StatsSource::Plant, drain, 0, now_ns());
    let mut push_ns = Vec::new();
    let mut collect_cpu_us = Vec::new();
    let mut k = 0;
    for window in 0..200 {
        // One second's worth of pushes, timed as a batch (a single push is below the
        // clock's resolution).
        let start = now_ns();
        for _ in 0..1000 {
            feed.push(std::hint::black_box(sample(k)));
            k += 1;
        }
        push_ns.push((now_ns() - start) as f64 / 1000.0);
        let cpu = thread_cpu_ns();
        let stats = collector.collect(now_ns(), |s| s.counters.handled = k);
        collect_cpu_us.push((thread_cpu_ns() - cpu) as f64 / 1000.0);
        std::hint::black_box(stats);
        if window == 0 {
            // The first window builds the histograms' buckets: not steady state.
            push_ns.clear();
            collect_cpu_us.clear();
        }
    }
    let push = median(push_ns.clone());
    let collect = median(collect_cpu_us.clone());
    println!("stats path, 199 windows of 1000 samples (medians):");
    println!(
        "  loop thread: push one sample      {push:8.1} ns   ({:.4} % of a 1 ms tick)",
        push / 1e4
    );
    println!(
        "  stats thread: collect one window  {collect:8.1} µs CPU ({:.3} % of a core at 1 Hz)",
        collect / 1e4
    );
    println!(
        "  worst window                      {:8.1} µs CPU",
        collect_cpu_us.iter().copied().fold(0.0, f64::max)
    );
}
