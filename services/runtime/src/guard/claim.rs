//! One process per role of an instance: the plant, the observer, the controller, and the
//! supervising `skyloop run` each take an exclusive claim before they touch iceoryx2, so
//! that a second loop — or a second copy of any one service — under the same instance name
//! is refused at once instead of joining the running loop's topics and corrupting them.
//!
//! A claim is an `flock(LOCK_EX | LOCK_NB)` on `<root>/<prefix>claim_<role>.lock`. The
//! kernel releases it when the holder's last descriptor closes, whatever kills it, so a
//! claim left by a crashed process is taken over without clean-up. After locking, the
//! holder writes its PID, its command line and the time into the file, which is what a
//! refused process reports. The lock file itself stays (removing it would race with a
//! process that opened it but has not locked it yet); [`remove_unheld`] deletes it only
//! while holding its lock, and the taker re-checks that the path still names the file it
//! locked.

use super::{GuardError, PathProblem};
use nix::fcntl::{Flock, FlockArg};
use std::fs::File;
use std::io::{Read, Seek, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

/// The roles that can be claimed.
pub const ROLES: [&str; 4] = ["run", "plant", "observer", "controller"];

/// What a lock file says about its holder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holder {
    /// Process id.
    pub pid: u32,
    /// Its command line (lossy, cut).
    pub command: String,
    /// When it took the claim, seconds since the Unix epoch.
    pub since_unix_s: u64,
}

impl Holder {
    /// `skyloop-plant --instance dup …, since 2026-12-16T22:13:05Z`.
    pub fn describe(&self) -> String {
        format!("`{}`, since {}", self.command, utc_text(self.since_unix_s))
    }

    fn parse(text: &str) -> Option<Self> {
        let mut pid = None;
        let mut command = String::new();
        let mut since = 0;
        for line in text.lines() {
            if let Some(v) = line.strip_prefix("pid ") {
                pid = v.trim().parse().ok();
            } else if let Some(v) = line.strip_prefix("command ") {
                command = v.to_string();
            } else if let Some(v) = line.strip_prefix("since_unix_s ") {
                since = v.trim().parse().unwrap_or(0);
            }
        }
        Some(Self {
            pid: pid?,
            command,
            since_unix_s: since,
        })
    }

    fn of_this_process() -> Self {
        let command = super::live_nodes::command_line("self").unwrap_or_default();
        Self {
            pid: std::process::id(),
            command,
            since_unix_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
        }
    }
}

/// A held claim; released when dropped (or when the process dies).
#[derive(Debug)]
pub struct Claim {
    _lock: Flock<File>,
    path: PathBuf,
    role: String,
}

impl Claim {
    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The role held.
    pub fn role(&self) -> &str {
        &self.role
    }
}

/// The lock file of `role` for the iceoryx2 prefix `prefix` under `root`.
pub fn lock_path(root: &Path, prefix: &str, role: &str) -> PathBuf {
    root.join(format!("{prefix}claim_{role}.lock"))
}

/// Takes the claim of `role` for `instance` (iceoryx2 prefix `prefix`) in `root`, or says
/// who holds it. Never blocks.
pub fn acquire(root: &Path, instance: &str, prefix: &str, role: &str) -> Result<Claim, GuardError> {
    let path = lock_path(root, prefix, role);
    let io = |io_error| GuardError::Io {
        path: path.clone(),
        io_error,
    };
    // A lock file removed between our open and our lock is not a claim: retry on a fresh
    // one (bounded: each retry needs another process to delete the file in between).
    for _ in 0..8 {
        let file = open_lock_file(&path, instance)?;
        let mut locked = match Flock::lock(file, FlockArg::LockExclusiveNonblock) {
            Ok(l) => l,
            Err((mut file, nix::errno::Errno::EWOULDBLOCK)) => {
                return Err(GuardError::Claimed {
                    instance: instance.to_string(),
                    role: role.to_string(),
                    holder: read_holder(&mut file),
                    lock: path,
                })
            }
            Err((_, errno)) => return Err(io(std::io::Error::from(errno))),
        };
        if !still_named(&locked, &path) {
            continue;
        }
        let holder = Holder::of_this_process();
        let text = format!(
            "pid {}\ncommand {}\nsince_unix_s {}\nrole {role}\n",
            holder.pid, holder.command, holder.since_unix_s
        );
        locked.set_len(0).map_err(io)?;
        locked.rewind().map_err(io)?;
        locked.write_all(text.as_bytes()).map_err(io)?;
        return Ok(Claim {
            _lock: locked,
            path,
            role: role.to_string(),
        });
    }
    Err(io(std::io::Error::other(
        "the lock file kept being replaced while it was taken",
    )))
}

