//! `SKYLOOP_IPC_ROOT` (issue 7): under systemd with `PrivateTmp=yes` every unit sees its
//! own /tmp, so iceoryx2's default root `/tmp/iceoryx2/` would keep the three services
//! apart. These tests prove that two nodes given the same root directory find each other
//! and exchange a message, that iceoryx2's files then live in that directory (and nowhere
//! under the default root), that a node on the default root does not see them, and that
//! bad values are refused with the variable's name. The root is passed as a parameter
//! (`Ipc::new_in`): setting the process environment would race with other tests.

use iceoryx2::prelude::{ipc, CallbackProgression, Node, NodeState};
use skyloop_runtime::ports::{
    instance_config_in, ipc_root_from, remove_instance_leftovers, Ipc, Wake, IPC_ROOT_ENV,
};
use skyloop_shared_types::messages::{Command, CommandStatus, MessageHeader, ServiceNames, Topic};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A fresh directory to serve as the root; removed on drop.
struct Root(PathBuf);

impl Root {
    fn new(test: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("skyloop-ipcroot-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for Root {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Names of the entries of `dir` that start with `prefix`, recursively.
fn files_with_prefix(dir: &Path, prefix: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            out.extend(files_with_prefix(&path, prefix));
        } else if entry.file_name().to_string_lossy().starts_with(prefix) {
            out.push(path);
        }
    }
    out
}

fn command(tick: u64) -> Command {
    Command {
        header: MessageHeader {
            tick,
            ..Default::default()
        },
        current_a: [0.25, 0.5, 0.75, 1.0],
        law_name: Command::encode_law_name("ipc-root"),
        status: CommandStatus::default(),
        stamps: Default::default(),
    }
}

#[test]
fn two_nodes_under_the_same_root_talk() {
    let instance = format!("ipcroot{}", std::process::id());
    let prefix = ServiceNames::new(&instance).unwrap().iceoryx_prefix();
    let root = Root::new("talk");
    {
        let sender_node = Ipc::new_in(&instance, "sender", Some(&root.0)).unwrap();
        let receiver_node = Ipc::new_in(&instance, "receiver", Some(&root.0)).unwrap();
        let sender = sender_node.sender::<Command>(Topic::Command).unwrap();
        let receiver = receiver_node.receiver::<Command>(Topic::Command).unwrap();
        assert_eq!(sender.subscribers(), 1);
        assert_eq!(receiver.publishers(), 1);

        sender.send(command(7)).unwrap();
        let mut got = None;
        for _ in 0..300 {
            if let Some(c) = receiver.try_receive().unwrap() {
                got = Some(c);
                break;
            }
            assert_ne!(
                receiver.wait(Duration::from_millis(100)).unwrap(),
                Wake::Interrupted
            );
        }
        assert_eq!(got, Some(command(7)));

        // iceoryx2's files are under the root: the node files in `nodes/`, the static
        // service configurations in `services/`, the event services' sockets in the root
        // itself; nothing of this instance is under iceoryx2's default root.
        let under_root = files_with_prefix(&root.0, &prefix);
        for sub in ["nodes", "services"] {
            assert!(
                under_root.iter().any(|p| p.starts_with(root.0.join(sub))),
                "no {sub}/ file under the root: {under_root:?}"
            );
        }
        assert!(
            under_root
                .iter()
                .any(|p| p.parent() == Some(root.0.as_path())
                    && p.extension() == Some(OsStr::new("event"))),
            "no event socket in the root: {under_root:?}"
        );
        assert_eq!(
            files_with_prefix(Path::new("/tmp/iceoryx2"), &prefix),
            Vec::<PathBuf>::new()
        );

        // Listed from the root, the instance has its two nodes; from iceoryx2's default
        // root, none.
        let names = ServiceNames::new(&instance).unwrap();
        let alive = |root: Option<&Path>| {
            let config = instance_config_in(&names, root).unwrap();
            let mut n = 0;
            Node::<ipc::Service>::list(&config, |state| {
                if let NodeState::Alive(_) = state {
                    n += 1;
                }
                CallbackProgression::Continue
            })
            .unwrap();
            n
        };
        assert_eq!(alive(Some(&root.0)), 2);
        assert_eq!(alive(None), 0);
    }
    // The shared memory in /dev/shm is not under the root (the instance's prefix keeps
    // it apart); remove what is left there.
    remove_instance_leftovers(&instance).unwrap();
}

#[test]
fn bad_roots_are_refused_with_the_variable_named() {
    let root = Root::new("bad");
    let file = root.0.join("a-file");
    std::fs::write(&file, "").unwrap();
    let missing = root.0.join("missing");
    for (value, reason) in [
        (OsStr::new("relative/dir"), "absolute"),
        (missing.as_os_str(), "existing directory"),
        (file.as_os_str(), "not a directory"),
    ] {
        let err = ipc_root_from(Some(value)).unwrap_err().to_string();
        assert!(
            err.starts_with(&format!("{IPC_ROOT_ENV}=`")) && err.contains(reason),
            "{value:?}: {err}"
        );
    }
    // The same check guards the explicit parameter.
    let names = ServiceNames::new("ipcrootbad").unwrap();
    assert!(instance_config_in(&names, Some(&missing)).is_err());
    // Unset or empty: no override.
    assert_eq!(ipc_root_from(None).unwrap(), None);
    assert_eq!(ipc_root_from(Some(OsStr::new(""))).unwrap(), None);
    assert_eq!(
        ipc_root_from(Some(root.0.as_os_str())).unwrap(),
        Some(root.0.clone())
    );
    // A trailing separator makes no difference to iceoryx2.
    let with_slash = format!("{}/", root.0.display());
    let a = instance_config_in(&names, Some(&root.0)).unwrap();
    let b = instance_config_in(&names, Some(Path::new(&with_slash))).unwrap();
    assert_eq!(a.global.root_path(), b.global.root_path());
    assert_ne!(
        a.global.root_path(),
        instance_config_in(&names, None).unwrap().global.root_path()
    );
}
