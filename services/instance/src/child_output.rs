//! The output of the processes a run of an instance starts (`skyloop run`), on the
//! supervisor's standard error, each line prefixed with the name of the process that
//! wrote it (`plant     │ …`, `controller│ …`), so that the three services' (and the
//! recorder's) logs can be told apart.
//!
//! A child's standard output and standard error go to one pipe (neither carries data: the
//! services write their summaries to files, `--summary`), read by a thread of its own
//! that never stops reading — a child never stalls on a full pipe while this process
//! lives, even when our stderr is closed (the lines are then dropped). Each line reaches
//! stderr whole, in one write under stderr's lock, so lines of two children (or of the
//! CLI's own messages) never mix; a line longer than [`MAX_LINE_BYTES`] is cut into
//! several. Under `--json` standard output keeps the document alone: nothing of the
//! children goes there. At the end of the run [`Forwarder::finish`] waits for the last
//! line (the pipe's end of file, once the child has exited) before the CLI goes on.

use std::io::{self, Read, Write};
use std::os::fd::OwnedFd;
use std::process::{Command, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Width of the name column: the longest name, `controller`.
pub const LABEL_WIDTH: usize = 10;

/// Longest line forwarded whole, bytes; a longer one is cut into lines this long.
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// How long [`Forwarder::finish`] waits for a child's output to end after the child has
/// exited (its pipe stays open only while some process it started still holds it).
pub const DRAIN_GRACE: Duration = Duration::from_secs(5);

/// `label` padded to [`LABEL_WIDTH`], then `│ `: what starts every forwarded line.
pub fn prefix(label: &str) -> String {
    format!("{label:<LABEL_WIDTH$}│ ")
}

/// The thread that forwards one child's output.
pub struct Forwarder {
    label: &'static str,
    thread: JoinHandle<()>,
}

/// Sends `command`'s standard output and error into a pipe and starts the thread that
/// forwards its lines to standard error under `label`. Call it before spawning the
/// child, and drop `command` once the child is spawned: its copy of the pipe's write end
/// would keep the end of file from coming.
pub fn forward(command: &mut Command, label: &'static str) -> io::Result<Forwarder> {
    let read = attach(command)?;
    let prefix = prefix(label);
    let thread = std::thread::Builder::new()
        .name(format!("out-{label}"))
        .spawn(move || {
            pump(read, prefix.as_bytes(), |line| {
                // Ignored: with stderr gone there is nowhere to say so, and the pipe must
                // still be drained.
                let _ = io::stderr().lock().write_all(line);
            })
        })?;
    Ok(Forwarder { label, thread })
}

/// Points `command`'s standard output and error at one new pipe; its read end.
fn attach(command: &mut Command) -> io::Result<std::fs::File> {
    // Close-on-exec: no other child inherits either end (a write end left in another
    // child would keep this pipe open after its own child exits).
    let (read, write) =
        nix::unistd::pipe2(nix::fcntl::OFlag::O_CLOEXEC).map_err(io::Error::from)?;
    let second: OwnedFd = write.try_clone()?;
    command
        .stdout(Stdio::from(write))
        .stderr(Stdio::from(second));
    Ok(std::fs::File::from(read))
}

impl Forwarder {
    /// Waits until the child's last line is out (end of file on its pipe), for at most
    /// [`DRAIN_GRACE`]; past that the thread is left to finish on its own, with a word on
    /// stderr. Call it once the child has exited.
    pub fn finish(self) {
        let start = Instant::now();
        while !self.thread.is_finished() {
            if start.elapsed() > DRAIN_GRACE {
                crate::warning::warn(format_args!(
                    "skyloop: the output of {} is still open {} s after it exited (a process \
                     it started holds it?); not waiting for it",
                    self.label,
                    DRAIN_GRACE.as_secs()
                ));
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = self.thread.join();
    }
}

/// Reads `input` to its end and hands `emit` each line, prefixed and ending in `\n`: a
/// last line without one gets it, and a line longer than [`MAX_LINE_BYTES`] is cut. A read
/// error ends the input as its end of file does.
pub fn pump(mut input: impl Read, prefix: &[u8], mut emit: impl FnMut(&[u8])) {
    let mut chunk = vec![0u8; 8192];
    let mut line = Vec::with_capacity(prefix.len() + 256);
    line.extend_from_slice(prefix);
    let mut out = |line: &mut Vec<u8>| {
        if line.last() != Some(&b'\n') {
            line.push(b'\n');
        }
        emit(line);
        line.truncate(prefix.len());
    };
    loop {
        let n = match input.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(_) => break,
        };
        for piece in chunk[..n].split_inclusive(|&b| b == b'\n') {
            let mut rest = piece;
            while !rest.is_empty() {
                let room = MAX_LINE_BYTES - (line.len() - prefix.len());
                let (take, after) = rest.split_at(rest.len().min(room));
                line.extend_from_slice(take);
                rest = after;
                if line.last() == Some(&b'\n') || line.len() - prefix.len() == MAX_LINE_BYTES {
                    out(&mut line);
                }
            }
        }
    }
    if line.len() > prefix.len() {
        out(&mut line);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads `chunks` one `read` each (as a pipe delivers a child's writes).
    struct Chunks(std::collections::VecDeque<Vec<u8>>);

    impl Read for Chunks {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            let Some(mut c) = self.0.pop_front() else {
                return Ok(0);
            };
            let n = c.len().min(buf.len());
            buf[..n].copy_from_slice(&c[..n]);
            if n < c.len() {
                self.0.push_front(c.split_off(n));
            }
            Ok(n)
        }
    }

    fn forwarded(chunks: &[&[u8]]) -> Vec<Vec<u8>> {
        let mut lines = Vec::new();
        let input = Chunks(chunks.iter().map(|c| c.to_vec()).collect());
        pump(input, prefix("plant").as_bytes(), |l| {
            lines.push(l.to_vec())
        });
        lines
    }

    #[test]
    fn the_names_line_up() {
        assert_eq!(prefix("plant"), "plant     │ ");
        assert_eq!(prefix("observer"), "observer  │ ");
        assert_eq!(prefix("controller"), "controller│ ");
        assert_eq!(prefix("recorder"), "recorder  │ ");
    }

    #[test]
    fn every_line_is_prefixed_whole_however_the_reads_cut_it() {
        let lines = forwarded(&[b"one\ntw", b"o\n", b"\nthr", b"ee"]);
        let p = prefix("plant");
        assert_eq!(
            lines,
            [
                format!("{p}one\n"),
                format!("{p}two\n"),
                format!("{p}\n"),
                format!("{p}three\n")
            ]
            .map(String::into_bytes)
        );
    }

    #[test]
    fn a_line_longer_than_the_limit_is_cut_and_nothing_is_lost() {
        let long = vec![b'x'; MAX_LINE_BYTES * 2 + 3];
        let mut input = long.clone();
        input.push(b'\n');
        let lines = forwarded(&[&input[..1000], &input[1000..]]);
        assert_eq!(lines.len(), 3);
        let p = prefix("plant").into_bytes();
        let mut body = Vec::new();
        for l in &lines {
            assert!(l.starts_with(&p) && l.ends_with(b"\n"));
            assert!(l.len() <= p.len() + MAX_LINE_BYTES + 1);
            body.extend_from_slice(&l[p.len()..l.len() - 1]);
        }
        assert_eq!(body, long);
    }

    #[test]
    fn nothing_comes_of_no_output() {
        assert!(forwarded(&[]).is_empty());
    }

    #[test]
    fn a_childs_stdout_stderr_and_unfinished_last_line_all_come_through_its_pipe() {
        let mut cmd = Command::new("sh");
        cmd.args(["-c", "echo out; echo err >&2; printf last"]);
        let read = attach(&mut cmd).unwrap();
        let mut child = cmd.spawn().unwrap();
        // Our copies of the write end go with the command: the child's exit is the end.
        drop(cmd);
        assert!(child.wait().unwrap().success());
        let mut lines = Vec::new();
        pump(read, b"sh | ", |l| {
            lines.push(String::from_utf8(l.to_vec()).unwrap())
        });
        assert_eq!(lines, ["sh | out\n", "sh | err\n", "sh | last\n"]);
    }
}