/// Who holds the claim of `role`, without taking it: `None` when nobody does.
pub fn holder(root: &Path, prefix: &str, role: &str) -> Result<Option<Holder>, GuardError> {
    let path = lock_path(root, prefix, role);
    let file = match File::open(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(io_error) => return Err(GuardError::Io { path, io_error }),
    };
    match Flock::lock(file, FlockArg::LockSharedNonblock) {
        Ok(_) => Ok(None),
        Err((mut file, nix::errno::Errno::EWOULDBLOCK)) => {
            Ok(Some(read_holder(&mut file).unwrap_or(Holder {
                pid: 0,
                command: String::new(),
                since_unix_s: 0,
            })))
        }
        Err((_, errno)) => Err(GuardError::Io {
            path,
            io_error: errno.into(),
        }),
    }
}

/// The first role of [`ROLES`] someone holds, with its holder.
pub fn any_holder(root: &Path, prefix: &str) -> Result<Option<(String, Holder)>, GuardError> {
    for role in ROLES {
        if let Some(h) = holder(root, prefix, role)? {
            return Ok(Some((role.to_string(), h)));
        }
    }
    Ok(None)
}

/// A running instance found under an IPC root: the roles whose claims are held now.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunningInstance {
    /// The instance name.
    pub instance: String,
    /// The held claims, in [`ROLES`] order, with their holders.
    pub roles: Vec<(String, Holder)>,
}

/// Every instance under `root` with at least one held claim (a process of it alive), by
/// name. Lock files nobody holds (left by stopped instances) are not listed.
pub fn running_instances(root: &Path) -> Result<Vec<RunningInstance>, GuardError> {
    let entries = match std::fs::read_dir(root) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(io_error) => {
            return Err(GuardError::Io {
                path: root.to_path_buf(),
                io_error,
            })
        }
    };
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| instance_of_lock_file(&e.file_name().to_string_lossy()))
        .collect();
    names.sort();
    names.dedup();
    let mut running = Vec::new();
    for instance in names {
        let prefix = format!("skyloop_{instance}_");
        let mut roles = Vec::new();
        for role in ROLES {
            if let Some(h) = holder(root, &prefix, role)? {
                roles.push((role.to_string(), h));
            }
        }
        if !roles.is_empty() {
            running.push(RunningInstance { instance, roles });
        }
    }
    Ok(running)
}

/// The instance of a claim's lock file name (`skyloop_<instance>_claim_<role>.lock`).
fn instance_of_lock_file(name: &str) -> Option<String> {
    let rest = name.strip_prefix("skyloop_")?.strip_suffix(".lock")?;
    let (instance, role) = rest.rsplit_once("_claim_")?;
    (ROLES.contains(&role) && !instance.is_empty()).then(|| instance.to_string())
}

/// Removes the lock files of the prefix that nobody holds (taking each lock first, so
/// that no holder loses its file). Returns how many were removed.
pub fn remove_unheld(root: &Path, prefix: &str) -> usize {
    let mut removed = 0;
    for role in ROLES {
        let path = lock_path(root, prefix, role);
        let Ok(file) = File::open(&path) else {
            continue;
        };
        if let Ok(lock) = Flock::lock(file, FlockArg::LockExclusiveNonblock) {
            if still_named(&lock, &path) && std::fs::remove_file(&path).is_ok() {
                removed += 1;
            }
        }
    }
    removed
}

/// Opens (creating) the lock file without following a symlink; refuses a file that is not
/// ours or not a regular file.
fn open_lock_file(path: &Path, instance: &str) -> Result<File, GuardError> {
    let file = File::options()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o600)
        .custom_flags(nix::libc::O_NOFOLLOW | nix::libc::O_NONBLOCK | nix::libc::O_CLOEXEC)
        .open(path)
        .map_err(|io_error| {
            if io_error.raw_os_error() == Some(nix::libc::ELOOP) {
                GuardError::UntrustedFile {
                    instance: instance.to_string(),
                    path: path.to_path_buf(),
                    problem: PathProblem::WrongKind {
                        found: "a symlink",
                        expected: "a regular file",
                    },
                }
            } else {
                GuardError::Io {
                    path: path.to_path_buf(),
                    io_error,
                }
            }
        })?;
    let meta = file.metadata().map_err(|io_error| GuardError::Io {
        path: path.to_path_buf(),
        io_error,
    })?;
    let untrusted = |problem| GuardError::UntrustedFile {
        instance: instance.to_string(),
        path: path.to_path_buf(),
        problem,
    };
    if !meta.file_type().is_file() {
        return Err(untrusted(PathProblem::WrongKind {
            found: super::kind_of(&meta.file_type()),
            expected: "a regular file",
        }));
    }
    let us = super::our_uid();
    if meta.uid() != us {
        return Err(untrusted(PathProblem::ForeignOwner {
            owner_uid: meta.uid(),
            our_uid: us,
        }));
    }
    Ok(file)
}

