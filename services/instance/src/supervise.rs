//! Supervising the started services: waits until the plant (the last service) exits, a
//! service exits before it, or a stop is requested, and samples each service's resident
//! memory on the way (run.json's `rss`).

use crate::child::Service;
use crate::outcome::Outcome;
use crate::warning::warn;
use crate::InstanceError;
use skyloop_runtime::shutdown::Shutdown;
use std::time::{Duration, Instant};

/// RSS of each service: once start-up is over (2 s in) and the last sample before the
/// plant finished (sampled every second), kB.
#[derive(Debug, Default)]
pub(crate) struct RssSamples {
    pub(crate) early: Vec<Option<u64>>,
    pub(crate) last: Vec<Option<u64>>,
}

/// Resident set size of a process, kB (`VmRSS` in /proc/PID/status).
fn rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    vm_rss_kb(&status)
}

/// `VmRSS` of a /proc/PID/status text, kB.
fn vm_rss_kb(status: &str) -> Option<u64> {
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

/// Waits until the plant exits, a service exits before it, or a stop is requested; says
/// which.
pub(crate) fn supervise(
    services: &mut [Service],
    mut recorder: Option<&mut Service>,
    shutdown: &Shutdown,
    rss: &mut RssSamples,
) -> Result<Outcome, InstanceError> {
    let started = Instant::now();
    let mut next_sample = Duration::from_secs(2);
    let mut recorder_gone = false;
    loop {
        // A recorder that ends before the run does not stop the loop; it is said at once
        // and in run.json's `recording`.
        if let Some(r) = recorder.as_deref_mut() {
            if !recorder_gone {
                if let Some(status) = r.poll()? {
                    recorder_gone = true;
                    warn(format_args!(
                        "skyloop: the flight recorder ended during the run ({status}); the \
                         loop goes on unrecorded"
                    ));
                }
            }
        }
        if started.elapsed() >= next_sample {
            let sample: Vec<Option<u64>> = services.iter().map(|s| rss_kb(s.pid())).collect();
            if rss.early.is_empty() {
                rss.early = sample.clone();
            }
            rss.last = sample;
            next_sample += Duration::from_secs(1);
        }
        let (plant, others) = services.split_last_mut().ok_or(InstanceError::NoPlant)?;
        if let Some(status) = plant.poll()? {
            return Ok(if shutdown.requested() {
                Outcome::Interrupted
            } else if status.success() {
                Outcome::Completed
            } else {
                Outcome::of_exit(plant.name, status)
            });
        }
        for s in others.iter_mut() {
            if let Some(status) = s.poll()? {
                warn(format_args!(
                    "skyloop: {} exited before the run ended ({status})",
                    s.name
                ));
                return Ok(if shutdown.requested() {
                    Outcome::Interrupted
                } else {
                    Outcome::of_exit(s.name, status)
                });
            }
        }
        if shutdown.requested() {
            return Ok(Outcome::Interrupted);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_resident_size_is_read_from_vm_rss() {
        let status = "Name:\tskyloop-plant\nVmPeak:\t  9000 kB\nVmRSS:\t    5120 kB\n";
        assert_eq!(vm_rss_kb(status), Some(5120));
        assert_eq!(vm_rss_kb("Name:\tx\n"), None);
    }

    #[test]
    fn our_own_process_has_a_resident_size() {
        assert!(rss_kb(std::process::id()).is_some_and(|kb| kb > 0));
    }
}
