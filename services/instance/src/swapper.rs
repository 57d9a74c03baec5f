//! The law swapper of a run (`skyloop bench latency --swap-every-ms N`): while the loop
//! runs, a thread of the harness asks the controller to swap its law every N ms on an
//! absolute schedule, alternating through a list of laws, and keeps what happened —
//! swaps accepted and refused (with the first reasons), and how long each reply took.
//! It measures the cost of hot swap to the loop; the loop's own timing is measured by
//! the harness as in any other run.

use skyloop_runtime::clock::{now_ns, sleep_until_ns};
use skyloop_runtime::law_control::{ControlError, LawControlClient};
use skyloop_runtime::ports::Ipc;
use skyloop_runtime::stats::histograms::{new_histogram, StageSummary};
use skyloop_shared_types::messages::{FixedText, LawOutcome, LawRequest, LawRequestKind};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Refusal reasons kept in the report.
const KEPT_REASONS: usize = 5;
/// How long one swap may take to be answered.
const REPLY_TIMEOUT: Duration = Duration::from_secs(5);

/// What to swap, and how often.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SwapPlan {
    /// Period, ms.
    pub every_ms: u64,
    /// Laws to alternate through (plugin names or paths).
    pub laws: Vec<String>,
    /// The loop's last tick: no swap is sent that could not take over before it.
    pub last_tick: u64,
}

/// What the driver saw.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SwapReport {
    /// Period, ms.
    pub every_ms: u64,
    /// The laws alternated through.
    pub laws: Vec<String>,
    /// Swaps sent.
    pub requested: u64,
    /// Swaps the controller accepted.
    pub accepted: u64,
    /// Swaps it refused.
    pub rejected: u64,
    /// Requests that failed (no answer, controller gone).
    pub failed: u64,
    /// Schedule slots skipped because the previous swap was still being answered.
    pub slots_skipped: u64,
    /// The first refusal or failure reasons.
    pub reasons: Vec<String>,
    /// Request → reply, ms (load, validation, shadow run, wait for the next tick).
    pub reply_ms: ReplySummaryMs,
}

/// Percentiles of the reply time, ms.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct ReplySummaryMs {
    /// Median, ms.
    pub p50_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// Maximum, ms.
    pub max_ms: f64,
}

/// The running driver.
pub struct Swapper {
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<SwapReport>,
}

impl Swapper {
    /// Starts swapping on `instance` as soon as its controller answers and its loop ticks.
    pub fn start(instance: &str, plan: SwapPlan) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let stop = Arc::clone(&stop);
            let instance = instance.to_string();
            std::thread::spawn(move || drive(&instance, &plan, &stop))
        };
        Self { stop, thread }
    }

    /// Stops and returns the report.
    pub fn finish(self) -> SwapReport {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap_or_else(|_| SwapReport {
            every_ms: 0,
            laws: Vec::new(),
            requested: 0,
            accepted: 0,
            rejected: 0,
            failed: 0,
            slots_skipped: 0,
            reasons: vec!["the swap driver panicked".into()],
            reply_ms: ReplySummaryMs::default(),
        })
    }
}

fn request(kind: LawRequestKind, law: &str) -> Result<LawRequest, String> {
    Ok(LawRequest {
        kind,
        law: FixedText::new(law, "law").map_err(|e| e.to_string())?,
        params: FixedText::EMPTY,
        params_origin: FixedText::EMPTY,
    })
}

fn drive(instance: &str, plan: &SwapPlan, stop: &AtomicBool) -> SwapReport {
    let mut report = SwapReport {
        every_ms: plan.every_ms,
        laws: plan.laws.clone(),
        requested: 0,
        accepted: 0,
        rejected: 0,
        failed: 0,
        slots_skipped: 0,
        reasons: Vec::new(),
        reply_ms: ReplySummaryMs::default(),
    };
    let note = |report: &mut SwapReport, reason: String| {
        if report.reasons.len() < KEPT_REASONS {
            report.reasons.push(reason);
        }
    };
    let ipc = match Ipc::new(instance, "skyloop-harness-swapper") {
        Ok(ipc) => ipc,
        Err(e) => {
            note(&mut report, format!("no node: {e}"));
            return report;
        }
    };
    // Wait for a controller whose loop ticks.
    let status = match request(LawRequestKind::Status, "") {
        Ok(r) => r,
        Err(e) => {
            note(&mut report, e);
            return report;
        }
    };
    let client = loop {
        if stop.load(Ordering::Relaxed) {
            return report;
        }
        if let Ok(client) = LawControlClient::new(&ipc) {
            let ticking = client
                .request(&status, REPLY_TIMEOUT)
                .map(|r| r.outcome == LawOutcome::Status && r.tick > 0)
                .unwrap_or(false);
            if ticking {
                break client;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut replies = new_histogram();
    let period_ns = plan.every_ms.max(1) * 1_000_000;
    let mut next_ns = now_ns() + period_ns;
    let mut i = 0usize;
    while !stop.load(Ordering::Relaxed) {
        sleep_until_ns(next_ns);
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let law = &plan.laws[i % plan.laws.len()];
        i += 1;
        let swap = match request(LawRequestKind::Swap, law) {
            Ok(r) => r,
            Err(e) => {
                note(&mut report, e);
                break;
            }
        };
        let sent_ns = now_ns();
        report.requested += 1;
        match client.request(&swap, REPLY_TIMEOUT) {
            Ok(reply) => {
                let _ = replies.record((now_ns() - sent_ns).max(1));
                match reply.outcome {
                    LawOutcome::Accepted => {
                        report.accepted += 1;
                        if reply.tick + 2 * plan.every_ms >= plan.last_tick {
                            break; // the next one would race the end of the run
                        }
                    }
                    _ => {
                        report.rejected += 1;
                        let why = reply.text.as_str().unwrap_or("?").to_string();
                        note(&mut report, format!("{law}: {why}"));
                    }
                }
            }
            Err(ControlError::NoController { .. }) | Err(ControlError::Disconnected) => {
                // The loop ended (or its controller died): nothing more to swap.
                report.failed += 1;
                break;
            }
            Err(e) => {
                report.failed += 1;
                note(&mut report, format!("{law}: {e}"));
            }
        }
        next_ns += period_ns;
        // Absolute schedule; a reply that outlasted a period skips that slot.
        let now = now_ns();
        while next_ns <= now {
            next_ns += period_ns;
            report.slots_skipped += 1;
        }
    }
    let s = StageSummary::of(&replies);
    report.reply_ms = ReplySummaryMs {
        p50_ms: s.p50_us / 1e3,
        p99_ms: s.p99_us / 1e3,
        max_ms: s.max_us / 1e3,
    };
    report
}
