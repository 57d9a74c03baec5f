//! The thread pool of `skyloop paper`: independent jobs on a number of worker threads,
//! taken in order from a shared counter, each finished job reported to a progress
//! callback; the results come back in job order, whatever order the workers finish in.

use crate::error::PaperError;
use crate::Progress;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

/// Runs `work` over `jobs` on `workers` threads; results come back in job order.
/// `progress` hears of every finished job, on the calling thread.
pub fn run_parallel<J: Sync, R: Send>(
    jobs: &[J],
    workers: usize,
    progress: &dyn Fn(Progress),
    work: impl Fn(&J) -> R + Sync,
) -> Result<Vec<R>, PaperError> {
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
        for (done, (i, r)) in rx.into_iter().enumerate() {
            results[i] = Some(r);
            progress(Progress {
                done: done + 1,
                total: jobs.len(),
            });
        }
    });
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| r.ok_or(PaperError::WorkerPanicked { simulation: i }))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_job_order_on_any_number_of_workers() {
        let jobs: Vec<u64> = (0..200).collect();
        for workers in [1, 3, 8] {
            let reported = std::cell::Cell::new(0);
            let progress = |p: Progress| {
                assert_eq!(p.total, jobs.len());
                assert_eq!(p.done, reported.get() + 1, "one report per finished job");
                reported.set(p.done);
            };
            let out = run_parallel(&jobs, workers, &progress, |&j| {
                // Uneven work (the first jobs longest), so that they finish out of order.
                let spin: u64 = (0..(200 - j) * 100).map(|b| b % 3).sum();
                (j, spin)
            })
            .unwrap();
            let order: Vec<u64> = out.iter().map(|r| r.0).collect();
            assert_eq!(order, jobs, "{workers} workers");
            assert_eq!(reported.get(), jobs.len());
        }
    }
}
