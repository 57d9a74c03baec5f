//! How the tools that talk to a running loop (`skyloop list`, `top`, `law status`,
//! `law swap`) find its iceoryx2 root and become able to open it, so that they work the
//! same from a developer's shell and as root on a host where the loop runs under systemd
//! (user `skyloop`, root `/run/skyloop`: configs/systemd/), and never wait for a timeout
//! when they cannot. It is the client's side of [`super::ipc_root`]'s StrictModes rule,
//! here so that the law client ([`crate::law_control::operator`]) and the telemetry view
//! share it.
//!
//! 1. The root: `SKYLOOP_IPC_ROOT` when it is set. Unset, iceoryx2's default
//!    (`/tmp/iceoryx2`) — unless the loop asked for (or, with no instance named, any loop)
//!    runs only under the systemd units' root, which is then used, said on the
//!    diagnostics writer and exported to `SKYLOOP_IPC_ROOT` for the rest of the process.
//! 2. The user: iceoryx2's files are their creator's (0600) and the root's StrictModes rule
//!    admits only its owner, so a tool must run as the root's owner. Run as root, the
//!    process becomes that user (its groups, then its gid and uid, for good) before it
//!    opens anything — what `sudo -u skyloop` would do — and says so; anything it creates
//!    under the root is then the services' own, so they can still audit and reclaim it.
//!    Any other user is refused at once, in one line that says what to run instead.

use super::claim::{running_instances, RunningInstance};
use super::ipc_root::{IpcRoot, DEFAULT_IPC_ROOT, IPC_ROOT_ENV};
use super::{our_uid, user_name, GuardError};
use std::io::Write;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// The iceoryx2 root of the systemd units (`Environment=SKYLOOP_IPC_ROOT=/run/skyloop`).
pub const SYSTEMD_IPC_ROOT: &str = "/run/skyloop";

/// Why a loop's root cannot be reached.
#[derive(Debug, thiserror::Error)]
pub enum ReachError {
    /// `SKYLOOP_IPC_ROOT` is unusable, or the instances cannot be listed.
    #[error(transparent)]
    Guard(#[from] GuardError),
    /// The instances under the root cannot be listed.
    #[error("cannot list the instances under {}", .root.display())]
    List {
        /// The root.
        root: PathBuf,
        /// Why not (boxed: a guard error is large).
        #[source]
        source: Box<GuardError>,
    },
    /// The root cannot be looked at.
    #[error("cannot look at {}", .root.display())]
    Look {
        /// The root.
        root: PathBuf,
        /// Why not.
        #[source]
        source: std::io::Error,
    },
    /// The root is another user's, and we are not root.
    #[error(
        "the loop's iceoryx2 root {root} belongs to {owner} (uid {owner_uid}), and iceoryx2 \
         lets only its owner open the loop's services: run this as root (`sudo skyloop …`, \
         which switches to {owner}) or as {owner} (`sudo -u {owner} env {env}={root} \
         skyloop …`)",
        root = .root.display(),
        env = IPC_ROOT_ENV
    )]
    ForeignRoot {
        /// The root.
        root: PathBuf,
        /// Its owner's name.
        owner: String,
        /// Its owner's uid.
        owner_uid: u32,
    },
    /// Root could not become the root's owner.
    #[error(
        "cannot switch to {owner} (uid {owner_uid}), the owner of the loop's iceoryx2 root {}",
        .root.display()
    )]
    Switch {
        /// The root.
        root: PathBuf,
        /// Its owner's name.
        owner: String,
        /// Its owner's uid.
        owner_uid: u32,
        /// Which step failed.
        #[source]
        source: SwitchError,
    },
}

/// The step of becoming another user that failed.
#[derive(Debug, thiserror::Error)]
pub enum SwitchError {
    /// The user's name holds a NUL.
    #[error("the user's name")]
    Name(#[source] std::ffi::NulError),
    /// A system call failed.
    #[error("{call}")]
    Call {
        /// `initgroups`, `setgroups`, `setgid` or `setuid`.
        call: &'static str,
        /// Its error.
        #[source]
        source: nix::Error,
    },
    /// The ids did not change, or root could be regained.
    #[error("the switch did not take")]
    DidNotTake,
}

/// The iceoryx2 root a tool uses, once it may open it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reached {
    /// The root directory.
    pub root: PathBuf,
    /// What to tell a user who finds no loop there (another root that cannot be read).
    pub hint: Option<String>,
}

impl Reached {
    /// The instances running under the root (a claim held).
    pub fn running(&self) -> Result<Vec<RunningInstance>, ReachError> {
        running_instances(&self.root).map_err(|source| ReachError::List {
            root: self.root.clone(),
            source: Box::new(source),
        })
    }

    /// `no skyloop instance is running under ROOT` (or that the instance asked for is not),
    /// with the hint.
    pub fn nothing_runs(&self, instance: Option<&str>) -> String {
        let what = match instance {
            Some(i) => format!("instance `{i}` is not running"),
            None => "no skyloop instance is running".to_string(),
        };
        let mut line = format!("{what} under {}", self.root.display());
        if let Some(hint) = &self.hint {
            line.push_str("; ");
            line.push_str(hint);
        }
        line
    }
}

/// Finds the root of the loop `instance` (any loop for `None`) and makes this process able
/// to open it (module documentation); what it chose or became is said on `diagnostics`
/// (standard error for a tool). Call before anything opens iceoryx2, and before the
/// process starts threads.
pub fn reach(instance: Option<&str>, diagnostics: &mut dyn Write) -> Result<Reached, ReachError> {
    let env = IpcRoot::from_env()?;
    let (root, hint) = if env.is_explicit() {
        (env.path().to_path_buf(), None)
    } else {
        choose_default(instance, diagnostics)
    };
    become_owner(&root, diagnostics)?;
    Ok(Reached { root, hint })
}

