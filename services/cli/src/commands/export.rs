//! `skyloop export FILE.mcap --csv DIR` and `skyloop plot FILE.mcap --out DIR`: a
//! recording as one CSV per topic, or as the SVG panels the simulator draws. A damaged
//! file (a recorder killed mid-write, a cut copy) is exported as far as it reads, then
//! the command fails naming the byte offset where reading stopped.

use crate::output::{ensure_dir, say};
use crate::recording_args::{ExportArgs, PlotArgs};
use anyhow::{anyhow, Result};
use skyloop_recording::{export_csv, read_recording, Recording};

/// `skyloop export`.
pub fn run_export(args: &ExportArgs) -> Result<()> {
    let rec = read_recording(&args.file)?;
    ensure_dir(&args.csv)?;
    let tables = export_csv(&rec, &args.csv)?;
    for t in &tables {
        say!("{}: {} rows, {} columns", t.path.display(), t.rows, t.columns)?;
    }
    damage_error(&rec)
}

/// `skyloop plot`.
pub fn run_plot(args: &PlotArgs) -> Result<()> {
    let rec = read_recording(&args.file)?;
    ensure_dir(&args.out)?;
    let written = crate::commands::sim::plot_recording(&rec, &args.out)?;
    for path in &written {
        say!("{}", path.display())?;
    }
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
