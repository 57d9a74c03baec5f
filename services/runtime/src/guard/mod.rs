//! What keeps a loop instance to itself (issue 12): before a process touches iceoryx2 it
//! checks the ground it stands on, and a service takes its instance's claim.
//!
//! - [`ipc_root`]: which directory iceoryx2 keeps its node and service files in, and the
//!   StrictModes rule for it (as sshd checks a home directory): owned by us, writable by
//!   nobody else; every directory above it owned by us or root and writable by others only
//!   with the sticky bit (as /tmp is).
//! - [`file_audit`]: every file that already carries the instance's names — in /dev/shm and
//!   in the root — must be ours and of the kind iceoryx2 makes (a regular file, or a socket
//!   for an event service). Another user's file, a FIFO or a symlink under our names is
//!   refused with its path, before iceoryx2 opens it (opening a FIFO blocks for ever).
//! - [`claim`]: one process per role and instance, by an `flock` on a lock file in the root
//!   that dies with its holder; a second copy is refused at once, naming the holder's PID.
//! - [`live_nodes`]: who keeps an instance in use without a claim — its live iceoryx2
//!   nodes, named by process (PID, command line), for `skyloop cleanup`'s refusal.
//! - [`reach`]: how a tool beside a running loop finds its root and becomes able to open
//!   it (the root's owner, when it runs as root).
//! - [`startup`]: a deadline for the whole start-up, so that whatever still blocks inside
//!   iceoryx2 ends the process with an error naming what it was doing.

pub mod claim;
pub mod file_audit;
pub mod ipc_root;
pub mod live_nodes;
pub mod reach;
pub mod startup;

use std::path::PathBuf;

/// What is wrong with a path a process was about to use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PathProblem {
    /// Owned by another user.
    ForeignOwner {
        /// The owner's uid.
        owner_uid: u32,
        /// Our effective uid.
        our_uid: u32,
    },
    /// Writable by users other than its owner.
    WritableByOthers {
        /// The permission bits.
        mode: u32,
    },
    /// Not the kind of file expected there.
    WrongKind {
        /// What it is (`a FIFO`, `a symlink`, `a directory`, …).
        found: &'static str,
        /// What was expected.
        expected: &'static str,
    },
    /// It does not exist (and is not created by us).
    Missing,
    /// The path cannot be used by iceoryx2 (not absolute, not UTF-8, too long).
    Unusable(String),
}

impl std::fmt::Display for PathProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PathProblem::ForeignOwner { owner_uid, our_uid } => write!(
                f,
                "owned by {} (uid {owner_uid}), not by you ({}, uid {our_uid})",
                user_name(*owner_uid),
                user_name(*our_uid)
            ),
            PathProblem::WritableByOthers { mode } => {
                write!(f, "writable by other users (mode {:04o})", mode & 0o7777)
            }
            PathProblem::WrongKind { found, expected } => {
                write!(f, "is {found}, not {expected}")
            }
            PathProblem::Missing => write!(f, "does not exist"),
            PathProblem::Unusable(why) => write!(f, "{why}"),
        }
    }
}

/// Why a process may not use an instance (see the module documentation).
#[derive(Debug, thiserror::Error)]
pub enum GuardError {
    /// The iceoryx2 root directory (or a directory above it) fails the StrictModes rule.
    #[error("iceoryx2 root {}: {problem}{}", path.display(), root_advice(problem))]
    UnsafeRoot {
        /// The offending directory (the root or one above it).
        path: PathBuf,
        /// What is wrong.
        problem: PathProblem,
    },
    /// The value of `SKYLOOP_IPC_ROOT` is not usable.
    #[error("{variable}=`{value}`: {reason}")]
    InvalidRootVariable {
        /// The variable.
        variable: &'static str,
        /// Its value.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A file under the instance's names that the instance cannot trust.
    #[error(
        "{}: {problem}: a file under the names of instance `{instance}` that skyloop did not \
         make; remove it (as its owner or root) or choose another --instance",
        path.display()
    )]
    UntrustedFile {
        /// The instance.
        instance: String,
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        problem: PathProblem,
    },
    /// Another process holds the role's claim.
    #[error("{}", claimed_message(instance, role, holder, lock))]
    Claimed {
        /// The instance.
        instance: String,
        /// The role (`plant`, `observer`, `controller`, `run`).
        role: String,
        /// Who holds it, as far as its lock file tells.
        holder: Option<claim::Holder>,
        /// The lock file.
        lock: PathBuf,
    },
    /// A file-system operation failed.
    #[error("{}: {io_error}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The OS error (part of the message, not a separate cause: `{:#}` prints it once).
        io_error: std::io::Error,
    },
}

fn root_advice(problem: &PathProblem) -> &'static str {
    match problem {
        PathProblem::ForeignOwner { .. } => {
            "; run as its owner, or set SKYLOOP_IPC_ROOT to a directory of your own \
             (e.g. `mkdir -m 700 ~/.skyloop-ipc`)"
        }
        PathProblem::WritableByOthers { .. } => {
            "; another user could plant files under the loop's names: `chmod go-w` it, \
             or set SKYLOOP_IPC_ROOT to a directory of your own"
        }
        _ => "",
    }
}

fn claimed_message(
    instance: &str,
    role: &str,
    holder: &Option<claim::Holder>,
    lock: &std::path::Path,
) -> String {
    let who = match holder {
        Some(h) => format!("PID {} ({})", h.pid, h.describe()),
        None => "a process that has not written its PID yet".to_string(),
    };
    format!(
        "instance `{instance}` is already in use: its {role} is held by {who}; stop that loop \
         first or choose another --instance (claim {})",
        lock.display()
    )
}

/// The name of user `uid` from /etc/passwd, or `uid N`.
pub fn user_name(uid: u32) -> String {
    nix::unistd::User::from_uid(nix::unistd::Uid::from_raw(uid))
        .ok()
        .flatten()
        .map(|u| u.name)
        .unwrap_or_else(|| format!("uid {uid}"))
}

/// Our effective uid.
pub fn our_uid() -> u32 {
    nix::unistd::geteuid().as_raw()
}

/// The kind of a file, for messages.
fn kind_of(file_type: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if file_type.is_symlink() {
        "a symlink"
    } else if file_type.is_dir() {
        "a directory"
    } else if file_type.is_fifo() {
        "a FIFO"
    } else if file_type.is_socket() {
        "a socket"
    } else if file_type.is_block_device() || file_type.is_char_device() {
        "a device"
    } else {
        "a regular file"
    }
}
