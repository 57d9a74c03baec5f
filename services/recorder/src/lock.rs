//! One recorder per recording: [`RecordingLock`] is an exclusive `flock(LOCK_EX |
//! LOCK_NB)` on `<out>.lock` (`drive.mcap` → `drive.mcap.lock`), taken before the first
//! file is opened and held until the recorder ends, so that a second recorder given the
//! same `--out` is refused at once instead of writing into the same segments.
//!
//! The kernel releases an flock when its holder's last descriptor closes, whatever kills
//! it: the lock file a killed recorder leaves (with its dead PID) is simply taken over.
//! The holder writes its PID into the file, which is what a refused recorder reports. On
//! a clean end the holder removes the file while it still holds the lock; a recorder that
//! opened the old file meanwhile finds, after locking, that the path no longer names the
//! file it locked, and tries again (a bounded number of times).

use crate::error::RecorderError;
use nix::fcntl::{Flock, FlockArg};
use std::fs::File;
use std::io::{Read, Seek, Write};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Attempts at a lock file that is removed under us (each attempt finds a new one).
const ATTEMPTS: usize = 8;

/// The lock of one recording; released (and its file removed) when dropped.
#[derive(Debug)]
pub struct RecordingLock {
    path: PathBuf,
    lock: Option<Flock<File>>,
}

/// `<out>.lock`.
pub fn lock_path(out: &Path) -> PathBuf {
    let mut name = out.as_os_str().to_owned();
    name.push(".lock");
    PathBuf::from(name)
}

impl RecordingLock {
    /// Takes the lock of the recording `out`, or says who holds it.
    pub fn acquire(out: &Path) -> Result<Self, RecorderError> {
        let path = lock_path(out);
        let io = |what, source| RecorderError::Io {
            what,
            path: path.clone(),
            source,
        };
        for _ in 0..ATTEMPTS {
            let file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(|e| io("cannot open the lock", e))?;
            let mut locked = match Flock::lock(file, FlockArg::LockExclusiveNonblock) {
                Ok(l) => l,
                Err((mut file, nix::errno::Errno::EWOULDBLOCK)) => {
                    let mut text = String::new();
                    let _ = file.read_to_string(&mut text);
                    let holder = text
                        .trim()
                        .parse::<u32>()
                        .map(|pid| format!(" (PID {pid})"))
                        .unwrap_or_default();
                    return Err(RecorderError::Locked {
                        out: out.to_path_buf(),
                        holder,
                        lock: path.clone(),
                    });
                }
                Err((_, errno)) => {
                    return Err(io("cannot lock", std::io::Error::from(errno)));
                }
            };
            // Still the file at `path`? (Its holder may have removed it before we locked.)
            let same = match (locked.metadata(), std::fs::metadata(&path)) {
                (Ok(mine), Ok(there)) => mine.ino() == there.ino() && mine.dev() == there.dev(),
                _ => false,
            };
            if !same {
                continue;
            }
            locked
                .set_len(0)
                .map_err(|e| io("cannot write the lock", e))?;
            locked
                .rewind()
                .map_err(|e| io("cannot write the lock", e))?;
            writeln!(locked, "{}", std::process::id())
                .map_err(|e| io("cannot write the lock", e))?;
            return Ok(Self {
                path,
                lock: Some(locked),
            });
        }
        Err(io(
            "cannot lock",
            std::io::Error::other("the lock file kept being replaced"),
        ))
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RecordingLock {
    fn drop(&mut self) {
        // Removed while held: whoever opens it next finds it gone and starts again.
        let _ = std::fs::remove_file(&self.path);
        drop(self.lock.take());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_the_same_recording_is_refused_naming_the_holder() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("drive.mcap");
        let first = RecordingLock::acquire(&out).unwrap();
        let e = RecordingLock::acquire(&out).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("another recorder")
                && text.contains(&format!("(PID {})", std::process::id()))
                && text.contains("drive.mcap.lock"),
            "{text}"
        );
        assert!(e.is_usage());
        drop(first);
        assert!(!lock_path(&out).exists(), "removed at the end");
        RecordingLock::acquire(&out).unwrap();
    }

    #[test]
    fn a_lock_file_left_by_a_dead_recorder_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("drive.mcap");
        // What a killed recorder leaves: the file with its PID, and no lock on it.
        std::fs::write(lock_path(&out), "999999\n").unwrap();
        let lock = RecordingLock::acquire(&out).unwrap();
        let text = std::fs::read_to_string(lock.path()).unwrap();
        assert_eq!(text.trim(), std::process::id().to_string());
    }
}
