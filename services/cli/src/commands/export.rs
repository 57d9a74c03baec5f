//! `skyloop export FILE.mcap --csv DIR` and `skyloop plot FILE.mcap --out DIR`: a
//! recording as one CSV per topic, or as the SVG panels the simulator draws. Both read
//! the file as a stream (one chunk in memory at a time, a progress bar by bytes on a
//! terminal). A damaged file (a recorder killed mid-write, a cut copy, corrupt bytes) is
//! used wherever it reads, and so is every record but those that do not decode; then
//! every damage (byte offset, reason) and every skipped record (topic, tick, chunk) is
//! named on standard error, and the command fails (exit 1) after writing everything it
//! could: anything skipped is a failure, so that a script never takes a partial export
//! for a whole one.

use crate::output::{ensure_dir, say, say_err};
use crate::progress::ByteProgress;
use crate::recording_args::{ExportArgs, PlotArgs};
use anyhow::{anyhow, Result};
use skyloop_recording::{export_csv, tick_samples, ReadReport, RecordingStream, TickWindow};
use std::path::Path;

/// `skyloop export`.
pub fn run_export(args: &ExportArgs) -> Result<()> {
    let mut stream = open(&args.file)?;
    ensure_dir(&args.csv)?;
    let export = export_csv(&mut stream, &args.csv)?;
    drop(stream);
    for t in &export.tables {
        say!(
            "{}: {} rows, {} columns",
            t.path.display(),
            t.rows,
            t.columns.len()
        )?;
    }
    report_error(&args.file, &export.report, "exported")
}

/// `skyloop plot`.
pub fn run_plot(args: &PlotArgs) -> Result<()> {
    let mut stream = open(&args.file)?;
    ensure_dir(&args.out)?;
    let read = tick_samples(&mut stream, TickWindow::<()>::DEFAULT_SPAN_TICKS)?;
    drop(stream);
    let samples = &read.samples;
    if samples.is_empty() {
        report(&args.file, &read.report);
        return Err(anyhow!(
            "{}: no /truth messages to plot{}",
            args.file.display(),
            if read.report.is_clean() {
                String::new()
            } else {
                " (see the damage above)".to_string()
            }
        ));
    }
    let instance = read
        .metadata
        .iter()
        .find(|(name, _)| name == "skyloop")
        .and_then(|(_, m)| m.get("instance").cloned())
        .unwrap_or_else(|| "?".into());
    let title = format!(
        "{}: instance {instance}, ticks {}..={}",
        args.file.display(),
        samples[0].tick,
        samples[samples.len() - 1].tick
    );
    let path = args.out.join("recording.svg");
    skyloop_plots::figures::recording(&path, &title, samples)?;
    say!("wrote {}", path.display())?;
    report_error(&args.file, &read.report, "plotted")
}

/// The recording `file` as a stream, with a progress bar.
fn open(file: &Path) -> Result<RecordingStream> {
    let mut stream = RecordingStream::open(file)?;
    let name = file.file_name().map_or_else(
        || file.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mut bar = ByteProgress::new(stream.file_len_bytes(), &name);
    stream.set_progress(Box::new(move |read_bytes, _| bar.set(read_bytes)));
    Ok(stream)
}

/// Names every damage and skipped record of `report` on standard error.
fn report(file: &Path, report: &ReadReport) {
    for d in &report.damages {
        say_err!(
            "{}: damaged at byte offset {}: {}",
            file.display(),
            d.offset,
            d.detail
        );
    }
    if report.damage_count > report.damages.len() as u64 {
        say_err!(
            "{}: … and {} more damages",
            file.display(),
            report.damage_count - report.damages.len() as u64
        );
    }
    for s in &report.skipped {
        say_err!("{}: skipped {s}", file.display());
    }
    if report.skipped_count > report.skipped.len() as u64 {
        say_err!(
            "{}: … and {} more skipped messages",
            file.display(),
            report.skipped_count - report.skipped.len() as u64
        );
    }
}

/// The error of a recording of which something could not be used, after what could be
/// read was `done` (exported, plotted).
fn report_error(file: &Path, r: &ReadReport, done: &str) -> Result<()> {
    if r.is_clean() {
        return Ok(());
    }
    report(file, r);
    Err(anyhow!(
        "{}: {} damaged part(s) skipped and {} message(s) that could not be used; the {} \
         other message(s) were {done}",
        file.display(),
        r.damage_count,
        r.skipped_count,
        r.messages_used
    ))
}
