//! `skyloop export FILE.mcap --csv DIR` and `skyloop plot FILE.mcap --out DIR`: a
//! recording as one CSV per topic, or as the SVG panels the simulator draws. A damaged
//! file (a recorder killed mid-write, a cut copy) is exported as far as it reads, then
//! the command fails naming the byte offset where reading stopped.

use crate::output::{ensure_dir, say};
use crate::recording_args::{ExportArgs, PlotArgs};
use anyhow::{anyhow, Result};
use skyloop_recording::{export_csv, read_recording, tick_samples, Recording};

/// `skyloop export`.
pub fn run_export(args: &ExportArgs) -> Result<()> {
    let rec = read_recording(&args.file)?;
    ensure_dir(&args.csv)?;
    let tables = export_csv(&rec, &args.csv)?;
    for t in &tables {
        say!(
            "{}: {} rows, {} columns",
            t.path.display(),
            t.rows,
            t.columns.len()
        )?;
    }
    damage_error(&rec)
}

/// `skyloop plot`.
pub fn run_plot(args: &PlotArgs) -> Result<()> {
    let rec = read_recording(&args.file)?;
    ensure_dir(&args.out)?;
    let samples = tick_samples(&rec)?;
    if samples.is_empty() {
        return Err(anyhow!(
            "{}: no /truth messages to plot{}",
            rec.path.display(),
            rec.damage.as_ref().map_or(String::new(), |d| format!(
                " (damaged at byte offset {})",
                d.offset
            ))
        ));
    }
    let instance = rec
        .metadata
        .iter()
        .find(|(name, _)| name == "skyloop")
        .and_then(|(_, m)| m.get("instance").cloned())
        .unwrap_or_else(|| "?".into());
    let title = format!(
        "{}: instance {instance}, ticks {}..={}",
        rec.path.display(),
        samples[0].tick,
        samples[samples.len() - 1].tick
    );
    let path = args.out.join("recording.svg");
    crate::commands::figures::recording(&path, &title, &samples)?;
    say!("wrote {}", path.display())?;
    damage_error(&rec)
}

/// The error of a damaged recording, after what could be read was used.
fn damage_error(rec: &Recording) -> Result<()> {
    match &rec.damage {
        None => Ok(()),
        Some(d) => Err(anyhow!(
            "{}: damaged at byte offset {}: {}; the {} message(s) before it were used",
            rec.path.display(),
            d.offset,
            d.detail,
            rec.messages.len()
        )),
    }
}
