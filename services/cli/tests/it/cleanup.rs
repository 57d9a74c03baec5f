//! `skyloop cleanup` of an instance that a process outside the loop still uses — a
//! recorder attached to its services, holding no claim — is refused with exit status 1,
//! naming that process by PID and command line; once it has stopped, the same command
//! removes the instance's files.

use crate::common::{record_subscribed, skyloop, stderr, stdout, Instance};

#[test]
fn cleanup_refuses_an_instance_a_recorder_is_attached_to_naming_it_with_exit_1() {
    let inst = Instance::new("cleanup-attached");
    let mut recorder = record_subscribed(&inst.name, &inst.dir.join("attached.mcap"), &[]);

    let o = skyloop(&["cleanup", "--instance", &inst.name]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let e = stderr(&o);
    assert!(
        e.contains(&format!(
            "cannot clean up instance `{}`: it is in use (",
            inst.name
        )),
        "{e}"
    );
    assert!(e.contains("of its iceoryx2 nodes are alive: "), "{e}");
    assert!(e.contains(&format!("PID {} `", recorder.pid())), "{e}");
    assert!(
        e.contains(&format!("record --instance {}", inst.name)),
        "{e}"
    );

    assert!(recorder.interrupt().success());
    let o = skyloop(&["cleanup", "--instance", &inst.name]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains(&format!("cleanup: instance `{}`: removed ", inst.name))
            && stdout(&o).contains("; 0 left in /dev/shm"),
        "{}",
        stdout(&o)
    );
}
