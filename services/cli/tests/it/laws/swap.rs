//! Hot swap of the control law with the real processes (issue 6): plant, observer and
//! controller run the real-time loop while `skyloop law swap` replaces the law. A recorder
//! subscribed to the command topic sees every command, so the tests check the tick at
//! which each law took over against the reply, the slew limit over each hand-over, the
//! refusals (each with its reason, the loop running on unchanged) and the fallback within
//! the same tick after each kind of run-time fault of the `faulty` fixture.

use crate::common::laws::{c_compiler, last_tick, status, swap, wait_status, LawLoop};
use crate::common::{bin_dir, text, Instance};

use serde_json::Value;
use skyloop_law_abi::PluginLibrary;
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::CommandStatus;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

fn plugin_file(law: &str) -> String {
    PluginLibrary::file_for_name(law)
}

/// Copies the built plugin `law` to `dir/file` with `mode`.
fn install_plugin(law: &str, dir: &Path, file: &str, mode: u32) -> PathBuf {
    let from = bin_dir().join(plugin_file(law));
    assert!(
        from.exists(),
        "{} missing: build the workspace first (scripts/test.sh does)",
        from.display()
    );
    let to = dir.join(file);
    std::fs::copy(&from, &to).unwrap();
    std::fs::set_permissions(&to, std::fs::Permissions::from_mode(mode)).unwrap();
    to
}

const SLEW_A_PER_TICK: f64 = 0.02;
const SLEW_TICKS: u64 = 50;
/// Ticks an accepted law runs before the next swap (past its slew window).
const RUN_TICKS_BETWEEN_SWAPS: u64 = 300;
/// Ticks the fallback runs after a fault before the next swap.
const RUN_TICKS_AFTER_FAULT: u64 = 100;

