//! How the commands that talk to a running loop (`skyloop list`, `top`, `law status`,
//! `law swap`) find its iceoryx2 root and become able to open it, so that they work the
//! same from a developer's shell and as root on a host where the loop runs under systemd
//! (user `skyloop`, root `/run/skyloop`: configs/systemd/), and never wait for a timeout
//! when they cannot.
//!
//! 1. The root: `SKYLOOP_IPC_ROOT` when it is set. Unset, iceoryx2's default
//!    (`/tmp/iceoryx2`) — unless the loop asked for (or, with no instance named, any loop)
//!    runs only under the systemd units' root, which is then used, said on stderr and
//!    exported to `SKYLOOP_IPC_ROOT` for the rest of the process.
//! 2. The user: iceoryx2's files are their creator's (0600) and the root's StrictModes rule
//!    ([`skyloop_runtime::guard::ipc_root`]) admits only its owner, so a tool must run as
//!    the root's owner. Run as root, the command becomes that user (its groups, then its
//!    gid and uid, for good) before it opens anything — what `sudo -u skyloop` would do —
//!    and says so on stderr; anything it creates under the root is then the services' own,
//!    so they can still audit and reclaim it. Any other user is refused at once, in one
//!    line that says what to run instead.

use anyhow::{bail, Context, Result};
use skyloop_runtime::guard::claim::{running_instances, RunningInstance};
use skyloop_runtime::guard::ipc_root::{IpcRoot, DEFAULT_IPC_ROOT, IPC_ROOT_ENV};
use skyloop_runtime::guard::{our_uid, user_name};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// The iceoryx2 root of the systemd units (`Environment=SKYLOOP_IPC_ROOT=/run/skyloop`).
pub const SYSTEMD_IPC_ROOT: &str = "/run/skyloop";

/// The iceoryx2 root a command uses, once it may open it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reached {
    /// The root directory.
    pub root: PathBuf,
    /// What to tell a user who finds no loop there (another root that cannot be read).
    pub hint: Option<String>,
}

impl Reached {
    /// The instances running under the root (a claim held).
    pub fn running(&self) -> Result<Vec<RunningInstance>> {
        running_instances(&self.root)
            .with_context(|| format!("cannot list the instances under {}", self.root.display()))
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
/// to open it (module documentation). Call before anything opens iceoryx2, and before
/// the process starts threads.
pub fn reach(instance: Option<&str>) -> Result<Reached> {
    let env = IpcRoot::from_env()?;
    let (root, hint) = if env.is_explicit() {
        (env.path().to_path_buf(), None)
    } else {
        choose_default(instance)
    };
    become_owner(&root)?;
    Ok(Reached { root, hint })
}

/// With `SKYLOOP_IPC_ROOT` unset: iceoryx2's default, or the systemd units' root when the
/// loop runs only there (then exported to `SKYLOOP_IPC_ROOT`).
fn choose_default(instance: Option<&str>) -> (PathBuf, Option<String>) {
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
            crate::output::say_err!(
                "skyloop: no loop under {DEFAULT_IPC_ROOT}; using {SYSTEMD_IPC_ROOT}, the \
                 systemd units' root (set {IPC_ROOT_ENV} to choose)"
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
fn runs_under(root: &Path, instance: Option<&str>) -> Result<bool> {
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
/// ran there yet) is left to the command.
fn become_owner(root: &Path) -> Result<()> {
    let meta = match std::fs::metadata(root) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e).with_context(|| format!("cannot look at {}", root.display())),
    };
    let (owner, us) = (meta.uid(), our_uid());
    if owner == us {
        return Ok(());
    }
    let name = user_name(owner);
    if us != 0 {
        bail!(
            "the loop's iceoryx2 root {} belongs to {name} (uid {owner}), and iceoryx2 lets only \
             its owner open the loop's services: run this as root (`sudo skyloop …`, which \
             switches to {name}) or as {name} (`sudo -u {name} env {IPC_ROOT_ENV}={} skyloop …`)",
            root.display(),
            root.display()
        );
    }
    switch_user(owner, meta.gid()).with_context(|| {
        format!(
            "cannot switch to {name} (uid {owner}), the owner of the loop's iceoryx2 root {}",
            root.display()
        )
    })?;
    crate::output::say_err!(
        "skyloop: running as {name} (uid {owner}), the owner of {}, as the loop's services do",
        root.display()
    );
    Ok(())
}

/// setgroups (the user's, or none), setgid, setuid: root gives up its privileges for good.
fn switch_user(uid: u32, dir_gid: u32) -> Result<()> {
    use nix::unistd::{Gid, Uid, User};
    let user = User::from_uid(Uid::from_raw(uid)).ok().flatten();
    let gid = user
        .as_ref()
        .map(|u| u.gid)
        .unwrap_or(Gid::from_raw(dir_gid));
    match &user {
        Some(u) => {
            let name = std::ffi::CString::new(u.name.as_bytes()).context("the user's name")?;
            nix::unistd::initgroups(&name, gid).context("initgroups")?;
        }
        None => nix::unistd::setgroups(&[]).context("setgroups")?,
    }
    nix::unistd::setgid(gid).context("setgid")?;
    nix::unistd::setuid(Uid::from_raw(uid)).context("setuid")?;
    if nix::unistd::geteuid().as_raw() != uid || nix::unistd::setuid(Uid::from_raw(0)).is_ok() {
        bail!("the switch did not take");
    }
    Ok(())
}
