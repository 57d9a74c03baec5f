//! The thread pool of `skyloop paper`: independent jobs on a number of worker threads,
//! taken in order from a shared counter, with a progress bar; the results come back in
//! job order, whatever order the workers finish in.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

/// Runs `work` over `jobs` on `workers` threads; results come back in job order.
pub fn run_parallel<J: Sync, R: Send>(
    jobs: &[J],
    workers: usize,
    quiet: bool,
    work: impl Fn(&J) -> R + Sync,
) -> Result<Vec<R>> {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(jobs.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} simulations (eta {eta})",
        )
        .context("progress bar template")?,
    );
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel();
    let mut results: Vec<Option<R>> = (0..jobs.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            let tx = tx.clone();
            let (next, work) = (&next, &work);
            scope.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= jobs.len() {
                    break;
                }
                if tx.send((i, work(&jobs[i]))).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        for (i, r) in rx {
            results[i] = Some(r);
            bar.inc(1);
        }
    });
    bar.finish_and_clear();
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.with_context(|| format!("simulation {i} did not finish (a worker panicked)"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_job_order_on_any_number_of_workers() {
        let jobs: Vec<u64> = (0..200).collect();
        for workers in [1, 3, 8] {
            let out = run_parallel(&jobs, workers, true, |&j| {
                // Uneven work (the first jobs longest), so that they finish out of order.
                let spin: u64 = (0..(200 - j) * 100).map(|b| b % 3).sum();
                (j, spin)
            })
            .unwrap();
            let order: Vec<u64> = out.iter().map(|r| r.0).collect();
            assert_eq!(order, jobs, "{workers} workers");
        }
    }
}