#[test]
fn laws_swap_at_tick_boundaries_refusals_keep_the_loop_and_faults_fall_back_within_a_tick() {
    let inst = Instance::new("swap");
    let plugins = inst.dir.join("plugins");
    std::fs::create_dir(&plugins).unwrap();
    std::fs::set_permissions(&plugins, std::fs::Permissions::from_mode(0o755)).unwrap();
    for law in ["passive", "skyhook-linear", "skyhook-nonlinear", "faulty"] {
        install_plugin(law, &plugins, &plugin_file(law), 0o644);
    }
    install_plugin(
        "fixture-bad-abi",
        &plugins,
        &plugin_file("fixture-bad-abi"),
        0o644,
    );
    install_plugin(
        "fixture-missing-step",
        &plugins,
        &plugin_file("fixture-missing-step"),
        0o644,
    );
    install_plugin("passive", &plugins, "libskyloop_law_pinned.so", 0o644);
    let loose = install_plugin("passive", &plugins, "libskyloop_law_loose.so", 0o666);
    let open_dir = plugins.join("open");
    std::fs::create_dir(&open_dir).unwrap();
    std::fs::set_permissions(&open_dir, std::fs::Permissions::from_mode(0o775)).unwrap();
    let in_open_dir = install_plugin("passive", &open_dir, &plugin_file("passive"), 0o644);
    // The same plugin as one the allowlist admits, but in the build directory, which is
    // not on this controller's allowlist.
    let outside = bin_dir().join(plugin_file("passive"));

    let config = embedded::CONTROLLER
        .replace(
            "plugin_dirs: [\"@exe\"]",
            &format!("plugin_dirs: [\"{}\"]", plugins.display()),
        )
        .replace(
            "pins: {}",
            &format!(
                "pins: {{\"libskyloop_law_pinned.so\": \"{}\"}}",
                "0".repeat(64)
            ),
        )
        .replace(
            "slew_limit_a_per_tick: 0.05",
            &format!("slew_limit_a_per_tick: {SLEW_A_PER_TICK}"),
        )
        .replace("slew_ticks: 100", &format!("slew_ticks: {SLEW_TICKS}"));
    let config_file = inst.dir.join("controller.ron");
    std::fs::write(&config_file, config).unwrap();
    let write = |name: &str, body: &str| {
        let p = inst.dir.join(name);
        std::fs::write(&p, body).unwrap();
        p
    };

    let summary = inst.dir.join("plant.json");
    let lp = LawLoop::start(&inst.name, &config_file, "skyhook-nonlinear", 25, &summary);
    wait_status(&inst.name, "the loop to run", |s| last_tick(s) >= 600);

    // Accepted swaps: (law, tick it took over, the law before it).
    let mut accepted: Vec<(String, u64, String)> = Vec::new();
    let mut running = "skyhook-nonlinear".to_string();
    let passive_params = write("passive.ron", "(current_a: 0.3)\n");
    for (law, params) in [
        ("skyhook-linear", None),
        ("passive", Some(passive_params.as_path())),
        ("skyhook-nonlinear", None),
    ] {
        let tick = swap(&inst.name, law, params).unwrap_or_else(|e| panic!("{law}: {e}"));
        accepted.push((law.to_string(), tick, running.clone()));
        running = law.to_string();
        // The next swap only once this law has run well past its slew window.
        wait_status(&inst.name, &format!("{law} to run"), |s| {
            s["law"]["name"] == law && last_tick(s) >= tick + RUN_TICKS_BETWEEN_SWAPS
        });
    }

    // Refusals: each with its reason; the running law stays.
    let before = status(&inst.name);
    let unknown_field = write("bad.ron", "(\n  current: 1.0,\n)\n");
    let shadow_fails = write("nan.ron", "(fault: Nan)\n");
    let fails_create = write("create.ron", "(fail_create: true)\n");
    let overruns = write("overrun.ron", "(fault: Overrun, overrun_us: 400)\n");
    let refusals: Vec<(String, Option<PathBuf>, &str)> = vec![
        ("fixture-bad-abi".into(), None, "999"),
        ("fixture-missing-step".into(), None, "skyloop_law_step"),
        (
            outside.display().to_string(),
            None,
            "allowed plugin director",
        ),
        (loose.display().to_string(), None, "writable"),
        (in_open_dir.display().to_string(), None, "writable"),
        ("pinned".into(), None, "SHA-256"),
        ("passive".into(), Some(unknown_field.clone()), "bad.ron:2:"),
        ("faulty".into(), Some(shadow_fails), "shadow run"),
        ("faulty".into(), Some(fails_create), "fail_create"),
        ("faulty".into(), Some(overruns), "over the budget"),
        ("no-such-law".into(), None, "libskyloop_law_no_such_law.so"),
    ];
    for (law, params, reason) in &refusals {
        let e = swap(&inst.name, law, params.as_deref()).expect_err(law);
        assert!(e.contains(reason), "{law}: expected `{reason}` in: {e}");
    }
    let after = status(&inst.name);
    assert_eq!(after["law"]["name"], "skyhook-nonlinear", "{after}");
    assert!(
        last_tick(&after) > last_tick(&before),
        "the loop kept running"
    );
    assert_eq!(
        after["swaps_rejected"].as_u64().unwrap(),
        refusals.len() as u64
    );

    // Run-time faults: each kind is taken out and the warm previous law takes over.
    let mut faults: Vec<(&str, u64)> = Vec::new();
    for kind in ["Nan", "Infinity", "OutOfRange", "Error", "Panic", "Overrun"] {
        let params = write(
            &format!("{kind}.ron"),
            &format!("(fault: {kind}, after_steps: 800)\n"),
        );
        let tick = swap(&inst.name, "faulty", Some(&params)).unwrap_or_else(|e| panic!("{e}"));
        accepted.push(("faulty".into(), tick, running.clone()));
        let n = faults.len() as u64 + 1;
        let s = wait_status(&inst.name, &format!("the {kind} fault"), |s| {
            s["faults"].as_u64() == Some(n) && s["law"]["name"] == "skyhook-nonlinear"
        });
        let record = s["recent_faults"]
            .as_array()
            .unwrap()
            .last()
            .unwrap()
            .clone();
        assert_eq!(record["law"], "faulty", "{record}");
        let fault_tick = record["tick"].as_u64().unwrap();
        faults.push((kind, fault_tick));
        // The next swap only once the fallback has run a while.
        wait_status(&inst.name, "the fallback to run", |s| {
            last_tick(s) >= fault_tick + RUN_TICKS_AFTER_FAULT
        });
    }

    let commands = lp.finish();
    let run: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(run["ticks"], 25_000, "the plant kept ticking");

    for (law, tick, old) in &accepted {
        let at = &commands[tick];
        assert_eq!(&at.law, law, "tick {tick} is the new law's");
        assert!(at.flags & CommandStatus::LAW_SWAPPED != 0, "tick {tick}");
        assert_eq!(
            &commands[&(tick - 1)].law,
            old,
            "tick {} is the old law's",
            tick - 1
        );
        for k in *tick..tick + SLEW_TICKS {
            if let (Some(a), Some(b)) = (commands.get(&(k - 1)), commands.get(&k)) {
                for d in 0..4 {
                    let step = (b.current_a[d] - a.current_a[d]).abs();
                    assert!(
                        step <= SLEW_A_PER_TICK + 1e-12,
                        "{law} tick {k} damper {d}: {step} A in one tick"
                    );
                }
            }
        }
    }
    for (kind, tick) in &faults {
        let at = &commands[tick];
        assert!(at.flags & CommandStatus::LAW_FAULT != 0, "{kind} at {tick}");
        assert_eq!(
            at.law, "skyhook-nonlinear",
            "{kind}: the fallback computed tick {tick}"
        );
        assert!(at
            .current_a
            .iter()
            .all(|c| c.is_finite() && (0.0..=2.0).contains(c)));
        assert_eq!(commands[&(tick - 1)].law, "faulty", "{kind}");
    }
    let safe_state_entries = run["safe_state_entries"].as_u64().unwrap();
    println!(
        "{} commands recorded, {} swaps, {} faults, plant misses {}, safe-state entries {safe_state_entries}",
        commands.len(),
        accepted.len(),
        faults.len(),
        run["misses"]
    );
}

