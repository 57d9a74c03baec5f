//! Every refusal of the loader, each on a real file: the wrong ABI version, a missing
//! symbol, files outside the allowlist (directly, through `..`, through a symlink), unsafe
//! ownership or modes of the file or a directory, pins, unknown names, and a file that
//! is not a shared library.

use crate::common;

use common::*;
use skyloop_law_abi::{PluginError, PluginLibrary, PluginPolicy};
use std::os::unix::fs::symlink;
use std::path::PathBuf;

fn refusal(spec: &str, policy: &PluginPolicy) -> PluginError {
    match PluginLibrary::open(spec, policy) {
        Ok(library) => panic!("{spec} was loaded: {library:?}"),
        Err(e) => e,
    }
}

#[test]
fn a_plugin_of_another_abi_version_is_refused() {
    let dir = TempDir::with_plugins(&[BAD_ABI]);
    let path = dir.join(BAD_ABI);
    let e = refusal(path.to_str().unwrap(), &dir.policy());
    assert!(
        matches!(
            e,
            PluginError::AbiVersion {
                found: 999,
                expected: 1,
                ..
            }
        ),
        "{e:?}"
    );
    let m = e.to_string();
    assert!(
        m.contains("ABI version 999, this controller speaks 1"),
        "{m}"
    );
    assert!(m.contains(BAD_ABI), "{m}");
}

