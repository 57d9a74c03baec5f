//! The progress bar of an in-process run: a 60 s ISO 8608 `sim` or `estimate` takes
//! seconds of wall time, and a silent terminal looks hung. The bar appears on standard
//! error only when it is a terminal and the run has taken longer than [`SHOW_AFTER`];
//! it is looked at once every [`EVERY_TICKS`] ticks, so that the run costs the same, and
//! it reads the tick counter only, so that the results cannot change. [`ByteProgress`]
//! is the same bar for reading a file (a recording), by bytes.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Ticks between two looks at the clock and the bar (one simulated second at 1 kHz).
pub const EVERY_TICKS: u64 = 1000;

/// Wall time after which a run still going shows its bar.
pub const SHOW_AFTER: Duration = Duration::from_secs(1);

/// The progress of one run of `total_ticks` ticks; cleared when dropped.
#[derive(Debug)]
pub struct RunProgress {
    bar: Option<ProgressBar>,
    total_ticks: u64,
    started: Instant,
}

impl RunProgress {
    /// A bar for a run of `total_ticks` ticks, labelled `what` (none unless standard
    /// error is a terminal).
    pub fn new(total_ticks: u64, what: &str) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::with_draw_target(Some(total_ticks), ProgressDrawTarget::hidden());
            if let Ok(style) = ProgressStyle::with_template(&format!(
                "{{spinner}} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} ticks of {what}, eta {{eta}}"
            )) {
                bar.set_style(style);
            }
            bar
        });
        Self {
            bar,
            total_ticks,
            started: Instant::now(),
        }
    }

    /// Tick `tick` is done; every [`EVERY_TICKS`] ticks the bar moves (and appears once
    /// the run has taken [`SHOW_AFTER`]).
    pub fn tick(&mut self, tick: u64) {
        let Some(bar) = &self.bar else { return };
        if !tick.is_multiple_of(EVERY_TICKS) {
            return;
        }
        if bar.is_hidden() {
            if self.started.elapsed() < SHOW_AFTER || tick >= self.total_ticks {
                return;
            }
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position(tick);
    }
}

impl Drop for RunProgress {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// The progress of reading a file of `total_bytes` bytes (`skyloop export`, `plot`): as
/// [`RunProgress`], on standard error only when it is a terminal and the reading has
/// taken longer than [`SHOW_AFTER`]; cleared when dropped.
#[derive(Debug)]
pub struct ByteProgress {
    bar: Option<ProgressBar>,
    started: Instant,
}

impl ByteProgress {
    /// A bar for reading `total_bytes` bytes, labelled `what`.
    pub fn new(total_bytes: u64, what: &str) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::with_draw_target(Some(total_bytes), ProgressDrawTarget::hidden());
            if let Ok(style) = ProgressStyle::with_template(&format!(
                "{{spinner}} [{{elapsed_precise}}] {{wide_bar}} {{bytes}}/{{total_bytes}} of {what}, eta {{eta}}"
            )) {
                bar.set_style(style);
            }
            bar
        });
        Self {
            bar,
            started: Instant::now(),
        }
    }

    /// `read_bytes` of the file were read.
    pub fn set(&mut self, read_bytes: u64) {
        let Some(bar) = &self.bar else { return };
        if bar.is_hidden() {
            if self.started.elapsed() < SHOW_AFTER {
                return;
            }
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position(read_bytes);
    }
}

impl Drop for ByteProgress {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