/// Issue 22, in the running loop: the documented C example law is compiled with the
/// system compiler and hot-swapped in; a plugin truncated to 20,000 bytes is refused (it
/// used to kill the controller with SIGBUS); truncating and overwriting the running law's
/// file on disk changes nothing (the law runs from a sealed private copy); twelve swaps
/// at once are served in turn instead of failing with a raw iceoryx2 error.
#[test]
fn a_c_law_swaps_in_and_damaged_files_and_a_crowd_of_swaps_leave_the_loop_running() {
    let Some(cc) = c_compiler() else { return };
    let inst = Instance::new("cswap");
    let plugins = inst.dir.join("plugins");
    std::fs::create_dir(&plugins).unwrap();
    std::fs::set_permissions(&plugins, std::fs::Permissions::from_mode(0o755)).unwrap();
    for law in ["passive", "skyhook-nonlinear"] {
        install_plugin(law, &plugins, &plugin_file(law), 0o644);
    }
    let c_law = plugins.join("libskyloop_law_skyhook_onoff.so");
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let o = std::process::Command::new(&cc)
        .args(["-std=c11", "-O2", "-fPIC", "-shared", "-I"])
        .arg(repo.join("services/law-abi/include"))
        .arg("-o")
        .arg(&c_law)
        .arg(repo.join("services/laws/c/skyhook_onoff.c"))
        .arg("-lm")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    std::fs::set_permissions(&c_law, std::fs::Permissions::from_mode(0o644)).unwrap();
    let whole = std::fs::read(bin_dir().join(plugin_file("passive"))).unwrap();
    let cut = plugins.join("libskyloop_law_cut.so");
    std::fs::write(&cut, &whole[..20_000]).unwrap();
    std::fs::set_permissions(&cut, std::fs::Permissions::from_mode(0o644)).unwrap();
    let config = embedded::CONTROLLER.replace(
        "plugin_dirs: [\"@exe\"]",
        &format!("plugin_dirs: [\"{}\"]", plugins.display()),
    );
    let config_file = inst.dir.join("controller.ron");
    std::fs::write(&config_file, config).unwrap();

    let summary = inst.dir.join("plant.json");
    let lp = LawLoop::start(&inst.name, &config_file, "skyhook-nonlinear", 20, &summary);
    wait_status(&inst.name, "the loop to run", |s| last_tick(s) >= 600);

    let c_tick = swap(&inst.name, &c_law.display().to_string(), None)
        .unwrap_or_else(|e| panic!("the C law: {e}"));
    wait_status(&inst.name, "the C law to run", |s| {
        s["law"]["name"] == "skyhook-onoff" && last_tick(s) >= c_tick + 200
    });
    let e = swap(&inst.name, &cut.display().to_string(), None).expect_err("the cut plugin");
    assert!(e.contains("truncated") && e.contains("20000 bytes"), "{e}");

    // The running law's file is cut and overwritten on disk: the loop does not notice.
    std::fs::OpenOptions::new()
        .write(true)
        .open(&c_law)
        .unwrap()
        .set_len(4096)
        .unwrap();
    std::fs::write(&c_law, b"not a law any more").unwrap();
    let before = last_tick(&status(&inst.name));
    let s = wait_status(&inst.name, "the loop to run on", |s| {
        last_tick(s) >= before + 1500
    });
    assert_eq!(s["law"]["name"], "skyhook-onoff", "{s}");
    assert_eq!(s["faults"], 0, "{s}");

    // Twelve swaps at once: each is served in turn (or refused with a reason).
    let crowd: Vec<_> = (0..12)
        .map(|i| {
            let instance = inst.name.clone();
            std::thread::spawn(move || {
                let law = if i % 2 == 0 {
                    "passive"
                } else {
                    "skyhook-nonlinear"
                };
                (law, swap(&instance, law, None))
            })
        })
        .collect();
    let mut accepted = 0;
    for t in crowd {
        let (law, result) = t.join().unwrap();
        match result {
            Ok(_) => accepted += 1,
            Err(e) => {
                assert!(
                    !e.contains("Exceeds") && e.lines().count() == 1,
                    "{law}: a raw or multi-line refusal: {e}"
                );
            }
        }
    }
    assert_eq!(accepted, 12, "every queued swap was served");

    let commands = lp.finish();
    let run: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(run["ticks"], 20_000, "the plant kept ticking");
    let at = &commands[&c_tick];
    assert_eq!(at.law, "skyhook-onoff");
    assert!(at.flags & CommandStatus::LAW_SWAPPED != 0);
    assert!(commands.values().all(|c| c
        .current_a
        .iter()
        .all(|a| a.is_finite() && (0.0..=2.0).contains(a))));
}