#[test]
fn a_plugin_without_a_step_is_refused_naming_the_symbol() {
    let dir = TempDir::with_plugins(&[MISSING_STEP]);
    let e = refusal(dir.join(MISSING_STEP).to_str().unwrap(), &dir.policy());
    assert!(
        matches!(
            e,
            PluginError::MissingSymbol {
                symbol: "skyloop_law_step",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("`skyloop_law_step`"), "{e}");
}

#[test]
fn a_path_outside_the_allowlist_is_refused() {
    let allowed = TempDir::new();
    let elsewhere = TempDir::with_plugins(&[PASSIVE]);
    let e = refusal(elsewhere.join(PASSIVE).to_str().unwrap(), &allowed.policy());
    assert!(matches!(e, PluginError::OutsideAllowlist { .. }), "{e:?}");
    let m = e.to_string();
    assert!(m.contains("not inside an allowed plugin directory"), "{m}");
    assert!(m.contains(allowed.path().to_str().unwrap()), "{m}");
}

#[test]
fn a_dot_dot_escape_is_refused() {
    let allowed = TempDir::new();
    let elsewhere = TempDir::with_plugins(&[PASSIVE]);
    let other_name = elsewhere.path().file_name().unwrap().to_str().unwrap();
    let escape = format!("{}/../{other_name}/{PASSIVE}", allowed.path().display());
    let e = refusal(&escape, &allowed.policy());
    match e {
        PluginError::OutsideAllowlist { resolved, .. } => {
            assert_eq!(
                resolved,
                std::fs::canonicalize(elsewhere.join(PASSIVE)).unwrap()
            )
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_symlink_out_of_the_allowlist_is_refused_and_one_inside_is_followed() {
    let allowed = TempDir::with_plugins(&[SKYHOOK_LINEAR]);
    let elsewhere = TempDir::with_plugins(&[PASSIVE]);
    symlink(elsewhere.join(PASSIVE), allowed.join(PASSIVE)).unwrap();
    let e = refusal("passive", &allowed.policy());
    assert!(matches!(e, PluginError::OutsideAllowlist { .. }), "{e:?}");

    let inside = allowed.join("libskyloop_law_alias.so");
    symlink(allowed.join(SKYHOOK_LINEAR), &inside).unwrap();
    let library = PluginLibrary::open("alias", &allowed.policy()).unwrap();
    assert_eq!(library.name(), "skyhook-linear");
    assert_eq!(
        library.path(),
        std::fs::canonicalize(allowed.join(SKYHOOK_LINEAR)).unwrap()
    );
}

#[test]
fn a_world_or_group_writable_file_is_refused() {
    let dir = TempDir::with_plugins(&[PASSIVE]);
    let file = dir.join(PASSIVE);
    for mode in [0o646, 0o664] {
        set_mode(&file, mode);
        match refusal("passive", &dir.policy()) {
            PluginError::Writable {
                offending, mode: m, ..
            } => {
                assert_eq!(offending, file);
                assert_eq!(m, mode);
            }
            other => panic!("{other:?}"),
        }
    }
    set_mode(&file, 0o646);
    let m = refusal("passive", &dir.policy()).to_string();
    assert!(m.contains("mode 0646"), "{m}");
    set_mode(&file, 0o444);
    assert!(PluginLibrary::open("passive", &dir.policy()).is_ok());
}

#[test]
fn a_group_writable_plugin_directory_is_refused() {
    // The allowed directory itself.
    let dir = TempDir::with_plugins(&[PASSIVE]);
    set_mode(dir.path(), 0o775);
    match refusal("passive", &dir.policy()) {
        PluginError::Writable {
            offending, mode, ..
        } => {
            assert_eq!(offending, dir.path());
            assert_eq!(mode, 0o775);
        }
        other => panic!("{other:?}"),
    }
    set_mode(dir.path(), 0o755);

    // A directory between the allowed one and the file.
    let sub = dir.join("sub");
    std::fs::create_dir(&sub).unwrap();
    set_mode(&sub, 0o777);
    let file = sub.join(PASSIVE);
    std::fs::copy(dir.join(PASSIVE), &file).unwrap();
    set_mode(&file, 0o644);
    match refusal(file.to_str().unwrap(), &dir.policy()) {
        PluginError::Writable {
            offending, mode, ..
        } => {
            assert_eq!(offending, sub);
            assert_eq!(mode, 0o777);
        }
        other => panic!("{other:?}"),
    }
    set_mode(&sub, 0o755);
    assert!(PluginLibrary::open(file.to_str().unwrap(), &dir.policy()).is_ok());
}

#[test]
fn a_file_or_directory_owned_by_another_user_is_refused() {
    if !nix::unistd::geteuid().is_root() {
        // Only root can give a file away; as another user, files are necessarily ours.
        eprintln!("skipped: needs root to chown a file to another user");
        return;
    }
    let dir = TempDir::with_plugins(&[PASSIVE]);
    let file = dir.join(PASSIVE);
    let nobody = nix::unistd::Uid::from_raw(65534);
    nix::unistd::chown(&file, Some(nobody), None).unwrap();
    match refusal("passive", &dir.policy()) {
        PluginError::Owner {
            offending,
            owner_uid,
            ..
        } => {
            assert_eq!(offending, file);
            assert_eq!(owner_uid, 65534);
        }
        other => panic!("{other:?}"),
    }
    nix::unistd::chown(&file, Some(nix::unistd::Uid::from_raw(0)), None).unwrap();
    nix::unistd::chown(dir.path(), Some(nobody), None).unwrap();
    match refusal("passive", &dir.policy()) {
        PluginError::Owner { offending, .. } => assert_eq!(offending, dir.path()),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_directory_is_not_a_plugin() {
    let dir = TempDir::new();
    std::fs::create_dir(dir.join(PASSIVE)).unwrap();
    set_mode(&dir.join(PASSIVE), 0o755);
    let e = refusal("passive", &dir.policy());
    assert!(matches!(e, PluginError::NotRegularFile { .. }), "{e:?}");
}

#[test]
fn pins_are_enforced_by_file_name() {
    let dir = TempDir::with_plugins(&[PASSIVE, SKYHOOK_LINEAR]);
    let actual = PluginLibrary::open("passive", &dir.policy())
        .unwrap()
        .sha256_hex()
        .to_string();
    assert_eq!(actual.len(), 64);

    let mut policy = dir.policy();
    let wrong = "0".repeat(64);
    policy.pins.insert(PASSIVE.to_string(), wrong.clone());
    match refusal("passive", &policy) {
        PluginError::PinMismatch {
            pinned_file,
            expected,
            actual: got,
            ..
        } => {
            assert_eq!(pinned_file, PASSIVE);
            assert_eq!(expected, wrong);
            assert_eq!(got, actual);
        }
        other => panic!("{other:?}"),
    }
    let m = refusal("passive", &policy).to_string();
    assert!(
        m.contains(&format!("expected {wrong}, actual {actual}")),
        "{m}"
    );
    // A pin of another file does not apply.
    assert!(PluginLibrary::open("skyhook-linear", &policy).is_ok());

    // The right digest, in either case, is accepted.
    policy
        .pins
        .insert(PASSIVE.to_string(), actual.to_uppercase());
    assert_eq!(
        PluginLibrary::open("passive", &policy).unwrap().name(),
        "passive"
    );

    // A pin keyed by the name asked for applies through a symlink to another file.
    symlink(
        dir.join(SKYHOOK_LINEAR),
        dir.join("libskyloop_law_pinned_alias.so"),
    )
    .unwrap();
    policy
        .pins
        .insert("libskyloop_law_pinned_alias.so".to_string(), wrong);
    let e = refusal("pinned-alias", &policy);
    assert!(matches!(e, PluginError::PinMismatch { .. }), "{e:?}");
}

#[test]
fn an_unknown_name_lists_the_directories_searched() {
    let a = TempDir::with_plugins(&[PASSIVE]);
    let b = TempDir::new();
    let policy = PluginPolicy {
        dirs: vec![a.path().to_path_buf(), b.path().to_path_buf()],
        pins: Default::default(),
    };
    let e = refusal("no-such-law", &policy);
    assert!(matches!(e, PluginError::NotFound { .. }), "{e:?}");
    let m = e.to_string();
    assert!(m.contains("libskyloop_law_no_such_law.so"), "{m}");
    assert!(
        m.contains(&format!("{}, {}", a.path().display(), b.path().display())),
        "{m}"
    );
    // The second directory is searched too.
    b.copy_plugin(SKYHOOK_LINEAR, "libskyloop_law_no_such_law.so");
    assert_eq!(
        PluginLibrary::open("no-such-law", &policy).unwrap().name(),
        "skyhook-linear"
    );
}

#[test]
fn a_relative_policy_directory_is_refused() {
    let policy = PluginPolicy {
        dirs: vec![PathBuf::from("target/debug")],
        pins: Default::default(),
    };
    let e = refusal("passive", &policy);
    assert!(matches!(e, PluginError::RelativeDir { .. }), "{e:?}");
}

#[test]
fn a_file_that_is_not_a_shared_library_is_refused_before_the_loader_sees_it() {
    let dir = TempDir::new();
    let garbage = dir.join("libskyloop_law_garbage.so");
    std::fs::write(&garbage, b"this is not an ELF file\n").unwrap();
    set_mode(&garbage, 0o644);
    match refusal("garbage", &dir.policy()) {
        PluginError::NotLoadable { path, reason } => {
            assert_eq!(path, std::fs::canonicalize(&garbage).unwrap());
            assert!(reason.contains("not an ELF file"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

/// Found by a user: a plugin cut to its first 20,000 bytes was loaded and the first touch
/// of a page past its end killed the controller with SIGBUS; one cut by 1 MB (its loaded
/// segments whole, its section table gone) was accepted. Both are refused now, naming
/// what the cut removed.
#[test]
fn a_truncated_plugin_is_refused_with_what_is_missing() {
    let dir = TempDir::new();
    let whole = std::fs::read(built_plugin("libskyloop_law_passive.so")).unwrap();
    assert!(
        whole.len() > 1_100_000,
        "the passive plugin is {} bytes",
        whole.len()
    );
    for (name, keep) in [
        ("first-20000", 20_000),
        ("minus-1mb", whole.len() - 1_000_000),
        ("minus-1", whole.len() - 1),
    ] {
        let file = dir.join(&format!("libskyloop_law_{}.so", name.replace('-', "_")));
        std::fs::write(&file, &whole[..keep]).unwrap();
        set_mode(&file, 0o644);
        match refusal(file.to_str().unwrap(), &dir.policy()) {
            PluginError::NotLoadable { reason, .. } => {
                assert!(reason.contains("truncated"), "{name}: {reason}");
                assert!(
                    reason.contains(&format!("file has {keep} bytes")),
                    "{name}: {reason}"
                );
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

/// Found by a user: truncating the running law's file on disk killed the controller
/// within seconds (its pages were the file's). The loaded law is a sealed private copy:
/// cutting and rewriting the file changes nothing in the running instance.
#[test]
fn a_loaded_plugin_does_not_see_its_file_change() {
    let dir = TempDir::with_plugins(&["libskyloop_law_passive.so"]);
    let file = dir.join("libskyloop_law_passive.so");
    let library = PluginLibrary::open("passive", &dir.policy()).unwrap();
    let mut law = library
        .instantiate(&common::vehicle_ron(), "(current_a: 0.25)", "p")
        .unwrap();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&file)
        .unwrap()
        .set_len(4096)
        .unwrap();
    std::fs::write(&file, b"overwritten").unwrap();
    for tick in 0..1000 {
        assert_eq!(law.step(&common::input(tick)), Ok([0.25; 4]));
    }
    // A new instance of the loaded library still works; the file itself is refused now.
    let mut second = library
        .instantiate(&common::vehicle_ron(), "", "p")
        .unwrap();
    assert!(second.step(&common::input(0)).is_ok());
    assert!(matches!(
        refusal("passive", &dir.policy()),
        PluginError::NotLoadable { .. }
    ));
}

#[test]
fn a_missing_path_is_refused() {
    let dir = TempDir::new();
    let e = refusal(
        dir.join("libskyloop_law_gone.so").to_str().unwrap(),
        &dir.policy(),
    );
    assert!(matches!(e, PluginError::Resolve { .. }), "{e:?}");
}
