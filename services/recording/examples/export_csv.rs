//! The library's CSV export on its own, for profiling it without the CLI:
//! `cargo run --release -p skyloop-recording --example export_csv -- FILE.mcap DIR`.

use skyloop_recording::{export_csv, RecordingStream};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, file, dir] = &args[..] else {
        return Err("usage: export_csv FILE.mcap DIR".into());
    };
    let mut stream = RecordingStream::open(Path::new(file))?;
    let export = export_csv(&mut stream, Path::new(dir))?;
    for table in &export.tables {
        println!("{}: {} rows", table.path.display(), table.rows);
    }
    Ok(())
}
