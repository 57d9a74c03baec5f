//! [`WriteBehind`]: an export's output file that does not fill the page cache.
//!
//! An hour's recording exports to 14 GB of CSV, more than the free memory of a vehicle
//! computer (or of the 2-core reference VM). Left to the kernel, every written page stays
//! cached until memory runs out; from then on each write pays for reclaiming pages
//! (direct reclaim, counted as the writer's system time: about half of the hour's 20 s of
//! it) and the export evicts everything else the machine had cached. So every
//! [`WINDOW_BYTES`] the writer tells the kernel that what it wrote will not be read again
//! (`POSIX_FADV_DONTNEED` over the last [`ADVISED_WINDOWS`] windows): for pages still
//! dirty that starts their write-back without waiting for it, and pages already written
//! back are dropped. Each window is advised again over the next ones, so a page leaves
//! the cache soon after the disk has it. Advice only: where a file system ignores it
//! (tmpfs) nothing changes, and what is written is the same either way.

use nix::fcntl::{posix_fadvise, PosixFadviseAdvice};
use std::fs::File;
use std::io::{self, Write};

/// How often the writer advises the kernel, bytes.
pub(crate) const WINDOW_BYTES: u64 = 8 << 20;
/// How many windows back each advice reaches: the windows written back since the last.
pub(crate) const ADVISED_WINDOWS: u64 = 4;

/// A file written front to back, once (see the module doc).
#[derive(Debug)]
pub(crate) struct WriteBehind {
    file: File,
    written_bytes: u64,
    advised_at_bytes: u64,
}

impl WriteBehind {
    /// Writes `file` from its start.
    pub(crate) fn new(file: File) -> Self {
        Self {
            file,
            written_bytes: 0,
            advised_at_bytes: 0,
        }
    }

    fn advise(&mut self) {
        let from = self
            .written_bytes
            .saturating_sub(ADVISED_WINDOWS * WINDOW_BYTES);
        // Advice: an error (a file system without it) changes nothing that is written.
        let _ = posix_fadvise(
            &self.file,
            from as i64,
            (self.written_bytes - from) as i64,
            PosixFadviseAdvice::POSIX_FADV_DONTNEED,
        );
        self.advised_at_bytes = self.written_bytes;
    }
}

impl Write for WriteBehind {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.file.write(buf)?;
        self.written_bytes += n as u64;
        if self.written_bytes - self.advised_at_bytes >= WINDOW_BYTES {
            self.advise();
        }
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    #[test]
    fn what_is_written_is_the_file_whatever_the_advice() {
        let dir = std::env::temp_dir().join(format!("write-behind-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.csv");
        let mut expected = Vec::new();
        {
            let mut out = io::BufWriter::with_capacity(
                64 * 1024,
                WriteBehind::new(File::create(&path).unwrap()),
            );
            // Past several windows, in pieces that do not divide them.
            let mut i = 0u64;
            while expected.len() < (4 * WINDOW_BYTES + 12_345) as usize {
                let line = format!("{i},{},{}\r\n", i * 7, i as f64 / 3.0);
                out.write_all(line.as_bytes()).unwrap();
                expected.extend_from_slice(line.as_bytes());
                i += 1;
            }
            out.flush().unwrap();
            assert!(out.get_ref().advised_at_bytes >= 3 * WINDOW_BYTES);
        }
        let mut read = Vec::new();
        File::open(&path).unwrap().read_to_end(&mut read).unwrap();
        assert!(read == expected, "the file differs from what was written");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