/// True when `path` still names the file behind `file` (same device and inode).
fn still_named(file: &File, path: &Path) -> bool {
    match (file.metadata(), std::fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

fn read_holder(file: &mut File) -> Option<Holder> {
    let mut text = String::new();
    file.rewind().ok()?;
    file.take(4096).read_to_string(&mut text).ok()?;
    Holder::parse(&text)
}

/// `YYYY-MM-DDTHH:MM:SSZ` of a Unix time (civil-from-days, proleptic Gregorian).
pub fn utc_text(unix_s: u64) -> String {
    let days = (unix_s / 86_400) as i64;
    let secs = unix_s % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("skyloop-claim-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn running_instances_are_those_with_a_held_claim() {
        let root = scratch("running");
        let a = acquire(&root, "loop_a", "skyloop_loop_a_", "plant").unwrap();
        let b = acquire(&root, "b", "skyloop_b_", "controller").unwrap();
        std::fs::write(root.join("skyloop_gone_claim_plant.lock"), "pid 1\n").unwrap();
        std::fs::write(root.join("unrelated.lock"), "").unwrap();
        let found = running_instances(&root).unwrap();
        let names: Vec<_> = found.iter().map(|r| r.instance.as_str()).collect();
        assert_eq!(names, ["b", "loop_a"]);
        assert_eq!(found[1].roles[0].0, "plant");
        assert_eq!(found[1].roles[0].1.pid, std::process::id());
        drop(a);
        let names: Vec<_> = running_instances(&root)
            .unwrap()
            .into_iter()
            .map(|r| r.instance)
            .collect();
        assert_eq!(names, ["b"]);
        drop(b);
        assert!(running_instances(&root.join("absent")).unwrap().is_empty());
        assert_eq!(instance_of_lock_file("skyloop_x_claim_bogus.lock"), None);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_second_claim_is_refused_naming_the_holder_and_taken_once_released() {
        let root = scratch("twice");
        let first = acquire(&root, "dup", "skyloop_dup_", "plant").unwrap();
        let e = acquire(&root, "dup", "skyloop_dup_", "plant").unwrap_err();
        let text = e.to_string();
        assert!(text.contains("instance `dup` is already in use"), "{text}");
        assert!(text.contains("its plant is held by"), "{text}");
        assert!(
            text.contains(&format!("PID {}", std::process::id())),
            "{text}"
        );
        match &e {
            GuardError::Claimed { holder, .. } => {
                assert_eq!(holder.as_ref().unwrap().pid, std::process::id())
            }
            other => panic!("{other:?}"),
        }
        // Other roles and other instances are independent.
        let _observer = acquire(&root, "dup", "skyloop_dup_", "observer").unwrap();
        let _other = acquire(&root, "other", "skyloop_other_", "plant").unwrap();
        assert_eq!(
            holder(&root, "skyloop_dup_", "plant").unwrap().unwrap().pid,
            std::process::id()
        );
        drop(first);
        assert_eq!(holder(&root, "skyloop_dup_", "plant").unwrap(), None);
        let again = acquire(&root, "dup", "skyloop_dup_", "plant").unwrap();
        assert_eq!(again.role(), "plant");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_dead_holders_claim_is_taken_over() {
        let root = scratch("dead");
        // A child process takes the claim and is killed.
        let lock = lock_path(&root, "skyloop_d_", "controller");
        let mut child = std::process::Command::new("flock")
            .args(["--exclusive", "--no-fork"])
            .arg(&lock)
            .arg("sleep")
            .arg("30")
            .spawn()
            .expect("flock(1) from util-linux");
        // Wait until the child holds it (bounded: 5 s of 10 ms polls).
        for _ in 0..500 {
            if holder(&root, "skyloop_d_", "controller").unwrap().is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert!(acquire(&root, "d", "skyloop_d_", "controller").is_err());
        child.kill().unwrap();
        child.wait().unwrap();
        let claim = acquire(&root, "d", "skyloop_d_", "controller").unwrap();
        let text = std::fs::read_to_string(claim.path()).unwrap();
        assert!(
            text.starts_with(&format!("pid {}\n", std::process::id())),
            "{text}"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn unheld_lock_files_are_removed_held_ones_kept() {
        let root = scratch("remove");
        let held = acquire(&root, "r", "skyloop_r_", "plant").unwrap();
        drop(acquire(&root, "r", "skyloop_r_", "observer").unwrap());
        assert_eq!(remove_unheld(&root, "skyloop_r_"), 1);
        assert!(held.path().exists());
        assert!(!lock_path(&root, "skyloop_r_", "observer").exists());
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_symlink_as_lock_file_is_refused() {
        let root = scratch("symlink");
        std::os::unix::fs::symlink("/etc/passwd", lock_path(&root, "skyloop_s_", "plant")).unwrap();
        let e = acquire(&root, "s", "skyloop_s_", "plant")
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a symlink"), "{e}");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn times_are_written_in_utc() {
        assert_eq!(utc_text(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_text(1_797_456_785), "2026-12-16T21:33:05Z");
    }
}