/// One line on `diagnostics`; a failure to write it is ignored (nowhere left to say it).
fn say(diagnostics: &mut dyn Write, line: std::fmt::Arguments<'_>) {
    let _ = writeln!(diagnostics, "{line}");
    let _ = diagnostics.flush();
}

/// With `SKYLOOP_IPC_ROOT` unset: iceoryx2's default, or the systemd units' root when the
/// loop runs only there (then exported to `SKYLOOP_IPC_ROOT`).
fn choose_default(
    instance: Option<&str>,
    diagnostics: &mut dyn Write,
) -> (PathBuf, Option<String>) {
    let default = PathBuf::from(DEFAULT_IPC_ROOT);
    if runs_under(&default, instance).unwrap_or(false) {
        return (default, None);
    }
    let systemd = Path::new(SYSTEMD_IPC_ROOT);
    if !systemd.is_dir() {
        return (default, None);
    }
    match runs_under(systemd, instance) {
        Ok(true) => {
            // Before any thread: the services' children and iceoryx2 read it from here on.
            std::env::set_var(IPC_ROOT_ENV, SYSTEMD_IPC_ROOT);
            say(
                diagnostics,
                format_args!(
                    "skyloop: no loop under {DEFAULT_IPC_ROOT}; using {SYSTEMD_IPC_ROOT}, the \
                     systemd units' root (set {IPC_ROOT_ENV} to choose)"
                ),
            );
            (systemd.to_path_buf(), None)
        }
        Ok(false) => (default, None),
        Err(_) => (
            default,
            Some(format!(
                "{SYSTEMD_IPC_ROOT} (the systemd units' root) is not readable by you: run as \
                 root (`sudo skyloop …`) or as its owner (`sudo -u {} env \
                 {IPC_ROOT_ENV}={SYSTEMD_IPC_ROOT} skyloop …`)",
                owner_name(systemd)
            )),
        ),
    }
}

/// True when `instance` (any instance for `None`) holds a claim under `root`.
fn runs_under(root: &Path, instance: Option<&str>) -> Result<bool, GuardError> {
    let running = running_instances(root)?;
    Ok(match instance {
        Some(name) => running.iter().any(|r| r.instance == name),
        None => !running.is_empty(),
    })
}

fn owner_name(path: &Path) -> String {
    std::fs::metadata(path)
        .map(|m| user_name(m.uid()))
        .unwrap_or_else(|_| "its owner".into())
}

/// Makes this process the owner of `root` when it is another user's: root switches to that
/// user for good; anyone else is refused with what to run instead. A missing root (no loop
/// ran there yet) is left to the tool.
fn become_owner(root: &Path, diagnostics: &mut dyn Write) -> Result<(), ReachError> {
    let meta = match std::fs::metadata(root) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(source) => {
            return Err(ReachError::Look {
                root: root.to_path_buf(),
                source,
            })
        }
    };
    let (owner_uid, us) = (meta.uid(), our_uid());
    if owner_uid == us {
        return Ok(());
    }
    let owner = user_name(owner_uid);
    if us != 0 {
        return Err(ReachError::ForeignRoot {
            root: root.to_path_buf(),
            owner,
            owner_uid,
        });
    }
    if let Err(source) = switch_user(owner_uid, meta.gid()) {
        return Err(ReachError::Switch {
            root: root.to_path_buf(),
            owner,
            owner_uid,
            source,
        });
    }
    say(
        diagnostics,
        format_args!(
            "skyloop: running as {owner} (uid {owner_uid}), the owner of {}, as the loop's \
             services do",
            root.display()
        ),
    );
    Ok(())
}

/// setgroups (the user's, or none), setgid, setuid: root gives up its privileges for good.
fn switch_user(uid: u32, dir_gid: u32) -> Result<(), SwitchError> {
    use nix::unistd::{Gid, Uid, User};
    let call = |call: &'static str| move |source| SwitchError::Call { call, source };
    let user = User::from_uid(Uid::from_raw(uid)).ok().flatten();
    let gid = user
        .as_ref()
        .map(|u| u.gid)
        .unwrap_or(Gid::from_raw(dir_gid));
    match &user {
        Some(u) => {
            let name = std::ffi::CString::new(u.name.as_bytes()).map_err(SwitchError::Name)?;
            nix::unistd::initgroups(&name, gid).map_err(call("initgroups"))?;
        }
        None => nix::unistd::setgroups(&[]).map_err(call("setgroups"))?,
    }
    nix::unistd::setgid(gid).map_err(call("setgid"))?;
    nix::unistd::setuid(Uid::from_raw(uid)).map_err(call("setuid"))?;
    if nix::unistd::geteuid().as_raw() != uid || nix::unistd::setuid(Uid::from_raw(0)).is_ok() {
        return Err(SwitchError::DidNotTake);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_runs_names_the_instance_the_root_and_the_hint() {
        let reached = Reached {
            root: PathBuf::from("/tmp/iceoryx2"),
            hint: None,
        };
        assert_eq!(
            reached.nothing_runs(None),
            "no skyloop instance is running under /tmp/iceoryx2"
        );
        let hinted = Reached {
            hint: Some("look elsewhere".into()),
            ..reached
        };
        assert_eq!(
            hinted.nothing_runs(Some("car")),
            "instance `car` is not running under /tmp/iceoryx2; look elsewhere"
        );
    }
}
